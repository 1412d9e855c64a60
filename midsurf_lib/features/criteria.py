"""The criterion vector ``c_ij = [d_ij / L, n_ij, min(o_ij, o_ji), max(o_ij, o_ji)]``.

The three classical pairing measurements of the paper (Sec. 3.2), computed for *every*
ordered pair of faces at once, without a loop over pairs.

Overlap ``o_ij``
    The fraction of ``f_i``'s area whose inward-normal ray first meets ``f_j``. Rays
    start on area-stratified points of ``f_i``'s triangles
    (:func:`~midsurf_lib.features.raycast.stratified_ray_origins`, about
    ``rays_per_face`` per face, each weighted by the area it stands for), a distance
    ``ray_eps * L`` inside the solid, go along ``-outward normal`` and are cast in one
    batched Embree call against the tessellation of the *whole* solid, so a face hidden
    behind a nearer face gets no overlap. ``o_ij = (area of f_i's rays whose first hit is
    on f_j) / area(f_i)``. Self hits (a face seeing itself across the solid) are not
    counted, so the diagonal is 0. The quadrature error for a face whose visible region
    has a straight boundary is well below 1 % at the default 512 rays per face.

Normal cosine ``n_ij``
    The mean of ``nu_a . nu_b`` over the rays exchanged by the two faces, where ``nu_a``
    is the outward normal at the ray origin on one face and ``nu_b`` the outward normal of
    the triangle it first hits on the other; the mean is area weighted and pools the rays
    of *both* directions (``i -> j`` and ``j -> i``), so it is symmetric by construction.
    It compares normals at points that face each other, so it stays at ``-1`` for the
    two sides of a curved wall (concentric cylinders of a tube, spherical shells), where
    the cosine of mean normals would be meaningless. Pairs that exchange no ray fall
    back to the cosine of the dihedral angle for adjacent faces (the normals at their
    shared edge, ``Model.adj_dihedral``) and otherwise to the cosine between the normals
    at the closest pair of coarse samples (the points that realise the coarse distance).

Distance ``d_ij``
    Minimum distance between the two faces, computed on the tessellation. ``Q_i`` holds
    ``f_i``'s area samples (``Model.sample_points``) and its tessellation vertices
    (boundary vertices included), ``T_j`` is ``f_j``'s triangle set. For every pair
    whose distance lower bound is below the refinement radius
    ``r = min(refine_radius * L, refine_thickness * t)`` (``t`` = area-weighted median
    inward ray path, i.e. the typical wall thickness)
    ``d_hat = min( min |Q_i - Q_j|, exact point-to-triangle distances from the points
    of Q_i nearest to f_j to f_j's nearest triangles and vice versa, t_ij )``, where
    ``t_ij`` is the shortest ray path exchanged by the two faces. Adjacent faces get
    exactly 0. Every term is the distance of a point of one face to a point of the other,
    so ``d_hat`` never under-estimates; *error bound* for refined pairs:
    ``0 <= d_hat - d_tess <= min(h_i, h_j)``, where ``h_i`` is the covering radius of
    ``Q_i`` on ``f_i`` (the largest distance from a point of the face to its nearest
    query point; the bound is approached only when the closest points lie inside two
    boundary edges), and ``|d_tess - d| <=`` the chordal deflection of the tessellation
    (``SampleConfig``: ``min(1e-3 L, 0.05 mm)`` by default). For opposing walls the ray
    term and the point-to-triangle pass make ``d_hat`` exact up to the deflection.
    Pairs whose lower bound exceeds ``r`` keep the distance between coarse sample
    subsets (``coarse_points`` per face), with error at most
    ``rho_i + rho_j + min(h_i, h_j)`` (``rho`` = covering radius of the coarse subset over
    ``Q``); such pairs are farther apart than several wall thicknesses.
"""

from __future__ import annotations

import numpy as np

# the inward ray cast lives with the other ray code (its results are defined above)
from midsurf_lib.features.raycast import RayStats, cast_inward_rays

__all__ = [
    "min_face_distance",
    "normal_cosine",
    "criteria_matrices",
    "point_triangle_distance",
]


# ---------------------------------------------------------------------------- distance


def _norm3(x: np.ndarray) -> np.ndarray:
    """``np.linalg.norm(x, axis=-1)`` of 3-vectors, summed in the same order (x0^2 + x1^2)
    + x2^2, so the values are the same, without the per-row reduction loop."""
    return np.sqrt((x[..., 0] * x[..., 0] + x[..., 1] * x[..., 1]) + x[..., 2] * x[..., 2])


def point_triangle_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Exact Euclidean distance from points to triangles, row by row.

    Shapes
    ------
    p, a, b, c [M, 3] -> [M]

    >>> tri = np.eye(3)[None]
    >>> round(float(point_triangle_distance(np.zeros((1, 3)), tri[:, 0], tri[:, 1], tri[:, 2])[0]) ** 2, 12)
    0.333333333333
    """
    v0, v1, v2 = b - a, c - a, p - a
    d00 = np.einsum("mk,mk->m", v0, v0)
    d01 = np.einsum("mk,mk->m", v0, v1)
    d11 = np.einsum("mk,mk->m", v1, v1)
    d20 = np.einsum("mk,mk->m", v2, v0)
    d21 = np.einsum("mk,mk->m", v2, v1)
    denom = d00 * d11 - d01 * d01
    good = denom > 1e-300
    safe = np.where(good, denom, 1.0)
    bv = (d11 * d20 - d01 * d21) / safe
    bw = (d00 * d21 - d01 * d20) / safe
    inside = good & (bv >= 0) & (bw >= 0) & (bv + bw <= 1)
    # each branch on its own rows only (row-wise arithmetic, so the values are the same)
    out = np.empty(len(p))
    k = np.flatnonzero(inside)
    proj = a[k] + bv[k, None] * v0[k] + bw[k, None] * v1[k]
    out[k] = _norm3(p[k] - proj)
    k = np.flatnonzero(~inside)
    pk, ak, bk, ck = p[k], a[k], b[k], c[k]
    out[k] = np.minimum(np.minimum(_point_segment(pk, ak, bk), _point_segment(pk, bk, ck)), _point_segment(pk, ck, ak))
    return out


def _point_segment(p, a, b):
    ab = b - a
    ll = np.einsum("mk,mk->m", ab, ab)
    t = np.clip(np.einsum("mk,mk->m", p - a, ab) / np.maximum(ll, 1e-300), 0.0, 1.0)
    return _norm3(p - (a + t[:, None] * ab))


def _csr_expand(counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row index and within-row offset for a ragged expansion with ``counts`` per row."""
    rows = np.repeat(np.arange(len(counts)), counts)
    starts = np.cumsum(counts) - counts
    return rows, np.arange(counts.sum()) - starts[rows]


def _coarse_cloud_distance(pts: np.ndarray, nrm: np.ndarray, block_bytes: float = 5e5):
    """Minimum distance between the coarse clouds of all face pairs, and the normal
    cosine at the minimising sample pair.

    The closest sample pair is searched in single precision (centred coordinates, one
    matrix product per block of faces, ``d2 = (|a|^2 + |b|^2) - 2 a.b``); its distance is
    then recomputed in double precision, so every value is the exact distance of two
    sample points. For every face pair the pair of samples ``(a, b)`` taken is the first,
    in row-major order, with the smallest ``d2``. Blocks hold about ``block_bytes`` of
    ``d2`` (at least one face's rows) so that they stay in a core's cache and the
    products stay below the size where BLAS starts threads (threads that wait for a busy
    core made the all-in-one product several times slower); the columns are laid out
    sample-major (all faces' first samples, then their second ones, ...), so that the
    minimum over a face's samples is an element-wise minimum of contiguous rows. Neither
    choice changes a value as long as BLAS computes each entry of the product the same
    way whatever block and column position it lands in (the case for the bundled
    OpenBLAS: the results were compared bit for bit with those of the former layout,
    face-major columns and one product for up to 279 faces, on the samples and the real
    parts).

    Shapes
    ------
    pts, nrm [N, K, 3] -> dist [N, N], cos [N, N]
    """
    n, k, _ = pts.shape
    x = (pts - pts.reshape(-1, 3).mean(0)).astype(np.float32).reshape(-1, 3)
    sq = np.einsum("mk,mk->m", x, x)
    # columns sample-major: column b * n + j is sample b of face j
    xc = np.ascontiguousarray(x.reshape(n, k, 3).transpose(1, 0, 2).reshape(k * n, 3))
    sqc = np.ascontiguousarray(sq.reshape(n, k).T.reshape(-1))
    xct = np.ascontiguousarray(xc.T)
    arg_a = np.empty((n, n), dtype=np.int64)
    arg_b = np.empty((n, n), dtype=np.int64)
    step = max(1, min(n, int(block_bytes // (4 * n * k * k))))
    cols = np.arange(n)
    for s in range(0, n, step):
        e = min(n, s + step)
        c = e - s
        prod = x[s * k : e * k] @ xct  # [c*k, k*n]
        prod *= 2.0
        d2 = np.add.outer(sq[s * k : e * k], sqc)
        d2 -= prod
        d2 = d2.reshape(c, k, k, n)  # [face i, sample a, sample b, face j]
        m_a = d2.min(axis=2)  # [c, k, n]: min over b for each (i, a, j)
        a = np.argmin(m_a, axis=1)  # [c, n]: first a with the smallest value
        # the k values of row a of every block (i, j): [c, n, k]
        cand = d2[np.arange(c)[:, None, None], a[:, :, None], np.arange(k)[None, None, :], cols[None, :, None]]
        arg_a[s:e] = a
        arg_b[s:e] = np.argmin(cand, axis=2)  # [c, n]: first b in that row
    i, j = np.arange(n)[:, None], np.arange(n)[None, :]
    dist = np.linalg.norm(pts[i, arg_a] - pts[j, arg_b], axis=2)
    cos = np.einsum("ijk,ijk->ij", nrm[i, arg_a], nrm[j, arg_b])
    dist = np.minimum(dist, dist.T)
    return dist, 0.5 * (cos + cos.T)


def min_face_distance(
    model,
    path_min: np.ndarray | None = None,
    coarse_points: int = 16,
    refine_radius: float = 0.25,
    refine_points: int = 4,
    thickness: float = np.inf,
    refine_thickness: float = 8.0,
    refine_triangles: int = 12,
    chunk_rows: int = 2_000_000,
) -> tuple[np.ndarray, np.ndarray]:
    """Minimum distance between every two faces (see the module docstring for the
    definition and its error bound).

    Three passes, none of them a loop over pairs:

    1. *coarse*, all pairs: distance between ``coarse_points`` samples per face (one
       matrix product per chunk of faces), with the covering radius ``rho_i`` of those
       samples over ``Q_i`` giving the lower bound ``coarse_ij - rho_i - rho_j``;
    2. *cloud*, pairs whose lower bound is below the refinement radius
       ``r = min(refine_radius * L, refine_thickness * thickness)``: the exact distance
       between the query clouds ``Q_i`` and ``Q_j`` (one KD-tree per face, queried once
       with the points of all its candidate partners);
    3. *exact*, the same pairs: point-to-triangle distances from the ``refine_points``
       points of ``Q_i`` nearest to ``Q_j`` to the ``refine_triangles`` triangles of
       ``f_j`` with the nearest centroids (all of them for faces with fewer), both ways.

    Parameters
    ----------
    model : Model
    path_min : float [N, N], optional
        Shortest exchanged ray paths (:attr:`~midsurf_lib.features.raycast.RayStats.path_min`), used as upper bounds.
    coarse_points : int
        Samples per face in the coarse pass (a subset of ``sample_points``).
    refine_radius : float
        Largest refinement radius, as a fraction of the diagonal ``L``.
    refine_points : int
        Points per face and partner that get exact point-to-triangle distances.
    thickness : float
        Typical wall thickness (:attr:`~midsurf_lib.features.raycast.RayStats.thickness`); with ``refine_thickness``
        it caps the refinement radius, so the refined pairs are those that can be
        walls, and their number grows about linearly with the face count.
    refine_thickness : float
    refine_triangles : int
    chunk_rows : int
        Memory bound: candidate pairs are processed in chunks of at most this many
        (pair, query point) rows.

    Returns
    -------
    dist : float [N, N]
        Symmetric, zero diagonal, zero for adjacent faces (model units).
    closest_cos : float [N, N]
        Cosine between the outward normals at the closest coarse sample pair.
    """
    from scipy.spatial import cKDTree

    n = model.n_faces
    samples, snormals = model.sample_points, model.sample_normals
    k = min(coarse_points, samples.shape[1])
    coarse, closest_cos = _coarse_cloud_distance(samples[:, :k], snormals[:, :k])

    # Query points Q_i: all area samples, then the face's tessellation vertices.
    vface = np.full(len(model.tri_vertices), -1, dtype=np.int64)
    vface[model.tri_faces.ravel()] = np.repeat(model.tri_face_id, 3)
    used = np.flatnonzero(vface >= 0)
    q_owner = np.concatenate([np.repeat(np.arange(n), samples.shape[1]), vface[used]])
    q_pts = np.concatenate([samples.reshape(-1, 3), model.tri_vertices[used]])
    order = np.argsort(q_owner, kind="stable")
    q_owner, q_pts = q_owner[order], q_pts[order]
    q_count = np.bincount(q_owner, minlength=n)
    q_start = np.cumsum(q_count) - q_count

    # Covering radius rho_i of the coarse subset over Q_i: coarse - rho_i - rho_j <= cloud(Q).
    gap = np.min(_norm3(q_pts[:, None, :] - samples[:, :k][q_owner]), axis=1)
    rho = np.zeros(n)
    np.maximum.at(rho, q_owner, gap)

    best = coarse.copy()
    if path_min is not None:
        best = np.minimum(best, np.minimum(path_min, path_min.T))
    adjacent = np.zeros((n, n), dtype=bool)
    if len(model.adj_edges):
        adjacent[model.adj_edges[:, 0], model.adj_edges[:, 1]] = True
        adjacent |= adjacent.T
    radius = min(refine_radius * model.diag, refine_thickness * thickness)
    lower = np.maximum(coarse - rho[:, None] - rho[None, :], _box_gap(model.bbox))
    iu, ju = np.triu_indices(n, 1)
    cand = (lower[iu, ju] < radius) & ~adjacent[iu, ju]
    # Each pair is searched once, from the face with fewer query points ("small") into
    # a KD-tree of the other ("big"); the neighbours found are the big face's points
    # nearest to the small face, so both directions of the exact pass come for free.
    ci, cj = iu[cand], ju[cand]
    swap = q_count[ci] > q_count[cj]
    small, big = np.where(swap, cj, ci), np.where(swap, ci, cj)
    # pairs in chunks of at most ``chunk_rows`` (pair, point) rows: bounded memory
    cum = np.cumsum(q_count[small])
    tri_data = _triangle_data(model) if len(small) else None
    start = 0
    while start < len(small):
        stop = max(start + 1, int(np.searchsorted(cum, cum[start] - q_count[small[start]] + chunk_rows, side="right")))
        s_, b_ = small[start:stop], big[start:stop]
        # the refine_points rows of each pair with the smallest neighbour distance
        cloud, rows, qi, nn, _ = _cloud_pass(
            cKDTree, q_pts, q_start, q_count, s_, b_, n, model.bbox, best[s_, b_], keep=refine_points
        )
        best[s_, b_] = np.minimum(best[s_, b_], cloud)
        exact = _exact_pass(
            cKDTree,
            model,
            q_pts,
            np.concatenate([rows, rows]),
            np.concatenate([qi, nn]),
            np.concatenate([b_[rows], s_[rows]]),
            len(s_),
            refine_triangles,
            upper=best[s_, b_],
            tri_data=tri_data,
        )
        best[s_, b_] = np.minimum(best[s_, b_], exact)
        start = stop
    best = np.minimum(best, best.T)
    best[adjacent] = 0.0
    np.fill_diagonal(best, 0.0)
    return best, closest_cos


def _box_gap(bbox: np.ndarray) -> np.ndarray:
    """Distance between the axis-aligned boxes of every two faces (a lower bound).

    Shapes
    ------
    bbox [N, 2, 3] -> [N, N]
    """
    lo, hi = bbox[:, 0], bbox[:, 1]
    gap = np.maximum(0.0, np.maximum(lo[:, None] - hi[None], lo[None] - hi[:, None]))
    return np.linalg.norm(gap, axis=2)


def _smallest_per_group(rows: np.ndarray, value: np.ndarray, k: int) -> np.ndarray:
    """Indices of the ``k`` entries with the smallest ``value`` of each ``rows`` group
    (ties to the earlier entry), grouped by ``rows`` in increasing order."""
    o = np.lexsort((value, rows))
    r = rows[o]
    start = np.flatnonzero(np.r_[True, r[1:] != r[:-1]])
    rank = np.arange(len(r)) - np.repeat(start, np.diff(np.r_[start, len(r)]))
    return o[rank < k]


def _cloud_pass(tree_cls, q_pts, q_start, q_count, src, dst, n, bbox, upper, keep: int | None = None):
    """Exact cloud distance ``min |Q_src - Q_dst|`` per pair (``inf`` where no point of
    ``Q_src`` is within ``upper`` of ``dst``'s box), with the surviving (pair, point)
    rows, the nearest point of ``Q_dst`` to each and their distance.

    Rows are expanded, filtered and queried one ``dst`` face at a time (its box and its
    KD-tree), in the order of ``dst`` and then of the pairs. With ``keep``, only the
    ``keep`` rows of each pair with the smallest distance are returned (ties to the
    earlier row), pair by pair within each ``dst`` face."""
    order = np.argsort(dst, kind="stable")
    bounds = np.searchsorted(dst[order], np.arange(n + 1))
    out_rows, out_qi, out_nn, out_delta = [], [], [], []
    cloud = np.full(len(src), np.inf)
    for j in np.flatnonzero(np.diff(bounds)):
        pairs = order[bounds[j] : bounds[j + 1]]
        rows, off = _csr_expand(q_count[src[pairs]])
        rows = pairs[rows]
        qi = q_start[src[rows]] + off
        p = q_pts[qi]
        gap = _norm3(np.maximum(0.0, np.maximum(bbox[j, 0] - p, p - bbox[j, 1])))
        near = gap <= upper[rows] * (1 + 1e-9) + 1e-12
        if not near.any():
            continue
        rows, qi = rows[near], qi[near]
        tree = tree_cls(q_pts[q_start[j] : q_start[j] + q_count[j]])
        delta, idx = tree.query(q_pts[qi], k=1)
        np.minimum.at(cloud, rows, delta)
        if keep is not None:
            sel = _smallest_per_group(rows, delta, keep)
            rows, qi, idx, delta = rows[sel], qi[sel], idx[sel], delta[sel]
        out_rows.append(rows)
        out_qi.append(qi)
        out_nn.append(q_start[j] + idx)
        out_delta.append(delta)
    if out_rows:
        rows, qi, nn, delta = (np.concatenate(v) for v in (out_rows, out_qi, out_nn, out_delta))
    else:
        rows, qi, nn, delta = (np.zeros(0, dtype=np.int64),) * 3 + (np.zeros(0),)
    return cloud, rows, qi, nn, delta


#: Rows per point_triangle_distance call in the exact pass (its temporaries stay in cache).
_PTD_CHUNK = 8192


def _triangle_data(model):
    """Triangles grouped by face: corners [T, 3, 3], centroids [T, 3], the largest
    centroid-to-corner distance [T] and each face's first triangle and count [N]."""
    tri_order = np.argsort(model.tri_face_id, kind="stable")
    corner = model.tri_vertices[model.tri_faces[tri_order]]  # [T, 3, 3], grouped by face
    centre = corner.mean(axis=1)
    reach = np.sqrt(np.max(np.sum((corner - centre[:, None, :]) ** 2, axis=2), axis=1))
    t_count = np.bincount(model.tri_face_id, minlength=model.n_faces)
    t_start = np.cumsum(t_count) - t_count
    return corner, centre, reach, t_start, t_count


def _exact_pass(tree_cls, model, q_pts, rows, qi, face, n_pairs, n_tri, upper=None, tri_data=None):
    """Exact distance of point ``qi[r]`` to the ``n_tri`` triangles of ``face[r]`` with
    the nearest centroids (every triangle of faces with fewer), minimised per pair
    ``rows[r]``.

    With ``upper`` (a distance per pair already reached by other means), triangles that
    cannot come closer than it are skipped: those whose centroid distance minus their
    reach (largest centroid-to-corner distance) exceeds ``upper``, with a margin for
    rounding. Their distance could not lower ``min(upper, result)``, which is therefore
    unchanged.
    """
    out = np.full(n_pairs, np.inf)
    if len(rows) == 0:
        return out
    corner, centre, reach, t_start, t_count = _triangle_data(model) if tri_data is None else tri_data
    o = np.argsort(face, kind="stable")
    rows, qi, face = rows[o], qi[o], face[o]
    bounds = np.searchsorted(face, np.arange(model.n_faces + 1))
    slack = 1e-9 * model.diag
    sel_all, ti_all = [], []
    for j in np.flatnonzero(np.diff(bounds)):
        a, b = bounds[j], bounds[j + 1]
        t0, tc = t_start[j], t_count[j]
        if tc <= n_tri:
            ti = np.broadcast_to(t0 + np.arange(tc), (b - a, tc))
            if upper is not None:
                dc = np.linalg.norm(q_pts[qi[a:b], None, :] - centre[ti], axis=2)
        else:
            dc, ti = tree_cls(centre[t0 : t0 + tc]).query(q_pts[qi[a:b]], k=n_tri)
            ti = t0 + ti
        if upper is None:
            sel_all.append(np.repeat(np.arange(a, b), ti.shape[1]))
            ti_all.append(ti.ravel())
        else:
            keep = dc - reach[ti] <= upper[rows[a:b], None] * (1 + 1e-9) + slack
            sel_all.append(np.repeat(np.arange(a, b), keep.sum(axis=1)))
            ti_all.append(ti[keep])
    sel = np.concatenate(sel_all)
    ti = np.concatenate(ti_all)
    d = np.empty(len(sel))
    for s0 in range(0, len(sel), _PTD_CHUNK):  # cache-sized chunks; row-wise, same values
        c = corner[ti[s0 : s0 + _PTD_CHUNK]]
        d[s0 : s0 + _PTD_CHUNK] = point_triangle_distance(q_pts[qi[sel[s0 : s0 + _PTD_CHUNK]]], c[:, 0], c[:, 1], c[:, 2])
    np.minimum.at(out, rows[sel], d)
    return out


# ----------------------------------------------------------------------- normal / all


def normal_cosine(rays: RayStats, closest_cos: np.ndarray, adj_edges: np.ndarray, adj_dihedral: np.ndarray) -> np.ndarray:
    """Symmetric normal cosine ``n_ij`` (module docstring); diagonal 1.

    Shapes
    ------
    -> float [N, N]
    """
    w = rays.hit_area + rays.hit_area.T
    s = rays.cos_area + rays.cos_area.T
    fallback = closest_cos.copy()
    if len(adj_edges):
        cd = np.cos(adj_dihedral)
        fallback[adj_edges[:, 0], adj_edges[:, 1]] = cd
        fallback[adj_edges[:, 1], adj_edges[:, 0]] = cd
    out = np.where(w > 0, s / np.where(w > 0, w, 1.0), fallback)
    out = np.clip(out, -1.0, 1.0)
    np.fill_diagonal(out, 1.0)
    return out


def criteria_matrices(
    model,
    rays_per_face: int = 512,
    ray_eps: float = 1e-5,
    coarse_points: int = 16,
    refine_radius: float = 0.25,
    refine_points: int = 4,
    refine_thickness: float = 8.0,
    refine_triangles: int = 12,
    backend: str = "embree",
    gauge_angle_deg: float = 30.0,
) -> dict:
    """All criterion ingredients of one model as dense matrices.

    Returns
    -------
    dict with ``overlap`` [N, N] (directional), ``min_dist`` [N, N], ``normal`` [N, N],
    ``criteria`` [P, 4] and ``gauge`` [P, 3] in
    :func:`~midsurf_lib.features.bundle.pair_index` order. ``gauge`` holds
    ``[min(f_ij, f_ji), max(f_ij, f_ji), t_ij / L]`` (:class:`~midsurf_lib.features.raycast.RayStats` ``opposing``
    and ``gauge``); a pair that exchanges no opposing ray gets ``f = 0`` and the pair
    distance ``d_ij`` for ``t_ij``.
    """
    rays = cast_inward_rays(model, rays_per_face, ray_eps, backend, gauge_angle_deg)
    dist, closest_cos = min_face_distance(
        model, rays.path_min, coarse_points, refine_radius, refine_points, rays.thickness, refine_thickness,
        refine_triangles,
    )
    normal = normal_cosine(rays, closest_cos, model.adj_edges, model.adj_dihedral)
    n = model.n_faces
    i, j = np.triu_indices(n, 1)
    o = rays.overlap
    crit = np.stack(
        [dist[i, j] / model.diag, normal[i, j], np.minimum(o[i, j], o[j, i]), np.maximum(o[i, j], o[j, i])],
        axis=1,
    )
    f, t = rays.opposing, rays.gauge[i, j]
    t = np.where(np.isfinite(t), t, dist[i, j])
    gauge = np.stack([np.minimum(f[i, j], f[j, i]), np.maximum(f[i, j], f[j, i]), t / model.diag], axis=1)
    return {"overlap": o, "min_dist": dist, "normal": normal, "criteria": crit, "gauge": gauge, "n_rays": rays.n_rays}
