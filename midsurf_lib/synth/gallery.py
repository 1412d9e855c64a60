"""The convention gallery: small cadquery parts, one or more per rule of ``docs/convention.md``.

Every case states its expected groups by *probe points* (a point inside every face of
every group side, mapped to canonical face ids by :func:`~midsurf_lib.synth.probes.probe_faces`),
so the expectation follows from the construction and not from any pairing method. A
pairing method passes a case when its composed groups equal the expected ones exactly
(group-exact, no non-bipartite component). ``make test`` checks the real-part labeller,
the generator's construction labels (where :mod:`midsurf_lib.synth.gallery_tagged` can
build the case) and the shipped default on every case.

The rules (``Rule`` ids, used in audits and in ``docs/convention.md``):

* ``R1`` a wall: two faces bound the same thin wall from opposite sides;
* ``R2`` every gauge pairs at its own thickness;
* ``R3`` split skins: every piece pairs with the pieces it faces;
* ``R4`` curved walls pair (bends, tubes, rounded corners with an offset inner face);
* ``R5`` lateral faces never pair (sides, bores, slot sides, edge rounds and chamfers about
  ``t`` wide or less, countersink / counterbore flanks, rib tops);
* ``R6`` slats and ligaments belong to the wall they are cut from;
* ``R7`` ribs and boss tubes at least as tall as they are thick are walls; stubs are lateral;
* ``R8`` thick regions (blocks, t not small against the extent) are lateral.

>>> len(gallery_cases()) >= 30
True
>>> sorted({r for c in gallery_cases() for r in c.rules})
['R1', 'R2', 'R3', 'R4', 'R5', 'R6', 'R7', 'R8']
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from midsurf_lib.synth.probes import bend_probes, leg_probes, open_profile

__all__ = ["GalleryCase", "RULES", "SANITY_NAMES", "build_solid", "gallery_case", "gallery_cases", "reference_groups", "write_case_step"]

#: Rule id -> one line (the full text is ``docs/convention.md``).
RULES = {
    "R1": "a wall: opposite faces, material between, a distance t apart, t small against the wall's extent",
    "R2": "every gauge pairs at its own t; one wall per thickness region",
    "R3": "a skin split into several faces: every piece pairs with the pieces it faces",
    "R4": "curved walls pair: bends, tubes, rounded corners whose inner face is an offset",
    "R5": "lateral, never paired: sides, bores, slot sides, edge rounds and chamfers about t wide or less, "
    "countersink and counterbore flanks, rib tops",
    "R6": "slats and ligaments between cut-outs belong to the wall they are cut from",
    "R7": "ribs and boss tubes at least as tall as they are thick are walls; shorter stubs are lateral",
    "R8": "thick regions (blocks, pads thicker than they are wide) are lateral",
}


@dataclass(frozen=True)
class GalleryCase:
    """One case of the convention gallery.

    Attributes
    ----------
    name : str
    rules : tuple of str
        The rules (``R1``-``R8``) the case shows.
    build : callable
        Returns a cadquery ``Workplane`` holding one solid.
    groups : tuple
        ``((points_a, points_b), ...)``: probe points of both sides of every expected
        group, each point an ``(x, y, z)`` tuple inside one face.
    note : str
        What the case shows (one line).
    export : str
        ``"solid"`` (the default) or ``"closed_shell"``: the STEP file holds the solid's
        boundary as one closed shell inside a surface model, as some CAD exporters write.
    """

    name: str
    rules: tuple
    build: Callable
    groups: tuple
    note: str = ""
    export: str = "solid"


def _cq():
    import cadquery as cq

    return cq


def _plate(a=100.0, b=80.0, t=2.0):
    return _cq().Workplane("XY").box(a, b, t)


def _skins(t, xy=(30.0, 25.0), z0=0.0):
    x, y = xy
    return (((x, y, z0 + t / 2),), ((x, y, z0 - t / 2),))


# ----------------------------------------------------------------------------- builders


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
    cq = _cq()
    base = _plate(100, 80, 2)
    rib = cq.Workplane("XY").box(80, 2, 12).translate((0, 0, 7))
    return base.union(rib.translate((0, -20, 0))).union(rib.translate((0, 20, 0)))


def _shell_box():
    cq = _cq()
    outer = cq.Workplane("XY").box(80, 60, 40)
    inner = cq.Workplane("XY").box(76, 56, 40).translate((0, 0, 2))
    return outer.cut(inner)


def _tube():
    return _cq().Workplane("XY").circle(20).circle(18).extrude(100)


def _chamfered():
    return _plate(100, 80, 3).edges(">Z and >X").chamfer(1.0)


def _rounded_top():
    return _plate(100, 80, 3).edges(">Z").fillet(1.0)


def _rounded_all():
    return _plate(100, 80, 2).edges().fillet(0.8)


def _cutout_rounded():
    cq = _cq()
    plate = _plate(100, 80, 3).cut(cq.Workplane("XY").box(30, 20, 10).translate((10, 0, 0)))
    return plate.faces(">Z").edges().fillet(1.0)


def _vents():
    # eight 20 x 2 slots at 3.5 mm pitch in a 3 mm plate: seven slats 1.5 mm wide, half as
    # wide as the plate is thick (their sides would pass the thinness test on their own)
    pts = [(-12.25 + 3.5 * k, 10.0) for k in range(8)]
    return _plate(100, 80, 3).faces(">Z").workplane().pushPoints(pts).rect(2, 20).cutThruAll()


def _ligament():
    # two 10 mm holes 11.5 mm apart: a 1.5 mm ligament between them
    return _plate(100, 80, 3).faces(">Z").workplane().pushPoints([(-5.75, 0), (5.75, 0)]).hole(10)


def _split(wp, segments):
    """Split the faces of ``wp``'s solid along straight edges (``BRepAlgoAPI_Splitter``)."""
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Splitter
    from OCP.TopTools import TopTools_ListOfShape

    from midsurf_lib.synth.primitives import edge_on_plane

    cq = _cq()
    args, tools = TopTools_ListOfShape(), TopTools_ListOfShape()
    args.Append(wp.val().wrapped)
    for p0, p1 in segments:
        tools.Append(edge_on_plane(p0, p1))
    sp = BRepAlgoAPI_Splitter()
    sp.SetArguments(args)
    sp.SetTools(tools)
    sp.SetRunParallel(False)
    sp.Build()
    if not sp.IsDone():
        raise RuntimeError("gallery: face split failed")
    return cq.Workplane("XY").add(cq.Shape.cast(sp.Shape()).Solids()[0])


def _rect(x0, y0, x1, y1, z):
    """The four sides of a rectangle on the plane ``z`` as splitting segments."""
    c = [(x0, y0, z), (x1, y0, z), (x1, y1, z), (x0, y1, z)]
    return [(c[k], c[(k + 1) % 4]) for k in range(4)]


def _split_skin():
    # top split at x = -10 and x = 20, bottom at x = 5 (an m-to-n split)
    segs = [((-10, -41, 1), (-10, 41, 1)), ((20, -41, 1), (20, 41, 1)), ((5, -41, -1), (5, 41, -1))]
    return _split(_plate(100, 80, 2), segs)


def _small_strip():
    # a 1 x 12 mm face split off a 2 mm skin: narrower than the wall is thick (d / w about 2.2)
    return _split(_plate(100, 80, 2), _rect(10, 10, 11, 22, 1))


def _small_faces_thick():
    # a 4 mm wall with a 3 x 4 face split off the top and a 3 x 3 face off the bottom
    return _split(_plate(100, 80, 4), _rect(10, 10, 13, 14, 2) + _rect(11, 11, 14, 14, -2))


def _block():
    return _cq().Workplane("XY").box(40, 30, 20)


def _block_on_plate():
    cq = _cq()
    return _plate(100, 80, 2).union(cq.Workplane("XY").box(20, 20, 15).translate((-25, -20, 8.5)))


def _pad(height, size):
    def build():
        cq = _cq()
        return _plate(100, 80, 2).union(cq.Workplane("XY").box(*size, height).translate((-20, -10, 1 + height / 2)))

    return build


def _stepped():
    cq = _cq()
    thin = cq.Workplane("XY").box(50, 80, 2).translate((-25, 0, 1))
    thick = cq.Workplane("XY").box(50, 80, 4).translate((25, 0, 2))
    return thin.union(thick)


def _rib(width, height, length=60.0, fillet=0.0):
    def build():
        cq = _cq()
        wp = _plate(100, 80, 2).union(cq.Workplane("XY").box(length, width, height).translate((0, 0, 1 + height / 2)))
        if fillet > 0:
            box = cq.selectors.BoxSelector((-length / 2 - 0.5, -width / 2 - 0.5, 0.5), (length / 2 + 0.5, width / 2 + 0.5, 1.5))
            wp = wp.edges("|X").edges(box).fillet(fillet)
        return wp

    return build


def _boss(height, r_out=5.0, r_bore=3.0):
    def build():
        cq = _cq()
        boss = cq.Workplane("XY").circle(r_out).circle(r_bore).extrude(height).translate((20, 15, 1))
        return _plate(100, 80, 2).union(boss)

    return build


def _rounded_box():
    cq = _cq()
    outer = cq.Workplane("XY").box(80, 60, 40).edges("|Z").fillet(6)
    inner = cq.Workplane("XY").box(76, 56, 40).edges("|Z").fillet(4).translate((0, 0, 2))
    return outer.cut(inner)


def _rounded_cup():
    cq = _cq()
    outer = cq.Workplane("XY").circle(20).extrude(30).faces("<Z").edges().fillet(4)
    inner = cq.Workplane("XY").circle(18).extrude(30).faces("<Z").edges().fillet(2).translate((0, 0, 2))
    return outer.cut(inner)


def _two_gauge_l():
    cq = _cq()
    base = cq.Workplane("XY").box(100, 80, 4).translate((0, 0, 2))
    upright = cq.Workplane("XY").box(2, 80, 40).translate((-49, 0, 24))
    return base.union(upright)


_L = [(0.0, 40.0), (0.0, 0.0), (50.0, 0.0)]
_U = [(0.0, 30.0), (0.0, 0.0), (50.0, 0.0), (50.0, 30.0)]
_Z = [(0.0, 30.0), (0.0, 0.0), (40.0, 0.0), (40.0, -30.0)]
_HAT = [(-20.0, 0.0), (0.0, 0.0), (0.0, 25.0), (40.0, 25.0), (40.0, 0.0), (60.0, 0.0)]
_OBTUSE = [(0.0, 0.0), (40.0, 0.0), (40.0 + 30.0 * math.cos(math.radians(60)), 30.0 * math.sin(math.radians(60)))]


def _profile_cases():
    out = []
    for pname, pts in (("L", _L), ("U", _U), ("Z", _Z), ("hat", _HAT)):
        out.append(GalleryCase(f"{pname}_sharp", ("R1",), lambda pts=pts: open_profile(pts, 0.0), leg_probes(pts),
                               "sharp fold, no bend radius"))
        out.append(GalleryCase(f"{pname}_radiused", ("R1", "R4"), lambda pts=pts: open_profile(pts, 3.0),
                               leg_probes(pts) + bend_probes(pts, 3.0),
                               "bends of inner radius 3: each bend is a wall of its own"))
    out.append(GalleryCase("obtuse_bend", ("R1", "R4"), lambda: open_profile(_OBTUSE, 2.0),
                           leg_probes(_OBTUSE) + bend_probes(_OBTUSE, 2.0), "a 120-degree fold with inner radius 2"))
    return out


def _corner_probe(cx, cy, r, angle_deg, z):
    a = math.radians(angle_deg)
    return (cx + r * math.cos(a), cy + r * math.sin(a), z)


def _rounded_box_groups():
    groups = [
        (((0.0, 0.0, -20.0),), ((0.0, 0.0, -18.0),)),
        (((40.0, 0.0, 0.0),), ((38.0, 0.0, 0.0),)),
        (((-40.0, 0.0, 0.0),), ((-38.0, 0.0, 0.0),)),
        (((0.0, 30.0, 0.0),), ((0.0, 28.0, 0.0),)),
        (((0.0, -30.0, 0.0),), ((0.0, -28.0, 0.0),)),
    ]
    for sx, sy, ang in ((1, 1, 45), (-1, 1, 135), (-1, -1, 225), (1, -1, 315)):
        c = (sx * 34.0, sy * 24.0)
        groups.append(((_corner_probe(*c, 6.0, ang, 0.0),), (_corner_probe(*c, 4.0, ang, 0.0),)))
    return tuple(groups)


def _cup_groups():
    # the bottom corner: outer torus (tube radius 4) and inner torus (radius 2), both about
    # the circle of radius 16 at z = 4; probes at 45 degrees down and out
    s45 = math.sin(math.radians(45))
    outer_torus = (16.0 + 4.0 * s45, 0.0, 4.0 - 4.0 * s45)
    inner_torus = (16.0 + 2.0 * s45, 0.0, 4.0 - 2.0 * s45)
    return (
        (((0.0, 0.0, 0.0),), ((0.0, 0.0, 2.0),)),
        (((20.0, 0.0, 20.0),), ((18.0, 0.0, 20.0),)),
        ((outer_torus,), (inner_torus,)),
    )


def gallery_cases() -> list[GalleryCase]:
    """Every case, in a fixed order (the 21 sanity parts first)."""
    s3 = _skins(3, (0.0, 0.0))
    cases = [
        GalleryCase("plain_plate", ("R1",), lambda: _plate(100, 80, 2), (_skins(2),), "box(100, 80, 2), six faces"),
        GalleryCase("plain_plate_t1", ("R1",), lambda: _plate(100, 80, 1), (_skins(1),)),
        GalleryCase("plain_plate_t3", ("R1",), lambda: _plate(100, 80, 3), (_skins(3),)),
        GalleryCase("plain_plate_small", ("R1",), lambda: _plate(10, 8, 0.2), (_skins(0.2, (3.0, 2.5)),), "0.1x scale"),
        GalleryCase("plain_plate_large", ("R1",), lambda: _plate(1000, 800, 20), (_skins(20, (300.0, 250.0)),), "10x scale"),
        GalleryCase("plate_drilled", ("R1", "R5"), _holes_plate("drilled"), (s3,), "bores are lateral"),
        GalleryCase("plate_countersunk", ("R1", "R5"), _holes_plate("countersunk"), (s3,), "cones are lateral"),
        GalleryCase(
            "plate_counterbored",
            ("R2", "R5"),
            _holes_plate("counterbored"),
            ((((0.0, 0.0, 1.5), (-25.5, -20.0, 0.0), (34.5, -20.0, 0.0), (-25.5, 20.0, 0.0)), ((0.0, 0.0, -1.5),)),),
            "each counterbore floor (1.5 of 3 left) opposes the bottom, beside the top",
        ),
        GalleryCase("plate_slots", ("R1", "R5"), _holes_plate("slot"), (s3,), "slot sides are lateral"),
        GalleryCase("plate_chamfered", ("R5",), _chamfered, (s3,), "the chamfer face is lateral"),
        GalleryCase("tube", ("R4",), _tube, ((((20.0, 0.0, 50.0),), ((18.0, 0.0, 50.0),)),), "outer and inner cylinder"),
        GalleryCase(
            "shelled_box",
            ("R1",),
            _shell_box,
            (
                (((0.0, 0.0, -20.0),), ((0.0, 0.0, -18.0),)),
                (((40.0, 0.0, 0.0),), ((38.0, 0.0, 0.0),)),
                (((-40.0, 0.0, 0.0),), ((-38.0, 0.0, 0.0),)),
                (((0.0, 30.0, 0.0),), ((0.0, 28.0, 0.0),)),
                (((0.0, -30.0, 0.0),), ((0.0, -28.0, 0.0),)),
            ),
            "open box 80 x 60 x 40, wall 2, sharp corners; the rim is lateral",
        ),
        GalleryCase(
            "ribbed_panel",
            ("R7", "R5"),
            _ribbed,
            (
                (((0.0, 0.0, -1.0),), ((0.0, 0.0, 1.0), (0.0, -35.0, 1.0), (0.0, 35.0, 1.0))),
                (((0.0, -21.0, 7.0),), ((0.0, -19.0, 7.0),)),
                (((0.0, 19.0, 7.0),), ((0.0, 21.0, 7.0),)),
            ),
            "two ribs 2 x 12 that stop short of the plate's ends; rib tops lateral",
        ),
    ]
    cases += _profile_cases()[:8]  # the eight sanity profiles
    cases += [
        _profile_cases()[8],
        GalleryCase("plate_rounded_top", ("R5",), _rounded_top, (s3,), "top edges rounded r = t/3: the rounds are lateral"),
        GalleryCase("plate_rounded_all", ("R5",), _rounded_all, (_skins(2, (0.0, 0.0)),), "every edge rounded r = 0.4 t"),
        GalleryCase("cutout_rounded", ("R5",), _cutout_rounded, (_skins(3, (-30.0, 25.0)),),
                    "a rectangular cut-out; every top edge rounded r = t/3, never paired with the bottom"),
        GalleryCase("vent_slats", ("R6", "R5"), _vents, (_skins(3, (-30.0, -25.0)),),
                    "eight slots, seven 1.5 mm slats in a 3 mm plate: slot sides never pair across a slat"),
        GalleryCase("hole_ligament", ("R6", "R5"), _ligament, (_skins(3, (30.0, 25.0)),),
                    "two bores with a 1.5 mm ligament between them: the bores never pair"),
        GalleryCase(
            "split_skin",
            ("R3",),
            _split_skin,
            ((((-30.0, 0.0, 1.0), (5.0, 0.0, 1.0), (35.0, 0.0, 1.0)), ((-20.0, 0.0, -1.0), (30.0, 0.0, -1.0))),),
            "top split in three, bottom in two at other places: one group of five faces",
        ),
        GalleryCase(
            "small_strip_face",
            ("R1", "R3"),
            _small_strip,
            ((((10.5, 16.0, 1.0), (-30.0, 0.0, 1.0)), ((0.0, 0.0, -1.0),)),),
            "a 1 x 12 face of the skin pairs with the bottom: the wall's extent is the wall's, not the face's",
        ),
        GalleryCase(
            "small_faces_thick_wall",
            ("R1", "R3"),
            _small_faces_thick,
            ((((11.5, 12.0, 2.0), (-30.0, 0.0, 2.0)), ((12.5, 12.5, -2.0), (-30.0, 0.0, -2.0))),),
            "small faces split off both skins of a 4 mm wall pair like the rest of the skin",
        ),
        GalleryCase("solid_block", ("R8",), _block, (), "a 40 x 30 x 20 block is no wall"),
        GalleryCase("block_on_plate", ("R8", "R1"), _block_on_plate, (_skins(2),), "the block's faces are lateral"),
        GalleryCase(
            "plate_pad",
            ("R2",),
            _pad(2.0, (30.0, 30.0)),
            ((((30.0, 25.0, 1.0), (-20.0, -10.0, 3.0)), ((30.0, 25.0, -1.0),)),),
            "a 2 mm pad on a 2 mm plate: the pad's top pairs with the bottom at 4 mm",
        ),
        GalleryCase(
            "plate_doubler",
            ("R2",),
            _pad(1.0, (60.0, 40.0)),
            ((((40.0, 30.0, 1.0), (-20.0, -10.0, 2.0)), ((40.0, 30.0, -1.0),)),),
            "a 1 mm doubler: a second gauge of 3 mm over its area",
        ),
        GalleryCase(
            "stepped_plate",
            ("R2",),
            _stepped,
            ((((-25.0, 0.0, 2.0), (25.0, 0.0, 4.0)), ((0.0, 20.0, 0.0),)),),
            "2 mm and 4 mm regions over one flat bottom; the riser is lateral",
        ),
        GalleryCase("rib_stub", ("R7", "R8"), _rib(3.0, 1.5), (_skins(2),), "a 3 x 1.5 stub on a 2 mm plate is lateral"),
        GalleryCase(
            "rib_filleted",
            ("R7", "R5"),
            _rib(2.0, 12.0, 80.0, fillet=1.0),
            (_skins(2), (((0.0, -1.0, 8.0),), ((0.0, 1.0, 8.0),))),
            "a 2 x 12 rib with root fillets r = 1: its sides pair, fillets and top are lateral",
        ),
        GalleryCase(
            "boss_tube",
            ("R7", "R4"),
            _boss(12.0),
            ((((30.0, 25.0, 1.0), (20.0, 15.0, 1.0)), ((30.0, 25.0, -1.0),)), (((25.0, 15.0, 7.0),), ((23.0, 15.0, 7.0),))),
            "a boss tube 12 tall, wall 2: bore and outer cylinder pair; the bore's floor is skin",
        ),
        GalleryCase(
            "boss_stub",
            ("R7",),
            _boss(1.5),
            ((((30.0, 25.0, 1.0), (20.0, 15.0, 1.0)), ((30.0, 25.0, -1.0),)),),
            "a ring 1.5 tall, wall 2, is a stub: lateral",
        ),
        GalleryCase("rounded_box", ("R4", "R1"), _rounded_box, _rounded_box_groups(),
                    "vertical corners rounded outside r = 6, inside r = 4: each corner is a curved wall"),
        GalleryCase("rounded_cup", ("R4",), _rounded_cup, _cup_groups(),
                    "a cup whose bottom corner is rounded outside r = 4, inside r = 2 (a torus pair)"),
        GalleryCase(
            "two_gauge_L",
            ("R2", "R1"),
            _two_gauge_l,
            ((((0.0, 0.0, 4.0),), ((0.0, 0.0, 0.0),)), (((-50.0, 0.0, 24.0),), ((-48.0, 0.0, 24.0),))),
            "a 4 mm base and a 2 mm upright: each pairs at its own gauge",
        ),
        GalleryCase(
            "closed_shell_box",
            ("R1",),
            _shell_box,
            (
                (((0.0, 0.0, -20.0),), ((0.0, 0.0, -18.0),)),
                (((40.0, 0.0, 0.0),), ((38.0, 0.0, 0.0),)),
                (((-40.0, 0.0, 0.0),), ((-38.0, 0.0, 0.0),)),
                (((0.0, 30.0, 0.0),), ((0.0, 28.0, 0.0),)),
                (((0.0, -30.0, 0.0),), ((0.0, -28.0, 0.0),)),
            ),
            "the shelled box written as a closed shell in a surface model (the STEP round trip)",
            export="closed_shell",
        ),
    ]
    return cases


#: The 21 canonical sanity parts (:mod:`midsurf_lib.realbench.sanity`), a subset of the gallery.
SANITY_NAMES = (
    "plain_plate", "plain_plate_t1", "plain_plate_t3", "plain_plate_small", "plain_plate_large",
    "plate_drilled", "plate_countersunk", "plate_counterbored", "plate_slots", "plate_chamfered",
    "tube", "shelled_box", "ribbed_panel",
    "L_sharp", "L_radiused", "U_sharp", "U_radiused", "Z_sharp", "Z_radiused", "hat_sharp", "hat_radiused",
)


def gallery_case(name: str) -> GalleryCase:
    """The case called ``name`` (``KeyError`` naming the known cases otherwise)."""
    for c in gallery_cases():
        if c.name == name:
            return c
    raise KeyError(f"no gallery case {name!r}; known: {', '.join(c.name for c in gallery_cases())}")


def build_solid(case: GalleryCase):
    """Build the case and return its one cadquery ``Solid`` (``RuntimeError`` otherwise)."""
    solids = case.build().solids().vals()
    if len(solids) != 1 or not solids[0].isValid():
        raise RuntimeError(f"gallery case {case.name}: {len(solids)} solids (valid: {[s.isValid() for s in solids]}), expected 1 valid")
    return solids[0]


def write_case_step(case: GalleryCase, path) -> None:
    """Build the case and write it as a STEP file: its solid, or (``export="closed_shell"``)
    the solid's boundary as one closed shell in a surface model."""
    from OCP.TopAbs import TopAbs_SHELL
    from OCP.TopExp import TopExp_Explorer

    from midsurf_lib.brep import save_step

    solid = build_solid(case).wrapped
    if case.export == "closed_shell":
        solid = TopExp_Explorer(solid, TopAbs_SHELL).Current()
    save_step(solid, path)


def reference_groups(case: GalleryCase, model) -> tuple:
    """The case's expected groups as canonical ``(A, B)`` face-id tuples, sorted as
    :func:`midsurf_lib.compose.compose` sorts them."""
    from midsurf_lib.synth.probes import probe_faces

    groups = []
    for pa, pb in case.groups:
        a, b = tuple(sorted(set(probe_faces(model, pa)))), tuple(sorted(set(probe_faces(model, pb))))
        groups.append((a, b) if min(a) < min(b) else (b, a))
    return tuple(sorted(groups, key=lambda g: min(g[0] + g[1])))

