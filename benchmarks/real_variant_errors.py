"""What the shipped real-part variant's true, false and missed pairs look like on real test parts.

For each named part of the real test split, the pairs of ``midsurfnet_real.pt`` at its own
threshold are split into true pairs, false pairs and missed labelled pairs, and the
medians of their inputs are printed: pair distance ``d`` in mm, aspect ``d / (d + w_min)``
(with its range), normal cosine and the two overlap ratios. Used to see which errors the
per-face aspect cannot separate (benchmarks/RESULTS.md, issue 15, fifth pass).

Usage::

    python benchmarks/real_variant_errors.py [--parts openamr_base ploopynano_bottom totem_totem_case_ble_top_l_v_08]
"""

from __future__ import annotations

import argparse

import numpy as np

PARTS = ("openamr_base", "ploopynano_bottom", "totem_totem_case_ble_top_l_v_08")


def main(argv=None) -> int:
    import torch

    from midsurf_lib.checkpoint import load_checkpoint
    from midsurf_lib.evaluation import load_items
    from midsurf_lib.metrics import pair_labels
    from midsurf_lib.paths import DEFAULT_CACHE
    from midsurf_lib.pipeline import REAL_CHECKPOINT
    from midsurf_lib.scorer import pair_aspect

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default="data/realbench")
    ap.add_argument("--split", default="test")
    ap.add_argument("--checkpoint", default=str(REAL_CHECKPOINT))
    ap.add_argument("--parts", nargs="+", default=list(PARTS))
    a = ap.parse_args(argv)
    ck = load_checkpoint(a.checkpoint)
    for it in load_items(a.data, a.split, DEFAULT_CACHE):
        if it.name not in a.parts:
            continue
        f = it.features
        with torch.no_grad():
            s = torch.sigmoid(ck.model(f).s).numpy()
        y = pair_labels(it.relations, f.n_faces).astype(bool)
        pred, asp, c = s >= ck.theta, pair_aspect(f), np.asarray(f.criteria)
        d = c[:, 0] * f.diag
        print(it.name)
        for name, m in (("true", pred & y), ("false", pred & ~y), ("missed", ~pred & y)):
            if m.sum():
                print(f"  {name} {m.sum()}: d {np.median(d[m]):.2f} mm, d/(d+w_min) {np.median(asp[m, 0]):.3f} "
                      f"({asp[m, 0].min():.3f}-{asp[m, 0].max():.3f}), cos {np.median(c[m, 1]):.2f}, "
                      f"overlap min/max {np.median(c[m, 2]):.2f}/{np.median(c[m, 3]):.2f}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
