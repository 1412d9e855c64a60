"""The browser check's own logic (benchmarks/browser_check.py), without a browser.

The check must only pass when the slider really changes the groups between two values
strictly inside (0, 1): it parses the counts out of the viewer's summary line (not the
line itself, which also prints theta), types thresholds chosen from the part's scores,
and counts every page request that leaves the machine.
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


def test_interior_thetas_are_the_middle_and_the_most_visible_change(bc):
    graded = _scores({(0, 1): 0.97, (2, 3): 0.80, (4, 5): 0.60, (6, 7): 0.30}, 8)
    first, second = bc.pick_interior_thetas(graded)
    # from 0.50: 0.61 drops (4, 5) and 0.30 adds (6, 7) (two faces recoloured each); 0.81 drops
    # (2, 3) and (4, 5) (four faces), the nearest of the values that recolour most
    assert first == pytest.approx(0.50) and second == pytest.approx(0.81)
    assert bc.recoloured_faces(graded, first, 0.61) == 2 and bc.recoloured_faces(graded, first, second) == 4
    assert bc.counts_at(graded, first) == [3, 3, 0] and bc.counts_at(graded, second) == [1, 1, 0]
    assert 0.05 <= second <= 0.95


def test_interior_thetas_refuse_a_confident_part(bc):
    # every score near 0 or 1: nothing between 0.05 and 0.95 moves a pair, so the check must fail
    confident = _scores({(0, 1): 0.9995, (2, 3): 0.9991, (0, 2): 0.0004}, 4)
    with pytest.raises(RuntimeError, match="no slider value in"):
        bc.pick_interior_thetas(confident)


def test_external_requests_are_those_that_leave_the_machine(bc):
    assert not bc.external("http://127.0.0.1:8888/lab/api/kernels?token=x")
    assert not bc.external("ws://localhost:41234/ws")
    assert not bc.external("data:image/png;base64,AAAA") and not bc.external("blob:http://127.0.0.1/abc")
    assert bc.external("https://gitlab.kitware.com/api/v4/projects/13/packages/generic/vtk-wasm32-emscripten/x.tar.gz")
    assert bc.external("https://cdn.jsdelivr.net/npm/@mdi/font/css/materialdesignicons.min.css")


def test_the_notebook_names_its_real_part(bc):
    real = bc.notebook_real_part()
    assert real and (Path(bc.REPO) / "data" / "realbench" / f"{real}.json").exists()
