"""The notebook helpers of ``midsurf_lib.teaching.lessons`` (small, on synthetic models)."""

from __future__ import annotations

import numpy as np
import pytest

from midsurf_lib.dataset import Dataset, ModelMeta, write_sample
from midsurf_lib.errors import MidSurfError
from midsurf_lib.features.bundle import CRITERIA_NAMES, ETA_NAMES, SHAPE_NAMES
from midsurf_lib.metrics import PRF, ModelRecord
from midsurf_lib.train import synthetic_model
from midsurf_lib.teaching import lessons


@pytest.fixture(scope="module")
def synth():
    return synthetic_model(12, seed=3)


def test_scratch_dir_is_new_and_empty():
    a, b = lessons.scratch_dir(), lessons.scratch_dir()
    assert a != b and a.is_dir() and not any(a.iterdir())


def test_route_faces_lie_on_shortest_routes(synth):
    f, _ = synth
    d = np.asarray(f.dist)
    for i, j in [(0, 5), (2, 9), (1, 11)]:
        route = lessons.route_faces(f, i, j)
        assert i not in route and j not in route
        if d[i, j] < f.n_faces:
            assert np.all(d[i, route] + d[route, j] == d[i, j])
            others = np.setdiff1d(np.arange(f.n_faces), np.r_[route, i, j])
            assert not np.any(d[i, others] + d[others, j] == d[i, j])
        assert np.array_equal(route, lessons.route_faces(f, j, i))  # symmetric


def test_pair_evidence_names_and_symmetry(synth):
    f, _ = synth
    ev = lessons.pair_evidence(f, 4, 1)
    assert list(ev["criteria"]) == list(CRITERIA_NAMES) and list(ev["shape"]) == list(SHAPE_NAMES)
    assert list(ev["eta"]) == list(ETA_NAMES)
    assert ev["criteria"] == lessons.pair_evidence(f, 1, 4)["criteria"]
    with pytest.raises(MidSurfError):
        lessons.pair_evidence(f, 3, 3)


def test_route_composition_colours_pair_and_route(synth):
    f, _ = synth
    comp = lessons.route_composition(f, 0, 7)
    assert comp.groups == (((0,), (7,)),)
    assert set(sum(comp.non_bipartite, ())) == set(lessons.route_faces(f, 0, 7).tolist())


def test_sample_scorer_trains_when_no_checkpoint(tmp_path):
    data = [synthetic_model(10, seed=s) for s in range(3)]
    scorer = lessons.sample_scorer(data[:2], data[2:], epochs=1, out_dir=tmp_path, checkpoint=tmp_path / "none.pt")
    assert scorer.info["source"] == "trained here" and (tmp_path / "log.csv").exists()
    P = scorer.score(data[2][0])
    assert P.shape == (10, 10) and np.allclose(P, P.T)


def _record(name, f1_tp, completed):
    return ModelRecord(name, "constant", 10, 4, PRF(f1_tp, 4 - f1_tp, 4 - f1_tp), 0.5, completed, 0, 1, 1)


def test_worst_records_orders_failures_first():
    recs = [_record("a", 4, True), _record("b", 1, True), _record("c", 3, False)]
    assert [r.name for r in lessons.worst_records(recs, 2)] == ["c", "b"]


def test_read_table(tmp_path):
    assert lessons.read_table(tmp_path / "missing.md") is None
    (tmp_path / "t.md").write_text("| a |\n")
    assert lessons.read_table(tmp_path / "t.md") == "| a |\n"


def test_write_edited_copy_round_trips(tmp_path):
    src = tmp_path / "src"
    (tmp_path / "part.step").write_text("ISO-10303-21;\n")  # copied byte for byte, never parsed here
    write_sample(src, "m", tmp_path / "part.step", [(0, 1)], ModelMeta("constant", thicknesses=(2.0,)))
    sample = Dataset(src).sample("m")
    root = lessons.write_edited_copy(tmp_path / "edited", sample, [(0, 1), (2, 3)])
    back = Dataset(root)
    assert back.split()["test"] == ["m"] and back.sample("m").relations.tolist() == [[0, 1], [2, 3]]


def test_figures_dir_is_the_repository_folder():
    assert lessons.figures_dir().name == "figures" and (lessons.figures_dir().parent / "midsurf_lib").is_dir()
