"""The ray-gauge inputs (feature version 4, ``ScorerConfig.use_gauge``)."""

from dataclasses import replace

import numpy as np
import pytest
import torch

from midsurf_lib.brep import model_from_shape
from midsurf_lib.errors import MidSurfError
from midsurf_lib.features import FeatureConfig, compute_features
from midsurf_lib.features.bundle import CRIT_DIST, PairFeatures
from midsurf_lib.scorer import MidSurfNet, ScorerConfig, ScorerInput, pair_gauge, widen_state
from midsurf_lib.train import synthetic_model

FAST = FeatureConfig(rays_per_face=256)
BASE = ScorerConfig(node_attr_dim=8, use_aspect=True, use_hops=True, use_patch=True)


@pytest.fixture(scope="module")
def feats(parts):
    out = {}
    for name in ("plate", "shelled_box", "filleted_housing"):
        m = model_from_shape(parts[name], name=name)
        out[name] = (m, compute_features(m, FAST))
    return out


def _pair(f, a, b):
    a, b = min(a, b), max(a, b)
    return int(np.flatnonzero((f.pair_index[:, 0] == a) & (f.pair_index[:, 1] == b))[0])


def test_plate_skins_are_covered_and_two_mm_apart(feats):
    m, f = feats["plate"]
    assert f.gauge.shape == (f.n_pairs, 3)
    big = np.argsort(m.area)[-2:]
    k = _pair(f, *big)
    fmin, fmax, t = f.gauge[k]
    assert fmin == pytest.approx(1.0, abs=1e-3) and fmax == pytest.approx(1.0, abs=1e-3)
    assert t * f.diag == pytest.approx(2.0, rel=1e-3)
    # the two 100 x 2 end faces see each other through 100 mm of material
    ends = np.flatnonzero(np.isclose(np.abs(m.centroid[:, 0]), 50.0))
    assert f.gauge[_pair(f, *ends), 2] * f.diag == pytest.approx(100.0, rel=1e-3)


def test_gauge_measures_through_the_material_not_the_closest_points(feats):
    for m, f in feats.values():
        t, d = f.gauge[:, 2].astype(float), f.criteria[:, CRIT_DIST].astype(float)
        assert np.all(t >= d - 1e-3 * d.max())  # a ray path is never shorter than the closest distance
        none = f.gauge[:, 1] == 0
        np.testing.assert_array_equal(f.gauge[none, 2], f.criteria[none, CRIT_DIST])  # no opposing ray: t = d
        assert np.all((f.gauge[:, :2] >= 0) & (f.gauge[:, :2] <= 1)) and np.all(f.gauge[:, 0] <= f.gauge[:, 1])


def test_concentric_fillets_are_one_wall_and_perpendicular_walls_are_not(feats):
    m, f = feats["filleted_housing"]
    cyl = np.flatnonzero(np.asarray(m.surface_type) == 1)
    radius_of = {c: float(np.linalg.norm(m.centroid[c, :2] - np.sign(m.centroid[c, :2]) * [32.0, 22.0])) for c in cyl}
    outer = [c for c in cyl if radius_of[c] > 6.5]
    inner = [c for c in cyl if radius_of[c] <= 6.5]
    assert len(outer) == 4 and len(inner) == 4
    for o in outer:
        k = max((_pair(f, o, i) for i in inner), key=lambda k: f.gauge[k, 1])
        assert f.gauge[k, 1] > 0.9 and f.gauge[k, 2] * f.diag == pytest.approx(2.0, rel=0.02)
    m, f = feats["shelled_box"]
    bottom = int(np.argmin(m.centroid[:, 2]))
    side_inner = [k for k in range(m.n_faces) if abs(m.sample_normals[k, 0, 2]) < 1e-6 and abs(m.centroid[k, 2]) < 19]
    for s in side_inner:  # a side wall's inner skin is perpendicular to the outer bottom: nothing opposes
        assert f.gauge[_pair(f, bottom, s), 1] == 0


def test_bundle_round_trip_and_bad_gauge(tmp_path, feats):
    _, f = feats["plate"]
    g = PairFeatures.load(f.save(tmp_path / "f.npz"))
    np.testing.assert_array_equal(g.gauge, f.gauge)
    with pytest.raises(MidSurfError, match="gauge"):
        replace(f, gauge=f.gauge[:-1])
    bad = f.gauge.copy()
    bad[0, 2] = np.nan
    with pytest.raises(MidSurfError, match="NaN"):
        replace(f, gauge=bad)


def _synthetic(n=9, seed=0):
    f, _ = synthetic_model(n, seed=seed)
    rng = np.random.default_rng(seed)
    w = rng.uniform(0.5, 40.0, n).astype(np.float32)
    g = np.stack([rng.uniform(0, 0.5, f.n_pairs), rng.uniform(0.5, 1, f.n_pairs), rng.uniform(0.01, 0.2, f.n_pairs)], 1)
    return replace(f, face_width=w, patch_width=2 * w, gauge=g.astype(np.float32))


def test_gauge_scorer_widens_exactly_and_needs_the_gauge():
    f = _synthetic()
    cols = pair_gauge(f)
    assert cols.shape == (f.n_pairs, 7) and np.all(cols[:, 3] >= cols[:, 4]) and np.all(cols[:, 3] >= cols[:, 5])
    cfg = replace(BASE, use_gauge=True)
    assert cfg.crit_in_dim == BASE.crit_in_dim + 7 and cfg.gate_in_dim == BASE.gate_in_dim + 7
    torch.manual_seed(0)
    old, new = MidSurfNet(BASE), MidSurfNet(cfg)
    new.load_state_dict(widen_state(old.state_dict(), new))
    with torch.no_grad():
        assert torch.equal(old(f).s, new(f).s)  # the gauge columns come last and start at zero
        new.crit_mlp[0].weight[:, -7:].fill_(1.0)
        base = new(f).b
        thicker = replace(f, gauge=f.gauge * np.array([1, 1, 3], np.float32))
        assert not torch.allclose(new(thicker).b, base)
    assert ScorerInput.from_features(replace(f, gauge=None)).gauge is None
    with pytest.raises(MidSurfError, match="ray gauge"):
        new(replace(f, gauge=None))
    old(replace(f, gauge=None))  # a scorer without the gauge does not need it
