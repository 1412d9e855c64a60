"""Start-up time of the ``midsurf`` command: ``--help`` must stay under 2 s.

Each command runs ``--repeat`` times in a fresh interpreter; the median wall time is
reported, with the eager parser (every plugin imported, as before issue 17) measured in
the same run for the ratio, and which heavy libraries each command imported::

    .venv/bin/python benchmarks/bench_startup.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
HEAVY = ("OCP", "cadquery", "torch", "pyvista", "gmsh")
PROBE = "import sys; {body}; print(' '.join(m for m in {heavy!r} if m in sys.modules))"

CASES = {
    "midsurf --help (lazy plugins)": "from midsurf_lib.cli import build_parser; build_parser(['--help'])",
    "midsurf pair --help": "from midsurf_lib.cli import build_parser; build_parser(['pair', '--help'])",
    "midsurf midsurface --help": "from midsurf_lib.cli import build_parser; build_parser(['midsurface', '--help'])",
    "midsurf pair imports (parser, pipeline, scorer)": "from midsurf_lib.cli import build_parser; build_parser(['pair']); "
    "import midsurf_lib.pipeline, midsurf_lib.features, midsurf_lib.scorer, midsurf_lib.checkpoint",
    "midsurf midsurface imports (rules, builder, io)": "from midsurf_lib.cli import build_parser; build_parser(['midsurface']); "
    "import midsurf_lib.shellcheck, midsurf_lib.features, midsurf_lib.baselines.rules, midsurf_lib.midsurface, midsurf_lib.io",
    "eager parser (every plugin imported)": "from midsurf_lib.cli import build_parser; build_parser()",
}


def timed(code: str, repeat: int) -> tuple[float, str]:
    times, mods = [], ""
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True)
        times.append(time.perf_counter() - t0)
        mods = out.stdout.strip()
    return statistics.median(times), mods


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    res = {}
    print(f"{'command':48s} {'median s':>9s}  heavy imports")
    for name, body in CASES.items():
        t, mods = timed(PROBE.format(body=body, heavy=HEAVY), args.repeat)
        res[name] = t
        print(f"{name:48s} {t:9.2f}  {mods or '-'}")
    # the real entry point, --help included (argparse exits after printing)
    t0s = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "midsurf_lib.cli", "--help"], cwd=REPO, capture_output=True, check=True)
        t0s.append(time.perf_counter() - t0)
    t_help = statistics.median(t0s)
    print(f"{'python -m midsurf_lib.cli --help':48s} {t_help:9.2f}")
    eager = res["eager parser (every plugin imported)"]
    lazy = res["midsurf --help (lazy plugins)"]
    print(f"\neager / lazy parser: {eager / lazy:.1f}x; --help {t_help:.2f} s "
          f"({'under' if t_help < 2.0 else 'OVER'} the 2 s target, {2.0 / t_help:.1f}x margin)")  # fmt: skip
    return 0 if t_help < 2.0 else 1


if __name__ == "__main__":
    sys.exit(main())
