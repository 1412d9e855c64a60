"""Do other decision rules on the same scores complete more real parts?

The real-part variant's misses are often pairs just under its threshold (p about 0.99
against theta 0.999), and a part counts as complete only when every group is right.
Two cheap rules on top of trained checkpoints, measured on one real split:

* **hysteresis**: pairs at ``p >= theta`` as before, plus a weaker pair
  (``lo <= p < theta``) when its two faces are each other's best-scoring partner and
  ``--touch`` allows it (``both``: neither face is in a strong pair yet; ``one``: at
  least one is free);
* **seed ensemble**: the mean logit of several checkpoints, with its own threshold
  chosen on the real val split.

Pair F1 counts the pairs each rule keeps; completion composes them into groups.

Usage::

    python benchmarks/real_decision_probe.py --split val CKPT [CKPT ...]
    python benchmarks/real_decision_probe.py --split test --ensemble CKPT CKPT CKPT
"""

from __future__ import annotations

import argparse

import numpy as np

RULES = (("plain", None, None), ("both", 0.5, "both"), ("both", 0.9, "both"), ("both", 0.98, "both"),
         ("one", 0.9, "one"), ("one", 0.98, "one"))  # fmt: skip


def weak_pairs(n: int, p: np.ndarray, theta: float, lo: float, touch: str) -> np.ndarray:
    """Bool ``[P]``: strong pairs plus mutual-best weak pairs (see the module docstring)."""
    from midsurf_lib.features.bundle import pair_index

    pi = pair_index(n)
    strong = p >= theta
    used = np.zeros(n, bool)
    used[pi[strong].ravel()] = True
    cand = (p >= lo) & ~strong
    free_i, free_j = ~used[pi[:, 0]], ~used[pi[:, 1]]
    cand &= (free_i & free_j) if touch == "both" else (free_i | free_j)
    m = np.full((n, n), -1.0)
    m[pi[:, 0], pi[:, 1]] = p
    m[pi[:, 1], pi[:, 0]] = p
    best = m.argmax(1)
    mutual = (best[pi[:, 0]] == pi[:, 1]) & (best[pi[:, 1]] == pi[:, 0])
    return strong | (cand & mutual)


def _row(items, probs, keep) -> str:
    from midsurf_lib.features.bundle import pair_index
    from midsurf_lib.metrics import model_record, pair_labels, pooled_prf, summarize

    # the records' own pair counts are at a dummy theta: only their groups (from the kept pairs) are used
    recs = [model_record(it.name, it.kind, it.features.n_faces, p, it.relations, 0.5,
                         pred_edges=pair_index(it.features.n_faces)[k]) for it, p, k in zip(items, probs, keep)]  # fmt: skip
    f1 = pooled_prf((k, pair_labels(it.relations, it.features.n_faces)) for it, k in zip(items, keep)).f1
    done = summarize(recs)["completion"]["all"][0]
    return f"F1 {f1:.3f}, complete {done} / {len(recs)}"


def main(argv=None) -> int:
    import torch
    from scipy.special import expit

    from midsurf_lib.baselines.learned import selection_metrics
    from midsurf_lib.checkpoint import load_checkpoint
    from midsurf_lib.evaluation import load_items
    from midsurf_lib.metrics import pair_labels
    from midsurf_lib.paths import DEFAULT_CACHE

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoints", nargs="+")
    ap.add_argument("--data", default="data/realbench")
    ap.add_argument("--split", default="val", choices=("val", "test"))
    ap.add_argument("--ensemble", action="store_true", help="score with the mean logit of the checkpoints instead")
    a = ap.parse_args(argv)
    cks = [load_checkpoint(c) for c in a.checkpoints]
    items = load_items(a.data, a.split, DEFAULT_CACHE)

    def logits(ck, its):
        with torch.no_grad():
            return [ck.model(it.features).s.double().numpy() for it in its]

    if a.ensemble:
        val = items if a.split == "val" else load_items(a.data, "val", DEFAULT_CACHE)
        mean = [np.mean(z, 0) for z in zip(*(logits(ck, val) for ck in cks))]
        sig = [expit(z) for z in mean]
        theta = selection_metrics(sig, [pair_labels(it.relations, it.features.n_faces) for it in val])["theta"]
        if a.split != "val":
            sig = [expit(np.mean(z, 0)) for z in zip(*(logits(ck, items) for ck in cks))]
        print(f"ensemble of {len(cks)} on {a.split} (theta {theta:.4f} from val): {_row(items, sig, [p >= theta for p in sig])}")
        return 0
    for path, ck in zip(a.checkpoints, cks):
        probs = [expit(z) for z in logits(ck, items)]
        for label, lo, touch in RULES:
            keep = [p >= ck.theta if lo is None else weak_pairs(it.features.n_faces, p, ck.theta, lo, touch)
                    for it, p in zip(items, probs)]  # fmt: skip
            print(f"{path}  {label:5s} lo {lo}: {_row(items, probs, keep)}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
