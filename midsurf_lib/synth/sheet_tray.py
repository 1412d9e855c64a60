"""``synth-4`` sheet-metal trays and chassis: a base with flanges bent up on its sides.

A flat base (one wall) gets up to four side flanges, each bent up from a base edge by
90 degrees or splayed outwards (95-120 degrees), with its own inner radius; a flange may
end in a hem (a 180-degree fold inwards or outwards) or a return flange. The flanges stop
short of the corners (open corner reliefs), optionally with a round relief hole at the
corner. The base carries holes, countersunk holes, louvers and a rectangular cut-out;
the flanges carry holes and windows. Every bend and flange is its own wall (built with
:class:`~midsurf_lib.synth.bent_sheet.CentreLine` bands); tool faces are lateral; a
bonded doubler on the base makes a second gauge (variable and multi-wall parts).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from midsurf_lib.synth.bent_sheet import OVERSHOOT, CentreLine, countersink_tool, cut_and_add, louver_reach, louver_tools, sheet_prism
from midsurf_lib.synth.common import Part
from midsurf_lib.synth.labels import LATERAL_TAG, MINUS, TaggedShape, WallBook, fuse
from midsurf_lib.synth.ops4 import between, placed
from midsurf_lib.synth.primitives import box, cylinder, wall_box

__all__ = ["SheetTrayParams", "sample", "build"]

#: Directions of the four sides (angle of the outward edge normal, degrees).
SIDE_ANGLES = (0.0, 90.0, 180.0, 270.0)


@dataclass(frozen=True)
class SheetTrayParams:
    """Parameters of a sheet-metal tray (mm, degrees)."""

    thickness: float
    length: float  # along x
    width: float  # along y
    sides: tuple  # per side (4): () or (height, angle, inner_r, corner_gap, end) with end () | ("hem", r, len, inward) | ("return", r, len)
    corner_holes: float  # radius of the round relief at each corner (0: none)
    base_holes: tuple  # ((x, y, r, kind), ...)
    base_louvers: tuple  # ((x, y, along_x, up, alpha, r, a_len, b_len, width), ...)
    base_cutout: tuple  # () or (x0, y0, x1, y1)
    side_holes: tuple  # ((side, s_frac, e_frac, r), ...) on the flange, fractions of its length / edge
    doubler: tuple  # () or (x0, y0, x1, y1, t_d)


def _edge(p: SheetTrayParams, k: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Midpoint (z = 0) and outward direction of base edge ``k``, and the edge's length."""
    phi = math.radians(SIDE_ANGLES[k])
    u = np.array([math.cos(phi), math.sin(phi), 0.0])
    half = p.length / 2 if k % 2 == 0 else p.width / 2
    return half * u, u, (p.width if k % 2 == 0 else p.length)


def _side_line(p: SheetTrayParams, k: int) -> CentreLine:
    height, angle, r, _, end = p.sides[k]
    t = p.thickness
    flanges, bends = [0.0, height], [(angle, r)]
    if end and end[0] == "hem":
        bends.append((180.0 if end[3] else -180.0, end[1]))
        flanges.append(end[2])
    elif end:
        bends.append((90.0, end[1]))
        flanges.append(end[2])
    return CentreLine(flanges, bends, t, start=(0.0, t / 2))


def sample(rng: np.random.Generator, kind: str, small: bool = False) -> SheetTrayParams:
    """Draw tray parameters for a target kind (a base doubler makes the second gauge)."""
    t = between(rng, 0.8, 2.5)
    a, b = between(rng, 40, 160), between(rng, 30, 120)
    sides = []
    n_sides = int(rng.integers(2, 5))
    chosen = set(rng.choice(4, size=n_sides, replace=False).tolist())
    for k in range(4):
        if k not in chosen:
            sides.append(())
            continue
        height = between(rng, max(6 * t, 8), 40)
        angle = 90.0 if rng.random() < 0.65 else between(rng, 95, 120)
        r = between(rng, 0.5, 2.5) * t
        gap = between(rng, 0.6, 2.0) * t + 0.5
        end = ()
        u = rng.random()
        if u < 0.25:
            end = ("hem", between(rng, 0.3, 0.8) * t, between(rng, 4, 8) * t, bool(rng.random() < 0.5))
        elif u < 0.4 and angle == 90.0:
            end = ("return", between(rng, 0.5, 2.0) * t, between(rng, 4, 10) * t)
        sides.append((height, angle, round(r, 3), round(gap, 3), end))
    for k in range(4):  # inward ends (returns, inward hems) on two adjacent sides would meet at the corner
        inward = [bool(sd and sd[4] and (sd[4][0] == "return" or sd[4][3])) for sd in sides]
        if inward[k] and (inward[(k + 1) % 4] or inward[(k - 1) % 4]):
            sides[k] = sides[k][:4] + ((),)
    corner = between(rng, 0.5, 1.5) * t if rng.random() < 0.4 else 0.0
    scale = 0.4 if small else 1.0
    rects: list[tuple] = []
    m = 2 * t + 3.0

    def take(x0, y0, x1, y1):
        if x0 < -a / 2 + m or x1 > a / 2 - m or y0 < -b / 2 + m or y1 > b / 2 - m:
            return False
        if any(x0 < q[2] + t and q[0] < x1 + t and y0 < q[3] + t and q[1] < y1 + t for q in rects):
            return False
        rects.append((x0, y0, x1, y1))
        return True

    doubler = ()
    if kind != "constant":
        ratio = float(rng.uniform(1.1, 1.24) if kind == "variable" else rng.uniform(1.5, 2.2))
        for _ in range(12):  # a variable or multi-wall part needs its doubler
            w, h = between(rng, 0.15, 0.4) * a, between(rng, 0.15, 0.4) * b
            x, y = between(rng, -a / 2 + m, a / 2 - m - w), between(rng, -b / 2 + m, b / 2 - m - h)
            if take(x, y, x + w, y + h):
                doubler = (x, y, x + w, y + h, round(t * (ratio - 1.0), 3))
                break
    cutout = ()
    if rng.random() < 0.4:
        w, h = between(rng, 0.15, 0.35) * a, between(rng, 0.15, 0.35) * b
        x, y = between(rng, -a / 2 + m, a / 2 - m - w), between(rng, -b / 2 + m, b / 2 - m - h)
        if take(x, y, x + w, y + h):
            cutout = (x, y, x + w, y + h)
    louvers = []
    if rng.random() < 0.45:
        along_x = bool(rng.random() < 0.5)
        alpha, r, a_len = between(rng, 20, 45), between(rng, 0.5, 1.5) * t, between(rng, 3, 7) * t
        b_len = between(rng, 2, 5) * t if rng.random() < 0.5 else 0.0
        reach = louver_reach(t, alpha, r, a_len, b_len, t)
        span = between(rng, 10, max(10.5, 0.4 * (b if along_x else a)))
        count = int(rng.integers(1, 2 + round(4 * scale)))
        up = bool(rng.random() < 0.5)
        x, y = between(rng, -a / 2 + m, a / 2 - m), between(rng, -b / 2 + m, b / 2 - m)
        for j in range(count):
            xj, yj = (x + j * (reach + 2 * t), y) if along_x else (x, y + j * (reach + 2 * t))
            fp = (xj, yj, xj + reach, yj + span) if along_x else (xj, yj, xj + span, yj + reach)
            if take(*fp):
                louvers.append((round(xj, 3), round(yj, 3), along_x, up, alpha, r, a_len, b_len, span))
    holes = []

    def hole(x, y, r, kind_h):
        e = r + (0.6 * t + 0.2 if kind_h != "drill" else 0.0)
        if take(x - e, y - e, x + e, y + e):
            holes.append((round(x, 3), round(y, 3), r, kind_h))

    for _ in range(int(rng.integers(0, 1 + round(12 * scale)))):
        hole(between(rng, -a / 2, a / 2), between(rng, -b / 2, b / 2), between(rng, 0.8, 4.0), ["drill", "drill", "csk+", "csk-"][int(rng.integers(0, 4))])
    for _ in range(int(rng.integers(0, 1 + round(3 * scale)))):  # hole grids (perforations, mounting patterns)
        r = between(rng, 0.6, 2.5)
        pitch = between(rng, 2.6 * r + t, 5 * r + 2 * t)
        rows, cols = int(rng.integers(1, 1 + round(5 * scale) or 1)), int(rng.integers(2, 2 + round(8 * scale)))
        x0, y0 = between(rng, -a / 2, a / 2 - cols * pitch), between(rng, -b / 2, b / 2 - rows * pitch)
        kind_h = "drill" if rng.random() < 0.8 else "csk+"
        for i in range(cols):
            for j in range(rows):
                hole(x0 + (i + 0.5) * pitch, y0 + (j + 0.5) * pitch, r, kind_h)
    side_holes = []
    for _ in range(int(rng.integers(0, 1 + round(6 * scale)))):
        k = int(rng.integers(0, 4))
        if sides[k]:
            side_holes.append((k, between(rng, 0.3, 0.7), between(rng, -0.35, 0.35), between(rng, 0.8, max(0.9, min(3.0, 0.12 * sides[k][0])))))
    return SheetTrayParams(t, a, b, tuple(sides), round(corner, 3), tuple(holes), tuple(louvers), cutout, tuple(side_holes), doubler)


def build(p: SheetTrayParams) -> Part:
    """Build and tag a sheet-metal tray."""
    book = WallBook()
    t, a, b = p.thickness, p.length, p.width
    h, eps = t / 2, OVERSHOOT * t
    wb = book.new(t, kind="base")
    ts = wall_box((-a / 2, -b / 2, 0.0), (a, b, t), "z", wb)
    adds, frames = [], {}
    for k, side in enumerate(p.sides):
        if not side:
            continue
        mid, u, length = _edge(p, k)
        gap = side[3]
        cl = _side_line(p, k)
        walls = [book.new(t, kind="flange" if e[0] == "line" else "bend") for e in cl.elems]
        v = np.array([0.0, 0.0, 1.0])
        e = np.cross(u, v)
        prof = sheet_prism(cl, 0.0, cl.length, -length / 2 + gap, length / 2 - gap, tags=lambda kk, s, w=walls: [(w[kk], s)])
        adds.append(placed(prof, mid, u, v, e))
        frames[k] = (cl, mid, u, v, e)
    if p.doubler:
        x0, y0, x1, y1, td = p.doubler
        dw = book.new(t + td, kind="doubler")
        d = wall_box((x0, y0, t), (x1 - x0, y1 - y0, td), "z", dw)
        adds.append(TaggedShape(d.shape, [frozenset([LATERAL_TAG]) if (dw, MINUS) in tg else tg for tg in d.tags]))
        ts = TaggedShape(ts.shape, [tg | {(dw, MINUS)} if (wb, MINUS) in tg else tg for tg in ts.tags])
    if adds:
        ts = fuse(ts, adds)
    cutters = []
    extra = p.doubler[4] if p.doubler else 0.0
    for x, y, r, kind in p.base_holes:
        if kind == "drill":
            cutters.append(cylinder((x, y, -eps), (0, 0, 1), r, t + 2 * eps + extra))
        else:
            cutters.append(countersink_tool((x, y, h), (0, 0, 1) if kind == "csk+" else (0, 0, -1), r, t, 0.6 * t, eps))
    if p.base_cutout:
        x0, y0, x1, y1 = p.base_cutout
        cutters.append(TaggedShape.uniform(box((x0, y0, -eps), (x1 - x0, y1 - y0, t + 2 * eps))))
    if p.corner_holes > 0:
        for sx in (-1, 1):
            for sy in (-1, 1):
                cutters.append(cylinder((sx * a / 2, sy * b / 2, -1.0), (0, 0, 1), p.corner_holes, 3 * t + 2))
    for k, s_frac, e_frac, r in p.side_holes:
        if k not in frames:
            continue
        cl, mid, u, v, e = frames[k]
        s0, s1, _, _ = cl.flange(1)
        q = cl.point(s0 + s_frac * (s1 - s0))
        _, _, _, dd = cl.flange(1)
        n2 = np.array([-dd[1], dd[0]])
        length = _edge(p, k)[2]
        centre = mid + q[0] * u + q[1] * v + e_frac * length * e
        normal = n2[0] * u + n2[1] * v
        cutters.append(cylinder(centre - (h + eps) * normal, normal, r, t + 2 * eps))
    slats = []
    for x, y, along_x, up, alpha, r, a_len, b_len, span in p.base_louvers:
        d = np.array([1.0, 0, 0]) if along_x else np.array([0, 1.0, 0])
        n = np.array([0, 0, 1.0]) if up else np.array([0, 0, -1.0])
        e = np.cross(d, n)
        start = np.array([x, y, h])
        if e @ (np.array([0, 1.0, 0]) if along_x else np.array([1.0, 0, 0])) < 0:
            start = start + span * (-e)
        slat, win = louver_tools(book, start, d, n, t, alpha, r, a_len, b_len, span, t)
        slats.append(slat)
        cutters.append(win)
    return Part(cut_and_add(ts, cutters, slats), book)

