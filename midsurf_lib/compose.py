"""Deterministic face-group composition (the paper's Algorithm 1).

Given support relations (unordered face pairs), build their undirected graph, take each
connected component, and two-colour it by breadth-first search. A component with a
same-colour conflict is *non-bipartite*: it is reported separately and yields no group.
Faces touched by no relation are lateral (unassigned).

The output is canonical, so it does not depend on face numbering order inside the
input, on edge order, or on traversal order: each group is stored as two sorted tuples
``(A, B)`` with ``min(A) < min(B)``, groups are sorted by their smallest face id, and
non-bipartite components are sorted tuples sorted likewise.

>>> c = compose([(0, 1), (0, 2), (3, 4)])
>>> c.groups
(((0,), (1, 2)), ((3,), (4,)))
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Iterable

import numpy as np

__all__ = ["Composition", "compose", "groups_equal", "side_labels"]


@dataclass(frozen=True)
class Composition:
    """Result of :func:`compose`.

    Attributes
    ----------
    groups : tuple of (tuple[int, ...], tuple[int, ...])
        Opposing face groups ``(A_k, B_k)`` (canonical order, see the module docstring).
    non_bipartite : tuple of tuple[int, ...]
        Faces of each component that could not be two-coloured (composition failures).
    """

    groups: tuple
    non_bipartite: tuple

    @property
    def grouped_faces(self) -> frozenset:
        """Faces that belong to some valid group."""
        return frozenset(f for a, b in self.groups for f in (*a, *b))

    def lateral_faces(self, n_faces: int) -> tuple:
        """Faces of a model with ``n_faces`` faces in no group and no bad component."""
        used = self.grouped_faces | {f for comp in self.non_bipartite for f in comp}
        return tuple(i for i in range(n_faces) if i not in used)

    @property
    def is_valid(self) -> bool:
        """True when no non-bipartite component appeared."""
        return not self.non_bipartite

    def group_of(self) -> dict:
        """Map face id -> (group index, side 0 or 1) for faces in valid groups."""
        out = {}
        for k, (a, b) in enumerate(self.groups):
            out.update({f: (k, 0) for f in a})
            out.update({f: (k, 1) for f in b})
        return out

    def to_json(self) -> dict:
        """Plain-JSON form (lists of ints)."""
        return {
            "groups": [[list(a), list(b)] for a, b in self.groups],
            "non_bipartite": [list(c) for c in self.non_bipartite],
        }


def _edge_list(edges) -> list[tuple[int, int]]:
    arr = np.asarray(list(edges) if not isinstance(edges, np.ndarray) else edges, dtype=np.int64)
    if arr.size == 0:
        return []
    arr = arr.reshape(-1, 2)
    return [(int(a), int(b)) for a, b in arr if a != b]


def compose(edges: Iterable | np.ndarray) -> Composition:
    """Compose support relations into opposing face groups (Algorithm 1).

    Parameters
    ----------
    edges
        Support relations, an iterable of ``(i, j)`` or an int array ``[E, 2]``.
        Self pairs are ignored; duplicates and both orientations are harmless.

    Returns
    -------
    Composition
        Valid two-coloured groups and non-bipartite components.

    Examples
    --------
    A chain of relations is one group with two sides; an odd cycle cannot be two-coloured
    and is reported as a non-bipartite component instead:

    >>> c = compose([(0, 1), (1, 2), (2, 3)])
    >>> c.groups, c.non_bipartite
    ((((0, 2), (1, 3)),), ())
    >>> compose([(0, 1), (1, 2), (2, 0)]).non_bipartite
    ((0, 1, 2),)
    """
    adj: dict[int, set[int]] = {}
    for a, b in _edge_list(edges):
        adj.setdefault(a, set()).add(b)
        adj.setdefault(b, set()).add(a)
    colour: dict[int, int] = {}
    groups, bad = [], []
    for seed in sorted(adj):
        if seed in colour:
            continue
        colour[seed] = 1
        queue = deque([seed])
        side_a, side_b, valid = [], [], True
        while queue:
            u = queue.popleft()
            (side_a if colour[u] == 1 else side_b).append(u)
            for w in sorted(adj[u]):
                if w not in colour:
                    colour[w] = -colour[u]
                    queue.append(w)
                elif colour[w] == colour[u]:
                    valid = False
        if valid:
            a, b = tuple(sorted(side_a)), tuple(sorted(side_b))
            groups.append((a, b) if a[0] < b[0] else (b, a))
        else:
            bad.append(tuple(sorted(side_a + side_b)))
    groups.sort(key=lambda g: g[0][0])
    bad.sort(key=lambda c: c[0])
    return Composition(groups=tuple(groups), non_bipartite=tuple(bad))


def groups_equal(a: Composition, b: Composition) -> bool:
    """True when two compositions have the same groups (sides up to exchange) and bad sets."""
    return a.groups == b.groups and a.non_bipartite == b.non_bipartite


def side_labels(comp: Composition, n_faces: int) -> np.ndarray:
    """Per-face labels ``[N, 2]``: group index (-1 lateral, -2 non-bipartite) and side."""
    out = np.full((n_faces, 2), -1, dtype=np.int64)
    for f, (k, s) in comp.group_of().items():
        out[f] = (k, s)
    for comp_faces in comp.non_bipartite:
        out[list(comp_faces)] = (-2, -1)
    return out
