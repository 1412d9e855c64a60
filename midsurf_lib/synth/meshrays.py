"""The ray test of :mod:`midsurf_lib.synth.labels`, cast on a tessellation and refined exactly.

:func:`~midsurf_lib.synth.labels.cast_face_rays` asks OCCT's shape intersector for the
first face each ray meets. Every ray is then tested against every face, and on parts
with many planar faces bounded by B-spline edges (moulded shells) the point-in-face
classification makes that about 5 ms a ray. :class:`MeshRays` casts the same rays (the
same sample points, normals and start offset) against a tessellation of the shape
with Embree (:mod:`midsurf_lib.features.raycast`) to find the face that is met first,
and then intersects the ray with that face exactly (analytically for planes, with an
``IntCurvesFace_Intersector`` of that one face otherwise), so distances and normals are
those of the B-Rep. A ray whose tessellated first hit is the emitting face itself (the
chords of a convex face lie inside the material) is cast again beyond that hit. Where
the tessellation and the exact face disagree (a ray near a face's boundary meets the
neighbour's triangles), that ray is cast again with OCCT's shape intersector, as
``cast_face_rays`` does for every ray. The audit (:mod:`midsurf_lib.synth.audit`) repeats the test
with OCCT's intersector on the written STEP file.
"""

from __future__ import annotations

import numpy as np

from OCP.BRepAdaptor import BRepAdaptor_Surface
from OCP.BRepMesh import BRepMesh_IncrementalMesh
from OCP.BRepTools import BRepTools
from OCP.GeomAbs import GeomAbs_Plane
from OCP.gp import gp_Dir, gp_Lin, gp_Pnt
from OCP.IntCurvesFace import IntCurvesFace_Intersector
from OCP.TopAbs import TopAbs_REVERSED

from midsurf_lib.brep.sampling import _read_triangulation
from midsurf_lib.synth.labels import FaceRays, RayConfig, TaggedShape, _face_samples, _unit_normal

__all__ = ["MeshRays"]

#: Tessellation: linear deflection as a fraction of the thinnest designed wall, and angle.
DEFLECTION_FRACTION = 0.05
ANGULAR_DEFLECTION = 0.3
#: Re-casts allowed past hits on the emitting face.
MAX_RECAST = 3
#: An exact intersection is accepted within this distance (mm) of the tessellated one,
#: plus a few deflections.
MATCH_TOL = 1e-3


class MeshRays:
    """Per-face ray casts of a tagged shape (a drop-in ``cast(i) -> FaceRays`` for ``label_part``).

    Parameters
    ----------
    ts : TaggedShape
    cfg : RayConfig
        Grid, fallback grid and start offset (as in ``cast_face_rays``).
    t_min : float
        Thinnest designed wall (sets the tessellation's deflection).
    """

    def __init__(self, ts: TaggedShape, cfg: RayConfig, t_min: float):
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh

        self.ts, self.cfg = ts, cfg
        self.deflection = DEFLECTION_FRACTION * t_min
        BRepMesh_IncrementalMesh(ts.shape, self.deflection, False, ANGULAR_DEFLECTION, True).Perform()
        verts, tris, owner = [], [], []
        base = 0
        self.faces = ts.faces()
        for i, f in enumerate(self.faces):
            m = _read_triangulation(f)
            if m is None or len(m.triangles) == 0:
                continue
            verts.append(m.nodes)
            tris.append(m.triangles + base)
            owner.append(np.full(len(m.triangles), i, dtype=np.int64))
            base += len(m.nodes)
        BRepTools.Clean_s(ts.shape)  # the written STEP file must not depend on this mesh
        v = np.concatenate(verts)
        self.owner = np.concatenate(owner)
        self.scene = rtcore_scene.EmbreeScene()
        TriangleMesh(self.scene, np.ascontiguousarray(v[np.concatenate(tris)], dtype=np.float32))
        self._surf: dict[int, tuple] = {}
        self._inter: dict[int, IntCurvesFace_Intersector] = {}
        self._shape_inter = None
        #: Rays that needed OCCT's shape intersector (statistics).
        self.fallbacks = 0

    def surf(self, i: int):
        s = self._surf.get(i)
        if s is None:
            face = self.faces[i]
            ad = BRepAdaptor_Surface(face)
            s = self._surf[i] = (face, ad, face.Orientation() == TopAbs_REVERSED, ad.GetType() == GeomAbs_Plane)
        return s

    def _first(self, origins: np.ndarray, dirs: np.ndarray):
        res = self.scene.run(np.ascontiguousarray(origins, dtype=np.float32), np.ascontiguousarray(dirs, dtype=np.float32), output=1)
        prim = res["primID"].astype(np.int64)
        tfar = res["tfar"].astype(np.float64)
        face = np.where(prim >= 0, self.owner[np.maximum(prim, 0)], -1)
        return face, np.where(prim >= 0, tfar, np.inf)

    def _exact(self, j: int, p: gp_Pnt, d, approx: float):
        """``(w, normal)`` of the ray's exact intersection with face ``j`` near ``approx``."""
        face, ad, rev, planar = self.surf(j)
        if planar:
            pln = ad.Plane()
            ax = pln.Axis().Direction()
            nrm = np.array([ax.X(), ax.Y(), ax.Z()])
            den = float(nrm @ d)
            if abs(den) < 1e-12:
                return None
            loc = pln.Location()
            w = float(nrm @ (np.array([loc.X(), loc.Y(), loc.Z()]) - np.array([p.X(), p.Y(), p.Z()]))) / den
            nrm = -nrm if rev else nrm
            return w, nrm
        it = self._inter.get(j)
        if it is None:
            it = self._inter[j] = IntCurvesFace_Intersector(face, 1e-6)
        it.Perform(gp_Lin(p, gp_Dir(*d)), self.cfg.start, 1e9)
        if not it.IsDone() or it.NbPnt() < 1:
            return None
        k = min(range(1, it.NbPnt() + 1), key=lambda k: abs(it.WParameter(k) - approx))
        w = it.WParameter(k)
        _, nj = _unit_normal(ad, it.UParameter(k), it.VParameter(k), rev)
        if nj is None:
            return None
        return w, np.array([nj.X(), nj.Y(), nj.Z()])

    def __call__(self, i: int) -> FaceRays:
        """The rays of face ``i`` (same samples as :func:`~midsurf_lib.synth.labels.cast_face_rays`)."""
        cfg = self.cfg
        face, ad, rev, _ = self.surf(i)
        uv = _face_samples(face, cfg.grid)
        if len(uv) < cfg.min_samples:
            uv = _face_samples(face, cfg.fallback_grid)
        pts, nrm, idx = [], [], []
        for k, (u, v) in enumerate(uv):
            p, n = _unit_normal(ad, u, v, rev)
            if n is not None:
                pts.append(p)
                nrm.append(np.array([n.X(), n.Y(), n.Z()]))
                idx.append(k)
        hit = np.full(len(uv), -1, dtype=np.int64)
        dist = np.full(len(uv), np.inf)
        cos = np.zeros(len(uv))
        if not pts:
            return FaceRays(hit, dist, cos)
        o = np.array([[p.X(), p.Y(), p.Z()] for p in pts])
        n = np.array(nrm)
        d = -n
        offset = np.full(len(o), cfg.start)
        face_id, t = self._first(o + offset[:, None] * d, d)
        for _ in range(MAX_RECAST):
            again = face_id == i
            if not again.any():
                break
            offset[again] += t[again] + 1e-6
            f2, t2 = self._first(o[again] + offset[again][:, None] * d[again], d[again])
            face_id[again], t[again] = f2, t2
        tol = MATCH_TOL + 4 * self.deflection
        for k, (p, j) in enumerate(zip(pts, face_id)):
            ex = None
            if j >= 0 and j != i:
                ex = self._exact(int(j), p, d[k], offset[k] + t[k])
                if ex is not None and abs(ex[0] - offset[k] - t[k]) > tol:
                    ex = None
            if ex is None:
                j, ex = self._occt(p, d[k])
                if ex is None:
                    continue
            hit[idx[k]], dist[idx[k]], cos[idx[k]] = j, ex[0], float(n[k] @ ex[1])
        return FaceRays(hit, dist, cos)

    def _occt(self, p: gp_Pnt, d):
        """First hit of one ray with OCCT's shape intersector: ``(face, (w, normal))``."""
        from OCP.IntCurvesFace import IntCurvesFace_ShapeIntersector

        self.fallbacks += 1
        if self._shape_inter is None:
            self._shape_inter = IntCurvesFace_ShapeIntersector()
            self._shape_inter.Load(self.ts.shape, 1e-6)
        si = self._shape_inter
        si.PerformNearest(gp_Lin(p, gp_Dir(*d)), self.cfg.start, 1e9)
        if not si.IsDone() or si.NbPnt() < 1:
            return -1, None
        j = self.ts.index(si.Face(1))
        if j < 0:
            return -1, None
        _, ad, rev, _ = self.surf(j)
        _, nj = _unit_normal(ad, si.UParameter(1), si.VParameter(1), rev)
        if nj is None:
            return -1, None
        return j, (si.WParameter(1), np.array([nj.X(), nj.Y(), nj.Z()]))
