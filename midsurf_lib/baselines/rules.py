"""Rule-based face-pairing pipelines: classical criteria, MidSurfer-style, Woo-style.

Each pipeline is a *complete* pipeline, as in the paper's Sec. 6.4.1: it decides which
unordered face pairs are support relations **and** assembles them into opposing face
groups with its own greedy, order-dependent merge. Those groupings are deliberately not
produced by :func:`midsurf_lib.compose.compose`: that rule-based grouping depends on
processing order and thresholds while the deterministic composition does not is the
grouping-stability comparison of the paper (Fig. QS_FP-e). :func:`grouping_outcomes`
runs a pipeline over several orders and threshold settings and counts the distinct
groupings it returns.

Common interface
----------------
Every pipeline has a frozen config dataclass and is called as
``run(model, features, config) -> RuleResult`` (:func:`run` dispatches on the config
type). A :class:`RuleResult` holds

- ``edges`` [K, 2] (``i < j``, sorted): the pairs that pass the pipeline's pair tests,
  its pair-level prediction (what precision / recall / F1 are computed on);
- ``accepted`` [K]: which of those the greedy merge accepted into a group;
- ``groups``: the pipeline's own grouping, in creation order; :func:`to_composition`
  turns it into the canonical form of :class:`~midsurf_lib.compose.Composition`;
- ``scores`` [N, N] or ``None``: a symmetric soft score, ``>= 0.5`` exactly for the pairs
  in ``edges`` (diagonal 0);
- ``seconds``: wall time of the pipeline (features excluded); ``failed`` / ``reason``
  when the pipeline gave up (Woo-style splitter failure or explosion); ``info``: the
  pipeline's intermediate numbers (detected thickness, per-stage counts, cells).

The pipelines read only :class:`~midsurf_lib.features.bundle.PairFeatures` arrays
(``min_dist`` in mm, directional ``overlap``, the normal-cosine column of ``criteria``,
hop distances ``dist``), the model's face areas and adjacency, and, for the Woo-style
splitter only, ``Model.shape``.

Criteria (paper Sec. 3.2)
-------------------------
With ``d_ij`` the minimum face distance, ``n_ij`` the normal cosine and ``o_ij`` the
directional overlap, a pair passes the classical tests when::

    d_ij <= t_wall,    180 - angle(nu_i, nu_j) <= tau_n  (i.e. n_ij <= -cos tau_n),
    min(o_ij, o_ji) >= tau_o.

Greedy merge (:func:`greedy_merge`)
-----------------------------------
Pairs are processed in a given order (``"distance"``: ascending ``d_ij``; ``"id"``: pair
index order; ``"reverse-id"``; ``"overlap"``: descending min overlap; ``"random"`` or
``"random:SEED"``). A pair ``(i, j)`` with both faces free opens a new group ``({i}, {j})``;
with one face in group ``k`` the free face joins the opposite side of ``k``; with both in
the same group it is accepted only when they already sit on opposite sides; with the two
faces in different groups it is rejected (``merge="reject"``) or the two groups are
merged with consistent sides (``merge="merge"``). So the result depends on the order.

Limitations by design (they show in the comparison table)
---------------------------------------------------------
- Classical: one global ``t_wall``; the min-overlap test rejects a large face opposed
  by several smaller ones.
- MidSurfer-style: a *single* thickness mode (the dominant peak of the candidate-distance
  histogram); walls of another thickness are missed unless the complementary pass
  recovers them (multi-wall models are unsupported, as in the paper).
- Woo-style: one global constant thickness; variable-thickness walls are missed and the
  splitter can fail or explode; both are recorded as ``failed``.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from midsurf_lib.compose import Composition
from midsurf_lib.errors import MidSurfError
from midsurf_lib.features.bundle import CRIT_NORMAL, PairFeatures

__all__ = [
    "MERGE_RULES",
    "ORDERS",
    "SUPPORTED_CATEGORIES",
    "ClassicalConfig",
    "GroupingOutcome",
    "MidSurferConfig",
    "RuleResult",
    "ThicknessConfig",
    "ThicknessModes",
    "WooConfig",
    "canonical_groups",
    "detect_thickness",
    "greedy_merge",
    "grouping_outcomes",
    "pair_order",
    "run",
    "run_classical",
    "run_midsurfer",
    "run_woo",
    "threshold_grid",
    "to_composition",
]

#: Processing orders understood by :func:`pair_order` (``"random:SEED"`` also works).
ORDERS = ("distance", "id", "reverse-id", "overlap", "random")
#: What the greedy merge does with a pair whose faces lie in two different groups.
MERGE_RULES = ("reject", "merge")
#: Model categories each pipeline is designed for. The pipelines still run on every
#: model; a comparison table marks the other categories as unsupported ("--", as in the
#: paper's Table) while reporting the measured numbers.
SUPPORTED_CATEGORIES = {
    "classical": ("constant", "variable", "multi_wall"),  # one t_wall bounds every wall
    "midsurfer": ("constant", "variable"),  # a single thickness mode
    "woo": ("constant",),  # a single constant thickness
}


# ----------------------------------------------------------------------------- result


@dataclass(frozen=True, eq=False)
class RuleResult:
    """Output of one rule-based pipeline on one model (see the module docstring).

    Attributes
    ----------
    pipeline : str
        ``"classical"``, ``"midsurfer"`` or ``"woo"``.
    name : str
        Model name.
    n_faces : int
    edges : int64 [K, 2]
        Pairs passing the pipeline's tests, ``i < j``, lexicographically sorted.
    accepted : bool [K]
        Rows of ``edges`` the greedy merge put into a group.
    groups : tuple of (tuple[int, ...], tuple[int, ...])
        The pipeline's own grouping in group-creation order, each side sorted.
    scores : float [N, N] or None
        Symmetric soft score in [0, 1], ``>= 0.5`` exactly on ``edges``, diagonal 0.
    seconds : float
        Wall time of the pipeline, features excluded.
    failed : bool
        The pipeline gave up (no pairs then); ``reason`` says why.
    reason : str
    info : dict
        Intermediate numbers (thickness, stage counts, cells, ...).
    config : object
        The config the pipeline ran with.
    """

    pipeline: str
    name: str
    n_faces: int
    edges: np.ndarray
    accepted: np.ndarray
    groups: tuple
    scores: np.ndarray | None
    seconds: float
    failed: bool = False
    reason: str = ""
    info: dict = field(default_factory=dict)
    config: Any = None

    @property
    def accepted_edges(self) -> np.ndarray:
        """The rows of ``edges`` that the merge accepted, ``[K', 2]``."""
        return self.edges[self.accepted]

    def composition(self) -> Composition:
        """The pipeline's own grouping in canonical :class:`Composition` form."""
        return to_composition(self)


def canonical_groups(groups: Iterable) -> tuple:
    """Canonical form of a grouping, the one :class:`~midsurf_lib.compose.Composition` uses.

    Each group becomes two sorted tuples with ``min(A) < min(B)``; groups are sorted by
    their smallest face id. Empty groups (a side without faces) are dropped.

    >>> canonical_groups([({5}, {2, 3}), ([1], [0])])
    (((0,), (1,)), ((2, 3), (5,)))
    """
    out = []
    for a, b in groups:
        a = tuple(sorted(int(f) for f in a))
        b = tuple(sorted(int(f) for f in b))
        if not a or not b:
            continue
        out.append((a, b) if a[0] < b[0] else (b, a))
    out.sort(key=lambda g: g[0][0])
    return tuple(out)


def to_composition(result: RuleResult | Iterable) -> Composition:
    """A :class:`~midsurf_lib.compose.Composition` holding a rule-based grouping.

    Accepts a :class:`RuleResult` or a plain list of ``(A, B)`` groups. The greedy merge
    only ever builds two-sided groups, so ``non_bipartite`` is empty.
    """
    groups = result.groups if isinstance(result, RuleResult) else result
    return Composition(groups=canonical_groups(groups), non_bipartite=())


# ----------------------------------------------------------------------------- configs


def _check_range(owner: str, name: str, value, lo=None, hi=None, lo_open=False) -> None:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise MidSurfError(f"{owner}: {name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise MidSurfError(f"{owner}: {name} must be finite, got {value!r}")
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise MidSurfError(
            f"{owner}: {name} must be {'>' if lo_open else '>='} {lo}, got {value!r}"
        )
    if hi is not None and v > hi:
        raise MidSurfError(f"{owner}: {name} must be <= {hi}, got {value!r}")


def _check_order(owner: str, order) -> None:
    if isinstance(order, str):
        base, _, seed = order.partition(":")
        if base not in ORDERS or (seed and base != "random"):
            raise MidSurfError(
                f"{owner}: unknown order {order!r} (use one of {ORDERS} or 'random:SEED')"
            )
        if seed:
            try:
                int(seed)
            except ValueError:
                raise MidSurfError(
                    f"{owner}: order {order!r}: the seed must be an integer"
                ) from None
    else:
        raise MidSurfError(
            f"{owner}: order must be a string, got {type(order).__name__}"
        )


def _check_merge(owner: str, merge) -> None:
    if merge not in MERGE_RULES:
        raise MidSurfError(
            f"{owner}: unknown merge rule {merge!r} (use one of {MERGE_RULES})"
        )


@dataclass(frozen=True)
class ThicknessConfig:
    """Automatic wall-thickness detection (MidSurfer-style, also used by Woo-style).

    Candidate pairs are non-adjacent pairs at positive distance, not farther apart than
    ``cand_max_rel * L`` (a wall is thin compared with the part), with near-antiparallel
    normals (``cand_tau_n`` degrees) and some overlap (``max(o_ij, o_ji) >= cand_overlap``).
    Their distances go into a histogram with logarithmic bins of relative width
    ``bin_rel``; each mode is the weighted mean distance of a peak bin and its two
    neighbours, peaks taken greedily by weight until a peak holds less than
    ``min_fraction`` of the total.

    Attributes
    ----------
    cand_tau_n : float
        Degrees.
    cand_overlap : float
    cand_max_rel : float
    bin_rel : float
    weight : {"area", "count"}
        ``"area"`` weights a pair by its opposing area ``(o_ij A_i + o_ji A_j) / 2``.
    min_fraction : float
    """

    cand_tau_n: float = 30.0
    cand_overlap: float = 0.1
    cand_max_rel: float = 0.1
    bin_rel: float = 0.05
    weight: str = "area"
    min_fraction: float = 0.05

    def __post_init__(self):
        o = "ThicknessConfig"
        _check_range(o, "cand_tau_n", self.cand_tau_n, 0.0, 90.0)
        _check_range(o, "cand_overlap", self.cand_overlap, 0.0, 1.0)
        _check_range(o, "cand_max_rel", self.cand_max_rel, 0.0, lo_open=True)
        _check_range(o, "bin_rel", self.bin_rel, 0.0, 1.0, lo_open=True)
        _check_range(o, "min_fraction", self.min_fraction, 0.0, 1.0)
        if self.weight not in ("area", "count"):
            raise MidSurfError(
                f"{o}: weight must be 'area' or 'count', got {self.weight!r}"
            )


@dataclass(frozen=True)
class ClassicalConfig:
    """Classical criteria pairing (paper Sec. 3.2) with greedy merging.

    Attributes
    ----------
    t_wall : float or None
        Distance threshold in model units (mm). ``None``: ``t_wall_rel * L``.
    t_wall_rel : float
        Distance threshold relative to the bounding-box diagonal when ``t_wall`` is None.
    tau_n : float
        Normal tolerance in degrees (the paper: typically 10 to 30).
    tau_o : float
        Minimum overlap ``min(o_ij, o_ji)`` (the paper: typically 0.5 to 0.8).
    order : str
        Processing order of the greedy merge (see :func:`pair_order`).
    seed : int
        Seed of ``order="random"``.
    merge : {"reject", "merge"}
        Greedy-merge rule for a pair joining two different groups.
    """

    t_wall: float | None = None
    t_wall_rel: float = 0.05
    tau_n: float = 20.0
    tau_o: float = 0.5
    order: str = "distance"
    seed: int = 0
    merge: str = "reject"

    def __post_init__(self):
        o = "ClassicalConfig"
        if self.t_wall is not None:
            _check_range(o, "t_wall", self.t_wall, 0.0, lo_open=True)
        _check_range(o, "t_wall_rel", self.t_wall_rel, 0.0, lo_open=True)
        _check_range(o, "tau_n", self.tau_n, 0.0, 90.0)
        _check_range(o, "tau_o", self.tau_o, 0.0, 1.0)
        _check_order(o, self.order)
        _check_merge(o, self.merge)


@dataclass(frozen=True)
class MidSurferConfig:
    """MidSurfer-style pipeline: thickness detection, hierarchical filter, complement.

    Attributes
    ----------
    thickness : ThicknessConfig
    mode_rank : int
        Which detected thickness mode to use (0: the dominant one). The pipeline uses a
        single mode by design; other ranks exist for the grouping-stability study.
    tol : float
        Stage 1 keeps ``|d_ij - t| <= tol * t``.
    tau_n : float
        Stage 2 normal tolerance, degrees.
    tau_o : float
        Stage 3 minimum overlap ``min(o_ij, o_ji)``.
    relaxed_tol, relaxed_tau_n, relaxed_tau_o : float
        Complementary pass: ``|d - t| <= relaxed_tol * t``, normal within
        ``relaxed_tau_n`` degrees, ``max(o_ij, o_ji) >= relaxed_tau_o``.
    max_rounds : int
        Complementary passes are repeated until nothing changes or this many rounds.
    order, seed, merge
        As in :class:`ClassicalConfig`.
    """

    thickness: ThicknessConfig = ThicknessConfig()
    mode_rank: int = 0
    tol: float = 0.15
    tau_n: float = 15.0
    tau_o: float = 0.5
    relaxed_tol: float = 0.5
    relaxed_tau_n: float = 35.0
    relaxed_tau_o: float = 0.1
    max_rounds: int = 5
    order: str = "distance"
    seed: int = 0
    merge: str = "reject"

    def __post_init__(self):
        o = "MidSurferConfig"
        if not isinstance(self.thickness, ThicknessConfig):
            raise MidSurfError(f"{o}: thickness must be a ThicknessConfig")
        _check_range(o, "mode_rank", self.mode_rank, 0)
        _check_range(o, "tol", self.tol, 0.0, 1.0)
        _check_range(o, "tau_n", self.tau_n, 0.0, 90.0)
        _check_range(o, "tau_o", self.tau_o, 0.0, 1.0)
        _check_range(o, "relaxed_tol", self.relaxed_tol, 0.0)
        _check_range(o, "relaxed_tau_n", self.relaxed_tau_n, 0.0, 90.0)
        _check_range(o, "relaxed_tau_o", self.relaxed_tau_o, 0.0, 1.0)
        _check_range(o, "max_rounds", self.max_rounds, 0)
        _check_order(o, self.order)
        _check_merge(o, self.merge)


@dataclass(frozen=True)
class WooConfig:
    """Woo-style divide-and-conquer pipeline (see :mod:`midsurf_lib.baselines.woo`).

    Attributes
    ----------
    t_const : float or None
        The constant wall thickness (mm). ``None``: the dominant mode detected by
        :func:`detect_thickness` with ``thickness``.
    thickness : ThicknessConfig
    tol : float
        Within a cell, two face pieces pair when their distance is within ``tol * t``
        of the thickness ...
    tau_n : float
        ... and the faces' normal cosine is within ``tau_n`` degrees of antiparallel ...
    tau_o : float
        ... and the faces see each other: ``max(o_ij, o_ji) >= tau_o`` (a weak
        opposition test; Woo et al. rely on the cells being simple instead).
    tool_size : float
        Half size of the splitting planes, relative to the diagonal ``L``.
    max_tools, max_cells : int
        The pipeline fails (no pairs) with more tool faces / cells than this.
    time_limit_s : float
        The pipeline fails when the split plus the pairing takes longer. The OCCT
        splitter itself cannot be interrupted; ``max_tools`` bounds its size. This is
        the one limit that depends on the machine: the default is generous so that it
        only stops pathological cases, and ``max_tools`` / ``max_cells`` (deterministic)
        are what make explosions fail reproducibly.
    fuzzy : float
        Fuzzy value of the splitter, relative to ``L`` (0: exact).
    order, seed, merge
        As in :class:`ClassicalConfig`.
    """

    t_const: float | None = None
    thickness: ThicknessConfig = ThicknessConfig()
    tol: float = 0.15
    tau_n: float = 15.0
    tau_o: float = 0.05
    tool_size: float = 1.0
    max_tools: int = 64
    max_cells: int = 400
    time_limit_s: float = 300.0
    fuzzy: float = 0.0
    order: str = "distance"
    seed: int = 0
    merge: str = "reject"

    def __post_init__(self):
        o = "WooConfig"
        if self.t_const is not None:
            _check_range(o, "t_const", self.t_const, 0.0, lo_open=True)
        if not isinstance(self.thickness, ThicknessConfig):
            raise MidSurfError(f"{o}: thickness must be a ThicknessConfig")
        _check_range(o, "tol", self.tol, 0.0, 1.0)
        _check_range(o, "tau_n", self.tau_n, 0.0, 90.0)
        _check_range(o, "tau_o", self.tau_o, 0.0, 1.0)
        _check_range(o, "tool_size", self.tool_size, 0.0, lo_open=True)
        _check_range(o, "max_tools", self.max_tools, 0)
        _check_range(o, "max_cells", self.max_cells, 1)
        _check_range(o, "time_limit_s", self.time_limit_s, 0.0, lo_open=True)
        _check_range(o, "fuzzy", self.fuzzy, 0.0)
        _check_order(o, self.order)
        _check_merge(o, self.merge)


# ----------------------------------------------------------------------------- inputs


@dataclass(frozen=True, eq=False)
class _Inputs:
    """The dense matrices every pipeline reads, checked once."""

    n: int
    diag: float
    d: np.ndarray  # [N, N] min distance, mm
    cos: np.ndarray  # [N, N] normal cosine
    o: np.ndarray  # [N, N] directional overlap
    omin: np.ndarray  # [N, N]
    omax: np.ndarray  # [N, N]
    hops: np.ndarray  # [N, N]
    area: np.ndarray  # [N]
    iu: tuple  # triu indices


def _inputs(model, features) -> _Inputs:
    name = getattr(model, "name", "model")
    if not all(hasattr(model, a) for a in ("n_faces", "area", "adj_edges", "diag")):
        raise MidSurfError(
            f"rule-based pipeline: expected a Model, got {type(model).__name__}"
        )
    if not isinstance(features, PairFeatures):
        raise MidSurfError(
            f"{name}: features must be a PairFeatures bundle, got {type(features).__name__}"
        )
    n = int(model.n_faces)
    if features.n_faces != n:
        raise MidSurfError(
            f"{name}: feature bundle '{features.name}' has {features.n_faces} faces but the model has {n}; "
            "they belong to different models"
        )
    p = n * (n - 1) // 2
    arrays = {
        "min_dist": (features.min_dist, (n, n)),
        "overlap": (features.overlap, (n, n)),
        "dist": (features.dist, (n, n)),
        "criteria": (features.criteria, (p, 4)),
    }
    for key, (arr, shp) in arrays.items():
        arr = np.asarray(arr)
        if arr.shape != shp:
            raise MidSurfError(
                f"{name}: features '{key}' has shape {arr.shape}, expected {shp}"
            )
        if not np.all(np.isfinite(arr)):
            bad = int((~np.isfinite(arr)).sum())
            raise MidSurfError(
                f"{name}: features '{key}' contain {bad} NaN/inf value(s)"
            )
    if np.any(np.asarray(features.min_dist) < 0):
        raise MidSurfError(f"{name}: features 'min_dist' hold negative distances")
    o_arr = np.asarray(features.overlap)
    if np.any(o_arr < -1e-6) or np.any(o_arr > 1 + 1e-6):
        raise MidSurfError(f"{name}: features 'overlap' hold values outside [0, 1]")
    area = np.asarray(model.area, dtype=float)
    if area.shape != (n,) or not np.all(np.isfinite(area)):
        raise MidSurfError(f"{name}: model face areas are missing or not finite")
    iu = np.triu_indices(n, 1)
    d = np.asarray(features.min_dist, dtype=float)
    d = 0.5 * (d + d.T)
    cos = np.zeros((n, n))
    cos[iu] = features.criteria[:, CRIT_NORMAL]
    cos = cos + cos.T
    o = np.asarray(features.overlap, dtype=float)
    return _Inputs(
        n=n,
        diag=float(model.diag),
        d=d,
        cos=cos,
        o=o,
        omin=np.minimum(o, o.T),
        omax=np.maximum(o, o.T),
        hops=np.asarray(features.dist),
        area=area,
        iu=iu,
    )


def _adjacency_lists(model, n: int) -> list[set]:
    adj = [set() for _ in range(n)]
    for a, b in np.asarray(model.adj_edges, dtype=np.int64).reshape(-1, 2):
        if a != b:
            adj[int(a)].add(int(b))
            adj[int(b)].add(int(a))
    return adj


def _antiparallel(cos: np.ndarray, tau_n_deg: float) -> np.ndarray:
    """``180 - angle <= tau_n``, i.e. ``cos <= -cos(tau_n)`` (with a tiny slack)."""
    return cos <= -math.cos(math.radians(tau_n_deg)) + 1e-9


# ----------------------------------------------------------------------- thickness


@dataclass(frozen=True, eq=False)
class ThicknessModes:
    """Detected wall-thickness modes of one model.

    Attributes
    ----------
    values : float [M]
        Mode thicknesses (mm), strongest first.
    weights : float [M]
        Fraction of the total candidate weight each mode holds.
    distances, candidate_weights : float [C]
        The candidate pair distances and weights the histogram was built from.
    pairs : int [C, 2]
        The candidate pairs.
    bin_edges : float [B + 1]
    histogram : float [B]
    """

    values: np.ndarray
    weights: np.ndarray
    distances: np.ndarray
    candidate_weights: np.ndarray
    pairs: np.ndarray
    bin_edges: np.ndarray
    histogram: np.ndarray

    @property
    def dominant(self) -> float | None:
        """The strongest mode, or None when there was no candidate pair."""
        return float(self.values[0]) if len(self.values) else None


def _detect(x: _Inputs, cfg: ThicknessConfig) -> ThicknessModes:
    i, j = x.iu
    d = x.d[i, j]
    eps = 1e-9 * max(x.diag, 1e-300)
    cand = (
        (d > eps)
        & (d <= cfg.cand_max_rel * x.diag)
        & (x.hops[i, j] != 1)
        & _antiparallel(x.cos[i, j], cfg.cand_tau_n)
        & (x.omax[i, j] >= cfg.cand_overlap)
    )
    ci, cj, cd = i[cand], j[cand], d[cand]
    if cfg.weight == "area":
        w = 0.5 * (x.o[ci, cj] * x.area[ci] + x.o[cj, ci] * x.area[cj])
    else:
        w = np.ones(len(cd))
    pairs = np.stack([ci, cj], axis=1).astype(np.int64)
    empty = np.zeros(0)
    if len(cd) == 0 or w.sum() <= 0:
        return ThicknessModes(empty, empty, cd, w, pairs, empty, empty)
    step = math.log1p(cfg.bin_rel)
    lo, hi = math.log(cd.min()), math.log(cd.max())
    nb = max(1, math.floor((hi - lo) / step) + 1)
    edges = np.exp(lo + step * np.arange(nb + 1))
    k = np.clip(((np.log(cd) - lo) / step).astype(np.int64), 0, nb - 1)
    hist = np.bincount(k, weights=w, minlength=nb).astype(float)
    total = float(hist.sum())
    left = hist.copy()
    values, weights = [], []
    while left.max() > 0:
        b = int(np.argmax(left))  # first maximum: deterministic
        if left[b] < cfg.min_fraction * total and values:
            break
        sel = (k >= b - 1) & (k <= b + 1) & (left[np.clip(k, 0, nb - 1)] > 0)
        values.append(float(np.average(cd[sel], weights=w[sel])))
        weights.append(float(w[sel].sum() / total))
        left[max(b - 1, 0) : b + 2] = 0.0
    return ThicknessModes(
        np.array(values), np.array(weights), cd, w, pairs, edges, hist
    )


def detect_thickness(
    model, features: PairFeatures, config: ThicknessConfig = ThicknessConfig()
) -> ThicknessModes:
    """Wall-thickness modes from the histogram of candidate pair distances.

    See :class:`ThicknessConfig` for the candidates and the histogram. The dominant
    mode is MidSurfer's automatic thickness; the others are what a single-mode pipeline
    cannot represent (multi-wall models).
    """
    return _detect(_inputs(model, features), config)


# ----------------------------------------------------------------------- greedy merge


def pair_order(
    order: str,
    pairs: np.ndarray,
    d: np.ndarray | None = None,
    omin: np.ndarray | None = None,
    seed: int = 0,
) -> np.ndarray:
    """Processing order of candidate pairs, as indices into ``pairs``.

    Parameters
    ----------
    order : str
        ``"distance"`` (ascending ``d``, ties by pair), ``"id"`` (by ``(i, j)``),
        ``"reverse-id"``, ``"overlap"`` (descending ``omin``, ties by pair),
        ``"random"`` (seeded by ``seed``) or ``"random:SEED"``.
    pairs : int [K, 2]
    d, omin : float [K], optional
        Per-pair distance / min overlap (needed by the orders that use them).
    seed : int
    """
    _check_order("pair_order", order)
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    k = len(pairs)
    base, _, s = order.partition(":")
    by_id = np.lexsort((pairs[:, 1], pairs[:, 0])) if k else np.zeros(0, dtype=np.int64)
    if base == "id":
        return by_id
    if base == "reverse-id":
        return by_id[::-1].copy()
    if base == "distance":
        if d is None:
            raise MidSurfError("pair_order: order 'distance' needs the pair distances")
        return np.lexsort((pairs[:, 1], pairs[:, 0], np.asarray(d)))
    if base == "overlap":
        if omin is None:
            raise MidSurfError("pair_order: order 'overlap' needs the pair overlaps")
        return np.lexsort((pairs[:, 1], pairs[:, 0], -np.asarray(omin)))
    rng = np.random.default_rng(int(s) if s else int(seed))
    return by_id[rng.permutation(k)]


def greedy_merge(
    pairs: np.ndarray,
    n_faces: int,
    merge: str = "reject",
    groups: Sequence | None = None,
):
    """Greedily merge ordered candidate pairs into opposing face groups.

    Parameters
    ----------
    pairs : int [K, 2]
        Candidate pairs *in processing order*.
    n_faces : int
    merge : {"reject", "merge"}
        What to do with a pair whose faces already lie in two different groups.
    groups : sequence of (A, B), optional
        Groups to start from (their faces are then "used").

    Returns
    -------
    accepted : bool [K]
        Which pairs were accepted (in the given order).
    groups : list of (tuple, tuple)
        The groups, in creation order, each side sorted.

    Examples
    --------
    The last pair of a chain joins two groups: rejected, or merged with ``"merge"``.

    >>> acc, g = greedy_merge([(0, 1), (2, 3), (1, 2)], 4)
    >>> acc.tolist(), g
    ([True, True, False], [((0,), (1,)), ((2,), (3,))])
    >>> greedy_merge([(0, 1), (2, 3), (1, 2)], 4, merge="merge")[1]
    [((0, 2), (1, 3))]
    """
    _check_merge("greedy_merge", merge)
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    if len(pairs) and (pairs.min() < 0 or pairs.max() >= n_faces):
        raise MidSurfError(
            f"greedy_merge: a pair holds a face id outside 0..{n_faces - 1}"
        )
    gid = np.full(n_faces, -1, dtype=np.int64)
    side = np.zeros(n_faces, dtype=np.int64)
    members: list[
        list[set]
    ] = []  # members[k] = [side 0 set, side 1 set]; empty when absorbed
    for a, b in groups or ():
        k = len(members)
        members.append([set(), set()])
        for s_, faces in enumerate((a, b)):
            for f in faces:
                f = int(f)
                if gid[f] >= 0:
                    raise MidSurfError(
                        f"greedy_merge: face {f} appears in two initial groups"
                    )
                gid[f], side[f] = k, s_
                members[k][s_].add(f)
    accepted = np.zeros(len(pairs), dtype=bool)
    for r, (i, j) in enumerate(pairs.tolist()):
        if i == j:
            continue
        gi, gj = gid[i], gid[j]
        if gi < 0 and gj < 0:
            k = len(members)
            members.append([{i}, {j}])
            gid[i], side[i], gid[j], side[j] = k, 0, k, 1
        elif gi >= 0 and gj < 0:
            gid[j], side[j] = gi, 1 - side[i]
            members[gi][side[j]].add(j)
        elif gj >= 0 and gi < 0:
            gid[i], side[i] = gj, 1 - side[j]
            members[gj][side[i]].add(i)
        elif gi == gj:
            if side[i] == side[j]:
                continue  # same side of one group: a conflict
        elif merge == "reject":
            continue
        else:  # absorb the later group into the earlier one with consistent sides
            keep, drop = (gi, gj) if gi < gj else (gj, gi)
            flip = side[i] == side[j]
            for s_ in (0, 1):
                for f in members[drop][s_]:
                    ns = 1 - s_ if flip else s_
                    gid[f], side[f] = keep, ns
                    members[keep][ns].add(f)
            members[drop] = [set(), set()]
        accepted[r] = True
    out = [(tuple(sorted(m[0])), tuple(sorted(m[1]))) for m in members if m[0] or m[1]]
    return accepted, out


# ----------------------------------------------------------------------- helpers


def _margin_score(
    x: _Inputs, d_margin: np.ndarray, tau_n: float, o_margin: np.ndarray
) -> np.ndarray:
    """Soft symmetric score ``0.5 + 0.5 * clip(min margin, -1, 1)``; diagonal 0."""
    c = math.cos(math.radians(tau_n))
    m_n = (-x.cos - c) / max(1.0 - c, 1e-12)
    m = np.minimum(np.minimum(d_margin, m_n), o_margin)
    s = 0.5 + 0.5 * np.clip(m, -1.0, 1.0)
    s = 0.5 * (s + s.T)
    np.fill_diagonal(s, 0.0)
    return s


def _merge(x: _Inputs, pairs, order_cfg):
    """Sort and deduplicate ``pairs``, greedy-merge them in the configured order."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    if len(pairs):
        pairs = np.unique(np.sort(pairs, axis=1), axis=0)
    d = x.d[pairs[:, 0], pairs[:, 1]] if len(pairs) else np.zeros(0)
    om = x.omin[pairs[:, 0], pairs[:, 1]] if len(pairs) else np.zeros(0)
    perm = pair_order(order_cfg.order, pairs, d, om, order_cfg.seed)
    acc_perm, groups = greedy_merge(pairs[perm], x.n, order_cfg.merge)
    accepted = np.zeros(len(pairs), dtype=bool)
    accepted[perm] = acc_perm
    return pairs, accepted, groups, perm


def _pack(
    pipeline,
    model,
    x,
    pairs,
    accepted,
    groups,
    t0,
    scores,
    info,
    config,
    failed=False,
    reason="",
):
    return RuleResult(
        pipeline=pipeline,
        name=getattr(model, "name", ""),
        n_faces=x.n,
        edges=pairs,
        accepted=accepted,
        groups=tuple(groups),
        scores=scores,
        seconds=time.perf_counter() - t0,
        failed=failed,
        reason=reason,
        info=dict(info or {}),
        config=config,
    )


# ----------------------------------------------------------------------- classical


def run_classical(
    model, features: PairFeatures, config: ClassicalConfig = ClassicalConfig()
) -> RuleResult:
    """Classical criteria pairing (distance, normal, min overlap) with a greedy merge.

    Parameters
    ----------
    model : Model
    features : PairFeatures
        The model's feature bundle.
    config : ClassicalConfig

    Returns
    -------
    RuleResult
        ``info`` holds ``t_wall`` (mm) and the number of pairs passing each test.
    """
    t0 = time.perf_counter()
    x = _inputs(model, features)
    t_wall = (
        float(config.t_wall)
        if config.t_wall is not None
        else config.t_wall_rel * x.diag
    )
    i, j = x.iu
    pass_d = x.d[i, j] <= t_wall
    pass_n = _antiparallel(x.cos[i, j], config.tau_n)
    pass_o = x.omin[i, j] >= config.tau_o
    ok = pass_d & pass_n & pass_o
    pairs = np.stack([i[ok], j[ok]], axis=1)
    pairs, accepted, groups, _ = _merge(x, pairs, config)
    scores = _margin_score(
        x,
        1.0 - x.d / t_wall,
        config.tau_n,
        (x.omin - config.tau_o) / max(1.0 - config.tau_o, 1e-12),
    )
    info = {
        "t_wall": t_wall,
        "n_pass_distance": int(pass_d.sum()),
        "n_pass_normal": int(pass_n.sum()),
        "n_pass_overlap": int(pass_o.sum()),
        "n_pairs": int(ok.sum()),
        "n_rejected_by_merge": int((~accepted).sum()),
    }
    return _pack(
        "classical", model, x, pairs, accepted, groups, t0, scores, info, config
    )


# ----------------------------------------------------------------------- MidSurfer


def run_midsurfer(
    model, features: PairFeatures, config: MidSurferConfig = MidSurferConfig()
) -> RuleResult:
    """MidSurfer-style pipeline (paper Sec. 6.4.1, after Ye et al.).

    1. *Automatic thickness*: the ``mode_rank``-th mode (default: the dominant one) of
       :func:`detect_thickness`.
    2. *Hierarchical filtering*: distance ``|d - t| <= tol t``, then normal
       (``tau_n``), then min overlap (``tau_o``); survivors are greedily merged.
    3. *Adjacency-guided complementary pairing*: a face ``u`` still in no group that is
       adjacent (one B-Rep edge) to faces of exactly one side ``S`` of group ``k`` is
       paired with the faces ``v`` of the opposite side of ``k`` (and with free faces
       adjacent only to that opposite side) that pass the relaxed thresholds; ``u``
       joins side ``S`` and a free ``v`` the other side. Repeated until stable.

    ``info`` holds the modes, the thickness used, per-stage counts and the complementary
    pairs. Only one thickness is ever used: walls of another thickness are missed unless
    a complementary pass happens to reach them (the documented multi-wall limitation).
    """
    t0 = time.perf_counter()
    x = _inputs(model, features)
    modes = _detect(x, config.thickness)
    info: dict = {
        "thickness_modes": modes.values.tolist(),
        "mode_weights": modes.weights.tolist(),
    }
    if config.mode_rank >= len(modes.values):
        info["thickness"] = None
        info["note"] = (
            "no thickness mode"
            if not len(modes.values)
            else f"only {len(modes.values)} thickness mode(s)"
        )
        empty = np.zeros((0, 2), dtype=np.int64)
        scores = np.zeros((x.n, x.n))
        return _pack(
            "midsurfer",
            model,
            x,
            empty,
            np.zeros(0, dtype=bool),
            [],
            t0,
            scores,
            info,
            config,
        )
    t = float(modes.values[config.mode_rank])
    info["thickness"] = t
    i, j = x.iu
    s1 = np.abs(x.d[i, j] - t) <= config.tol * t
    s2 = s1 & _antiparallel(x.cos[i, j], config.tau_n)
    s3 = s2 & (x.omin[i, j] >= config.tau_o)
    info.update(
        n_stage_distance=int(s1.sum()),
        n_stage_normal=int(s2.sum()),
        n_stage_overlap=int(s3.sum()),
    )
    strict = np.stack([i[s3], j[s3]], axis=1)
    strict, strict_acc, groups, _ = _merge(x, strict, config)

    # -- adjacency-guided complementary pairing
    relaxed = (
        (np.abs(x.d - t) <= config.relaxed_tol * t)
        & _antiparallel(x.cos, config.relaxed_tau_n)
        & (x.omax >= config.relaxed_tau_o)
    )
    np.fill_diagonal(relaxed, False)
    adj = _adjacency_lists(model, x.n)
    gid = np.full(x.n, -1, dtype=np.int64)
    side = np.zeros(x.n, dtype=np.int64)
    members = [[set(a), set(b)] for a, b in groups]
    for k, (a, b) in enumerate(groups):
        gid[list(a)], side[list(a)] = k, 0
        gid[list(b)], side[list(b)] = k, 1
    comp_pairs: list[tuple[int, int]] = []
    for _ in range(config.max_rounds):
        changed = False
        for u in range(x.n):
            if gid[u] >= 0:
                continue
            touch = {(int(gid[w]), int(side[w])) for w in adj[u] if gid[w] >= 0}
            ks = {k for k, _ in touch}
            if len(ks) != 1 or len(touch) != 1:
                continue  # adjacent to no group, to several, or to both sides: ambiguous
            ((k, s_),) = touch
            other = members[k][1 - s_]
            cands = set(other)
            # free faces adjacent only to the opposite side of k
            for w in other:
                for v in adj[w]:
                    if gid[v] < 0 and v != u:
                        tv = {
                            (int(gid[z]), int(side[z])) for z in adj[v] if gid[z] >= 0
                        }
                        if tv == {(k, 1 - s_)}:
                            cands.add(v)
            hits = sorted(v for v in cands if relaxed[u, v])
            if not hits:
                continue
            gid[u], side[u] = k, s_
            members[k][s_].add(u)
            for v in hits:
                if gid[v] < 0:
                    gid[v], side[v] = k, 1 - s_
                    members[k][1 - s_].add(v)
                comp_pairs.append((min(u, v), max(u, v)))
            changed = True
        if not changed:
            break
    comp = np.array(sorted(set(comp_pairs)), dtype=np.int64).reshape(-1, 2)
    info["n_complementary"] = len(comp)
    info["complementary_pairs"] = comp.tolist()
    pairs = np.concatenate([strict, comp]) if len(comp) else strict
    acc = (
        np.concatenate([strict_acc, np.ones(len(comp), dtype=bool)])
        if len(comp)
        else strict_acc
    )
    order = (
        np.lexsort((pairs[:, 1], pairs[:, 0]))
        if len(pairs)
        else np.zeros(0, dtype=np.int64)
    )
    pairs, acc = pairs[order], acc[order]
    groups_out = [
        (tuple(sorted(m[0])), tuple(sorted(m[1]))) for m in members if m[0] or m[1]
    ]
    scores = _margin_score(
        x,
        1.0 - np.abs(x.d - t) / max(config.tol * t, 1e-300),
        config.tau_n,
        (x.omin - config.tau_o) / max(1.0 - config.tau_o, 1e-12),
    )
    if len(comp):
        scores[comp[:, 0], comp[:, 1]] = np.maximum(scores[comp[:, 0], comp[:, 1]], 0.5)
        scores[comp[:, 1], comp[:, 0]] = scores[comp[:, 0], comp[:, 1]]
    return _pack(
        "midsurfer", model, x, pairs, acc, groups_out, t0, scores, info, config
    )


# ----------------------------------------------------------------------- Woo


def _woo_pairs(model, x: _Inputs, config: WooConfig, t0: float):
    """Split, pair within cells; ``(pairs [K, 2], info, failed, reason)`` (no merge)."""
    from midsurf_lib.baselines import woo

    info: dict = {}
    if config.t_const is not None:
        t = float(config.t_const)
    else:
        modes = _detect(x, config.thickness)
        info["thickness_modes"] = modes.values.tolist()
        t = modes.dominant
    info["thickness"] = t
    empty = np.zeros((0, 2), dtype=np.int64)
    if t is None:
        info["note"] = "no thickness mode"
        return empty, info, False, ""
    deadline = t0 + config.time_limit_s
    try:
        cells = woo.split_cells(model, config, deadline=deadline)
        info.update(
            n_tools=cells.n_tools,
            n_unextended=cells.n_skipped,
            n_cells=len(cells.cells),
            split_seconds=cells.seconds,
        )
        allowed = (
            _antiparallel(x.cos, config.tau_n)
            & (x.omax >= config.tau_o)
            & (x.d <= t * (1.0 + config.tol) + 1e-9 * x.diag)
        )
        found = woo.pair_cells(
            cells, t, config.tol, allowed, face_dist=x.d, deadline=deadline
        )
    except woo.WooFailure as exc:
        info["failure"] = str(exc)
        return empty, info, True, str(exc)
    pairs = np.array(sorted(found), dtype=np.int64).reshape(-1, 2)
    info["n_pairs"] = len(pairs)
    return pairs, info, False, ""


def run_woo(
    model,
    features: PairFeatures,
    config: WooConfig = WooConfig(),
    _cache: dict | None = None,
) -> RuleResult:
    """Woo-style divide-and-conquer pipeline (paper Sec. 6.4.1, after Woo et al. 2014).

    The solid is split into cells at its concave edges (OCCT ``BRepAlgoAPI_Splitter``
    with the extended surfaces of the faces meeting at concave edges as tools, see
    :func:`midsurf_lib.baselines.woo.split_cells`); within each cell, two face pieces
    coming from different original faces pair when their distance is within
    ``tol * t`` of the single constant thickness ``t``, their faces' normals are
    antiparallel within ``tau_n`` and they see each other (``tau_o``). Pairs are mapped
    back to the original face ids and greedily merged. A splitter failure, too many
    tools or cells, or the time limit gives ``failed=True`` and no pairs.

    Surfaces that cannot be extended (B-splines are kept within their own parameter
    bounds) cut little or nothing; ``info`` reports the tools and cells.
    """
    t0 = time.perf_counter()
    x = _inputs(model, features)
    key = replace(config, order="id", seed=0, merge="reject")
    if _cache is not None and key in _cache:
        pairs, info, failed, reason = _cache[key]
        info = dict(info, cached=True)
    else:
        pairs, info, failed, reason = _woo_pairs(model, x, config, t0)
        if _cache is not None:
            _cache[key] = (pairs, info, failed, reason)
    if failed or not len(pairs):
        return _pack(
            "woo",
            model,
            x,
            pairs,
            np.zeros(len(pairs), dtype=bool),
            [],
            t0,
            None,
            info,
            config,
            failed=failed,
            reason=reason,
        )
    pairs, accepted, groups, _ = _merge(x, pairs, config)
    return _pack("woo", model, x, pairs, accepted, groups, t0, None, info, config)


# ----------------------------------------------------------------------- dispatch


_RUNNERS = {
    ClassicalConfig: run_classical,
    MidSurferConfig: run_midsurfer,
    WooConfig: run_woo,
}


def run(model, features: PairFeatures, config=None) -> RuleResult:
    """Run the rule-based pipeline that ``config``'s type names (default: classical).

    ``run(model, features, MidSurferConfig(tol=0.1))`` runs the MidSurfer-style
    pipeline; ``ClassicalConfig`` and ``WooConfig`` select the other two.
    """
    config = ClassicalConfig() if config is None else config
    runner = _RUNNERS.get(type(config))
    if runner is None:
        raise MidSurfError(
            f"run: unknown pipeline config {type(config).__name__} (use one of {[c.__name__ for c in _RUNNERS]})"
        )
    return runner(model, features, config)


# ----------------------------------------------------------------------- stability


@dataclass(frozen=True)
class GroupingOutcome:
    """One distinct grouping found by :func:`grouping_outcomes`.

    Attributes
    ----------
    groups : tuple
        Canonical grouping (see :func:`canonical_groups`); empty for failed runs.
    count : int
        How many (setting, order) runs gave it.
    failed : bool
        The runs failed (Woo-style splitter); ``groups`` is then empty.
    runs : tuple of (str, str, dict)
        ``(pipeline, order, settings)`` of every run that gave it; ``settings`` holds the
        config fields that differ from the pipeline's defaults.
    """

    groups: tuple
    count: int
    failed: bool
    runs: tuple

    def composition(self) -> Composition:
        return Composition(groups=self.groups, non_bipartite=())


def _settings(cfg) -> dict:
    default = type(cfg)()
    return {
        f.name: getattr(cfg, f.name)
        for f in fields(cfg)
        if f.name not in ("order", "seed")
        and getattr(cfg, f.name) != getattr(default, f.name)
    }


def threshold_grid(**values) -> list[ClassicalConfig]:
    """Classical configs over the product of the given field values.

    >>> [ (c.t_wall, c.tau_o) for c in threshold_grid(t_wall=(2.5, 4.0), tau_o=(0.5,)) ]
    [(2.5, 0.5), (4.0, 0.5)]
    """
    names = sorted(values)
    known = {f.name for f in fields(ClassicalConfig)}
    for n in names:
        if n not in known:
            raise MidSurfError(f"threshold_grid: ClassicalConfig has no field {n!r}")
    return [
        ClassicalConfig(**dict(zip(names, combo)))
        for combo in itertools.product(*(tuple(values[n]) for n in names))
    ]


def grouping_outcomes(
    model,
    features: PairFeatures,
    orders: Sequence[str] = (
        "distance",
        "id",
        "reverse-id",
        "overlap",
        "random:0",
        "random:1",
        "random:2",
    ),
    threshold_grid: Sequence | None = None,
) -> list[GroupingOutcome]:
    """Distinct groupings a rule-based pipeline gives one part over orders and settings.

    Parameters
    ----------
    model : Model
    features : PairFeatures
    orders : sequence of str
        Processing orders (see :func:`pair_order`).
    threshold_grid : sequence of configs or dicts, optional
        Pipeline settings: :class:`ClassicalConfig`, :class:`MidSurferConfig` or
        :class:`WooConfig` instances, or dicts of :class:`ClassicalConfig` overrides.
        Default: ``[ClassicalConfig()]``.

    Returns
    -------
    list of GroupingOutcome
        Sorted by decreasing count, then by grouping (deterministic).
    """
    grid = [ClassicalConfig()] if threshold_grid is None else list(threshold_grid)
    if not grid or not orders:
        raise MidSurfError(
            "grouping_outcomes: needs at least one order and one setting"
        )
    tally: dict = {}
    woo_cache: dict = {}  # the split and cell pairing do not depend on the order
    for cfg in grid:
        if isinstance(cfg, Mapping):
            cfg = ClassicalConfig(**cfg)
        if type(cfg) not in _RUNNERS:
            raise MidSurfError(f"grouping_outcomes: unknown setting {cfg!r}")
        for order in orders:
            if isinstance(cfg, WooConfig):
                r = run_woo(
                    model, features, replace(cfg, order=order), _cache=woo_cache
                )
            else:
                r = run(model, features, replace(cfg, order=order))
            key = (r.failed, canonical_groups(r.groups))
            tally.setdefault(key, []).append((r.pipeline, order, _settings(cfg)))
    out = [
        GroupingOutcome(groups=g, count=len(runs), failed=f, runs=tuple(runs))
        for (f, g), runs in tally.items()
    ]
    out.sort(key=lambda o: (-o.count, o.failed, o.groups))
    return out
