"""Canonical sanity parts: small thin-walled solids whose correct groups are obvious.

Each :class:`SanityPart` is built with cadquery in a couple of lines and states its
reference groups by *probe points*: a point in the interior of every face of every group
side (``(side_a_points, side_b_points)`` per group). :func:`reference_groups` maps the
probes to canonical face ids of the loaded model, so the expectation does not depend on
OCCT's face order. A scorer passes a part when its composed groups equal these exactly
(group-exact, no non-bipartite component).

The set covers what real parts have and the synthetic generator ``synth-2`` lacked or had
rarely: a plain plate with no feature at all (whose topology cannot tell its thin axis
from its long ones), drilled, countersunk and counterbored holes and slots, sharp and
radiused L / U / Z / hat profiles, a shelled open box, a tube, a ribbed panel and a
chamfered edge.

>>> [p.name for p in sanity_parts()][:3]
['plain_plate', 'plain_plate_t1', 'plain_plate_t3']
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from midsurf_lib.synth.probes import bend_probes, leg_probes, open_profile, probe_faces

__all__ = [
    "SanityPart",
    "bend_probes",
    "check_scorer",
    "leg_probes",
    "open_profile",
    "probe_faces",
    "reference_groups",
    "sanity_parts",
    "write_sanity_step",
]


@dataclass(frozen=True)
class SanityPart:
    """A canonical part: a builder (returns a cadquery Workplane) and its probe groups."""

    name: str
    build: Callable
    groups: tuple  # ((points_a, points_b), ...) with points as (x, y, z) tuples
    note: str = ""


def _plate(a=100.0, b=80.0, t=2.0):
    import cadquery as cq

    return cq.Workplane("XY").box(a, b, t)


def _skins(t, xy=(30.0, 25.0)):
    x, y = xy
    return (((x, y, t / 2),), ((x, y, -t / 2),))





_L = [(0.0, 40.0), (0.0, 0.0), (50.0, 0.0)]
_U = [(0.0, 30.0), (0.0, 0.0), (50.0, 0.0), (50.0, 30.0)]
_Z = [(0.0, 30.0), (0.0, 0.0), (40.0, 0.0), (40.0, -30.0)]
_HAT = [(-20.0, 0.0), (0.0, 0.0), (0.0, 25.0), (40.0, 25.0), (40.0, 0.0), (60.0, 0.0)]


def _profile_parts():
    parts = []
    for pname, pts in (("L", _L), ("U", _U), ("Z", _Z), ("hat", _HAT)):
        parts.append(
            SanityPart(
                f"{pname}_sharp",
                lambda pts=pts: open_profile(pts, 0.0),
                leg_probes(pts),
                "sharp fold, no bend radius",
            )
        )
        parts.append(
            SanityPart(
                f"{pname}_radiused",
                lambda pts=pts: open_profile(pts, 3.0),
                leg_probes(pts) + bend_probes(pts, 3.0),
                "bends of inner radius 3: each bend is a wall of its own",
            )
        )
    return parts


def _holes_plate(kind):
    def build():
        wp = _plate(100, 80, 3).faces(">Z").workplane()
        pts = [(-30, -20), (30, -20), (-30, 20)]
        if kind == "drilled":
            return wp.pushPoints(pts).hole(6)
        if kind == "countersunk":
            return wp.pushPoints(pts).cskHole(6, 11, 90)
        if kind == "counterbored":
            return wp.pushPoints(pts).cboreHole(6, 12, 1.5)
        if kind == "slot":
            return wp.pushPoints(pts).slot2D(20, 6).cutThruAll()
        raise ValueError(kind)

    return build


def _ribbed():
    import cadquery as cq

    base = _plate(100, 80, 2)
    rib = cq.Workplane("XY").box(80, 2, 12).translate((0, 0, 1 + 6 - 0.0))
    return base.union(rib.translate((0, -20, 0))).union(rib.translate((0, 20, 0)))


def _shell_box():
    import cadquery as cq

    outer = cq.Workplane("XY").box(80, 60, 40)
    inner = cq.Workplane("XY").box(76, 56, 40).translate((0, 0, 2))
    return outer.cut(inner)


def _tube():
    import cadquery as cq

    return cq.Workplane("XY").circle(20).circle(18).extrude(100)


def _chamfered():
    return _plate(100, 80, 3).edges(">Z and >X").chamfer(1.0)


def sanity_parts() -> list[SanityPart]:
    """The canonical parts, in a fixed order."""
    parts = [
        SanityPart("plain_plate", lambda: _plate(100, 80, 2), (_skins(2),), "box(100, 80, 2), six faces"),
        SanityPart("plain_plate_t1", lambda: _plate(100, 80, 1), (_skins(1),)),
        SanityPart("plain_plate_t3", lambda: _plate(100, 80, 3), (_skins(3),)),
        SanityPart("plain_plate_small", lambda: _plate(10, 8, 0.2), (_skins(0.2, (3.0, 2.5)),), "0.1x scale"),
        SanityPart("plain_plate_large", lambda: _plate(1000, 800, 20), (_skins(20, (300.0, 250.0)),), "10x scale"),
        SanityPart("plate_drilled", _holes_plate("drilled"), (_skins(3, (0.0, 0.0)),)),
        SanityPart("plate_countersunk", _holes_plate("countersunk"), (_skins(3, (0.0, 0.0)),), "cones are lateral"),
        SanityPart(
            "plate_counterbored",
            _holes_plate("counterbored"),
            ((((0.0, 0.0, 1.5), (-25.5, -20.0, 0.0), (34.5, -20.0, 0.0), (-25.5, 20.0, 0.0)), ((0.0, 0.0, -1.5),)),),
            "each counterbore floor (1.5 of 3 left) opposes the bottom, beside the top",
        ),
        SanityPart("plate_slots", _holes_plate("slot"), (_skins(3, (0.0, 0.0)),)),
        SanityPart("plate_chamfered", _chamfered, (_skins(3, (0.0, 0.0)),), "the chamfer face is lateral"),
        SanityPart(
            "tube",
            _tube,
            ((((20.0, 0.0, 50.0),), ((18.0, 0.0, 50.0),)),),
            "outer and inner cylinder",
        ),
        SanityPart(
            "shelled_box",
            _shell_box,
            (
                (((0.0, 0.0, -20.0),), ((0.0, 0.0, -18.0),)),
                (((40.0, 0.0, 0.0),), ((38.0, 0.0, 0.0),)),
                (((-40.0, 0.0, 0.0),), ((-38.0, 0.0, 0.0),)),
                (((0.0, 30.0, 0.0),), ((0.0, 28.0, 0.0),)),
                (((0.0, -30.0, 0.0),), ((0.0, -28.0, 0.0),)),
            ),
            "open box 80 x 60 x 40, wall 2, sharp corners",
        ),
        SanityPart(
            "ribbed_panel",
            _ribbed,
            (
                (((0.0, 0.0, -1.0),), ((0.0, 0.0, 1.0), (0.0, -35.0, 1.0), (0.0, 35.0, 1.0))),
                (((0.0, -21.0, 7.0),), ((0.0, -19.0, 7.0),)),
                (((0.0, 19.0, 7.0),), ((0.0, 21.0, 7.0),)),
            ),
            "two ribs 2 x 12 that stop short of the plate's ends",
        ),
    ]
    return parts + _profile_parts()



def reference_groups(part: SanityPart, model) -> tuple:
    """The part's reference groups as canonical ``(A, B)`` face-id tuples (sorted)."""
    groups = []
    for pa, pb in part.groups:
        a, b = tuple(sorted(set(probe_faces(model, pa)))), tuple(sorted(set(probe_faces(model, pb))))
        groups.append((a, b) if min(a) < min(b) else (b, a))
    return tuple(sorted(groups, key=lambda g: min(g[0] + g[1])))


def write_sanity_step(part: SanityPart, path) -> None:
    """Build the part and write it as a STEP file (one solid)."""
    from midsurf_lib.brep import save_step

    solids = part.build().solids().vals()
    if len(solids) != 1:
        raise RuntimeError(f"sanity part {part.name}: {len(solids)} solids, expected 1")
    save_step(solids[0].wrapped, path)


def check_scorer(checkpoint=None, verbose: bool = True) -> dict:
    """Pair every sanity part with a checkpoint; ``{name: passed}`` (group-exact)."""
    import tempfile
    from pathlib import Path

    from midsurf_lib.brep import load_step
    from midsurf_lib.pipeline import load_scorer, pair_model

    scorer = load_scorer(checkpoint)
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for part in sanity_parts():
            path = Path(tmp) / f"{part.name}.step"
            write_sanity_step(part, path)
            model = load_step(path)
            ref = reference_groups(part, model)
            comp = pair_model(model, scorer).composition
            out[part.name] = comp.is_valid and comp.groups == ref
            if verbose:
                print(f"{part.name:20s} {'pass' if out[part.name] else 'FAIL'}  groups {len(comp.groups)} of {len(ref)}")
    if verbose:
        print(f"{sum(out.values())} of {len(out)} sanity parts paired exactly")
    return out


if __name__ == "__main__":  # python -m midsurf_lib.realbench.sanity [CHECKPOINT]
    import argparse
    import sys

    ap = argparse.ArgumentParser(description="Pair every canonical sanity part with a scorer checkpoint; exit 1 unless all pair exactly.")
    ap.add_argument("checkpoint", nargs="?", default=None, help="scorer checkpoint (default: the shipped one)")
    result = check_scorer(ap.parse_args().checkpoint)
    sys.exit(0 if all(result.values()) else 1)
