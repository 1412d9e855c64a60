"""Training protocol (loss, determinism, resumability, selection) and checkpoint files."""

import csv
import io
import pickle
from dataclasses import replace

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from hypothesis import given, settings
from hypothesis import strategies as st

from midsurf_lib.checkpoint import load_checkpoint, save_checkpoint
from midsurf_lib.errors import MidSurfError
from midsurf_lib.scorer import ABLATIONS, MidSurfNet, ScorerConfig, ScorerOutput
from midsurf_lib.train import (
    LOG_COLUMNS,
    TrainConfig,
    _rank_key,
    balanced_loss,
    evaluate,
    fit,
    synthetic_dataset,
    total_loss,
)

FAST = TrainConfig(epochs=4, lr=3e-3, progress=False, num_threads=1)


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    prev = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(prev)


@pytest.fixture(scope="module")
def data():
    return synthetic_dataset(5, faces=(5, 12), seed=1), synthetic_dataset(3, faces=(5, 12), seed=2)


def _same_state(a, b):
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def _strip_time(history):
    return [{k: v for k, v in row.items() if k != "time_s"} for row in history]


# ------------------------------------------------------------------------------ loss


def test_balanced_loss_formula_and_reductions():
    x = torch.tensor([2.0, -1.0, 0.5, 3.0, -2.0])
    y = torch.tensor([1, 0, 0, 1, 0], dtype=torch.bool)
    expect = 0.5 * F.softplus(-x[y]).mean() + 0.5 * F.softplus(x[~y]).mean()
    assert torch.allclose(balanced_loss(x, y), expect)
    assert torch.allclose(balanced_loss(x, torch.ones(5, dtype=torch.bool)), F.softplus(-x).mean())
    assert torch.allclose(balanced_loss(x, torch.zeros(5, dtype=torch.bool)), F.softplus(x).mean())
    dom = torch.tensor([1, 1, 0, 0, 0], dtype=torch.bool)
    assert torch.allclose(balanced_loss(x, y, dom), 0.5 * F.softplus(-x[0]) + 0.5 * F.softplus(x[1]))
    xe = torch.zeros(0, requires_grad=True)
    e = balanced_loss(xe, torch.zeros(0, dtype=torch.bool))
    assert float(e.detach()) == 0.0
    e.backward()  # an empty domain still has a graph


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-5, 5), min_size=2, max_size=20), st.integers(1, 4), st.data())
def test_balanced_loss_is_class_balanced(xs, k, data):
    """Replicating every negative k times leaves the loss unchanged (per-class means)."""
    x = torch.tensor(xs, dtype=torch.float64)
    y = torch.tensor(data.draw(st.lists(st.booleans(), min_size=len(xs), max_size=len(xs))))
    base = balanced_loss(x, y)
    xr = torch.cat([x[y]] + [x[~y]] * k)
    yr = torch.cat([torch.ones(int(y.sum()), dtype=torch.bool), torch.zeros(k * int((~y).sum()), dtype=torch.bool)])
    assert torch.allclose(balanced_loss(xr, yr), base)
    assert float(base) >= 0


def test_total_loss_weights_and_shape_domain():
    g = torch.Generator().manual_seed(0)
    s, gg, u, a = (torch.randn(8, generator=g) for _ in range(4))
    v = torch.tensor([1, 0, 1, 1, 0, 1, 0, 1], dtype=torch.float32)
    y = torch.tensor([1, 0, 0, 1, 0, 0, 1, 0], dtype=torch.bool)
    out = ScorerOutput(s=s, g=gg, u=u, a=a, v=v)
    loss, parts = total_loss(out, y)
    expect = (balanced_loss(s, y) + 0.5 * balanced_loss(gg, y) + 0.5 * balanced_loss(u, y)
              + 0.25 * balanced_loss(a, y, v > 0.5))  # fmt: skip
    assert torch.allclose(loss, expect)
    assert parts["loss_a"] == pytest.approx(float(balanced_loss(a, y, v > 0.5)))
    loss2, parts2 = total_loss(ScorerOutput(s=s, u=u, v=v), y)  # topology stream only
    assert torch.allclose(loss2, balanced_loss(s, y) + 0.5 * balanced_loss(u, y))
    assert np.isnan(parts2["loss_g"]) and np.isnan(parts2["loss_a"])


def test_rank_key_is_lexicographic():
    a = {"ap": 0.8, "f1": 0.5, "precision": 0.9}
    b = {"ap": 0.8, "f1": 0.6, "precision": 0.1}
    c = {"ap": 0.81, "f1": 0.1, "precision": 0.1}
    d = {"ap": float("nan"), "f1": 0.9, "precision": 0.9}
    assert sorted([a, b, c, d], key=_rank_key) == [d, a, b, c]


# -------------------------------------------------------------------------- fitting


def test_fit_is_deterministic(data):
    train, val = data
    r1 = fit(train, val, config=replace(FAST, epochs=2))
    r2 = fit(train, val, config=replace(FAST, epochs=2))
    assert _strip_time(r1.history) == _strip_time(r2.history)
    assert _same_state(r1.model.state_dict(), r2.model.state_dict())
    assert r1.theta == r2.theta
    r3 = fit(train, val, config=replace(FAST, epochs=2, seed=7))
    assert not _same_state(r1.model.state_dict(), r3.model.state_dict())


def test_resume_equals_uninterrupted(data, tmp_path):
    train, val = data
    full = fit(train, val, config=FAST, out_dir=tmp_path / "full")
    part = fit(train, val, config=FAST, out_dir=tmp_path / "split", max_epochs=2)  # "killed" after 2 epochs
    assert part.epochs_run == 2 and len(part.history) == 2
    rest = fit(train, val, config=FAST, out_dir=tmp_path / "split")
    assert rest.epochs_run == 2
    assert _strip_time(rest.history) == _strip_time(full.history)
    assert _same_state(rest.model.state_dict(), full.model.state_dict())
    assert rest.best == full.best and rest.theta == full.theta
    st_full = torch.load(tmp_path / "full" / "resume.pt", weights_only=True)
    st_split = torch.load(tmp_path / "split" / "resume.pt", weights_only=True)
    assert _same_state(st_full["model"], st_split["model"])
    # a finished run resumes to the same result without training
    again = fit(train, val, config=FAST, out_dir=tmp_path / "split")
    assert again.epochs_run == 0 and _same_state(again.model.state_dict(), full.model.state_dict())
    # a different run cannot resume from this state
    with pytest.raises(MidSurfError, match="different run"):
        fit(train, val, config=replace(FAST, lr=1e-3), out_dir=tmp_path / "split")


def test_resume_after_a_kill_mid_epoch(data, tmp_path, monkeypatch):
    """An interruption inside epoch 3 loses that epoch only; the rerun is identical."""
    import midsurf_lib.train as train_mod

    train, val = data
    full = fit(train, val, config=FAST, out_dir=tmp_path / "full")
    real, calls = train_mod.total_loss, []

    def dying(*args, **kw):
        calls.append(1)
        if len(calls) == 2 * len(train) + 3:  # third model of epoch 3
            raise KeyboardInterrupt
        return real(*args, **kw)

    monkeypatch.setattr(train_mod, "total_loss", dying)
    with pytest.raises(KeyboardInterrupt):
        fit(train, val, config=FAST, out_dir=tmp_path / "killed")
    monkeypatch.setattr(train_mod, "total_loss", real)
    assert torch.load(tmp_path / "killed" / "resume.pt", weights_only=True)["epoch"] == 2
    rest = fit(train, val, config=FAST, out_dir=tmp_path / "killed")
    assert rest.epochs_run == 2
    assert _strip_time(rest.history) == _strip_time(full.history)
    assert _same_state(rest.model.state_dict(), full.model.state_dict())
    assert (tmp_path / "killed" / "log.csv").read_text().count("\n") == 5  # header + 4 epochs, no duplicates


def test_outputs_log_and_selection(data, tmp_path):
    train, val = data
    r = fit(train, val, config=FAST, out_dir=tmp_path, command="midsurf train --test")
    with open(tmp_path / "log.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0].keys()) == LOG_COLUMNS and [int(x["epoch"]) for x in rows] == [1, 2, 3, 4]
    # the selected checkpoint is the lexicographic best of the evaluated epochs
    keys = [_rank_key({"ap": h["val_ap"], "f1": h["val_f1"], "precision": h["val_precision"]}) for h in r.history]
    best_epoch = int(np.argmax([k == max(keys) for k in keys])) + 1
    assert r.best["epoch"] == best_epoch
    assert sum(int(x["is_best"]) for x in rows) >= 1
    # the shipped checkpoint reproduces the selection
    ck = load_checkpoint(tmp_path / "best.pt")
    assert ck.theta == r.theta and ck.command == "midsurf train --test"
    assert ck.metrics["ap"] == pytest.approx(r.best["ap"])
    m = evaluate(ck.model, val)
    assert m["ap"] == pytest.approx(r.best["ap"]) and m["theta"] == r.theta and m["f1"] == pytest.approx(r.best["f1"])
    # the learning rate ends at the cosine floor
    assert r.history[-1]["lr"] == pytest.approx(FAST.lr_min)


def test_training_learns_synthetic_signal():
    train = synthetic_dataset(6, faces=(8, 14), seed=3)
    val = synthetic_dataset(3, faces=(8, 14), seed=4)
    untrained = evaluate(MidSurfNet(ScorerConfig(node_attr_dim=8)), val)
    r = fit(train, val, config=replace(FAST, epochs=6, lr=5e-3))
    assert r.best["ap"] > max(untrained["ap"], 0.6)
    assert r.history[-1]["loss"] < r.history[0]["loss"]


@pytest.mark.parametrize("name", ["Geometry Stream Only", "Topology Stream Only", "W/O Shape"])
def test_fit_runs_for_ablations(data, name):
    train, val = data
    r = fit(train, val, scorer_config=replace(ABLATIONS[name], node_attr_dim=8), config=replace(FAST, epochs=1))
    assert len(r.history) == 1 and np.isfinite(r.history[0]["loss"])


def test_fit_rejects_bad_input(data):
    train, val = data
    with pytest.raises(MidSurfError):
        fit([], val, config=FAST)
    with pytest.raises(MidSurfError):
        fit([train[0][0]], val, config=FAST)
    with pytest.raises(MidSurfError, match="node_attr"):
        fit(train, val, scorer_config=ScorerConfig(node_attr_dim=3), config=FAST)


# ----------------------------------------------------------------------- checkpoints


def _ckpt(tmp_path, data):
    torch.manual_seed(0)
    net = MidSurfNet(ScorerConfig(node_attr_dim=8, use_rho=False))
    path = save_checkpoint(tmp_path / "m.pt", net, 0.37, [f"attr{k}" for k in range(8)], {"ap": 0.5}, "cmd")
    return net, path


def test_checkpoint_round_trip(tmp_path, data):
    net, path = _ckpt(tmp_path, data)
    raw = torch.load(path, weights_only=True)  # plain tensors and containers only
    assert raw["format"] == "midsurfnet-checkpoint" and (tmp_path / "m.json").exists()
    ck = load_checkpoint(path)
    assert ck.config == net.config and ck.theta == 0.37 and ck.node_attr_names[0] == "attr0"
    assert not ck.model.training
    f = data[1][0][0]
    with torch.no_grad():
        assert torch.equal(ck.model(f).s, net(f).s)


class _Evil:
    def __reduce__(self):
        return (print, ("unpickled!",))


@pytest.mark.filterwarnings("ignore:Detected pickle protocol")
def test_checkpoint_rejects_bad_files(tmp_path, data, capsys):
    net, good = _ckpt(tmp_path, data)
    cases = {}
    cases["random"] = np.random.default_rng(0).bytes(4096)
    cases["pickle"] = pickle.dumps({"format": "midsurfnet-checkpoint", "obj": _Evil()})
    buf = io.BytesIO()
    torch.save({"state_dict": net.state_dict(), "meta": _Evil()}, buf)
    cases["torch_obj"] = buf.getvalue()
    raw = torch.load(good, weights_only=True)
    for key in ("format", "state_dict", "meta"):
        bad = dict(raw)
        del bad[key]
        buf = io.BytesIO()
        torch.save(bad, buf)
        cases[f"missing_{key}"] = buf.getvalue()
    for name, tweak in {
        "wrong_format": lambda d: d.update(format="other"),
        "bad_json": lambda d: d.update(meta="{not json"),
        "bad_config": lambda d: d.update(meta=d["meta"].replace('"token_dim": 96', '"token_dim": 95')),
        "unknown_field": lambda d: d.update(meta=d["meta"].replace('"token_dim"', '"tokn_dim"')),
        "list": lambda d: None,
    }.items():
        bad = dict(raw)
        tweak(bad)
        buf = io.BytesIO()
        torch.save([1, 2] if name == "list" else bad, buf)
        cases[name] = buf.getvalue()
    for name, blob in cases.items():
        p = tmp_path / f"{name}.pt"
        p.write_bytes(blob)
        with pytest.raises(MidSurfError, match=str(p.name)):
            load_checkpoint(p)
    assert "unpickled!" not in capsys.readouterr().out
    with pytest.raises(MidSurfError, match="not found"):
        load_checkpoint(tmp_path / "absent.pt")


# ------------------------------------------------------------------- data loading


def test_load_split_uses_the_feature_cache(tmp_path, monkeypatch):
    import json

    from midsurf_lib import features
    from midsurf_lib.train import load_split, synthetic_model

    root = tmp_path / "ds"
    root.mkdir()
    made = {}
    for k, name in enumerate(["a", "b", "c"]):
        f, rel = synthetic_model(6 + k, seed=k, name=name)
        made[name] = f
        (root / f"{name}.step").write_text("ISO-10303-21;\n")
        (root / f"{name}.txt").write_text("".join(f"{i} {j}\n" for i, j in rel))
        (root / f"{name}.json").write_text(json.dumps({"category": "constant", "n_faces": f.n_faces}))
    (root / "split.json").write_text(json.dumps({"train": ["a", "c"], "val": ["b"], "test": []}))
    calls = []

    def fake(step_path, cache_dir, config=None):
        calls.append((step_path.stem, cache_dir, config))
        return made[step_path.stem]

    monkeypatch.setattr(features, "load_or_compute", fake, raising=False)
    items = load_split(root, "train", tmp_path / "cache")
    assert [f.name for f, _ in items] == ["a", "c"] and [c[0] for c in calls] == ["a", "c"]
    assert items[1][1].shape[1] == 2
    load_split(root, "val", tmp_path / "cache", feature_config="cfg")
    assert calls[-1] == ("b", tmp_path / "cache", "cfg")
    # ':limit=N' loads (and so computes) only the first N models of the split
    from midsurf_lib.training_data import load_mixture

    calls.clear()
    got, _ = load_mixture([f"{root}:limit=1:repeat=2"], "train", tmp_path / "cache")
    assert [c[0] for c in calls] == ["a"] and [f.name for f, _ in got] == ["a", "a"]
    # ':val=0' trains on the folder but keeps it out of validation (selection)
    assert [f.name for f, _ in load_mixture([f"{root}:val=0"], "train", tmp_path / "cache")[0]] == ["a", "c"]
    calls.clear()
    assert load_mixture([f"{root}:val=0"], "val", tmp_path / "cache")[0] == [] and calls == []
    for bad in (":val=2", ":limit=0", ":val=yes", ":size=3"):
        with pytest.raises(MidSurfError, match="options are"):
            load_mixture([f"{root}{bad}"], "train", tmp_path / "cache")


def test_run_ablations_keeps_the_protocol(data, tmp_path):
    from midsurf_lib.train import run_ablations

    train, val = data
    names = ["Global Fusion", "W/O R_topo"]
    res = run_ablations(train, val, tmp_path, names=names, config=replace(FAST, epochs=1))
    assert list(res) == names
    assert res["Global Fusion"].model.config.fusion == "global"
    assert not res["W/O R_topo"].model.config.use_rho
    assert all(r.model.config.node_attr_dim == 8 for r in res.values())
    assert (tmp_path / "global_fusion" / "best.pt").exists() and (tmp_path / "w_o_r_topo" / "log.csv").exists()
    with pytest.raises(MidSurfError, match="unknown row"):
        run_ablations(train, val, tmp_path, names=["W/O Everything"], config=FAST)


def test_model_records_feed_the_metrics(data):
    from midsurf_lib.metrics import summarize
    from midsurf_lib.train import model_records

    train, val = data
    r = fit(train, val, config=replace(FAST, epochs=1))
    recs = model_records(r.model, val, r.theta, kinds=["constant", "variable", "multi-wall"])
    assert [x.kind for x in recs] == ["constant", "variable", "multi-wall"]
    s = summarize(recs)
    assert s["models"] == 3 and s["completion"]["variable"][1] == 2
    assert s["f1"] == pytest.approx(r.best["f1"])  # same pooled pairs, same threshold
    with pytest.raises(MidSurfError):
        model_records(r.model, val, r.theta, kinds=["constant"])


def test_freeze_keeps_the_topology_stream_fixed(data):
    from midsurf_lib.train import TOPOLOGY_PARAMS

    train, val = data
    torch.manual_seed(0)
    init = MidSurfNet(ScorerConfig(node_attr_dim=int(train[0][0].node_attr.shape[1]))).state_dict()
    res = fit(train, val, config=replace(FAST, epochs=2, freeze=TOPOLOGY_PARAMS), init_state=init)
    after = res.model.state_dict()
    topo = [k for k in init if k.startswith(TOPOLOGY_PARAMS)]
    geo = [k for k in init if k.startswith(("crit_mlp.", "gate_mlp."))]
    assert topo and geo
    assert all(torch.equal(after[k], init[k]) for k in topo)
    assert any(not torch.equal(after[k], init[k]) for k in geo)
    with pytest.raises(MidSurfError, match="no parameter starts with"):
        fit(train, val, config=replace(FAST, epochs=1, freeze=("nonexistent.",)))
