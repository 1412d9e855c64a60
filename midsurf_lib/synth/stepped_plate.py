"""Stepped plates: regions of different thickness over one flat skin (or a joggled plate
of one thickness), with through holes, blind pockets and split skins.

The profile (in the x-y plane, thickness along y, extruded along z) lists regions
``k`` with bottom ``y_k`` and thickness ``t_k``; each region is a wall. Consecutive
regions that share a bottom level share one bottom face, which is then the ``-`` skin
of all their walls (a one-to-many group). A blind pocket's floor is the ``+`` skin of a
new wall of thickness ``t_k - depth`` whose ``-`` skin is the region's bottom face.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from midsurf_lib.synth.common import Part, grid_pattern, thickness_plan, uniform
from midsurf_lib.synth.labels import LATERAL_TAG, MINUS, PLUS, TaggedShape, WallBook, cut, split_faces
from midsurf_lib.synth.primitives import box, cylinder, edge_on_plane, face_point_normal, line, prism

__all__ = ["SteppedPlateParams", "sample", "build"]

#: Smallest pocket floor thickness as a fraction of the region thickness.
POCKET_MIN_FLOOR = 0.35


@dataclass(frozen=True)
class SteppedPlateParams:
    """Parameters of a stepped plate (mm)."""

    widths: tuple  # region lengths along x
    bottoms: tuple  # region bottom levels y_k
    thicknesses: tuple  # region thicknesses t_k
    depth: float  # extrusion along z
    holes: tuple  # ((region, s, z, r), ...)
    pockets: tuple  # ((region, s0, s1, z0, z1, floor_fraction), ...)
    splits: tuple  # ((z,), ...) split the bottom skin along x at height z


def sample(rng: np.random.Generator, kind: str, small: bool = False) -> SteppedPlateParams:
    """Draw stepped-plate parameters for a target kind (constant gives a joggled plate)."""
    n = int(rng.integers(2, 4 if small else 6))
    widths = tuple(uniform(rng, 15, 60) for _ in range(n))
    if kind == "constant":
        t = thickness_plan(rng, kind, 1, base=(1.5, 5.0))[0]
        levels = [0.0]
        for _ in range(n - 1):
            levels.append(round(levels[-1] + rng.choice([-1, 1]) * uniform(rng, 0.3, 0.8) * t, 2))
        thick = (t,) * n
        bottoms = tuple(levels)
    else:
        base = thickness_plan(rng, kind, 2, base=(1.5, 5.0))
        thick = tuple(base[k % 2] if k < 2 else (base[int(rng.integers(0, 2))]) for k in range(n))
        bottoms = (0.0,) * n
    scale = 0.4 if small else 1.0
    depth = uniform(rng, 30, 120)
    holes = tuple((int(rng.integers(0, n)), uniform(rng, 0.3, 0.7), uniform(rng, 0.15, 0.85) * depth, uniform(rng, 1.0, 4.0))
                  for _ in range(int(rng.integers(0, 1 + round(12 * scale)))))
    if rng.random() < 0.85:
        k = int(rng.integers(0, n))
        extra = tuple((k, round(u / widths[k], 4), v, r) for u, v, r in grid_pattern(rng, widths[k], depth, round(5 * scale) or 1, round(14 * scale) or 1, (0.8, 3.0)))
        holes = holes + extra
    pockets = []
    if kind == "multi-wall":  # a pocket floor is a thinner wall (ratio >= 1.3)
        for _ in range(int(rng.integers(0, 1 + round(3 * scale)))):
            k = int(rng.integers(0, n))
            s0 = uniform(rng, 0.15, 0.4)
            z0 = uniform(rng, 0.1, 0.4) * depth
            pockets.append((k, s0, s0 + uniform(rng, 0.2, 0.45), z0, z0 + uniform(rng, 0.2, 0.45) * depth, uniform(rng, POCKET_MIN_FLOOR, 0.7)))
    splits = tuple((uniform(rng, 0.2, 0.8) * depth,) for _ in range(int(rng.integers(0, 3))))
    return SteppedPlateParams(widths, bottoms, thick, depth, holes, tuple(pockets), splits)


def _region_x(p: SteppedPlateParams):
    xs = [0.0]
    for w in p.widths:
        xs.append(xs[-1] + w)
    return xs


def _runs(xs, levels, tags, forward: bool):
    """Profile elements of one skin: a line per run of equal level (carrying the tags of
    all its regions) and a lateral step between runs; left to right or right to left."""
    n = len(levels)
    runs = []
    k = 0
    while k < n:
        m = k
        while m + 1 < n and abs(levels[m + 1] - levels[k]) < 1e-9:
            m += 1
        runs.append((xs[k], xs[m + 1], levels[k], [tags[j] for j in range(k, m + 1)]))
        k = m + 1
    out = []
    if forward:
        for r, (x0, x1, y, tg) in enumerate(runs):
            out.append(line((x0, y), (x1, y), *tg))
            if r + 1 < len(runs):
                out.append(line((x1, y), (x1, runs[r + 1][2])))
    else:
        for r in range(len(runs) - 1, -1, -1):
            x0, x1, y, tg = runs[r]
            out.append(line((x1, y), (x0, y), *tg))
            if r > 0:
                out.append(line((x0, y), (x0, runs[r - 1][2])))
    return out


def build(p: SteppedPlateParams) -> Part:
    """Build and tag a stepped plate."""
    book = WallBook()
    n = len(p.widths)
    xs = _region_x(p)
    walls = [book.new(t, kind="region") for t in p.thicknesses]
    tops = [b + t for b, t in zip(p.bottoms, p.thicknesses)]
    loop = _runs(xs, list(p.bottoms), [(w, MINUS) for w in walls], forward=True)
    loop.append(line((xs[n], p.bottoms[-1]), (xs[n], tops[-1])))
    loop += _runs(xs, tops, [(w, PLUS) for w in walls], forward=False)
    loop.append(line((xs[0], tops[0]), (xs[0], p.bottoms[0])))
    ts = prism([loop], p.depth)
    cutters = []
    for k, s0, s1, z0, z1, frac in p.pockets:
        t = p.thicknesses[k]
        floor = p.bottoms[k] + frac * t
        pw = book.new(frac * t, kind="pocket")
        x0 = xs[k] + s0 * p.widths[k]
        x1 = xs[k] + min(s1, 0.9) * p.widths[k]
        tool = box((x0, floor, z0), (x1 - x0, t * 2, min(z1, 0.95 * p.depth) - z0))

        def rule(f, pw=pw):
            _, nrm = face_point_normal(f)
            return [(pw, PLUS)] if nrm[1] < -0.999 else [LATERAL_TAG]

        cutters.append(TaggedShape.from_rule(tool, rule))
        ts = TaggedShape(ts.shape, [tags | {(pw, MINUS)} if (walls[k], MINUS) in tags else tags for tags in ts.tags])
    placed = []
    for k, s, z, r in p.holes:
        x = xs[k] + s * p.widths[k]
        if r > 0.3 * p.widths[k] or z < 1.5 * r or p.depth - z < 1.5 * r or any(math.hypot(x - a, z - b) < 2.2 * max(r, c) for a, b, c in placed):
            continue
        placed.append((x, z, r))
        lo = min(p.bottoms) - 1.0
        cutters.append(cylinder((x, lo, z), (0, 1, 0), r, max(b + t for b, t in zip(p.bottoms, p.thicknesses)) - lo + 1.0))
    if cutters:
        ts = cut(ts, cutters)
    edges = []
    for (z,) in p.splits:
        b = p.bottoms[0]
        x1 = xs[1]
        edges.append(edge_on_plane((xs[0], b, z), (x1 if len(set(p.bottoms)) > 1 else xs[-1], b, z)))
    if edges:
        ts = split_faces(ts, edges)
    return Part(ts, book)
