"""Time to build shell models from opposing face groups, per stage, with ratios.

Parts: the cadquery test parts (plate, L-bracket, open box, T-rib, tube, bent sheet) with
groups derived by construction, and every labelled model of ``data/samples`` (reference
groups) when that folder holds models. For each part the script prints the B-Rep load
time, the build time split into stages (rays + side choice, gmsh remesh, projection +
trimming, joining, gap report), the mesh size, components and gaps, and two ratios
measured in the same run: build / load, and joining / build.

With ``--fea`` it also solves the free-free shell modes (``midsurf_lib.fea``) of the
shells built from the FEA fixtures' plate, L-bracket and open box and compares them
with the fixtures' hand-built mid-surfaces.

Run: ``.venv/bin/python benchmarks/bench_midsurface.py [--samples DIR] [--fea]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tests"))

from midsurf_lib.brep import load_step, model_from_shape  # noqa: E402
from midsurf_lib.midsurface import build_midsurface  # noqa: E402


def planar_groups(model, t_max):
    """Opposing planar faces by construction (the test suite's rule)."""
    from test_midsurface import planar_groups as rule

    return rule(model, t_max)


def cadquery_parts():
    import cadquery as cq

    t = 2.0
    prof = [(0, 0), (50, 0), (50, t), (t, t), (t, 40), (0, 40)]
    bent = cq.Workplane("XZ").polyline(prof).close().extrude(30)
    bent = bent.edges("|Y").edges(cq.selectors.NearestToPointSelector((t, -15, t))).fillet(3.0)
    bent = bent.edges("|Y").edges(cq.selectors.NearestToPointSelector((0, -15, 0))).fillet(5.0)
    rib = cq.Workplane().box(100, 60, t).translate((0, 0, t / 2)).union(
        cq.Workplane().box(t, 60, 30).translate((0, 0, t + 15))
    )
    return {
        "plate 100x60x2": cq.Workplane().box(100, 60, t),
        "L-bracket 2 mm": cq.Workplane("XZ").polyline(prof).close().extrude(30),
        "open box 80x60x40": cq.Workplane().box(80, 60, 40).faces(">Z").shell(-t),
        "T-rib": rib,
        "tube r18/20": cq.Workplane().circle(20).circle(18).extrude(30),
        "bent sheet r3/5": bent,
    }


def groups_for(name, model):
    comp = planar_groups(model, 2.1)
    if name.startswith("tube") or name.startswith("bent"):
        cyl = sorted((i for i in range(model.n_faces) if model.surface_type[i] == 1), key=lambda i: -model.area[i])
        return list(comp.groups) + [((cyl[0],), (cyl[1],))]
    return comp


def run_one(name, load, groups_of):
    t0 = time.perf_counter()
    model = load()
    t_load = time.perf_counter() - t0
    groups = groups_of(model)
    shell = build_midsurface(model, groups)
    tm = shell.timings
    return {
        "name": name,
        "faces": model.n_faces,
        "groups": len(shell.groups),
        "triangles": shell.n_triangles,
        "h": shell.element_size,
        "components": shell.n_components,
        "gaps": len(shell.gaps),
        "max_gap": shell.max_gap,
        "load": t_load,
        "rays": tm["rays_setup_and_side_choice"],
        "mesh": tm["gmsh_mesh"],
        "project": tm["project_and_trim"],
        "join": tm["join"],
        "report": tm["gaps"],
        "build": tm["total"],
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", default=str(REPO / "data" / "samples"))
    ap.add_argument("--fea", action="store_true", help="also compare shell modes with the FEA fixtures")
    args = ap.parse_args(argv)

    rows = []
    for name, wp in cadquery_parts().items():
        rows.append(run_one(name, lambda wp=wp, name=name: model_from_shape(wp.solids().val(), name=name),
                            lambda m, name=name: groups_for(name, m)))
    samples = Path(args.samples)
    steps = sorted(samples.glob("*.step")) if samples.is_dir() else []
    if steps:
        from midsurf_lib.dataset import Dataset

        ds = Dataset(samples)
        for step in steps:
            ref = ds.sample(step.stem).reference()
            rows.append(run_one(step.stem, lambda step=step: load_step(step), lambda m, ref=ref: ref))
    else:
        print(f"(no models in {samples}; samples skipped)")

    head = ("| part | faces | groups | triangles | h [mm] | components | gaps | load [s] | rays [s] | "
            "gmsh [s] | project [s] | join [s] | build [s] | build/load | join/build |")
    print(head)
    print("|" + "---|" * 15)
    for r in rows:
        print(
            f"| {r['name']} | {r['faces']} | {r['groups']} | {r['triangles']} | {r['h']:.2f} | {r['components']} | "
            f"{r['gaps']} | {r['load']:.2f} | {r['rays']:.2f} | {r['mesh']:.2f} | {r['project']:.2f} | "
            f"{r['join']:.2f} | {r['build']:.2f} | {r['build'] / r['load']:.1f} | {r['join'] / r['build']:.2f} |"
        )
    tot = {k: sum(r[k] for r in rows) for k in ("load", "build", "join", "triangles")}
    print(
        f"| **all {len(rows)}** | | | {tot['triangles']} | | | | {tot['load']:.2f} | | | | {tot['join']:.2f} | "
        f"{tot['build']:.2f} | {tot['build'] / tot['load']:.1f} | {tot['join'] / tot['build']:.2f} |"
    )
    n_one = sum(r["components"] == 1 for r in rows)
    print(f"\n{n_one}/{len(rows)} parts give one connected shell; "
          f"throughput {tot['triangles'] / tot['build']:.0f} triangles/s")
    if args.fea:
        fea_check()
    return 0


def fea_check():
    """Built shells of the FEA fixtures' solids against the fixtures' hand-built
    mid-surfaces (same element size): ratio of the first five flexible frequencies."""
    from midsurf_lib.fea import fixtures as fx
    from midsurf_lib.fea.shell import ShellMesh, shell_modes

    cases = [
        ("plate 100x60x2", fx.plate_solid(100, 60, 2), fx.plate_shell(100, 60, 2, 2.0)),
        ("L-bracket 100x60x60, t 2", fx.l_bracket_solid(100, 60, 60, 2), fx.l_bracket_shell(100, 60, 60, 2, 2.0)),
        ("open box 80x60x40, t 2", fx.open_box_solid(80, 60, 40, 2), fx.open_box_shell(80, 60, 40, 2, 2.0)),
    ]
    print("\n| part | built triangles | fixture triangles | f1..f5 built / fixture - 1 [%] | max abs [%] |")
    print("|---|---:|---:|---|---:|")
    for name, solid, ref in cases:
        model = model_from_shape(solid, name=name)
        shell = build_midsurface(model, planar_groups(model, 2.1))
        mine = np.asarray(shell_modes(ShellMesh.from_midsurface(shell)).frequencies)[:5]
        theirs = np.asarray(shell_modes(ref).frequencies)[:5]
        rel = 100 * (mine / theirs - 1)
        txt = ", ".join(f"{r:+.3f}" for r in rel)
        print(f"| {name} | {shell.n_triangles} | {ref.n_triangles} | {txt} | {np.abs(rel).max():.3f} |")


if __name__ == "__main__":
    raise SystemExit(main())
