"""The shape vector ``x_ij`` in R^10: seven exchange-invariant comparisons and three
availability indicators (paper Sec. 4.2.2, "compact shape evidence").

Every comparison is a *similarity* in ``[0, 1]`` (1 = the two faces agree) built from a
per-face descriptor with a symmetric formula, so ``x_ij = x_ji`` by construction. A
comparison whose evidence family is unavailable for either face is set to 0, and the
family's indicator says so, so a missing measurement never reads as agreement.

Per-face descriptors (all from :class:`~midsurf_lib.brep.Model` arrays):

``gauss_pos``, ``gauss_neg``
    Fractions of the face's valid UV-grid points (``uv_mask``) whose Gaussian curvature
    ``K`` satisfies ``K * L**2 > curvature_tol`` (resp. ``< -curvature_tol``). A plane or
    a cylinder gives (0, 0), a sphere (1, 0), a saddle (0, 1). The grid is uniform in
    the parameter domain; the fractions are parameter-area fractions. ``Model`` writes
    ``K = 0.0`` where the curvature is undefined (the poles of a sphere), so on a face
    that is curved somewhere, points with exactly ``K == 0.0`` are left out.
``boundary``
    Outer-wire curve-type fractions (``outer_edge_types / n_outer_edges``), number of
    outer edges and outer-wire length.
``edge_corner``
    Length fractions of the face's adjacency edges that are concave, smooth and convex
    (``adj_convexity`` weighted by ``adj_length``) and its number of corners (outer-wire
    edges meeting at non-smooth vertices are approximated by ``n_outer_edges``).
``inner``
    Number of inner loops and the inner share of the boundary length
    ``inner_length / (inner_length + outer_length)``.

Comparisons (:data:`~midsurf_lib.features.bundle.SHAPE_NAMES` order):

0. ``gauss_pos_cmp = 1 - |g+_i - g+_j|``
1. ``gauss_neg_cmp = 1 - |g-_i - g-_j|``
2. ``outer_boundary_cmp`` = mean of the curve-type histogram intersection
   ``sum_c min(p_ic, p_jc)``, the edge-count ratio ``min/max`` and the outer-length
   ratio ``min/max``
3. ``edge_corner_cmp`` = mean of the convexity histogram intersection and the corner
   ratio ``(1 + min) / (1 + max)``
4. ``inner_loop_cmp = 1 - |s_i - s_j|`` with ``s`` the inner share of boundary length
5. ``inner_count_cmp = min(m_i, m_j) / max(m_i, m_j)`` of the inner-loop counts
6. ``relative_area = min(A_i, A_j) / max(A_i, A_j)`` (always available)

Availability (0/1, both faces must have the evidence): surface = at least
``min_valid_uv`` valid UV points on each face; outer boundary = a non-empty outer wire
on each face; inner loops = at least one inner loop on each face. Comparisons 0-1 use
the surface flag, 2-3 the outer flag and 4-5 the inner flag.
"""

from __future__ import annotations

import numpy as np

__all__ = ["face_perimeters", "face_shape_descriptors", "face_widths", "patch_widths", "shape_vectors"]


def face_perimeters(model) -> np.ndarray:
    """Boundary length of every face: outer wire plus inner loops, model units [N]."""
    return np.asarray(model.outer_length, float) + np.asarray(model.inner_length, float)


def face_widths(model) -> np.ndarray:
    """Width ``w = 2 A / P`` of every face, model units [N].

    Area over half the boundary length: a ``a x b`` rectangle with ``b << a`` gives about
    ``b``, a disc of radius ``r`` gives ``r``. Used to compare a pair's distance with the
    extent of its faces (a wall is thinner than it is wide).

    >>> class M: area = np.array([200.0]); outer_length = np.array([60.0]); inner_length = np.array([0.0])
    >>> round(float(face_widths(M)[0]), 3)
    6.667
    """
    return 2.0 * np.asarray(model.area, float) / np.maximum(face_perimeters(model), 1e-12)


def patch_widths(model, joined=None) -> np.ndarray:
    """Width ``2 A / P`` of the patch each face belongs to, model units [N].

    A patch is a connected set of faces joined across ``joined`` edges (bool mask over
    ``model.adj_edges``; by default the smooth, tangent-continuous ones). ``A`` is the
    patch's area and ``P`` its boundary length: the shared edges lie inside the patch and
    leave ``P`` (both faces counted them). A wall split by its B-Rep into strips (a fillet
    between two planes, a cylinder cut in halves) gets the width of the whole wall, while
    a narrow strip bounded by sharp edges keeps its own.

    >>> class M:
    ...     n_faces = 2; area = np.array([10.0, 10.0]); outer_length = np.array([22.0, 22.0])
    ...     inner_length = np.zeros(2); adj_edges = np.array([[0, 1]]); adj_length = np.array([10.0])
    ...     adj_convexity = np.array([0])  # smooth
    >>> face_widths(M).round(3).tolist(), patch_widths(M).round(3).tolist()
    ([0.909, 0.909], [1.667, 1.667])
    """
    from scipy.sparse.csgraph import connected_components

    from midsurf_lib.brep import CONVEXITY
    from midsurf_lib.features.topology import adjacency_matrix

    n = model.n_faces
    edges = np.asarray(model.adj_edges, np.int64).reshape(-1, 2)
    if joined is None:
        joined = np.asarray(model.adj_convexity).reshape(-1) == CONVEXITY["smooth"]
    joined = np.asarray(joined, bool).reshape(-1)
    _, root = connected_components(adjacency_matrix(n, edges[joined]), directed=False)
    area = np.bincount(root, weights=np.asarray(model.area, float), minlength=n)
    inner = np.bincount(root[edges[joined, 0]], weights=np.asarray(model.adj_length, float)[joined], minlength=n)
    p = np.bincount(root, weights=face_perimeters(model), minlength=n) - 2.0 * inner
    return 2.0 * area[root] / np.maximum(p[root], 1e-12)


def face_shape_descriptors(model, curvature_tol: float = 1e-6, min_valid_uv: int = 1) -> dict:
    """Per-face shape descriptors (see the module docstring).

    Returns
    -------
    dict of arrays indexed by face id: ``gauss_pos``, ``gauss_neg`` [N];
    ``type_frac`` [N, C]; ``n_outer``, ``outer_length`` [N]; ``conv_frac`` [N, 3];
    ``n_inner``, ``inner_share``, ``area`` [N]; availability ``has_surface``,
    ``has_outer``, ``has_inner`` bool [N].
    """
    n = model.n_faces
    mask = model.uv_mask.reshape(n, -1)
    k = model.uv_gauss.reshape(n, -1) * model.diag**2
    # Model stores 0.0 where the curvature is undefined (e.g. sphere poles); on a face
    # that is curved somewhere, exact zeros are such points and are left out.
    curved = ((np.abs(k) > curvature_tol) & mask).any(1)
    mask = mask & ~(curved[:, None] & (k == 0.0))
    valid = mask.sum(1)
    denom = np.maximum(valid, 1)
    gauss_pos = ((k > curvature_tol) & mask).sum(1) / denom
    gauss_neg = ((k < -curvature_tol) & mask).sum(1) / denom

    n_outer = model.n_outer_edges.astype(float)
    type_frac = model.outer_edge_types / np.maximum(n_outer, 1)[:, None]

    conv_len = np.zeros((n, 3))
    if len(model.adj_edges):
        col = model.adj_convexity + 1  # concave 0, smooth 1, convex 2
        for end in (0, 1):
            np.add.at(conv_len, (model.adj_edges[:, end], col), model.adj_length)
    conv_frac = conv_len / np.maximum(conv_len.sum(1), 1e-300)[:, None]

    total_len = model.outer_length + model.inner_length
    inner_share = model.inner_length / np.maximum(total_len, 1e-300)
    return {
        "gauss_pos": gauss_pos,
        "gauss_neg": gauss_neg,
        "type_frac": type_frac,
        "n_outer": n_outer,
        "outer_length": model.outer_length.astype(float),
        "conv_frac": conv_frac,
        "n_inner": model.n_inner_loops.astype(float),
        "inner_share": inner_share,
        "area": model.area.astype(float),
        "has_surface": valid >= min_valid_uv,
        "has_outer": model.n_outer_edges > 0,
        "has_inner": model.n_inner_loops > 0,
    }


def _ratio(a, b):
    hi = np.maximum(a, b)
    return np.where(hi > 0, np.minimum(a, b) / np.where(hi > 0, hi, 1.0), 1.0)


def shape_vectors(desc: dict, pairs: np.ndarray) -> np.ndarray:
    """Shape vectors of the given unordered pairs.

    Parameters
    ----------
    desc : dict
        Output of :func:`face_shape_descriptors`.
    pairs : int array [P, 2]

    Returns
    -------
    float array [P, 10]
        Columns in :data:`~midsurf_lib.features.bundle.SHAPE_NAMES` order.
    """
    i, j = pairs[:, 0], pairs[:, 1]
    v_s = (desc["has_surface"][i] & desc["has_surface"][j]).astype(float)
    v_o = (desc["has_outer"][i] & desc["has_outer"][j]).astype(float)
    v_i = (desc["has_inner"][i] & desc["has_inner"][j]).astype(float)

    g_pos = 1.0 - np.abs(desc["gauss_pos"][i] - desc["gauss_pos"][j])
    g_neg = 1.0 - np.abs(desc["gauss_neg"][i] - desc["gauss_neg"][j])
    types = np.minimum(desc["type_frac"][i], desc["type_frac"][j]).sum(1)
    outer = (types + _ratio(desc["n_outer"][i], desc["n_outer"][j]) + _ratio(desc["outer_length"][i], desc["outer_length"][j])) / 3.0
    conv = np.minimum(desc["conv_frac"][i], desc["conv_frac"][j]).sum(1)
    corners = (1.0 + np.minimum(desc["n_outer"][i], desc["n_outer"][j])) / (1.0 + np.maximum(desc["n_outer"][i], desc["n_outer"][j]))
    edge_corner = 0.5 * (conv + corners)
    inner_loop = 1.0 - np.abs(desc["inner_share"][i] - desc["inner_share"][j])
    inner_count = _ratio(desc["n_inner"][i], desc["n_inner"][j])
    rel_area = _ratio(desc["area"][i], desc["area"][j])
    x = np.stack(
        [
            v_s * g_pos,
            v_s * g_neg,
            v_o * outer,
            v_o * edge_corner,
            v_i * inner_loop,
            v_i * inner_count,
            rel_area,
            v_s,
            v_o,
            v_i,
        ],
        axis=1,
    )
    return np.clip(x, 0.0, 1.0)
