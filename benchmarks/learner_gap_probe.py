"""Is the real-part gap of the geometry stream its inputs or its learner? Trees against MLPs.

On the real train split, XGBoost on the pair criteria ``c`` plus the two aspect columns
(:func:`midsurf_lib.scorer.pair_aspect`) reaches a pooled val AP far above what the
geometry-only scorer (``midsurfnet_real.pt``) or a small MLP reaches on the very same
columns (``benchmarks/geometry_input_probe.py``). This probe trains, on identical inputs,
identical per-model class-balanced pair weights and the identical split:

- XGBoost, the kit's baseline settings (300 trees, depth 6);
- a 64-64 SiLU MLP on the raw columns (the width of MidSurfNet's criterion head);
- a wider and deeper MLP (128-128-128) trained four times longer with a one-cycle schedule;
- the 64-64 MLP on a piecewise-linear encoding of each column (quantile bin edges from
  the training pairs, each column becomes ``T`` ramps clipped to ``[0, 1]``; Gorishniy et
  al. 2022, "On embeddings for numerical features in tabular deep learning").

MLPs are trained on mini-batches of pairs drawn with probability proportional to the
balanced weights, which is the objective XGBoost minimises with those weights. Every
number is pooled pair average precision (one threshold over all parts), on train and val.

Usage::

    python benchmarks/learner_gap_probe.py [--data data/realbench] [--seeds 0 1] [--bins 16]
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def gather(root: str, split: str, cache):
    """Design matrix ``[c, aspect]``, labels and balanced weights of one split, pooled."""
    from midsurf_lib.baselines.learned import _balanced_weights
    from midsurf_lib.evaluation import load_items
    from midsurf_lib.metrics import pair_labels
    from midsurf_lib.scorer import pair_aspect

    xs, ys, ws = [], [], []
    items = load_items(root, split, cache)
    for it in items:
        f = it.features
        y = pair_labels(it.relations, f.n_faces).astype(np.float32)
        xs.append(np.concatenate([np.asarray(f.criteria, np.float32), pair_aspect(f).astype(np.float32)], 1))
        ys.append(y)
        ws.append(_balanced_weights(y))
    return np.concatenate(xs), np.concatenate(ys), np.concatenate(ws), len(items)


def quantile_edges(x: np.ndarray, w: np.ndarray, bins: int) -> list:
    """Per column, up to ``bins + 1`` distinct edges at weighted quantiles of the training pairs."""
    edges = []
    for col in x.T:
        order = np.argsort(col)
        cdf = np.cumsum(w[order]) / w.sum()
        q = np.interp(np.linspace(0, 1, bins + 1), cdf, col[order])
        edges.append(np.unique(q))
    return edges


def ple(x, edges):
    """Piecewise-linear encoding: for each column and bin, ``clip((x - lo) / (hi - lo), 0, 1)``."""
    import torch

    out = []
    for k, e in enumerate(edges):
        lo, hi = torch.tensor(e[:-1], dtype=torch.float32), torch.tensor(e[1:], dtype=torch.float32)
        out.append(((x[:, k : k + 1] - lo) / (hi - lo).clamp(min=1e-12)).clamp(0, 1))
    return torch.cat(out, 1)


def train_mlp(x, y, w, hidden, steps, seed, batch=8192, lr=3e-3, onecycle=False):
    import torch

    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    layers, width = [], x.shape[1]
    for h in hidden:
        layers += [torch.nn.Linear(width, h), torch.nn.SiLU()]
        width = h
    net = torch.nn.Sequential(*layers, torch.nn.Linear(width, 1))
    opt = torch.optim.Adam(net.parameters(), lr)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, lr, total_steps=steps) if onecycle else None
    p = w / w.sum()
    for _ in range(steps):
        idx = torch.from_numpy(rng.choice(len(y), batch, p=p))
        loss = torch.nn.functional.binary_cross_entropy_with_logits(net(x[idx]).squeeze(-1), y[idx])
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(net.parameters(), 1.0)
        opt.step()
        if sched is not None:
            sched.step()
    return net


def main(argv=None) -> int:
    import torch
    import xgboost as xgb

    from midsurf_lib.baselines.learned import XGBoostConfig
    from midsurf_lib.metrics import average_precision
    from midsurf_lib.paths import DEFAULT_CACHE

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default="data/realbench")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--steps", type=int, default=1500)
    ap.add_argument("--bins", type=int, default=16)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args(argv)
    torch.set_num_threads(a.threads)
    t0 = time.perf_counter()
    data = {s: gather(a.data, s, DEFAULT_CACHE) for s in ("train", "val")}
    (xtr, ytr, wtr, ntr), (xva, yva, _, nva) = data["train"], data["val"]
    print(f"{a.data}: {ntr} train / {nva} val models, {len(ytr):,} / {len(yva):,} pairs, "
          f"{int(ytr.sum()):,} / {int(yva.sum()):,} positive; inputs c + aspect ({xtr.shape[1]} columns)", flush=True)  # fmt: skip
    rows = {}

    def record(name, score_tr, score_va, secs):
        rows.setdefault(name, []).append((average_precision(score_tr, ytr), average_precision(score_va, yva), secs))
        print(f"  {name}: train {rows[name][-1][0]:.3f}  val {rows[name][-1][1]:.3f}  ({secs:.0f} s)", flush=True)

    for seed in a.seeds:
        t = time.perf_counter()
        params = {**XGBoostConfig(n_jobs=a.threads, seed=1003 + seed).booster_params()}
        booster = xgb.train(params, xgb.DMatrix(xtr, label=ytr, weight=wtr * ntr), num_boost_round=XGBoostConfig().n_estimators)
        record("XGBoost, 300 trees, depth 6", booster.predict(xgb.DMatrix(xtr)), booster.predict(xgb.DMatrix(xva)), time.perf_counter() - t)
        tx, ty, vx = torch.from_numpy(xtr), torch.from_numpy(ytr), torch.from_numpy(xva)
        edges = quantile_edges(xtr, wtr, a.bins)
        variants = {
            "MLP 64-64, raw columns": (lambda z: z, (64, 64), a.steps, False),
            "MLP 128-128-128, raw columns, 4x steps, one-cycle": (lambda z: z, (128, 128, 128), 4 * a.steps, True),
            f"MLP 64-64, piecewise-linear encoding ({a.bins} quantile bins)": (lambda z: ple(z, edges), (64, 64), a.steps, False),
        }
        for name, (enc, hidden, steps, oc) in variants.items():
            t = time.perf_counter()
            net = train_mlp(enc(tx), ty, wtr, hidden, steps, seed, onecycle=oc)
            with torch.no_grad():
                record(name, net(enc(tx)).squeeze(-1).numpy(), net(enc(vx)).squeeze(-1).numpy(), time.perf_counter() - t)
    print("\n| learner (inputs c + aspect, real train) | pooled AP, real train | pooled AP, real val | seconds |\n|---|---:|---:|---:|")
    for name, res in rows.items():
        r = np.array(res)
        seeds = f" (seeds {', '.join(f'{v:.3f}' for v in r[:, 1])})" if len(r) > 1 else ""
        print(f"| {name} | {r[:, 0].mean():.3f} | {r[:, 1].mean():.3f}{seeds} | {r[:, 2].mean():.0f} |")
    print(f"\n{time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
