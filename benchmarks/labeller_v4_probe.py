"""What do the three ``ray-gauge-4`` rules change on real parts, rule by rule?

``ray-gauge-4`` (``docs/convention.md``) adds four rules to ``ray-gauge-3``:
``full_coverage`` (a covering face must be backed at the pair's thickness over half its
area: edge rounds no longer pair with the skin opposite), ``wall_extent`` (the thinness
test also measures the wall, not only its faces: a small face of a skin pairs),
``closing_faces`` (of two walls that close each other's edges the smaller is dropped:
slats, ligaments) and ``mutual_narrow`` (two faces facing each other all over count as
wide only while they are not much narrower than the wall is thick: rib-top grids). This probe runs the labeller on the same rays with no rule, with each
rule alone and with all four, on every part of a MidSurf folder, and prints the
relations each rule adds and removes per split, the parts that change, and (``--pairs``)
every changed pair with its face types, areas, thickness and coverages. ``--render DIR``
draws each changed part (``ray-gauge-3`` on top, ``ray-gauge-4`` below). Nothing in
``data/`` is written.

Usage::

    python benchmarks/labeller_v4_probe.py [--data data/realbench] [--split val,test] [--pairs] [--render DIR]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np

RULES = ("full_coverage", "wall_extent", "closing_faces", "mutual_narrow")


def _off(cfg, rules=RULES):
    return dataclasses.replace(cfg, **{r: (0.0 if r in ("full_coverage", "mutual_narrow") else False) for r in rules})


def _edges(rel) -> set:
    return {(int(min(a, b)), int(max(a, b))) for a, b in np.asarray(rel).reshape(-1, 2)}


def variants(model):
    """``{variant: relations}`` on one set of rays: ``v3``, each rule alone, ``v4``."""
    from midsurf_lib.features.labeller import LabellerConfig, opposing_hits, propose_relations

    v4 = LabellerConfig()
    hits = opposing_hits(model, v4)
    out = {"v3": _edges(propose_relations(model, _off(v4), hits).relations)}
    for r in RULES:
        out[r] = _edges(propose_relations(model, _off(v4, [x for x in RULES if x != r]), hits).relations)
    out["v4"] = _edges(propose_relations(model, v4, hits).relations)
    return out


def _describe(model, e, surf_names) -> str:
    a, b = e
    t = [surf_names.get(int(model.surface_type[f]), str(int(model.surface_type[f]))) for f in e]
    return f"({a:3d} {t[0]:8s} {model.area[a]:8.1f} mm2, {b:3d} {t[1]:8s} {model.area[b]:8.1f} mm2)"


def main(argv=None) -> int:
    from midsurf_lib.brep import SURFACE_TYPES
    from midsurf_lib.dataset import Dataset

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default="data/realbench")
    ap.add_argument("--split", default="train,val,test", help="comma-separated splits")
    ap.add_argument("--pairs", action="store_true", help="print every changed pair")
    ap.add_argument("--render", default=None, help="folder for renders of the parts that change")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    surf_names = dict(enumerate(SURFACE_TYPES))
    ds = Dataset(a.data)
    splits = ds.split()
    rows = []
    changed = []
    for split in a.split.split(","):
        for name in splits.get(split, []):
            s = ds.sample(name)
            if not Path(s.step_path).exists():
                continue
            model = s.load_model()
            v = variants(model)
            row = {"split": split, "name": name, "v3": len(v["v3"])}
            for k in (*RULES, "v4"):
                row[k] = (len(v[k] - v["v3"]), len(v["v3"] - v[k]))
            rows.append(row)
            if v["v4"] != v["v3"]:
                changed.append((s, model, v))
                if a.pairs:
                    print(f"{split} {name}: v3 {len(v['v3'])} relations, v4 {len(v['v4'])}")
                    for e in sorted(v["v4"] - v["v3"]):
                        print(f"   + {_describe(model, e, surf_names)} by {[r for r in RULES if e in v[r]]}")
                    for e in sorted(v["v3"] - v["v4"]):
                        print(f"   - {_describe(model, e, surf_names)} by {[r for r in RULES if e not in v[r]]}")
    print("\n| split | parts | v3 relations | " + " | ".join(f"{r} +/-" for r in RULES) + " | v4 +/- | parts changed |")
    print("|---|---:|---:|" + "---:|" * (len(RULES) + 2))
    for split in a.split.split(","):
        r = [x for x in rows if x["split"] == split]
        cells = [f"{sum(x[k][0] for x in r)} / {sum(x[k][1] for x in r)}" for k in (*RULES, "v4")]
        n_changed = sum(1 for x in r if x["v4"] != (0, 0))
        print(f"| {split} | {len(r)} | {sum(x['v3'] for x in r)} | " + " | ".join(cells) + f" | {n_changed} |")
    if a.render:
        from midsurf_lib.compose import compose
        from midsurf_lib.realbench.audit import audit_image
        from midsurf_lib.viz.figures import save_figure

        out = Path(a.render)
        out.mkdir(parents=True, exist_ok=True)
        for s, model, v in changed:
            title = f"{s.name}: ray-gauge-3 (top), ray-gauge-4 (bottom); +{len(v['v4'] - v['v3'])} -{len(v['v3'] - v['v4'])}"
            rel3, rel4 = (np.array(sorted(v[k]), dtype=np.int64).reshape(-1, 2) for k in ("v3", "v4"))
            fig = audit_image(model, compose(rel3), compose(rel4), title)
            print(f"  {save_figure(fig, out / f'{s.name}.png', dpi=100)}")
    print(f"\n{time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
