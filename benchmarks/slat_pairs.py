"""How many labelled relations are "slats": the web between two cut-outs paired across its width?

The real-part labeller pairs the two side faces of the web between two neighbouring slots
of a wall (a vent slat), because the web is thin against those faces' width. For a shell
model the slat belongs to the wall (its mid-surface is the wall's), so such a relation is
a labelling error under the convention the shell needs (see
``benchmarks/label_convention_probe.py``). A relation ``(i, j)`` is counted as a slat when
another labelled relation ``(a, b)`` exists such that ``i`` and ``j`` are both edge-adjacent
to ``a`` and to ``b`` and the normals of ``(i, j)`` are within 30 degrees of perpendicular to
those of ``(a, b)``: the pair cuts across a labelled wall, through its thickness.

Usage::

    python benchmarks/slat_pairs.py [--dirs data/realbench data/generated/synth2_test data/generated/synth2_test_rg2]
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np


def slat_relations(model, relations) -> list:
    """The relations of ``relations`` that cut across another labelled wall (see module doc)."""
    nbr = defaultdict(set)
    for i, j in np.asarray(model.adj_edges).reshape(-1, 2):
        nbr[int(i)].add(int(j))
        nbr[int(j)].add(int(i))
    n = model.sample_normals.mean(axis=1)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    rel = [tuple(sorted(map(int, r))) for r in relations]
    out = []
    for i, j in rel:
        for a, b in rel:
            if {a, b} & {i, j}:
                continue
            if not ({a, b} <= nbr[i] and {a, b} <= nbr[j]):
                continue
            if abs(float(n[i] @ n[a])) < 0.5 and abs(float(n[j] @ n[b])) < 0.5:
                out.append((i, j))
                break
    return out


def main(argv=None) -> int:
    from midsurf_lib.dataset import Dataset

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dirs", nargs="+", default=["data/realbench", "data/generated/synth2_test", "data/generated/synth2_test_rg2"])
    ap.add_argument("--show", type=int, default=8, help="list this many parts with the most slat relations")
    a = ap.parse_args(argv)
    for root in a.dirs:
        split = json.loads((Path(root) / "split.json").read_text())
        ds = Dataset(root)
        print(f"{root}:")
        worst = []
        for name_split, names in split.items():
            n_rel = n_slat = n_parts = 0
            for name in names:
                s = ds.sample(name)
                if not s.step_path.exists():
                    continue
                sl = slat_relations(s.load_model(), s.relations)
                n_rel += len(s.relations)
                n_slat += len(sl)
                n_parts += bool(sl)
                worst.append((len(sl), len(s.relations), name))
            if names:
                print(f"  {name_split}: {n_slat} slat relations of {n_rel} ({100 * n_slat / max(n_rel, 1):.1f} %), in {n_parts} of {len(names)} parts")
        worst.sort(reverse=True)
        print("  most: " + ", ".join(f"{nm} {k}/{r}" for k, r, nm in worst[: a.show] if k))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
