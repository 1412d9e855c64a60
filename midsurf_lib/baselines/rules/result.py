"""``RuleResult``: what every rule pipeline returns, and its groups in canonical form."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from midsurf_lib.compose import Composition

__all__ = ["RuleResult", "canonical_groups", "to_composition"]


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
