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
balanced weights, which is the objective XGBoost minimises with those weights. The table
gives pooled pair average precision (one threshold over all parts) on train and val;
with ``--compose`` each learner's threshold is also picked on val (as the kit's tables
do) and its pairs are composed into groups, giving pair F1 and group-exact completion on
val and test.

Usage::

    python benchmarks/learner_gap_probe.py [--data data/realbench] [--seeds 0 1] [--bins 16] [--compose]
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def gather(root: str, split: str, cache):
    """Design matrix ``[c, aspect]``, labels, balanced weights and model count of one split,
    pooled, and the split's items (for composing)."""
    from midsurf_lib.evaluation import load_items
    from midsurf_lib.metrics import balanced_weights, pair_labels
    from midsurf_lib.scorer import pair_aspect

    xs, ys, ws = [], [], []
    items = load_items(root, split, cache)
    for it in items:
        f = it.features
        y = pair_labels(it.relations, f.n_faces).astype(np.float32)
        xs.append(np.concatenate([np.asarray(f.criteria, np.float32), pair_aspect(f).astype(np.float32)], 1))
        ys.append(y)
        ws.append(balanced_weights(y))
    return np.concatenate(xs), np.concatenate(ys), np.concatenate(ws), len(items), items, np.cumsum([0] + [len(y) for y in ys])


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


def compose_rows(data, predict) -> dict:
    """Threshold from val (pooled F1 sweep), then pair F1 and completion on val and test."""
    from midsurf_lib.baselines.learned import _to_matrix, selection_metrics
    from midsurf_lib.evaluation import evaluate_scores, summary_row

    probs = {}
    for split in ("val", "test"):
        x, _, _, _, items, offs = data[split]
        p = np.asarray(predict(x), np.float64)
        probs[split] = {id(it.features): p[offs[k] : offs[k + 1]] for k, it in enumerate(items)}
    _, yva, _, _, va_items, offs = data["val"]
    theta = selection_metrics([probs["val"][id(it.features)] for it in va_items],
                              [yva[offs[k] : offs[k + 1]] for k in range(len(va_items))])["theta"]  # fmt: skip
    out = {}
    for split in ("val", "test"):
        items = data[split][4]
        score = lambda f, split=split: _to_matrix(f.n_faces, probs[split][id(f)])  # noqa: E731
        row = summary_row(split, evaluate_scores(items, score, theta))
        out[split] = (row["f1"], row["completion_all"])
    return out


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
    ap.add_argument("--no-wide", action="store_true", help="skip the 128-128-128 MLP (the slow one)")
    ap.add_argument("--compose", action="store_true", help="also pair F1 and completion on val and test (threshold from val)")
    a = ap.parse_args(argv)
    torch.set_num_threads(a.threads)
    t0 = time.perf_counter()
    data = {s: gather(a.data, s, DEFAULT_CACHE) for s in ("train", "val", "test" if a.compose else "val")}
    (xtr, ytr, wtr, ntr, _, _), (xva, yva, _, nva, _, _) = data["train"], data["val"]
    print(f"{a.data}: {ntr} train / {nva} val models, {len(ytr):,} / {len(yva):,} pairs, "
          f"{int(ytr.sum()):,} / {int(yva.sum()):,} positive; inputs c + aspect ({xtr.shape[1]} columns)", flush=True)  # fmt: skip
    rows, composed = {}, {}

    def record(name, score_tr, score_va, secs, predict=None):
        rows.setdefault(name, []).append((average_precision(score_tr, ytr), average_precision(score_va, yva), secs))
        print(f"  {name}: train {rows[name][-1][0]:.3f}  val {rows[name][-1][1]:.3f}  ({secs:.0f} s)", flush=True)
        if a.compose:
            composed.setdefault(name, []).append(compose_rows(data, predict))
            print("    " + "  ".join(f"{k} F1 {f:.3f} completion {c:.3f}" for k, (f, c) in composed[name][-1].items()), flush=True)

    for seed in a.seeds:
        t = time.perf_counter()
        params = {**XGBoostConfig(n_jobs=a.threads, seed=1003 + seed).booster_params()}
        booster = xgb.train(params, xgb.DMatrix(xtr, label=ytr, weight=wtr * ntr), num_boost_round=XGBoostConfig().n_estimators)
        record("XGBoost, 300 trees, depth 6", booster.predict(xgb.DMatrix(xtr)), booster.predict(xgb.DMatrix(xva)), time.perf_counter() - t,
               lambda x, booster=booster: booster.predict(xgb.DMatrix(x)))  # fmt: skip
        tx, ty, vx = torch.from_numpy(xtr), torch.from_numpy(ytr), torch.from_numpy(xva)
        edges = quantile_edges(xtr, wtr, a.bins)
        variants = {
            "MLP 64-64, raw columns": (lambda z: z, (64, 64), a.steps, False),
            "MLP 128-128-128, raw columns, 4x steps, one-cycle": (lambda z: z, (128, 128, 128), 4 * a.steps, True),
            f"MLP 64-64, piecewise-linear encoding ({a.bins} quantile bins)": (lambda z: ple(z, edges), (64, 64), a.steps, False),
        }
        if a.no_wide:
            variants = {k: v for k, v in variants.items() if not k.startswith("MLP 128")}
        for name, (enc, hidden, steps, oc) in variants.items():
            t = time.perf_counter()
            net = train_mlp(enc(tx), ty, wtr, hidden, steps, seed, onecycle=oc)
            with torch.no_grad():
                record(name, net(enc(tx)).squeeze(-1).numpy(), net(enc(vx)).squeeze(-1).numpy(), time.perf_counter() - t,
                       lambda x, net=net, enc=enc: torch.sigmoid(net(enc(torch.from_numpy(x)))).squeeze(-1).numpy())  # fmt: skip
    print("\n| learner (inputs c + aspect, real train) | pooled AP, real train | pooled AP, real val | seconds |\n|---|---:|---:|---:|")
    for name, res in rows.items():
        r = np.array(res)
        seeds = f" (seeds {', '.join(f'{v:.3f}' for v in r[:, 1])})" if len(r) > 1 else ""
        print(f"| {name} | {r[:, 0].mean():.3f} | {r[:, 1].mean():.3f}{seeds} | {r[:, 2].mean():.0f} |")
    if composed:
        print("\n| learner | val: F1 / completion | test: F1 / completion |\n|---|---|---|")
        for name, res in composed.items():
            m = {k: np.mean([r[k] for r in res], axis=0) for k in ("val", "test")}
            print(f"| {name} | {m['val'][0]:.3f} / {100 * m['val'][1]:.1f} % | {m['test'][0]:.3f} / {100 * m['test'][1]:.1f} % |")
    print(f"\n{time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
