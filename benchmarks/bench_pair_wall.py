"""``midsurf pair PART --json X`` wall time over the steady in-process ``pair_step`` time (issue 35).

For each part, in one run and interleaved round by round (so load changes hit both):

- **CLI wall**: ``python -m midsurf_lib.cli pair PART --json X`` in a fresh interpreter,
  timed from outside; the ``(N s)`` the command printed is read back to check it is the
  true wall time of the call;
- **steady**: ``pair_step(PART, scorer)`` called again in one interpreter after a first
  call (imports and first-call warm-up done), the scorer loaded once.

Medians over ``--repeat`` rounds; ratio = CLI wall / steady, against the targets of
issue 35 (at most 2x on openamr_side_panel, 3x on openamr_motor_bracket). It also prints
the ``python -X importtime`` seconds of one ``pair`` call per package and the load
average before and after::

    .venv/bin/python benchmarks/bench_pair_wall.py [--repeat 5] [--tree DIR] [--parts NAME ...]

``--tree DIR`` runs another checkout's ``midsurf_lib`` (e.g. ``git archive BASE
midsurf_lib | tar -x -C DIR``) for a before/after comparison.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
REALDATA = REPO.parent / "shared" / "realdata"
PARTS = ("openamr_cover_pt243", "openamr_motor_bracket", "openamr_side_panel")
TARGETS = {"openamr_motor_bracket": 3.0, "openamr_side_panel": 2.0}
WATCH = ("torch", "torch._dynamo", "torch_geometric", "OCP", "cadquery", "scipy", "numpy", "midsurf_lib")

STEADY = """
import json, sys, time
from midsurf_lib.pipeline import load_scorer, pair_step
scorer = load_scorer()
t0 = time.perf_counter(); pair_step(sys.argv[1], scorer); first = time.perf_counter() - t0
times = []
for _ in range(int(sys.argv[2])):
    t0 = time.perf_counter(); pair_step(sys.argv[1], scorer); times.append(time.perf_counter() - t0)
print(json.dumps({"first": first, "steady": times}))
"""


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def _run(cmd, env, cwd) -> tuple[float, str]:
    t0 = time.perf_counter()
    out = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if out.returncode != 0:
        raise SystemExit(f"{' '.join(map(str, cmd))} failed ({out.returncode}):\n{out.stderr[-2000:]}")
    return wall, out.stdout


def cli_once(step: Path, env, cwd, tmp: Path) -> tuple[float, float | None, int]:
    """(wall seconds, the printed ``(N s)``, faces)."""
    js = tmp / f"{step.stem}.json"
    wall, out = _run([sys.executable, "-m", "midsurf_lib.cli", "pair", str(step), "--json", str(js)], env, cwd)
    m = re.search(r"\(([\d.]+) s\)$", out, re.M)  # the summary line (a note may follow it)
    return wall, float(m.group(1)) if m else None, json.loads(js.read_text())["n_faces"]


def steady_once(step: Path, env, cwd, calls: int) -> dict:
    _, out = _run([sys.executable, "-c", STEADY, str(step), str(calls)], env, cwd)
    return json.loads(out.strip().splitlines()[-1])


def import_times(step: Path, env, cwd, tmp: Path) -> dict[str, float]:
    """``-X importtime`` self times of one ``pair`` call summed per package (``torch._dynamo``
    apart from the rest of torch), and the total."""
    cmd = [sys.executable, "-X", "importtime", "-m", "midsurf_lib.cli", "pair", str(step), "--json", str(tmp / "imp.json")]
    out = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    per = dict.fromkeys(("all", *WATCH, "other"), 0.0)
    for line in out.stderr.splitlines():
        m = re.match(r"import time:\s+(\d+) \|\s+\d+ \|\s*(\S+)", line)
        if not m:
            continue
        sec, name = int(m.group(1)) / 1e6, m.group(2)
        per["all"] += sec
        key = "torch._dynamo" if name.startswith("torch._dynamo") else name.split(".")[0]
        per[key if key in per else "other"] += sec
    return per


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=5, help="rounds (medians over them)")
    ap.add_argument("--calls", type=int, default=3, help="steady pair_step calls per steady process")
    ap.add_argument("--tree", default=None, help="run this checkout's midsurf_lib instead (PYTHONPATH)")
    ap.add_argument("--parts", nargs="+", default=list(PARTS))
    args = ap.parse_args(argv)
    steps = [REALDATA / f"{p}.step" for p in args.parts]
    missing = [str(s) for s in steps if not s.is_file()]
    if missing:
        print(f"skipped: {', '.join(missing)} absent")
        return 0
    env = dict(os.environ)
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        cwd = REPO
        if args.tree:
            env["PYTHONPATH"] = str(Path(args.tree).resolve())
            cwd = tmp  # so the tree on PYTHONPATH, not the current directory, provides midsurf_lib
        print(f"tree: {args.tree or REPO}; load average before: {load()}")
        walls = {p: [] for p in args.parts}
        printed = {p: [] for p in args.parts}
        steady = {p: [] for p in args.parts}
        first = {p: [] for p in args.parts}
        faces = {}
        floor = {"import torch": [], "import OCP.OCP": []}
        for r in range(args.repeat):
            for name, step in zip(args.parts, steps):
                w, shown, faces[name] = cli_once(step, env, cwd, tmp)
                walls[name].append(w)
                printed[name].append(shown)
                s = steady_once(step, env, cwd, args.calls)
                steady[name].append(statistics.median(s["steady"]))
                first[name].append(s["first"])
            for code in floor:  # what no pair call can go below: the two libraries' imports
                floor[code].append(_run([sys.executable, "-c", code], env, cwd)[0])
            print(f"  round {r + 1}/{args.repeat} done, load {load()}", flush=True)
        imp = import_times(steps[min(1, len(steps) - 1)], env, cwd, tmp)
        load_after = load()
    print("\n| part | faces | CLI wall [s] | printed [s] | steady pair_step [s] | first call [s] | CLI / steady | target |")
    print("|---|---:|---:|---:|---:|---:|---:|---|")
    ok = True
    for name in args.parts:
        w, s = statistics.median(walls[name]), statistics.median(steady[name])
        shown = [x for x in printed[name] if x is not None]
        target = TARGETS.get(name)
        ratio = w / s
        verdict = "" if target is None else (f"<= {target:g}: {'met' if ratio <= target else 'NOT met'}")
        ok &= target is None or ratio <= target
        print(f"| {name} | {faces[name]} | {w:.2f} | {statistics.median(shown) if shown else float('nan'):.2f} | "
              f"{s:.3f} | {statistics.median(first[name]):.2f} | {ratio:.2f} | {verdict} |")  # fmt: skip
    gaps = [w - p for n in args.parts for w, p in zip(walls[n], printed[n]) if p is not None]
    if gaps:
        print(f"\nwall measured outside minus the printed (N s): median {statistics.median(gaps):.3f} s, range "
              f"{min(gaps):.3f} to {max(gaps):.3f} s over {len(gaps)} calls (the interpreter's exit after the print, "
              "and its start before the clock is read)")  # fmt: skip
    t_torch, t_ocp = (statistics.median(v) for v in floor.values())
    print(f"\nfresh interpreter, median wall: `import torch` {t_torch:.2f} s, `import OCP.OCP` {t_ocp:.2f} s; "
          "the CLI / steady ratio cannot go below (both imports at once) / steady:")  # fmt: skip
    print(" | ".join(f"{n} {max(t_torch, t_ocp) / statistics.median(steady[n]):.2f}" for n in args.parts))
    print(f"\n`python -X importtime` of one `pair` call ({args.parts[min(1, len(args.parts) - 1)]}), "
          "seconds of import per package (torch without torch._dynamo):")  # fmt: skip
    print(" | ".join(f"{k} {v:.2f}" for k, v in imp.items()))
    print(f"\nload average after: {load_after}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
