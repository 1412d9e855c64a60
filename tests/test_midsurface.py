"""Mid-surfaces: position (alpha), trimming, thickness, curvature, junctions, gaps, exports.

Test parts are cadquery solids; their opposing face groups are derived by construction
(planar faces with opposite normals facing each other across the wall, plus named
cylinder pairs), so the tests do not depend on a scorer or on the synthetic generator.
"""

from __future__ import annotations

import math

import meshio
import numpy as np
import pytest

from midsurf_lib.brep import model_from_shape
from midsurf_lib.compose import Composition, compose
from midsurf_lib.errors import MidSurfError
from midsurf_lib.midsurface import MidSurfaceConfig, build_midsurface, thickness_classes

T = 2.0  # wall thickness of the parts below [mm]


# ------------------------------------------------------------------------- helpers


def planar_groups(model, t_max: float) -> Composition:
    """Support relations of planar walls by construction: opposite normals, facing each
    other across at most ``t_max``, overlapping footprints; composed into groups."""
    pairs = []
    normals = model.sample_normals.mean(axis=1)
    for i in range(model.n_faces):
        for j in range(i + 1, model.n_faces):
            ni, nj = normals[i], normals[j]
            if model.surface_type[i] or model.surface_type[j] or ni @ nj > -0.99:
                continue
            gap = (model.centroid[j] - model.centroid[i]) @ ni  # j lies behind i
            if not (-t_max - 1e-6 <= gap < 0):
                continue
            lo = np.maximum(model.bbox[i, 0], model.bbox[j, 0])
            hi = np.minimum(model.bbox[i, 1], model.bbox[j, 1])
            ext = hi - lo
            ext[np.abs(ni) > 0.9] = 1.0
            if (ext > 1e-6).all():
                pairs.append((i, j))
    return compose(pairs)


def cylinder_faces(model):
    return [i for i in range(model.n_faces) if model.surface_type[i] == 1]


def shared_nodes(shell, g1, g2):
    """Nodes used by triangles of both groups."""
    a = np.unique(shell.triangles[shell.group_id == g1])
    b = np.unique(shell.triangles[shell.group_id == g2])
    return shell.nodes[np.intersect1d(a, b)]


def solid(wp):
    return wp.solids().val()


# ------------------------------------------------------------------------ fixtures


@pytest.fixture(scope="module")
def plate(cq):
    m = model_from_shape(solid(cq.Workplane().box(100, 60, T)), name="plate")
    top = int(np.argmax(m.centroid[:, 2]))
    bottom = int(np.argmin(m.centroid[:, 2]))
    return m, ((top,), (bottom,))


@pytest.fixture(scope="module")
def l_bracket(cq):
    # flanges 50 x 30 (horizontal) and 40 x 30 (vertical), both 2 mm, meeting at x=z=0
    prof = [(0, 0), (50, 0), (50, T), (T, T), (T, 40), (0, 40)]
    m = model_from_shape(solid(cq.Workplane("XZ").polyline(prof).close().extrude(30)), name="l_bracket")
    return m, planar_groups(m, T + 0.1)


@pytest.fixture(scope="module")
def l_shells(l_bracket):
    m, comp = l_bracket
    return build_midsurface(m, comp), build_midsurface(m, comp, join=False)


@pytest.fixture(scope="module")
def open_box(cq):
    m = model_from_shape(solid(cq.Workplane().box(80, 60, 40).faces(">Z").shell(-T)), name="open_box")
    comp = planar_groups(m, T + 0.1)
    return m, comp, build_midsurface(m, comp)


@pytest.fixture(scope="module")
def stepped(cq):
    thin = cq.Workplane().box(50, 60, 2).translate((25, 0, 1))
    thick = cq.Workplane().box(50, 60, 4).translate((75, 0, 2))
    m = model_from_shape(solid(thin.union(thick)), name="stepped_plate")
    comp = planar_groups(m, 4.1)
    return m, comp, build_midsurface(m, comp)


# --------------------------------------------------------------------------- tests


def test_plate_is_one_planar_patch_at_mid_thickness(plate):
    m, group = plate
    s = build_midsurface(m, [group])
    assert s.n_components == 1 and s.gaps == () and s.joined
    assert np.allclose(s.nodes[:, 2], 0.0, atol=1e-9)
    assert s.area() == pytest.approx(100 * 60, rel=1e-9)
    assert np.allclose(s.thickness, T, atol=1e-9)
    assert s.volume() == pytest.approx(m.volume, rel=1e-9)
    # element size follows the thickness; triangles are well shaped
    assert s.element_size == pytest.approx(T)
    e = s.nodes[s.triangles]
    lengths = np.linalg.norm(e - np.roll(e, 1, axis=1), axis=2)
    assert lengths.max() < 1.6 * T
    assert np.all(s.group_id == 0)
    # the normal of every triangle points towards side A (the top)
    nz = np.cross(e[:, 1] - e[:, 0], e[:, 2] - e[:, 0])[:, 2]
    assert np.all(nz > 0)


@pytest.mark.parametrize("alpha, z", [(0.0, 1.0), (0.25, 0.5), (1.0, -1.0)])
def test_alpha_moves_the_surface_between_the_sides(plate, alpha, z):
    m, group = plate  # side A is the top face (z = +1), side B the bottom (z = -1)
    s = build_midsurface(m, [group], alpha=alpha, config=MidSurfaceConfig(element_size=10.0))
    assert np.allclose(s.nodes[:, 2], z, atol=1e-9)
    assert np.allclose(s.thickness, T)
    swapped = build_midsurface(m, [group[::-1]], alpha=1.0 - alpha, config=MidSurfaceConfig(element_size=10.0))
    assert np.allclose(swapped.nodes[:, 2], z, atol=1e-9)


def test_l_bracket_is_joined_on_the_mid_plane_intersection(l_bracket, l_shells):
    m, comp = l_bracket
    joined, _ = l_shells
    assert len(comp.groups) == 2
    assert joined.n_components == 1
    assert joined.gaps == ()
    assert all(j.size <= 0.05 * T for j in joined.junctions) and len(joined.junctions) == 1
    line = shared_nodes(joined, 0, 1)
    assert len(line) >= 30 / joined.element_size  # a conforming seam along the whole 30 mm
    assert np.allclose(line[:, [0, 2]], T / 2, atol=1e-9)  # on x = z = t/2
    assert np.ptp(line[:, 1]) == pytest.approx(30.0)
    # extended to the intersection line: mid-surface areas 30 x (50 - 1) + 30 x (40 - 1)
    assert joined.area() == pytest.approx(30 * (49 + 39), rel=1e-9)
    if _has_fea():
        from midsurf_lib.fea.shell import ShellMesh

        assert ShellMesh.from_midsurface(joined).n_triangles == joined.n_triangles


def test_l_bracket_without_joining_reports_the_gap(l_shells):
    _, open_ = l_shells
    assert not open_.joined
    assert open_.n_components == 2
    assert len(open_.gaps) == 1
    a, b, size = open_.gaps[0]
    assert {a, b} == {0, 1}
    # each flange stops t/2 short of the other mid-plane: the two edges are t/sqrt(2) apart
    assert size == pytest.approx(T / math.sqrt(2), rel=1e-6)
    assert open_.max_gap == pytest.approx(size)
    assert "GAP" in open_.summary()


def test_open_box_is_one_structure(open_box):
    m, comp, s = open_box
    assert len(comp.groups) == 5 and comp.is_valid
    assert s.n_components == 1
    assert s.gaps == ()
    assert len(s.junctions) == 8  # 4 bottom edges + 4 vertical corners
    assert all(j.size == 0.0 for j in s.junctions)
    # bottom 78 x 58 plus walls 2 x (78 + 58) x 39 on the mid-planes
    assert s.area() == pytest.approx(78 * 58 + 2 * (78 + 58) * 39, rel=1e-9)
    # the three mid-planes of a corner meet in one node
    corner = np.array([39.0, 29.0, -19.0])
    assert np.min(np.linalg.norm(s.nodes - corner, axis=1)) < 1e-9


def test_tube_follows_the_curvature(cq):
    m = model_from_shape(solid(cq.Workplane().circle(20).circle(18).extrude(30)), name="tube")
    cyl = cylinder_faces(m)
    outer, inner = sorted(cyl, key=lambda i: -m.area[i])
    s = build_midsurface(m, [((outer,), (inner,))])
    r = np.hypot(s.nodes[:, 0], s.nodes[:, 1])
    assert np.allclose(r, 19.0, atol=1e-6)
    assert np.allclose(s.thickness, 2.0, atol=1e-6)
    assert s.n_components == 1
    assert s.area() == pytest.approx(2 * math.pi * 19 * 30, rel=0.01)


def test_bent_sheet_bend_follows_the_arc_and_joins_the_flanges(cq):
    # L-bracket with a bend: inner radius 3, outer radius 5 around the axis (5, y, 5)
    wp = cq.Workplane("XZ").polyline([(0, 0), (50, 0), (50, T), (T, T), (T, 40), (0, 40)]).close().extrude(30)
    wp = wp.edges("|Y").edges(cq.selectors.NearestToPointSelector((T, -15, T))).fillet(3.0)
    wp = wp.edges("|Y").edges(cq.selectors.NearestToPointSelector((0, -15, 0))).fillet(5.0)
    m = model_from_shape(solid(wp), name="bent_sheet")
    comp = planar_groups(m, T + 0.1)
    cyl = cylinder_faces(m)
    outer, inner = sorted(cyl, key=lambda i: -m.area[i])
    groups = list(comp.groups) + [((outer,), (inner,))]
    s = build_midsurface(m, groups)
    assert s.n_components == 1 and s.gaps == ()
    bend = np.unique(s.triangles[s.group_id == len(groups) - 1])
    r = np.hypot(s.nodes[bend, 0] - 5.0, s.nodes[bend, 2] - 5.0)
    assert np.allclose(r, 4.0, atol=1e-6)
    assert np.allclose(s.thickness, T, atol=1e-6)
    # unjoined, the tangent junctions touch but share no node: still reported as open
    opened = build_midsurface(m, groups, join=False)
    assert opened.n_components == 3 and len(opened.gaps) == 2
    assert all(g.size < 1e-6 and not g.connected for g in opened.gaps)


def test_t_junction_is_conforming(cq):
    plate_ = cq.Workplane().box(100, 60, T).translate((0, 0, T / 2))
    rib = cq.Workplane().box(T, 60, 30).translate((0, 0, T + 15))
    m = model_from_shape(solid(plate_.union(rib)), name="t_rib")
    comp = planar_groups(m, T + 0.1)
    s = build_midsurface(m, comp)
    assert s.n_components == 1 and s.gaps == ()
    rib_group = [k for k, (a, b) in enumerate(comp.groups) if abs(m.sample_normals[a[0]].mean(0)[0]) > 0.9][0]
    plate_group = 1 - rib_group
    line = shared_nodes(s, rib_group, plate_group)
    assert np.allclose(line[:, 0], 0.0, atol=1e-9) and np.allclose(line[:, 2], T / 2, atol=1e-9)
    # the seam is shared by both plate halves and the rib: every seam edge has 3 triangles
    e = np.sort(np.concatenate([s.triangles[:, [0, 1]], s.triangles[:, [1, 2]], s.triangles[:, [2, 0]]]), axis=1)
    _, count = np.unique(e, axis=0, return_counts=True)
    assert np.sum(count == 3) >= 30 / s.element_size
    opened = build_midsurface(m, comp, join=False)
    assert opened.n_components == 3 and len(opened.gaps) == 3


def test_stepped_plate_carries_both_thicknesses(stepped):
    m, comp, s = stepped
    assert len(comp.groups) == 1  # one bottom face opposite both top faces
    assert s.n_components == 1
    t = s.thickness
    assert np.all((np.abs(t - 2.0) < 1e-9) | (np.abs(t - 4.0) < 1e-9))
    assert 0.3 < np.mean(np.abs(t - 2.0) < 1e-9) < 0.7
    # the mid-surface sits at half the local thickness
    x = s.nodes[:, 0]
    assert np.allclose(s.nodes[x < 48, 2], 1.0) and np.allclose(s.nodes[x > 52, 2], 2.0)
    assert s.volume() == pytest.approx(m.volume, rel=0.02)
    cls, values = thickness_classes(t, 0.01)
    assert values.tolist() == [2.0, 4.0]


def test_exports_read_back(stepped, tmp_path):
    _, _, s = stepped
    vtu = s.to_vtu(tmp_path / "shell.vtu")
    back = meshio.read(vtu)
    assert len(back.cells_dict["triangle"]) == s.n_triangles
    assert np.allclose(back.cell_data_dict["thickness"]["triangle"], s.thickness)
    assert np.array_equal(back.cell_data_dict["group_id"]["triangle"], s.group_id)

    inp = s.to_inp(tmp_path / "shell.inp")
    back = meshio.read(inp)
    assert sum(len(c.data) for c in back.cells) == s.n_triangles
    assert back.points.shape == (s.n_nodes, 3)
    text = inp.read_text()
    sections = [line for line in text.splitlines() if line.startswith("*SHELL SECTION")]
    assert len(sections) == 2
    sizes = {name: sum(len(x) for x in back.cell_sets[name]) for name in ("T1", "T2")}
    assert sizes["T1"] == np.sum(np.isclose(s.thickness, 2.0))
    assert sizes["T2"] == np.sum(np.isclose(s.thickness, 4.0))

    bdf = s.to_bdf(tmp_path / "shell.bdf")
    back = meshio.read(bdf)
    assert len(back.cells_dict["triangle"]) == s.n_triangles
    assert np.allclose(back.points, s.nodes, atol=1e-8)
    pid = back.cell_data_dict["nastran:ref"]["triangle"]
    pshell = {
        int(line[8:16]): float(line[24:32])
        for line in bdf.read_text().splitlines()
        if line.startswith("PSHELL")
    }
    assert pshell == {1: 2.0, 2: 4.0}
    assert np.allclose([pshell[p] for p in pid], s.thickness)
    assert not list(tmp_path.glob("*.tmp")) and len(list(tmp_path.iterdir())) == 3


def _has_fea() -> bool:
    try:
        import midsurf_lib.fea.shell  # noqa: F401
    except Exception:
        return False
    return True


def test_to_shell_mesh(open_box):
    if not _has_fea():
        pytest.skip("midsurf_lib.fea.shell not importable")
    from midsurf_lib.fea.shell import ShellMesh

    _, _, s = open_box
    mesh = ShellMesh.from_midsurface(s)
    assert mesh.n_triangles == s.n_triangles
    assert mesh.volume_mm3() == pytest.approx(s.volume())


def test_composition_input_skips_non_bipartite(l_bracket):
    m, comp = l_bracket
    a, b = comp.groups[0]
    bad = Composition(groups=comp.groups[:1], non_bipartite=((3, 4, 5),))
    s = build_midsurface(m, bad)
    assert s.skipped == ((3, 4, 5),) and len(s.groups) == 1
    assert s.groups == ((a, b),)


@pytest.mark.parametrize(
    "groups, kwargs, message",
    [
        ([((0,), (99,))], {}, "out of range"),
        ([((0,), ())], {}, "empty side"),
        ([((float("nan"),), (1,))], {}, "not an integer"),
        ([], {}, "no face groups"),
        ([((0,), (2,)), ((2,), (3,))], {}, "appears in group"),
        ([((0,), (2,))], {"alpha": float("nan")}, "alpha"),
        ([((0,), (2,))], {"alpha": 1.5}, "alpha"),
        ("nonsense", {}, "group 0"),
    ],
)
def test_bad_input_raises(l_bracket, groups, kwargs, message):
    m, _ = l_bracket
    with pytest.raises(MidSurfError, match=message):
        build_midsurface(m, groups, **kwargs)


def test_bad_config_and_non_opposing_sides(l_bracket):
    m, _ = l_bracket
    with pytest.raises(MidSurfError, match="element_size"):
        MidSurfaceConfig(element_size=float("nan"))
    with pytest.raises(MidSurfError, match="weld_tol"):
        MidSurfaceConfig(weld_tol=-1.0)
    z = m.centroid[:, 2]
    ends = (int(np.argmax(m.centroid[:, 0])),), (int(np.argmax(z)),)  # x=50 end and z=40 end
    with pytest.raises(MidSurfError, match="oppose"):
        build_midsurface(m, [ends])
    # next to a good group, a non-opposing one is skipped and reported, not fatal
    z_faces = (int(np.argmin(m.centroid[:, 2])),), (int(np.argmin(np.where(m.sample_normals.mean(1)[:, 2] > 0.9, m.centroid[:, 2], 1e9))),)
    s = build_midsurface(m, [z_faces, ends])
    assert s.failed_groups == ((1, "the sides do not oppose anywhere"),)
    assert s.n_triangles > 0 and np.all(s.group_id == 0) and "NO SURFACE" in s.summary()


def test_offset_walls_are_bridged(cq):
    # a joggle: two 2 mm plates whose mid-planes are 1 mm apart, overlapping at x = 50
    left = cq.Workplane().box(50, 40, T).translate((25, 0, T / 2))
    right = cq.Workplane().box(50, 40, T).translate((75, 0, T / 2 + 1.0))
    m = model_from_shape(solid(left.union(right)), name="joggle")
    comp = planar_groups(m, T + 0.1)
    assert len(comp.groups) == 2
    opened = build_midsurface(m, comp, join=False)
    assert opened.n_components == 2
    assert [round(g.size, 9) for g in opened.gaps] == [1.0]
    s = build_midsurface(m, comp)
    assert s.n_components == 1 and s.gaps == ()
    strip = s.nodes[np.unique(s.triangles[np.abs(s.nodes[s.triangles][:, :, 0] - 50).max(axis=1) < 1e-9])]
    assert np.ptp(strip[:, 2]) == pytest.approx(1.0)  # a vertical strip joins z = 1 and z = 2


def test_patch_is_trimmed_to_where_the_sides_oppose(cq):
    # a sheared plate: bottom x in [0, 50], top x in [2, 52]; they oppose on [2, 50]
    wp = cq.Workplane("XZ").polyline([(0, 0), (50, 0), (52, T), (2, T)]).close().extrude(30)
    m = model_from_shape(solid(wp), name="sheared_plate")
    bottom, top = int(np.argmin(m.centroid[:, 2])), int(np.argmax(m.centroid[:, 2]))
    s = build_midsurface(m, [((top,), (bottom,))])
    assert s.group_info[0].coverage < 0.99 and s.group_info[0].coverage_other < 0.99  # both sides partial
    assert s.nodes[:, 0].min() == pytest.approx(2.0, abs=0.01)
    assert s.nodes[:, 0].max() == pytest.approx(50.0, abs=0.01)
    assert s.area() == pytest.approx(48 * 30, rel=1e-3)  # straight trim lines, no staircase
    assert np.allclose(s.nodes[:, 2], 1.0) and np.allclose(s.thickness, T)


def test_l_bracket_shell_modes_match_the_hand_built_mid_surface():
    """Integration with ``midsurf_lib.fea``: the built shell of the FEA fixture's
    L-bracket vibrates like the fixture's hand-built mid-surface (same spans), and the
    shell left open is caught by the rigid-body check (more than six zero modes)."""
    if not _has_fea():
        pytest.skip("midsurf_lib.fea.shell not importable")
    from midsurf_lib.fea import fixtures
    from midsurf_lib.fea.shell import ShellMesh, shell_modes

    m = model_from_shape(fixtures.l_bracket_solid(100, 60, 60, T), name="fea_l_bracket")
    comp = planar_groups(m, T + 0.1)
    cfg = MidSurfaceConfig(element_size=5.0)
    built = shell_modes(ShellMesh.from_midsurface(build_midsurface(m, comp, config=cfg)))
    ref = shell_modes(fixtures.l_bracket_shell(100, 60, 60, T, 5.0))
    rel = np.asarray(built.frequencies)[:5] / np.asarray(ref.frequencies)[:5] - 1
    assert np.all(np.abs(rel) < 0.01)  # two different triangulations of the same surface
    with pytest.raises(MidSurfError, match="rigid-body"):
        shell_modes(ShellMesh.from_midsurface(build_midsurface(m, comp, join=False, config=cfg)))


def test_export_decks(plate, tmp_path):
    m, group = plate
    s = build_midsurface(m, [group], config=MidSurfaceConfig(element_size=10.0))
    inp = s.to_inp(tmp_path / "a.inp", n_modes=11).read_text()
    assert "*FREQUENCY" in inp and "\n11,\n" in inp and inp.count("*SHELL SECTION") == 1
    bdf = s.to_bdf(tmp_path / "a.bdf", n_modes=11).read_text().splitlines()
    assert bdf[1:4] == ["SOL 103", "CEND", "METHOD = 1"]
    assert any(line.startswith("EIGRL   1") and line[32:40].strip() == "11" for line in bdf)
    bulk = s.to_bdf(tmp_path / "b.bdf", n_modes=None)
    assert "SOL 103" not in bulk.read_text()
    for path in (tmp_path / "a.bdf", bulk, tmp_path / "a.inp"):
        assert sum(len(c.data) for c in meshio.read(path).cells) == s.n_triangles


def test_dome_follows_the_curvature(cq):
    shell_ = cq.Workplane().sphere(20).cut(cq.Workplane().sphere(18))
    dome = shell_.cut(cq.Workplane().box(50, 50, 50).translate((0, 0, -25)))
    m = model_from_shape(solid(dome), name="dome")
    spheres = [i for i in range(m.n_faces) if m.surface_type[i] == 3]
    outer, inner = sorted(spheres, key=lambda i: -m.area[i])
    s = build_midsurface(m, [((inner,), (outer,))])
    assert np.allclose(np.linalg.norm(s.nodes, axis=1), 19.0, atol=1e-6)
    assert np.allclose(s.thickness, 2.0, atol=1e-6)
    assert s.area() == pytest.approx(2 * math.pi * 19**2, rel=0.005)


@pytest.mark.parametrize("alpha", [0.5, 0.25])
def test_l_bracket_with_two_thicknesses_meets_on_the_offset_surfaces(cq, alpha):
    # horizontal flange 2 mm (z in [0, 2]), vertical flange 4 mm (x in [0, 4])
    prof = [(0, 0), (50, 0), (50, 2), (4, 2), (4, 40), (0, 40)]
    m = model_from_shape(solid(cq.Workplane("XZ").polyline(prof).close().extrude(30)), name="l_2_4")
    comp = planar_groups(m, 4.1)
    s = build_midsurface(m, comp, alpha=alpha)
    assert s.n_components == 1 and s.gaps == ()
    horizontal = [k for k, (a, b) in enumerate(comp.groups) if abs(m.sample_normals[a[0]].mean(0)[2]) > 0.9][0]
    (a_h, _), (a_v, _) = comp.groups[horizontal], comp.groups[1 - horizontal]
    # each offset surface lies alpha * t from its side A
    z = m.centroid[a_h[0], 2] + (alpha * 2.0 if m.centroid[a_h[0], 2] < 1 else -alpha * 2.0)
    x = m.centroid[a_v[0], 0] + (alpha * 4.0 if m.centroid[a_v[0], 0] < 2 else -alpha * 4.0)
    line = shared_nodes(s, 0, 1)
    assert len(line) > 5 and np.allclose(line[:, 0], x) and np.allclose(line[:, 2], z)
    assert sorted(np.unique(s.thickness).round(9).tolist()) == [2.0, 4.0]


def test_unpaired_fillet_junction_is_extended_to_the_mid_plane_intersection(cq):
    # L-bracket with inner fillet r = t and outer r = 2t left out of the groups (lateral)
    wp = cq.Workplane("XZ").polyline([(0, 0), (50, 0), (50, T), (T, T), (T, 40), (0, 40)]).close().extrude(30)
    wp = wp.edges("|Y").edges(cq.selectors.NearestToPointSelector((T, -15, T))).fillet(T)
    wp = wp.edges("|Y").edges(cq.selectors.NearestToPointSelector((0, -15, 0))).fillet(2 * T)
    m = model_from_shape(solid(wp), name="filleted_l")
    comp = planar_groups(m, T + 0.1)
    s = build_midsurface(m, comp)
    assert s.n_components == 1 and s.gaps == ()
    assert np.allclose(shared_nodes(s, 0, 1)[:, [0, 2]], T / 2)
    assert s.area() == pytest.approx(30 * (49 + 39), rel=1e-9)
    short = build_midsurface(m, comp, config=MidSurfaceConfig(join_reach=1.0))
    # each flange stops r + t/2 = 3 mm short of the other mid-plane: edges 3 sqrt(2) apart
    assert short.n_components == 2 and short.gaps[0].size == pytest.approx(3 * math.sqrt(2), abs=0.05)


def test_views_and_report(open_box):
    _, _, s = open_box
    poly = s.to_pyvista()
    assert poly.n_cells == s.n_triangles and "thickness" in poly.cell_data
    assert s.to_meshio().cells[0].data.shape == (s.n_triangles, 3)
    assert set(s.timings) >= {"gmsh_mesh", "join", "total"} and s.timings["total"] > 0
    assert "5 groups" in s.summary() and s.failed_groups == () and s.unmeshed_faces == ()
    assert not s.nodes.flags.writeable and not s.thickness.flags.writeable


def test_tube_on_a_plate_joins_along_a_circle(cq):
    # a curved T-junction: tube r 18/20 standing on a 2 mm plate
    part = cq.Workplane().box(80, 80, T).translate((0, 0, T / 2))
    part = part.union(cq.Workplane().circle(20).circle(18).extrude(30).translate((0, 0, T)))
    m = model_from_shape(solid(part), name="tube_on_plate")
    comp = planar_groups(m, T + 0.1)
    outer, inner = sorted(cylinder_faces(m), key=lambda i: -m.area[i])
    groups = [*comp.groups, ((outer,), (inner,))]
    s = build_midsurface(m, groups)
    assert s.n_components == 1 and s.gaps == ()
    seam = shared_nodes(s, 0, len(groups) - 1)
    assert len(seam) > 2 * math.pi * 19 / s.element_size * 0.8
    assert np.allclose(seam[:, 2], T / 2)
    # on the tube's mid-surface within a tenth of the wall (planar extension onto a
    # curved neighbour is linearised at the neighbour's boundary nodes)
    assert np.allclose(np.hypot(seam[:, 0], seam[:, 1]), 19.0, atol=0.1 * T)
    assert s.area() == pytest.approx(80 * 80 + 2 * math.pi * 19 * (30 + T / 2), rel=0.002)


def test_complete_groups_adds_a_recess_floor_and_nothing_else(cq):
    """A 0.8 mm deep pocket in a 2 mm plate (floor 1.2 mm above the bottom) and a boss:
    grouping only the top and bottom skins leaves a hole in the shell; completion adds
    the pocket floor (parallel, 0.6 t) and no pocket wall, boss side or boss top."""
    from midsurf_lib.midsurface import complete_groups

    wp = cq.Workplane().box(100, 60, T).faces(">Z").workplane().center(-20, 0).rect(30, 20).cutBlind(-0.8)
    wp = wp.union(cq.Workplane().center(25, 0).circle(5).extrude(5))
    m = model_from_shape(solid(wp), name="pocket_plate")
    z = m.centroid[:, 2]
    flat = [i for i in range(m.n_faces) if m.surface_type[i] == 0]
    top = max((i for i in flat if abs(z[i] - 1.0) < 1e-6), key=lambda i: m.area[i])
    bottom = int(np.argmin(z))
    floor = [i for i in flat if abs(z[i] - 0.2) < 1e-6]
    assert len(floor) == 1
    comp = Composition((((top,), (bottom,)),), ())
    done, added = complete_groups(m, comp)
    assert [(f, k) for f, k, *_ in added] == [(floor[0], 0)]
    assert added[0][3] == pytest.approx(1.2, abs=1e-6)
    side = 0 if top in done.groups[0][0] else 1
    assert floor[0] in done.groups[0][side] and bottom in done.groups[0][1 - side]
    holed, full = build_midsurface(m, comp), build_midsurface(m, done)
    skins = 100 * 60 * T - 30 * 20 * 0.8  # the plate without the boss
    assert holed.volume() < 0.95 * skins
    assert full.volume() == pytest.approx(skins, rel=0.02)
    assert full.n_components == 1


def test_zipper_bridges_a_chain_that_doubles_back():
    """A boundary walk that doubles back over a node (x = 4, 6, 3 below) used to leave the
    whole junction open; now each forward run is zipped and only the zigzag stays open."""
    from midsurf_lib.midsurface.join import _zip_chains

    xi = np.arange(0.0, 11.0)
    xj = np.array([0.0, 2.0, 4.0, 6.0, 3.0, 5.0, 7.0, 8.0, 10.0])
    nodes = np.concatenate([np.c_[xi, 0 * xi, 0 * xi], np.c_[xj, 0 * xj, 0 * xj + 1.0]])
    ci, cj = list(range(len(xi))), list(range(len(xi), len(xi) + len(xj)))
    strip = _zip_chains(nodes, ci, cj)
    assert strip, "no strip"
    tri = np.array(strip)
    assert set(tri.ravel()) >= set(ci[:4]) | set(ci[7:]) and {cj[0], cj[-1]} <= set(tri.ravel())
    # every triangle has nodes on both chains and positive area
    on_i = np.isin(tri, ci).sum(axis=1)
    assert np.all((on_i == 1) | (on_i == 2))
    a = np.linalg.norm(np.cross(nodes[tri[:, 1]] - nodes[tri[:, 0]], nodes[tri[:, 2]] - nodes[tri[:, 0]]), axis=1)
    assert np.all(a > 1e-9)
    # a chain that runs forward is zipped in one piece: len(ci) + len(cj) - 2 triangles
    fwd = _zip_chains(nodes, ci, [cj[k] for k in (0, 1, 2, 3, 6, 7, 8)])
    assert len(fwd) == len(ci) + 7 - 2


# ------------------------------------------------------- joins stay inside the solid


def _outside_samples(model, shell, tol):
    """Sample points of the shell's triangles (those of the bridge test) outside the solid."""
    from midsurf_lib.midsurface.join import _BRIDGE_SAMPLES
    from midsurf_lib.midsurface.patch import _Rays

    corners = np.asarray(shell.nodes)[np.asarray(shell.triangles)]
    pts = np.einsum("si,mik->msk", _BRIDGE_SAMPLES, corners).reshape(-1, 3)
    return pts[~_Rays(model).inside(pts, tol)]


def test_inside_test_of_the_rays(cq):
    from midsurf_lib.midsurface.patch import _Rays

    m = model_from_shape(solid(cq.Workplane().box(10, 10, 2, centered=False)), name="slab")
    rays = _Rays(m)
    pts = np.array([[5, 5, 1], [5, 5, 3], [12, 5, 1], [5, 5, 2.0], [5, 5, 2.15]])
    assert rays.inside(pts).tolist()[:3] == [True, False, False]
    assert rays.inside(pts, tol=0.1).tolist() == [True, False, False, True, False]  # on the face: near


def test_a_flange_is_not_extended_across_a_slot(cq):
    # the L-bracket with a 2 mm slot between the horizontal flange and the vertical one
    # over 20 of its 30 mm: the flange's edge there faces the wall's mid-plane across air
    prof = [(0, 0), (50, 0), (50, T), (T, T), (T, 40), (0, 40)]
    wp = cq.Workplane("XZ").polyline(prof).close().extrude(30)
    wp = wp.cut(cq.Workplane().box(2, 20, T + 1, centered=False).translate((T, -30, -0.5)))
    m = model_from_shape(solid(wp), name="slotted_l")
    shell = build_midsurface(m, planar_groups(m, T + 0.1))
    assert shell.n_components == 1  # still joined where the flange meets the wall
    nodes, tris, gid = np.asarray(shell.nodes), np.asarray(shell.triangles), np.asarray(shell.group_id)
    flange = nodes[np.unique(tris[gid == gid[np.argmax(nodes[tris].mean(axis=1)[:, 0])]])]
    over_slot = flange[flange[:, 1] < -10.5]
    assert len(over_slot) and over_slot[:, 0].min() >= T + 2 - 1e-6  # the edge stays at the slot (x = 4)


def test_no_strip_is_built_through_empty_space(cq):
    # a 1 mm skin over a 3.5 mm pad, 2.5 mm of air between them, both held by a block
    # that is no wall: the join must not zip the pad to the skin across the pocket
    skin = cq.Workplane().box(40, 20, 1, centered=False).translate((0, 0, 6))
    pad = cq.Workplane().box(15, 20, 3.5, centered=False)
    block = cq.Workplane().box(6, 20, 7, centered=False).translate((-6, 0, 0))
    m = model_from_shape(solid(skin.union(pad).union(block)), name="pocket")
    comp = planar_groups(m, 3.6)
    assert len(comp.groups) == 2
    shell = build_midsurface(m, comp)
    assert len(_outside_samples(m, shell, 0.1 * T)) == 0  # measured 329 sample points in air before



def test_tapered_walls_get_a_few_thickness_classes():
    from midsurf_lib.midsurface import cluster_thickness

    rng = np.random.default_rng(0)
    t = np.concatenate([np.linspace(1.2, 3.8, 383), np.full(50, 2.0)])  # a tapered wall and a plain one
    w = rng.uniform(0.5, 2.0, len(t))
    out = cluster_thickness(t, w, 0.01)
    assert len(np.unique(t)) > 300 and len(np.unique(out)) <= 20
    assert np.sum(out * w) == pytest.approx(np.sum(t * w), rel=2e-3)  # t * A kept
    assert np.max(np.abs(out - t) / t) < 0.05  # every element within a band of a few per cent
    assert np.all(out[-50:] == out[-1]) and out[-1] == pytest.approx(2.0, abs=0.03)
    np.testing.assert_array_equal(cluster_thickness(np.full(7, 2.0), np.ones(7), 0.01), np.full(7, 2.0))
    assert len(np.unique(cluster_thickness(t, w, 0.01, max_classes=4))) <= 4
