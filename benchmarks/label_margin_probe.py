"""How close to the labeller's own decision limits are a scorer's remaining errors on real parts?

The real labels are the labeller's proposals (``ray-gauge-3`` since 2026-12-21) (``benchmarks/RESULTS.md``,
issue 15, seventh pass). The labeller keeps a candidate pair (opposing coverage at least
``min_coverage`` on one face) when it is thin: ``t <= max_aspect * w`` over the face
widths or ``t <= patch_aspect * w_patch`` over its equal-thickness patches
(``realbench.labeller``, step 4). For every false and missed pair of a checkpoint at its
own threshold, this probe recomputes the labeller's quantities and prints which test
decided the pair (``cov``: coverage below the limit, ``thin``: the thinness test, or
``none``: no opposing ray at all) and how many lie within a factor 1.25 of the limit
(the ratio ``min(t / (max_aspect w), t / (patch_aspect w_patch))``, or coverage over
``min_coverage``, in ``[0.8, 1.25]``). A false pair that passes the thinness test was
removed by the labeller's odd-cycle step.

Usage::

    python benchmarks/label_margin_probe.py [--checkpoint midsurf_lib/weights/midsurfnet_real.pt] [--splits val test]
"""

from __future__ import annotations

import argparse

import numpy as np


def rule_ratios(model, config) -> dict:
    """``{(i, j): (test, ratio)}`` for every pair with an opposing ray (``i < j``)."""
    from midsurf_lib.features.labeller import candidate_pairs

    short, cand = candidate_pairs(model, config)
    out = {k: ("cov", r) for k, r in short.items()}
    out.update({k: ("thin", v[3]) for k, v in cand.items()})
    return out


def main(argv=None) -> int:
    import torch

    from midsurf_lib.checkpoint import load_checkpoint
    from midsurf_lib.dataset import Dataset
    from midsurf_lib.evaluation import load_items
    from midsurf_lib.metrics import pair_labels
    from midsurf_lib.paths import DEFAULT_CACHE
    from midsurf_lib.pipeline import REAL_CHECKPOINT
    from midsurf_lib.features.labeller import LabellerConfig

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default="data/realbench")
    ap.add_argument("--checkpoint", default=str(REAL_CHECKPOINT))
    ap.add_argument("--splits", nargs="+", default=["val", "test"])
    a = ap.parse_args(argv)
    ck, ds, cfg = load_checkpoint(a.checkpoint), Dataset(a.data), LabellerConfig()
    print("| split | errors | decided by | pairs | within 0.8-1.25 of the limit |\n|---|---|---|---:|---:|")
    for split in a.splits:
        found = {"false": [], "missed": []}
        for it in load_items(a.data, split, DEFAULT_CACHE):
            f = it.features
            with torch.no_grad():
                pred = torch.sigmoid(ck.model(f).s.double()).numpy() >= ck.theta
            y = pair_labels(it.relations, f.n_faces).astype(bool)
            ratios = rule_ratios(ds.sample(it.name).load_model(), cfg)
            for name, mask in (("false", pred & ~y), ("missed", ~pred & y)):
                for k in np.flatnonzero(mask):
                    found[name].append(ratios.get(tuple(int(v) for v in f.pair_index[k]), ("none", np.inf)))
        for name, rows in found.items():
            for test in ("thin", "cov", "none"):
                r = np.array([v for t, v in rows if t == test])
                if len(r):
                    near = int(np.sum((r >= 0.8) & (r <= 1.25)))
                    print(f"| {split} | {name} ({len(rows)}) | {test} | {len(r)} | {near} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
