"""The browser check's own logic (benchmarks/browser_check.py), without a browser.

The check must only pass when the slider really changes the groups: it parses the
counts out of the viewer's summary line (not the line itself, which also prints theta)
and types a threshold chosen from the part's scores.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from midsurf_lib.viz.state import PairViewerState

SCRIPT = Path(__file__).resolve().parent.parent / "benchmarks" / "browser_check.py"


@pytest.fixture(scope="module")
def bc():
    spec = importlib.util.spec_from_file_location("browser_check", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _scores(pairs: dict, n: int) -> np.ndarray:
    P = np.zeros((n, n))
    for (i, j), s in pairs.items():
        P[i, j] = P[j, i] = s
    return P


def test_summary_counts_ignore_theta(bc):
    P = _scores({(0, 1): 0.999, (2, 3): 0.999}, 4)
    a = PairViewerState(P, theta=0.92).summary_text()
    b = PairViewerState(P, theta=0.95).summary_text()
    assert a != b  # the line differs only by the theta it prints ...
    assert bc.summary_counts(a) == bc.summary_counts(b) == [2, 2, 0]  # ... the counts do not
    assert bc.summary_counts("no summary here") is None


def test_pick_theta_finds_the_nearest_value_that_changes_the_groups(bc):
    confident = _scores({(0, 1): 0.9995, (2, 3): 0.9991, (0, 2): 0.0004}, 4)
    t = bc.pick_theta(confident, 0.922)
    assert t == 1.0  # nothing between 0.01 and 0.99 moves a pair of this part
    assert bc.counts_at(confident, t)[1] != bc.counts_at(confident, 0.922)[1]
    graded = _scores({(0, 1): 0.97, (2, 3): 0.80, (4, 5): 0.60}, 6)
    t = bc.pick_theta(graded, 0.7)
    assert t == pytest.approx(0.60)  # 0.60 adds the (4, 5) group; 0.81 would drop (2, 3), farther away
    assert bc.counts_at(graded, 0.7) == [2, 2, 0] and bc.counts_at(graded, t) == [3, 3, 0]


def test_pick_theta_says_when_no_value_changes_anything(bc):
    with pytest.raises(RuntimeError, match="no slider value changes the number of groups"):
        bc.pick_theta(np.zeros((3, 3)), 0.5)
