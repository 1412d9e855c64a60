"""Does the real labeller depend on how a wall's skin is split into faces?

The labeller's thinness test (``realbench.labeller``, step 4) takes the wider face's
width only when the two faces of a pair cover each other by at least half
(``mutual_coverage``). Otherwise it takes the narrower width. A skin split into several
faces opposite one face breaks that: each piece covers only part of the face, the pair
is not mutual, and the narrow face's width decides. On openamr_bracket_pt242 one half of
a 3 mm ring pairs and the other half, whose outer skin is two faces, does not (audit
note).

``LabellerConfig(union_coverage=True)`` (the default since ``ray-gauge-3``, which made the
committed labels) sums a face's coverage over all its partners of the same thickness
before the mutual test. This probe runs the labeller both ways on the same rays and
reports:

* on the 21 canonical sanity parts and the first ``--canonical-n`` parts of the canonical
  family, where the truth is known (construction labels), how many are group-exact each
  way;
* on every part of the real benchmark, the relations the union rule adds to or removes
  from the ``ray-gauge-2`` proposal, per split and per part, and whether the committed
  labels equal the union proposal (they do, unless an audit corrected a part).

``--render DIR`` also draws the real parts that change (``ray-gauge-2`` proposal on top,
union proposal below, the audit's two-octant views), which is what the audit of the
change looked at. Nothing in ``data/`` is written.

Usage::

    python benchmarks/labeller_union_probe.py [--data data/realbench] [--canonical data/generated/canonical]
        [--canonical-n 150] [--render DIR]
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import numpy as np


def _both(model):
    """Relations of ``model`` under ``ray-gauge-2`` and under the union rule (same rays)."""
    from midsurf_lib.features.labeller import LabellerConfig, opposing_hits, propose_relations

    base = dataclasses.replace(LabellerConfig(), union_coverage=False)
    hits = opposing_hits(model, base)
    union = dataclasses.replace(base, union_coverage=True)
    return propose_relations(model, base, hits).relations, propose_relations(model, union, hits).relations


def _edges(rel) -> set:
    return {(int(min(a, b)), int(max(a, b))) for a, b in np.asarray(rel).reshape(-1, 2)}


def _exact(rel, ref) -> bool:
    from midsurf_lib.compose import compose, groups_equal

    return groups_equal(compose(np.asarray(rel).reshape(-1, 2)), ref)


def known_truth(canonical: str, n: int) -> None:
    from midsurf_lib.brep import load_step
    from midsurf_lib.compose import compose
    from midsurf_lib.dataset import Dataset
    from midsurf_lib.realbench.sanity import reference_groups, sanity_parts, write_sanity_step

    ok = [0, 0]
    parts = sanity_parts()
    with tempfile.TemporaryDirectory() as tmp:
        for part in parts:
            path = Path(tmp) / f"{part.name}.step"
            write_sanity_step(part, path)
            model = load_step(path)
            ref = reference_groups(part, model)
            for k, rel in enumerate(_both(model)):
                comp = compose(np.asarray(rel).reshape(-1, 2))
                ok[k] += bool(comp.is_valid and comp.groups == ref)
    print(f"sanity parts group-exact: ray-gauge-2 {ok[0]} / {len(parts)}, union rule {ok[1]} / {len(parts)}")
    if not Path(canonical).is_dir() or n <= 0:
        print(f"canonical family: skipped ({canonical} not found)")
        return
    ds = Dataset(canonical)
    names = ds.names()[:n]
    ok = [0, 0]
    for name in names:
        s = ds.sample(name)
        ref = s.reference()
        for k, rel in enumerate(_both(s.load_model())):
            ok[k] += _exact(rel, ref)
    print(f"canonical parts (first {len(names)}) group-exact with the construction labels: "
          f"ray-gauge-2 {ok[0]}, union rule {ok[1]}")  # fmt: skip


def real_parts(data: str, render: str | None) -> None:
    from midsurf_lib.dataset import Dataset

    ds = Dataset(data)
    split_of = {n: s for s, names in ds.split().items() for n in names}
    rows, changed = [], []
    for name in ds.names():
        s = ds.sample(name)
        if not Path(s.step_path).exists():
            continue
        model = s.load_model()
        base, union = _both(model)
        lab = _edges(s.relations)
        if _edges(union) != lab:  # an audit correction, or labels of another labeller version
            print(f"  note: {name}: the committed labels differ from the union proposal")
        add, rem = _edges(union) - _edges(base), _edges(base) - _edges(union)
        rows.append((split_of.get(name, "?"), name, len(_edges(base)), len(add), len(rem)))
        if add or rem:
            changed.append((s, model, base, union, sorted(add), sorted(rem)))
    print("\n| split | parts | ray-gauge-2 relations | parts changed | relations added | removed |\n|---|---:|---:|---:|---:|---:|")
    for split in ("train", "val", "test"):
        r = [x for x in rows if x[0] == split]
        print(f"| {split} | {len(r)} | {sum(x[2] for x in r)} | {sum(1 for x in r if x[3] or x[4])} | "
              f"{sum(x[3] for x in r)} | {sum(x[4] for x in r)} |")  # fmt: skip
    print("\n| split | part | ray-gauge-2 relations | added | removed |\n|---|---|---:|---:|---:|")
    for split, name, n_lab, n_add, n_rem in sorted(rows):
        if n_add or n_rem:
            print(f"| {split} | {name} | {n_lab} | {n_add} | {n_rem} |")
    if render:
        _render(changed, Path(render))


def _render(changed, out: Path) -> None:
    from midsurf_lib.compose import compose
    from midsurf_lib.realbench.audit import audit_image
    from midsurf_lib.viz.figures import save_figure

    out.mkdir(parents=True, exist_ok=True)
    for s, model, base, union, add, rem in changed:
        title = f"{s.name}: ray-gauge-2 (top) and the union rule (bottom); added {add}, removed {rem}"
        fig = audit_image(model, compose(np.asarray(base).reshape(-1, 2)), compose(np.asarray(union).reshape(-1, 2)), title)
        print(f"  {save_figure(fig, out / f'{s.name}.png', dpi=110)}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default="data/realbench")
    ap.add_argument("--canonical", default="data/generated/canonical")
    ap.add_argument("--canonical-n", type=int, default=150)
    ap.add_argument("--render", default=None, help="folder for renders of the real parts that change")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    known_truth(a.canonical, a.canonical_n)
    real_parts(a.data, a.render)
    print(f"\n{time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
