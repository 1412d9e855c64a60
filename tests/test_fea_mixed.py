"""Shell with tied solid lumps (midsurf_lib.fea.mixed): geometry, ties, and modes against the solid."""

from __future__ import annotations

import numpy as np
import pytest

from midsurf_lib.errors import MidSurfError
from midsurf_lib.fea import FEAConfig, ShellMesh, compare_modes, mesh_step, shell_modes, solid_modes
from midsurf_lib.fea.config import mm_to_m
from midsurf_lib.fea.fixtures import merge_patches, plate_shell, plate_solid, rect_patch, write_step
from midsurf_lib.fea.mixed import closest_on_triangles, lateral_tets, mixed_modes, narrow_patches, tie_matrix
from midsurf_lib.features.criteria import point_triangle_distance

CFG = FEAConfig(n_modes=6, strict_rigid=False)


def test_closest_point_gives_the_exact_point_triangle_distance():
    rng = np.random.default_rng(3)
    a, b, c = (rng.normal(size=(500, 3)) for _ in range(3))
    p = 2.0 * rng.normal(size=(500, 3))
    w = closest_on_triangles(p, a, b, c)
    assert np.all(w >= -1e-12) and np.allclose(w.sum(axis=1), 1.0)
    q = w[:, :1] * a + w[:, 1:2] * b + w[:, 2:] * c
    np.testing.assert_allclose(np.linalg.norm(p - q, axis=1), point_triangle_distance(p, a, b, c), rtol=1e-9, atol=1e-12)


def test_tie_reproduces_a_rigid_motion_at_any_offset():
    shell = plate_shell(30.0, 20.0, 2.0, 5.0)
    rng = np.random.default_rng(0)
    pts = np.c_[rng.uniform(-2, 32, 40), rng.uniform(-2, 22, 40), rng.uniform(-3, 5, 40)]
    T, dist = tie_matrix(shell, pts)
    assert T.shape == (120, 6 * shell.n_nodes) and np.all(dist >= 0)
    a, theta = np.array([1e-4, -2e-4, 3e-4]), np.array([0.01, -0.02, 0.015])
    x = mm_to_m(shell.nodes)
    u = np.zeros((shell.n_nodes, 6))
    u[:, :3] = a + np.cross(theta, x)
    u[:, 3:] = theta
    expected = a + np.cross(theta, mm_to_m(pts))
    np.testing.assert_allclose((T @ u.ravel()).reshape(-1, 3), expected, rtol=1e-9, atol=1e-15)


@pytest.fixture(scope="module")
def plate_tets(tmp_path_factory):
    step = write_step(plate_solid(60.0, 20.0, 2.0), tmp_path_factory.mktemp("mixed") / "plate.step")
    return step, mesh_step(step, 1.0)


def test_the_slab_of_a_half_plate_ends_at_its_free_edge(plate_tets):
    _, tets = plate_tets
    lat = lateral_tets(tets, plate_shell(30.0, 20.0, 2.0, 1.0))
    cen = tets.points[tets.tets].mean(axis=1)
    assert lat.any() and not lat.all()
    assert np.all(cen[lat, 0] > 29.9) and np.all(cen[~lat, 0] < 30.1)


def test_without_lateral_material_the_model_is_the_shell(plate_tets):
    _, tets = plate_tets
    shell = plate_shell(60.0, 20.0, 2.0, 2.0)
    mixed = mixed_modes(shell, tets, config=CFG)
    assert mixed.mesh_info["n_lump_tets"] == 0 and mixed.n_dof == 6 * shell.n_nodes
    np.testing.assert_allclose(mixed.frequencies, shell_modes(shell, config=CFG).frequencies, rtol=1e-9)


def test_half_shell_half_solid_plate_has_six_rigid_modes_and_the_plate_frequencies(plate_tets):
    # the tie crosses the whole section where the first bending mode's moment is largest,
    # the worst place for the rigid-offset constraint: measured 0.43 % (mode 1) at h 1 mm
    # (0.64 % without splitting the tied triangles)
    _, tets = plate_tets
    mixed = mixed_modes(plate_shell(30.0, 20.0, 2.0, 1.0), tets, config=CFG)
    full = shell_modes(plate_shell(60.0, 20.0, 2.0, 1.0), config=CFG)
    assert mixed.n_rigid == 6 and mixed.mesh_info["n_components"] == 1 and mixed.rigid_ok
    assert mixed.mesh_info["mass_kg"] == pytest.approx(full.mesh_info["mass_kg"], rel=0.03)
    rel = np.abs(mixed.frequencies[:6] - full.frequencies[:6]) / full.frequencies[:6]
    assert rel.max() < 0.02, rel


@pytest.fixture(scope="module")
def rib_plate(tmp_path_factory):
    """An 80 x 40 x 2 mm plate with a 6 x 6 mm rib across its middle, and its solid modes."""
    import cadquery as cq

    L, W, t = 80.0, 40.0, 2.0
    rib = cq.Workplane().box(6, W, 6, centered=False).translate((37, 0, t)).val()
    step = write_step(plate_solid(L, W, t).fuse(rib).clean(), tmp_path_factory.mktemp("rib") / "rib.step")
    return solid_modes(step, thickness_mm=4.0, config=CFG)  # P2 tets at h 2 mm


def test_a_rib_the_shell_leaves_out_is_brought_back_by_a_lump(rib_plate):
    solid, W = rib_plate, 40.0
    shell = plate_shell(80.0, W, 2.0, 2.0)
    alone = compare_modes(shell_modes(shell, config=CFG), solid, n=6)
    mixed = mixed_modes(shell, solid.model.mesh, config=CFG)
    with_lumps = compare_modes(mixed, solid, n=6)
    assert mixed.n_rigid == 6 and mixed.n_dof < solid.n_dof / 3
    assert 1000.0 < mixed.mesh_info["lateral_volume_mm3"] <= 6 * 6 * W  # most of the rib's 1440 mm^3
    assert alone.rel_errors.max() > 0.10  # the plate alone misses the rib (measured 21 %)
    assert with_lumps.matching == "mac" and with_lumps.rel_errors.max() < 0.03, with_lumps.rel_errors  # 0.6 %


def test_splitting_the_tied_triangles_takes_out_the_stiffness_of_an_element_wide_tie(rib_plate):
    # meshed at 4 mm, the plate's triangles under the 6 mm rib reach 4 mm beyond it on each
    # side, and the tie holds them whole: measured 4.6 % too stiff (worst mode), 2.0 % after
    # two splits (8.9k DOF against 6.9k); at 2 mm: 2.3 % and 0.6 %
    solid = rib_plate
    shell = plate_shell(80.0, 40.0, 2.0, 4.0)
    runs = {r: mixed_modes(shell, solid.model.mesh, config=CFG, tie_refine=r) for r in (0, 2)}
    worst = {r: compare_modes(m, solid, n=6).rel_errors.max() for r, m in runs.items()}
    assert worst[0] > 0.04 and worst[2] < 0.025 and worst[2] < worst[0] / 2, worst
    assert runs[0].model.tie_refine == 0 and runs[2].mesh_info["tie_refine"] == 2
    fine = runs[2].model.mesh
    assert shell.n_triangles < fine.n_triangles < 4 * shell.n_triangles  # only where the rib is tied on
    assert fine.areas_mm2().sum() == pytest.approx(80.0 * 40.0)
    tied = np.abs(fine.nodes[fine.triangles].mean(axis=1)[:, 0] - 40.0) < 8.0
    assert fine.areas_mm2()[tied].mean() < shell.areas_mm2().mean() / 4  # split twice near the rib, not elsewhere
    assert fine.areas_mm2()[~tied].mean() > shell.areas_mm2().mean() / 2


def _plate_and_rib_strip():
    """The rib plate's shell with the rib as a wall too: a strip 6 mm thick and 7 mm high
    on the plate's mid-plane (a block, not a plate), and the wall label of each triangle."""
    plate = rect_patch([0, 0, 1.0], [80.0, 0, 0], [0, 40.0, 0], 40, 20)
    strip = rect_patch([40.0, 0, 1.0], [0, 40.0, 0], [0, 0, 7.0], 20, 4)
    merged = merge_patches([plate, strip], 2.0)  # one node row shared along the junction
    n_plate, n_strip = len(plate[1]), len(strip[1])
    shell = ShellMesh(nodes=merged.nodes, triangles=merged.triangles, thickness=np.r_[np.full(n_plate, 2.0), np.full(n_strip, 6.0)])
    return shell, np.r_[np.zeros(n_plate, int), np.ones(n_strip, int)]


def test_narrow_patches_are_the_strips_not_the_plates():
    shell, walls = _plate_and_rib_strip()
    np.testing.assert_array_equal(narrow_patches(shell, walls), walls == 1)  # 7 mm wide at t 6; the plate 40 at t 2
    assert not narrow_patches(shell, walls, ratio=1.0).any()  # 7 mm is more than one thickness across
    assert not narrow_patches(shell, np.zeros(shell.n_triangles, int)).any()  # one wall: the plate is wide
    with pytest.raises(MidSurfError, match="walls has shape"):
        narrow_patches(shell, walls[:-1])


def test_a_narrow_patch_that_continues_its_neighbours_is_a_bend_not_a_rod():
    # three coplanar strips of one plate, the middle one 4 mm wide at t 2 (a bend's shape
    # in the plane): smooth along both long sides, so it stays a wall
    pieces = [rect_patch([x0, 0, 1.0], [w, 0, 0], [0, 40.0, 0], n, 20) for x0, w, n in ((0, 20, 10), (20, 4, 2), (24, 20, 10))]
    shell = merge_patches(pieces, 2.0)
    walls = np.repeat([0, 1, 2], [len(p[1]) for p in pieces])
    assert not narrow_patches(shell, walls).any()
    # at 100 thicknesses every strip is narrow; the outer ones join smoothly along one side
    # of four (40 of 120 mm), so they count; the middle one along 80 of 88 mm, so it does not
    np.testing.assert_array_equal(narrow_patches(shell, walls, ratio=100.0), walls != 1)


def test_a_rib_modelled_as_a_thick_strip_is_lumped_when_the_walls_are_known(rib_plate):
    # measured: the strip shell alone 9.2 % off; with the usual lumps 1.6 %, with the strip lumped
    # 0.6 % (3.4 % and 2.3 % without splitting the tied triangles)
    solid = rib_plate
    shell, walls = _plate_and_rib_strip()
    plain = compare_modes(mixed_modes(shell, solid.model.mesh, config=CFG), solid, n=6)
    mixed = mixed_modes(shell, solid.model.mesh, config=CFG, walls=walls)
    lumped = compare_modes(mixed, solid, n=6)
    assert mixed.mesh_info["n_narrow_triangles"] == int(np.sum(walls == 1)) and mixed.n_rigid == 6
    assert mixed.model.mesh.areas_mm2().sum() == pytest.approx(80.0 * 40.0)  # the MAC probes the plate only
    assert mixed.mesh_info["lateral_volume_mm3"] > 1000.0  # the rib is a lump now
    assert lumped.matching == "mac" and lumped.rel_errors.max() < 0.03, lumped.rel_errors
    assert lumped.rel_errors.max() < plain.rel_errors.max(), (lumped.rel_errors, plain.rel_errors)


def test_bad_masks_are_refused(plate_tets):
    _, tets = plate_tets
    shell = plate_shell(30.0, 20.0, 2.0, 2.0)
    with pytest.raises(MidSurfError, match="lateral mask has shape"):
        mixed_modes(shell, tets, config=CFG, lateral=np.ones(3, bool))
    with pytest.raises(MidSurfError, match="tie_refine must be"):
        mixed_modes(shell, tets, config=CFG, tie_refine=-1)
    with pytest.raises(MidSurfError, match="touches no wall"):
        mixed_modes(shell, tets, config=CFG, lateral=np.ones(tets.n_tets, bool))
