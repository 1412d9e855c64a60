"""How far do the real labels follow from the labeller's own ray measurements?

The real benchmark's labels are the output of one rule, the ray-gauge labeller
(``realbench.labeller``, ``ray-gauge-3`` since 2026-12-21): no audit correction touched a val or test part
(0 corrected), so the labeller run as a pairing method scores
F1 1.000 and completion 100 % on both splits (``--labeller`` row below). A learned scorer
on this benchmark is therefore measured by how well it reproduces that rule from its own
inputs. The scorer's overlap ``o_ij`` is already a first-hit ray coverage, but two of the
labeller's measurements are not among its inputs:

* the *opposing* coverage ``f_ij``: the area fraction of face ``i`` whose inward rays exit
  through ``j`` with the exit normal within 30 degrees of the ray (``o_ij`` counts every
  first hit, whatever the angle);
* the *ray gauge* ``t_ij``: the area-weighted median length of those opposing rays, the
  local wall thickness. The scorer's ``d`` is the *minimum* distance between the faces,
  which is near 0 for a fillet beside the plane it pairs against, however thick the wall.

This probe trains the kit's XGBoost pair classifier (per-model balanced weights) on the
real train split on ``[c, aspect, patch aspect]`` (the real variant's inputs but the hop
distance) and on the same plus ``[f_min, f_max, t/L, t/(t+w_min), t/(t+w_max),
t/(t+p_min), t/(t+p_max)]`` (``w`` face widths, ``p`` smooth-patch widths; pairs without an
opposing ray get ``f = 0`` and ``t`` set to the pair distance ``d``); thresholds from real
val. It does not give the trees the labeller's decision rule itself (its equal-thickness
patches and its odd-cycle removal), only its measurements. These columns are computed
here with the labeller's own rays (64 per face), so they are the very numbers the labels
were decided on.

``--bundle`` adds two rows with the scorer's own columns instead, read from the feature
bundles (feature version 4: 512 rays per face, ``scorer.pair_gauge``), exactly what
``midsurf train --aspect --hops --patch --gauge`` feeds the MLP: trained on the real train
split alone, and on the MLP's mixture (150 canonical parts + the real train split three
times). That separates the learner from the data and from the ray sampling.

Usage::

    python benchmarks/gauge_feature_probe.py [--data data/realbench] [--threads 2] [--labeller]
        [--bundle [--canonical data/generated/canonical]]
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def gauge_columns(model, features) -> np.ndarray:
    """``[P, 7]`` opposing-ray coverage and ray-gauge columns of every pair of ``features``."""
    from midsurf_lib.features.bundle import CRIT_DIST
    from midsurf_lib.features.labeller import opposing_hits

    n = features.n_faces
    i_o, j_o, w_o, d_o, frac = opposing_hits(model)
    f = np.zeros((n, n))
    for (a, b), v in frac.items():
        f[a, b] = v
    lo_i, hi_i = np.minimum(i_o, j_o), np.maximum(i_o, j_o)
    key = lo_i.astype(np.int64) * n + hi_i
    order = np.lexsort((d_o, key))
    key, d_s, w_s = key[order], d_o[order], w_o[order]
    uniq, start = np.unique(key, return_index=True)
    ends = np.append(start[1:], len(key))
    t = {}
    for k, s, e in zip(uniq, start, ends):
        cw = np.cumsum(w_s[s:e])
        t[int(k)] = float(d_s[s:e][np.searchsorted(cw, 0.5 * cw[-1])])
    i, j = np.asarray(features.pair_index).T
    d = np.asarray(features.criteria, np.float64)[:, CRIT_DIST] * float(features.diag)
    tk = np.array([t.get(int(a) * n + int(b), np.nan) for a, b in zip(i, j)])
    tk = np.where(np.isfinite(tk), tk, d)
    fw = np.asarray(features.face_width, np.float64)
    pw = np.asarray(features.patch_width, np.float64)
    cols = [np.minimum(f[i, j], f[j, i]), np.maximum(f[i, j], f[j, i]), tk / float(features.diag)]
    for w in (fw, pw):
        lo, hi = np.minimum(w[i], w[j]), np.maximum(w[i], w[j])
        cols += [tk / np.maximum(tk + lo, 1e-12), tk / np.maximum(tk + hi, 1e-12)]
    return np.stack(cols, 1)


def main(argv=None) -> int:
    from midsurf_lib.baselines.learned import XGBoostBaseline, XGBoostConfig
    from midsurf_lib.dataset import Dataset
    from midsurf_lib.evaluation import evaluate_scores, load_items, summary_row
    from midsurf_lib.paths import DEFAULT_CACHE
    from midsurf_lib.features.labeller import LABELLER_VERSION, propose_relations
    from midsurf_lib.scorer import pair_aspect

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default="data/realbench")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--labeller", action="store_true", help="also score the labeller itself as a pairing method")
    ap.add_argument("--bundle", action="store_true", help="also train on the scorer's own columns from the feature bundles")
    ap.add_argument("--canonical", default="data/generated/canonical", help="canonical folder of the --bundle mixture")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    ds = Dataset(a.data)
    items = {s: load_items(a.data, s, DEFAULT_CACHE) for s in ("train", "val", "test")}
    cols, lab = {}, {}
    for split, its in items.items():
        for it in its:
            f = it.features
            model = ds.sample(it.name).load_model()
            if model.n_faces != f.n_faces:
                raise SystemExit(f"{it.name}: {model.n_faces} B-Rep faces against {f.n_faces} in the features")
            base = np.concatenate([f.criteria, pair_aspect(f), pair_aspect(f, "patch_width")], 1).astype(np.float64)
            cols[id(f)] = (base.astype(np.float32), np.concatenate([base, gauge_columns(model, f)], 1).astype(np.float32))
            if a.labeller and split != "train":
                s = np.zeros((f.n_faces, f.n_faces))
                rel = propose_relations(model).relations
                s[rel[:, 0], rel[:, 1]] = s[rel[:, 1], rel[:, 0]] = 1.0
                lab[id(f)] = s
    print(f"loaded {sum(map(len, items.values()))} parts with their B-Reps and rays in {time.perf_counter() - t0:.0f} s")
    print("\n| pairing | real val: F1 / completion | real test: P / R / F1 / completion |\n|---|---|---|")

    def row(label, score, theta):
        r = {s: summary_row(s, evaluate_scores(items[s], score, theta)) for s in ("val", "test")}
        print(f"| {label} | {r['val']['f1']:.3f} / {100 * r['val']['completion_all']:.1f} % | "
              f"{r['test']['precision']:.3f} / {r['test']['recall']:.3f} / {r['test']['f1']:.3f} / "
              f"{100 * r['test']['completion_all']:.1f} % |", flush=True)  # fmt: skip

    if a.labeller:
        row(f"labeller `{LABELLER_VERSION}` (makes the labels)", lambda f: lab[id(f)], 0.5)
    cfg = XGBoostConfig(n_jobs=a.threads)
    for k, label in enumerate(("XGBoost on c + aspect + patch aspect", "XGBoost on the same + opposing coverage + ray gauge")):
        model = XGBoostBaseline(cfg, design=lambda f, k=k: cols[id(f)][k], feature_names=None)
        model.fit(*([(it.features, it.relations) for it in items[s]] for s in ("train", "val")))
        row(label, model.score, model.theta)
    if a.bundle:
        from midsurf_lib.checkpoint import load_checkpoint
        from midsurf_lib.pipeline import REAL_CHECKPOINT

        shipped = load_checkpoint(REAL_CHECKPOINT).model  # its columns are exactly what the variant's MLP reads

        def scorer_columns(f):
            return shipped.criterion_columns(f).numpy()

        real = [(it.features, it.relations) for it in items["train"]]
        canon = [(it.features, it.relations) for it in load_items(a.canonical, "train", DEFAULT_CACHE, limit=150)]
        for label, train in (("XGBoost on the scorer's columns (bundles), real train only", real),
                             ("XGBoost on the scorer's columns (bundles), 150 canonical + real train x3", canon + 3 * real)):  # fmt: skip
            model = XGBoostBaseline(cfg, design=lambda f: scorer_columns(f).astype(np.float32), feature_names=None)
            model.fit(train, [(it.features, it.relations) for it in items["val"]])
            row(label, model.score, model.theta)
    print(f"\ntotal {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
