"""The labeller's union coverage (``LabellerConfig.union_coverage``, since ``ray-gauge-3``).

On (the default), a face's coverage is summed over its partners of the same thickness
before the mutual test, so a wall's skin split into several faces is judged as one face;
off reproduces ``ray-gauge-2``. The real-part case (openamr_bracket_pt242, whose
ring is split on one side only) skips when ``../shared`` is absent.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from midsurf_lib.paths import REPO
from midsurf_lib.features.labeller import LabellerConfig, _union_coverage, opposing_hits, propose_relations


def test_union_coverage_sums_partners_of_one_thickness_only():
    # face 0 is covered 0.34 by face 1 and 0.34 by face 2 at 3 mm, 0.2 by face 3 at 6 mm
    cand = [(0, 1, 0.34, 0.58, 3.0), (0, 2, 0.34, 0.58, 3.05), (0, 3, 0.2, 1.0, 6.0)]
    u = _union_coverage(cand, tol=0.1)
    assert u[(0, 1)] == pytest.approx((0.68, 0.58))
    assert u[(0, 2)] == pytest.approx((0.68, 0.58))
    assert u[(0, 3)] == pytest.approx((0.2, 1.0))  # the 6 mm partner is not summed with the 3 mm ones


def test_union_coverage_is_on_since_ray_gauge_3_and_stays_on():
    from midsurf_lib.features.labeller import LABELLER_VERSION

    assert LABELLER_VERSION == "ray-gauge-4"  # union coverage stays on in ray-gauge-4
    assert LabellerConfig().union_coverage is True
    assert LabellerConfig().to_json()["union_coverage"] is True


def test_a_split_ring_skin_pairs_with_union_coverage():
    step = REPO / "data" / "realbench" / "openamr_bracket_pt242.step"
    if not step.exists():
        pytest.skip("../shared absent")
    from midsurf_lib.brep import load_step

    model = load_step(step)
    base = dataclasses.replace(LabellerConfig(), union_coverage=False)  # ray-gauge-2
    hits = opposing_hits(model, base)
    plain = {tuple(e) for e in propose_relations(model, base, hits).relations.tolist()}
    union = {tuple(e) for e in propose_relations(model, LabellerConfig(), hits).relations.tolist()}
    # the half ring whose outer skin is one face pairs either way
    assert (4, 21) in plain and (4, 21) in union
    # the half ring whose outer skin is two faces (5, 24) pairs only when their coverage of 7 is summed
    assert (5, 7) not in plain and (7, 24) not in plain
    assert (5, 7) in union and (7, 24) in union
    assert plain <= union
    assert np.isfinite(propose_relations(model, base, hits).thickness).all()


def test_an_audit_of_another_labeller_version_is_stale():
    from midsurf_lib.realbench.build import _current
    from midsurf_lib.features.labeller import LABELLER_VERSION

    now = {"status": "accepted", "labeller": LABELLER_VERSION}
    assert _current(now) == now
    assert _current({"status": "accepted", "labeller": "ray-gauge-2"})["status"] == "stale (audited at ray-gauge-2)"
    assert _current({"status": "flagged"})["status"] == "stale (audited at ray-gauge-1)"  # before the field existed
    assert _current({}) == {}
