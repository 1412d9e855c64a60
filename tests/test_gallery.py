"""The convention gallery (``docs/convention.md``): every case is built, written to STEP,
read back, and paired exactly by the real-part labeller and the shipped default.

The expected groups come from each case's probe points (construction), never from a
pairing method. A case the shipped default does not yet pair is listed in
``DEFAULT_KNOWN_MISSES`` and runs as a strict xfail: the day it passes, the test fails
until the list is updated.
"""

from __future__ import annotations

import numpy as np
import pytest

from midsurf_lib.brep import load_step
from midsurf_lib.compose import compose
from midsurf_lib.features.labeller import LABELLER_VERSION, LabellerConfig, propose_relations
from midsurf_lib.synth.gallery import RULES, SANITY_NAMES, gallery_cases, reference_groups, write_case_step

CASES = gallery_cases()
IDS = [c.name for c in CASES]

#: Cases the shipped default (``midsurfnet.pt``) does not pair exactly yet.
DEFAULT_KNOWN_MISSES = {
    "plate_rounded_top", "cutout_rounded", "vent_slats", "small_strip_face", "small_faces_thick_wall",
    "plate_pad", "plate_doubler", "stepped_plate", "rib_stub", "boss_tube", "boss_stub",
}


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    """Every buildable case, written to STEP and loaded back: ``{name: model}``."""
    from midsurf_lib.errors import MidSurfError

    root = tmp_path_factory.mktemp("gallery")
    out = {}
    for case in CASES:
        path = root / f"{case.name}.step"
        write_case_step(case, path)
        try:
            out[case.name] = load_step(path)
        except MidSurfError as exc:  # the closed-shell export needs the shell-to-solid loader
            out[case.name] = exc
    return out


def _model(models, name):
    m = models[name]
    if isinstance(m, Exception):
        pytest.fail(f"{name}: {m}")
    return m


def test_gallery_covers_every_rule_with_thirty_cases():
    assert len(CASES) >= 30
    assert len(set(IDS)) == len(IDS)
    assert {r for c in CASES for r in c.rules} == set(RULES)
    assert set(SANITY_NAMES) <= set(IDS)
    # positive and negative cases: some have no wall at all, some several gauges
    assert any(not c.groups for c in CASES)
    assert any("R2" in c.rules for c in CASES) and any("R4" in c.rules for c in CASES)
    assert any(c.export == "closed_shell" for c in CASES)


@pytest.mark.parametrize("name", IDS)
def test_probes_name_distinct_faces(name, models):
    case = next(c for c in CASES if c.name == name)
    model = _model(models, name)
    ref = reference_groups(case, model)
    assert len(ref) == len(case.groups)
    faces = [f for a, b in ref for f in a + b]
    assert len(faces) == len(set(faces)), f"{name}: a face is on two group sides: {ref}"
    assert all(0 <= f < model.n_faces for f in faces)


def test_closed_shell_export_has_the_solid_faces(models):
    """The surface-model export reads back with the same faces as the solid."""
    solid, shell = _model(models, "shelled_box"), _model(models, "closed_shell_box")
    assert shell.n_faces == solid.n_faces
    np.testing.assert_allclose(np.sort(shell.area), np.sort(solid.area), rtol=1e-6)


@pytest.mark.parametrize("name", IDS)
def test_labeller_pairs_case_exactly(name, models):
    case = next(c for c in CASES if c.name == name)
    model = _model(models, name)
    comp = compose(propose_relations(model).relations)
    assert comp.is_valid
    assert comp.groups == reference_groups(case, model), f"{LABELLER_VERSION} on {name} ({case.note})"


def test_labeller_v3_misses_what_v4_fixed(models):
    """The ``ray-gauge-4`` rules are what makes the rounds and slats exact."""
    v3 = LabellerConfig(full_coverage=0.0, wall_extent=False, closing_faces=False, mutual_narrow=0.0)
    for name in ("plate_rounded_top", "cutout_rounded", "vent_slats", "rib_filleted"):
        case = next(c for c in CASES if c.name == name)
        model = _model(models, name)
        assert compose(propose_relations(model, v3).relations).groups != reference_groups(case, model), name


@pytest.fixture(scope="module")
def default_scorer():
    from midsurf_lib.pipeline import load_scorer

    return load_scorer()


@pytest.mark.parametrize(
    "name",
    [pytest.param(n, marks=pytest.mark.xfail(strict=True, reason="shipped default misses it")) if n in DEFAULT_KNOWN_MISSES else n for n in IDS],
)
def test_default_pairs_case_exactly(name, models, default_scorer):
    from midsurf_lib.pipeline import pair_model

    case = next(c for c in CASES if c.name == name)
    model = _model(models, name)
    comp = pair_model(model, default_scorer).composition
    assert comp.is_valid and comp.groups == reference_groups(case, model)
