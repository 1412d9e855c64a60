"""MidSurfNet training and inference cost on synthetic features (CPU).

Measures, in one run:

* the time of one optimisation step (forward, total loss, backward, clipping, AdamW,
  scheduler) for N = 50, 130, 250 faces (plus 10, 25, 90, 190 for interpolation);
* the projected epoch time for 1102 training models whose face counts follow the
  Table-1 range and mean (3 / 250 / 131.5): the 1102 mid-quantiles of a scaled
  Beta(1.5, 1.385) on [3, 250] (mean 131.5), with step times interpolated
  log-log between the measured sizes;
* inference time (no gradients) and peak resident memory at N = 250 and N = 2000,
  each in a fresh subprocess; the peak is ``VmHWM`` after resetting it just before the
  forward (``/proc/self/clear_refs``), next to the RSS held before the forward (inputs).

Usage::

    python benchmarks/bench_train.py [--threads 1] [--reps 3] [--skip-2000]

Prints a Markdown table and ratios; numbers depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np
import torch

from midsurf_lib.metrics import pair_labels
from midsurf_lib.scorer import MidSurfNet, ScorerConfig, ScorerInput
from midsurf_lib.train import TrainConfig, synthetic_model, total_loss

STEP_SIZES = (10, 25, 50, 90, 130, 190, 250)
REPORT_SIZES = (50, 130, 250)


def step_time(n: int, reps: int, cfg: TrainConfig | None = None) -> float:
    """Median seconds of one optimisation step on a synthetic model with ``n`` faces."""
    cfg = cfg or TrainConfig()
    feats, rel = synthetic_model(n, seed=n)
    inp = ScorerInput.from_features(feats)
    labels = torch.as_tensor(pair_labels(rel, n))
    torch.manual_seed(0)
    net = MidSurfNet(ScorerConfig(node_attr_dim=feats.node_attr.shape[1]))
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, betas=cfg.betas, eps=cfg.eps, weight_decay=cfg.weight_decay)
    times = []
    for k in range(reps + 1):
        t0 = time.perf_counter()
        loss, _ = total_loss(net(inp), labels, cfg.loss_weights)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(net.parameters(), cfg.clip)
        opt.step()
        if k:  # first step is warm-up
            times.append(time.perf_counter() - t0)
    return float(np.median(times))


def table1_face_counts(n_models: int = 1102, lo: int = 3, hi: int = 250, a: float = 1.5, b: float = 1.385):
    """Deterministic face counts with the Table-1 range and (about) mean 131.5."""
    from scipy.stats import beta

    q = (np.arange(n_models) + 0.5) / n_models
    return np.clip(np.rint(lo + (hi - lo) * beta.ppf(q, a, b)), lo, hi).astype(int)


def _proc_status_mb(field: str) -> float:
    """A memory line of ``/proc/self/status`` in MB (Linux)."""
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(field + ":"):
                return int(line.split()[1]) / 1024
    return float("nan")


def _reset_peak() -> None:
    """Reset the process's peak RSS (``VmHWM``) so it measures the forward alone."""
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
    except OSError:
        pass


def _inference_child(n: int, threads: int) -> None:
    torch.set_num_threads(threads)
    feats, _ = synthetic_model(n, seed=n)
    inp = ScorerInput.from_features(feats)
    del feats
    torch.manual_seed(0)
    net = MidSurfNet(ScorerConfig(node_attr_dim=inp.node_attr.shape[1])).eval()
    before = _proc_status_mb("VmRSS")
    _reset_peak()
    t0 = time.perf_counter()
    with torch.no_grad():
        s = net(inp).s
    dt = time.perf_counter() - t0
    peak = _proc_status_mb("VmHWM")
    print(json.dumps({"n": n, "pairs": int(s.numel()), "seconds": dt, "peak_mb": peak, "before_mb": before}))


def inference(n: int, threads: int) -> dict:
    out = subprocess.run(
        [sys.executable, __file__, "--child", str(n), "--threads", str(threads)],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--skip-2000", action="store_true")
    ap.add_argument("--child", type=int, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child is not None:
        return _inference_child(args.child, args.threads)
    torch.set_num_threads(args.threads)
    print(f"torch {torch.__version__}, threads {args.threads}, cpus {os.cpu_count()}, "
          f"load average {os.getloadavg()[0]:.2f}")  # fmt: skip
    steps = {}
    for n in STEP_SIZES:
        steps[n] = step_time(n, args.reps)
        print(f"step N={n:4d} ({n * (n - 1) // 2:6d} pairs): {steps[n] * 1e3:8.1f} ms", flush=True)
    sizes = np.array(STEP_SIZES, float)
    logt = np.log([steps[n] for n in STEP_SIZES])
    faces = table1_face_counts()
    proj = np.exp(np.interp(np.log(np.maximum(faces, sizes[0])), np.log(sizes), logt))
    epoch = float(proj.sum())
    print(f"face counts: mean {faces.mean():.1f}, min {faces.min()}, max {faces.max()}")
    print(f"projected epoch (1102 models): {epoch:.0f} s = {epoch / 60:.1f} min; 100 epochs: {100 * epoch / 3600:.1f} h")
    inf = [inference(n, args.threads) for n in ((250,) if args.skip_2000 else (250, 2000))]
    print("\n| N | pairs | train step (ms) |\n|---|---|---|")
    for n in REPORT_SIZES:
        print(f"| {n} | {n * (n - 1) // 2} | {steps[n] * 1e3:.0f} |")
    print("\n| N | pairs | inference (s) | peak RSS during forward (MB) | RSS before forward (MB) |\n|---|---|---|---|---|")
    for r in inf:
        print(f"| {r['n']} | {r['pairs']} | {r['seconds']:.2f} | {r['peak_mb']:.0f} | {r['before_mb']:.0f} |")
    print(f"\nratio step(250)/step(50) = {steps[250] / steps[50]:.1f} (pairs ratio {31125 / 1225:.1f}); "
          f"step(250)/step(130) = {steps[250] / steps[130]:.1f} (pairs ratio {31125 / 8385:.1f})")  # fmt: skip
    if len(inf) > 1:
        print(f"ratio inference(2000)/inference(250) = {inf[1]['seconds'] / inf[0]['seconds']:.1f} "
              f"(pairs ratio {inf[1]['pairs'] / inf[0]['pairs']:.1f})")  # fmt: skip


if __name__ == "__main__":
    main()
