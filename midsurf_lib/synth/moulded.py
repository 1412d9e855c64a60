"""``synth-4`` moulded and printed shells: drafted, rounded, ribbed enclosures labelled by construction.

A closed outer body (a drafted loft of the plan outline) gets rounded edges and an
optional floor step, and is hollowed with ``MakeThickSolidByJoin`` (open top): every
outer face is the ``+`` skin of its own wall and its ``Generated`` offset the ``-``
skin, so rounded corners (radius at least twice the wall, inner face an offset of the
outer) pair as curved walls, while rounds below the wall thickness (a sharp inner
corner, no offset partner) are lateral. Plan corners are either one rounded face or a
row of B-spline strips (the rounded side walls of exported CAD parts). The rim gets
edge rounds (lateral). Inside, on the floor:

* **ribs** (optionally drafted, rounded tops, root fillets): their sides are a wall of
  the rib's thickness, the top, ends and every fillet lateral;
* **bosses / standoffs**: the bore and the outer cylinder are a wall (the tube); the
  annular top, its round and the root fillet are lateral; a blind bore stops at the
  floor, and its bottom is a piece of the floor's inner skin;
* **snap clips**: a cantilever beam (a wall across its thickness) with a hook (lateral);
* **vents**: slots through the side walls and the floor (slot sides lateral; the slats
  stay part of their wall);
* **split skins**: planar skins cut into several faces by split lines (m-to-n pairs).

Short stubs (a rib or boss lower than it is thick) are built with wall tags and lose
them to :func:`midsurf_lib.synth.wall_extent.apply_extent_rule`, the convention's
thinness rule. Sampling keeps every feature clearly on one side of the rules (tall ribs
at least 2.5 thicknesses high, stubs at most 0.6, outer rounds at least 2 or at most
0.8 wall thicknesses), so construction and convention agree without borderline cases.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from OCP.BRepAlgoAPI import BRepAlgoAPI_Cut
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeWire
from OCP.BRepFilletAPI import BRepFilletAPI_MakeFillet
from OCP.BRepOffsetAPI import BRepOffsetAPI_ThruSections
from OCP.GC import GC_MakeArcOfCircle
from OCP.GeomConvert import GeomConvert
from OCP.gp import gp_Ax2, gp_Circ, gp_Dir, gp_Pnt
from OCP.TopAbs import TopAbs_SOLID
from OCP.TopExp import TopExp_Explorer
from OCP.TopoDS import TopoDS

from midsurf_lib.errors import MidSurfError
from midsurf_lib.synth.common import Part, uniform
from midsurf_lib.synth.labels import LATERAL, LATERAL_TAG, MINUS, PLUS, TaggedShape, WallBook, _edges, _faces, cut, fuse, shell
from midsurf_lib.synth.ops4 import EdgeInfo, between, face_at, fillet_where, placed, split_planes
from midsurf_lib.synth.primitives import box, cylinder, face_point_normal, line, prism

__all__ = ["MouldedParams", "sample", "build"]

#: Features embed this fraction of the wall thickness into the floor (a solid fuse).
EMBED = 0.4
#: Clearance (mm) kept between features, and between features and walls.
CLEARANCE = 1.5
#: Outer rounds pair when at least this many wall thicknesses ...
PAIRED_ROUND = 2.0
#: ... and are edge rounds (lateral) when at most this many.
EDGE_ROUND = 0.8


@dataclass(frozen=True)
class MouldedParams:
    """Parameters of a moulded or printed shell (mm, degrees)."""

    style: str  # "moulded" (drafted) or "printed" (no draft)
    length: float
    width: float
    height: float
    thickness: float
    draft_deg: float
    corner: str  # "strips" (rows of B-spline strips), "round" (one face), "edge" (round < t)
    corner_radius: float  # plan corner radius (strips, round); >= 2 t
    n_strips: int
    bottom_radius: float  # >= 2 t: the floor's edges are rounded before shelling (curved walls); 0: edge rounds
    edge_round: float  # < t: outer edges left sharp by the above are rounded after shelling (lateral)
    inner_fillet: float  # < t: the inner edges behind them get fillets (lateral); 0: none
    concave_radius: float  # round of the step's concave edge (before shelling; it pairs)
    rim_round: float
    step: tuple  # () or (x_start, rise): the floor is raised for x > x_start
    ribs: tuple  # ((axis, centre, a0, a1, t_root, t_top, height, root_r, top_r), ...)
    bosses: tuple  # ((x, y, r_bore, wall, height, root_r, top_r, through), ...)
    clips: tuple  # ((x, y, side, thickness, width, length, hook), ...) side +1/-1: wall at +-y
    vents: tuple  # ((side, u, z, w, h), ...) side 0..3 = +y, -y, +x, -x
    floor_vents: tuple  # ((x, y, w, h), ...)
    splits: tuple  # ((which, frac, horizontal), ...) which: "outer:+y", "inner:floor", ...


# ----------------------------------------------------------------------------- sampling


def _plan(rng, kind: str, t: float) -> dict:
    """Thicknesses of the feature roles for a target kind (ribs, bosses, clips)."""
    if kind == "constant":
        return {"rib": t, "boss": t, "clip": t, "draft_rib": 0.0}
    if kind == "variable":
        r = float(rng.uniform(1.08, 1.22))
        r = r if rng.random() < 0.5 else 1.0 / r
        same = rng.random() < 0.4  # some variable parts get it from drafted ribs only
        f = 1.0 if same else r
        return {"rib": round(t * f, 2), "boss": round(t * f, 2), "clip": round(t * f, 2), "draft_rib": uniform(rng, 0.5, 1.5) if same or rng.random() < 0.5 else 0.0}
    r = float(rng.uniform(1.5, 2.2))
    thin = rng.random() < 0.75  # moulding ribs are thinner than the wall
    f = 1.0 / r if thin else r
    return {"rib": round(t * f, 2), "boss": round(t * (f if rng.random() < 0.5 else 1.0), 2), "clip": round(t * f, 2),
            "draft_rib": uniform(rng, 0.5, 1.0) if rng.random() < 0.4 else 0.0}


def _round_radius(rng, t: float, upper: float, paired_share: float = 0.75) -> float:
    """An outer round that is clearly a curved wall (>= 2 t) or clearly an edge round (<= 0.8 t)."""
    if upper >= PAIRED_ROUND * t * 1.15 and rng.random() < paired_share:
        return between(rng, PAIRED_ROUND * t * 1.05, upper)
    return between(rng, 0.3 * t, EDGE_ROUND * t)


class _Floor:
    """The free region of the inner floor, and the footprints placed on it so far."""

    def __init__(self, x0, x1, y0, y1):
        self.x0, self.x1, self.y0, self.y1 = x0, x1, y0, y1
        self.boxes: list[tuple] = []

    def place(self, x0, x1, y0, y1) -> bool:
        if x0 < self.x0 or x1 > self.x1 or y0 < self.y0 or y1 > self.y1 or x1 <= x0 or y1 <= y0:
            return False
        c = CLEARANCE
        if any(x0 < b[1] + c and b[0] < x1 + c and y0 < b[3] + c and b[2] < y1 + c for b in self.boxes):
            return False
        self.boxes.append((x0, x1, y0, y1))
        return True


def sample(rng: np.random.Generator, kind: str, small: bool = False) -> MouldedParams:
    """Draw shell parameters for a target kind (``constant`` / ``variable`` / ``multi-wall``)."""
    style = "moulded" if rng.random() < 0.7 else "printed"
    t = between(rng, 1.2, 3.0)
    L = between(rng, 50, 160)
    W = between(rng, 35, min(L, 110))
    H = between(rng, max(12, 6 * t), 50)
    draft = between(rng, 0.5, 3.0) if style == "moulded" else 0.0
    roles = _plan(rng, kind, t)
    corner = ["strips", "round", "edge"][int(rng.choice(3, p=[0.4, 0.35, 0.25]))]
    cr = 0.0 if corner == "edge" else between(rng, PAIRED_ROUND * t * 1.05, max(PAIRED_ROUND * t * 1.1, min(W / 4, 25)))
    n_strips = int(rng.integers(2, 4)) if corner == "strips" else 1
    br = 0.0
    if corner != "edge" and rng.random() < 0.7:
        br = min(between(rng, PAIRED_ROUND * t * 1.05, max(PAIRED_ROUND * t * 1.1, H / 3)), cr)
    edge_r = between(rng, 0.25 * t, EDGE_ROUND * t)
    inner = between(rng, 0.25 * t, 0.7 * t) if rng.random() < 0.6 else 0.0
    concave = between(rng, 0.5 * t, 1.5 * t)
    rim = between(rng, 0.15 * t, 0.4 * t) if rng.random() < 0.85 else 0.0
    step = ()
    if rng.random() < 0.3 and L > 70 and br == 0:  # a step with floor rounds of 2 t does not shell (OCCT)
        step = (between(rng, 0.1, 0.35) * L, between(rng, 2.5 * t, min(0.4 * H, 6 * t)))
    scale = 0.4 if small else 1.0
    m = max(t, br) + t + CLEARANCE + cr * 0.3
    x_hi = (step[0] - t - max(br, t) - CLEARANCE) if step else L / 2 - m
    floor = _Floor(-L / 2 + m, x_hi, -W / 2 + m, W / 2 - m)
    ribs, bosses, clips = [], [], []

    def add_rib(tall: bool) -> bool:
        tr = roles["rib"] if tall else round(min(roles["rib"], t), 2)
        h = between(rng, 2.5 * tr + 1.0, max(2.5 * tr + 1.5, min(H - t - 2, 10 * tr))) if tall else round(0.5 * tr, 2)
        d = roles["draft_rib"] if tall else 0.0
        t_top = round(tr - 2 * h * math.tan(math.radians(d)), 3)
        axis = "x" if rng.random() < 0.6 else "y"
        lo, hi = (floor.x0, floor.x1) if axis == "x" else (floor.y0, floor.y1)
        clo, chi = (floor.y0, floor.y1) if axis == "x" else (floor.x0, floor.x1)
        length = between(rng, 0.3, 0.9) * (hi - lo)
        a0 = between(rng, lo, hi - length)
        a1 = a0 + length
        if t_top < 0.5 * tr or length < max(4 * h, 12) or chi - clo < 2 * tr + 1:
            return False
        c = between(rng, clo + tr, chi - tr)
        root = between(rng, 0.2, 0.45) * tr if rng.random() < 0.8 else 0.0
        top = between(rng, 0.15, 0.4) * t_top if rng.random() < 0.7 else 0.0
        fp = (a0, a1, c - tr / 2 - root, c + tr / 2 + root) if axis == "x" else (c - tr / 2 - root, c + tr / 2 + root, a0, a1)
        if floor.place(*fp):
            ribs.append((axis, c, round(a0, 3), round(a1, 3), tr, t_top, h, round(root, 3), round(top, 3)))
            return True
        return False

    def add_boss(tall: bool) -> bool:
        tb = roles["boss"] if tall else round(min(roles["boss"], t), 2)
        rb = between(rng, 1.0, 3.0)
        h = between(rng, 2.5 * tb + 1.0, max(2.5 * tb + 1.5, min(H - t - 1.5, 12 * tb))) if tall else round(0.5 * tb, 2)
        ro = rb + tb
        root = between(rng, 0.2, 0.45) * tb if rng.random() < 0.7 else 0.0
        top = between(rng, 0.15, 0.4) * tb if rng.random() < 0.6 else 0.0
        x, y = between(rng, floor.x0 + ro, floor.x1 - ro), between(rng, floor.y0 + ro, floor.y1 - ro)
        e = ro + root
        through = tall and rng.random() < 0.5  # a stub keeps a blind bore (R7: its ring stays lateral)
        if floor.place(x - e, x + e, y - e, y + e):
            bosses.append((x, y, rb, tb, h, round(root, 3), round(top, 3), bool(through)))
            return True
        return False

    def add_clip() -> bool:
        tc = roles["clip"]
        side = 1 if rng.random() < 0.5 else -1
        bw = between(rng, 3 * tc, max(3.2 * tc, 8 * tc))
        length = between(rng, 3.5 * tc + 1, max(3.6 * tc + 1, min(H - t - 1, 10 * tc)))
        hook = (between(rng, 0.6, 1.0) * tc, between(rng, 0.8, 1.2) * tc)
        x = between(rng, floor.x0, floor.x1 - bw)
        y = (floor.y1 - tc - hook[0]) if side > 0 else floor.y0 + hook[0]
        if floor.place(x, x + bw, y - hook[0] * (side < 0), y + tc + hook[0] * (side > 0)):
            clips.append((x, y, side, tc, round(bw, 2), round(length, 2), tuple(round(v, 3) for v in hook)))
            return True
        return False

    if kind != "constant":  # the second thickness (or the draft) must be on a feature that stays a wall
        makers = [add_rib] + ([add_boss] if roles["boss"] != t else [])
        for k in range(12):
            if makers[k % len(makers)](True):
                break
    for _ in range(int(rng.integers(0, 1 + round(5 * scale)))):
        add_rib(rng.random() < 0.85)
    for _ in range(int(rng.integers(0, 1 + round(6 * scale)))):
        add_boss(rng.random() < 0.8)
    for _ in range(int(rng.integers(0, 1 + round(3 * scale)))):
        add_clip()
    vents = []
    if rng.random() < 0.6:
        side = int(rng.integers(0, 4))
        span = (L if side < 2 else W) - 2 * (cr + 2 * t)
        z_lo = max(br, step[1] if step else 0.0) + 2 * t + t
        z_hi = H - 2 * t
        cols = int(rng.integers(2, 2 + round(10 * scale)))
        if span > 10 and z_hi - z_lo > 3:
            w = min(between(rng, 1.5, 4.0), 0.45 * span / cols)
            h = between(rng, 0.4, 0.9) * (z_hi - z_lo)
            z = z_lo + 0.5 * (z_hi - z_lo)
            vents = [(side, round(-span / 2 + (k + 0.5) * span / cols, 3), round(z, 3), round(w, 3), round(h, 3)) for k in range(cols)]
    floor_vents = []
    if rng.random() < 0.5:
        n = int(rng.integers(2, 2 + round(8 * scale)))
        w, h = between(rng, 1.5, 3.5), between(rng, 6, 18)
        x = between(rng, floor.x0, max(floor.x0, floor.x1 - n * 2.2 * w))
        y = between(rng, floor.y0, max(floor.y0, floor.y1 - h))
        if floor.place(x, x + n * 2.2 * w, y, y + h):
            floor_vents = [(round(x + (k + 0.5) * 2.2 * w, 3), round(y + h / 2, 3), w, h) for k in range(n)]
    names = ["outer:+y", "outer:-y", "outer:+x", "outer:-x", "outer:floor", "inner:+y", "inner:-y", "inner:floor"]
    splits = tuple((names[int(rng.integers(0, len(names)))], between(rng, 0.25, 0.75), bool(rng.random() < 0.5))
                   for _ in range(int(rng.integers(0, 4))))
    return MouldedParams(style, L, W, H, t, draft, corner, round(cr, 3), n_strips, round(br, 3), edge_r, inner, concave, round(rim, 3), step,
                         tuple(ribs), tuple(bosses), tuple(clips), tuple(vents), tuple(floor_vents), splits)


# ----------------------------------------------------------------------------- outer body


def _outline(L: float, W: float, R: float, z: float, strips: int, bspline: bool = True):
    """Closed plan outline at height ``z``: a rectangle with corners of radius ``R``
    made of ``strips`` arcs each (B-spline arcs, or circles with ``bspline=False``;
    ``strips = 0``: sharp corners)."""
    hx, hy = L / 2, W / 2
    mw = BRepBuilderAPI_MakeWire()
    if strips == 0:
        pts = [gp_Pnt(hx, -hy, z), gp_Pnt(hx, hy, z), gp_Pnt(-hx, hy, z), gp_Pnt(-hx, -hy, z)]
        for a, b in zip(pts, pts[1:] + pts[:1]):
            mw.Add(BRepBuilderAPI_MakeEdge(a, b).Edge())
        return mw.Wire()
    corners = [(hx - R, hy - R, 0.0), (-hx + R, hy - R, 90.0), (-hx + R, -hy + R, 180.0), (hx - R, -hy + R, 270.0)]
    for c, (cx, cy, a0) in enumerate(corners):
        circ = gp_Circ(gp_Ax2(gp_Pnt(cx, cy, z), gp_Dir(0, 0, 1)), R)
        for j in range(strips):
            t0, t1 = math.radians(a0 + 90.0 * j / strips), math.radians(a0 + 90.0 * (j + 1) / strips)
            arc_ = GC_MakeArcOfCircle(circ, t0, t1, True).Value()
            mw.Add(BRepBuilderAPI_MakeEdge(GeomConvert.CurveToBSplineCurve_s(arc_) if bspline else arc_).Edge())
        nx, ny, na = corners[(c + 1) % 4]
        a1 = math.radians(a0 + 90.0)
        p0 = gp_Pnt(cx + R * math.cos(a1), cy + R * math.sin(a1), z)
        p1 = gp_Pnt(nx + R * math.cos(math.radians(na)), ny + R * math.sin(math.radians(na)), z)
        mw.Add(BRepBuilderAPI_MakeEdge(p0, p1).Edge())
    return mw.Wire()


def _outer_body(p: MouldedParams):
    """The closed outer body: drafted loft of the plan, floor step, rounds that will pair.

    Only rounds whose inner side gets an offset partner are made here (plan corners and
    floor edges of at least 2 t, the step's concave edge); edge rounds below the wall
    thickness are added after shelling (:func:`_edge_rounds`), where they stay lateral.
    """
    d = p.height * math.tan(math.radians(p.draft_deg))
    # "round" corners: lofted cones when the floor is rounded too, else filleted corner
    # edges (the lofted cones do not shell with sharp floor edges in OCCT 7.9)
    fillet_corners = p.corner == "round" and p.bottom_radius == 0
    strips = 0 if fillet_corners else {"strips": p.n_strips, "round": 1, "edge": 0}[p.corner]
    bspline = p.corner == "strips"
    R = p.corner_radius
    loft = BRepOffsetAPI_ThruSections(True, True, 1e-6)
    loft.AddWire(_outline(p.length, p.width, R, 0.0, strips, bspline))
    loft.AddWire(_outline(p.length + 2 * d, p.width + 2 * d, R + d, p.height, strips, bspline))
    loft.Build()
    if not loft.IsDone():
        raise MidSurfError("outer loft failed")
    solid = TopoDS.Solid_s(TopExp_Explorer(loft.Shape(), TopAbs_SOLID).Current())
    H = p.height
    if fillet_corners:
        mk = BRepFilletAPI_MakeFillet(solid)
        for e in _edges(solid):
            info = EdgeInfo(e, ())
            if abs(min(info.p0[2], info.p1[2])) < 1e-9 and abs(max(info.p0[2], info.p1[2]) - H) < 1e-9:
                mk.Add(R, e)
        mk.Build()
        if not mk.IsDone():
            raise MidSurfError("corner rounds failed")
        solid = TopoDS.Solid_s(TopExp_Explorer(mk.Shape(), TopAbs_SOLID).Current())
    if p.step:
        x_s, rise = p.step
        op = BRepAlgoAPI_Cut(solid, box((x_s, -p.width - 10, -1.0), (p.length + 10, 2 * p.width + 20, rise + 1.0)))
        op.Build()
        solid = TopoDS.Solid_s(TopExp_Explorer(op.Shape(), TopAbs_SOLID).Current())
    low = [(info, e) for e in _edges(solid) if max((info := EdgeInfo(e, ())).p0[2], info.p1[2], info.mid[2]) < H - 1e-6]
    if p.bottom_radius > 0 or p.step:
        mk = BRepFilletAPI_MakeFillet(solid)
        n = 0
        for info, e in low:
            concave = bool(p.step) and abs(info.mid[2] - p.step[1]) < 1e-6 and abs(info.mid[0] - p.step[0]) < 1e-6
            if p.bottom_radius > 0 or concave:
                mk.Add(p.bottom_radius if p.bottom_radius > 0 else p.concave_radius, e)
                n += 1
        if n:
            mk.Build()
            if not mk.IsDone():
                raise MidSurfError("bottom rounds failed")
            solid = TopoDS.Solid_s(TopExp_Explorer(mk.Shape(), TopAbs_SOLID).Current())
    return solid


def _edge_rounds(ts: TaggedShape, p: MouldedParams) -> TaggedShape:
    """Round the sharp outer edges left by :func:`_outer_body` (``edge_round`` < t) and
    fillet the inner edges behind them (``inner_fillet``): no offset partners, lateral."""
    from midsurf_lib.brep.adjacency import _FaceCache, _edge_map, edge_convexity

    emap = _edge_map(ts.shape)
    cache = _FaceCache(ts._map, emap)

    def sided(f, side):
        return any(s == side for _, s in ts.tags[f])

    def radius(e: EdgeInfo):
        if len(e.faces) != 2:  # rim edges have the (lateral) rim on one side: never both sides sided
            return None
        a, b = e.faces
        side = PLUS if sided(a, PLUS) and sided(b, PLUS) else MINUS if sided(a, MINUS) and sided(b, MINUS) else 0
        r = p.edge_round if side == PLUS else p.inner_fillet if side == MINUS else 0.0
        if r <= 0:
            return None
        code, _ = edge_convexity(cache, e.edge, emap.FindIndex(e.edge), a, b, 2.0)
        return r if code != 0 else None

    return fillet_where(ts, radius)


# ----------------------------------------------------------------------------- features


def _rib(book: WallBook, p: MouldedParams, rib) -> tuple[TaggedShape, int]:
    """A rib on the floor: trapezoid section (draft), rounded top edges; sides are its wall."""
    axis, c, a0, a1, t_root, t_top, h, _, top_r = rib
    t = p.thickness
    z0, z1 = t - EMBED * t, t + h
    slope = (t_root - t_top) / 2 / h
    w_lo = t_root / 2 + slope * (t - z0)  # half width at the embedded bottom
    ang = 2 * math.atan(slope)
    wall = book.new(t_top, t_root, ang, kind="rib") if t_top < t_root - 1e-9 else book.new(t_root, kind="rib")
    # profile in (across, up), extruded along the rib: +across side is PLUS
    loop = [line((-w_lo, z0), (w_lo, z0)), line((w_lo, z0), (t_top / 2, z1), (wall, PLUS)),
            line((t_top / 2, z1), (-t_top / 2, z1)), line((-t_top / 2, z1), (-w_lo, z0), (wall, MINUS))]
    ts = prism([loop], a1 - a0)
    if top_r > 0:
        ts = fillet_where(ts, lambda e: top_r if abs(e.mid[1] - z1) < 1e-9 else None)
    if axis == "x":  # local (across, up, along) -> world (y, z, x)
        ts = placed(ts, (a0, c, 0.0), (0, 1, 0), (0, 0, 1), (1, 0, 0))
    else:  # local (across, up, along) -> world (-x, z, y)... right-handed: (x, z, -y) from a1 down
        ts = placed(ts, (c, a1, 0.0), (1, 0, 0), (0, 0, 1), (0, -1, 0))
    return ts, wall


def _boss(book: WallBook, p: MouldedParams, boss) -> tuple[TaggedShape, TaggedShape, int]:
    """A boss (outer cylinder ``+``) and its bore tool (bore ``-``); the wall is the tube."""
    x, y, rb, tb, h, _, top_r, through = boss
    t = p.thickness
    wall = book.new(tb, kind="boss")
    z0, z1 = t - EMBED * t, t + h
    outer = cylinder((x, y, z0), (0, 0, 1), rb + tb, z1 - z0)
    outer = TaggedShape(outer.shape, [frozenset([(wall, PLUS)]) if abs(face_point_normal(f)[1][2]) < 0.5 else frozenset([LATERAL_TAG]) for f in outer.faces()])
    if top_r > 0:
        outer = fillet_where(outer, lambda e: top_r if abs(e.mid[2] - z1) < 1e-9 else None)
    zb = -1.0 if through else t
    bore = cylinder((x, y, zb), (0, 0, 1), rb, z1 + 1.0 - zb)
    bore = TaggedShape(bore.shape, [frozenset([(wall, MINUS)]) if abs(face_point_normal(f)[1][2]) < 0.5 else frozenset([LATERAL_TAG]) for f in bore.faces()])
    return outer, bore, wall


def _clip(book: WallBook, p: MouldedParams, clip) -> tuple[TaggedShape, int]:
    """A snap clip: a cantilever beam (wall across its thickness) with a hook towards the wall."""
    x, y, side, tc, bw, length, (depth, hh) = clip
    t = p.thickness
    wall = book.new(tc, kind="clip")
    v0, v1 = t - EMBED * t, t + length - hh
    v2 = t + length
    # local (u across towards the hook, v up), extruded along the wall; front (u = tc) is PLUS
    loop = [line((0, v0), (tc, v0)), line((tc, v0), (tc, v1), (wall, PLUS)), line((tc, v1), (tc + depth, v1)),
            line((tc + depth, v1), (tc + depth, v1 + 0.3 * hh)), line((tc + depth, v1 + 0.3 * hh), (tc, v2)),
            line((tc, v2), (0, v2)), line((0, v2), (0, v0), (wall, MINUS))]
    ts = prism([loop], bw)
    if side > 0:  # u -> +y, v -> z, along -> +x (right-handed); back face at y
        ts = placed(ts, (x, y, 0.0), (0, 1, 0), (0, 0, 1), (1, 0, 0))
    else:  # u -> -y, along -> -x from x + bw; back face at y + tc
        ts = placed(ts, (x + bw, y + tc, 0.0), (0, -1, 0), (0, 0, 1), (-1, 0, 0))
    return ts, wall


def _root_radius(p: MouldedParams, e: EdgeInfo) -> float | None:
    """Root-fillet radius of an edge where a feature meets the floor (``None``: not one)."""
    t = p.thickness
    if abs(e.mid[2] - t) > 1e-7 or abs(e.p0[2] - t) > 1e-7:
        return None
    x, y = e.mid[0], e.mid[1]
    for axis, c, a0, a1, t_root, _, _, root, _ in p.ribs:
        if root <= 0:
            continue
        u, v = (x, y) if axis == "x" else (y, x)
        if a0 - 1e-6 <= u <= a1 + 1e-6 and abs(abs(v - c) - t_root / 2) < 1e-6:
            return root
        if abs(v - c) <= t_root / 2 + 1e-6 and (abs(u - a0) < 1e-6 or abs(u - a1) < 1e-6):
            return root
    for bx, by, rb, tb, _, root, _, _ in p.bosses:
        if root > 0 and abs(math.hypot(x - bx, y - by) - (rb + tb)) < 1e-6:
            return root
    return None


def _vent_cutters(p: MouldedParams) -> list[TaggedShape]:
    """Slot tools through the side walls (across the whole drafted wall) and the floor."""
    out = []
    t, L, W = p.thickness, p.length, p.width
    d = p.height * math.tan(math.radians(p.draft_deg)) + 1.0
    for side, u, z, w, h in p.vents:
        if side in (0, 1):
            y0 = W / 2 - t - 0.5 if side == 0 else -W / 2 - d
            out.append(TaggedShape.uniform(box((u - w / 2, y0, z - h / 2), (w, t + 0.5 + d, h))))
        else:
            x0 = L / 2 - t - 0.5 if side == 2 else -L / 2 - d
            out.append(TaggedShape.uniform(box((x0, u - w / 2, z - h / 2), (t + 0.5 + d, w, h))))
    for x, y, w, h in p.floor_vents:
        out.append(TaggedShape.uniform(box((x - w / 2, y - h / 2, -1.0), (w, h, t + 2.0))))
    return out


def _split_lines(ts: TaggedShape, p: MouldedParams) -> list[tuple]:
    """Split lines ``(face, through, direction)`` on the planar skins named in ``p.splits``."""
    t, L, W, H = p.thickness, p.length, p.width, p.height
    normals = {"+y": (0, 1, 0), "-y": (0, -1, 0), "+x": (1, 0, 0), "-x": (-1, 0, 0), "floor": (0, 0, -1)}
    half = {"+y": W / 2, "-y": W / 2, "+x": L / 2, "-x": L / 2}
    lines = []
    for which, frac, horizontal in p.splits:
        layer, name = which.split(":")
        n = np.array(normals[name], float)
        if layer == "inner":
            n = -n
        best = None
        for i, f in enumerate(ts.faces()):
            q, nf = face_point_normal(f)
            if nf @ n < math.cos(math.radians(p.draft_deg + 0.5)):
                continue
            if not any(s != LATERAL for _, s in ts.tags[i]):
                continue
            if name == "floor":
                if abs(q[2] - (t if layer == "inner" else 0.0)) > 1e-6:
                    continue
            elif (layer == "outer" and n @ q < half[name] - 1e-6) or (layer == "inner" and -(n @ q) < half[name] - t - 0.05):
                continue
            best = i
            break
        if best is None:
            continue
        if name == "floor":
            through = (-L / 2 + frac * L, -W / 2 + frac * W, q[2])
            direction = (0, 1, 0) if horizontal else (1, 0, 0)
        else:
            through = (-L / 2 + frac * L, -W / 2 + frac * W, frac * H)
            direction = (0, 0, 1) if not horizontal else ((1, 0, 0) if "y" in name else (0, 1, 0))
        lines.append((best, through, direction))
    return lines


def build(p: MouldedParams) -> Part:
    """Build and tag a moulded or printed shell."""
    book = WallBook()
    t, H = p.thickness, p.height
    solid = _outer_body(p)
    top = [f for f in _faces(solid) if face_point_normal(f)[1][2] > 0.999 and face_point_normal(f)[0][2] > H - 1e-6]
    ts = shell(solid, top, t, book)
    ts = _edge_rounds(ts, p)
    if p.rim_round > 0:
        rim = {i for i, f in enumerate(ts.faces()) if ts.tags[i] == frozenset([LATERAL_TAG]) and abs(face_point_normal(f)[0][2] - H) < 1e-6}
        ts = fillet_where(ts, lambda e: p.rim_round if set(e.faces) & rim else None)
    floor_id = face_at(ts, ((p.step[0] - p.length / 2) / 2 if p.step else 0.0, 0.0, t), (0, 0, 1))
    floor_tags = frozenset(tg for tg in ts.tags[floor_id] if tg[1] != LATERAL) if floor_id >= 0 else frozenset()
    adds, tools = [], []
    for rib in p.ribs:
        adds.append(_rib(book, p, rib)[0])
    for boss in p.bosses:
        outer, bore, _ = _boss(book, p, boss)
        if not boss[7]:  # blind bore: its bottom is a piece of the floor's inner skin
            if not floor_tags:
                raise MidSurfError("blind bore: no floor face found under it")
            bore = TaggedShape(bore.shape, [floor_tags if (tags == frozenset([LATERAL_TAG]) and face_point_normal(f)[0][2] < t + 1e-6) else tags
                                            for f, tags in zip(bore.faces(), bore.tags)])
        adds.append(outer)
        tools.append(bore)
    for clip in p.clips:
        adds.append(_clip(book, p, clip)[0])
    if adds:
        ts = fuse(ts, adds)
    if any(r[7] > 0 for r in p.ribs) or any(b[5] > 0 for b in p.bosses):
        ts = fillet_where(ts, lambda e: _root_radius(p, e))
    tools += _vent_cutters(p)
    if tools:
        ts = cut(ts, tools)
    lines = _split_lines(ts, p)
    if lines:
        ts = split_planes(ts, lines, reach=4 * (p.length + p.width + H))
    return Part(ts, book)
