"""Drafted and tapered walls: a plate whose thickness ramps between two levels (wedge
zone between optional constant zones) with drafted ribs underneath and holes.

The tapered zone is one wall whose designed thickness runs from ``t0`` to ``t1``; its
skins are not parallel (designed angle ``atan((t1 - t0) / length)``). A drafted rib has
a trapezoidal section: its thickness runs from ``t_top`` at the free edge to
``t_base`` at the plate, its two sides meet at twice the draft angle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from OCP.gp import gp_Ax1, gp_Dir, gp_Pnt, gp_Trsf

from midsurf_lib.synth.common import MULTI_WALL_RATIO, Part, grid_pattern, uniform
from midsurf_lib.synth.labels import MINUS, PLUS, WallBook, cut, fuse
from midsurf_lib.synth.primitives import cylinder, line, prism, transformed

__all__ = ["TaperedParams", "sample", "build"]

#: Thickness ratio range of the ramp for variable (not multi-wall) parts.
RAMP_RATIO_VARIABLE = (1.1, 1.25)
#: Thickness ratio range of the ramp for multi-wall parts.
RAMP_RATIO_MULTI = (1.5, 2.5)


@dataclass(frozen=True)
class TaperedParams:
    """Parameters of a tapered plate (mm, degrees)."""

    zone0: float  # length of the constant zone at t0 (0 = none)
    ramp: float  # length of the tapered zone
    zone1: float  # length of the constant zone at t1 (0 = none)
    t0: float
    t1: float
    depth: float  # extrusion (z)
    ribs: tuple  # z positions of drafted ribs under the plate
    rib_base: float
    rib_top: float
    rib_height: float
    holes: tuple  # ((x, z, r), ...)


def sample(rng: np.random.Generator, kind: str, small: bool = False) -> TaperedParams:
    """Draw tapered-plate parameters (kinds ``variable`` and ``multi-wall``)."""
    t0 = uniform(rng, 1.5, 3.5)
    multi = kind == "multi-wall"
    ratio = uniform(rng, *(RAMP_RATIO_MULTI if multi else RAMP_RATIO_VARIABLE), digits=3)
    t1 = round(t0 * ratio, 2)
    zone0 = uniform(rng, 15, 50) if (multi or rng.random() < 0.5) else 0.0
    zone1 = uniform(rng, 15, 50) if (multi or rng.random() < 0.5) else 0.0
    ramp = uniform(rng, 20, 80)
    depth = uniform(rng, 30, 120)
    scale = 0.4 if small else 1.0
    n_ribs = int(rng.integers(0, 1 + round(4 * scale)))
    ribs = tuple(round(depth * (k + 1) / (n_ribs + 1), 2) for k in range(n_ribs))
    draft = math.radians(uniform(rng, 0.5, 3.0))
    rib_height = uniform(rng, 5, 20)
    if multi:
        nominal = uniform(rng, 1.2, 3.0)
    else:  # every nominal thickness within one band below the multi-wall ratio
        nominal = uniform(rng, t1 / 1.25, t0 * 1.25)
    half_change = min(rib_height * math.tan(draft), 0.3 * nominal)
    rib_base = round(nominal + half_change, 2)
    rib_top = round(nominal - half_change, 2)
    length = zone0 + ramp + zone1
    holes = tuple((uniform(rng, 0.05, 0.95) * length, uniform(rng, 0.1, 0.9) * depth, uniform(rng, 1.0, 3.5))
                  for _ in range(int(rng.integers(0, 1 + round(14 * scale)))))
    if rng.random() < 0.85:
        holes = holes + grid_pattern(rng, length, depth, round(14 * scale) or 1, round(8 * scale) or 1, (0.8, 3.0))
    return TaperedParams(zone0, ramp, zone1, t0, t1, depth, ribs, rib_base, rib_top, rib_height, holes)


def build(p: TaperedParams) -> Part:
    """Build and tag a tapered plate."""
    book = WallBook()
    x1 = p.zone0
    x2 = x1 + p.ramp
    x3 = x2 + p.zone1
    angle = math.atan2(p.t1 - p.t0, p.ramp)
    w_ramp = book.new(min(p.t0, p.t1), max(p.t0, p.t1), max_angle=abs(angle), kind="taper")
    w0 = book.new(p.t0, kind="zone") if p.zone0 > 0 else None
    w1 = book.new(p.t1, kind="zone") if p.zone1 > 0 else None
    bottom_tags = [(w, MINUS) for w in (w0, w_ramp, w1) if w is not None]
    loop = [line((0, 0), (x3, 0), *bottom_tags), line((x3, 0), (x3, p.t1))]
    if w1 is not None:
        loop.append(line((x3, p.t1), (x2, p.t1), (w1, PLUS)))
    loop.append(line((x2, p.t1), (x1, p.t0), (w_ramp, PLUS)))
    if w0 is not None:
        loop.append(line((x1, p.t0), (0, p.t0), (w0, PLUS)))
    loop.append(line((0, p.t0), (0, 0)))
    ts = prism([loop], p.depth)
    ribs = []
    if p.ribs:
        # rib section in the (X = -z, Y = y) plane, swept along +Z, then turned so Z -> x
        rot = gp_Trsf()
        rot.SetRotation(gp_Ax1(gp_Pnt(0, 0, 0), gp_Dir(0, 1, 0)), math.pi / 2)
        draft2 = 2 * math.atan2((p.rib_base - p.rib_top) / 2, p.rib_height)
        for z in p.ribs:
            w = book.new(p.rib_top, p.rib_base, max_angle=draft2, kind="drafted rib")
            X = -z
            hb, ht, h = p.rib_base / 2, p.rib_top / 2, p.rib_height
            sec = [
                line((X - hb, 0.0), (X - ht, -h), (w, MINUS)),
                line((X - ht, -h), (X + ht, -h)),
                line((X + ht, -h), (X + hb, 0.0), (w, PLUS)),
                line((X + hb, 0.0), (X - hb, 0.0)),
            ]
            ribs.append(transformed(prism([sec], x3), rot))
        ts = fuse(ts, ribs)
    cutters = []
    placed = []
    for x, z, r in p.holes:
        if x < 2 * r or x3 - x < 2 * r or z < 2 * r or p.depth - z < 2 * r:
            continue
        if any(abs(z - zr) < r + p.rib_base for zr in p.ribs):
            continue
        if any(math.hypot(x - a, z - b) < 2.2 * max(r, c) for a, b, c in placed):
            continue
        placed.append((x, z, r))
        cutters.append(cylinder((x, -1.0, z), (0, 1, 0), r, max(p.t0, p.t1) + 2.0))
    if cutters:
        ts = cut(ts, cutters)
    return Part(ts, book)


assert MULTI_WALL_RATIO <= RAMP_RATIO_MULTI[0] and RAMP_RATIO_VARIABLE[1] < MULTI_WALL_RATIO
