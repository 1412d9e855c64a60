"""Local refinement of a shell mesh: marked triangles split in four, the mesh kept conforming.

Where a solid lump is tied to a shell (:mod:`midsurf_lib.fea.mixed`), each tied node
follows the whole triangle it is tied to, so the shell is held over at least one element
across even where the lump touches it along a narrow band (a 3 mm rod on a plate meshed
at 3 mm holds a 3 mm band, not the rod's contact). The model is then too stiff by an
amount that shrinks with the element size there. :func:`refine` splits the triangles
that carry ties and nothing else.

Red-green refinement: a marked triangle is split into four at its edge midpoints; a
triangle with two or three split edges is marked too (repeated until none is left); a
triangle with one split edge is bisected from the opposite corner, so no node hangs.
Edges shared by more than two triangles (wall junctions) get one midpoint for all of them.
New nodes lie on the straight edges, so a curved wall keeps its chord approximation.

Examples
--------
>>> import numpy as np
>>> from midsurf_lib.fea.shell import ShellMesh
>>> square = ShellMesh(nodes=np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]),
...                    triangles=np.array([[0, 1, 2], [0, 2, 3]]), thickness=np.array([1.0, 1.0]))
>>> fine, parent = refine(square, np.array([True, False]))
>>> fine.n_triangles, parent.tolist()  # four children, and the neighbour bisected
(6, [0, 0, 0, 0, 1, 1])
>>> bool(np.isclose(fine.areas_mm2().sum(), 1.0))
True
"""

from __future__ import annotations

import numpy as np

from midsurf_lib.errors import MidSurfError
from midsurf_lib.fea.shell import ShellMesh

__all__ = ["edge_keys", "refine"]


def edge_keys(shell: ShellMesh) -> np.ndarray:
    """Key ``i * n_nodes + j`` (``i < j``) of each triangle's edges; column ``k`` is the
    edge opposite corner ``k``.

    Shapes:
        -> [m, 3] int.
    """
    tri = shell.triangles
    edges = np.sort(np.stack([tri[:, [1, 2]], tri[:, [2, 0]], tri[:, [0, 1]]], axis=1), axis=2)  # [m, 3, 2]
    return edges[..., 0] * shell.n_nodes + edges[..., 1]


def _closure(keys: np.ndarray, marked: np.ndarray) -> np.ndarray:
    """Marked triangles plus every triangle that would have two or more split edges."""
    marked = marked.copy()
    while True:
        split = np.isin(keys, keys[marked]).sum(axis=1)
        more = ~marked & (split >= 2)
        if not more.any():
            return marked
        marked |= more


def refine(shell: ShellMesh, marked: np.ndarray) -> tuple[ShellMesh, np.ndarray]:
    """Split the marked triangles in four and bisect their neighbours (red-green).

    Args:
        shell: the mesh (mm).
        marked: which triangles to split.

    Returns:
        ``(fine, parent)``: the refined mesh (the old nodes first, in their order, then
        one node per split edge) and, for each of its triangles, the triangle it came
        from. Thickness is inherited; orientation is kept.

    Shapes:
        marked: [m] bool -> fine with m' >= m triangles, parent [m'].

    Raises:
        MidSurfError: a mask of the wrong shape.
    """
    marked = np.asarray(marked, dtype=bool)
    if marked.shape != (shell.n_triangles,):
        raise MidSurfError(f"refine: the mask has shape {marked.shape}, expected ({shell.n_triangles},)")
    keys = edge_keys(shell)
    red = _closure(keys, marked)
    split_keys = np.unique(keys[red])
    n = shell.n_nodes
    nodes = np.concatenate([shell.nodes, 0.5 * (shell.nodes[split_keys // n] + shell.nodes[split_keys % n])])
    split = np.isin(keys, split_keys)
    mid = n + np.searchsorted(split_keys, keys)  # the midpoint of the edge opposite each corner (where split)
    tri = shell.triangles
    children: list[tuple[np.ndarray, tuple]] = []
    a, b, c = tri[red].T
    ma, mb, mc = mid[red].T
    children += [(np.flatnonzero(red), ch) for ch in ((a, mc, mb), (mc, b, ma), (mb, ma, c), (ma, mb, mc))]
    for k in range(3):  # one split edge, opposite corner k: bisect from that corner
        green = np.flatnonzero(~red & split[:, k])
        a, b, c = tri[green, k], tri[green, (k + 1) % 3], tri[green, (k + 2) % 3]
        children += [(green, (a, b, mid[green, k])), (green, (a, mid[green, k], c))]
    plain = np.flatnonzero(~split.any(axis=1))
    children.append((plain, tuple(tri[plain].T)))
    parent = np.concatenate([p for p, _ in children])
    triangles = np.concatenate([np.stack(ch, axis=1) for _, ch in children])
    return ShellMesh(nodes=nodes, triangles=triangles, thickness=shell.thickness[parent]), parent
