"""Tests of midsurf_lib.fea: units, validation, rigid-body modes and shell-vs-solid physics.

The parts are small so the file runs in well under a minute on two cores: the solid
reference needs two P2 tetrahedra through the wall, and its cost grows with
(area / thickness^2), so the plate and the L-bracket are kept at span/thickness 10-20.
The open box (whose mid-surface modelling error only falls below 3% at
span/thickness >~ 30) is validated in benchmarks/bench_fea.py instead.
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
    plate_shell,
    plate_solid,
    write_step,
)

PLATE = dict(L=40.0, W=24.0, t=4.0)
BRACKET = dict(L=40.0, W=12.0, H=40.0, t=2.0)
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
