"""Speed of the synthetic benchmark generator.

Measures, in one run: the per-family build and label time of ``--n`` models in this
process, then the wall time of ``generate`` with ``--jobs`` workers on the same models,
and prints the projected time of the full default set (1,575 models) as a ratio of the
30-minute budget.

    python benchmarks/bench_generate.py --n 60 --jobs 2
"""

from __future__ import annotations

import argparse
import collections
import os
import tempfile
import time

import numpy as np

from midsurf_lib.synth import generate as gen
from midsurf_lib.synth.labels import label_part

#: The full default set and its time budget.
FULL_N = 1575
BUDGET_S = 30 * 60


def profile_models(n: int, seed: int) -> dict:
    """Build and label ``n`` models (index ``0..n-1``, first accepted attempt), timing each stage."""
    cfg = gen.GenerateConfig()
    per_family = collections.defaultdict(lambda: {"build": [], "label": [], "faces": []})
    rejected = 0
    t0 = time.perf_counter()
    for i in range(n):
        for attempt in range(cfg.max_attempts):
            rng = np.random.default_rng([seed, i, attempt])
            kind, fam = gen._draw_kind_family(rng, i, cfg)
            module = gen.FAMILIES[fam]
            try:
                tb = time.perf_counter()
                part = module.build(module.sample(rng, kind, False))
                tb = time.perf_counter() - tb
            except Exception:
                rejected += 1
                continue
            if part.shape.n_faces > cfg.max_faces:
                rejected += 1
                continue
            tl = time.perf_counter()
            label_part(part.shape, part.book)
            tl = time.perf_counter() - tl
            rec = per_family[fam]
            rec["build"].append(tb)
            rec["label"].append(tl)
            rec["faces"].append(part.shape.n_faces)
            break
    return {"families": dict(per_family), "rejected": rejected, "seconds": time.perf_counter() - t0}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=60)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)

    prof = profile_models(args.n, args.seed)
    print(f"stage profile, 1 process, {args.n} models ({prof['rejected']} rejected builds), {prof['seconds']:.1f} s")
    print(f"{'family':<14} {'models':>6} {'faces':>7} {'build s':>8} {'label s':>8} {'label/build':>11}")
    for fam, rec in sorted(prof["families"].items()):
        b, l = np.mean(rec["build"]), np.mean(rec["label"])
        print(f"{fam:<14} {len(rec['build']):>6} {np.mean(rec['faces']):>7.1f} {b:>8.3f} {l:>8.3f} {l / b:>11.2f}")

    with tempfile.TemporaryDirectory() as tmp:
        cfg = gen.GenerateConfig(n=args.n, seed=args.seed)
        t1 = time.perf_counter()
        gen.generate(os.path.join(tmp, "one"), cfg, jobs=1, progress=False)
        one = time.perf_counter() - t1
        t2 = time.perf_counter()
        gen.generate(os.path.join(tmp, "par"), cfg, jobs=args.jobs, progress=False)
        par = time.perf_counter() - t2
    per_model = par / args.n
    projected = per_model * FULL_N
    print(f"\ngenerate, {args.n} models: 1 job {one:.1f} s, {args.jobs} jobs {par:.1f} s, speed-up {one / par:.2f}x")
    print(f"per model (written, {args.jobs} jobs): {per_model:.2f} s; projected full set ({FULL_N}): {projected / 60:.1f} min "
          f"= {projected / BUDGET_S:.2f} x the 30-min budget")
    print(f"load average during the run: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
