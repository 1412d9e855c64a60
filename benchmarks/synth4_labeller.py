"""The real-part labeller against ``synth-4``'s construction labels, overall and by family.

``synth-4`` (moulded shells, bent sheet metal, sheet trays; ``docs/benchmark.md``) is
labelled by construction and filtered by the wall convention's thinness and backing
rules, so its labels are the truth the real-part labeller
(:func:`midsurf_lib.realbench.labeller.propose_relations`) is measured against. For every
model of a split this script runs the labeller on the model loaded from its STEP file and
prints pooled pair precision / recall / F1 and group-exact completion (composed groups
equal to the reference groups, sides up to exchange, no non-bipartite component),
overall, by family and by kind, and where the two disagree: missed construction pairs by
the generator's wall kind (bend, boss, louver, ...), and extra labeller pairs by whether
their faces are construction-lateral.

Usage::

    python benchmarks/synth4_labeller.py [--data data/generated/synth4] [--split test] [--jobs 2] [--limit N]
"""

from __future__ import annotations

import argparse
import time
from collections import Counter, defaultdict


def _one(args):
    """Labeller relations and reference of one model (in a worker)."""
    root, name = args
    from midsurf_lib.compose import compose
    from midsurf_lib.dataset import Dataset
    from midsurf_lib.metrics import group_metrics
    from midsurf_lib.realbench.labeller import propose_relations

    sample = Dataset(root).sample(name)
    t0 = time.perf_counter()
    prop = propose_relations(sample.load_model())
    seconds = time.perf_counter() - t0
    ref = [tuple(map(int, r)) for r in sample.relations]
    pred = [tuple(map(int, r)) for r in prop.relations]
    extra = sample.meta.extra
    walls = extra.get("walls", [])
    rel_kind = {r: walls[w]["kind"] for r, w in zip(ref, extra.get("relation_walls", []))} if walls else {}
    gm = group_metrics(compose(prop.relations), compose(sample.relations))
    return {
        "name": name,
        "family": extra.get("family", sample.meta.generator),
        "kind": extra.get("kind", sample.meta.kind),
        "ref": set(ref),
        "pred": set(pred),
        "rel_kind": rel_kind,
        "lateral": set(map(int, extra.get("lateral_faces", ()))),
        "completed": gm["completed"],
        "seconds": seconds,
    }


def _prf(rows) -> tuple[float, float, float, int]:
    tp = sum(len(r["pred"] & r["ref"]) for r in rows)
    n_pred = sum(len(r["pred"]) for r in rows)
    n_ref = sum(len(r["ref"]) for r in rows)
    p, rc = tp / max(n_pred, 1), tp / max(n_ref, 1)
    return p, rc, 2 * p * rc / max(p + rc, 1e-12), sum(r["completed"] for r in rows)


def main(argv=None) -> int:
    from midsurf_lib.dataset import Dataset
    from midsurf_lib.realbench.labeller import LABELLER_VERSION

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default="data/generated/synth4")
    ap.add_argument("--split", default="test")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--limit", type=int, default=None, help="first N models of the split")
    a = ap.parse_args(argv)
    names = Dataset(a.data).split()[a.split][: a.limit]
    t0 = time.perf_counter()
    args = [(a.data, n) for n in names]
    if a.jobs > 1:
        import multiprocessing as mp

        with mp.get_context("fork").Pool(a.jobs) as pool:
            rows = list(pool.imap(_one, args, chunksize=2))
    else:
        rows = [_one(x) for x in args]
    wall = time.perf_counter() - t0
    print(f"labeller {LABELLER_VERSION} on {len(rows)} models of {a.data}:{a.split} "
          f"({wall:.0f} s wall, labeller {sum(r['seconds'] for r in rows):.0f} s)\n")
    print("| subset | models | ref pairs | labeller pairs | P | R | F1 | group-exact |\n|---|---:|---:|---:|---:|---:|---:|---:|")
    subsets = [("all", rows)]
    subsets += [(f"family {f}", [r for r in rows if r["family"] == f]) for f in sorted({r["family"] for r in rows})]
    subsets += [(f"kind {k}", [r for r in rows if r["kind"] == k]) for k in ("constant", "variable", "multi-wall")]
    for label, sub in subsets:
        if not sub:
            continue
        p, rc, f1, done = _prf(sub)
        print(f"| {label} | {len(sub)} | {sum(len(r['ref']) for r in sub)} | {sum(len(r['pred']) for r in sub)} | "
              f"{p:.3f} | {rc:.3f} | {f1:.3f} | {done}/{len(sub)} |")
    # where they disagree
    missed = defaultdict(Counter)
    for r in rows:
        for e in r["ref"]:
            missed[r["family"]][("missed" if e not in r["pred"] else "found", r["rel_kind"].get(e, "?"))] += 1
    print("\nconstruction pairs the labeller misses, by the generator's wall kind (missed / all):\n")
    for fam, c in sorted(missed.items()):
        kinds = sorted({k for _, k in c})
        parts = [f"{k} {c[('missed', k)]}/{c[('missed', k)] + c[('found', k)]}" for k in kinds]
        print(f"- {fam}: " + ", ".join(parts))
    print("\nlabeller pairs the construction does not label (both faces lateral / one lateral / both on walls):\n")
    for fam in sorted({r["family"] for r in rows}):
        c = Counter()
        for r in (x for x in rows if x["family"] == fam):
            for i, j in r["pred"] - r["ref"]:
                c[(i in r["lateral"]) + (j in r["lateral"])] += 1
        print(f"- {fam}: {c[2]} / {c[1]} / {c[0]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
