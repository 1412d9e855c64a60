"""Do the synthetic labels and the real-part labeller follow the same convention?

The shipped model (paper architecture) is near-perfect on the synthetic test split and
poor on real parts; the real-part variant (``midsurfnet_real.pt``) is the reverse. If the
generator's labels and the real labeller (its current version, the one the real benchmark
is labelled with) disagree on the same synthetic parts, no single pair scorer can score
>= 0.99 on one label set and >= 0.95 on the other with the same inputs. This probe runs
the labeller on synthetic test parts and prints pooled pair P / R / F1 and group-exact
completion of every pairing (generator labels, labeller, both scorers) against both
label sets.

Usage::

    python benchmarks/label_convention_probe.py [--data data/generated/synth2_test] [--n 40]
"""

from __future__ import annotations

import argparse
import time
from types import SimpleNamespace

import numpy as np



def main(argv=None) -> int:
    from midsurf_lib.compose import compose
    from midsurf_lib.dataset import Dataset
    from midsurf_lib.evaluation import load_items
    from midsurf_lib.paths import DEFAULT_CACHE
    from midsurf_lib.pipeline import DEFAULT_CHECKPOINT, REAL_CHECKPOINT, load_scorer
    from midsurf_lib.features.labeller import propose_relations

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default="data/generated/synth2_test")
    ap.add_argument("--split", default="test")
    ap.add_argument("--n", type=int, default=40, help="first N models of the split")
    ap.add_argument("--labeller-only", action="store_true",
                    help="compare the labeller with the generator's labels only (no scorers, no feature bundles)")
    ap.add_argument("--diffs", action="store_true", help="print every model where the two differ, with the pairs")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    ds = Dataset(a.data)
    if a.labeller_only:
        items = [SimpleNamespace(name=n, relations=ds.sample(n).relations, features=None) for n in ds.split()[a.split][: a.n]]
        scorers = {}
    else:
        items = load_items(a.data, a.split, DEFAULT_CACHE, limit=a.n)
        scorers = {"paper (midsurfnet.pt)": load_scorer(DEFAULT_CHECKPOINT), "real variant (midsurfnet_real.pt)": load_scorer(REAL_CHECKPOINT)}
    pairings = {k: [] for k in ["generator labels", "labeller", *scorers]}
    lateral = []  # faces the generator leaves out of every wall (its JSON's lateral_faces)
    for it in items:
        lat = ds.sample(it.name).meta.extra.get("lateral_faces")
        lateral.append(None if lat is None else set(map(int, lat)))
        pairings["generator labels"].append({tuple(sorted(map(int, r))) for r in it.relations})
        prop = propose_relations(ds.sample(it.name).load_model())
        pairings["labeller"].append({tuple(map(int, r)) for r in prop.relations})
        if a.diffs and pairings["labeller"][-1] != pairings["generator labels"][-1]:
            gen, lab = pairings["generator labels"][-1], pairings["labeller"][-1]
            print(f"{it.name} ({ds.sample(it.name).meta.generator}): labeller only {sorted(lab - gen)}, generator only {sorted(gen - lab)}", flush=True)
        if not scorers:
            continue
        n = it.features.n_faces
        iu = np.triu_indices(n, 1)
        for name, sc in scorers.items():
            P = sc.score(it.features)
            keep = P[iu] >= sc.theta
            pairings[name].append({(int(i), int(j)) for i, j in zip(iu[0][keep], iu[1][keep])})
    print(f"{len(items)} models of {a.data}:{a.split} in {time.perf_counter() - t0:.0f} s\n")

    def groups(rel):
        c = compose(np.array(sorted(rel), dtype=np.int64).reshape(-1, 2))
        return None if c.non_bipartite else {frozenset((frozenset(g[0]), frozenset(g[1]))) for g in c.groups}

    for ref in ("generator labels", "labeller"):
        print(f"against {ref}:\n\n| pairing | precision | recall | F1 | completion |\n|---|---:|---:|---:|---:|")
        for name, preds in pairings.items():
            if name == ref:
                continue
            tp = sum(len(p & r) for p, r in zip(preds, pairings[ref]))
            npred = sum(map(len, preds))
            nref = sum(map(len, pairings[ref]))
            p, r = tp / max(npred, 1), tp / max(nref, 1)
            f1 = 2 * p * r / max(p + r, 1e-12)
            done = sum(1 for pr, rf in zip(preds, pairings[ref]) if (gp := groups(pr)) is not None and gp == groups(rf))
            print(f"| {name} | {p:.3f} | {r:.3f} | {f1:.3f} | {100 * done / len(preds):.1f} % |")
        print()
    # where the two label sets differ, by the generator's face roles
    if all(lat is not None for lat in lateral):
        extra = {"both faces lateral": 0, "one face lateral": 0, "both faces on generator walls": 0}
        for gen, lab, lat in zip(pairings["generator labels"], pairings["labeller"], lateral):
            for i, j in lab - gen:
                k = (i in lat) + (j in lat)
                extra[["both faces on generator walls", "one face lateral", "both faces lateral"][k]] += 1
        missed = sum(len(g - lab) for g, lab in zip(pairings["generator labels"], pairings["labeller"]))
        print(f"labeller pairs the generator does not label: {sum(extra.values())} ("
              + ", ".join(f"{k} {v}" for k, v in extra.items()) + f"); generator pairs the labeller misses: {missed}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
