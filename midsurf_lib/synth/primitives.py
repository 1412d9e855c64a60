"""Tagged primitives: boxes, cylinders, extruded and revolved 2D profiles.

Each function builds one OCP solid and tags its faces *at creation* (see
:mod:`midsurf_lib.synth.labels`). Profiles are closed loops of :class:`Seg` elements,
each carrying the tag set its swept face receives; after sweeping, each face is matched
to the element it was swept from by projecting a point of the face into the profile
plane (the sweep of one element is exactly one face, so the match is unambiguous).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np
import cadquery as cq

from OCP.BRepAdaptor import BRepAdaptor_Surface
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_Transform
from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox, BRepPrimAPI_MakeCylinder, BRepPrimAPI_MakePrism, BRepPrimAPI_MakeRevol
from OCP.BRepTools import BRepTools
from OCP.BRepTopAdaptor import BRepTopAdaptor_FClass2d
from OCP.gp import gp_Ax1, gp_Ax2, gp_Dir, gp_Pnt, gp_Pnt2d, gp_Trsf, gp_Vec
from OCP.TopAbs import TopAbs_IN, TopAbs_REVERSED
from OCP.TopoDS import TopoDS_Shape

from midsurf_lib.errors import MidSurfError
from midsurf_lib.synth.labels import LATERAL_TAG, MINUS, PLUS, TaggedShape

__all__ = [
    "Seg",
    "line",
    "arc",
    "face_point_normal",
    "box",
    "wall_box",
    "cylinder",
    "prism",
    "revolve",
    "transformed",
    "edge_on_plane",
]

AXES = {"x": 0, "y": 1, "z": 2}
#: Faces whose normal is within this of an axis count as aligned with it.
AXIS_COS = 1.0 - 1e-9


@dataclass(frozen=True)
class Seg:
    """One element of a closed 2D profile loop.

    ``pts`` holds two points (a line) or three (start, middle, end of a circular arc),
    in profile coordinates; ``tags`` is the tag set of the face it sweeps.
    """

    pts: tuple
    tags: frozenset

    @property
    def is_arc(self) -> bool:
        return len(self.pts) == 3

    def distance(self, q: np.ndarray) -> float:
        """Distance from a 2D point to the element."""
        p = np.asarray(self.pts, dtype=float)
        if not self.is_arc:
            a, b = p
            ab = b - a
            s = np.clip(np.dot(q - a, ab) / max(np.dot(ab, ab), 1e-300), 0.0, 1.0)
            return float(np.linalg.norm(q - (a + s * ab)))
        c, r = _circle_through(*p)
        return abs(float(np.linalg.norm(q - c)) - r)


def _circle_through(a, b, c):
    ax, ay = a
    bx, by = b
    cx, cy = c
    d = 2 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by))
    if abs(d) < 1e-300:
        raise MidSurfError("degenerate arc (collinear points)")
    ux = ((ax**2 + ay**2) * (by - cy) + (bx**2 + by**2) * (cy - ay) + (cx**2 + cy**2) * (ay - by)) / d
    uy = ((ax**2 + ay**2) * (cx - bx) + (bx**2 + by**2) * (ax - cx) + (cx**2 + cy**2) * (bx - ax)) / d
    centre = np.array([ux, uy])
    return centre, float(np.linalg.norm(np.asarray(a) - centre))


def line(p0, p1, *tags) -> Seg:
    """A line element from ``p0`` to ``p1`` with the given tags (lateral when none)."""
    return Seg((tuple(map(float, p0)), tuple(map(float, p1))), frozenset(tags or [LATERAL_TAG]))


def arc(centre, radius: float, a0: float, a1: float, *tags) -> Seg:
    """A circular arc element from angle ``a0`` to ``a1`` (radians, either direction)."""
    cx, cy = centre
    pts = tuple((cx + radius * math.cos(a), cy + radius * math.sin(a)) for a in (a0, 0.5 * (a0 + a1), a1))
    return Seg(pts, frozenset(tags or [LATERAL_TAG]))


#: Grid used to find a parameter point inside a trimmed face.
INTERIOR_GRID = 9


def _interior_uv(face) -> tuple[float, float]:
    umin, umax, vmin, vmax = BRepTools.UVBounds_s(face)
    mid = (0.5 * (umin + umax), 0.5 * (vmin + vmax))
    cls = BRepTopAdaptor_FClass2d(face, 1e-7)
    if cls.Perform(gp_Pnt2d(*mid)) == TopAbs_IN:
        return mid
    for a in range(INTERIOR_GRID):
        for b in range(INTERIOR_GRID):
            u = umin + (a + 0.5) / INTERIOR_GRID * (umax - umin)
            v = vmin + (b + 0.5) / INTERIOR_GRID * (vmax - vmin)
            if cls.Perform(gp_Pnt2d(u, v)) == TopAbs_IN:
                return u, v
    return mid


def face_point_normal(face) -> tuple[np.ndarray, np.ndarray]:
    """A point inside a face and its outward unit normal there."""
    u, v = _interior_uv(face)
    surf = BRepAdaptor_Surface(face)
    p = gp_Pnt()
    du, dv = gp_Vec(), gp_Vec()
    surf.D1(u, v, p, du, dv)
    n = du.Crossed(dv)
    nv = np.array([n.X(), n.Y(), n.Z()])
    nv /= max(np.linalg.norm(nv), 1e-300)
    if face.Orientation() == TopAbs_REVERSED:
        nv = -nv
    return np.array([p.X(), p.Y(), p.Z()]), nv


def box(lo: Sequence[float], size: Sequence[float]) -> TopoDS_Shape:
    """An axis-aligned OCP box with corner ``lo`` and edge lengths ``size``."""
    if min(size) <= 0:
        raise MidSurfError(f"box size must be positive, got {tuple(size)}")
    return BRepPrimAPI_MakeBox(gp_Pnt(*map(float, lo)), *map(float, size)).Shape()


def wall_box(lo, size, thin_axis: str, wall: int | None, lateral_axes: Iterable[str] = ()) -> TaggedShape:
    """A box that is one wall across ``thin_axis``: ``+`` on the upper face, ``-`` below.

    ``wall=None`` makes a thick block (all faces lateral).
    """
    shape = box(lo, size)
    ax = AXES[thin_axis]

    def rule(face):
        if wall is None:
            return [LATERAL_TAG]
        _, n = face_point_normal(face)
        if n[ax] > AXIS_COS:
            return [(wall, PLUS)]
        if n[ax] < -AXIS_COS:
            return [(wall, MINUS)]
        return [LATERAL_TAG]

    return TaggedShape.from_rule(shape, rule)


def cylinder(base, direction, radius: float, height: float) -> TaggedShape:
    """A lateral cylinder (hole tool, boss, pin)."""
    ax = gp_Ax2(gp_Pnt(*map(float, base)), gp_Dir(*map(float, direction)))
    return TaggedShape.uniform(BRepPrimAPI_MakeCylinder(ax, float(radius), float(height)).Shape())


def _make_face(loops: Sequence[Sequence[Seg]], to3d) -> cq.Face:
    wires = []
    for loop in loops:
        edges = []
        for s in loop:
            p = [cq.Vector(*to3d(q)) for q in s.pts]
            edges.append(cq.Edge.makeThreePointArc(*p) if s.is_arc else cq.Edge.makeLine(*p))
        wires.append(cq.Wire.assembleEdges(edges))
    return cq.Face.makeFromWires(wires[0], wires[1:])


def _match(loops, q: np.ndarray) -> frozenset:
    best, tags = math.inf, None
    for loop in loops:
        for s in loop:
            d = s.distance(q)
            if d < best:
                best, tags = d, s.tags
    return tags


def prism(loops: Sequence[Sequence[Seg]], length: float, cap_tags=(LATERAL_TAG,)) -> TaggedShape:
    """Extrude a profile (outer loop, then holes) in the XY plane along ``+z`` by ``length``.

    Side faces take the tags of their profile element; the two caps take ``cap_tags``.
    """
    face = _make_face(loops, lambda q: (q[0], q[1], 0.0))
    mk = BRepPrimAPI_MakePrism(face.wrapped, gp_Vec(0.0, 0.0, float(length)))
    mk.Build()
    shape = mk.Shape()

    def rule(f):
        p, n = face_point_normal(f)
        if abs(n[2]) > AXIS_COS:
            return cap_tags
        return _match(loops, p[:2])

    return TaggedShape.from_rule(shape, rule)


def revolve(loops: Sequence[Sequence[Seg]], angle: float = 2 * math.pi) -> TaggedShape:
    """Revolve a profile given in ``(r, z)`` coordinates about the ``z`` axis.

    Faces take the tags of the element they sweep; for a partial revolution the two
    end faces are lateral.
    """
    face = _make_face(loops, lambda q: (q[0], 0.0, q[1]))
    mk = BRepPrimAPI_MakeRevol(face.wrapped, gp_Ax1(gp_Pnt(0, 0, 0), gp_Dir(0, 0, 1)), float(angle))
    mk.Build()
    shape = mk.Shape()
    full = angle >= 2 * math.pi - 1e-12

    def rule(f):
        p, n = face_point_normal(f)
        if not full and abs(n[1]) > AXIS_COS and abs(p[1]) < 1e-9:
            return [LATERAL_TAG]
        return _match(loops, np.array([math.hypot(p[0], p[1]), p[2]]))

    return TaggedShape.from_rule(shape, rule)


def transformed(ts: TaggedShape, trsf: gp_Trsf) -> TaggedShape:
    """Move a tagged shape (tags follow the faces, whose order is unchanged)."""
    mk = BRepBuilderAPI_Transform(ts.shape, trsf, False)
    return TaggedShape(mk.Shape(), list(ts.tags))


def edge_on_plane(p0, p1) -> TopoDS_Shape:
    """A straight edge between two 3D points (a splitting tool)."""
    return BRepBuilderAPI_MakeEdge(gp_Pnt(*map(float, p0)), gp_Pnt(*map(float, p1))).Edge()
