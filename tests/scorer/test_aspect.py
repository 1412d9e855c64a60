"""The aspect inputs (``ScorerConfig.use_aspect``, ``use_patch``): face and patch widths, pair aspect, widening."""

from dataclasses import replace

import numpy as np
import pytest
import torch

from midsurf_lib.errors import MidSurfError
from midsurf_lib.features.bundle import CRIT_DIST, PairFeatures
from midsurf_lib.features.shape import face_widths, patch_widths
from midsurf_lib.scorer import MidSurfNet, ScorerConfig, ScorerInput, pair_aspect, widen_state
from midsurf_lib.train import synthetic_model

CFG = ScorerConfig(node_attr_dim=8)
ASPECT = replace(CFG, use_aspect=True)


def _features(n=9, seed=0) -> PairFeatures:
    f, _ = synthetic_model(n, seed=seed)
    rng = np.random.default_rng(seed)
    w = rng.uniform(0.5, 40.0, n).astype(np.float32)
    return replace(f, face_width=w, patch_width=w * rng.uniform(1.0, 3.0, n).astype(np.float32))


def test_face_width_of_a_strip_and_a_plate():
    class Faces:
        area = np.array([100.0 * 2.0, 100.0 * 80.0])  # a 100 x 2 strip, a 100 x 80 plate
        outer_length = np.array([204.0, 360.0])
        inner_length = np.array([0.0, 0.0])

    w = face_widths(Faces)
    assert w[0] == pytest.approx(400.0 / 204.0)  # about the strip's 2 mm
    assert w[1] == pytest.approx(16000.0 / 360.0)


def test_pair_aspect_separates_a_ledge_from_a_wall():
    f = _features()
    a = pair_aspect(f)
    assert a.shape == (f.n_pairs, 2)
    assert np.all((a >= 0) & (a < 1)) and np.all(a[:, 0] >= a[:, 1] - 1e-12)
    i, j = f.pair_index.T
    d = f.criteria[:, CRIT_DIST].astype(float) * f.diag
    w = f.face_width.astype(float)
    lo = np.minimum(w[i], w[j])
    np.testing.assert_allclose(a[:, 0], d / (d + lo), rtol=1e-6)
    # a 1.5 mm pair across a 1 mm ledge is "thicker than wide", a 2 mm wall of 40 mm faces is not
    ledge = replace(f, face_width=np.full(f.n_faces, 1.0, np.float32))
    wall = replace(f, face_width=np.full(f.n_faces, 40.0, np.float32))
    assert np.all(pair_aspect(ledge)[:, 0] > pair_aspect(wall)[:, 0])


def test_bundle_round_trip_and_bad_widths(tmp_path):
    f = _features()
    g = PairFeatures.load(f.save(tmp_path / "f.npz"))
    np.testing.assert_array_equal(g.face_width, f.face_width)
    np.testing.assert_array_equal(g.patch_width, f.patch_width)
    with pytest.raises(MidSurfError, match="patch_width"):
        replace(f, patch_width=np.ones(f.n_faces - 1, np.float32))
    with pytest.raises(MidSurfError, match="face_width"):
        replace(f, face_width=np.ones(f.n_faces + 1, np.float32))
    with pytest.raises(MidSurfError, match="negative"):
        replace(f, face_width=-np.ones(f.n_faces, np.float32))
    bad = f.face_width.copy()
    bad[2] = np.nan
    with pytest.raises(MidSurfError, match="NaN"):
        replace(f, face_width=bad)


def test_aspect_scorer_needs_widths():
    f, _ = synthetic_model(7, seed=1)  # feature version 1: no widths
    assert ScorerInput.from_features(f).aspect is None
    with pytest.raises(MidSurfError, match="face widths"):
        MidSurfNet(ASPECT)(f)
    MidSurfNet(CFG)(f)  # the paper's scorer does not need them


def test_widened_weights_score_exactly_as_before_and_then_use_the_aspect():
    f = _features(11, seed=2)
    torch.manual_seed(0)
    old = MidSurfNet(CFG)
    with torch.no_grad():  # move off the special initialisation so every head matters
        for p in old.parameters():
            p.add_(0.3 * torch.randn(p.shape))
    new = MidSurfNet(ASPECT)
    new.load_state_dict(widen_state(old.state_dict(), new))
    old.eval(), new.eval()
    with torch.no_grad():
        a, b = old(f), new(f)
        assert torch.equal(a.s, b.s) and torch.equal(a.omega, b.omega)
        new.crit_mlp[0].weight[:, -2:].normal_()  # the aspect columns now change the criterion
        c = new(f)
    assert not torch.allclose(c.b, a.b)
    assert new.gate_mlp[0].weight.shape[1] == ASPECT.gate_in_dim == CFG.gate_in_dim + 2


def test_widen_state_refuses_what_it_cannot_widen():
    small, wide = MidSurfNet(CFG), MidSurfNet(ASPECT)
    with pytest.raises(MidSurfError, match="shape"):
        widen_state(wide.state_dict(), small)  # narrowing
    state = small.state_dict()
    state.pop(next(iter(state)))
    with pytest.raises(MidSurfError, match="different tensors"):
        widen_state(state, wide)


def test_train_init_widens_a_checkpoint_without_aspect(tmp_path):
    from midsurf_lib.checkpoint import save_checkpoint
    from midsurf_lib.cli.training import _init_state

    torch.manual_seed(0)
    net = MidSurfNet(CFG)
    path = save_checkpoint(tmp_path / "paper.pt", net, 0.5, tuple(f"attr{k}" for k in range(8)))
    state = _init_state(path, ASPECT)
    assert state["crit_mlp.0.weight"].shape[1] == 6
    assert torch.equal(state["crit_mlp.0.weight"][:, :4], net.state_dict()["crit_mlp.0.weight"])
    assert not state["crit_mlp.0.weight"][:, 4:].any()
    with pytest.raises(MidSurfError, match="another scorer config"):
        _init_state(path, replace(ASPECT, token_dim=32))


def test_hop_distance_variant_widens_and_reads_eta():
    f = _features(10, seed=3)
    cfg = replace(ASPECT, use_hops=True)
    torch.manual_seed(0)
    old = MidSurfNet(CFG)
    new = MidSurfNet(cfg)
    new.load_state_dict(widen_state(old.state_dict(), new))
    assert new.crit_mlp[0].weight.shape[1] == 7 and cfg.gate_in_dim == CFG.gate_in_dim + 3
    with torch.no_grad():
        assert torch.equal(old(f).s, new(f).s)
        new.crit_mlp[0].weight[:, -1:].fill_(1.0)  # the hop-distance column
        base = new(f).b
        g = replace(f, eta=f.eta.copy())
        g.eta[:, 0] = 1.0 - g.eta[:, 0]  # other hop distances, same everything else
        assert not torch.allclose(new(g).b, base)


def test_patch_width_joins_faces_across_tangent_edges(parts):
    from midsurf_lib.brep import CONVEXITY, model_from_shape

    m = model_from_shape(parts["filleted_housing"], "housing")
    pw, fw = patch_widths(m), face_widths(m)
    e = np.asarray(m.adj_edges).reshape(-1, 2)
    smooth = e[np.asarray(m.adj_convexity).reshape(-1) == CONVEXITY["smooth"]]
    assert len(smooth) >= 16  # 4 fillets tangent to two sides each, outside and inside
    np.testing.assert_allclose(pw[smooth[:, 0]], pw[smooth[:, 1]])  # one patch, one width
    joined = np.unique(smooth)
    assert np.all(pw[joined] > fw[joined])  # the fillet strips and the sides get the ring's width
    alone = np.setdiff1d(np.arange(m.n_faces), joined)
    assert len(alone) >= 2  # the floor's two skins and the rim
    np.testing.assert_allclose(pw[alone], fw[alone])
    # the outer ring is about 30 mm tall (its area over one loop length): the patch width says so
    assert pw[joined].max() == pytest.approx(30.0, rel=0.02)


def test_patch_scorer_reads_the_patch_aspect_and_needs_it():
    f = _features(10, seed=4)
    a, p = pair_aspect(f), pair_aspect(f, "patch_width")
    assert p.shape == a.shape and np.all(p <= a + 1e-7)  # patches are at least as wide as their faces
    with pytest.raises(MidSurfError, match="widths must be"):
        pair_aspect(f, "width")
    cfg = replace(ASPECT, use_hops=True, use_patch=True)
    assert cfg.crit_in_dim == 4 + 5 and cfg.gate_in_dim == CFG.gate_in_dim + 5
    torch.manual_seed(0)
    old = MidSurfNet(replace(ASPECT, use_hops=True))
    new = MidSurfNet(cfg)
    new.load_state_dict(widen_state(old.state_dict(), new))
    with torch.no_grad():
        assert torch.equal(old(f).s, new(f).s)  # the patch columns come last and start at zero
        new.crit_mlp[0].weight[:, -2:].fill_(1.0)
        base = new(f).b
        g = replace(f, patch_width=f.patch_width * 4.0)  # wider patches, same faces
        assert not torch.allclose(new(g).b, base)
    with pytest.raises(MidSurfError, match="smooth-patch widths"):
        new(replace(f, patch_width=None))
