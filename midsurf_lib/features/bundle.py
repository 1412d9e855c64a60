"""The :class:`PairFeatures` bundle: every pair and node feature of one model.

This is the contract between feature extraction (``features/``) and every scorer
(MidSurfNet and the learned baselines). Shapes use ``N`` faces, ``P = N (N - 1) / 2``
unordered pairs and ``E`` undirected face-adjacency edges.

Pair order
----------
Pairs are the upper triangle in row-major order, ``pair_index = np.triu_indices(N, 1)``
stacked as ``[P, 2]`` with ``i < j``; :func:`pair_index` builds it and
:func:`pair_position` maps ``(i, j)`` to its row. Every pair quantity is invariant to
exchanging ``i`` and ``j`` by construction.

Channels (named slices, never magic indices)
--------------------------------------------
``criteria`` [P, 4]: ``CRIT_DIST`` = d_ij / L, ``CRIT_NORMAL`` = n_ij (normal cosine),
``CRIT_OVERLAP_MIN`` = min(o_ij, o_ji), ``CRIT_OVERLAP_MAX`` = max(o_ij, o_ji).

``shape`` [P, 10]: ``SHAPE_CMP`` = seven exchange-invariant comparisons (``SHAPE_NAMES``),
``SHAPE_AVAIL`` = three 0/1 availability indicators (surface, outer boundary, inner
loops); ``AVAIL_SURFACE``, ``AVAIL_OUTER``, ``AVAIL_INNER`` index single columns.

``eta`` [P, 4]: ``ETA_NAMES`` = graph distance, neighbour overlap, route coverage,
degree balance.

``gauge`` [P, 3] (feature version 4, not in the paper): ``GAUGE_NAMES`` = min and max
opposing-ray coverage, ray gauge ``t_ij / L``.

Topology: ``node_attr`` [N, F] (column names in ``node_attr_names``), ``edge_index``
[2, 2E] (both directions), ``edge_attr`` [2E, 4] (convexity one-hot concave / smooth /
convex, dihedral angle / pi), ``dist`` [N, N] all-pairs shortest-path hop distances on
the face-adjacency graph with sentinel ``N`` across components (0 on the diagonal).
The all-shortest-route set ``P_ij = {k not in {i, j} : D_ik + D_kj = D_ij}`` is *not*
stored (it would take N^3 memory); :func:`route_mask` computes it for a chunk of pairs
from ``dist`` when a model pools over it. Cross-component pairs (``D_ij = N``) and
adjacent pairs have empty route sets.
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from midsurf_lib.errors import MidSurfError

__all__ = [
    "PairFeatures",
    "pair_index",
    "pair_position",
    "route_mask",
    "CRIT_DIST",
    "CRIT_NORMAL",
    "CRIT_OVERLAP_MIN",
    "CRIT_OVERLAP_MAX",
    "CRITERIA_NAMES",
    "SHAPE_CMP",
    "SHAPE_AVAIL",
    "SHAPE_NAMES",
    "AVAIL_SURFACE",
    "AVAIL_OUTER",
    "AVAIL_INNER",
    "ETA_NAMES",
    "GAUGE_NAMES",
    "ETA_GRAPH_DISTANCE",
    "EDGE_ATTR_NAMES",
]

CRITERIA_NAMES = ("dist_over_L", "normal_cos", "overlap_min", "overlap_max")
CRIT_DIST, CRIT_NORMAL, CRIT_OVERLAP_MIN, CRIT_OVERLAP_MAX = 0, 1, 2, 3
GAUGE_NAMES = ("opposing_min", "opposing_max", "gauge_over_L")
#: Columns of ``PairFeatures.labeller`` (feature version 5): the wall labeller's reading of
#: each pair (:func:`midsurf_lib.features.labeller.pair_measurements`).
LABELLER_NAMES = ("proposed", "candidate", "f_min", "f_max", "thin", "backing", "t_over_L", "closing")

SHAPE_NAMES = (
    "gauss_pos_cmp",
    "gauss_neg_cmp",
    "outer_boundary_cmp",
    "edge_corner_cmp",
    "inner_loop_cmp",
    "inner_count_cmp",
    "relative_area",
    "avail_surface",
    "avail_outer",
    "avail_inner",
)
SHAPE_CMP = slice(0, 7)
SHAPE_AVAIL = slice(7, 10)
AVAIL_SURFACE, AVAIL_OUTER, AVAIL_INNER = 7, 8, 9

ETA_NAMES = ("graph_distance", "neighbour_overlap", "route_coverage", "degree_balance")
ETA_GRAPH_DISTANCE = 0
EDGE_ATTR_NAMES = ("concave", "smooth", "convex", "dihedral_over_pi")


def pair_index(n: int) -> np.ndarray:
    """Unordered pairs of ``n`` faces, ``[P, 2]`` with ``i < j``, row-major.

    >>> pair_index(3).tolist()
    [[0, 1], [0, 2], [1, 2]]
    """
    i, j = np.triu_indices(n, 1)
    return np.stack([i, j], axis=1).astype(np.int64)


def pair_position(i, j, n: int):
    """Row of pair ``(i, j)`` (either order) in :func:`pair_index` ``(n)``.

    >>> int(pair_position(2, 1, 3))
    2
    """
    i, j = np.minimum(i, j), np.maximum(i, j)
    return i * n - i * (i + 1) // 2 + (j - i - 1)


def route_mask(dist: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """All-shortest-route membership for a chunk of pairs.

    Parameters
    ----------
    dist : int array [N, N]
        Shortest-path distances with sentinel ``N`` across components.
    pairs : int array [C, 2]

    Returns
    -------
    bool array [C, N]
        ``mask[c, k]`` is True when face ``k`` (not an endpoint) lies on some shortest
        route between the two faces of pair ``c``. Empty for cross-component pairs.
    """
    n = dist.shape[0]
    i, j = pairs[:, 0], pairs[:, 1]
    dij = dist[i, j]
    mask = (dist[i] + dist[j]) == dij[:, None]
    mask &= (dij < n)[:, None]
    rows = np.arange(len(pairs))
    mask[rows, i] = False
    mask[rows, j] = False
    return mask


@dataclass(frozen=True, eq=False)
class PairFeatures:
    """All features of one model (see the module docstring for shapes and channels).

    Attributes
    ----------
    name : str
    n_faces : int
    diag : float
        Bounding-box diagonal ``L`` used to normalise distances.
    criteria : float32 [P, 4]
    shape : float32 [P, 10]
    eta : float32 [P, 4]
    node_attr : float32 [N, F]
    node_attr_names : tuple of str, length F
    edge_index : int64 [2, 2E]
    edge_attr : float32 [2E, 4]
    dist : int32 [N, N]
    overlap : float32 [N, N]
        Directional overlaps ``o_ij`` (row i: fraction of f_i whose inward ray first
        meets f_j); kept for inspection and the rule-based baselines.
    min_dist : float32 [N, N]
        Symmetric minimum face distance in model units (mm), for the baselines.
    config_key : str
        Hash of the feature configuration that produced the bundle.
    face_width : float32 [N] or None
        Face widths ``w = 2 A / P`` in model units
        (:func:`~midsurf_lib.features.shape.face_widths`); bundles of feature version 1
        lack them (``None``). Scorers that compare a pair's distance with its faces'
        extent (``ScorerConfig.use_aspect``) need them.
    patch_width : float32 [N] or None
        Widths ``2 A / P`` of each face's smooth patch (faces joined by tangent edges,
        :func:`~midsurf_lib.features.shape.patch_widths`), model units; ``None`` in
        bundles older than feature version 3. ``ScorerConfig.use_patch`` needs them.
    gauge : float32 [P, 3] or None
        Per pair ``[min(f_ij, f_ji), max(f_ij, f_ji), t_ij / L]``: the area fractions of
        each face whose inward rays exit through the other *opposing* it (exit normal
        within ``FeatureConfig.gauge_angle_deg`` of the ray) and the ray gauge ``t``, the
        area-weighted median length of those rays (the wall thickness between the two
        faces; the pair distance where no opposing ray is exchanged);
        :func:`~midsurf_lib.features.criteria.criteria_matrices`. ``None`` before feature
        version 4. ``ScorerConfig.use_gauge`` needs it.
    labeller : float32 [P, 8] or None
        The wall labeller's reading of every pair (``LABELLER_NAMES``; feature version 5,
        :func:`midsurf_lib.features.labeller.pair_measurements`): whether it proposes the
        pair, whether the pair is a candidate at all, its coverages, thinness and backing
        tests as ``r / (1 + r)`` (0.5 at the limit), its thickness over the diagonal and
        whether a face of it closes a larger wall. ``ScorerConfig.use_labeller`` needs it.
    """

    name: str
    n_faces: int
    diag: float
    criteria: np.ndarray
    shape: np.ndarray
    eta: np.ndarray
    node_attr: np.ndarray
    node_attr_names: tuple
    edge_index: np.ndarray
    edge_attr: np.ndarray
    dist: np.ndarray
    overlap: np.ndarray
    min_dist: np.ndarray
    config_key: str = ""
    face_width: np.ndarray | None = None
    patch_width: np.ndarray | None = None
    gauge: np.ndarray | None = None
    labeller: np.ndarray | None = None

    def __post_init__(self):
        self.validate()

    @property
    def n_pairs(self) -> int:
        return self.n_faces * (self.n_faces - 1) // 2

    @property
    def pair_index(self) -> np.ndarray:
        return pair_index(self.n_faces)

    def validate(self) -> None:
        """Check shapes and finiteness; raise :class:`MidSurfError` naming the array."""
        n, p = self.n_faces, self.n_pairs
        expect = {
            "criteria": (p, 4),
            "shape": (p, 10),
            "eta": (p, 4),
            "dist": (n, n),
            "overlap": (n, n),
            "min_dist": (n, n),
        }
        for key, shp in expect.items():
            arr = getattr(self, key)
            if arr.shape != shp:
                raise MidSurfError(f"{self.name}: features '{key}' has shape {arr.shape}, expected {shp}")
        if self.node_attr.ndim != 2 or self.node_attr.shape[0] != n:
            raise MidSurfError(f"{self.name}: node_attr has shape {self.node_attr.shape}, expected ({n}, F)")
        if len(self.node_attr_names) != self.node_attr.shape[1]:
            raise MidSurfError(f"{self.name}: node_attr_names does not match node_attr columns")
        if self.edge_index.ndim != 2 or self.edge_index.shape[0] != 2:
            raise MidSurfError(f"{self.name}: edge_index must be [2, 2E]")
        if self.edge_attr.shape != (self.edge_index.shape[1], len(EDGE_ATTR_NAMES)):
            raise MidSurfError(f"{self.name}: edge_attr has shape {self.edge_attr.shape}")
        if self.edge_index.size and (self.edge_index.min() < 0 or self.edge_index.max() >= n):
            raise MidSurfError(f"{self.name}: edge_index holds a face id out of range 0..{n - 1}")
        for key in ("face_width", "patch_width"):
            arr = getattr(self, key)
            if arr is None:
                continue
            if arr.shape != (n,):
                raise MidSurfError(f"{self.name}: features '{key}' has shape {arr.shape}, expected ({n},)")
            if arr.size and float(np.nanmin(arr)) < 0:
                raise MidSurfError(f"{self.name}: features '{key}' holds a negative width")
        if self.gauge is not None and self.gauge.shape != (p, 3):
            raise MidSurfError(f"{self.name}: features 'gauge' has shape {self.gauge.shape}, expected {(p, 3)}")
        if self.labeller is not None and self.labeller.shape != (p, len(LABELLER_NAMES)):
            raise MidSurfError(f"{self.name}: features 'labeller' has shape {self.labeller.shape}, expected {(p, len(LABELLER_NAMES))}")
        for key in ("criteria", "shape", "eta", "node_attr", "edge_attr", "overlap", "min_dist", "face_width", "patch_width",
                    "gauge", "labeller"):  # fmt: skip
            arr = getattr(self, key)
            if arr is None:
                continue
            if not np.all(np.isfinite(arr)):
                bad = int((~np.isfinite(arr)).sum())
                raise MidSurfError(f"{self.name}: features '{key}' contain {bad} NaN/inf value(s)")

    # ------------------------------------------------------------------ persistence
    def to_bytes(self) -> bytes:
        """Serialise to ``.npz`` bytes (no pickle)."""
        arrays = {f.name: getattr(self, f.name) for f in fields(self) if isinstance(getattr(self, f.name), np.ndarray)}
        meta = {
            "name": self.name,
            "n_faces": self.n_faces,
            "diag": self.diag,
            "node_attr_names": list(self.node_attr_names),
            "config_key": self.config_key,
        }
        buf = io.BytesIO()
        np.savez_compressed(buf, __meta__=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8), **arrays)
        return buf.getvalue()

    def save(self, path: str | Path) -> Path:
        """Write atomically to ``path`` (``.npz``)."""
        from midsurf_lib.io import write_bytes

        return write_bytes(path, self.to_bytes())

    @classmethod
    def load(cls, path: str | Path) -> "PairFeatures":
        """Read a bundle written by :meth:`save` (``allow_pickle=False``).

        Raises
        ------
        MidSurfError
            For any file that does not decode to a valid bundle: missing, empty,
            truncated, bit-flipped (``BadZipFile``, ``EOFError``, zlib and CRC errors),
            wrong keys or shapes. The cache treats this as a miss and rebuilds the entry.
        """
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(bytes(z["__meta__"]).decode())
                arrays = {k: z[k] for k in z.files if k != "__meta__"}
            meta["node_attr_names"] = tuple(meta["node_attr_names"])
            return cls(**meta, **arrays)
        except MidSurfError as exc:
            raise MidSurfError(f"{path}: not a valid feature bundle ({exc})") from None
        except Exception as exc:  # noqa: BLE001 - every decode failure (zipfile, zlib, EOF, ...) is a bad file
            why = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise MidSurfError(f"{path}: not a readable feature bundle ({type(exc).__name__}: {why})") from None
