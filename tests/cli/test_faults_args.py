"""Fault injection, arguments: probabilities (``--theta``), counts (``--n 0``), usage errors,
strict JSON and one-line warnings.
"""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

from midsurf_lib import io as mio
from midsurf_lib.errors import MidSurfError, MidSurfWarning, check_probability

from conftest import SAMPLES
from fault_helpers import SAMPLE, assert_one_line_error, l_bracket, needs_samples, run_cli  # noqa: F401

pytestmark = needs_samples

# ------------------------------------------------------------------------ arguments


@pytest.mark.parametrize("value", ["-1", "2", "nan", "inf", "-inf", "abc", "1.0001"])
@pytest.mark.parametrize("command", ["pair", "evaluate"])
def test_theta_must_be_a_probability(command, value, capfd):
    argv = ["pair", SAMPLE] if command == "pair" else ["evaluate", "--data", SAMPLES]
    rc, out, err = run_cli(argv + [f"--theta={value}"], capfd)  # "=": argparse takes "-1" for an option
    assert rc == 2
    assert_one_line_error(rc, err, "--theta", "probability in [0, 1]")


@pytest.mark.parametrize("value, ok", [(0, True), (1, True), ("0.5", True), (-1e-9, False), (math.nan, False),
                                       (math.inf, False), (None, False), ("x", False)])  # fmt: skip
def test_probability_validator(value, ok):
    if ok:
        assert 0.0 <= check_probability(value) <= 1.0
    else:
        with pytest.raises(MidSurfError, match="theta must be a probability"):
            check_probability(value)


def test_decide_and_evaluate_refuse_bad_theta():
    from midsurf_lib.evaluation import evaluate_scores
    from midsurf_lib.pipeline import decide

    P = np.array([[0, 0.9], [0.9, 0]])
    for bad in (-1, 2, math.nan):
        with pytest.raises(MidSurfError, match="probability"):
            decide(P, bad)
        with pytest.raises(MidSurfError, match="probability"):
            evaluate_scores([], lambda f: P, bad)


@pytest.mark.parametrize(
    "argv, option",
    [(["features", "build", SAMPLES, "--jobs=0"], "--jobs"), (["features", "build", SAMPLES, "--rays-per-face=-5"], "--rays-per-face"),
     (["train", "--data", SAMPLES, "--out", "x", "--epochs=0"], "--epochs"),
     (["train", "--data", SAMPLES, "--out", "x", "--max-epochs=0"], "--max-epochs"),
     (["train", "--data", SAMPLES, "--out", "x", "--threads=two"], "--threads")],
)  # fmt: skip
def test_counts_must_be_positive(argv, option, capfd):
    rc, out, err = run_cli(argv, capfd)
    assert rc == 2
    assert_one_line_error(rc, err, option, "whole number >= 1")


def test_generate_zero_models_leaves_nothing(tmp_path, capfd):
    out = tmp_path / "gen"
    rc, _, err = run_cli(["data", "generate", "--out", out, "--n", "0", "--quiet"], capfd)
    assert_one_line_error(rc, err, out, "at least 1")
    assert not out.exists()


def test_usage_errors_are_one_line(capfd):
    rc, out, err = run_cli(["pair"], capfd)
    assert_one_line_error(rc, err, "midsurf pair", "required")
    rc, out, err = run_cli(["evaluate", "--data", SAMPLES, "--split", "nope"], capfd)
    assert_one_line_error(rc, err, "--split")


def test_strict_json():
    text = mio.dumps_json({"a": math.nan, "b": [np.float32(1.5), np.inf], "c": np.arange(2), "d": (np.int64(3),)})
    assert json.loads(text) == {"a": None, "b": [1.5, None], "c": [0, 1], "d": [3]}
    assert "NaN" not in text and "Infinity" not in text




def test_warnings_are_one_line_in_the_cli(capfd):
    rc = None
    with warnings.catch_warnings():
        from midsurf_lib.errors import one_line_warnings

        one_line_warnings()
        warnings.warn("probe: something recovered", MidSurfWarning)
        rc = 0
    err = capfd.readouterr().err
    assert rc == 0 and err.strip() == "midsurf: warning: probe: something recovered"


# ------------------------------------------------- every pairing route (issue 32)


@pytest.mark.parametrize("pairing", ["best", "best-rule", "midsurfer"])
def test_midsurface_theta_and_checkpoint_are_checked_before_any_work(pairing, tmp_path, capfd):
    from midsurf_lib.pipeline import DEFAULT_CHECKPOINT

    out = tmp_path / "x.vtu"
    rc, _, err = run_cli(["midsurface", SAMPLE, "--out", out, "--pairing", pairing, "--theta", "nan"], capfd)
    assert rc == 2
    assert_one_line_error(rc, err, "--theta", "probability in [0, 1]")
    if not DEFAULT_CHECKPOINT.exists():
        pytest.skip("no shipped checkpoint")
    trunc = tmp_path / "trunc.pt"
    trunc.write_bytes(DEFAULT_CHECKPOINT.read_bytes()[:3000])
    rc, _, err = run_cli(["midsurface", SAMPLE, "--out", out, "--pairing", pairing, "--checkpoint", trunc], capfd)
    assert_one_line_error(rc, err, trunc, "not a MidSurfNet checkpoint")
    assert not out.exists()


def test_modes_are_bounded_and_checked_against_the_dofs(l_bracket, tmp_path, capfd):
    step, labels = l_bracket
    rc, _, err = run_cli(["modal", step, "--modes", "10000"], capfd)
    assert rc == 2
    assert_one_line_error(rc, err, "--modes", "must be <= 100")
    out = tmp_path / "m"
    rc, _, err = run_cli(["modal", step, "--groups", labels, "--shell-only", "--mesh-size", "1e9", "--modes", "40",
                          "--out", out, "--quiet"], capfd)  # fmt: skip
    assert_one_line_error(rc, err, "a model of 48 dofs gives at most 17 elastic modes", "ask for fewer modes")
    assert not out.exists()


def test_eigensolver_failures_are_one_line(monkeypatch):
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from midsurf_lib.fea import FEAConfig
    from midsurf_lib.fea.modal import modal_result

    def fails(*a, **kw):
        raise spla.ArpackError(-9999)

    K = sp.diags(np.r_[np.zeros(6), np.arange(1.0, 95.0)]).tocsr()
    M = sp.identity(100, format="csr")
    monkeypatch.setattr(spla, "eigsh", fails)
    with pytest.raises(MidSurfError) as exc:
        modal_result(K, M, FEAConfig(n_modes=6, shift_hz=1.0), {}, name="probe")
    assert str(exc.value).startswith("probe: eigensolve of 16 modes from 100 dofs failed (ARPACK error -9999")
    assert "\n" not in str(exc.value)
