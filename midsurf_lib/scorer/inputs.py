"""What MidSurfNet reads and returns: ``ScorerInput`` (tensors of one model) and ``ScorerOutput``."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import torch
from torch import Tensor

from midsurf_lib.errors import MidSurfError
from midsurf_lib.features.bundle import PairFeatures
from midsurf_lib.scorer.config import GAUGE_COLUMNS, LABELLER_COLUMNS, ScorerConfig

__all__ = ["ScorerInput", "ScorerOutput", "as_input", "pair_aspect", "pair_gauge"]

_WIDTH_SOURCE = {"face_width": "face widths (feature version 1)", "patch_width": "smooth-patch widths (feature version < 3)"}


def pair_aspect(f: PairFeatures, widths: str = "face_width") -> np.ndarray:
    """``[P, 2]`` aspect of every pair: ``d / (d + w_min)`` and ``d / (d + w_max)``.

    ``d`` is the pair distance (``criteria[:, CRIT_DIST] * diag``), ``w_min`` / ``w_max``
    the smaller / larger face width ``2A/P`` (``PairFeatures.face_width``; with
    ``widths="patch_width"`` the widths of the faces' smooth patches instead). Both lie in
    ``[0, 1)``: near 0 for a wall (thin against its faces), 0.5 where the pair is as thick
    as its narrower face is wide (a ledge strip, a rib top against the plate below).

    >>> import numpy as np
    >>> from types import SimpleNamespace as NS
    >>> f = NS(criteria=np.array([[0.02, -1, 1, 1]]), diag=100.0, face_width=np.array([2.0, 50.0]),
    ...        pair_index=np.array([[0, 1]]))
    >>> pair_aspect(f).round(3).tolist()
    [[0.5, 0.038]]
    """
    from midsurf_lib.features.bundle import CRIT_DIST

    if widths not in _WIDTH_SOURCE:
        raise MidSurfError(f"pair_aspect: widths must be one of {sorted(_WIDTH_SOURCE)}, got {widths!r}")
    if getattr(f, widths, None) is None:
        raise MidSurfError(f"{getattr(f, 'name', 'features')}: no {_WIDTH_SOURCE[widths]}")
    d = np.asarray(f.criteria, np.float64)[:, CRIT_DIST] * float(f.diag)
    return np.stack(_over_widths(d, f, widths), axis=1)


def _over_widths(d: np.ndarray, f, widths: str) -> list:
    """``[d / (d + w_min), d / (d + w_max)]`` of every pair over the ``widths`` of its two faces."""
    i, j = np.asarray(f.pair_index).T
    w = np.asarray(getattr(f, widths), np.float64)
    return [d / np.maximum(d + side, 1e-12) for side in (np.minimum(w[i], w[j]), np.maximum(w[i], w[j]))]


def pair_gauge(f: PairFeatures) -> np.ndarray:
    """``[P, 7]`` ray-gauge inputs of every pair (``ScorerConfig.use_gauge``).

    Columns: ``min(f_ij, f_ji)``, ``max(f_ij, f_ji)`` (opposing-ray coverages), ``t / L``
    (ray gauge over the part's diagonal), then ``t / (t + w_min)``, ``t / (t + w_max)``
    over the face widths and the same over the smooth-patch widths
    (``PairFeatures.gauge``, ``face_width``, ``patch_width``). Like :func:`pair_aspect`
    but with the wall thickness measured through the material instead of the closest
    distance.

    >>> import numpy as np
    >>> from types import SimpleNamespace as NS
    >>> f = NS(gauge=np.array([[0.9, 1.0, 0.02]]), diag=100.0, face_width=np.array([2.0, 50.0]),
    ...        patch_width=np.array([8.0, 50.0]), pair_index=np.array([[0, 1]]))
    >>> pair_gauge(f).round(3).tolist()
    [[0.9, 1.0, 0.02, 0.5, 0.038, 0.2, 0.038]]
    """
    for key, what in (("gauge", "ray gauge (feature version < 4)"), ("face_width", _WIDTH_SOURCE["face_width"]),
                      ("patch_width", _WIDTH_SOURCE["patch_width"])):  # fmt: skip
        if getattr(f, key, None) is None:
            raise MidSurfError(f"{getattr(f, 'name', 'features')}: no {what}")
    g = np.asarray(f.gauge, np.float64)
    t = g[:, 2] * float(f.diag)
    out = np.stack([g[:, 0], g[:, 1], g[:, 2], *_over_widths(t, f, "face_width"), *_over_widths(t, f, "patch_width")], axis=1)
    assert out.shape[1] == GAUGE_COLUMNS
    return out


def _check_finite(name: str, key: str, t: Tensor) -> None:
    if t.numel() and not bool(torch.isfinite(t).all()):
        bad = int((~torch.isfinite(t)).sum())
        raise MidSurfError(f"{name}: scorer input '{key}' contains {bad} NaN/inf value(s)")


@dataclass(frozen=True, eq=False)
class ScorerInput:
    """Torch view of one model's features (what :meth:`MidSurfNet.forward` reads).

    Shapes: ``criteria [P, 4]``, ``shape [P, 10]``, ``eta [P, 4]``, ``node_attr [N, F]``,
    ``edge_index [2, 2E]``, ``edge_attr [2E, 4]``, ``dist [N, N]`` (int32, sentinel N).
    """

    name: str
    n_faces: int
    criteria: Tensor
    shape: Tensor
    eta: Tensor
    node_attr: Tensor
    edge_index: Tensor
    edge_attr: Tensor
    dist: Tensor
    #: ``[P, 2]`` pair aspect ``d / (d + w_min), d / (d + w_max)`` (:func:`pair_aspect`),
    #: ``None`` when the bundle has no face widths (feature version 1).
    aspect: Tensor | None = None
    #: ``[P, 2]`` the same over the faces' smooth-patch widths
    #: (``pair_aspect(f, "patch_width")``), ``None`` before feature version 3.
    patch_aspect: Tensor | None = None
    #: ``[P, 7]`` ray-gauge inputs (:func:`pair_gauge`), ``None`` before feature version 4.
    gauge: Tensor | None = None
    #: ``[P, 8]`` the wall labeller's reading (``PairFeatures.labeller``), ``None`` before
    #: feature version 5.
    labeller: Tensor | None = None
    #: Per-input structures that depend only on the graph and the block plan (index
    #: tensors, route-set structure, finiteness check), filled lazily by the scorer. Not
    #: an init field, so ``replace`` / :meth:`to` start with an empty cache.
    cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def n_pairs(self) -> int:
        return self.n_faces * (self.n_faces - 1) // 2

    @classmethod
    def from_features(cls, f: PairFeatures) -> ScorerInput:
        """Convert a bundle (float32 / int64 / int32 tensors; arrays that already have the
        right dtype are shared, not copied)."""
        def flt(a):
            return torch.as_tensor(np.ascontiguousarray(a, dtype=np.float32))

        return cls(
            name=f.name,
            n_faces=int(f.n_faces),
            criteria=flt(f.criteria),
            shape=flt(f.shape),
            eta=flt(f.eta),
            node_attr=flt(f.node_attr),
            edge_index=torch.as_tensor(np.asarray(f.edge_index, dtype=np.int64)).reshape(2, -1),
            edge_attr=flt(f.edge_attr).reshape(-1, f.edge_attr.shape[-1] if f.edge_attr.ndim == 2 else 4),
            dist=torch.as_tensor(np.asarray(f.dist, dtype=np.int32)),
            aspect=None if f.face_width is None else flt(pair_aspect(f)),
            patch_aspect=None if getattr(f, "patch_width", None) is None else flt(pair_aspect(f, "patch_width")),
            gauge=None if getattr(f, "gauge", None) is None or f.patch_width is None else flt(pair_gauge(f)),
            labeller=None if getattr(f, "labeller", None) is None else flt(f.labeller),
        )

    def to(self, device) -> ScorerInput:
        """The same input on another torch device."""
        keys = ("criteria", "shape", "eta", "node_attr", "edge_index", "edge_attr", "dist", *_EXTRA)
        return replace(self, **{k: getattr(self, k).to(device) for k in keys if getattr(self, k) is not None})

    def validate(self, cfg: ScorerConfig) -> None:
        """Finite values and shapes matching ``cfg``; raise :class:`MidSurfError`."""
        n, p = self.n_faces, self.n_pairs
        for key, shp in (("criteria", (p, 4)), ("shape", (p, 10)), ("eta", (p, 4)), ("dist", (n, n))):
            t = getattr(self, key)
            if tuple(t.shape) != shp:
                raise MidSurfError(f"{self.name}: scorer input '{key}' has shape {tuple(t.shape)}, expected {shp}")
        if cfg.topology_stream and tuple(self.node_attr.shape) != (n, cfg.node_attr_dim):
            raise MidSurfError(
                f"{self.name}: node_attr has shape {tuple(self.node_attr.shape)}, "
                f"the scorer expects ({n}, {cfg.node_attr_dim})"
            )
        for key, (flag, cols, what, source) in _EXTRA.items():
            t = getattr(self, key)
            if not getattr(cfg, flag):
                continue
            if t is None:
                raise MidSurfError(
                    f"{self.name}: the scorer reads the {what} ({flag}), but the features have "
                    f"no {source}; recompute them (clear the feature cache)"
                )
            if tuple(t.shape) != (p, cols):
                raise MidSurfError(f"{self.name}: scorer input '{key}' has shape {tuple(t.shape)}, expected {(p, cols)}")
        if self.edge_attr.shape[0] != self.edge_index.shape[1] or self.edge_attr.shape[-1] != cfg.edge_attr_dim:
            raise MidSurfError(f"{self.name}: edge_attr has shape {tuple(self.edge_attr.shape)}")
        # finiteness is checked once per tensor state: the stamp holds each tensor's
        # identity, storage and in-place version counter, so a modified tensor is rechecked
        keys = ("criteria", "shape", "eta", "node_attr", "edge_attr")
        keys += tuple(k for k in _EXTRA if getattr(self, k) is not None)
        stamp = tuple((id(t), t.data_ptr(), t._version) for t in (getattr(self, k) for k in keys))
        if self.cache.get("finite") == stamp:
            return
        for key in keys:
            _check_finite(self.name, key, getattr(self, key))
        self.cache["finite"] = stamp


#: The variants' optional pair inputs: ``key: (config flag, columns, what, missing source)``.
_EXTRA = {
    "aspect": ("use_aspect", 2, "pair distance over face width", _WIDTH_SOURCE["face_width"]),
    "patch_aspect": ("use_patch", 2, "pair distance over smooth-patch width", _WIDTH_SOURCE["patch_width"]),
    "gauge": ("use_gauge", GAUGE_COLUMNS, "ray gauge", "ray gauge (feature version < 4)"),
    "labeller": ("use_labeller", LABELLER_COLUMNS, "labeller's reading", "labeller columns (feature version < 5)"),
}


def as_input(data) -> ScorerInput:
    """Accept a :class:`PairFeatures` or a :class:`ScorerInput`."""
    if isinstance(data, ScorerInput):
        return data
    if isinstance(data, PairFeatures):
        return ScorerInput.from_features(data)
    raise MidSurfError(f"scorer input must be PairFeatures or ScorerInput, got {type(data).__name__}")


@dataclass
class ScorerOutput:
    """All per-pair quantities ``[P]`` (``None`` where an ablation removes the term).

    ``s`` fused logit; ``g`` geometry logit :math:`\\hat g`; ``u`` topology logit; ``a`` raw
    shape logit; ``v`` shape availability (0/1); ``b`` criterion baseline; ``r`` bounded
    shape correction; ``omega`` gate weight; ``rho`` topology-conditioning signal.
    """

    s: Tensor
    g: Tensor | None = None
    u: Tensor | None = None
    a: Tensor | None = None
    v: Tensor | None = None
    b: Tensor | None = None
    r: Tensor | None = None
    omega: Tensor | None = None
    rho: Tensor | None = None
