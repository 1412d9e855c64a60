"""Tagged operations the ``synth-4`` families share: per-edge fillets, common, face lookup, splits.

Everything here keeps the construction tags of :mod:`midsurf_lib.synth.labels` through
OCCT history (:func:`~midsurf_lib.synth.labels.propagate`): fillet faces (edge rounds,
root fillets) are lateral, split pieces inherit the tags of the face they came from.
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from OCP.BRep import BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Curve, BRepAdaptor_Surface
from OCP.BRepAlgoAPI import BRepAlgoAPI_Common
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge
from OCP.BRepFilletAPI import BRepFilletAPI_MakeFillet
from OCP.BRepTopAdaptor import BRepTopAdaptor_FClass2d
from OCP.ElSLib import ElSLib
from OCP.GeomAbs import GeomAbs_Line, GeomAbs_Plane
from OCP.gp import gp_Pnt, gp_Pnt2d
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_IN, TopAbs_ON
from OCP.TopExp import TopExp
from OCP.TopoDS import TopoDS
from OCP.TopTools import TopTools_IndexedDataMapOfShapeListOfShape

from midsurf_lib.errors import MidSurfError
from midsurf_lib.synth.labels import LATERAL_TAG, TaggedShape, _boolean, propagate, split_faces
from midsurf_lib.synth.primitives import face_point_normal

__all__ = [
    "EdgeInfo",
    "edge_infos",
    "fillet_where",
    "common",
    "face_at",
    "plane_line",
    "split_planes",
    "placed",
    "between",
]


class EdgeInfo:
    """Geometry of one edge of a tagged shape: ends, midpoint, direction (lines), faces.

    Attributes
    ----------
    edge : TopoDS_Edge
    mid, p0, p1 : ndarray (3,)
        Midpoint and end points.
    direction : ndarray (3,) or None
        Unit direction of a straight edge, ``None`` for curves.
    length : float
    faces : tuple of int
        Canonical ids of the faces bounded by the edge.
    """

    def __init__(self, edge, faces):
        c = BRepAdaptor_Curve(edge)
        t0, t1 = c.FirstParameter(), c.LastParameter()
        pts = [c.Value(t) for t in (t0, 0.5 * (t0 + t1), t1)]
        self.edge = edge
        self.p0, self.mid, self.p1 = (np.array([p.X(), p.Y(), p.Z()]) for p in pts)
        self.faces = tuple(faces)
        self.is_line = c.GetType() == GeomAbs_Line
        d = self.p1 - self.p0
        n = float(np.linalg.norm(d))
        self.direction = d / n if self.is_line and n > 1e-12 else None
        from OCP.GCPnts import GCPnts_AbscissaPoint

        self.length = float(GCPnts_AbscissaPoint.Length_s(c))


def edge_infos(ts: TaggedShape) -> list[EdgeInfo]:
    """Every non-degenerate edge of ``ts`` with its geometry and the faces it bounds."""
    emap = TopTools_IndexedDataMapOfShapeListOfShape()
    TopExp.MapShapesAndAncestors_s(ts.shape, TopAbs_EDGE, TopAbs_FACE, emap)
    out = []
    for k in range(1, emap.Size() + 1):
        e = TopoDS.Edge_s(emap.FindKey(k))
        if BRep_Tool.Degenerated_s(e):
            continue
        faces = sorted({ts.index(f) for f in emap.FindFromIndex(k)} - {-1})
        out.append(EdgeInfo(e, faces))
    return out


def fillet_where(ts: TaggedShape, radius_of: Callable[[EdgeInfo], float | None], new_tags=None) -> TaggedShape:
    """Fillet every edge for which ``radius_of(info)`` returns a radius (one builder call).

    The fillet faces get ``new_tags(face)`` (lateral by default: edge rounds and root
    fillets have no offset partner). Raises :class:`MidSurfError` when OCCT fails.
    """
    mk = BRepFilletAPI_MakeFillet(ts.shape)
    n = 0
    for info in edge_infos(ts):
        r = radius_of(info)
        if r is not None and r > 0:
            mk.Add(float(r), info.edge)
            n += 1
    if n == 0:
        return ts
    mk.Build()
    if not mk.IsDone():
        raise MidSurfError("fillet failed")
    return propagate(mk, [ts], mk.Shape(), new_tags or (lambda f: [LATERAL_TAG]))


def common(base: TaggedShape, tools: Sequence[TaggedShape]) -> TaggedShape:
    """Boolean intersection, simplified, with tags (clips a feature to a body)."""
    return _boolean(BRepAlgoAPI_Common, base, tools, "common")


def face_at(ts: TaggedShape, point, normal, tol: float = 1e-6) -> int:
    """Id of the planar face through ``point`` with outward ``normal`` that contains it, or -1."""
    p = gp_Pnt(*map(float, point))
    nrm = np.asarray(normal, float)
    for i, f in enumerate(ts.faces()):
        surf = BRepAdaptor_Surface(f)
        if surf.GetType() != GeomAbs_Plane:
            continue
        _, n = face_point_normal(f)
        if n @ nrm < 1.0 - 1e-9:
            continue
        pln = surf.Plane()
        if abs(pln.Distance(p)) > tol:
            continue
        u, v = ElSLib.Parameters_s(pln, p)
        if BRepTopAdaptor_FClass2d(f, 1e-7).Perform(gp_Pnt2d(u, v)) in (TopAbs_IN, TopAbs_ON):
            return i
    return -1


def plane_line(face, through, direction, reach: float):
    """A straight edge lying on planar ``face`` through ``through`` along ``direction``.

    The point is projected on the face's plane and the direction into it; the edge
    runs ``reach`` both ways (long enough to overshoot the face).
    """
    pln = BRepAdaptor_Surface(face).Plane()
    ax = pln.Axis().Direction()
    n = np.array([ax.X(), ax.Y(), ax.Z()])
    loc = pln.Location()
    o = np.array([loc.X(), loc.Y(), loc.Z()])
    q = np.asarray(through, float)
    q = q - ((q - o) @ n) * n
    d = np.asarray(direction, float)
    d = d - (d @ n) * n
    nd = float(np.linalg.norm(d))
    if nd < 1e-9:
        raise MidSurfError("split direction is normal to the face")
    d /= nd
    a, b = q - reach * d, q + reach * d
    return BRepBuilderAPI_MakeEdge(gp_Pnt(*a), gp_Pnt(*b)).Edge()


def split_planes(ts: TaggedShape, lines: Sequence[tuple], reach: float) -> TaggedShape:
    """Split planar faces along lines ``(face_id, through, direction)`` (one splitter call).

    Each line runs ``reach`` both ways from its point (more than the part's size). The
    pieces inherit their face's tags (a skin split into several faces, as exported CAD
    parts often are).
    """
    edges = []
    for fid, through, direction in lines:
        face = ts.face(fid)
        if BRepAdaptor_Surface(face).GetType() != GeomAbs_Plane:
            continue
        edges.append(plane_line(face, through, direction, reach))
    return split_faces(ts, edges)


def placed(ts: TaggedShape, origin, ex, ey, ez) -> TaggedShape:
    """Map a shape built in local coordinates to the frame ``origin + x ex + y ey + z ez``.

    ``ex, ey, ez`` must be orthonormal and right-handed (a rigid motion).
    """
    from OCP.gp import gp_Trsf

    from midsurf_lib.synth.primitives import transformed

    m = np.column_stack([ex, ey, ez]).astype(float)
    if abs(np.linalg.det(m) - 1.0) > 1e-9:
        raise MidSurfError("placed: the frame is not a right-handed orthonormal basis")
    o = np.asarray(origin, float)
    tr = gp_Trsf()
    tr.SetValues(*m[0], o[0], *m[1], o[1], *m[2], o[2])
    return transformed(ts, tr)


def between(rng: np.random.Generator, lo: float, hi: float, digits: int = 3) -> float:
    """A uniform draw in ``[lo, hi]`` rounded to ``digits``; ``lo`` when the range is empty.

    Samplers draw positions in ranges that can close up on small parts; the placement
    check that follows then rejects the feature instead of the draw raising.
    """
    return round(float(rng.uniform(lo, max(lo, hi))), digits)
