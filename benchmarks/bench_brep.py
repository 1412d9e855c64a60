"""Load + tessellate + sample time of every real part, against OCCT's bare read + mesh.

Run: ``.venv/bin/python benchmarks/bench_brep.py [REALDATA_DIR]``. Prints one row per part
with the ratio ``load_step / (STEP read + BRepMesh)`` measured in the same run.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from midsurf_lib.brep import SampleConfig, load_step, occt_baseline_seconds

REAL = Path(__file__).resolve().parents[2] / "shared" / "realdata"


def main(folder: Path = REAL) -> None:
    cfg = SampleConfig()
    files = sorted(folder.glob("*.step"))
    if not files:
        print(f"no STEP files in {folder}")
        return
    print("| part | faces | triangles | OCCT read+mesh [s] | load_step [s] | ratio |")
    print("|---|---:|---:|---:|---:|---:|")
    tot_occt = tot_kit = 0.0
    for f in files:
        occt = occt_baseline_seconds(f, cfg)
        t0 = time.perf_counter()
        m = load_step(f, config=cfg)
        kit = time.perf_counter() - t0
        tot_occt += occt
        tot_kit += kit
        print(f"| {f.stem} | {m.n_faces} | {len(m.tri_faces)} | {occt:.2f} | {kit:.2f} | {kit / occt:.1f} |", flush=True)
    print(f"| **all {len(files)}** | | | {tot_occt:.2f} | {tot_kit:.2f} | {tot_kit / tot_occt:.1f} |")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else REAL)
