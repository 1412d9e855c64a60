"""Shell with solid lumps: the material a mid-surface leaves out, meshed as tetrahedra and tied on.

A mid-surface shell models the walls. Bosses, blocks, lugs and flanges that the grouping
left lateral carry mass and stiffness the shell does not have. A *mixed* model keeps
them: a tetrahedral mesh of the whole part is split by the shell's slabs
(:func:`lateral_tets`: a tetrahedron whose centroid lies within half the local wall
thickness of the mid-surface is the shell's; the rest is *lateral material*), the lateral
tetrahedra are assembled as P2 solid elements (:func:`~midsurf_lib.fea.solid.assemble_solid`),
and every solid node on the cut (shared with a removed tetrahedron) is tied to the nearest
shell triangle by the rigid-offset constraint of shell-to-solid coupling,

    u(p) = sum_i N_i(q) (u_i + theta_i x (p - q)),

with ``q`` the closest point of the triangle to ``p`` and ``N_i`` its barycentric weights
(:func:`tie_matrix`). The constraint is eliminated (master-slave), so the model's dofs
are the shell's plus the lumps' free nodes, and its free-free modes are solved like the
shell's (:func:`mixed_modes`). The first part of the mode vector is the shell's, so the
MAC comparison with a solid reference is the shell's (:mod:`midsurf_lib.fea.compare`).

Given the walls (a label per triangle), patches narrower than ``NARROW_WIDTH`` times
their thickness (:func:`narrow_patches`: rings, rims and stubs that a grouping paired
across both of their short sides) are left out of the shell first, so that their
material is a lump too. Then the triangles that carry ties are split in four, twice by
default (:func:`refine_at_ties`, ``TIE_REFINE``), since a tied node holds its whole
triangle: on an element-wide band the model is too stiff wherever a lump touches the
shell along a narrower one.

Units: millimetres in, SI inside (as in :mod:`midsurf_lib.fea.shell`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from midsurf_lib.errors import MidSurfError
from midsurf_lib.fea.config import STEEL, FEAConfig, Material, mm_to_m
from midsurf_lib.fea.modal import ModalResult, count_components, modal_result
from midsurf_lib.fea.refine import edge_keys, refine
from midsurf_lib.fea.shell import SHELL_DOF, AssembledShell, ShellMesh, assemble_shell
from midsurf_lib.fea.solid import SolidModel, TetMesh, assemble_solid

__all__ = ["SLAB_SLACK", "NARROW_WIDTH", "BEND_SHARE", "TIE_REFINE", "MixedModel", "closest_on_triangles", "narrow_patches",
           "lateral_tets", "refine_at_ties", "tie_matrix", "assemble_mixed", "mixed_modes"]  # fmt: skip

#: A tetrahedron belongs to a wall when its centroid lies within ``(1 + SLAB_SLACK) t / 2``
#: of the wall's mid-surface (the slack absorbs the mid-surface's offset error and the
#: linear mesh's chord error on curved walls).
SLAB_SLACK = 0.15
#: A wall patch whose widest point is less than ``NARROW_WIDTH`` times its thickness
#: across is a rod, a rim or a stub, not a plate (a 3 x 3 mm ring modelled by two
#: crossed shell strips is far stiffer than the ring): given the walls, the mixed model
#: leaves such patches to the lumps (:func:`narrow_patches`).
NARROW_WIDTH = 3.0
#: ... unless it continues its neighbours smoothly (normals within ``SMOOTH_JOIN_DEG``)
#: along at least ``BEND_SHARE`` of its boundary: a sheet-metal bend is narrow too, but a
#: plate's continuation, not a rod.
BEND_SHARE = 0.5
SMOOTH_JOIN_DEG = 20.0
#: Times the shell triangles that carry ties are split in four (:func:`refine_at_ties`):
#: a tied node follows its whole triangle, so the shell is held over an element's width
#: even where a lump touches it along a narrower band, and the model is too stiff by an
#: amount that shrinks with the element size there.
TIE_REFINE = 2
#: Nearest triangle centroids searched per point.
_K_NEAREST = 24


def closest_on_triangles(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Barycentric weights of the closest point of each triangle to each point, row by row.

    Args:
        p: query points; a, b, c: triangle corners (same unit).

    Returns:
        ``w`` with ``q = w0 a + w1 b + w2 c`` the closest point of triangle ``(a, b, c)``
        to ``p`` (weights >= 0, summing to 1).

    Shapes:
        p, a, b, c: [m, 3] -> [m, 3].

    >>> a, b, c = (np.array([x, x]) for x in ([0.0, 0, 0], [1.0, 0, 0], [0.0, 1, 0]))
    >>> w = closest_on_triangles(np.array([[0.2, 0.2, 1.0], [2.0, 0, 0]]), a, b, c)
    >>> np.round(w, 3).tolist()
    [[0.6, 0.2, 0.2], [0.0, 1.0, 0.0]]
    """
    e1, e2, d = b - a, c - a, p - a
    g11, g12, g22 = (np.einsum("mk,mk->m", x, y) for x, y in ((e1, e1), (e1, e2), (e2, e2)))
    r1, r2 = np.einsum("mk,mk->m", d, e1), np.einsum("mk,mk->m", d, e2)
    det = np.maximum(g11 * g22 - g12 * g12, 1e-300)
    s = (g22 * r1 - g12 * r2) / det
    t = (g11 * r2 - g12 * r1) / det
    w = np.stack([1.0 - s - t, s, t], axis=1)
    outside = (s < 0) | (t < 0) | (s + t > 1)
    if outside.any():
        k = np.flatnonzero(outside)
        corners = (a[k], b[k], c[k])
        best = np.full(len(k), np.inf)
        wk = np.zeros((len(k), 3))
        for i, j in ((0, 1), (1, 2), (2, 0)):  # closest point on each edge, keep the nearest
            seg = corners[j] - corners[i]
            u = np.clip(np.einsum("mk,mk->m", p[k] - corners[i], seg) / np.maximum(np.einsum("mk,mk->m", seg, seg), 1e-300), 0, 1)
            dist = np.linalg.norm(p[k] - corners[i] - u[:, None] * seg, axis=1)
            better = dist < best
            best = np.where(better, dist, best)
            cand = np.zeros((len(k), 3))
            cand[:, i], cand[:, j] = 1.0 - u, u
            wk[better] = cand[better]
        w[k] = wk
    return w


def _nearest_triangle(shell: ShellMesh, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each point: the nearest shell triangle (among the ``_K_NEAREST`` nearest by
    centroid), the barycentric weights of its closest point and the distance [mm].

    Shapes:
        points: [p, 3] -> tri [p], w [p, 3], dist [p].
    """
    v = shell.nodes[shell.triangles]  # [m, 3, 3]
    k = min(_K_NEAREST, shell.n_triangles)
    _, cand = cKDTree(v.mean(axis=1)).query(points, k=k)
    cand = np.asarray(cand).reshape(len(points), k)
    best_tri = cand[:, 0].copy()
    best_w = np.zeros((len(points), 3))
    best = np.full(len(points), np.inf)
    for j in range(k):  # one candidate column at a time keeps the temporaries at [p, 3]
        tri = cand[:, j]
        w = closest_on_triangles(points, v[tri, 0], v[tri, 1], v[tri, 2])
        dist = np.linalg.norm(points - np.einsum("mi,mik->mk", w, v[tri]), axis=1)
        nearer = dist < best
        best = np.where(nearer, dist, best)
        best_tri[nearer] = tri[nearer]
        best_w[nearer] = w[nearer]
    return best_tri, best_w, best


def _free_edges(shell: ShellMesh) -> np.ndarray:
    """Which edge of each triangle is on the shell's free boundary (one triangle only);
    column ``k`` is the edge opposite corner ``k``.

    Shapes:
        -> [m, 3] bool.
    """
    _, inv, counts = np.unique(edge_keys(shell).ravel(), return_inverse=True, return_counts=True)
    return (counts[inv] == 1).reshape(-1, 3)


def _edge_pairs(shell: ShellMesh):
    """Every pair of triangles that share an edge (up to four triangles on a junction
    edge), as ``(i, j, key)`` arrays."""
    keys = edge_keys(shell).ravel()
    owner = np.repeat(np.arange(shell.n_triangles), 3)
    order = np.argsort(keys, kind="stable")
    k, o = keys[order], owner[order]
    for a in range(1, 4):
        same = k[a:] == k[:-a]
        yield o[:-a][same], o[a:][same], k[a:][same]


def _patches(walls: np.ndarray, pairs) -> np.ndarray:
    """Label of each triangle's patch: triangles of one wall joined through shared edges
    (``pairs``: the triangle pairs of :func:`_edge_pairs`)."""
    from scipy.sparse.csgraph import connected_components

    i, j = (np.concatenate(x) for x in zip(*((a, b) for a, b, _ in pairs)))
    same = walls[i] == walls[j]
    m = len(walls)
    graph = sp.coo_matrix((np.ones(int(same.sum())), (i[same], j[same])), shape=(m, m))
    return connected_components(graph, directed=False)[1]


def narrow_patches(shell: ShellMesh, walls: np.ndarray, ratio: float = NARROW_WIDTH) -> np.ndarray:
    """Triangles of the patches that are narrower than ``ratio`` times their thickness.

    A patch is a connected piece of one wall (``walls``: a label per triangle, e.g. the
    shell's group ids). Its width is twice the largest distance from a point of the
    patch (triangle centroids and the midpoints of its inner edges) to the patch's
    boundary (the edges that only one of its triangles has); its thickness is the
    median of its triangles'. A narrow patch that joins other patches smoothly (normals
    within ``SMOOTH_JOIN_DEG``) along at least ``BEND_SHARE`` of its boundary length is
    a bend and is not counted.

    Returns:
        Boolean mask, True for triangles of narrow patches.

    Shapes:
        walls: [m] -> [m].
    """
    walls = np.asarray(walls)
    if walls.shape != (shell.n_triangles,):
        raise MidSurfError(f"narrow_patches: walls has shape {walls.shape}, expected ({shell.n_triangles},)")
    pairs = list(_edge_pairs(shell))
    patch = _patches(walls, pairs)
    smooth_patch, smooth_key = _smooth_edges(shell, patch, pairs)
    keys = edge_keys(shell)
    n = shell.n_nodes
    narrow = np.zeros(shell.n_triangles, dtype=bool)
    along = np.linspace(0.0, 1.0, 9)[:, None, None]
    for p in np.unique(patch):
        idx = np.flatnonzero(patch == p)
        uniq, counts = np.unique(keys[idx].ravel(), return_counts=True)
        ends = np.stack([shell.nodes[uniq // n], shell.nodes[uniq % n]], axis=1)  # [e, 2, 3]
        boundary = ends[counts == 1]
        if not len(boundary):  # a closed patch (a tube end to end) has no boundary to be narrow between
            continue
        samples = (boundary[None, :, 0] * (1.0 - along) + boundary[None, :, 1] * along).reshape(-1, 3)
        points = np.concatenate([shell.nodes[shell.triangles[idx]].mean(axis=1), ends[counts > 1].mean(axis=1)])
        width = 2.0 * float(cKDTree(samples).query(points)[0].max())
        if width >= ratio * float(np.median(shell.thickness[idx])):
            continue
        # a bend (smooth along its long sides) stays a wall
        length = np.linalg.norm(boundary[:, 1] - boundary[:, 0], axis=1)
        smooth = np.isin(uniq[counts == 1], smooth_key[smooth_patch == p])
        narrow[idx] = length[smooth].sum() < BEND_SHARE * length.sum()
    return narrow


def _smooth_edges(shell: ShellMesh, patch: np.ndarray, pairs) -> tuple[np.ndarray, np.ndarray]:
    """The edges where a patch meets another patch's triangle whose normal is within
    ``SMOOTH_JOIN_DEG`` of its own, as (patch, edge key) rows, one per side of the join.

    Shapes:
        -> patch [s], key [s].
    """
    v = shell.nodes[shell.triangles]
    nrm = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    cos_max = np.cos(np.radians(SMOOTH_JOIN_DEG))
    patches, keys = [np.zeros(0, dtype=patch.dtype)], [np.zeros(0, dtype=np.int64)]
    for i, j, key in pairs:
        smooth = (patch[i] != patch[j]) & (np.abs(np.einsum("mk,mk->m", nrm[i], nrm[j])) > cos_max)
        patches += [patch[i[smooth]], patch[j[smooth]]]
        keys += [key[smooth], key[smooth]]
    return np.concatenate(patches), np.concatenate(keys)


def _sub_shell(shell: ShellMesh, keep: np.ndarray) -> ShellMesh:
    """The kept triangles as a shell of their own (unused nodes dropped)."""
    from types import SimpleNamespace

    kept = SimpleNamespace(nodes=shell.nodes, triangles=shell.triangles[keep], thickness=shell.thickness[keep])
    return ShellMesh.from_midsurface(kept)


def lateral_tets(tets: TetMesh, shell: ShellMesh, slack: float = SLAB_SLACK) -> np.ndarray:
    """Which tetrahedra are lateral material (not inside any wall slab of the shell).

    A tetrahedron is the shell's when its centroid lies within ``(1 + slack) t / 2`` of
    the nearest shell triangle (searched among the ``_K_NEAREST`` nearest by centroid),
    ``t`` that triangle's thickness, and not beyond the shell's free boundary (the
    closest point is not on a free edge or a node of one). So a wall's slab ends where
    its mid-surface ends, and the lump beyond a free edge is cut there, where it is tied on.

    Returns:
        Boolean mask, True for lateral tetrahedra.

    Shapes:
        -> [n_tets].
    """
    cen = tets.points[tets.tets].mean(axis=1)
    free = _free_edges(shell)
    on_boundary = np.zeros(shell.n_nodes, dtype=bool)
    for c in range(3):  # the two corners of each free edge (the edge opposite corner c)
        on_boundary[shell.triangles[free[:, c]][:, [(c + 1) % 3, (c + 2) % 3]].ravel()] = True
    tri, w, dist = _nearest_triangle(shell, cen)
    zero = w < 1e-9
    at_node = zero.sum(axis=1) == 2  # the closest point is a corner
    corner = shell.triangles[tri, np.argmax(w, axis=1)]
    beyond = np.any(zero & free[tri], axis=1) | (at_node & on_boundary[corner])
    inside = (dist <= 0.5 * (1.0 + slack) * shell.thickness[tri]) & ~beyond
    return ~inside


def refine_at_ties(shell: ShellMesh, tets: TetMesh, lateral: np.ndarray, levels: int = TIE_REFINE) -> ShellMesh:
    """The shell with the triangles that the lumps' cut vertices are tied to split in
    four, ``levels`` times (:func:`~midsurf_lib.fea.refine.refine`).

    Args:
        shell: the mid-surface (mm).
        tets: the tetrahedral mesh of the whole part; lateral: which tetrahedra are lumps.
        levels: refinement passes (0: the shell as it is).

    Returns:
        The refined mesh (the same surface, finer where the lumps are tied on).
    """
    removed, kept = np.unique(tets.tets[~lateral]), np.unique(tets.tets[lateral])
    cut = tets.points[np.intersect1d(kept, removed, assume_unique=True)]
    for _ in range(int(levels) if len(cut) else 0):
        marked = np.zeros(shell.n_triangles, dtype=bool)
        marked[_nearest_triangle(shell, cut)[0]] = True
        shell = refine(shell, marked)[0]
    return shell


def tie_matrix(shell: ShellMesh, points_mm: np.ndarray) -> tuple[sp.csr_matrix, np.ndarray]:
    """Displacements at points rigidly offset from the shell, as a map of the shell's dofs.

    Row ``3 j + c`` gives component ``c`` of ``u(p_j) = sum_i N_i (u_i + theta_i x r_j)``,
    ``r_j = p_j - q_j`` (metres), ``q_j`` the closest point of the nearest triangle.

    Returns:
        ``(T, dist_mm)``: the map and each point's distance to the shell.

    Shapes:
        points_mm: [p, 3] -> T [3p, 6 n_nodes], dist [p].
    """
    pts = np.asarray(points_mm, dtype=float).reshape(-1, 3)
    tri, w, dist = _nearest_triangle(shell, pts)
    corners = shell.triangles[tri]  # [p, 3]
    q = np.einsum("pi,pik->pk", w, shell.nodes[corners])
    return _tie_from(shell, corners, w, mm_to_m(pts - q), len(pts)), dist


def _tie_from(shell: ShellMesh, corners: np.ndarray, w: np.ndarray, r: np.ndarray, n_points: int) -> sp.csr_matrix:
    """The rows of :func:`tie_matrix` from each point's triangle corners, weights and
    offset ``r`` [m]."""
    rows, cols, vals = [], [], []
    # (theta x r)_c = sum_d eps[c, d, e] theta_d r_e: the rotation dof d and its factor per component c
    cross = {0: ((4, 2, 1.0), (5, 1, -1.0)), 1: ((5, 0, 1.0), (3, 2, -1.0)), 2: ((3, 1, 1.0), (4, 0, -1.0))}
    j = np.arange(n_points)
    for i in range(3):
        base = SHELL_DOF * corners[:, i]
        for c in range(3):
            rows.append(3 * j + c)
            cols.append(base + c)
            vals.append(w[:, i])
            for dof, e, sign in cross[c]:
                rows.append(3 * j + c)
                cols.append(base + dof)
                vals.append(sign * w[:, i] * r[:, e])
    return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(3 * n_points, SHELL_DOF * shell.n_nodes)).tocsr()  # fmt: skip


@dataclass(frozen=True)
class MixedModel:
    """Shell plus tied solid lumps, with the constraint eliminated.

    Args:
        shell: the assembled shell (its ``mesh`` is the mid-surface, for MAC probing).
        lumps: the assembled lateral tetrahedra, or ``None`` when there are none.
        P: map from the model's dofs (shell dofs, then the lumps' free dofs) to all dofs
            (shell, then every lump dof).
        K, M: reduced stiffness and mass (SI).
        n_tied: lump nodes tied to the shell; max_tie_mm: the largest tie distance.
        lateral_volume_mm3: volume of the lateral tetrahedra.
        n_narrow: triangles of narrow patches left out of the shell (their material is lumped).
        tie_refine: times the tied triangles were split in four (:func:`refine_at_ties`).

    Shapes:
        P: [6n + N_lump, 6n + N_free]; K, M: [6n + N_free, 6n + N_free].
    """

    shell: AssembledShell
    lumps: SolidModel | None
    P: sp.csr_matrix = field(repr=False)
    K: sp.csc_matrix = field(repr=False)
    M: sp.csc_matrix = field(repr=False)
    n_tied: int
    max_tie_mm: float
    lateral_volume_mm3: float
    n_narrow: int = 0
    tie_refine: int = 0

    @property
    def mesh(self) -> ShellMesh:
        """The mid-surface mesh (what the MAC comparison probes)."""
        return self.shell.mesh

    @property
    def n_dof(self) -> int:
        """Number of degrees of freedom after elimination."""
        return self.K.shape[0]


def _submesh(tets: TetMesh, keep: np.ndarray) -> tuple[TetMesh, np.ndarray]:
    """The kept tetrahedra as a mesh of their own, and the original index of each vertex."""
    used, inv = np.unique(tets.tets[keep], return_inverse=True)
    sub = TetMesh(points=tets.points[used], tets=inv.reshape(-1, 4), mesh_size_mm=tets.mesh_size_mm,
                  step_volume_mm3=tets.step_volume_mm3, step_bbox_mm=tets.step_bbox_mm, mesher=tets.mesher)  # fmt: skip
    return sub, used


def _cut_dofs(tets: TetMesh, keep: np.ndarray, used: np.ndarray, basis) -> np.ndarray:
    """Lump dofs on the cut: vertices shared with a removed tetrahedron, and (P2) the
    edges of the lump mesh that are also edges of a removed tetrahedron.

    Returns:
        The dofs by component (row) and cut node (column).

    Shapes:
        -> [3, n_cut_nodes].
    """
    removed = tets.tets[~keep]
    shared = np.isin(used, removed)
    dofs = [basis.nodal_dofs[:, shared]]
    if basis.edge_dofs.size and len(removed):
        edges = np.sort(removed[:, [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]]].reshape(-1, 2), axis=1)
        n = int(tets.points.shape[0])
        removed_keys = np.unique(edges[:, 0] * n + edges[:, 1])
        mesh_edges = np.sort(used[basis.mesh.edges.T], axis=1)  # lump edges in the original numbering
        on_cut = np.isin(mesh_edges[:, 0] * n + mesh_edges[:, 1], removed_keys)
        dofs.append(basis.edge_dofs[:, on_cut])
    return np.concatenate(dofs, axis=1)


def assemble_mixed(shell_mesh: ShellMesh, tets: TetMesh, material: Material = STEEL,
                   lateral: np.ndarray | None = None, order: int = 2, walls: np.ndarray | None = None,
                   narrow_width: float = NARROW_WIDTH, tie_refine: int = TIE_REFINE) -> MixedModel:  # fmt: skip
    """Assemble a shell with its lateral material as tied solid lumps.

    Args:
        shell_mesh: the mid-surface (mm).
        tets: a tetrahedral mesh of the whole part (mm), e.g. from
            :func:`~midsurf_lib.fea.solid.mesh_step`.
        material: isotropic material (SI), the same for shell and lumps.
        lateral: which tetrahedra to keep as lumps; ``None`` uses :func:`lateral_tets`.
        order: element order of the lumps (2: P2, as the solid reference).
        walls: a wall label per triangle (e.g. the group ids). When given, the patches
            narrower than :data:`NARROW_WIDTH` times their thickness
            (:func:`narrow_patches`) are left out of the shell, so their material is
            lumped (unless every patch is narrow); the model's ``mesh`` is then the rest.
        narrow_width: the width, in thicknesses, below which a patch is narrow (0: none is).
        tie_refine: times the triangles that carry ties are split in four before tying
            (:func:`refine_at_ties`; 0: none); the model's ``mesh`` is the refined one.

    Returns:
        The reduced model (a plain shell when no tetrahedron is lateral).

    Raises:
        MidSurfError: a mask of the wrong shape, a negative ``tie_refine``, or lumps that
            touch no wall.
    """
    if int(tie_refine) != tie_refine or tie_refine < 0:
        raise MidSurfError(f"mixed model: tie_refine must be a whole number >= 0, got {tie_refine!r}")
    n_narrow = 0
    if walls is not None and narrow_width > 0:
        narrow = narrow_patches(shell_mesh, walls, narrow_width)
        if narrow.any() and not narrow.all():
            shell_mesh, n_narrow = _sub_shell(shell_mesh, ~narrow), int(narrow.sum())
    keep = lateral_tets(tets, shell_mesh) if lateral is None else np.asarray(lateral, dtype=bool)
    if keep.shape != (tets.n_tets,):
        raise MidSurfError(f"mixed model: the lateral mask has shape {keep.shape}, expected ({tets.n_tets},)")
    if keep.any() and tie_refine > 0:
        shell_mesh = refine_at_ties(shell_mesh, tets, keep, tie_refine)
    shell = assemble_shell(shell_mesh, material)
    ns = shell.n_dof
    if not keep.any():
        return MixedModel(shell=shell, lumps=None, P=sp.identity(ns, format="csr"), K=shell.K, M=shell.M, n_tied=0,
                          max_tie_mm=0.0, lateral_volume_mm3=0.0, n_narrow=n_narrow)  # fmt: skip
    sub, used = _submesh(tets, keep)
    lumps = assemble_solid(sub, material, order)
    basis = lumps.basis
    cut = _cut_dofs(tets, keep, used, basis)  # [3, q]
    if cut.size == 0:
        raise MidSurfError("mixed model: the lateral material touches no wall of the shell (nothing to tie it to)")
    T, dist = tie_matrix(shell_mesh, basis.doflocs[:, cut[0]].T / mm_to_m(1.0))  # [3q, ns]
    free = np.setdiff1d(np.arange(basis.N), cut.ravel())
    # P maps (shell dofs, free lump dofs) to (shell dofs, all lump dofs); row of cut[c, j] is T's row 3 j + c
    T = T.tocoo()
    node, c = np.divmod(T.row, 3)
    rows = np.concatenate([np.arange(ns), ns + cut[c, node], ns + free])
    cols = np.concatenate([np.arange(ns), T.col, ns + np.arange(len(free))])
    vals = np.concatenate([np.ones(ns), T.data, np.ones(len(free))])
    P = sp.coo_matrix((vals, (rows, cols)), shape=(ns + basis.N, ns + len(free))).tocsr()
    K = (P.T @ sp.block_diag([shell.K, lumps.K], format="csr") @ P).tocsc()
    M = (P.T @ sp.block_diag([shell.M, lumps.M], format="csr") @ P).tocsc()
    return MixedModel(shell=shell, lumps=lumps, P=P, K=K, M=M, n_tied=cut.shape[1], max_tie_mm=float(dist.max()),
                      lateral_volume_mm3=sub.volume_mm3(), n_narrow=n_narrow, tie_refine=int(tie_refine))  # fmt: skip


def _components(shell_mesh: ShellMesh, model: MixedModel) -> int:
    """Connected parts of shell and lumps together (a lump counts as joined through its ties)."""
    n = shell_mesh.n_nodes
    tri = shell_mesh.triangles
    links = [tri[:, [0, 1]], tri[:, [0, 2]]]
    if model.lumps is None:
        return count_components(np.concatenate(links), n)
    basis = model.lumps.basis
    nv = basis.mesh.p.shape[1]
    t = basis.mesh.t.T + n
    links += [t[:, [0, 1]], t[:, [0, 2]], t[:, [0, 3]]]
    # a cut vertex is tied to the nodes of its triangle: the x dof's column pattern in P
    P = model.P.tocsr()
    xdofs = basis.nodal_dofs[0]
    sub = P[model.shell.n_dof + xdofs][:, : model.shell.n_dof].tocoo()
    if sub.nnz:
        links.append(np.stack([n + sub.row, sub.col // SHELL_DOF], axis=1))  # row j = vertex j
    return count_components(np.concatenate(links), n + nv)


def mixed_modes(shell_mesh: ShellMesh, tets: TetMesh, material: Material = STEEL, config: FEAConfig | None = None,
                lateral: np.ndarray | None = None, walls: np.ndarray | None = None,
                narrow_width: float = NARROW_WIDTH, tie_refine: int = TIE_REFINE) -> ModalResult:  # fmt: skip
    """Free-free modes of a shell with its lateral material as tied P2 lumps.

    Args:
        shell_mesh: the mid-surface (mm).
        tets: tetrahedral mesh of the whole part (mm).
        material: isotropic material (SI).
        config: modal settings (``None``: ``FEAConfig()``); ``config.element_order`` is
            the lumps' order.
        lateral: which tetrahedra are lumps (``None``: :func:`lateral_tets`).
        walls: a wall label per triangle; patches narrower than ``narrow_width``
            thicknesses are then lumped (:func:`assemble_mixed`).
        tie_refine: times the tied triangles are split in four (:func:`refine_at_ties`).

    Returns:
        The modes (mode vectors over the reduced dofs, shell dofs first); ``model`` is
        the :class:`MixedModel`; ``mesh_info`` adds the lump counts and volume.
    """
    config = FEAConfig() if config is None else config
    t0 = time.perf_counter()
    model = assemble_mixed(shell_mesh, tets, material, lateral=lateral, order=config.element_order, walls=walls,
                           narrow_width=narrow_width, tie_refine=tie_refine)  # fmt: skip
    t_assemble = time.perf_counter() - t0
    shell_mesh = model.mesh  # without the narrow patches, refined where tied
    n_lump_tets = 0 if model.lumps is None else model.lumps.mesh.n_tets
    rho_mm = material.rho * mm_to_m(1.0) ** 3
    info = {
        "kind": "shell+lumps",
        "element": f"pyfe3d Tria3DSG + scikit-fem ElementVector(ElementTetP{config.element_order}), tied",
        "n_nodes": shell_mesh.n_nodes,
        "n_elements": shell_mesh.n_triangles,
        "n_lump_tets": int(n_lump_tets),
        "n_tied_nodes": int(model.n_tied),
        "n_narrow_triangles": int(model.n_narrow),
        "tie_refine": int(model.tie_refine),
        "max_tie_mm": model.max_tie_mm,
        "lateral_volume_mm3": model.lateral_volume_mm3,
        "tet_mesh_size_mm": tets.mesh_size_mm,
        "thicknesses_mm": tuple(float(h) for h in np.unique(shell_mesh.thickness)),
        "mass_kg": rho_mm * (shell_mesh.volume_mm3() + model.lateral_volume_mm3),
        "assemble_time_s": t_assemble,
    }
    size = float(np.linalg.norm(np.ptp(shell_mesh.nodes, axis=0)))
    shift = config.shift_for(float(shell_mesh.thickness.min()), size, material)
    name = f"shell ({shell_mesh.n_triangles} triangles) + {n_lump_tets} lump tetrahedra"
    parts = _components(shell_mesh, model)
    return modal_result(model.K, model.M, config, info, model=model, name=name, shift_hz=shift, n_components=parts)
