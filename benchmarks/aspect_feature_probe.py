"""Does a thickness-over-extent pair feature carry the signal the scorer misses on real parts?

Most of the shipped scorer's false pairs on the real test split are pairs the labeller
rejects as *not thin*: a ledge strip 1 mm wide against a face 1.5 mm away, a rib top
against the plate below, a block 15 mm through (see benchmarks/RESULTS.md, issue 15).
The scorer's inputs normalise distances by the part's diagonal ``L`` and never compare a
pair's distance with the width of its faces, so they cannot express "thicker than wide".

This probe trains the XGBoost pair classifier on the real train split twice, on the
handcrafted evidence ``[c, x, eta]`` and on ``[c, x, eta]`` plus two aspect columns
(``d / w_min`` and ``d / w_max``, ``d`` the pair distance, ``w = 2A/P`` the face widths
stored in the feature bundles, ``PairFeatures.face_width``), picks each threshold on the real val split, and prints pair P / R / F1
and group-exact completion on val and test. Same data, same trees, one change.

Usage::

    python benchmarks/aspect_feature_probe.py [--data data/realbench] [--threads 2]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np


def aspect_columns(features, widths) -> np.ndarray:
    """``[P, 2]``: pair distance over the smaller and over the larger face width."""
    from midsurf_lib.features.bundle import CRIT_DIST

    i, j = features.pair_index.T
    d = features.criteria[:, CRIT_DIST].astype(np.float64) * float(features.diag)
    wa, wb = widths[i], widths[j]
    lo, hi = np.minimum(wa, wb), np.maximum(wa, wb)
    return np.stack([d / np.maximum(lo, 1e-9), d / np.maximum(hi, 1e-9)], axis=1).astype(np.float32)


def main(argv=None) -> int:
    from midsurf_lib.baselines.learned import XGBoostBaseline, XGBoostConfig, handcrafted
    from midsurf_lib.evaluation import evaluate_scores, load_items, summary_row
    from midsurf_lib.paths import DEFAULT_CACHE

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default="data/realbench")
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    items = {s: load_items(a.data, s, DEFAULT_CACHE) for s in ("train", "val", "test")}
    print(f"loaded {sum(map(len, items.values()))} parts in {time.perf_counter() - t0:.0f} s", flush=True)
    cfg = replace(XGBoostConfig(), n_jobs=a.threads)

    def with_aspect(f):
        return np.concatenate([handcrafted(f), aspect_columns(f, f.face_width.astype(np.float64))], 1)

    for variant, design in (("[c, x, eta]", handcrafted), ("[c, x, eta] + aspect", with_aspect)):
        model = XGBoostBaseline(cfg, design=design, feature_names=None)
        model.fit(*([(it.features, it.relations) for it in items[s]] for s in ("train", "val")))
        for split in ("val", "test"):
            row = summary_row(f"XGBoost {variant}, real train only ({split})", evaluate_scores(items[split], model.score, model.theta))
            print(f"{row['method']}: theta {model.theta:.3f}  P {row['precision']:.3f}  R {row['recall']:.3f}  "
                  f"F1 {row['f1']:.3f}  completion {row['completion_all']:.3f}", flush=True)  # fmt: skip
    print(f"total {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
