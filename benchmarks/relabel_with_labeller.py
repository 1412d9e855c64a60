"""Relabel a MidSurf folder with the real-part labeller (``ray-gauge-2``), for one label convention.

Synthetic parts are labelled from the generator's construction tags (only the walls the
generator built count; a thin boss tube or block rim is lateral), real parts by the
gauge-aware ray labeller (any face pair that is thin against its width). On the same
synthetic test parts the two label sets agree only to pair F1 0.91
(``benchmarks/label_convention_probe.py``), so a scorer trained on one cannot score
>= 0.99 on the other. This script writes a copy of a MidSurf folder whose labels come
from the labeller: STEP files are linked (the feature cache is keyed by STEP content, so
no feature is recomputed), ``NAME.json`` gains ``label_rule`` / ``labels_from`` fields,
``NAME.txt`` holds the labeller's relations, ``split.json`` is copied. Files are written
to a temporary name and renamed; an existing output folder is refused.

Usage::

    python benchmarks/relabel_with_labeller.py SRC OUT [--splits train val test] [--limit N]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path


def _write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def main(argv=None) -> int:
    from midsurf_lib.brep import load_step
    from midsurf_lib.errors import MidSurfError
    from midsurf_lib.features.labeller import LABELLER_VERSION, propose_relations

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("src")
    ap.add_argument("out")
    ap.add_argument("--splits", nargs="+", default=["train", "val", "test"])
    ap.add_argument("--limit", type=int, default=None, help="first N models of each split")
    a = ap.parse_args(argv)
    src, out = Path(a.src).resolve(), Path(a.out)
    split_file = src / "split.json"
    if not split_file.is_file():
        print(f"{split_file}: not found (is {src} a MidSurf folder?)", file=sys.stderr)
        return 2
    if out.exists():
        print(f"{out}: exists; choose a new folder", file=sys.stderr)
        return 2
    split = json.loads(split_file.read_text())
    keep = {s: (split.get(s, []) if a.limit is None else split.get(s, [])[: a.limit]) for s in a.splits}
    work = out.with_name(out.name + ".partial")
    work.mkdir(parents=True, exist_ok=True)
    t0, n, n_rel = time.perf_counter(), 0, 0
    for names in keep.values():
        for name in names:
            if (work / f"{name}.txt").exists():
                continue  # resumed
            step = (src / f"{name}.step").resolve()
            try:
                prop = propose_relations(load_step(step))
            except MidSurfError as exc:
                print(f"{name}: {exc}", file=sys.stderr)
                return 1
            meta = json.loads((src / f"{name}.json").read_text())
            meta.update({"label_rule": f"{LABELLER_VERSION} labeller, no audit (benchmarks/relabel_with_labeller.py)",
                         "labels_from": str(src / f"{name}.txt")})  # fmt: skip
            link = work / f"{name}.step"
            if not link.exists():
                link.symlink_to(step)
            _write(work / f"{name}.json", json.dumps(meta, indent=1))
            _write(work / f"{name}.txt", "".join(f"{i} {j}\n" for i, j in prop.relations))
            n += 1
            n_rel += len(prop.relations)
    _write(work / "split.json", json.dumps({s: v for s, v in keep.items()}, indent=1))
    os.replace(work, out)
    print(f"{out}: {n} models relabelled, {n_rel} relations, {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
