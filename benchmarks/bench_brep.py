"""Load + tessellate + sample time of every real part, against OCCT's bare read + mesh.

Run: ``.venv/bin/python benchmarks/bench_brep.py [REALDATA_DIR]``. Prints one row per part
with the ratio ``load_step / (STEP read + BRepMesh)`` measured in the same run.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from OCP.BRepMesh import BRepMesh_IncrementalMesh

from midsurf_lib.brep import SampleConfig, load_step, read_step_shape, _select_solid

REAL = Path(__file__).resolve().parents[2] / "shared" / "realdata"


def occt_read_and_mesh(path: Path, cfg: SampleConfig) -> float:
    """Seconds OCCT alone needs to read the file and tessellate it like the kit does."""
    from OCP.Bnd import Bnd_Box
    from OCP.BRepBndLib import BRepBndLib

    t0 = time.perf_counter()
    solid = _select_solid(read_step_shape(path), str(path), None)
    box = Bnd_Box()
    BRepBndLib.Add_s(solid, box, True)
    x0, y0, z0, x1, y1, z1 = box.Get()
    diag = ((x1 - x0) ** 2 + (y1 - y0) ** 2 + (z1 - z0) ** 2) ** 0.5
    defl = min(cfg.linear_deflection * diag, cfg.max_linear_deflection)
    BRepMesh_IncrementalMesh(solid, defl, False, cfg.angular_deflection, True).Perform()
    return time.perf_counter() - t0


def main(folder: Path = REAL) -> None:
    cfg = SampleConfig()
    files = sorted(folder.glob("*.step"))
    if not files:
        print(f"no STEP files in {folder}")
        return
    print(f"| part | faces | triangles | OCCT read+mesh [s] | load_step [s] | ratio |")
    print(f"|---|---:|---:|---:|---:|---:|")
    tot_occt = tot_kit = 0.0
    for f in files:
        occt = occt_read_and_mesh(f, cfg)
        t0 = time.perf_counter()
        m = load_step(f, config=cfg)
        kit = time.perf_counter() - t0
        tot_occt += occt
        tot_kit += kit
        print(f"| {f.stem} | {m.n_faces} | {len(m.tri_faces)} | {occt:.2f} | {kit:.2f} | {kit / occt:.1f} |", flush=True)
    print(f"| **all {len(files)}** | | | {tot_occt:.2f} | {tot_kit:.2f} | {tot_kit / tot_occt:.1f} |")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else REAL)
