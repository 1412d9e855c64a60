"""Shared pieces of the part families: the built part, thickness plans, kinds.

A family module defines a frozen parameter dataclass, ``sample(rng, kind, small)``
drawing parameters for a target kind, and ``build(params) -> Part``.
"""

from __future__ import annotations

from dataclasses import dataclass, asdict
from typing import Any

import numpy as np

from midsurf_lib.synth.labels import TaggedShape, WallBook

__all__ = [
    "KINDS",
    "MULTI_WALL_RATIO",
    "VARIABLE_RATIO",
    "Part",
    "thickness_plan",
    "uniform",
    "params_dict",
]

#: The three dataset kinds (finest category): constant, variable-not-multi, multi-wall.
KINDS = ("constant", "variable", "multi-wall")
#: Two designed thicknesses count as distinct walls of a multi-wall part at this ratio.
MULTI_WALL_RATIO = 1.3
#: Thicknesses closer than this ratio count as the same designed thickness.
VARIABLE_RATIO = 1.02
#: Thickness ratios drawn for "variable" parts that are not multi-wall.
VARIABLE_RATIO_RANGE = (1.08, 1.25)
#: Thickness ratios drawn for multi-wall parts.
MULTI_RATIO_RANGE = (1.45, 2.6)


@dataclass
class Part:
    """A built part: the tagged final solid and its wall book."""

    shape: TaggedShape
    book: WallBook


def uniform(rng: np.random.Generator, lo: float, hi: float, digits: int = 2) -> float:
    """A uniform draw rounded to ``digits`` decimals (parameters stay readable)."""
    return round(float(rng.uniform(lo, hi)), digits)


def thickness_plan(rng: np.random.Generator, kind: str, n_roles: int, base: tuple = (1.0, 3.0)) -> list[float]:
    """Designed thicknesses for ``n_roles`` wall roles of a part of the target kind.

    ``constant``: all equal. ``variable``: roles differ by a ratio in
    :data:`VARIABLE_RATIO_RANGE` (below the multi-wall ratio). ``multi-wall``: the
    second role differs from the first by a ratio in :data:`MULTI_RATIO_RANGE`.
    """
    t0 = uniform(rng, *base)
    if kind == "constant" or n_roles == 1:
        return [t0] * n_roles
    rr = VARIABLE_RATIO_RANGE if kind == "variable" else MULTI_RATIO_RANGE
    out = [t0]
    for k in range(1, n_roles):
        r = float(rng.uniform(*rr))
        out.append(round(t0 * r if rng.random() < 0.5 or kind == "multi-wall" else t0 / r, 2))
    return out


def params_dict(p: Any) -> dict:
    """JSON-ready dict of a parameter dataclass (tuples become lists)."""

    def conv(v):
        if isinstance(v, (tuple, list)):
            return [conv(x) for x in v]
        if isinstance(v, (np.floating, np.integer)):
            return v.item()
        return v

    return {k: conv(v) for k, v in asdict(p).items()}


def grid_pattern(rng: np.random.Generator, size_u: float, size_v: float, max_u: int, max_v: int,
                 r_range: tuple = (0.8, 3.0), margin: float = 0.12, spacing: float = 2.6) -> tuple:
    """A regular grid of holes over a ``size_u x size_v`` region (vents, perforations).

    Returns ``((u, v, r), ...)`` with ``u, v`` measured from the region's corner; the
    radius is capped so neighbouring holes stay ``spacing`` radii apart.
    """
    nu = int(rng.integers((max_u + 1) // 2, max_u + 1))
    nv = int(rng.integers((max_v + 1) // 2, max_v + 1))
    pu = (1 - 2 * margin) * size_u / nu
    pv = (1 - 2 * margin) * size_v / nv
    r = min(uniform(rng, *r_range), pu / spacing, pv / spacing)
    if r < 0.4:
        return ()
    return tuple(
        (round(margin * size_u + (a + 0.5) * pu, 3), round(margin * size_v + (b + 0.5) * pv, 3), round(r, 3))
        for a in range(nu) for b in range(nv)
    )
