"""Example parts of ``midsurf_lib.teaching.examples`` (the fallback box, the committed samples)."""

from __future__ import annotations

import pytest


def test_examples_fall_back_to_a_labelled_box(monkeypatch, tmp_path):
    from midsurf_lib.teaching import examples

    monkeypatch.setenv("MIDSURF_SAMPLES", str(tmp_path / "absent"))
    monkeypatch.setenv("MIDSURF_REALDATA", str(tmp_path / "absent"))
    ex = examples.load_example()
    assert ex.source == "cadquery" and ex.kind == "constant"
    assert len(ex.reference.groups) == 5 and ex.reference.is_valid  # 4 side walls + floor
    assert examples.real_parts() == []


def test_examples_read_the_samples_when_present():
    from midsurf_lib.teaching.examples import load_example, samples_dir

    if samples_dir() is None:
        pytest.skip("data/samples absent")
    ex = load_example(max_faces=60)
    assert ex.source == "data/samples" and ex.model.n_faces <= 60 and len(ex.relations)
    assert int(ex.relations.max()) < ex.model.n_faces
