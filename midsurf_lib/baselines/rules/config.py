"""The frozen configs of the rule pipelines (thickness detection, classical, MidSurfer-style, Woo-style)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from midsurf_lib.errors import MidSurfError

__all__ = [
    "ClassicalConfig",
    "MERGE_RULES",
    "MidSurferConfig",
    "ORDERS",
    "SUPPORTED_CATEGORIES",
    "ThicknessConfig",
    "WooConfig",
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
    """Woo-style divide-and-conquer pipeline (see :mod:`midsurf_lib.baselines.rules.woo`).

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
