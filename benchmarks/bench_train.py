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

With ``--baseline REV`` every measurement is also taken with ``midsurf_lib/scorer.py``
as of git revision ``REV`` (loaded from ``git show``, same weights), interleaved with the
current code in the same run, and the speed-up ratios are printed. Step times are
reported as wall time and as process CPU time (more robust on a shared machine).

Usage::

    python benchmarks/bench_train.py [--threads 1] [--reps 3] [--skip-2000] [--baseline REV]

Prints a Markdown table and ratios; numbers depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch

import midsurf_lib.scorer as current
from midsurf_lib.metrics import pair_labels
from midsurf_lib.train import TrainConfig, synthetic_model, total_loss

REPO = Path(__file__).resolve().parents[1]


def load_scorer(rev: str | None):
    """The scorer module: current, or ``midsurf_lib/scorer.py`` at git revision ``rev``."""
    if not rev:
        return current
    name = "midsurf_lib._scorer_baseline"
    if name in sys.modules:
        return sys.modules[name]
    src = subprocess.run(["git", "-C", str(REPO), "show", f"{rev}:midsurf_lib/scorer.py"],
                         capture_output=True, text=True, check=True).stdout  # fmt: skip
    spec = importlib.util.spec_from_loader(name, loader=None)
    mod = importlib.util.module_from_spec(spec)
    mod.__file__ = f"<git {rev}>/midsurf_lib/scorer.py"
    sys.modules[name] = mod
    exec(compile(src, mod.__file__, "exec"), mod.__dict__)  # noqa: S102 - a past revision of our own module
    return mod

STEP_SIZES = (10, 25, 50, 90, 130, 190, 250)
REPORT_SIZES = (50, 130, 250)


def _step_setup(mod, n: int, cfg: TrainConfig):
    feats, rel = synthetic_model(n, seed=n)
    inp = mod.ScorerInput.from_features(feats)
    labels = torch.as_tensor(pair_labels(rel, n))
    torch.manual_seed(0)
    net = mod.MidSurfNet(mod.ScorerConfig(node_attr_dim=feats.node_attr.shape[1]))
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, betas=cfg.betas, eps=cfg.eps, weight_decay=cfg.weight_decay)

    def step():
        t0, c0 = time.perf_counter(), time.process_time()
        loss, _ = total_loss(net(inp), labels, cfg.loss_weights)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(net.parameters(), cfg.clip)
        opt.step()
        return time.perf_counter() - t0, time.process_time() - c0

    return step


def step_times(n: int, reps: int, mods: dict, cfg: TrainConfig | None = None) -> dict:
    """Median (wall, CPU) seconds of one optimisation step per scorer module, on a
    synthetic model with ``n`` faces; the modules' steps are interleaved."""
    cfg = cfg or TrainConfig()
    steps = {k: _step_setup(m, n, cfg) for k, m in mods.items()}
    times = {k: [] for k in mods}
    for rep in range(reps + 1):
        for k, step in steps.items():
            t = step()
            if rep:  # first step is warm-up (and builds the per-input caches)
                times[k].append(t)
    return {k: tuple(float(np.median([t[i] for t in v])) for i in (0, 1)) for k, v in times.items()}


def step_time(n: int, reps: int, cfg: TrainConfig | None = None) -> float:
    """Median wall seconds of one optimisation step (current scorer)."""
    return step_times(n, reps, {"current": current}, cfg)["current"][0]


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


def _inference_child(n: int, threads: int, rev: str | None) -> None:
    torch.set_num_threads(threads)
    mod = load_scorer(rev)
    feats, _ = synthetic_model(n, seed=n)
    inp = mod.ScorerInput.from_features(feats)
    del feats
    torch.manual_seed(0)
    net = mod.MidSurfNet(mod.ScorerConfig(node_attr_dim=inp.node_attr.shape[1])).eval()
    before = _proc_status_mb("VmRSS")
    _reset_peak()
    t0, c0 = time.perf_counter(), time.process_time()
    with torch.no_grad():
        s = net(inp).s
    dt, dc = time.perf_counter() - t0, time.process_time() - c0
    peak = _proc_status_mb("VmHWM")
    print(json.dumps({"n": n, "pairs": int(s.numel()), "seconds": dt, "cpu_seconds": dc, "peak_mb": peak,
                      "before_mb": before}))  # fmt: skip


def inference(n: int, threads: int, rev: str | None = None) -> dict:
    cmd = [sys.executable, __file__, "--child", str(n), "--threads", str(threads)]
    out = subprocess.run(cmd + (["--baseline", rev] if rev else []), capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--skip-2000", action="store_true")
    ap.add_argument("--baseline", default=None, help="git revision of midsurf_lib/scorer.py to compare against")
    ap.add_argument("--child", type=int, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child is not None:
        return _inference_child(args.child, args.threads, args.baseline)
    torch.set_num_threads(args.threads)
    print(f"torch {torch.__version__}, threads {args.threads}, cpus {os.cpu_count()}, "
          f"load average {os.getloadavg()[0]:.2f}")  # fmt: skip
    mods = {"current": current}
    if args.baseline:
        mods = {"baseline": load_scorer(args.baseline), "current": current}
    steps = {}
    for n in STEP_SIZES:
        steps[n] = step_times(n, args.reps, mods)
        line = ", ".join(f"{k} {w * 1e3:8.1f} ms (cpu {c * 1e3:8.1f})" for k, (w, c) in steps[n].items())
        print(f"step N={n:4d} ({n * (n - 1) // 2:6d} pairs): {line}", flush=True)
    sizes = np.array(STEP_SIZES, float)
    faces = table1_face_counts()
    print(f"face counts: mean {faces.mean():.1f}, min {faces.min()}, max {faces.max()}")
    epochs = {}
    for k in mods:
        logt = np.log([steps[n][k][0] for n in STEP_SIZES])
        proj = np.exp(np.interp(np.log(np.maximum(faces, sizes[0])), np.log(sizes), logt))
        epochs[k] = float(proj.sum())
        print(f"projected epoch ({k}, 1102 models): {epochs[k]:.0f} s = {epochs[k] / 60:.1f} min; "
              f"100 epochs: {100 * epochs[k] / 3600:.1f} h")  # fmt: skip
    inf_sizes = (250,) if args.skip_2000 else (250, 2000)
    inf = {k: [] for k in mods}
    for n in inf_sizes:
        for k in mods:
            inf[k].append(inference(n, args.threads, args.baseline if k == "baseline" else None))
            r = inf[k][-1]
            print(f"inference N={n} {k}: {r['seconds']:.2f} s (cpu {r['cpu_seconds']:.2f} s)", flush=True)
    cols = list(mods)
    print("\n| N | pairs | " + " | ".join(f"train step {k} (ms, wall / cpu)" for k in cols)
          + (" | speed-up (wall / cpu) |" if len(cols) > 1 else " |"))
    print("|---|---|" + "---|" * (len(cols) + (len(cols) > 1)))
    for n in REPORT_SIZES:
        row = " | ".join(f"{steps[n][k][0] * 1e3:.0f} / {steps[n][k][1] * 1e3:.0f}" for k in cols)
        if len(cols) > 1:
            b, c = steps[n]["baseline"], steps[n]["current"]
            row += f" | {b[0] / c[0]:.2f}x / {b[1] / c[1]:.2f}x"
        print(f"| {n} | {n * (n - 1) // 2} | {row} |")
    print("\n| N | pairs | scorer | inference (s, wall / cpu) | peak RSS during forward (MB) | RSS before forward (MB) |"
          "\n|---|---|---|---|---|---|")  # fmt: skip
    for idx, n in enumerate(inf_sizes):
        for k in cols:
            r = inf[k][idx]
            print(f"| {r['n']} | {r['pairs']} | {k} | {r['seconds']:.2f} / {r['cpu_seconds']:.2f} | "
                  f"{r['peak_mb']:.0f} | {r['before_mb']:.0f} |")  # fmt: skip
    if len(cols) > 1:
        print()
        for n in REPORT_SIZES:
            b, c = steps[n]["baseline"], steps[n]["current"]
            print(f"speed-up train step N={n}: wall {b[0] / c[0]:.2f}x, cpu {b[1] / c[1]:.2f}x")
        for idx, n in enumerate(inf_sizes):
            b, c = inf["baseline"][idx], inf["current"][idx]
            print(f"speed-up inference N={n}: wall {b['seconds'] / c['seconds']:.2f}x, "
                  f"cpu {b['cpu_seconds'] / c['cpu_seconds']:.2f}x")  # fmt: skip
        print(f"speed-up projected epoch: {epochs['baseline'] / epochs['current']:.2f}x")
    cur = {n: steps[n]["current"][0] for n in STEP_SIZES}
    print(f"\nratio step(250)/step(50) = {cur[250] / cur[50]:.1f} (pairs ratio {31125 / 1225:.1f}); "
          f"step(250)/step(130) = {cur[250] / cur[130]:.1f} (pairs ratio {31125 / 8385:.1f})")  # fmt: skip
    if len(inf_sizes) > 1:
        r = inf["current"]
        print(f"ratio inference(2000)/inference(250) = {r[1]['seconds'] / r[0]['seconds']:.1f} "
              f"(pairs ratio {r[1]['pairs'] / r[0]['pairs']:.1f})")  # fmt: skip


if __name__ == "__main__":
    main()
