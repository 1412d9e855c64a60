"""Which pair inputs carry the wall signal on real parts? A small MLP per input set.

For each input set a 2-hidden-layer MLP (64, 64, SiLU; the width of MidSurfNet's
criterion head) is trained from scratch on the real train split with the class-balanced
per-model loss of :mod:`midsurf_lib.train` (one model per step, Adam, gradient clip 1),
then scored by pooled pair average precision on the real train and val splits, the
number a single threshold over all parts has to work with. Columns:

- ``c``: the paper's criteria (d/L, normal cosine, overlap min / max);
- ``aspect``: ``d / (d + w_min)``, ``d / (d + w_max)`` (:func:`midsurf_lib.scorer.pair_aspect`);
- ``hops``: the hop distance ``D_ij / N`` (``eta`` column 0);
- ``eta``: all four structural statistics; ``x``: the shape vector.

Usage::

    python benchmarks/geometry_input_probe.py [--steps 3000] [--seeds 0 1]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

SETS = {
    "c": ("c",),
    "c + x + eta (the paper's pair evidence)": ("c", "x", "eta"),
    "c + aspect": ("c", "aspect"),
    "c + aspect + hops": ("c", "aspect", "hops"),
    "c + aspect + eta": ("c", "aspect", "eta"),
    "c + aspect + hops + x": ("c", "aspect", "hops", "x"),
}


def gather(root: str, split: str, cache):
    """Per-model column blocks and labels of one split."""
    from midsurf_lib.evaluation import load_items
    from midsurf_lib.metrics import pair_labels
    from midsurf_lib.scorer import pair_aspect

    out = []
    for it in load_items(root, split, cache):
        f = it.features
        cols = {"c": f.criteria, "aspect": pair_aspect(f), "hops": f.eta[:, :1], "eta": f.eta, "x": f.shape}
        out.append(({k: np.asarray(v, np.float32) for k, v in cols.items()}, pair_labels(it.relations, f.n_faces)))
    return out


def main(argv=None) -> int:
    import torch

    from midsurf_lib.metrics import average_precision
    from midsurf_lib.paths import DEFAULT_CACHE

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default="data/realbench")
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    a = ap.parse_args(argv)
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    data = {s: gather(a.data, s, DEFAULT_CACHE) for s in ("train", "val")}
    print(f"{a.data}: {len(data['train'])} train / {len(data['val'])} val models, "
          f"{sum(int(y.sum()) for _, y in data['train'])} / {sum(int(y.sum()) for _, y in data['val'])} positive pairs")  # fmt: skip
    print("\n| inputs | pooled AP, real train | pooled AP, real val |\n|---|---:|---:|")
    for label, keys in SETS.items():
        mats = {s: [(torch.tensor(np.concatenate([c[k] for k in keys], 1)), torch.tensor(y, dtype=torch.float32)) for c, y in d]
                for s, d in data.items()}  # fmt: skip
        res = {"train": [], "val": []}
        for seed in a.seeds:
            torch.manual_seed(seed)
            rng = np.random.default_rng(seed)
            width = mats["train"][0][0].shape[1]
            net = torch.nn.Sequential(torch.nn.Linear(width, 64), torch.nn.SiLU(), torch.nn.Linear(64, 64), torch.nn.SiLU(), torch.nn.Linear(64, 1))
            opt = torch.optim.Adam(net.parameters(), 3e-3)
            for _ in range(a.steps):
                x, y = mats["train"][rng.integers(len(mats["train"]))]
                bce = torch.nn.functional.binary_cross_entropy_with_logits(net(x).squeeze(-1), y, reduction="none")
                loss = 0.5 * (bce * y).sum() / y.sum().clamp(min=1) + 0.5 * (bce * (1 - y)).sum() / (1 - y).sum().clamp(min=1)
                opt.zero_grad()
                loss.backward()
                torch.nn.utils.clip_grad_norm_(net.parameters(), 1.0)
                opt.step()
            with torch.no_grad():
                for s, m in mats.items():
                    scores = np.concatenate([net(x).squeeze(-1).numpy() for x, _ in m])
                    labels = np.concatenate([y.numpy() for _, y in m])
                    res[s].append(average_precision(scores, labels))
        fmt = lambda v: f"{np.mean(v):.3f}" + (f" (seeds {', '.join(f'{x:.3f}' for x in v)})" if len(v) > 1 else "")  # noqa: E731
        print(f"| {label} | {fmt(res['train'])} | {fmt(res['val'])} |", flush=True)
    print(f"\n{time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
