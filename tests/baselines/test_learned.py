"""Learned baselines: they learn a learnable synthetic task, keep symmetry, and fail clearly."""

from __future__ import annotations

import numpy as np
import pytest

from midsurf_lib.baselines.learned import (
    HANDCRAFTED_NAMES,
    LearnedConfig,
    MLPBaseline,
    UVNetPairBaseline,
    XGBoostBaseline,
    XGBoostConfig,
    handcrafted,
    uv_face_grids,
)
from midsurf_lib.errors import MidSurfError
from midsurf_lib.metrics import pair_labels
from midsurf_lib.train import synthetic_dataset


@pytest.fixture(scope="module")
def data():
    return synthetic_dataset(24, faces=(8, 24), seed=3), synthetic_dataset(8, faces=(8, 24), seed=4)


def _test_f1(baseline, items):
    """Pooled F1 of a fitted baseline at its validation-selected threshold."""
    probs = np.concatenate([baseline.score(f)[np.triu_indices(f.n_faces, 1)] for f, _ in items])
    labels = np.concatenate([pair_labels(r, f.n_faces) for f, r in items])
    pred = probs >= baseline.theta
    tp = (pred & labels).sum()
    return 2 * tp / max(1, pred.sum() + labels.sum())


def test_handcrafted_columns(data):
    f, _ = data[0][0]
    X = handcrafted(f)
    assert X.shape == (f.n_pairs, 18) == (f.n_pairs, len(HANDCRAFTED_NAMES))
    np.testing.assert_array_equal(X[:, :4], f.criteria)


def test_xgboost_learns_and_scores_symmetrically(data):
    train, val = data
    xgb = XGBoostBaseline(XGBoostConfig(n_estimators=40, max_depth=4)).fit(train, val)
    assert 0 < xgb.theta < 1 and xgb.val_metrics["ap"] > 0.8
    P = xgb.score(train[0][0])
    np.testing.assert_array_equal(P, P.T)
    assert np.all(np.diag(P) == 0)
    assert _test_f1(xgb, val) > 0.8


def test_xgboost_on_other_pair_columns(data):
    """``design`` swaps the pair columns; the column names do not change the trees."""
    train, val = data
    cfg = XGBoostConfig(n_estimators=20, max_depth=3)
    named = XGBoostBaseline(cfg).fit(train, val)
    unnamed = XGBoostBaseline(cfg, feature_names=None).fit(train, val)
    f = val[0][0]
    np.testing.assert_array_equal(named.score(f), unnamed.score(f))
    crit = XGBoostBaseline(cfg, design=lambda g: g.criteria, feature_names=None).fit(train, val)
    assert crit.booster.num_features() == 4 and named.booster.num_features() == 18
    assert not np.array_equal(crit.score(f), named.score(f))
    assert _test_f1(crit, val) > 0.7  # the synthetic labels live in the criteria


def test_mlp_learns_with_balanced_loss(data):
    train, val = data
    mlp = MLPBaseline(LearnedConfig(epochs=8, lr=3e-3)).fit(train, val)
    assert len(mlp.history) == 8
    assert mlp.val_metrics == max(mlp.history, key=lambda m: (m["ap"], m["f1"], m["precision"]))
    assert _test_f1(mlp, val) > 0.7


def test_uvnet_pair_head_is_symmetric_and_trains(cq):
    from midsurf_lib.brep import model_from_shape
    from midsurf_lib.train import synthetic_model

    model = model_from_shape(cq.Workplane().box(40, 30, 2), "plate")
    grids = uv_face_grids(model)
    assert grids.shape == (6, 7, 10, 10) and np.isfinite(grids).all()
    feats, _ = synthetic_model(6, seed=1)
    rel = np.array([[4, 5]])
    base = UVNetPairBaseline(LearnedConfig(epochs=3, lr=1e-3))
    base.fit([(feats, rel)], [(feats, rel)], [grids], [grids])
    P = base.score(feats, grids)
    np.testing.assert_allclose(P, P.T)
    assert len(base.history) == 3
    with pytest.raises(MidSurfError, match="UV grids for"):
        base.score(feats, grids[:3])


def test_bad_items_are_rejected(data):
    with pytest.raises(MidSurfError, match="expected \\(PairFeatures, relations\\)"):
        XGBoostBaseline().fit([("not features", [])], data[1])
    with pytest.raises(MidSurfError, match="not fitted"):
        MLPBaseline().score(data[1][0][0])
