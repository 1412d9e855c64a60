"""Tests of the ``synth-4`` generator: real-like moulded shells and bent sheet metal.

Small parts only: a few generated models of each family (valid solids, labels that
survive the STEP round trip, metadata), and hand-checked cases built from explicit
parameters whose expected pairs follow the wall convention (``docs/convention.md``).
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from OCP.BRepAdaptor import BRepAdaptor_Surface
from OCP.BRepCheck import BRepCheck_Analyzer
from OCP.GeomAbs import GeomAbs_Cylinder, GeomAbs_Plane

from midsurf_lib.brep import load_step, save_step
from midsurf_lib.compose import compose
from midsurf_lib.synth import generate as gen
from midsurf_lib.synth.audit import audit_dataset
from midsurf_lib.synth.bent_sheet import BentSheetParams
from midsurf_lib.synth.bent_sheet import build as build_sheet
from midsurf_lib.synth.labels import RayConfig, Wall, _Caster, cast_face_rays, label_part, pair_score
from midsurf_lib.synth.meshrays import MeshRays
from midsurf_lib.synth.moulded import MouldedParams
from midsurf_lib.synth.moulded import build as build_shell
from midsurf_lib.synth.primitives import face_point_normal
from midsurf_lib.synth.wall_extent import apply_extent_rule

SPEC = gen.GENERATORS["synth-4"]
SMALL = gen.config_for("synth-4", n=6, seed=4, small=True, cover=True)


def _label(part):
    res, dropped = gen.label_construction(part, SPEC)
    return res, dropped


def _pairs(res) -> set:
    return {tuple(map(int, r)) for r in res.relations}


def _faces(ts, kind=None, normal=None, where=None) -> list[int]:
    """Ids of faces of a surface type, outward normal and position predicate."""
    out = []
    for i, f in enumerate(ts.faces()):
        ad = BRepAdaptor_Surface(f)
        if kind is not None and ad.GetType() != kind:
            continue
        p, n = face_point_normal(f)
        if normal is not None and n @ np.asarray(normal, float) < 0.999:
            continue
        if where is not None and not where(p, ad):
            continue
        out.append(i)
    return out


def _radius(ad) -> float:
    return ad.Cylinder().Radius()


# ----------------------------------------------------------------------------- generated models


@pytest.fixture(scope="module")
def small_set(tmp_path_factory):
    """Six small cover models (two of each family) written with the generator."""
    root = tmp_path_factory.mktemp("synth4")
    res = gen.generate(root, SMALL, jobs=1, progress=False)
    return root, res


def test_small_models_of_each_family_audit_clean(small_set):
    """Every family builds; ids in range, bipartite groups, ray test after the STEP round trip."""
    root, res = small_set
    metas = [json.loads(p.read_text()) for p in sorted(Path(root).glob("synth_*.json"))]
    assert {m["family"] for m in metas} == set(SPEC.families)
    assert all(m["generator_version"] == "synth-4" and m["generator"] == m["family"] for m in metas)
    assert all(20 <= m["n_faces"] <= SMALL.face_cap for m in metas)
    rep = audit_dataset(root, progress=False)
    assert rep["failed"] == [] and rep["split_ok"]
    assert sum(m.n_relations for m in rep["models"]) > 0


def test_labels_round_trip_through_step(small_set):
    """The written STEP reloads with the same face count; every relation passes OCCT's ray test."""
    root, _ = small_set
    for js in sorted(Path(root).glob("synth_*.json")):
        meta = json.loads(js.read_text())
        model = load_step(js.with_suffix(".step"))
        assert model.n_faces == meta["n_faces"]
        rel = np.loadtxt(js.with_suffix(".txt"), dtype=np.int64, ndmin=2)
        from midsurf_lib.brep import face_map, read_step_shape, select_solid

        solid = select_solid(read_step_shape(js.with_suffix(".step")), str(js), None)
        caster, cfg = _Caster(solid, face_map(solid)), RayConfig()
        for (a, b), (lo, hi), ang in zip(rel, meta["relation_thickness"], meta["relation_max_angle_deg"]):
            wall = Wall(lo, hi, math.radians(ang))
            s = max(pair_score(cast_face_rays(caster, int(a), cfg), int(b), wall, cfg),
                    pair_score(cast_face_rays(caster, int(b), cfg), int(a), wall, cfg))
            assert s >= cfg.min_score, (js.name, a, b, s)


def test_same_seed_same_bytes(tmp_path):
    """A model is a pure function of (seed, index): built twice, the STEP bytes agree."""
    for index in (0, 1):  # a moulded shell and a bent sheet in cover order
        a = gen.build_model(4, index, SMALL)
        b = gen.build_model(4, index, SMALL)
        (tmp_path / "a").mkdir(exist_ok=True)
        (tmp_path / "b").mkdir(exist_ok=True)
        save_step(a.shape, tmp_path / "a" / "m.step")  # the header names the file
        save_step(b.shape, tmp_path / "b" / "m.step")
        assert (tmp_path / "a" / "m.step").read_bytes() == (tmp_path / "b" / "m.step").read_bytes()
        assert np.array_equal(a.relations, b.relations)


def test_mesh_rays_match_occt_rays():
    """The tessellated-and-refined ray test gives OCCT's relations and scores."""
    m = gen.build_model(4, 0, SMALL)  # a moulded shell (B-spline strips or rounds)
    fam = gen.GENERATORS["synth-4"].families[m.meta.generator]
    rng = np.random.default_rng([4, 0, m.attempt])
    part = fam.build(fam.sample(rng, m.meta.extra["kind"], True))
    ref = label_part(part.shape, part.book)
    fast = label_part(part.shape, part.book, cast=MeshRays(part.shape, RayConfig(), min(w.t_lo for w in part.book.walls)))
    assert np.array_equal(ref.relations, fast.relations)
    assert np.allclose(ref.scores, fast.scores)


# ----------------------------------------------------------------------------- hand-checked cases

SHEET = BentSheetParams(thickness=1.5, width=20.0, flanges=(20.0, 20.0), bends=((90.0, 2.0),), partial=(), bend_cutouts=(),
                        holes=(), slots=(), louvers=(), tabs=(), notches=(), corner_round=0.0, doubler=())


def test_bend_inner_and_outer_cylinders_pair():
    """A 90-degree bend: inner (r) and outer (r + t) cylinders are one relation; caps lateral."""
    part = build_sheet(SHEET)
    res, dropped = _label(part)
    cyl = _faces(part.shape, GeomAbs_Cylinder)
    radii = sorted((_radius(BRepAdaptor_Surface(part.shape.face(i))), i) for i in cyl)
    assert [round(r, 6) for r, _ in radii] == [2.0, 3.5]
    assert tuple(sorted(i for _, i in radii)) in _pairs(res)
    assert len(res.relations) == 3 and not dropped  # two flanges and the bend
    caps = _faces(part.shape, GeomAbs_Plane, (0, 0, 1)) + _faces(part.shape, GeomAbs_Plane, (0, 0, -1))
    assert set(caps) <= set(res.lateral)


def test_non_90_degree_bend_and_jog_pair():
    """Bends of 35 and -35 degrees (a jog with a short middle flange) pair like any bend."""
    part = build_sheet(replace(SHEET, flanges=(20.0, 4.0, 20.0), bends=((35.0, 1.5), (-35.0, 1.5))))
    res, _ = _label(part)
    assert len(res.relations) == 5  # three flanges, two bends
    groups = compose(res.relations).groups
    assert len(groups) == 5 and all(len(a) == 1 and len(b) == 1 for a, b in groups)


def test_hem_layers_are_separate_walls():
    """A 180-degree hem: the flange and the folded-back layer pair each on their own."""
    part = build_sheet(replace(SHEET, flanges=(25.0, 10.0), bends=((180.0, 0.6),)))
    res, _ = _label(part)
    assert len(res.relations) == 3  # flange, hem bend, return layer
    up = _faces(part.shape, GeomAbs_Plane, (0, 1, 0))
    down = _faces(part.shape, GeomAbs_Plane, (0, -1, 0))
    # the two faces across the gap (flange's top, return layer's bottom) do not pair
    gap_top = [i for i in up if abs(face_point_normal(part.shape.face(i))[0][1] - 0.75) < 1e-6]
    gap_bottom = [i for i in down if abs(face_point_normal(part.shape.face(i))[0][1] - 1.95) < 1e-6]
    assert len(gap_top) == 1 and len(gap_bottom) == 1
    assert tuple(sorted((gap_top[0], gap_bottom[0]))) not in _pairs(res)
    comp = compose(res.relations)
    layer = {gap_top[0], gap_bottom[0]}
    assert all(len(layer & (set(a) | set(b))) <= 1 for a, b in comp.groups)


def test_louver_faces():
    """A louver: the slat's bend and flat pair, its free end, its open sides and the window are lateral."""
    p = replace(SHEET, flanges=(40.0, 15.0), louvers=((0, 10.0, 5.0, 15.0, True, 30.0, 1.5, 6.0, 0.0),))
    part = build_sheet(p)
    res, dropped = _label(part)
    assert not dropped
    pairs = _pairs(res)
    slat_cyl = _faces(part.shape, GeomAbs_Cylinder, where=lambda q, ad: 9.0 < q[0] < 16.0)  # at the hinge (x = 10)
    radii = {round(_radius(BRepAdaptor_Surface(part.shape.face(i))), 6): i for i in slat_cyl}
    assert {1.5, 3.0} <= set(radii)  # the slat's hinge bend: inner r, outer r + t
    assert tuple(sorted((radii[1.5], radii[3.0]))) in pairs
    # window sides (planes at z = 5 and z = 15 facing into the window) and slat sides are lateral
    sides = _faces(part.shape, GeomAbs_Plane, (0, 0, 1), lambda q, ad: abs(q[2] - 5.0) < 1e-6) + \
        _faces(part.shape, GeomAbs_Plane, (0, 0, -1), lambda q, ad: abs(q[2] - 15.0) < 1e-6)
    assert sides and set(sides) <= set(res.lateral)
    # 3 sheet walls (2 flanges, bend) + 2 slat walls (hinge bend, straight slat)
    assert len(res.relations) == 5
    slat_end = [i for i in _faces(part.shape, GeomAbs_Plane) if 6.5 < face_point_normal(part.shape.face(i))[0][2] < 13.5
                and face_point_normal(part.shape.face(i))[0][1] > 2.0 and i not in {int(f) for f in res.relations.ravel()}]
    assert slat_end and set(slat_end) <= set(res.lateral)


def _shell(**kw) -> MouldedParams:
    base = MouldedParams(style="printed", length=60.0, width=40.0, height=20.0, thickness=2.0, draft_deg=0.0, corner="edge",
                         corner_radius=0.0, n_strips=1, bottom_radius=0.0, edge_round=0.8, inner_fillet=0.0, concave_radius=1.0,
                         rim_round=0.6, step=(), ribs=(), bosses=(), clips=(), vents=(), floor_vents=(), splits=())
    return replace(base, **kw)


def test_edge_rounds_are_lateral():
    """Outer rounds below the wall thickness (no offset partner) and rim rounds are lateral; the walls pair."""
    part = build_shell(_shell())
    res, _ = _label(part)
    planes = set(_faces(part.shape, GeomAbs_Plane))
    rounds = [i for i in range(part.shape.n_faces) if i not in planes]  # every curved face is a round here
    assert len(rounds) >= 4 + 4 + 8  # vertical and floor edge rounds, rim rounds inside and out (+ corner blends)
    assert set(rounds) <= set(res.lateral)
    assert len(res.relations) == 5  # floor and four side walls
    assert compose(res.relations).is_valid


def test_rounded_corner_strips_pair_with_their_offsets():
    """B-spline strips of a rounded corner (radius >= 2 t) each pair with their inner offset."""
    part = build_shell(_shell(corner="strips", corner_radius=6.0, n_strips=2, bottom_radius=5.0, rim_round=0.0))
    res, _ = _label(part)
    from OCP.GeomAbs import GeomAbs_BSplineSurface

    strips = _faces(part.shape, GeomAbs_BSplineSurface)
    paired = {f for r in res.relations for f in map(int, r)}
    corner_strips = [i for i in strips if face_point_normal(part.shape.face(i))[0][2] > 5.5]
    assert len(corner_strips) == 4 * 2  # outer strips above the floor rounds, 2 per corner
    assert set(corner_strips) <= paired
    assert compose(res.relations).is_valid


RIB = ("x", 0.0, -15.0, 15.0, 1.2, 1.2, 8.0, 0.5, 0.4)  # axis, centre, a0, a1, t_root, t_top, height, root, top


def test_rib_with_fillets_pairs_sides_not_top():
    """A rib with root fillets and rounded top: its two sides pair, the top and fillets are lateral."""
    part = build_shell(_shell(ribs=(RIB,)))
    res, dropped = _label(part)
    assert not dropped
    t = 2.0
    sides = _faces(part.shape, GeomAbs_Plane, (0, 1, 0), lambda q, ad: abs(q[1] - 0.6) < 1e-6) + \
        _faces(part.shape, GeomAbs_Plane, (0, -1, 0), lambda q, ad: abs(q[1] + 0.6) < 1e-6)
    assert len(sides) == 2 and tuple(sorted(sides)) in _pairs(res)
    top = _faces(part.shape, GeomAbs_Plane, (0, 0, 1), lambda q, ad: abs(q[2] - (t + 8.0)) < 1e-6)
    assert len(top) == 1 and top[0] in res.lateral
    small = [i for i in _faces(part.shape, GeomAbs_Cylinder) if _radius(BRepAdaptor_Surface(part.shape.face(i))) < 0.55]
    assert len(small) >= 4 and set(small) <= set(res.lateral)  # two root fillets, two top rounds


def test_stub_rib_is_lateral_by_the_thinness_rule():
    """A rib lower than it is thick is built with wall tags; rule R1 drops it and its faces are lateral."""
    stub = ("x", 0.0, -15.0, 15.0, 1.6, 1.6, 0.8, 0.0, 0.0)
    part = build_shell(_shell(ribs=(stub,)))
    raw = label_part(part.shape, part.book)
    res, dropped = apply_extent_rule(part.shape, part.book, raw)
    sides = _faces(part.shape, GeomAbs_Plane, (0, 1, 0), lambda q, ad: abs(q[1] - 0.8) < 1e-6) + \
        _faces(part.shape, GeomAbs_Plane, (0, -1, 0), lambda q, ad: abs(q[1] + 0.8) < 1e-6)
    assert tuple(sorted(sides)) in _pairs(raw)  # the ray test alone pairs the stub's sides
    assert tuple(sorted(sides)) not in _pairs(res) and set(sides) <= set(res.lateral)
    assert len(dropped) == 1 and dropped[0]["extent"] < dropped[0]["thickness"]
    assert len(res.relations) == len(raw.relations) - 1  # the shell's walls stay


def test_boss_tube_pairs_and_blind_bore_floor_is_floor_skin():
    """A standoff (tall tube): bore and outer cylinder pair; the blind bore's bottom pairs with the outer floor (R7)."""
    boss = (10.0, 5.0, 1.5, 2.0, 8.0, 0.0, 0.0, False)  # x, y, r_bore, wall, height, root, top, through
    part = build_shell(_shell(bosses=(boss,)))
    res, dropped = _label(part)
    assert not dropped
    pairs = _pairs(res)
    cyl = {round(_radius(BRepAdaptor_Surface(part.shape.face(i))), 6): i for i in _faces(part.shape, GeomAbs_Cylinder)
           if _radius(BRepAdaptor_Surface(part.shape.face(i))) > 1.0}
    assert tuple(sorted((cyl[1.5], cyl[3.5]))) in pairs
    bottom = _faces(part.shape, GeomAbs_Plane, (0, 0, 1), lambda q, ad: abs(q[2] - 2.0) < 1e-6 and math.hypot(q[0] - 10, q[1] - 5) < 1.5)
    floor_out = _faces(part.shape, GeomAbs_Plane, (0, 0, -1), lambda q, ad: abs(q[2]) < 1e-6)
    assert len(bottom) == 1 and len(floor_out) == 1
    assert tuple(sorted((bottom[0], floor_out[0]))) in pairs


def test_generated_shells_are_valid_solids():
    """Parameters drawn for every kind build valid single solids (or are rejected, never half-built)."""
    built = 0
    for index in range(3):
        m = gen.try_build(4, index * 3, 0, SMALL)
        if m is None:
            continue
        assert BRepCheck_Analyzer(m.shape).IsValid()
        built += 1
    assert built >= 1
