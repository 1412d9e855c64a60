"""Tests of midsurf_lib.fea: units, validation, rigid-body modes and shell-vs-solid physics.

The parts are small: the solid reference needs two P2 tetrahedra through the wall, and
its cost grows with (area / thickness^2), so the plate and the L-bracket are kept at
span/thickness 10-20 and run in well under a minute on two cores. The open box is the
exception: its mid-surface modelling error sits at the junctions (the shell is softer
than the solid's corners in every mode) and only falls below 3% at span/thickness of
about 40, so its test (marked slow, about two minutes and 5 GB on two cores) uses the
long narrow box 80 x 20 x 20, t = 2, the proportions that reached the target at the
fewest solid DOF of those measured (benchmarks/RESULTS.md, section FEA).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from midsurf_lib.errors import MidSurfError
from midsurf_lib.fea import (
    MM_TO_M,
    N_RIGID,
    STEEL,
    FEAConfig,
    Material,
    ShellMesh,
    compare_modes,
    factorize,
    freq_rel,
    mac_matrix,
    mesh_step,
    mm_to_m,
    modal_strain_energy,
    pardiso_available,
    probe_solid_modes,
    shell_modes,
    solid_modes,
)
from midsurf_lib.fea.fixtures import (
    l_bracket_shell,
    l_bracket_solid,
    open_box_solid,
    plate_shell,
    plate_solid,
    write_step,
)

PLATE = dict(L=40.0, W=24.0, t=4.0)
BRACKET = dict(L=40.0, W=12.0, H=40.0, t=2.0)
BOX = dict(A=80.0, B=20.0, C=20.0, t=2.0)
FAST = FEAConfig(n_modes=8)


@pytest.fixture(scope="module")
def plate_step(tmp_path_factory):
    path = tmp_path_factory.mktemp("fea") / "plate.step"
    return write_step(plate_solid(**PLATE), path)


@pytest.fixture(scope="module")
def plate_solid_result(plate_step):
    return solid_modes(plate_step, PLATE["t"], config=FAST)


@pytest.fixture(scope="module")
def plate_shell_result():
    return shell_modes(plate_shell(**PLATE, size=1.0), config=FAST)


# ---------------------------------------------------------------- units and config


def test_unit_conversion_is_one_constant():
    assert MM_TO_M == 1e-3
    assert mm_to_m(2.0) == pytest.approx(0.002)
    np.testing.assert_allclose(mm_to_m(np.array([1.0, 250.0])), [0.001, 0.25])


def test_configs_are_frozen_and_validated():
    with pytest.raises(dataclasses.FrozenInstanceError):
        STEEL.E = 1.0  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        FAST.n_modes = 3  # type: ignore[misc]
    with pytest.raises(MidSurfError):
        Material(E=-1.0, nu=0.3, rho=7850.0)
    with pytest.raises(MidSurfError):
        FEAConfig(elements_through_thickness=1)
    with pytest.raises(MidSurfError):
        FEAConfig(eigensolver="magic")


def test_mesh_size_rule_gives_two_elements_through_thickness():
    assert FEAConfig().solid_mesh_size_mm(2.0) == pytest.approx(1.0)
    assert FEAConfig(mesh_size_mm=0.5).solid_mesh_size_mm(2.0) == pytest.approx(0.5)
    assert FEAConfig(mesh_size_mm=5.0).solid_mesh_size_mm(2.0) == pytest.approx(1.0)
    assert FEAConfig(elements_through_thickness=3).solid_mesh_size_mm(3.0) == pytest.approx(1.0)


def test_plate_mass_is_rho_times_volume(plate_solid_result, plate_shell_result):
    volume_m3 = PLATE["L"] * PLATE["W"] * PLATE["t"] * MM_TO_M**3
    expected = STEEL.rho * volume_m3  # 7850 kg/m^3 * 3.84e-6 m^3 = 30.1 g
    info = plate_solid_result.mesh_info
    assert info["mass_kg"] == pytest.approx(expected, rel=1e-9)  # from the assembled M
    assert info["step_mass_kg"] == pytest.approx(expected, rel=1e-6)
    assert plate_shell_result.mesh_info["mass_kg"] == pytest.approx(expected, rel=1e-9)
    np.testing.assert_allclose(info["bbox_mm"], [[0, 0, 0], [40, 24, 4]], atol=1e-6)
    assert info["mesh_size_mm"] == pytest.approx(2.0)


def test_shell_mass_matrix_carries_the_mass(plate_shell_result):
    model = plate_shell_result.model
    ones = np.zeros(model.n_dof)
    ones[0::6] = 1.0  # unit translation along x
    expected = STEEL.rho * PLATE["L"] * PLATE["W"] * PLATE["t"] * MM_TO_M**3
    assert ones @ (model.M @ ones) == pytest.approx(expected, rel=1e-9)


def test_shell_per_element_thickness():
    mesh = plate_shell(40.0, 24.0, 2.0, 4.0)
    centroid_x = mesh.nodes[mesh.triangles].mean(axis=1)[:, 0]
    stepped = ShellMesh(mesh.nodes, mesh.triangles, np.where(centroid_x < 20.0, 1.0, 3.0))
    result = shell_modes(stepped, config=FAST)
    expected = STEEL.rho * 20.0 * 24.0 * (1.0 + 3.0) * MM_TO_M**3
    assert result.mesh_info["mass_kg"] == pytest.approx(expected, rel=1e-9)
    assert result.mesh_info["thicknesses_mm"] == (1.0, 3.0)
    assert result.rigid_ok
    uniform = shell_modes(ShellMesh(mesh.nodes, mesh.triangles, np.full(mesh.n_triangles, 1.0)), config=FAST)
    thick = shell_modes(ShellMesh(mesh.nodes, mesh.triangles, np.full(mesh.n_triangles, 3.0)), config=FAST)
    assert uniform.frequencies[0] < result.frequencies[0] < thick.frequencies[0]


# ---------------------------------------------------------------- linear algebra


@pytest.mark.parametrize("solver", ["superlu", "pardiso"])
def test_factorize_solves_spd_system(solver):
    if solver == "pardiso" and not pardiso_available():
        pytest.skip("pypardiso not installed")
    import scipy.sparse as sp

    rng = np.random.default_rng(0)
    B = sp.random(200, 200, density=0.02, random_state=1)
    A = (B @ B.T + sp.eye(200)).tocsc()
    b = rng.standard_normal(200)
    x = factorize(A, solver)(b)
    np.testing.assert_allclose(A @ x, b, atol=1e-10)


def test_component_assembly_equals_the_vector_forms(plate_step):
    # assemble_solid builds K and M from scalar-basis integrals; they must equal the
    # plain vector-basis forms (linear_elasticity, rho u.v) to round-off.
    from skfem import Basis, asm

    from midsurf_lib.fea.solid import _elasticity_forms, assemble_solid

    mesh = mesh_step(plate_step, 4.0)
    for order in (1, 2):
        model = assemble_solid(mesh, STEEL, order)
        stiffness, mass = _elasticity_forms(STEEL)
        K = asm(stiffness, model.basis)
        M = asm(mass, Basis(model.basis.mesh, model.basis.elem, intorder=4))
        assert abs(model.K - K).max() <= 1e-13 * abs(K).max()
        assert abs(model.M - M).max() <= 1e-13 * abs(M).max()


def test_mac_matrix_is_one_for_parallel_vectors():
    a = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]])
    mac = mac_matrix(a, -3.0 * a)
    np.testing.assert_allclose(mac, np.eye(2), atol=1e-15)


# ---------------------------------------------------------------- rigid-body modes


def test_six_rigid_body_modes_solid(plate_solid_result):
    r = plate_solid_result
    assert r.rigid_ok and r.n_rigid == N_RIGID
    assert r.max_rigid_hz < 0.1  # near zero; the first flexible mode is ~12.8 kHz
    assert r.frequencies[0] > 1e3


def test_six_rigid_body_modes_shell(plate_shell_result):
    r = plate_shell_result
    assert r.rigid_ok and r.n_rigid == N_RIGID
    assert r.max_rigid_hz < 0.1
    assert r.frequencies[0] > 1e3


def test_rigid_body_check_counts_exactly_six():
    mesh = l_bracket_shell(**BRACKET, size=4.0, join=False)  # two loose flanges: 12 zero modes
    with pytest.raises(MidSurfError, match="12 rigid-body modes.*2 disconnected parts"):
        shell_modes(mesh, config=FAST)
    flagged = shell_modes(mesh, config=dataclasses.replace(FAST, strict_rigid=False))
    assert not flagged.rigid_ok and flagged.n_rigid == 12
    assert flagged.mesh_info["n_components"] == 2


# ---------------------------------------------------------------- physics: shell vs solid


def test_plate_shell_matches_solid_within_1_percent(plate_shell_result, plate_solid_result):
    cmp = compare_modes(plate_shell_result, plate_solid_result, n=5)
    assert cmp.matching == "mac", cmp.reason
    assert np.all(cmp.mac > 0.95)
    assert np.all(cmp.rel_errors < 0.01), cmp.rel_errors
    assert cmp.freq_rel == pytest.approx(freq_rel(plate_shell_result, plate_solid_result))
    assert cmp.freq_rel < 0.01


def test_comparison_falls_back_to_sorted_order(plate_shell_result, plate_solid_result):
    bare = dataclasses.replace(plate_shell_result, model=None)
    cmp = compare_modes(bare, plate_solid_result, n=5)
    assert cmp.matching == "sorted" and "no model" in cmp.reason
    np.testing.assert_array_equal(cmp.solid_index, np.arange(5))
    with pytest.raises(MidSurfError):
        compare_modes(plate_shell_result, plate_solid_result, n=50)


def test_a_spurious_shell_mode_is_excluded_not_sorted(plate_shell_result, plate_solid_result):
    from midsurf_lib.shellcheck import near_mechanisms

    rng = np.random.default_rng(0)
    noise = rng.standard_normal((plate_shell_result.mode_shapes.shape[0], 1))  # like no solid mode at all
    fake = dataclasses.replace(plate_shell_result, frequencies=np.r_[1.46, plate_shell_result.frequencies],
                               mode_shapes=np.c_[noise, plate_shell_result.mode_shapes])  # fmt: skip
    cmp = compare_modes(fake, plate_solid_result, n=5)
    ref = compare_modes(plate_shell_result, plate_solid_result, n=5)
    assert cmp.matching == "mac" and cmp.excluded[0][:2] == (0, 1.46) and cmp.excluded[0][2] < 0.3
    np.testing.assert_array_equal(cmp.shell_index, np.arange(1, 6))
    np.testing.assert_allclose(cmp.rel_errors, ref.rel_errors)
    assert ref.excluded == () and list(ref.shell_index) == list(range(5))
    assert near_mechanisms(fake, 5)[0]["mode"] == 1  # far below the next mode
    assert near_mechanisms(plate_shell_result, 5) == []


def test_thin_square_plate_matches_leissa():
    # Free-free square plate, nu = 0.3: omega a^2 sqrt(rho h / D) = 13.468, 19.596, 24.270
    # (Leissa, Vibration of Plates, NASA SP-160, Table 4.67).
    a, h = 40.0, 0.4
    result = shell_modes(plate_shell(a, a, h, 1.0), config=FAST)
    D = STEEL.E * mm_to_m(h) ** 3 / (12 * (1 - STEEL.nu**2))
    scale = np.sqrt(D / (STEEL.rho * mm_to_m(h))) / mm_to_m(a) ** 2 / (2 * np.pi)
    expected = np.array([13.468, 19.596, 24.270]) * scale
    np.testing.assert_allclose(result.frequencies[:3], expected, rtol=0.005)


def test_solid_modes_probe_at_shell_nodes(plate_solid_result, plate_shell_result):
    nodes = plate_shell_result.model.mesh.nodes
    disp, found = probe_solid_modes(plate_solid_result, nodes)
    assert found.all()
    assert disp.shape == (len(nodes), 3, len(plate_solid_result.frequencies))
    outside, found_out = probe_solid_modes(plate_solid_result, np.array([[100.0, 0.0, 0.0]]))
    assert not found_out.any() and np.all(outside == 0)


def test_modal_strain_energy_sums_to_half_omega_squared(plate_shell_result, plate_solid_result):
    for r in (plate_shell_result, plate_solid_result):
        e = modal_strain_energy(r, normalize=False)
        omega2 = (2 * np.pi * r.frequencies) ** 2
        np.testing.assert_allclose(e.sum(axis=0), 0.5 * omega2, rtol=1e-6)
        assert e.shape[0] == r.mesh_info["n_elements"]
        frac = modal_strain_energy(r)
        np.testing.assert_allclose(frac.sum(axis=0), 1.0)
        assert np.all(frac > -1e-12)


@pytest.mark.slow
def test_l_bracket_shell_matches_solid_within_2_percent(tmp_path):
    step = write_step(l_bracket_solid(**BRACKET), tmp_path / "bracket.step")
    solid = solid_modes(step, BRACKET["t"], config=FAST)
    assert solid.rigid_ok
    shell = shell_modes(l_bracket_shell(**BRACKET, size=1.0), config=FAST)
    cmp = compare_modes(shell, solid, n=5)
    assert cmp.matching == "mac", cmp.reason
    assert cmp.freq_rel < 0.02, cmp.rel_errors


def test_open_junction_lowers_frequencies():
    joined = shell_modes(l_bracket_shell(**BRACKET, size=2.0), config=FAST)
    open_cfg = dataclasses.replace(FAST, strict_rigid=False)
    opened = shell_modes(l_bracket_shell(**BRACKET, size=2.0, join=False), config=open_cfg)
    spectrum_j = np.sort(np.concatenate([joined.rigid_frequencies, joined.frequencies]))
    spectrum_o = np.sort(np.concatenate([opened.rigid_frequencies, opened.frequencies]))
    # Joining adds constraints, so every eigenvalue can only rise (Rayleigh's theorem).
    n = min(len(spectrum_o), len(spectrum_j))
    assert np.all(spectrum_o[:n] <= spectrum_j[:n] + 1e-6 * spectrum_j.max())
    assert opened.n_rigid == 12 and joined.n_rigid == N_RIGID
    assert opened.frequencies[0] > 0 and spectrum_o[6] < 1.0 < spectrum_j[6]


# ---------------------------------------------------------------- open box, shell built by the kit


@pytest.mark.slow
def test_open_box_kit_shell_matches_solid_within_3_percent(tmp_path):
    """The open box, shell built by the kit from its reference groups (5 wall pairs).

    The shell is the kit's own mid-surface (:func:`build_midsurface` on the groups by
    construction, as in tests/test_midsurface.py), the reference the usual P2 solid
    (gmsh tets of size t/2, two through the wall). The box is long and narrow
    (span/thickness 40 x 10 x 10) because the mid-surface modelling error lives at the
    junctions and shrinks with span/thickness, while the solid's DOF grow with
    area/thickness^2; of the proportions measured this one reaches the 3% target at
    the fewest DOF (benchmarks/RESULTS.md, section FEA).
    """
    from test_midsurface import planar_groups

    from midsurf_lib.brep import model_from_shape
    from midsurf_lib.midsurface import MidSurfaceConfig, build_midsurface

    part = open_box_solid(**BOX)
    solid = solid_modes(write_step(part, tmp_path / "open_box.step"), BOX["t"], config=FAST)
    assert solid.rigid_ok and solid.mesh_info["mesh_size_mm"] == pytest.approx(BOX["t"] / 2)
    model = model_from_shape(part, name="fea_open_box")
    comp = planar_groups(model, BOX["t"] + 0.1)
    assert len(comp.groups) == 5 and comp.is_valid
    built = build_midsurface(model, comp, config=MidSurfaceConfig(element_size=BOX["t"] / 2))
    assert built.n_components == 1 and built.gaps == ()
    shell = shell_modes(ShellMesh.from_midsurface(built), config=FAST)
    assert shell.rigid_ok
    cmp = compare_modes(shell, solid, n=5)
    assert cmp.matching == "mac", cmp.reason
    assert cmp.freq_rel <= 0.03, cmp.rel_errors


# ---------------------------------------------------------------- bad inputs


def _triangle(**overrides):
    kw = dict(
        nodes=np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]),
        triangles=np.array([[0, 1, 2], [1, 3, 2]]),
        thickness=np.array([1.0, 1.0]),
    )
    kw.update(overrides)
    return ShellMesh(**kw)


def test_shell_mesh_accepts_valid_input():
    mesh = _triangle()
    assert mesh.n_nodes == 4 and mesh.n_triangles == 2
    assert mesh.volume_mm3() == pytest.approx(1.0)


@pytest.mark.parametrize(
    "overrides",
    [
        dict(nodes=np.array([[0.0, 0, 0], [np.nan, 0, 0], [0, 1, 0], [1, 1, 0]])),
        dict(thickness=np.array([1.0, -0.5])),
        dict(thickness=np.array([1.0, 0.0])),
        dict(thickness=np.array([1.0])),
        dict(triangles=np.array([[0, 1, 2], [1, 4, 2]])),
        dict(triangles=np.array([[0, 1, 2], [-1, 3, 2]])),
        dict(triangles=np.array([[0, 1, 1], [1, 3, 2]])),
        dict(nodes=np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [1, 1, 0]])),  # zero-area triangle
    ],
)
def test_shell_mesh_rejects_bad_input(overrides):
    with pytest.raises(MidSurfError):
        _triangle(**overrides)


def test_step_without_volume_raises(tmp_path):
    import cadquery as cq

    face = cq.Workplane("XY").box(40, 24, 4).faces(">Z").val()  # a surface, no volume
    step = write_step(face, tmp_path / "surface.step")
    with pytest.raises(MidSurfError, match="no solid volume"):
        mesh_step(step, 2.0)
    with pytest.raises(MidSurfError):
        solid_modes(step, 4.0)


def test_missing_step_raises(tmp_path):
    with pytest.raises(MidSurfError, match="not found"):
        mesh_step(tmp_path / "nope.step", 1.0)


def test_gmsh_can_be_called_repeatedly(plate_step):
    a = mesh_step(plate_step, 4.0)
    b = mesh_step(plate_step, 4.0)
    assert a.n_tets == b.n_tets > 0
    assert a.volume_mm3() == pytest.approx(40 * 24 * 4)


@pytest.mark.realdata
def test_delaunay_refusal_is_meshed_with_netgen():
    """framework_l13_hinge_part0: gmsh's Delaunay mesher refuses its surface mesh
    ("overlapping facets"); mesh_step meshes it again with Netgen, volume preserved."""
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent.parent / "shared" / "realdata" / "framework_l13_hinge_part0.step"
    if not path.exists():
        pytest.skip(f"{path} absent")
    mesh = mesh_step(path, 1.0)
    assert mesh.mesher == "netgen"
    assert mesh.n_tets > 1000
    assert mesh.volume_mm3() == pytest.approx(mesh.step_volume_mm3, rel=0.01)


def test_plain_part_keeps_the_delaunay_mesher(plate_step):
    assert mesh_step(plate_step, 4.0).mesher == "delaunay"
