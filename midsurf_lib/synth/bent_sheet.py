"""``synth-4`` bent sheet metal: brackets with bends of any angle, jogs, hems, reliefs and louvers.

A sheet of thickness ``t`` follows a centre line of flanges and bends (each bend with its
own inner radius and angle, 30-180 degrees); the profile is extruded across the part's
width. The left offset of every element is its ``+`` skin and the right offset its ``-``
skin, each flange and each bend its own wall, so a bend's inner and outer cylinders pair
(a curved wall) and a hem (a 180-degree bend with a gap) gives two layers that are
separate walls. Features, all with lateral tool faces:

* **partial flanges with bend reliefs**: an end flange (and its bend) spans only part of
  the width; relief slots of at least ``t`` run into the base flange beyond the bend;
* **cut-outs through bends** (a window across a bend and into both flanges);
* **holes, countersunk holes and slots** in the flanges (bores and flanks lateral);
* **louvers**: a window lanced in a flange, its slat bent up out of the sheet along the
  hinge (the slat's bend and flat pair like any bend and flange; its free end and its
  open sides are lateral);
* **tabs** and **notches** at the free ends, **corner rounds** of the free ends (lateral);
* a bonded **doubler** (variable / multi-wall parts): a wall of ``t + t_d``.

:mod:`midsurf_lib.synth.sheet_tray` reuses the centre line, bands and louvers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from midsurf_lib.synth.common import Part
from midsurf_lib.synth.labels import LATERAL_TAG, MINUS, PLUS, TaggedShape, WallBook, cut, fuse
from midsurf_lib.synth.ops4 import between, fillet_where, placed
from midsurf_lib.synth.primitives import arc, cylinder, line, prism, revolve

__all__ = ["CentreLine", "band_loop", "sheet_prism", "louver_tools", "cut_and_add", "countersink_tool", "BentSheetParams", "sample", "build"]

#: Cutters overshoot the sheet's skins by this fraction of the thickness.
OVERSHOOT = 0.1


class CentreLine:
    """A planar centre line of straight flanges and circular bends, by arc length.

    Parameters
    ----------
    flanges : sequence of float
        Flange lengths (one more than bends).
    bends : sequence of (turn_deg, inner_radius)
        Turn angle (left positive) and inner radius of each bend.
    t : float
        Sheet thickness (the centre line lies at mid-thickness).
    start, heading : starting point (2,) and direction angle (radians).
    """

    def __init__(self, flanges, bends, t: float, start=(0.0, 0.0), heading: float = 0.0):
        self.t = float(t)
        self.elems = []  # ("line", s0, s1, p0, d) or ("arc", s0, s1, c, rc, a0, sign)
        pos = np.array(start, float)
        phi = float(heading)
        s = 0.0
        for k, length in enumerate(flanges):
            d = np.array([math.cos(phi), math.sin(phi)])
            self.elems.append(("line", s, s + length, pos.copy(), d))
            pos, s = pos + length * d, s + length
            if k < len(bends):
                turn, r = bends[k]
                th = math.radians(turn)
                sign = 1.0 if th > 0 else -1.0
                rc = r + self.t / 2
                n = np.array([-d[1], d[0]])
                c = pos + sign * rc * n
                a0 = math.atan2(pos[1] - c[1], pos[0] - c[0])
                self.elems.append(("arc", s, s + rc * abs(th), c, rc, a0, sign))
                pos = c + rc * np.array([math.cos(a0 + th), math.sin(a0 + th)])
                s += rc * abs(th)
                phi += th
        self.length = s

    def flange(self, k: int):
        """``(s0, s1, p0, d)`` of flange ``k``."""
        return [e for e in self.elems if e[0] == "line"][k][1:]

    def bend(self, k: int):
        """``(s0, s1)`` of bend ``k``."""
        return [e for e in self.elems if e[0] == "arc"][k][1:3]

    def element_of(self, s: float) -> int:
        return next((i for i, e in enumerate(self.elems) if e[1] <= s <= e[2]), 0 if s < 0 else len(self.elems) - 1)

    def point(self, s: float, o: float = 0.0) -> np.ndarray:
        """Point at arc length ``s`` (first / last flange extended), offset ``o`` to the left."""
        e = self.elems[self.element_of(s)]
        if e[0] == "line":
            _, s0, _, p0, d = e
            return p0 + (s - s0) * d + o * np.array([-d[1], d[0]])
        _, s0, _, c, rc, a0, sign = e
        a = a0 + sign * (s - s0) / rc
        return c + (rc - sign * o) * np.array([math.cos(a), math.sin(a)])


def band_loop(cl: CentreLine, s0: float, s1: float, lo: float, hi: float, tags=None) -> list:
    """Closed profile loop of the sheet between arc lengths ``s0 < s1``, offsets ``lo < hi``.

    ``tags(k, side)`` gives the tag set of element ``k``'s left (``side = PLUS``, offset
    ``hi``) or right (``MINUS``, offset ``lo``) piece; lateral when ``None``. The caps at
    ``s0`` and ``s1`` are lateral. Before ``0`` and past the end the end flanges extend.
    """
    left, right = [], []
    n = len(cl.elems)
    for k, e in enumerate(cl.elems):
        a = max(s0, e[1]) if k > 0 else s0
        b = min(s1, e[2]) if k < n - 1 else s1
        if b <= a + 1e-12:
            continue
        tl = tags(k, PLUS) if tags else ()
        tr = tags(k, MINUS) if tags else ()
        if e[0] == "line":
            left.append(line(cl.point(a, hi), cl.point(b, hi), *tl))
            right.append(line(cl.point(b, lo), cl.point(a, lo), *tr))
        else:
            _, es0, _, c, rc, a0, sign = e
            ang = (a0 + sign * (a - es0) / rc, a0 + sign * (b - es0) / rc)
            left.append(arc(c, rc - sign * hi, ang[0], ang[1], *tl))
            right.append(arc(c, rc - sign * lo, ang[1], ang[0], *tr))
    end = line(left[-1].pts[-1], right[-1].pts[0])
    start = line(right[0].pts[-1], left[0].pts[0])
    return left + [end] + right[::-1] + [start]


def sheet_prism(cl: CentreLine, s0, s1, z0, z1, lo=None, hi=None, tags=None) -> TaggedShape:
    """The sheet (or a cutter, with wider offsets) between ``s0, s1`` extruded over ``z0 .. z1``."""
    h = cl.t / 2
    lo = -h if lo is None else lo
    hi = h if hi is None else hi
    ts = prism([band_loop(cl, s0, s1, lo, hi, tags)], z1 - z0)
    return placed(ts, (0, 0, z0), (1, 0, 0), (0, 1, 0), (0, 0, 1)) if z0 else ts


def louver_tools(book: WallBook, origin, d, n, t: float, alpha_deg: float, r: float, a_len: float, b_len: float,
                 width: float, clearance: float) -> tuple[TaggedShape, TaggedShape]:
    """A louver's slat and the window it is lanced from, in a flat sheet.

    The hinge runs through ``origin`` (on the sheet's mid-surface) along ``e = d x n``
    for ``width``; the slat bends out towards ``n`` by ``alpha_deg`` (inner radius
    ``r``), runs ``a_len`` and, with ``b_len > 0``, bends back parallel to the sheet for
    ``b_len``. Its start face lies on the window's hinge side, so the fused slat
    continues the sheet's skins tangentially; it is ``clearance`` narrower than the
    window at both ends (a lanced louver: only the hinge holds it). Each element is a
    wall of thickness ``t``; the window (``clearance`` past the slat's far end) and the
    slat's end and sides are lateral. Returns ``(slat, window)``.
    """
    d, n = np.asarray(d, float), np.asarray(n, float)
    e = np.cross(d, n)
    if b_len > 0:
        cl = CentreLine([0.0, a_len, b_len], [(alpha_deg, r), (-alpha_deg, r)], t)
    else:
        cl = CentreLine([0.0, a_len], [(alpha_deg, r)], t)
    walls = [book.new(t, kind="louver") for _ in cl.elems]
    slat = sheet_prism(cl, 0.0, cl.length, clearance, width - clearance, tags=lambda k, side: [(walls[k], side)])
    h = t / 2
    reach = max(cl.point(s, o)[0] for s in np.linspace(0.0, cl.length, 41) for o in (-h, h)) + clearance
    eps = OVERSHOOT * t
    win = prism([[line((0, -h - eps), (reach, -h - eps)), line((reach, -h - eps), (reach, h + eps)),
                  line((reach, h + eps), (0, h + eps)), line((0, h + eps), (0, -h - eps))]], width)
    return placed(slat, origin, d, n, e), placed(win, origin, d, n, e)


def cut_and_add(ts: TaggedShape, cutters, adds) -> TaggedShape:
    """Cut the tools (windows included), then fuse the louvers' slats into their windows."""
    if cutters:
        ts = cut(ts, cutters)
    return fuse(ts, adds) if adds else ts


def countersink_tool(centre, axis, r_hole: float, t: float, depth: float, over: float) -> TaggedShape:
    """A 90-degree countersunk hole through a sheet of thickness ``t`` (opening towards ``axis``).

    ``centre`` lies on the sheet's mid-surface; the tool overshoots both skins by ``over``.
    """
    h = t / 2
    loop = [line((0, -h - over), (r_hole, -h - over)), line((r_hole, -h - over), (r_hole, h - depth)),
            line((r_hole, h - depth), (r_hole + depth + over, h + over)), line((r_hole + depth + over, h + over), (0, h + over)),
            line((0, h + over), (0, -h - over))]
    ts = revolve([loop])
    ax = np.asarray(axis, float)
    ex = np.cross(ax, (1.0, 0, 0) if abs(ax[0]) < 0.9 else (0, 1.0, 0))
    ex /= np.linalg.norm(ex)
    return placed(ts, centre, ex, np.cross(ax, ex), ax)


@dataclass(frozen=True)
class BentSheetParams:
    """Parameters of a bent sheet-metal bracket (mm, degrees)."""

    thickness: float
    width: float
    flanges: tuple  # flange lengths
    bends: tuple  # ((turn_deg, inner_radius), ...)
    partial: tuple  # () or (end, z0, z1, relief_width, relief_depth): end flange spans z0..z1 only
    bend_cutouts: tuple  # ((bend, z0, z1, into_before, into_after), ...)
    holes: tuple  # ((flange, sigma, z, r, kind), ...) kind "drill", "csk+", "csk-"
    slots: tuple  # ((flange, sigma, z, length, r), ...) along the flange
    louvers: tuple  # ((flange, sigma, z0, z1, up, alpha, r, a_len, b_len), ...)
    tabs: tuple  # ((end, z0, z1, length), ...)
    notches: tuple  # ((end, z0, z1, depth), ...)
    corner_round: float
    doubler: tuple  # () or (flange, sigma0, sigma1, z0, z1, t_d)


def _profile(rng, t: float) -> tuple[list, list]:
    """Flange lengths and bends: any angle, jogs (two opposite bends close together), hems."""
    n_b = int(rng.integers(1, 5))
    flanges, bends = [between(rng, max(8 * t, 12), 60)], []
    k = 0
    while k < n_b:
        r = between(rng, 0.5, 3.0) * t
        if rng.random() < 0.2 and k + 2 <= n_b:  # a jog
            a = between(rng, 30, 75) * (1 if rng.random() < 0.5 else -1)
            bends += [(a, r), (-a, r)]
            flanges += [between(rng, 1.5 * t, 4 * t), between(rng, max(8 * t, 12), 60)]
            k += 2
            continue
        a = 90.0 if rng.random() < 0.4 else between(rng, 30, 150)
        bends.append((a * (1 if rng.random() < 0.6 else -1), r))
        flanges.append(between(rng, max(8 * t, 12), 60))
        k += 1
    if rng.random() < 0.25:  # a hem at the far end
        bends.append((180.0 * (1 if rng.random() < 0.5 else -1), between(rng, 0.3, 0.8) * t))
        flanges.append(between(rng, 4 * t, 10 * t))
    return flanges, bends


def _self_clear(cl: CentreLine) -> bool:
    """No two elements three or more apart come closer than 1.3 thicknesses."""
    pts, idx = [], []
    for k, e in enumerate(cl.elems):
        for s in np.linspace(e[1], e[2], max(2, int((e[2] - e[1]) / 0.5))):
            pts.append(cl.point(s))
            idx.append(k)
    pts, idx = np.array(pts), np.array(idx)
    dist = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
    far = np.abs(idx[:, None] - idx[None]) >= 3
    return bool((dist[far] > 1.3 * cl.t).all()) if far.any() else True


def _louver_line(t: float, alpha: float, r: float, a_len: float, b_len: float) -> CentreLine:
    if b_len > 0:
        return CentreLine([0.0, a_len, b_len], [(alpha, r), (-alpha, r)], t)
    return CentreLine([0.0, a_len], [(alpha, r)], t)


def louver_reach(t: float, alpha: float, r: float, a_len: float, b_len: float, clearance: float) -> float:
    """Length of the window a louver needs along the sheet (slat's reach plus clearance)."""
    cl = _louver_line(t, alpha, r, a_len, b_len)
    return max(cl.point(s, o)[0] for s in np.linspace(0.0, cl.length, 41) for o in (-t / 2, t / 2)) + clearance


class _Occupied:
    """Rectangles ``(sigma0, sigma1, z0, z1)`` already used on each flange."""

    def __init__(self):
        self.rects: dict[int, list] = {}

    def take(self, k: int, s0, s1, z0, z1, gap: float) -> bool:
        lst = self.rects.setdefault(k, [])
        if any(s0 < b[1] + gap and b[0] < s1 + gap and z0 < b[3] + gap and b[2] < z1 + gap for b in lst):
            return False
        lst.append((s0, s1, z0, z1))
        return True


def sample(rng: np.random.Generator, kind: str, small: bool = False) -> BentSheetParams:
    """Draw bent-sheet parameters for a target kind (multi-wall and variable need the doubler)."""
    t = between(rng, 0.8, 3.0)
    W = between(rng, 25, 120)
    for _ in range(20):
        flanges, bends = _profile(rng, t)
        if _self_clear(CentreLine(flanges, bends, t)):
            break
    else:
        flanges, bends = [between(rng, 15, 60), between(rng, 15, 60)], [(90.0, t)]
    nf = len(flanges)
    hem = abs(bends[-1][0]) >= 179.0
    scale = 0.4 if small else 1.0
    occ = _Occupied()
    for k, length in enumerate(flanges):  # keep features off the bend zones and free ends
        occ.take(k, -1e3, 1.5 * t, -1e3, 1e3, 0)
        occ.take(k, length - 1.5 * t, 1e3, -1e3, 1e3, 0)
    partial = ()
    ends = [0] + ([] if hem else [1])
    if rng.random() < 0.35 and nf >= 2:
        end = ends[int(rng.integers(0, len(ends)))]
        rw = between(rng, 1.0, 2.0) * t
        z0 = between(rng, rw + 2, 0.4 * W)
        z1 = between(rng, 0.6 * W, W - rw - 2)
        if z1 - z0 > 8:
            partial = (end, z0, z1, round(rw, 3), round(between(rng, 1.0, 2.0) * t, 3))
            k_end, k_base = (0, 1) if end == 0 else (nf - 1, nf - 2)
            occ.take(k_end, -1e3, 1e3, -1e3, z0, 0)
            occ.take(k_end, -1e3, 1e3, z1, 1e3, 0)
            base_len = flanges[k_base]
            occ.take(k_base, *((-1e3, partial[4] + 2 * t) if end == 0 else (base_len - partial[4] - 2 * t, 1e3)), -1e3, 1e3, 0)
            ends = [e for e in ends if e != end]
    doubler = ()
    if kind != "constant":
        ratio = float(rng.uniform(1.1, 1.24) if kind == "variable" else rng.uniform(1.5, 2.2))
        for _ in range(12):  # a variable or multi-wall part needs its doubler
            k = int(rng.integers(0, nf))
            s0 = between(rng, 2 * t, 0.4 * flanges[k])
            s1 = between(rng, 0.6 * flanges[k], flanges[k] - 2 * t)
            z0, z1 = between(rng, 0.05, 0.4) * W, between(rng, 0.6, 0.95) * W
            if s1 - s0 > 3 * t and occ.take(k, s0, s1, z0, z1, 1.0):
                doubler = (k, s0, s1, z0, z1, round(t * (ratio - 1.0), 3))
                break
    cutouts = []
    for b, (turn, r) in enumerate(bends):
        if abs(turn) >= 179 or rng.random() > 0.3 * scale + 0.1:
            continue
        if partial and b == (0 if partial[0] == 0 else len(bends) - 1):
            continue
        z0 = between(rng, 0.15, 0.6) * W
        z1 = z0 + between(rng, 0.1, 0.3) * W
        d0, d1 = between(rng, 0.5, 2.5) * t, between(rng, 0.5, 2.5) * t
        if occ.take(b, flanges[b] - d0 - 1.5 * t, 1e3, z0, z1, t) and occ.take(b + 1, -1e3, d1 + 1.5 * t, z0, z1, t):
            cutouts.append((b, round(z0, 3), round(z1, 3), round(d0, 3), round(d1, 3)))
    louvers = []
    for _ in range(int(rng.integers(0, 1 + round(3 * scale)))):
        k = int(rng.integers(0, nf))
        alpha, r, a_len = between(rng, 20, 45), between(rng, 0.5, 1.5) * t, between(rng, 3, 7) * t
        b_len = between(rng, 2, 5) * t if rng.random() < 0.5 else 0.0
        reach = louver_reach(t, alpha, r, a_len, b_len, t)
        sig = between(rng, 2 * t, flanges[k] - reach - 2 * t)
        count = int(rng.integers(1, 6))
        span = between(rng, 8, max(8.5, 0.7 * W / count))
        up = bool(rng.random() < 0.5)
        z = between(rng, 2 * t, W - count * (span + 2 * t))
        for j in range(count):
            z0 = z + j * (span + 2 * t)
            if z0 + span < W - 2 * t and occ.take(k, sig, sig + reach, z0, z0 + span, t):
                louvers.append((k, sig, round(z0, 3), round(z0 + span, 3), up, alpha, r, a_len, b_len))
    holes, slots = [], []

    def hole(k, sig, z, r, kind_h):
        e = r + (0.6 * t + 0.2 if kind_h != "drill" else 0.0)
        if e <= sig <= flanges[k] - e and e + 1 <= z <= W - e - 1 and occ.take(k, sig - e, sig + e, z - e, z + e, max(1.0, t)):
            holes.append((k, sig, z, r, kind_h))

    for _ in range(int(rng.integers(0, 1 + round(10 * scale)))):
        k = int(rng.integers(0, nf))
        r = between(rng, 0.8, max(0.9, min(4.0, 0.15 * flanges[k], 0.1 * W)))
        hole(k, between(rng, 0, flanges[k]), between(rng, 0, W), r, ["drill", "drill", "csk+", "csk-"][int(rng.integers(0, 4))])
    for _ in range(int(rng.integers(0, 1 + round(3 * scale)))):  # rows and grids of holes (perforations, bolt rows)
        k = int(rng.integers(0, nf))
        r = between(rng, 0.6, max(0.7, min(2.5, 0.08 * flanges[k])))
        pitch = between(rng, 2.6 * r + t, 5 * r + 2 * t)
        rows, cols = int(rng.integers(1, 4)), int(rng.integers(2, 2 + round(10 * scale)))
        s0, z0 = between(rng, 0, flanges[k] - rows * pitch), between(rng, 0, W - cols * pitch)
        kind_h = "drill" if rng.random() < 0.8 else "csk+"
        for a in range(rows):
            for b in range(cols):
                hole(k, round(s0 + (a + 0.5) * pitch, 3), round(z0 + (b + 0.5) * pitch, 3), r, kind_h)
    for _ in range(int(rng.integers(0, 1 + round(4 * scale)))):
        k = int(rng.integers(0, nf))
        r, length = between(rng, 0.8, 2.5), between(rng, 4, 14)
        sig, z = between(rng, r, flanges[k] - length - r), between(rng, r + 1, W - r - 1)
        if occ.take(k, sig - r, sig + length + r, z - r, z + r, max(1.0, t)):
            slots.append((k, sig, z, length, r))
    tabs, notches = [], []
    for end in ends:
        if rng.random() < 0.3:
            z0 = between(rng, 0.1, 0.5) * W
            tabs.append((end, z0, min(z0 + between(rng, 0.15, 0.4) * W, 0.9 * W), between(rng, 3, 12)))
        elif rng.random() < 0.3:
            z0 = between(rng, 0.1, 0.5) * W
            k = 0 if end == 0 else nf - 1
            depth = between(rng, 2, max(2.5, min(8, 0.3 * flanges[k])))
            notch = (end, z0, min(z0 + between(rng, 0.1, 0.3) * W, 0.9 * W), depth)
            if occ.take(k, *((-1e3, depth + t) if end == 0 else (flanges[k] - depth - t, 1e3)), notch[1], notch[2], t):
                notches.append(notch)
    corner = between(rng, 0.5, max(0.6, min(3.0, 0.1 * W))) if rng.random() < 0.6 else 0.0
    return BentSheetParams(t, W, tuple(flanges), tuple(bends), partial, tuple(cutouts), tuple(holes), tuple(slots),
                           tuple(louvers), tuple(tabs), tuple(notches), round(corner, 3), doubler)


def _flange_frame(cl: CentreLine, k: int):
    """3D ``(origin, d, n)`` of flange ``k`` (origin at its start on the mid-surface, z = 0)."""
    _, _, p0, d = cl.flange(k)
    return np.array([p0[0], p0[1], 0.0]), np.array([d[0], d[1], 0.0]), np.array([-d[1], d[0], 0.0])


def build(p: BentSheetParams) -> Part:
    """Build and tag a bent sheet-metal bracket."""
    book = WallBook()
    t, W = p.thickness, p.width
    h, eps = t / 2, OVERSHOOT * t
    cl = CentreLine(p.flanges, p.bends, t)
    walls = [book.new(t, kind="flange" if e[0] == "line" else "bend") for e in cl.elems]

    def tags(k, side):
        return [(walls[k], side)]

    S = cl.length
    ts = sheet_prism(cl, 0.0, S, 0.0, W, tags=tags)
    adds = [sheet_prism(cl, S, S + ln, z0, z1, tags=tags) if end else sheet_prism(cl, -ln, 0.0, z0, z1, tags=tags)
            for end, z0, z1, ln in p.tabs]
    if p.doubler:
        k, s0, s1, z0, z1, td = p.doubler
        dw = book.new(t + td, kind="doubler")
        fk = 2 * k  # flanges sit at the even element indices
        s_start = cl.flange(k)[0]
        adds.append(sheet_prism(cl, s_start + s0, s_start + s1, z0, z1, lo=h, hi=h + td,
                                tags=lambda kk, side: [(dw, PLUS)] if side == PLUS else [LATERAL_TAG]))
        ts = TaggedShape(ts.shape, [tg | {(dw, MINUS)} if (walls[fk], MINUS) in tg else tg for tg in ts.tags])
    if adds:
        ts = fuse(ts, adds)
    lo, hi = -h - eps, h + eps + (p.doubler[5] if p.doubler else 0.0)
    cutters = []
    if p.partial:
        end, z0, z1, rw, rd = p.partial
        if end == 1:
            sb = cl.bend(len(p.bends) - 1)[0]
            rng_s = [(sb, S + 1.0, -1.0, z0 - rw), (sb, S + 1.0, z1 + rw, W + 1.0), (sb - rd, S + 1.0, z0 - rw, z0), (sb - rd, S + 1.0, z1, z1 + rw)]
        else:
            sb = cl.bend(0)[1]
            rng_s = [(-1.0, sb, -1.0, z0 - rw), (-1.0, sb, z1 + rw, W + 1.0), (-1.0, sb + rd, z0 - rw, z0), (-1.0, sb + rd, z1, z1 + rw)]
        cutters += [sheet_prism(cl, a, b, za, zb, lo=lo, hi=hi) for a, b, za, zb in rng_s]
    for b, z0, z1, d0, d1 in p.bend_cutouts:
        s0, s1 = cl.bend(b)
        cutters.append(sheet_prism(cl, s0 - d0, s1 + d1, z0, z1, lo=lo, hi=hi))
    for end, z0, z1, depth in p.notches:
        cutters.append(sheet_prism(cl, S - depth, S + 1.0, z0, z1, lo=lo, hi=hi) if end else sheet_prism(cl, -1.0, depth, z0, z1, lo=lo, hi=hi))
    for k, sig, z, r, kind in p.holes:
        o, d, n = _flange_frame(cl, k)
        c = o + sig * d + np.array([0, 0, z])
        if kind == "drill":
            cutters.append(cylinder(c - (h + eps) * n, n, r, t + 2 * eps))
        else:
            cutters.append(countersink_tool(c, n if kind == "csk+" else -n, r, t, 0.6 * t, eps))
    for k, sig, z, length, r in p.slots:
        o, d, n = _flange_frame(cl, k)
        base = o + sig * d + np.array([0, 0, z]) - (h + eps) * n
        loop = [line((0, -r), (length, -r)), arc((length, 0), r, -math.pi / 2, math.pi / 2), line((length, r), (0, r)),
                arc((0, 0), r, math.pi / 2, 3 * math.pi / 2)]
        cutters.append(placed(prism([loop], t + 2 * eps), base, d, np.array([0, 0, -1.0]), n))
    slats = []
    for k, sig, z0, z1, up, alpha, r, a_len, b_len in p.louvers:
        o, d, n = _flange_frame(cl, k)
        nn = n if up else -n
        origin = o + sig * d + np.array([0, 0, z0 if up else z1])
        slat, win = louver_tools(book, origin, d, nn, t, alpha, r, a_len, b_len, z1 - z0, t)
        slats.append(slat)
        cutters.append(win)
    ts = cut_and_add(ts, cutters, slats)
    if p.corner_round > 0:
        ts = fillet_where(ts, lambda e: p.corner_round if _is_corner(cl, p, e) else None)
    return Part(ts, book)


def _is_corner(cl: CentreLine, p: BentSheetParams, e) -> bool:
    """A through-thickness edge at a corner of a free end (or of a tab)."""
    t = p.thickness
    if not e.is_line or abs(e.length - t) > 1e-6:
        return False
    hem = abs(p.bends[-1][0]) >= 179.0
    corners = []
    for end in (0, 1):
        if end == 1 and hem:
            continue
        s_end = cl.length if end else 0.0
        zs = (0.0, p.width)
        if p.partial and p.partial[0] == end:
            zs = (p.partial[1], p.partial[2])
        corners += [(s_end, z) for z in zs]
        corners += [(s_end + (ln if end else -ln), z) for e_, z0, z1, ln in p.tabs if e_ == end for z in (z0, z1)]
    for s, z in corners:
        q = cl.point(s)
        if abs(e.mid[0] - q[0]) < 1e-6 and abs(e.mid[1] - q[1]) < 1e-6 and abs(e.mid[2] - z) < 1e-6:
            return True
    return False
