"""Pair-feature extraction: speed against OCCT, and growth with the face count.

Run: ``.venv/bin/python benchmarks/bench_features.py [--sizes 250 500 1000 2000] [--repeat 3]``

Part 1, the speed contract: on parts of about 250 faces (the generator's large ribbed
panel and the real parts of ``../shared/realdata`` with 200-300 faces), the time of
``compute_features`` (all criteria, shape vectors, topology and eta for all pairs)
against the time OCCT alone needs to read the same STEP file and tessellate it with the
kit's tolerances. Both are the best of ``--repeat`` runs taken in the same process, and
the ratio is printed.

Part 2, scaling: ``midsurf_lib.synth.ribbed_panel.make_large_part(n)`` for each size,
each in a fresh process, with per-stage times, the total, the peak of NumPy memory
traced during ``compute_features`` (tracemalloc) and the process' peak resident size.
Generated STEP files are kept in the system temporary folder between runs.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import resource
import sys
import tempfile
import time
from pathlib import Path

REAL = Path(__file__).resolve().parents[2] / "shared" / "realdata"
WORK = Path(tempfile.gettempdir()) / "midsurf_bench_features"


def large_part_step(n: int, seed: int = 0) -> Path:
    """STEP file of ``make_large_part(n, seed)``, generated once."""
    from midsurf_lib.brep import save_step
    from midsurf_lib.synth.ribbed_panel import make_large_part

    path = WORK / f"large_{n}_seed{seed}.step"
    if not path.exists():
        shape, _, _ = make_large_part(n, seed=seed)
        save_step(shape, path)
    return path


def occt_read_and_mesh(path: Path) -> float:
    """Seconds OCCT alone needs to read the file and tessellate it like the kit does."""
    from midsurf_lib.brep import occt_baseline_seconds

    return occt_baseline_seconds(path)


def contract_row(path: Path, repeat: int) -> dict:
    from midsurf_lib.brep import load_step
    from midsurf_lib.features import compute_features

    occt = min(occt_read_and_mesh(path) for _ in range(repeat))
    t0 = time.perf_counter()
    model = load_step(path)
    load = time.perf_counter() - t0
    feats = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        compute_features(model)
        feats.append(time.perf_counter() - t0)
    return {
        "part": path.stem,
        "faces": model.n_faces,
        "triangles": len(model.tri_faces),
        "occt": occt,
        "load": load,
        "features": min(feats),
        "ratio": min(feats) / occt,
    }


def _scaling_child(n: int, queue) -> None:
    import tracemalloc

    import numpy as np

    from midsurf_lib.brep import load_step
    from midsurf_lib.features import (
        FeatureConfig,
        compute_features,
        criteria,
        pair_index,
        shape,
        topology,
    )

    path = large_part_step(n)
    occt = occt_read_and_mesh(path)
    t0 = time.perf_counter()
    m = load_step(path)
    load = time.perf_counter() - t0
    cfg = FeatureConfig()
    stages = {}

    def timed(name, fn, *a, **k):
        t = time.perf_counter()
        out = fn(*a, **k)
        stages[name] = time.perf_counter() - t
        return out

    rays = timed("rays", criteria.cast_inward_rays, m, cfg.rays_per_face, cfg.ray_eps)
    timed(
        "distance", criteria.min_face_distance, m, rays.path_min, cfg.coarse_points, cfg.refine_radius,
        cfg.refine_points, rays.thickness, cfg.refine_thickness, cfg.refine_triangles,
    )
    pairs = pair_index(m.n_faces)
    desc = shape.face_shape_descriptors(m)
    timed("shape", shape.shape_vectors, desc, pairs)
    d = timed("hops", topology.hop_distances, m.n_faces, m.adj_edges)
    r = timed("routes", topology.route_sizes, d)
    timed("eta", topology.eta_features, d, m.adj_edges, r, pairs)
    del rays, d, r, desc, pairs
    tracemalloc.start()
    t0 = time.perf_counter()
    f = compute_features(m, cfg)
    total = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    queue.put(
        {
            "target": n,
            "faces": m.n_faces,
            "pairs": f.n_pairs,
            "triangles": len(m.tri_faces),
            "occt": occt,
            "load": load,
            "stages": stages,
            "features": total,
            "traced_peak_mb": peak / 2**20,
            "max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            "bundle_mb": len(f.to_bytes()) / 2**20,
            "finite": bool(np.all(np.isfinite(f.criteria))),
        }
    )


def scaling_row(n: int) -> dict:
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    proc = ctx.Process(target=_scaling_child, args=(n, queue))
    proc.start()
    out = queue.get()
    proc.join()
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[250, 500, 1000, 2000])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--contract-target", type=int, default=290, help="make_large_part target for the ~250-face part")
    ap.add_argument("--no-contract", action="store_true", help="only the scaling part")
    ap.add_argument("--json", default="", help="also write the raw numbers here")
    args = ap.parse_args(argv)
    WORK.mkdir(parents=True, exist_ok=True)

    parts = [] if args.no_contract else [large_part_step(args.contract_target)]
    if REAL.is_dir() and not args.no_contract:
        from midsurf_lib.brep import face_map, read_step_shape
        from midsurf_lib.errors import MidSurfError

        for p in sorted(REAL.glob("*.step")):
            try:
                if 200 <= face_map(read_step_shape(p)).Extent() <= 300:
                    parts.append(p)
            except MidSurfError as exc:  # broken files are not benchmark material
                print(f"skipping {p.name}: {exc}")
    rows = []
    if parts:
        print(f"## speed contract: compute_features vs OCCT read + tessellate (best of {args.repeat})")
        print("| part | faces | triangles | OCCT read+mesh [s] | load_step [s] | features [s] | features / OCCT |")
        print("|---|---:|---:|---:|---:|---:|---:|")
    for p in parts:
        r = contract_row(p, args.repeat)
        rows.append(r)
        print(
            f"| {r['part']} | {r['faces']} | {r['triangles']} | {r['occt']:.3f} | {r['load']:.3f} | "
            f"{r['features']:.3f} | **{r['ratio']:.2f}** |",
            flush=True,
        )

    print("\n## scaling with the face count (make_large_part, one fresh process per size)")
    print(
        "| faces | pairs | triangles | OCCT [s] | rays [s] | distance [s] | shape [s] | hops [s] | routes [s] | "
        "eta [s] | features [s] | features / OCCT | traced peak [MB] | max RSS [MB] | bundle [MB] |"
    )
    print("|" + "---:|" * 15)
    scale = []
    for n in args.sizes:
        r = scaling_row(n)
        scale.append(r)
        s = r["stages"]
        print(
            f"| {r['faces']} | {r['pairs']} | {r['triangles']} | {r['occt']:.2f} | {s['rays']:.2f} | "
            f"{s['distance']:.2f} | {s['shape']:.3f} | {s['hops']:.3f} | {s['routes']:.2f} | {s['eta']:.3f} | "
            f"{r['features']:.2f} | {r['features'] / r['occt']:.2f} | {r['traced_peak_mb']:.0f} | "
            f"{r['max_rss_mb']:.0f} | {r['bundle_mb']:.1f} |",
            flush=True,
        )
    if len(scale) >= 2:
        import math

        a, b = scale[0], scale[-1]
        k_t = math.log(b["features"] / a["features"]) / math.log(b["faces"] / a["faces"])
        k_m = math.log(b["traced_peak_mb"] / a["traced_peak_mb"]) / math.log(b["faces"] / a["faces"])
        print(f"\ngrowth exponents {a['faces']} -> {b['faces']} faces: time ~ N^{k_t:.2f}, traced memory ~ N^{k_m:.2f}")
    if args.json:
        Path(args.json).write_text(json.dumps({"contract": rows, "scaling": scale}, indent=1))


if __name__ == "__main__":
    sys.exit(main())
