"""Metrics: exact threshold sweep and AP against brute force, pooling, groups, breakdowns."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from midsurf_lib.compose import compose
from midsurf_lib.errors import MidSurfError
from midsurf_lib.metrics import (
    PRF,
    ModelRecord,
    average_precision,
    best_threshold,
    breakdown,
    completion_rates,
    group_metrics,
    macro_average_precision,
    markdown_table,
    model_record,
    pair_labels,
    pair_prf,
    pooled_prf,
    summarize,
)

# scores from a small grid so that ties are frequent
scores_labels = st.integers(1, 40).flatmap(
    lambda n: st.tuples(
        st.lists(st.sampled_from([0.0, 0.1, 0.25, 0.5, 0.5000001, 0.75, 0.9, 1.0]), min_size=n, max_size=n),
        st.lists(st.booleans(), min_size=n, max_size=n),
    )
)


def _brute_threshold(s, y):
    s, y = np.asarray(s, float), np.asarray(y, bool)
    best = None
    for theta in np.unique(s):
        pred = s >= theta
        tp = int((pred & y).sum())
        prec = tp / pred.sum()
        rec = tp / y.sum()
        f1 = 2 * tp / (pred.sum() + y.sum())
        cand = (f1, prec, theta, rec)
        if best is None or cand[:2] > best[:2]:
            best = cand
    return best


@settings(max_examples=300, deadline=None)
@given(scores_labels)
def test_best_threshold_matches_brute_force(sl):
    s, y = sl
    if not any(y):
        r = best_threshold(s, y)
        assert r.f1 == 0 and not np.any(np.asarray(s) >= r.theta)
        return
    f1, prec, theta, rec = _brute_threshold(s, y)
    r = best_threshold(s, y)
    assert r.theta == theta
    assert r.f1 == pytest.approx(f1) and r.precision == pytest.approx(prec) and r.recall == pytest.approx(rec)
    # the reported rates are those of the rule p >= theta
    pred = np.asarray(s) >= r.theta
    c = pair_prf(pred, y)
    assert c.f1 == pytest.approx(r.f1) and c.precision == pytest.approx(r.precision)


def test_best_threshold_tie_break_prefers_precision():
    # cut at 0.9: P=1, R=1/3, F1=0.5; cut at 0.2: P=3/9, R=1, F1=0.5 -> precision decides
    s = [0.9] + [0.2] * 8
    y = [1, 1, 1] + [0] * 6
    r = best_threshold(s, y)
    assert r.f1 == pytest.approx(0.5) and r.theta == 0.9 and r.precision == 1.0


def test_best_threshold_errors():
    with pytest.raises(MidSurfError):
        best_threshold([], [])
    with pytest.raises(MidSurfError):
        best_threshold([0.1, np.nan], [0, 1])


def _brute_ap(s, y):
    s, y = np.asarray(s, float), np.asarray(y, bool)
    ap, prev_r = 0.0, 0.0
    for theta in np.unique(s)[::-1]:
        pred = s >= theta
        tp = (pred & y).sum()
        r = tp / y.sum()
        ap += (r - prev_r) * tp / pred.sum()
        prev_r = r
    return ap


@settings(max_examples=200, deadline=None)
@given(scores_labels)
def test_average_precision_matches_definition(sl):
    s, y = sl
    ap = average_precision(s, y)
    if not any(y):
        assert np.isnan(ap)
    else:
        assert ap == pytest.approx(_brute_ap(s, y))
        assert 0 < ap <= 1
        # threshold-free: invariant to a strictly increasing transform
        assert average_precision(np.exp(3 * np.asarray(s)), y) == pytest.approx(ap)


def test_average_precision_perfect_and_macro_skip():
    assert average_precision([0.9, 0.8, 0.2, 0.1], [1, 1, 0, 0]) == 1.0
    mean, used, skipped = macro_average_precision([([0.9, 0.1], [1, 0]), ([0.3, 0.2], [0, 0]), ([0.1, 0.9], [1, 0])])
    assert (used, skipped) == (2, 1)
    assert mean == pytest.approx((1.0 + 0.5) / 2)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.tuples(st.lists(st.booleans(), min_size=1, max_size=8)), min_size=1, max_size=6), st.randoms())
def test_pooled_prf_is_micro_and_order_free(models, rnd):
    data = []
    for (lab,) in models:
        pred = [rnd.random() < 0.5 for _ in lab]
        data.append((pred, lab))
    total = pooled_prf(data)
    all_pred = np.concatenate([np.asarray(p, bool) for p, _ in data])
    all_lab = np.concatenate([np.asarray(y, bool) for _, y in data])
    assert total == pair_prf(all_pred, all_lab)
    rnd.shuffle(data)
    assert pooled_prf(data) == total


def test_prf_conventions():
    assert PRF(0, 0, 0).f1 == 0 and PRF(0, 0, 3).precision == 0 and PRF(0, 2, 0).recall == 0
    assert np.isnan(PRF(0, 2, 0).fp_gt) and PRF(2, 1, 2).fp_gt == 0.25


def test_pair_labels_positions():
    lab = pair_labels([(0, 1), (3, 2)], 4)
    iu = list(zip(*np.triu_indices(4, 1)))
    assert [iu[k] for k in np.nonzero(lab)[0]] == [(0, 1), (2, 3)]
    with pytest.raises(MidSurfError):
        pair_labels([(0, 4)], 4)


# ----------------------------------------------------------------------- groups


def test_group_metrics_exact_and_sides():
    ref = compose([(0, 1), (0, 2), (5, 6)])
    assert group_metrics(compose([(1, 0), (2, 0), (6, 5)]), ref)["completed"]
    # a different witness graph of the same groups still completes
    ref2 = compose([(0, 1), (2, 3), (0, 3)])
    assert group_metrics(compose([(0, 1), (2, 1), (2, 3)]), ref2)["completed"]
    # a missing relation splits nothing here but drops a group
    g = group_metrics(compose([(0, 1), (0, 2)]), ref)
    assert not g["completed"] and g["matched"] == 1 and g["group_precision"] == 1.0 and g["group_recall"] == 0.5
    # a non-bipartite component is never completed
    bad = compose([(0, 1), (0, 2), (1, 2), (5, 6)])
    g = group_metrics(bad, ref)
    assert not g["completed"] and g["n_non_bipartite"] == 1 and g["matched"] == 1


@settings(max_examples=50, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 9), st.integers(0, 9)), max_size=12), st.randoms())
def test_group_metrics_order_free(edges, rnd):
    edges = [(a, b) for a, b in edges if a != b]
    ref = compose(edges)
    shuffled = [(b, a) if rnd.random() < 0.5 else (a, b) for a, b in edges]
    rnd.shuffle(shuffled)
    g = group_metrics(compose(shuffled), ref)
    assert g["completed"] == ref.is_valid
    assert g["matched"] == len(ref.groups)


def _rec(kind, n, completed, tp=1, fp=0, fn=0, name="m"):
    return ModelRecord(name, kind, n, tp + fn, PRF(tp, fp, fn), 1.0, completed, 0, 0, 0)


def test_completion_rates_multiwall_in_variable():
    recs = [_rec("constant", 10, True), _rec("variable", 10, False), _rec("multi-wall", 10, True),
            _rec("multi-wall", 10, False)]  # fmt: skip
    cr = completion_rates(recs)
    assert cr["constant"] == (1, 1, 1.0)
    assert cr["variable"] == (1, 3, pytest.approx(1 / 3))
    assert cr["multi-wall"] == (1, 2, 0.5)
    assert cr["all"] == (2, 4, 0.5)


def test_breakdown_bins_and_boundaries():
    recs = [_rec("constant", n, True, tp=2, fp=1, fn=1) for n in (3, 20, 21, 49, 50, 199, 200, 250)]
    recs.append(_rec("constant", 251, False))
    rows = breakdown(recs, "faces")
    counts = {r["bin"]: r["models"] for r in rows}
    assert counts == {"[3, 21)": 2, "[21, 50)": 2, "[50, 100)": 1, "[100, 150)": 0, "[150, 200)": 1,
                      "[200, 250]": 2, "outside": 1}  # fmt: skip
    first = rows[0]
    assert first["precision"] == pytest.approx(2 / 3) and first["fp_gt"] == pytest.approx(2 / 6)
    dens = breakdown(recs, "density")
    assert sum(r["models"] for r in dens) == len(recs)
    assert np.isnan(rows[3]["f1"]) and np.isnan(rows[3]["completion"])  # empty bin


def test_model_record_and_summary():
    n = 5
    rel = np.array([[0, 1], [2, 3]])
    lab = pair_labels(rel, n)
    probs = np.where(lab, 0.9, 0.1)
    r = model_record("a", "variable", n, probs, rel, theta=0.5)
    assert r.completed and r.prf == PRF(2, 0, 0) and r.ap == 1.0
    assert r.density == pytest.approx(100 * 2 / 10)
    probs2 = probs.copy()
    probs2[np.nonzero(~lab)[0][0]] = 0.95  # pair (0, 2): an extra bridge makes 0-1-2-3 one component
    r2 = model_record("b", "multi-wall", n, probs2, rel, theta=0.5)
    assert not r2.completed and r2.prf.fp == 1
    s = summarize([r, r2])
    assert s["tp"] == 4 and s["fp"] == 1 and s["completion"]["variable"] == (1, 2, 0.5)
    with pytest.raises(MidSurfError):
        model_record("c", "thin", n, probs, rel, 0.5)


def test_markdown_table():
    text = markdown_table([{"bin": "[3, 21)", "f1": 0.5, "x": float("nan"), "cr": (1, 2, 0.5)}])
    lines = text.splitlines()
    assert lines[0] == "| bin | f1 | x | cr |"
    assert lines[2] == "| [3, 21) | 0.5000 | - | 50.00% (1/2) |"
    assert markdown_table([]) == ""
