"""Would a smooth-patch width help the pair classifier where the per-face width cannot?

The real variant's remaining errors include narrow strips lying over a face (false pairs)
and walls pieced from strips (missed pairs): per face both look "thicker than wide", and
only the width of the smooth patch a face belongs to tells them apart
(``benchmarks/real_variant_errors.py``). The labeller uses such patch widths
(``realbench.labeller._patch_widths``, with a same-thickness condition that needs its
candidate pairs); this probe tries the plain version a feature builder could compute
from the B-Rep alone: faces joined by smooth (tangent) edges, ``w = 2 A / P`` over the
union, shared edges left out of ``P`` (``features.shape.patch_widths``; feature
version 3 stores it in the bundles as ``patch_width``, and ``midsurf train --patch``
feeds it to the scorer). The probe still computes the widths from the B-Reps in float64,
as when its numbers were recorded: the float32 copies in the bundles move its F1 by
about 0.02 (``benchmarks/RESULTS.md``, fifth pass).

XGBoost (the kit's baseline settings, per-model balanced weights) is trained on the real
train split on ``[c, aspect]`` and on ``[c, aspect, patch aspect]`` (``d / (d + p_min)``,
``d / (d + p_max)``); thresholds from real val; pair F1 and group-exact completion on val
and test. B-Reps are loaded once per part (most of the run time).

Usage::

    python benchmarks/patch_aspect_probe.py [--data data/realbench] [--threads 2]
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def main(argv=None) -> int:
    from midsurf_lib.baselines.learned import XGBoostBaseline, XGBoostConfig
    from midsurf_lib.dataset import Dataset
    from midsurf_lib.evaluation import evaluate_scores, load_items, summary_row
    from midsurf_lib.features.bundle import CRIT_DIST
    from midsurf_lib.features.shape import patch_widths
    from midsurf_lib.paths import DEFAULT_CACHE
    from midsurf_lib.scorer import pair_aspect

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default="data/realbench")
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    ds = Dataset(a.data)
    items = {s: load_items(a.data, s, DEFAULT_CACHE) for s in ("train", "val", "test")}
    cols = {}
    for its in items.values():
        for it in its:
            f = it.features
            pw = patch_widths(ds.sample(it.name).load_model())
            if len(pw) != f.n_faces:
                raise SystemExit(f"{it.name}: {len(pw)} B-Rep faces against {f.n_faces} in the features")
            i, j = np.asarray(f.pair_index).T
            d = np.asarray(f.criteria, np.float64)[:, CRIT_DIST] * float(f.diag)
            lo, hi = np.minimum(pw[i], pw[j]), np.maximum(pw[i], pw[j])
            patch = np.stack([d / (d + np.maximum(lo, 1e-12)), d / (d + np.maximum(hi, 1e-12))], 1)
            base = np.concatenate([np.asarray(f.criteria, np.float64), pair_aspect(f)], 1)
            cols[id(f)] = (base.astype(np.float32), np.concatenate([base, patch], 1).astype(np.float32))
    print(f"loaded {sum(map(len, items.values()))} parts with their B-Reps in {time.perf_counter() - t0:.0f} s", flush=True)
    cfg = XGBoostConfig(n_jobs=a.threads)
    print("\n| inputs (XGBoost, real train only) | real val: F1 / completion | real test: P / R / F1 / completion |\n|---|---|---|")
    for k, label in enumerate(("c + aspect", "c + aspect + smooth-patch aspect")):
        model = XGBoostBaseline(cfg, design=lambda f, k=k: cols[id(f)][k], feature_names=None)
        model.fit(*([(it.features, it.relations) for it in items[s]] for s in ("train", "val")))
        r = {s: summary_row(s, evaluate_scores(items[s], model.score, model.theta)) for s in ("val", "test")}
        print(f"| {label} | {r['val']['f1']:.3f} / {100 * r['val']['completion_all']:.1f} % | "
              f"{r['test']['precision']:.3f} / {r['test']['recall']:.3f} / {r['test']['f1']:.3f} / "
              f"{100 * r['test']['completion_all']:.1f} % |", flush=True)  # fmt: skip
    print(f"\ntotal {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
