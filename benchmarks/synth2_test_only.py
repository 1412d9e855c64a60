"""Build only the test split of the seed-0 ``synth-2`` set (236 of 1,575 models), for evaluation.

``midsurf data generate --out data/generated/midsurf_synth --n 1575 --seed 0`` takes
about 50 minutes here, yet comparing a scorer with the shipped one on synthetic parts
needs only its 236 test models. Kind and family of model ``i`` are a function of
``(seed, i)`` alone (``GenerateConfig.kind_per_index``) and the stratified split depends
on the kinds only, so the test names follow without building anything; this script then
builds just those models, with the same attempts as the full run.

One difference: the full run replaces a model whose volume and area nearly repeat an
*earlier* model's (``dedup_key``); here only the test models are built, so a test model
that repeats a train or val model cannot be noticed and is kept as it is. The check that
this changes nothing is the shipped model's score on the result (RESULTS: F1 0.9913,
completion 84.3 % on the full run's test split):

    midsurf evaluate --checkpoint midsurf_lib/weights/midsurfnet.pt --data OUT --split test

Usage::

    python benchmarks/synth2_test_only.py [--out data/generated/synth2_test] [--jobs 1]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import time
from pathlib import Path

import numpy as np


def test_indices(cfg) -> list[int]:
    from midsurf_lib.synth.generate import KIND_SALT, _draw_kind_family, model_name, stratified_split

    kinds = {model_name(i): _draw_kind_family(np.random.default_rng([cfg.seed, i, KIND_SALT]), i, cfg)[0] for i in range(cfg.n)}
    names = set(stratified_split(kinds, cfg.fractions, cfg.seed)["test"])
    return [i for i in range(cfg.n) if model_name(i) in names]


def main(argv=None) -> int:
    from midsurf_lib.dataset import write_split
    from midsurf_lib.io import check_output_dir
    from midsurf_lib.synth.generate import GenerateConfig, _existing, _worker, model_name

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="data/generated/synth2_test")
    ap.add_argument("--jobs", type=int, default=1)
    a = ap.parse_args(argv)
    cfg = GenerateConfig()  # n 1575, seed 0, split 0.70 / 0.15 / 0.15: the synth-2 set
    root = Path(a.out)
    check_output_dir(root)
    root.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    idx = test_indices(cfg)
    todo = [(str(root), cfg.seed, i, cfg) for i in idx if _existing(root, i) is None]  # resumable
    print(f"{len(idx)} test models, {len(todo)} to build", flush=True)
    if a.jobs > 1:
        with mp.get_context("fork").Pool(a.jobs, maxtasksperchild=50) as pool:
            for k, _ in enumerate(pool.imap_unordered(_worker, todo, chunksize=1), 1):
                print(f"\r{k}/{len(todo)}", end="", flush=True)
    else:
        for k, args in enumerate(todo, 1):
            _worker(args)
            print(f"\r{k}/{len(todo)}", end="", flush=True)
    write_split(root, {"train": [], "val": [], "test": [model_name(i) for i in idx]})
    print(f"\nwrote {root} ({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
