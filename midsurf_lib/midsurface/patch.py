"""One group's patch: ray casting, gmsh remeshing of the chosen side, projection, trimming.

Steps 1-3 of the algorithm in :mod:`midsurf_lib.midsurface`.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Sequence

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from midsurf_lib.errors import MidSurfError


class _Rays:
    """First-hit queries against the model's tessellation (Embree), exact in float64."""

    def __init__(self, model):
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh

        self.v = np.asarray(model.tri_vertices, dtype=float)
        self.f = np.asarray(model.tri_faces, dtype=np.int64)
        self.face_id = np.asarray(model.tri_face_id, dtype=np.int64)
        a, b, c = self.v[self.f[:, 0]], self.v[self.f[:, 1]], self.v[self.f[:, 2]]
        cr = np.cross(b - a, c - a)
        self.tri_normal = cr / np.maximum(np.linalg.norm(cr, axis=1), 1e-300)[:, None]
        self.scene = rtcore_scene.EmbreeScene()
        TriangleMesh(self.scene, np.ascontiguousarray(self.v[self.f], dtype=np.float32))
        cfg = model.config
        self.deflection = min(cfg.linear_deflection * model.diag, cfg.max_linear_deflection)
        self.eps = 1e-6 * model.diag

    def first(self, origins: np.ndarray, dirs: np.ndarray, skip_faces: np.ndarray | None = None):
        """Triangle index (-1 on a miss) and distance of the first hit of each ray.

        Hits on ``skip_faces`` (bool per face id) closer than a few tessellation
        deflections are skipped: an origin on the exact surface of a convex face can lie
        just outside its own chordal tessellation.
        """
        o = np.asarray(origins, float).copy()
        d = np.asarray(dirs, float)
        n = len(o)
        prim = np.full(n, -1, dtype=np.int64)
        dist = np.full(n, np.inf)
        if n == 0:
            return prim, dist
        travelled = np.zeros(n)
        todo = np.arange(n)
        for _ in range(4):
            start = o[todo] + self.eps * d[todo]
            res = self.scene.run(
                np.ascontiguousarray(start, dtype=np.float32), np.ascontiguousarray(d[todo], dtype=np.float32), output=1
            )
            p = res["primID"].astype(np.int64)
            hit = p >= 0
            t = np.full(len(todo), np.inf)
            t[hit] = self._exact_t(start[hit], d[todo][hit], p[hit])
            again = np.zeros(len(todo), dtype=bool)
            if skip_faces is not None:
                own = hit & skip_faces[self.face_id[np.maximum(p, 0)]] & (travelled[todo] + t < 4 * self.deflection + 10 * self.eps)
                again = own
            fin = ~again
            prim[todo[fin]] = np.where(hit[fin], p[fin], -1)
            dist[todo[fin]] = np.where(hit[fin], travelled[todo[fin]] + self.eps + t[fin], np.inf)
            if not again.any():
                break
            moved = todo[again]
            step = t[again] + self.eps
            o[moved] = start[again] + step[:, None] * d[moved]
            travelled[moved] += self.eps + step
            todo = moved
        return prim, dist

    #: Directions of the inside test (not along the axes, where CAD faces and edges lie).
    _PROBES = np.array([[0.5773, 0.5774, 0.5773], [-0.6022, 0.3713, 0.7068], [0.2213, -0.8704, -0.4398]])

    def inside(self, points: np.ndarray, tol: float = 0.0) -> np.ndarray:
        """Which points lie inside the solid (or within ``tol`` of its surface).

        Inside: the first surface a ray from the point meets is left through its outward
        side, in at least two of three directions. Near: along one of the three axes or
        the three probe directions, the surface crosses the segment of half-length ``tol``
        centred on the point (so a point counted near is within ``tol``; a point on a face
        is near, whichever way the rays leave it).

        Shapes:
            points: [p, 3] -> [p] bool.
        """
        pts = np.asarray(points, float).reshape(-1, 3)
        votes = np.zeros(len(pts), dtype=int)
        near = np.zeros(len(pts), dtype=bool)
        probes = self._PROBES / np.linalg.norm(self._PROBES, axis=1, keepdims=True)
        for d in probes:
            dirs = np.repeat(d[None], len(pts), axis=0)
            prim, _ = self.first(pts, dirs)
            votes += (prim >= 0) & (np.einsum("ij,ij->i", self.tri_normal[np.maximum(prim, 0)], dirs) > 0)
        if tol > 0:  # a surface within tol of the point, on either side along each direction
            for d in np.concatenate([probes, np.eye(3)]):
                dirs = np.repeat(d[None], len(pts), axis=0)
                _, dist = self.first(pts - tol * dirs, dirs)
                near |= dist <= 2.0 * tol
        return (votes >= 2) | near

    def _exact_t(self, o, d, p):
        a = self.v[self.f[p, 0]]
        nrm = self.tri_normal[p]
        den = np.einsum("ij,ij->i", d, nrm)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.einsum("ij,ij->i", a - o, nrm) / den
        bad = ~np.isfinite(t) | (t < 0)
        if bad.any():  # grazing hits: fall back to Embree's own distance
            res = self.scene.run(
                np.ascontiguousarray(o[bad], np.float32), np.ascontiguousarray(d[bad], np.float32), output=1
            )
            t[bad] = res["tfar"].astype(float)
        return t


_GMSH_NUMBERS = (
    "General.Terminal",
    "Mesh.MeshSizeMax",
    "Mesh.MeshSizeMin",
    "Mesh.MeshSizeFromCurvature",
    "Mesh.MeshSizeExtendFromBoundary",
    "Mesh.Algorithm",
    "Mesh.MeshOnlyVisible",
)


_GMSH_STRINGS = ("Geometry.OCCTargetUnit",)


def _write_brep(shape, path: Path) -> Path:
    """The solid as an OCCT ``.brep`` file for gmsh (exact geometry, no unit conversion,
    no STEP translator); the module's only Open CASCADE call."""
    from OCP.BRepTools import BRepTools

    if not BRepTools.Write_s(shape, str(path)):
        raise MidSurfError(f"could not write the solid to {path}")
    return path


class _Gmsh:
    """The chosen sides meshed with gmsh on the exact surfaces; one model per build."""

    def __init__(self, model, faces: Sequence[int], h: float):
        import gmsh

        self.gmsh = gmsh
        self._own = not gmsh.isInitialized()
        if self._own:
            # interruptible=False keeps Python's SIGINT handler: gmsh would set SIG_DFL and never restore it
            gmsh.initialize(readConfigFiles=False, interruptible=False)
        self._prev_model = None
        try:
            self._prev_model = gmsh.model.getCurrent()
        except Exception:
            self._prev_model = None
        self.name = f"midsurf_{id(self)}"
        # options this builder sets are restored on close (gmsh state is global)
        self._saved_num = {k: gmsh.option.getNumber(k) for k in _GMSH_NUMBERS}
        self._saved_str = {k: gmsh.option.getString(k) for k in _GMSH_STRINGS}
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add(self.name)
        try:
            with tempfile.TemporaryDirectory() as tmp:
                path = _write_brep(model.shape, Path(tmp) / "solid.brep")
                gmsh.option.setString("Geometry.OCCTargetUnit", "")
                gmsh.model.occ.importShapes(str(path))
            gmsh.model.occ.synchronize()
            self.tag = self._match_faces(model)
            keep = {self.tag[f] for f in faces}
            # mesh only the chosen sides (the other surfaces stay for exact distance queries)
            hide = [(2, t) for _, t in gmsh.model.getEntities(2) if t not in keep]
            gmsh.model.setVisibility(gmsh.model.getEntities(3) + hide, 0, recursive=False)
            gmsh.option.setNumber("Mesh.MeshOnlyVisible", 1)
            gmsh.option.setNumber("Mesh.MeshSizeMax", h)
            gmsh.option.setNumber("Mesh.MeshSizeMin", 0.2 * h)
            gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 12)
            gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
            gmsh.option.setNumber("Mesh.Algorithm", 6)
            gmsh.model.mesh.generate(2)
        except Exception as exc:
            self.close()
            if isinstance(exc, MidSurfError):
                raise
            raise MidSurfError(f"{model.name}: gmsh could not mesh the mid-surface sides ({exc})") from None

    def _match_faces(self, model) -> dict[int, int]:
        gm = self.gmsh.model
        ents = [t for _, t in gm.getEntities(2)]
        if len(ents) != model.n_faces:
            raise MidSurfError(f"{model.name}: gmsh sees {len(ents)} faces, the model has {model.n_faces}")
        cent = np.array([gm.occ.getCenterOfMass(2, t) for t in ents])
        area = np.array([gm.occ.getMass(2, t) for t in ents])
        scale = model.diag
        cost = np.linalg.norm(model.centroid[:, None, :] - cent[None], axis=2) / scale + np.abs(
            model.area[:, None] - area[None]
        ) / np.maximum(model.area[:, None], 1e-30)
        from scipy.optimize import linear_sum_assignment

        r, c = linear_sum_assignment(cost)
        if cost[r, c].max() > 1e-3:
            raise MidSurfError(f"{model.name}: could not match gmsh surfaces to canonical face ids")
        return {int(i): int(ents[j]) for i, j in zip(r, c)}

    def face_mesh(self, face: int):
        """Node tags, coordinates, surface normals (unoriented) and triangles of a face."""
        gm = self.gmsh.model
        tag = self.tag[face]
        ntags, xyz, par = gm.mesh.getNodes(2, tag, includeBoundary=True, returnParametricCoord=True)
        ntags = np.asarray(ntags, dtype=np.int64)
        xyz = np.asarray(xyz, float).reshape(-1, 3)
        nrm = np.asarray(gm.getNormal(tag, par), float).reshape(-1, 3)
        etypes, _, enodes = gm.mesh.getElements(2, tag)
        tris = np.zeros((0, 3), dtype=np.int64)
        for et, en in zip(etypes, enodes):
            if et == 2:
                tris = np.asarray(en, dtype=np.int64).reshape(-1, 3)
        return ntags, xyz, nrm, tris

    def closest(self, face: int, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Closest points on the exact surface of ``face`` and the unit normals there."""
        gm = self.gmsh.model
        tag = self.tag[face]
        cp, par = gm.getClosestPoint(2, tag, np.asarray(points, float).ravel().tolist())
        nrm = np.asarray(gm.getNormal(tag, par), float).reshape(-1, 3)
        return np.asarray(cp, float).reshape(-1, 3), nrm

    def close(self) -> None:
        gmsh = self.gmsh
        try:
            gmsh.model.setCurrent(self.name)
            gmsh.model.remove()
        except Exception:
            pass
        for k, v in self._saved_num.items():
            gmsh.option.setNumber(k, v)
        for k, v in self._saved_str.items():
            gmsh.option.setString(k, v)
        if self._own:
            try:
                gmsh.finalize()
            except Exception:
                pass
        elif self._prev_model:
            try:
                gmsh.model.setCurrent(self._prev_model)
            except Exception:
                pass


def _see(rays: _Rays, model, origins, normals, own: np.ndarray, other: np.ndarray, cos_max: float):
    """Which rays from ``origins`` along ``-normals`` see the ``other`` side; distances."""
    d = -np.asarray(normals, float)
    prim, dist = rays.first(origins, d, skip_faces=own)
    hit = prim >= 0
    fid = np.where(hit, rays.face_id[np.maximum(prim, 0)], -1)
    ok = hit & other[np.maximum(fid, 0)]
    cosang = np.einsum("ij,ij->i", rays.tri_normal[np.maximum(prim, 0)], d)
    ok &= cosang >= cos_max
    return ok, dist, fid, prim


def _face_components(model, faces: Sequence[int]) -> int:
    s = set(faces)
    idx = {f: k for k, f in enumerate(faces)}
    rows, cols = [], []
    for i, j in np.asarray(model.adj_edges).reshape(-1, 2):
        if int(i) in s and int(j) in s:
            rows.append(idx[int(i)])
            cols.append(idx[int(j)])
    g = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(len(faces), len(faces)))
    return int(connected_components(g, directed=False)[0])


def _group_patch(model, rays, gm, side_faces, own, other, cos_max):
    """Nodes, outward normals, triangles of one side's gmsh mesh, and what each node sees."""
    tags_all, xyz_all, nrm_all, tris_all = [], [], [], []
    for f in side_faces:
        ntags, xyz, nrm, tris = gm.face_mesh(f)
        if len(tris) == 0:
            gm.unmeshed.append(int(f))
            continue
        # orient the surface normals outward with the model's outward-wound tessellation
        sel = rays.face_id == f
        cent = rays.v[rays.f[sel]].mean(axis=1)
        _, near = cKDTree(cent).query(xyz)
        sign = np.sign(np.einsum("ij,ij->i", nrm, rays.tri_normal[sel][near]).sum()) or 1.0
        nrm = sign * nrm
        # wind every triangle outward (with this face's normals at its nodes)
        order = np.argsort(ntags)
        loc = order[np.searchsorted(ntags[order], tris)]
        cr = np.cross(xyz[loc[:, 1]] - xyz[loc[:, 0]], xyz[loc[:, 2]] - xyz[loc[:, 0]])
        flip = np.einsum("ij,ij->i", cr, nrm[loc].sum(axis=1)) < 0
        tris = tris.copy()
        tris[flip] = tris[flip][:, [0, 2, 1]]
        tags_all.append(ntags)
        xyz_all.append(xyz)
        nrm_all.append(nrm)
        tris_all.append(tris)
    if not tris_all:
        return None
    # one node per gmsh node tag; a node on an edge shared by two faces of the side gets
    # the mean of their normals
    tags = np.concatenate(tags_all)
    uniq, first, inv = np.unique(tags, return_index=True, return_inverse=True)
    p = np.concatenate(xyz_all)[first]
    n = np.zeros((len(uniq), 3))
    np.add.at(n, inv.reshape(-1), np.concatenate(nrm_all))
    n /= np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]
    tris = np.searchsorted(uniq, np.concatenate(tris_all)).astype(np.int64)
    ok, dist, fid, prim = _see(rays, model, p, n, own, other, cos_max)
    if not ok.all():
        # a node on an edge of its face can shoot exactly through an edge of the other
        # side (a flange meeting a bend at the tangent line); retry from just inside
        centre = np.zeros_like(p)
        count = np.zeros(len(p))
        tc = p[tris].mean(axis=1)
        for c in range(3):
            np.add.at(centre, tris[:, c], tc)
            np.add.at(count, tris[:, c], 1)
        bad = np.flatnonzero(~ok & (count > 0))
        if len(bad):
            inward = centre[bad] / count[bad, None] - p[bad]
            o2 = p[bad] + 1e-3 * inward
            ok2, dist2, fid2, _ = _see(rays, model, o2, n[bad], own, other, cos_max)
            ok[bad[ok2]] = True
            dist[bad[ok2]] = dist2[ok2] + np.einsum("ij,ij->i", o2[ok2] - p[bad[ok2]], -n[bad[ok2]])
            fid[bad[ok2]] = fid2[ok2]
    dist = _refine_distance(model, gm, p, -n, dist, fid, ok, rays)
    ok &= np.isfinite(dist) & (dist > 0)
    t = np.where(ok, dist, 0.0)
    hit = set(np.unique(fid[ok]).tolist())
    p, n, tris, t, ok = _clip_to_opposition(model, rays, gm, p, n, tris, t, ok, own, other, cos_max)
    return p, n, tris, t, ok, hit


def _clip_to_opposition(model, rays, gm, p, n, tris, t, ok, own, other, cos_max, steps: int = 8, snap: float = 0.15):
    """Cut triangles that straddle the trim line instead of dropping them.

    On every mesh edge from a node that sees the other side to one that does not, the
    crossing is found by bisection with rays (``steps`` halvings, from interpolated
    points and normals); crossings closer than ``snap`` (fraction of the edge) to the
    seeing node are snapped onto it. Each straddling triangle is then clipped to its
    seeing part (a triangle or a quadrilateral split in two), sharing the crossing nodes
    with its neighbours, so the patch boundary follows the trim line within
    ``2**-steps`` of an element instead of a staircase of whole triangles.
    """
    cnt = ok[tris].sum(axis=1)
    partial = np.flatnonzero((cnt > 0) & (cnt < 3))
    if len(partial) == 0:
        return p, n, tris, t, ok
    e = np.concatenate([tris[partial][:, [0, 1]], tris[partial][:, [1, 2]], tris[partial][:, [2, 0]]])
    e = e[ok[e[:, 0]] != ok[e[:, 1]]]
    e = np.where(ok[e[:, 0]][:, None], e, e[:, ::-1])  # (seeing, blind)
    e = np.unique(e, axis=0)
    v, w = e[:, 0], e[:, 1]
    lo = np.zeros(len(e))
    hi = np.ones(len(e))
    t_lo = t[v].copy()
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        q = (1 - mid)[:, None] * p[v] + mid[:, None] * p[w]
        nq = (1 - mid)[:, None] * n[v] + mid[:, None] * n[w]
        nq /= np.maximum(np.linalg.norm(nq, axis=1), 1e-300)[:, None]
        sees, dist, _, _ = _see(rays, model, q, nq, own, other, cos_max)
        sees &= np.isfinite(dist)
        lo = np.where(sees, mid, lo)
        hi = np.where(sees, hi, mid)
        t_lo = np.where(sees, dist, t_lo)
    snapped = lo < snap
    new = np.flatnonzero(~snapped)
    q = (1 - lo[new])[:, None] * p[v[new]] + lo[new][:, None] * p[w[new]]
    nq = (1 - lo[new])[:, None] * n[v[new]] + lo[new][:, None] * n[w[new]]
    nq /= np.maximum(np.linalg.norm(nq, axis=1), 1e-300)[:, None]
    base = len(p)
    cross = {}
    for k, (a, b) in enumerate(e):
        cross[(int(a), int(b))] = int(a) if snapped[k] else None
    for r, k in enumerate(new):
        cross[(int(e[k, 0]), int(e[k, 1]))] = base + r
    p = np.concatenate([p, q])
    n = np.concatenate([n, nq])
    t = np.concatenate([t, t_lo[new]])
    ok = np.concatenate([ok, np.ones(len(new), bool)])
    out = []
    for tri in tris[partial]:
        poly = []
        for u, x in ((tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0])):
            u, x = int(u), int(x)
            if ok[u]:
                poly.append(u)
            if ok[u] != ok[x]:
                poly.append(cross[(u, x)] if ok[u] else cross[(x, u)])
        clean = [a for k, a in enumerate(poly) if a != poly[k - 1]] if len(poly) > 1 else poly
        for k in range(1, len(clean) - 1):
            out.append((clean[0], clean[k], clean[k + 1]))
    keep = np.setdiff1d(np.arange(len(tris)), partial)
    tris = np.concatenate([tris[keep], np.array(out, dtype=np.int64).reshape(-1, 3)])
    tris = tris[(tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2])]
    return p, n, tris, t, ok


def _refine_distance(model, gm, o, d, dist, fid, ok, rays):
    """Hit distances on the exact surface for curved hit faces (tangent-plane step)."""
    dist = dist.copy()
    for f in np.unique(fid[ok]):
        if model.surface_type[f] == 0:  # planar: the tessellation is exact
            continue
        sel = np.flatnonzero(ok & (fid == f))
        q = o[sel] + dist[sel, None] * d[sel]
        try:
            qs, m = gm.closest(int(f), q)
        except Exception:
            continue
        den = np.einsum("ij,ij->i", d[sel], m)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.einsum("ij,ij->i", qs - o[sel], m) / den
        good = np.isfinite(t) & (np.abs(t - dist[sel]) < 4 * rays.deflection + 1e-9 * model.diag)
        dist[sel[good]] = t[good]
    return dist
