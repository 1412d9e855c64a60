"""Interleaved A/B timing of the pairing chain: this checkout against an older one.

Run: ``.venv/bin/python benchmarks/ab_pipeline.py OLD_ROOT [STEP ...] [--repeat N]``, where
``OLD_ROOT`` holds an older ``midsurf_lib`` (e.g. ``git archive <commit> midsurf_lib | tar
-x -C /tmp/old``). The old ``brep.py`` and ``features/criteria.py`` are loaded next to the
current ones in the same process (the other modules of the chain must be unchanged
between the two); for every part, old and new runs alternate, with OCCT's read +
tessellate timed in the same rounds, and the best of ``N`` of each is printed. On a
machine shared with other jobs this compares the two versions under the same load, which
separate runs of ``bench_pipeline.py`` do not.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time
from pathlib import Path

import numpy as np
import torch

import midsurf_lib.features.criteria as new_criteria
from midsurf_lib import brep as new_brep
from midsurf_lib.compose import compose
from midsurf_lib.features import compute_features
from midsurf_lib.pipeline import decide, load_scorer

REAL = Path(__file__).resolve().parents[2] / "shared" / "realdata"
WARMUP = Path(__file__).resolve().parents[1] / "data" / "samples" / "synth_00000.step"


def _load(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def run(brep, criteria, path, sc) -> dict:
    """load + features + score + compose with the given brep and criteria modules."""
    saved = new_criteria.criteria_matrices
    new_criteria.criteria_matrices = criteria.criteria_matrices  # compute_features looks it up
    try:
        t = {}
        t0 = time.perf_counter()
        model = brep.load_step(path)
        t["load"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        feats = compute_features(model)
        t["features"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        scores = np.asarray(sc.score(feats), dtype=np.float64)
        t["score"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        compose(decide(scores, sc.theta))
        t["compose"] = time.perf_counter() - t0
    finally:
        new_criteria.criteria_matrices = saved
    return t


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("old_root", type=Path)
    ap.add_argument("steps", nargs="*", type=Path)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    torch.set_num_threads(1)
    old_brep = _load("old_brep", args.old_root / "midsurf_lib" / "brep.py")
    old_criteria = _load("old_criteria", args.old_root / "midsurf_lib" / "features" / "criteria.py")
    sc = load_scorer()
    for b, c in ((old_brep, old_criteria), (new_brep, new_criteria)):
        run(b, c, WARMUP, sc)
    print(f"best of {args.repeat} interleaved rounds (OCCT, old, new in each); torch threads 1\n")
    print("| part | faces | OCCT [s] | old load / features / total [s] | new load / features / total [s] | old / OCCT | new / OCCT |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for path in args.steps or sorted(REAL.glob("*.step")):
        occt, best = np.inf, {"old": None, "new": None}
        for _ in range(args.repeat):
            occt = min(occt, new_brep.occt_baseline_seconds(path))
            for key, (b, c) in (("old", (old_brep, old_criteria)), ("new", (new_brep, new_criteria))):
                t = run(b, c, path, sc)
                if best[key] is None or sum(t.values()) < sum(best[key].values()):
                    best[key] = t
        n = new_brep.face_map(new_brep.select_solid(new_brep.read_step_shape(path), str(path), None)).Extent()
        o, w = best["old"], best["new"]
        print(f"| {path.stem} | {n} | {occt:.2f} | {o['load']:.2f} / {o['features']:.2f} / {sum(o.values()):.2f} | "
              f"{w['load']:.2f} / {w['features']:.2f} / {sum(w.values()):.2f} | {sum(o.values()) / occt:.1f} | "
              f"{sum(w.values()) / occt:.1f} |", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
