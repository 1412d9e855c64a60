"""Batched first-hit ray casting against a model's tessellation.

One function, :func:`first_hits`, answers "which triangle does each ray meet first, and
how far away" for a whole batch of rays in one call. The default backend is Intel Embree
through the maintained ``embreex`` binding (single precision, double-sided triangles).
A brute-force NumPy backend (Moller-Trumbore, chunked) gives the same answer on small
meshes; it exists as a reference for the tests and as a fallback where ``embreex`` is
missing, not for production sizes.

:func:`cast_inward_rays` casts every face's inward rays of a model in one call and
reduces them to the pair matrices of :class:`RayStats` (overlap, exchanged normals,
shortest path, opposing coverage, ray gauge) that the pair criteria are built from.

:func:`stratified_ray_origins` places ray origins on each face's triangles with a
deterministic, area-stratified pattern (sub-triangle centroids), so that area fractions
measured with rays converge like a quadrature rule rather than like Monte Carlo.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

__all__ = ["RayStats", "cast_inward_rays", "first_hits", "stratified_ray_origins", "triangle_normals"]

_NO_HIT = -1


def triangle_normals(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals and areas of triangles.

    Shapes
    ------
    vertices [V, 3], faces [T, 3] -> normals [T, 3] (zero for degenerate triangles), areas [T]
    """
    a, b, c = vertices[faces[:, 0]], vertices[faces[:, 1]], vertices[faces[:, 2]]
    cross = np.cross(b - a, c - a)
    dbl = np.linalg.norm(cross, axis=1)
    normals = np.where(dbl[:, None] > 0, cross / np.maximum(dbl, 1e-300)[:, None], 0.0)
    return normals, 0.5 * dbl


@lru_cache(maxsize=64)
def _subtriangle_centroids(k: int) -> np.ndarray:
    """Barycentric coordinates ``[k*k, 3]`` of the centroids of the ``k*k`` congruent
    sub-triangles of the regular ``k``-subdivision of a triangle (all of equal area)."""
    pts = []
    for i in range(k):
        for j in range(k - i):
            pts.append(((i + 1 / 3) / k, (j + 1 / 3) / k))  # upward sub-triangles
            if i + j <= k - 2:
                pts.append(((i + 2 / 3) / k, (j + 2 / 3) / k))  # downward ones
    uv = np.array(pts)
    return np.column_stack([1.0 - uv.sum(1), uv[:, 0], uv[:, 1]])


def stratified_ray_origins(
    vertices: np.ndarray,
    faces: np.ndarray,
    face_id: np.ndarray,
    n_faces: int,
    rays_per_face: int,
    max_level: int = 32,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Area-stratified points on every face's triangles, with their area weights.

    Triangle ``t`` of face ``f`` gets ``k_t**2`` points, the centroids of its regular
    ``k_t``-subdivision, with ``k_t = clip(round(sqrt(R * a_t / A_f)), 1, max_level)``
    (``R`` = ``rays_per_face``, ``a_t`` its area, ``A_f`` the face's tessellated area);
    every point carries the weight ``a_t / k_t**2``, so the weights of a face sum to its
    tessellated area exactly. A face therefore gets about ``R`` points, and at least one
    per triangle.

    Shapes
    ------
    vertices [V, 3], faces [T, 3], face_id [T] ->
    points [M, 3], normals [M, 3] (outward unit triangle normal), weights [M],
    owner [M] (face id of each point).
    """
    normals, areas = triangle_normals(vertices, faces)
    face_area = np.bincount(face_id, weights=areas, minlength=n_faces)
    share = areas / np.maximum(face_area[face_id], 1e-300)
    level = np.clip(np.rint(np.sqrt(rays_per_face * share)), 1, max_level).astype(np.int64)
    out_p, out_n, out_w, out_f = [], [], [], []
    for k in np.unique(level):
        tris = np.flatnonzero(level == k)
        bary = _subtriangle_centroids(int(k))  # [k*k, 3]
        corners = vertices[faces[tris]]  # [t, 3, 3]
        pts = np.einsum("sc,tcd->tsd", bary, corners).reshape(-1, 3)
        out_p.append(pts)
        out_n.append(np.repeat(normals[tris], len(bary), axis=0))
        out_w.append(np.repeat(areas[tris] / (k * k), len(bary)))
        out_f.append(np.repeat(face_id[tris], len(bary)))
    points = np.concatenate(out_p)
    owner = np.concatenate(out_f)
    order = np.argsort(owner, kind="stable")
    return (
        points[order],
        np.concatenate(out_n)[order],
        np.concatenate(out_w)[order],
        owner[order],
    )


def first_hits(
    vertices: np.ndarray,
    faces: np.ndarray,
    origins: np.ndarray,
    directions: np.ndarray,
    backend: str = "embree",
) -> tuple[np.ndarray, np.ndarray]:
    """First triangle met by each ray (triangles are hit from either side).

    Parameters
    ----------
    vertices : float array [V, 3]
    faces : int array [T, 3]
    origins, directions : float arrays [R, 3]
        Directions need not be unit; distances are returned in units of ``|direction|``.
    backend : {"embree", "numpy"}
        ``"embree"`` (one batched Embree call) or the brute-force NumPy reference.

    Returns
    -------
    prim : int64 array [R]
        Index of the first triangle hit, ``-1`` for rays that leave the mesh.
    tfar : float64 array [R]
        Ray parameter of the hit (``inf`` for misses).
    """
    if len(origins) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0)
    if backend == "embree":
        try:
            return _first_hits_embree(vertices, faces, origins, directions)
        except ImportError:  # pragma: no cover - embreex is a declared dependency
            backend = "numpy"
    if backend == "numpy":
        return _first_hits_numpy(vertices, faces, origins, directions)
    raise ValueError(f"unknown ray-casting backend {backend!r}")


def _first_hits_embree(vertices, faces, origins, directions):
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    scene = rtcore_scene.EmbreeScene()
    TriangleMesh(scene, np.ascontiguousarray(vertices[faces], dtype=np.float32))
    res = scene.run(
        np.ascontiguousarray(origins, dtype=np.float32),
        np.ascontiguousarray(directions, dtype=np.float32),
        output=1,
    )
    prim = res["primID"].astype(np.int64)
    tfar = res["tfar"].astype(np.float64)
    miss = prim < 0
    prim[miss] = _NO_HIT
    tfar[miss] = np.inf
    return prim, tfar


def _first_hits_numpy(vertices, faces, origins, directions, chunk: int = 2_000_000):
    """Moller-Trumbore against every triangle, in chunks of rays x triangles."""
    a = vertices[faces[:, 0]]
    e1 = vertices[faces[:, 1]] - a
    e2 = vertices[faces[:, 2]] - a
    n_rays, n_tris = len(origins), len(faces)
    prim = np.full(n_rays, _NO_HIT, dtype=np.int64)
    tbest = np.full(n_rays, np.inf)
    step = max(1, chunk // max(n_tris, 1))
    for s in range(0, n_rays, step):
        o = origins[s : s + step, None, :]
        d = directions[s : s + step, None, :]
        p = np.cross(d, e2[None])
        det = np.einsum("rtk,tk->rt", p, e1)
        ok = np.abs(det) > 1e-14
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        tv = o - a[None]
        u = np.einsum("rtk,rtk->rt", tv, p) * inv
        q = np.cross(tv, e1[None])
        v = np.einsum("rtk,rtk->rt", np.broadcast_to(d, q.shape), q) * inv
        t = np.einsum("rtk,tk->rt", q, e2) * inv
        hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
        t = np.where(hit, t, np.inf)
        k = np.argmin(t, axis=1)
        tk = t[np.arange(len(k)), k]
        found = np.isfinite(tk)
        prim[s : s + step][found] = k[found]
        tbest[s : s + step][found] = tk[found]
    return prim, tbest


@dataclass(frozen=True)
class RayStats:
    """Directional results of the inward ray cast, as dense ``[N, N]`` matrices.

    Attributes
    ----------
    overlap : float [N, N]
        ``o_ij``: area fraction of face i whose first hit is face j (diagonal 0).
    hit_area : float [N, N]
        Area of face i (model units squared) whose first hit is face j.
    cos_area : float [N, N]
        Sum over those rays of ``weight * (nu_origin . nu_hit)``.
    path_min : float [N, N]
        Shortest ray path from face i to face j (``inf`` where no ray), from the face
        itself (the start offset is added back).
    opposing : float [N, N]
        ``f_ij``: area fraction of face i whose first hit is face j *opposing* the ray
        (the hit triangle's outward normal within ``gauge_angle_deg`` of the ray
        direction: the two faces look away from each other across the material).
        ``o_ij`` counts every first hit, whatever the angle.
    gauge : float [N, N]
        Symmetric ray gauge ``t_ij``: the area-weighted median path of the opposing rays
        exchanged by faces i and j, both directions pooled (``inf`` where none): the
        local wall thickness between the two faces.
    thickness : float
        Area-weighted median ray path: the model's typical wall thickness (``inf``
        when no ray hit another face).
    n_rays : int
    """

    overlap: np.ndarray
    hit_area: np.ndarray
    cos_area: np.ndarray
    path_min: np.ndarray
    opposing: np.ndarray
    gauge: np.ndarray
    thickness: float
    n_rays: int


def _pair_medians(key: np.ndarray, values: np.ndarray, weights: np.ndarray, size: int) -> np.ndarray:
    """Weighted median of ``values`` per ``key`` (flat ``[size]``, ``inf`` for absent keys).

    >>> _pair_medians(np.array([0, 0, 0, 2]), np.array([3.0, 1.0, 2.0, 5.0]), np.ones(4), 3).tolist()
    [2.0, inf, 5.0]
    """
    out = np.full(size, np.inf)
    if not len(key):
        return out
    order = np.lexsort((values, key))
    key, values, cw = key[order], values[order], np.cumsum(weights[order])
    uniq, start = np.unique(key, return_index=True)
    end = np.append(start[1:], len(key)) - 1
    before = np.where(start > 0, cw[np.maximum(start - 1, 0)], 0.0)
    pos = np.searchsorted(cw, before + 0.5 * (cw[end] - before))
    out[uniq] = values[np.clip(pos, start, end)]
    return out


def cast_inward_rays(model, rays_per_face: int = 512, ray_eps: float = 1e-5, backend: str = "embree",
                     gauge_angle_deg: float = 30.0) -> RayStats:  # fmt: skip
    """Cast one inward ray per stratified origin of every face, in one batched call.

    Parameters
    ----------
    model : Model
    rays_per_face : int
        Target number of rays per face (see :func:`stratified_ray_origins`).
    ray_eps : float
        Start offset inside the solid, as a fraction of the diagonal ``L``.
    backend : {"embree", "numpy"}
    gauge_angle_deg : float
        Largest angle between a ray and the outward normal of the face it exits through
        for the hit to count as opposing (``opp_area``, ``gauge``).

    Returns
    -------
    RayStats
        All matrices ``[N, N]``; the definitions of overlap, normal cosine and path are in
        :mod:`midsurf_lib.features.criteria`.
    """
    n = model.n_faces
    verts, tris, fid = model.tri_vertices, model.tri_faces, model.tri_face_id
    pts, nrm, w, owner = stratified_ray_origins(verts, tris, fid, n, rays_per_face)
    eps = ray_eps * model.diag
    prim, tfar = first_hits(verts, tris, pts - eps * nrm, -nrm, backend=backend)
    tri_n, _ = triangle_normals(verts, tris)
    hit = prim >= 0
    src, dst = owner[hit], fid[prim[hit]]
    other = src != dst
    src, dst = src[other], dst[other]
    wh = w[hit][other]
    cos = np.einsum("rk,rk->r", nrm[hit][other], tri_n[prim[hit][other]])
    key = src * n + dst
    hit_area = np.bincount(key, weights=wh, minlength=n * n).reshape(n, n)
    cos_area = np.bincount(key, weights=wh * cos, minlength=n * n).reshape(n, n)
    face_area = np.bincount(owner, weights=w, minlength=n)
    overlap = hit_area / np.maximum(face_area, 1e-300)[:, None]
    length = tfar[hit][other] + eps
    path = np.full(n * n, np.inf)
    np.minimum.at(path, key, length)
    thickness = float(_pair_medians(np.zeros(len(length), np.int64), length, wh, 1)[0])
    opp = cos <= -np.cos(np.radians(gauge_angle_deg))
    opposing = np.bincount(key[opp], weights=wh[opp], minlength=n * n).reshape(n, n)
    opposing /= np.maximum(face_area, 1e-300)[:, None]
    lo, hi = np.minimum(src[opp], dst[opp]), np.maximum(src[opp], dst[opp])
    gauge = _pair_medians(lo * n + hi, length[opp], wh[opp], n * n).reshape(n, n)
    gauge = np.minimum(gauge, gauge.T)
    return RayStats(
        overlap=np.clip(overlap, 0.0, 1.0),
        hit_area=hit_area,
        cos_area=cos_area,
        path_min=path.reshape(n, n),
        opposing=np.clip(opposing, 0.0, 1.0),
        gauge=gauge,
        thickness=thickness,
        n_rays=len(pts),
    )
