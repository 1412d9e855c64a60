"""End-to-end chain and CLI: train a tiny model on the samples, pair, evaluate, demo."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from midsurf_lib.cli import main
from midsurf_lib.errors import MidSurfError
from midsurf_lib.pipeline import Scorer, decide, load_scorer, pair_model, pair_step

from conftest import SAMPLES

pytestmark = pytest.mark.skipif(not (SAMPLES / "split.json").exists(), reason="data/samples absent")


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A 2-epoch MidSurfNet trained through the CLI on the sample split (shipped to a tmp path)."""
    root = tmp_path_factory.mktemp("run")
    cache, ship = root / "cache", root / "model.pt"
    rc = main(["train", "--data", str(SAMPLES), "--out", str(root / "run"), "--cache", str(cache), "--epochs", "2",
               "--threads", "1", "--ship", str(ship)])  # fmt: skip
    assert rc == 0 and ship.exists() and ship.with_suffix(".json").exists()
    return ship, cache


def test_decide_is_symmetric_threshold():
    P = np.array([[0, 0.9, 0.2], [0.9, 0, 0.6], [0.2, 0.6, 0]])
    assert decide(P, 0.5).tolist() == [[0, 1], [1, 2]]
    assert decide(P, 0.95).shape == (0, 2)
    with pytest.raises(MidSurfError, match="NaN"):
        decide(np.full((2, 2), np.nan), 0.5)


def test_pair_step_and_cli(trained, tmp_path, capsys):
    ship, _ = trained
    step = sorted(SAMPLES.glob("*.step"))[0]
    res = pair_step(step, load_scorer(ship))
    n = res.model.n_faces
    np.testing.assert_array_equal(res.scores, res.scores.T)
    assert np.all(res.scores[res.edges[:, 0], res.edges[:, 1]] >= res.theta)
    faces = {f for a, b in res.composition.groups for f in a + b} | set(res.lateral_faces)
    faces |= {f for c in res.composition.non_bipartite for f in c}
    assert faces == set(range(n))
    assert set(res.timings) == {"load", "features", "score", "compose"}
    out = tmp_path / "pair.json"
    assert main(["pair", str(step), "--checkpoint", str(ship), "--json", str(out), "--png", str(tmp_path / "g.png")]) == 0
    data = json.loads(out.read_text())
    assert data["n_faces"] == n and data["groups"] == [[list(a), list(b)] for a, b in res.composition.groups]
    assert (tmp_path / "g.png").stat().st_size > 5000


def test_evaluate_cli_writes_reports(trained, tmp_path, capsys):
    ship, cache = trained
    rc = main(["evaluate", "--checkpoint", str(ship), "--data", str(SAMPLES), "--split", "test", "--cache", str(cache),
               "--out", str(tmp_path / "ev")])  # fmt: skip
    assert rc == 0
    data = json.loads((tmp_path / "ev" / "metrics.json").read_text())
    assert data["summary"]["models"] == 3 and 0.0 <= data["summary"]["f1"] <= 1.0
    assert set(data["completion"]) == {"constant", "variable", "multi-wall", "all"}
    assert "By face count" in (tmp_path / "ev" / "metrics.md").read_text()


def test_bad_checkpoint_and_bad_step(tmp_path, capsys):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint at all")
    with pytest.raises(MidSurfError, match="not a MidSurfNet checkpoint"):
        load_scorer(bad)
    # a missing STEP file is named first (issue 32: every input is checked before any work) ...
    assert main(["pair", str(tmp_path / "missing.step"), "--checkpoint", str(bad)]) == 2
    assert "missing.step: no such STEP file" in capsys.readouterr().err
    # ... and a bad checkpoint is one line too (read in the scorer's worker process)
    assert main(["pair", str(sorted(SAMPLES.glob("*.step"))[0]), "--checkpoint", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.pt: not a MidSurfNet checkpoint" in err and len(err.strip().splitlines()) == 1


def test_pair_model_with_any_scorer(cq):
    from midsurf_lib.brep import model_from_shape

    model = model_from_shape(cq.Workplane().box(40, 30, 2), "plate")
    big = tuple(sorted(int(f) for f in np.argsort(model.area)[-2:]))

    def oracle(features):  # a scorer that knows the answer
        P = np.zeros((features.n_faces,) * 2)
        P[big[0], big[1]] = P[big[1], big[0]] = 1.0
        return P

    res = pair_model(model, Scorer("oracle", oracle, 0.5))
    assert res.composition.groups == (((big[0],), (big[1],)),)
    assert res.lateral_faces == tuple(sorted(set(range(6)) - set(big)))
    with pytest.raises(MidSurfError, match="scorer returned shape"):
        pair_model(model, Scorer("broken", lambda f: np.zeros((2, 2)), 0.5))


def test_demo_runs_on_samples(capsys):
    assert main(["demo"]) == 0
    out = capsys.readouterr().out
    assert "Total models" in out and "12" in out


def test_cli_stops_quietly_when_the_reader_goes_away():
    """`midsurf ... | head` closes the pipe early: no traceback, the conventional status 141."""
    import os
    import subprocess
    import sys

    r, w = os.pipe()
    os.close(r)  # the reader is gone before the first byte is written
    try:
        proc = subprocess.run([sys.executable, "-m", "midsurf_lib.cli", "data", "stats", str(SAMPLES)],
                              stdout=w, stderr=subprocess.PIPE, text=True, timeout=300)  # fmt: skip
    finally:
        os.close(w)
    assert proc.returncode == 141, proc.stderr
    assert "Traceback" not in proc.stderr and "BrokenPipeError" not in proc.stderr


def test_scorer_process_gives_the_in_process_result(tmp_path):
    """``ScorerProcess`` (the scorer loading in a worker while the part is read) scores
    exactly as ``load_scorer`` here; its errors are one-line MidSurfErrors."""
    from midsurf_lib.io import dumps_json
    from midsurf_lib.pipeline import DEFAULT_CHECKPOINT, ScorerProcess

    if not DEFAULT_CHECKPOINT.exists():
        pytest.skip("no shipped model")
    step = sorted(SAMPLES.glob("*.step"))[1]
    here = pair_step(step, load_scorer())
    with ScorerProcess() as pending:
        there = pair_step(step, pending)
        again = pair_step(step, pending)  # the loaded worker is reused
        pid = pending.scorer().info["process"]
    assert pid != os.getpid()
    np.testing.assert_array_equal(there.scores, here.scores)
    np.testing.assert_array_equal(again.scores, here.scores)
    assert set(there.timings) == {"load", "features", "scorer_wait", "score", "compose"}

    def text(res):
        return dumps_json({k: v for k, v in res.to_json().items() if k != "timings_s"}, indent=1)

    assert text(there) == text(here)
    with pytest.raises(MidSurfError, match="checkpoint not found"):
        ScorerProcess(tmp_path / "missing.pt")
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint at all")
    with ScorerProcess(bad) as pending, pytest.raises(MidSurfError, match="bad.pt: not a MidSurfNet checkpoint"):
        pair_step(step, pending)
