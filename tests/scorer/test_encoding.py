"""The piecewise-linear criterion encoding (``ScorerConfig.crit_bins``)."""

from dataclasses import replace

import numpy as np
import pytest
import torch

from midsurf_lib.errors import MidSurfError
from midsurf_lib.metrics import pair_labels
from midsurf_lib.scorer import MidSurfNet, ScorerConfig
from midsurf_lib.scorer.layers import PiecewiseLinearEncoding
from midsurf_lib.train import TrainConfig, fit, synthetic_model

CFG = ScorerConfig(node_attr_dim=8, topology_stream=False, crit_bins=8)


def test_ramps_between_edges_and_steps_at_equal_edges():
    enc = PiecewiseLinearEncoding(2, 4)
    with torch.no_grad():
        enc.edges[1] = torch.tensor([-1.0, -1.0, -1.0, 0.0, 1.0])  # two equal bins: a step at -1
    x = torch.tensor([[0.0, -1.0], [0.3, -0.9], [1.0, 0.5], [-0.5, 2.0]])
    e = enc(x).view(4, 2, 4)
    assert e.min() >= 0 and e.max() <= 1
    torch.testing.assert_close(e[1, 0], torch.tensor([1.0, 0.2, 0.0, 0.0]))  # 0.3 on [0, .25, .5, .75, 1]
    torch.testing.assert_close(e[2, 0], torch.ones(4))
    assert not e[3, 0].any()  # below the first edge
    assert not e[0, 1].any()  # exactly at the step: not past it
    torch.testing.assert_close(e[1, 1], torch.tensor([1.0, 1.0, 0.1, 0.0]))
    torch.testing.assert_close(e[2, 1], torch.tensor([1.0, 1.0, 1.0, 0.5]))


def test_fit_puts_edges_at_weighted_quantiles():
    enc = PiecewiseLinearEncoding(1, 4)
    x = torch.arange(100, dtype=torch.float32)[:, None]
    enc.fit(x)
    e = enc.edges[0].tolist()
    assert e[0] == 0 and e[-1] == 99 and e == sorted(e)
    assert e[2] == pytest.approx(49, abs=1)
    w = torch.ones(100)
    w[90:] = 100.0  # most of the weight on the last ten values: the edges crowd there
    enc.fit(x, w)
    assert enc.edges[0, 1] >= 90
    for bad, match in ((torch.ones(5, 2), r"\[P > 0, 1\]"), (torch.tensor([[float("nan")]]), "non-finite")):
        with pytest.raises(MidSurfError, match=match):
            enc.fit(bad)


def test_config_checks_and_the_paper_default():
    assert ScorerConfig().crit_bins == 0 and ScorerConfig().crit_in_dim == 4
    assert replace(CFG, use_aspect=True, use_hops=True).crit_in_dim == 7 * 8
    assert not hasattr(MidSurfNet(ScorerConfig(node_attr_dim=8)), "crit_encoder")
    with pytest.raises(MidSurfError, match="crit_bins"):
        ScorerConfig(crit_bins=1)
    with pytest.raises(MidSurfError, match="crit_bins"):
        ScorerConfig(crit_bins=-2)


def test_training_fits_the_edges_and_a_checkpoint_keeps_them(tmp_path):
    from midsurf_lib.checkpoint import load_checkpoint, save_checkpoint

    models = [synthetic_model(9 + k, seed=k) for k in range(4)]
    untrained = MidSurfNet(CFG).crit_encoder.edges.clone()
    res = fit(models[:3], models[3:], CFG, TrainConfig(epochs=1, progress=False, num_threads=1))
    edges = res.model.crit_encoder.edges
    assert not torch.equal(edges, untrained)
    c = torch.cat([torch.as_tensor(f.criteria) for f, _ in models[:3]])
    torch.testing.assert_close(edges[:, 0], c.min(0).values)  # first and last edges span the data
    torch.testing.assert_close(edges[:, -1], c.max(0).values)
    path = save_checkpoint(tmp_path / "ple.pt", res.model, 0.5, tuple(f"attr{k}" for k in range(8)))
    ck = load_checkpoint(path)
    assert ck.config.crit_bins == 8
    assert torch.equal(ck.model.crit_encoder.edges, edges)
    f = models[3][0]
    with torch.no_grad():
        assert torch.equal(ck.model(f).s, res.model(f).s)


def test_fit_encoding_weights_each_model_equally():
    a, ra = synthetic_model(8, seed=1)
    b, rb = synthetic_model(30, seed=2)  # 435 pairs against 28: unweighted, b would set the edges
    net = MidSurfNet(CFG)
    labels = [torch.as_tensor(pair_labels(r, f.n_faces)) for f, r in ((a, ra), (b, rb))]
    net.fit_encoding([a, b], labels)
    both = net.crit_encoder.edges.clone()
    net.fit_encoding([b], labels[1:])
    assert not torch.equal(both, net.crit_encoder.edges)
    ref = PiecewiseLinearEncoding(4, CFG.crit_bins)  # per-model balanced weights, written out
    w = []
    for y in labels:
        y = y.numpy()
        w.append(np.where(y, 0.5 / y.sum(), 0.5 / (~y).sum()))
    w = np.concatenate(w)
    ref.fit(torch.cat([torch.as_tensor(a.criteria), torch.as_tensor(b.criteria)]), torch.as_tensor(w))
    assert torch.equal(ref.edges, both)


def test_train_command_ships_the_real_variant_recipe(tmp_path, capsys):
    """``midsurf train --bins T --no-shape`` on the samples: the shipped checkpoint holds the
    config and the fitted edges, and scores with them after loading."""
    from conftest import SAMPLES

    from midsurf_lib.checkpoint import load_checkpoint
    from midsurf_lib.cli import main

    if not (SAMPLES / "split.json").exists():
        pytest.skip("data/samples absent")
    ship = tmp_path / "v.pt"
    rc = main(["train", "--data", str(SAMPLES), "--out", str(tmp_path / "run"), "--cache", str(tmp_path / "cache"),
               "--ablation", "Geometry Stream Only", "--aspect", "--hops", "--patch", "--bins", "4", "--no-shape",
               "--crit-hidden", "16", "8", "--epochs", "1", "--threads", "1", "--seed", "5", "--ship", str(ship)])  # fmt: skip
    ck = load_checkpoint(ship)
    assert rc == 0 and ck.config.crit_bins == 4 and not ck.config.use_shape and not ck.config.topology_stream
    assert ck.config.use_patch and ck.model.crit_encoder.edges.shape == (9, 5)  # 4 criteria + 2 + 1 + 2 columns
    assert ck.config.crit_hidden == (16, 8) and ck.model.crit_mlp[0].weight.shape == (16, 9 * 4)
    assert not torch.equal(ck.model.crit_encoder.edges, PiecewiseLinearEncoding(9, 4).edges)
    # the shipped JSON keeps the run's training settings and best epoch
    assert ck.meta["train_config"]["seed"] == 5 and ck.meta["epoch"] == 1 and ck.meta["epochs_completed"] == 1
    capsys.readouterr()
    rc = main(["train", "--data", str(SAMPLES), "--out", str(tmp_path / "run2"), "--cache", str(tmp_path / "cache"),
               "--bins", "1", "--epochs", "1"])  # fmt: skip
    assert rc != 0 and "crit_bins must be 0 (raw inputs) or >= 2, got 1" in capsys.readouterr().err
