"""End-to-end pairing time (load, features, score, compose) against OCCT's read + tessellate.

Run: ``.venv/bin/python benchmarks/bench_pipeline.py [--checkpoint C] [STEP ...]``. Without
files it times the real parts of ``../shared/realdata`` with 150-300 faces and a generated
250-face ribbed panel. The scorer is the shipped checkpoint when present, otherwise an
untrained MidSurfNet of the same architecture (the cost does not depend on the weights).
Before timing, the whole chain runs once on ``data/samples/synth_00000.step``, so that the
lazily imported modules (SciPy's spatial and graph code, Embree, torch kernels) are not
charged to the first part. Prints one row per part with the ratio to OCCT measured in
the same run.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import torch

from midsurf_lib.brep import load_step, occt_baseline_seconds, save_step
from midsurf_lib.pipeline import DEFAULT_CHECKPOINT, Scorer, load_scorer, pair_model

REAL = Path(__file__).resolve().parents[2] / "shared" / "realdata"
WARMUP = Path(__file__).resolve().parents[1] / "data" / "samples" / "synth_00000.step"


def scorer(checkpoint):
    if checkpoint or DEFAULT_CHECKPOINT.exists():
        return load_scorer(checkpoint), "checkpoint"
    from midsurf_lib.scorer import MidSurfNet, ScorerConfig, predict

    net = MidSurfNet(ScorerConfig()).eval()
    return Scorer("MidSurfNet (untrained)", lambda f: predict(net, f, 0.5)[0], 0.5), "untrained"


def parts(args) -> list[Path]:
    if args.steps:
        return [Path(p) for p in args.steps]
    out = []
    for p in sorted(REAL.glob("*.step")) if REAL.is_dir() else []:
        from midsurf_lib.brep import face_map, read_step_shape, select_solid

        n = face_map(select_solid(read_step_shape(p), str(p), None)).Extent()
        if 150 <= n <= 300:
            out.append(p)
    from midsurf_lib.synth import make_large_part

    shape, _, _ = make_large_part(250, seed=0)
    tmp = Path(tempfile.mkdtemp()) / "ribbed_250.step"
    save_step(shape, tmp)
    return out + [tmp]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("steps", nargs="*")
    ap.add_argument("--checkpoint", default=None)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    torch.set_num_threads(1)
    sc, kind = scorer(args.checkpoint)
    if WARMUP.exists():
        pair_model(load_step(WARMUP), sc)
    print(f"scorer: {sc.name} ({kind}); best of {args.repeat} runs (OCCT and kit separately); torch threads 1\n")
    print("| part | faces | OCCT read+mesh [s] | load [s] | features [s] | score [s] | compose [s] | total [s] | total / OCCT |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for path in parts(args):
        occt = min(occt_baseline_seconds(path) for _ in range(args.repeat))
        best = None
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            model = load_step(path)
            t_load = time.perf_counter() - t0
            res = pair_model(model, sc)
            t = {"load": t_load, **res.timings}
            if best is None or sum(t.values()) < sum(best.values()):
                best = t
        total = sum(best.values())
        print(f"| {path.stem} | {model.n_faces} | {occt:.2f} | {best['load']:.2f} | {best['features']:.2f} | "
              f"{best['score']:.2f} | {best['compose']:.3f} | {total:.2f} | {total / occt:.1f} |", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
