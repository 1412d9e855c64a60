"""Why the scorer's extra pairs on real parts are not in the labels: the labeller stage that left each out.

For every part of a real split, the pairs a checkpoint retains (``p >= theta``) but the
labels do not hold are sorted by the step of :mod:`midsurf_lib.features.labeller` that
excluded them:

* ``no_opposing_hit``: no inward ray of either face exits through the other looking the
  other way (the faces do not face each other across material);
* ``low_coverage``: they do, over less than ``min_coverage`` of either face;
* ``not_thin``: a candidate rejected by the thinness test (thicker than its faces are
  wide: ledges, rib tops against the plate below, blocks);
* ``dropped_bipartite``: accepted, then dropped to keep the composition bipartite;
* ``accepted_elsewhere``: proposed by the labeller but removed by the audit.

It also prints the distance of the false pairs over the part's labelled median
thickness. The missed pairs are counted per part.

Usage::

    python benchmarks/real_false_pairs.py [--split test] [--checkpoint PATH]
"""

from __future__ import annotations

import argparse
import collections

import numpy as np


def excluded_by(model, pairs, config) -> dict:
    """``{pair: stage}`` for pairs the labeller did not propose (see the module docstring)."""
    from midsurf_lib.features.labeller import opposing_hits, propose_relations

    hits = opposing_hits(model, config)
    frac = hits[-1]
    prop = propose_relations(model, config, hits=hits)
    proposed = {tuple(map(int, e)) for e in prop.relations}
    dropped = {tuple(sorted(e)) for e in prop.dropped}
    out = {}
    for a, b in pairs:
        f = max(frac.get((a, b), 0.0), frac.get((b, a), 0.0))
        if (a, b) in proposed:
            out[(a, b)] = "accepted_elsewhere"
        elif (a, b) in dropped:
            out[(a, b)] = "dropped_bipartite"
        elif f == 0.0:
            out[(a, b)] = "no_opposing_hit"
        elif f < config.min_coverage:
            out[(a, b)] = "low_coverage"
        else:
            out[(a, b)] = "not_thin"
    return out


def main(argv=None) -> int:
    from midsurf_lib.dataset import Dataset
    from midsurf_lib.evaluation import load_items
    from midsurf_lib.paths import DEFAULT_CACHE
    from midsurf_lib.pipeline import decide, load_scorer
    from midsurf_lib.features.labeller import LabellerConfig

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default="data/realbench")
    ap.add_argument("--split", default="test")
    ap.add_argument("--checkpoint", default=None)
    a = ap.parse_args(argv)
    ds = Dataset(a.data)
    sc = load_scorer(a.checkpoint)
    total, ratios, n_fp, n_fn = collections.Counter(), [], 0, 0
    for it in load_items(a.data, a.split, DEFAULT_CACHE):
        f = it.features
        P = np.asarray(sc.score(f))
        pred = {tuple(map(int, e)) for e in decide(P, sc.theta)}
        gt = {tuple(sorted(map(int, r))) for r in it.relations}
        fp, fn = sorted(pred - gt), gt - pred
        n_fp, n_fn = n_fp + len(fp), n_fn + len(fn)
        if not fp:
            continue
        stages = collections.Counter(excluded_by(ds.sample(it.name).load_model(), fp, LabellerConfig()).values())
        total.update(stages)
        g = np.median([f.min_dist[x, y] for x, y in gt]) if gt else np.nan
        ratios += [f.min_dist[x, y] / g for x, y in fp]
        print(f"{it.name}: {len(fp)} extra, {len(fn)} missed: {dict(stages)}", flush=True)
    q = np.nanquantile(ratios, [0.25, 0.5, 0.75]) if ratios else [np.nan] * 3
    print(f"\n{a.split}: {n_fp} extra pairs, {n_fn} missed pairs; extra pairs by labeller stage: {dict(total)}")
    print(f"extra pairs' distance over the part's labelled median thickness: quartiles {np.round(q, 2).tolist()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
