"""Can a per-pair gate route between a geometry stream that transfers and a topology stream that does not?

The shipped model (paper architecture) owes its synthetic scores to its topology stream,
whose logit is nearly useless on real parts (pooled AP about 0.06 on the real val split);
the real-part variant (``midsurfnet_real.pt``, geometry stream only, with pair aspect and
hop distance) transfers but misses synthetic walls. The paper's fusion
``s = g + omega (u - g)`` would give both if its gate could tell, pair by pair, which
stream to follow. This probe takes the two streams as they are (frozen): ``g`` from
``midsurfnet_real.pt``, ``u`` and ``rho`` from the shipped checkpoint, and trains only
a gate on them, with the per-model balanced loss of training, on the real train split
(x3), the seed-11 ``synth-2`` training set and 150 canonical parts; every epoch it prints the
pooled pair AP of the fused score on the real val split, the ``synth-2`` val split and
the canonical val split, beside the two streams alone.

Gates: ``paper`` is the paper's gate (inputs ``[g, u, |g-u|, sigma(g), sigma(u), rho]`` plus
the variant's aspect and hop columns, 16 hidden units), started from the shipped gate
with the new columns at zero; ``wide`` has the same inputs plus all four eta columns and
64 hidden units, started at omega = 0.5.

Usage::

    python benchmarks/gate_routing_probe.py [--epochs 8] [--threads 2]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

SPLITS = {  # name: (folder, split, limit)
    "real train": ("data/realbench", "train", None),
    "real val": ("data/realbench", "val", None),
    "synth-2 train": ("data/generated/synth_train11", "train", None),
    "synth-2 val": ("data/generated/synth_train11", "val", None),
    "canonical train": ("data/generated/canonical", "train", 150),
    "canonical val": ("data/generated/canonical", "val", None),
}
VAL = ("real val", "synth-2 val", "canonical val")


def stream_outputs(threads: int) -> dict:
    """Per model: ``g`` (variant), ``u``, ``rho``, ``s`` (shipped), aspect, eta, labels."""
    import torch

    from midsurf_lib.checkpoint import load_checkpoint
    from midsurf_lib.evaluation import load_items
    from midsurf_lib.metrics import pair_labels
    from midsurf_lib.paths import DEFAULT_CACHE
    from midsurf_lib.pipeline import DEFAULT_CHECKPOINT, REAL_CHECKPOINT
    from midsurf_lib.scorer.inputs import as_input

    torch.set_num_threads(threads)
    geo = load_checkpoint(REAL_CHECKPOINT).model.eval()
    ship = load_checkpoint(DEFAULT_CHECKPOINT).model.eval()
    out = {}
    for name, (root, split, limit) in SPLITS.items():
        rows = []
        for it in load_items(root, split, DEFAULT_CACHE, limit=limit):
            inp = as_input(it.features)
            with torch.no_grad():
                og, os_ = geo(inp), ship(inp)
            rows.append({"g": og.s.float(), "u": os_.u.float(), "rho": os_.rho.float(), "s": os_.s.float(),
                         "aspect": inp.aspect.float(), "eta": inp.eta.float(),
                         "y": torch.from_numpy(pair_labels(it.relations, it.features.n_faces))})  # fmt: skip
        out[name] = rows
    return out


def gate_inputs(r: dict, wide: bool):
    import torch

    g, u = r["g"], r["u"]
    m = torch.stack([g, u, (g - u).abs(), torch.sigmoid(g), torch.sigmoid(u), r["rho"]], dim=-1)
    eta = r["eta"] if wide else r["eta"][:, 0:1]  # column 0 is the hop distance (ETA_GRAPH_DISTANCE)
    return torch.cat([m, r["aspect"], eta], dim=-1)


def pooled_ap(rows: list, key_or_fn) -> float:
    import torch

    from midsurf_lib.metrics import average_precision

    s = torch.cat([key_or_fn(r) if callable(key_or_fn) else r[key_or_fn] for r in rows]).numpy()
    y = torch.cat([r["y"] for r in rows]).numpy()
    return float(average_precision(s, y))


def train_gate(data: dict, variant: str, epochs: int, lr: float, seed: int = 0) -> list:
    import torch

    from midsurf_lib.checkpoint import load_checkpoint
    from midsurf_lib.pipeline import DEFAULT_CHECKPOINT
    from midsurf_lib.train import balanced_loss

    torch.manual_seed(seed)
    wide = variant == "wide"
    ship_gate = load_checkpoint(DEFAULT_CHECKPOINT).model.gate_mlp
    n_in, hidden = (12, 64) if wide else (9, 16)
    gate = torch.nn.Sequential(torch.nn.Linear(n_in, hidden), type(ship_gate[1])(), torch.nn.Linear(hidden, 1))
    with torch.no_grad():
        if wide:
            gate[2].weight.zero_()
            gate[2].bias.zero_()
        else:  # the shipped gate, the aspect and hop columns starting at zero
            gate[0].weight.zero_()
            gate[0].weight[:, :6] = ship_gate[0].weight
            gate[0].bias.copy_(ship_gate[0].bias)
            gate[2].load_state_dict(ship_gate[2].state_dict())
    for rows in data.values():
        for r in rows:
            r["x_" + variant] = gate_inputs(r, wide)

    def fused(r):
        w = torch.sigmoid(gate(r["x_" + variant]).squeeze(-1))
        return r["g"] + w * (r["u"] - r["g"])

    train = data["real train"] * 3 + data["synth-2 train"] + data["canonical train"]
    opt = torch.optim.AdamW(gate.parameters(), lr=lr, weight_decay=1e-4)
    history = []
    for ep in range(1, epochs + 1):
        for i in torch.randperm(len(train)).tolist():
            loss = balanced_loss(fused(train[i]), train[i]["y"])
            opt.zero_grad()
            loss.backward()
            opt.step()
        with torch.no_grad():
            row = {k: pooled_ap(data[k], fused) for k in VAL}
        history.append(row)
        print(f"  {variant} epoch {ep}: " + ", ".join(f"{k} {v:.3f}" for k, v in row.items()), flush=True)
    return history


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--epochs", type=int, default=8)
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args(argv)
    import torch

    torch.set_num_threads(a.threads)
    t0 = time.perf_counter()
    data = stream_outputs(a.threads)
    print(f"stream outputs of {sum(map(len, data.values()))} models in {time.perf_counter() - t0:.0f} s\n")
    print("| pooled pair AP | " + " | ".join(VAL) + " |\n|---|" + "---:|" * len(VAL))
    for label, key in (("geometry g (midsurfnet_real.pt)", "g"), ("topology u (shipped)", "u"), ("fused s (shipped)", "s")):
        print(f"| {label} | " + " | ".join(f"{pooled_ap(data[k], key):.3f}" for k in VAL) + " |")
    print()
    best = {}
    for variant in ("paper", "wide"):
        hist = train_gate(data, variant, a.epochs, a.lr)
        # the epoch a user would ship: best mean of real val and synth-2 val AP
        k = int(np.argmax([(h["real val"] + h["synth-2 val"]) / 2 for h in hist]))
        best[variant] = (k + 1, hist[k])
    print("\n| gate (epoch, best mean of real and synth-2 val) | " + " | ".join(VAL) + " |\n|---|" + "---:|" * len(VAL))
    for variant, (ep, row) in best.items():
        print(f"| {variant} (epoch {ep}) | " + " | ".join(f"{row[k]:.3f}" for k in VAL) + " |")
    print(f"\n{time.perf_counter() - t0:.0f} s in all")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
