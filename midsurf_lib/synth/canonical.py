"""``synth-3`` canonical family: randomised plain plates, holed plates, profiles, boxes, tubes.

The ``synth-2`` families build every wall with features (holes, ribs, cut-outs, steps),
so the shipped scorer never saw a pair whose *topology* is ambiguous: in a plain plate
the two skins and the two pairs of side faces look exactly alike in the face-adjacency
graph (four neighbours each, all plane, all convex 90-degree edges), and only the
geometry can tell the thin axis. This family adds such parts, drawn at random:

* ``plate``: a ``a x b x t`` plate, plain or with drilled / countersunk / counterbored
  holes, slots, chamfered or filleted edges (at 0.1x-10x scale);
* ``profile``: an extruded open sheet profile of 2-5 legs with fold angles of 30-150
  degrees, sharp or bent (inner radius 0.5-3 t);
* ``box``: a shelled open box (sharp corners), wall t;
* ``tube``: a round tube;
* ``ribbed``: a plate with 1-3 ribs of their own thickness (multi-wall when they differ);
* ``block``: a thick block (no wall, no label: a negative example).

Labels are by construction: each builder knows where its walls are and returns a probe
point inside every face of every group side (as :mod:`midsurf_lib.realbench.sanity`
does for the fixed sanity parts). The probes are mapped to canonical face ids of the
written STEP, and the relations of a group are all ``(a, b)`` with ``a`` on one side and
``b`` on the other (every pair of these builders opposes directly).

The fixed sanity parts of :mod:`midsurf_lib.realbench.sanity` are *not* drawn here:
parameters are random (seeded), so a sanity part is never a training model.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

__all__ = ["build_canonical", "generate_canonical", "CANONICAL_TYPES"]

CANONICAL_TYPES = ("plate", "profile", "box", "tube", "ribbed", "block")
_WEIGHTS = (0.34, 0.30, 0.12, 0.08, 0.10, 0.06)


def _plate_part(rng, s):
    import cadquery as cq

    a, b = rng.uniform(30, 150) * s, rng.uniform(20, 120) * s
    t = rng.uniform(0.5, 5.0) * s
    t = min(t, 0.15 * min(a, b))
    wp = cq.Workplane("XY").box(a, b, t)
    feature = rng.choice(["plain", "plain", "drilled", "countersunk", "counterbored", "slot", "chamfer", "fillet"])
    top_extra = []
    params = {"type": "plate", "a": a, "b": b, "t": t, "feature": str(feature)}
    if feature in ("drilled", "countersunk", "counterbored", "slot"):
        d = rng.uniform(2 * t, 0.12 * min(a, b)) if feature != "slot" else rng.uniform(1.5 * t, 0.1 * min(a, b))
        d = max(d, 0.5 * t)
        k = int(rng.integers(1, 7))
        xs = rng.uniform(-0.35 * a, 0.35 * a, size=k)
        ys = rng.uniform(-0.35 * b, 0.35 * b, size=k)
        pts = []
        for x, y in zip(xs, ys):  # keep holes apart and away from the probe at the centre
            if math.hypot(x, y) < 5 * d or any(math.hypot(x - p, y - q) < 6 * d for p, q in pts):
                continue
            pts.append((float(x), float(y)))
        if not pts:
            pts = [(0.3 * a, 0.3 * b)]
        top = wp.faces(">Z").workplane()
        params.update(hole_d=d, holes=len(pts))
        if feature == "drilled":
            wp = top.pushPoints(pts).hole(d)
        elif feature == "countersunk":
            wp = top.pushPoints(pts).cskHole(d, 1.8 * d, 90)
        elif feature == "counterbored":
            depth = rng.uniform(0.3, 0.6) * t
            cb = 2.0 * d
            wp = top.pushPoints(pts).cboreHole(d, cb, depth)
            # floor probe: midway across the annulus, at the floor's height
            top_extra = [(x + 0.75 * d, y, t / 2 - depth) for x, y in pts]
            params.update(cbore_depth=depth)
        else:
            length = d * rng.uniform(1.5, 2.5)
            wp = top.pushPoints(pts).slot2D(length, d, float(rng.uniform(0, 180))).cutThruAll()
    elif feature == "chamfer":
        c = rng.uniform(0.2, 0.6) * t
        wp = wp.edges(str(rng.choice([">Z and >X", "<Z and <Y", ">Z"]))).chamfer(c)
    elif feature == "fillet":
        wp = wp.edges("|Z").fillet(rng.uniform(0.05, 0.3) * min(a, b))
    groups = [([(0.0, 0.0, t / 2)] + top_extra, [(0.0, 0.0, -t / 2)])]  # probes at the centre, kept free
    return wp, groups, params, [t]


def _profile_part(rng, s):
    from midsurf_lib.synth.probes import bend_probes, leg_probes, open_profile

    legs = int(rng.integers(2, 6))
    t = rng.uniform(0.5, 4.0) * s
    pts = [(0.0, 0.0)]
    ang = float(rng.uniform(0, 2 * math.pi))
    for k in range(legs):
        length = rng.uniform(max(6 * t, 12 * s), 80 * s)
        x, z = pts[-1]
        pts.append((x + length * math.cos(ang), z + length * math.sin(ang)))
        turn = math.radians(rng.uniform(30, 135)) * rng.choice([-1, 1])
        ang += turn
    radius = 0.0 if rng.random() < 0.5 else float(rng.uniform(0.5, 3.0) * t)
    depth = rng.uniform(15, 120) * s
    wp = open_profile(pts, radius, t=t, depth=depth)
    groups = list(leg_probes(pts, t=t, y=-depth / 2))
    if radius > 0:
        groups += list(bend_probes(pts, radius, t=t, y=-depth / 2))
    params = {"type": "profile", "legs": legs, "t": t, "radius": radius, "depth": depth}
    return wp, groups, params, [t]


def _box_part(rng, s):
    import cadquery as cq

    a, b, h = rng.uniform(20, 120) * s, rng.uniform(20, 120) * s, rng.uniform(10, 80) * s
    t = rng.uniform(0.5, 4.0) * s
    t = min(t, 0.1 * min(a, b, h))
    outer = cq.Workplane("XY").box(a, b, h)
    inner = cq.Workplane("XY").box(a - 2 * t, b - 2 * t, h).translate((0, 0, t))
    wp = outer.cut(inner)
    z = 0.1 * h
    groups = [
        ([(0.0, 0.0, -h / 2)], [(0.0, 0.0, -h / 2 + t)]),
        ([(a / 2, 0.0, z)], [(a / 2 - t, 0.0, z)]),
        ([(-a / 2, 0.0, z)], [(-a / 2 + t, 0.0, z)]),
        ([(0.0, b / 2, z)], [(0.0, b / 2 - t, z)]),
        ([(0.0, -b / 2, z)], [(0.0, -b / 2 + t, z)]),
    ]
    return wp, groups, {"type": "box", "a": a, "b": b, "h": h, "t": t}, [t]


def _tube_part(rng, s):
    import cadquery as cq

    r = rng.uniform(5, 50) * s
    t = min(rng.uniform(0.5, 4.0) * s, 0.3 * r)
    length = rng.uniform(2 * r, 150 * s)
    wp = cq.Workplane("XY").circle(r).circle(r - t).extrude(length)
    groups = [([(r, 0.0, length / 2)], [(r - t, 0.0, length / 2)])]
    return wp, groups, {"type": "tube", "r": r, "t": t, "length": length}, [t]


def _ribbed_part(rng, s):
    import cadquery as cq

    a, b = rng.uniform(60, 150) * s, rng.uniform(40, 120) * s
    t = rng.uniform(1.0, 4.0) * s
    tr = t if rng.random() < 0.5 else rng.uniform(0.6, 1.6) * t
    h = rng.uniform(4, 12) * t
    k = int(rng.integers(1, 4))
    wp = cq.Workplane("XY").box(a, b, t)
    ys = np.linspace(-0.3 * b, 0.3 * b, k) if k > 1 else np.array([0.2 * b])
    groups = []
    for y in ys:
        rib = cq.Workplane("XY").box(0.8 * a, tr, h).translate((0.0, float(y), t / 2 + h / 2))
        wp = wp.union(rib)
        groups.append(([(0.0, float(y) - tr / 2, t / 2 + h / 2)], [(0.0, float(y) + tr / 2, t / 2 + h / 2)]))
    # the top skin is one face (ribs stop short of the ends); the probe sits between ribs
    gap_y = float((ys[0] + (-b / 2)) / 2)
    groups.insert(0, ([(0.0, gap_y, t / 2)], [(0.0, gap_y, -t / 2)]))
    return wp, groups, {"type": "ribbed", "t": t, "rib_t": tr, "ribs": k}, sorted({round(t, 6), round(tr, 6)})


def _block_part(rng, s):
    import cadquery as cq

    a = rng.uniform(10, 60) * s
    b = a * rng.uniform(0.8, 1.25)
    h = max(a, b) * rng.uniform(0.8, 1.25)  # about as thick as wide in every direction: no wall
    return cq.Workplane("XY").box(a, b, h), [], {"type": "block", "a": a, "b": b, "h": h}, []


_BUILDERS = {
    "plate": _plate_part,
    "profile": _profile_part,
    "box": _box_part,
    "tube": _tube_part,
    "ribbed": _ribbed_part,
    "block": _block_part,
}


def build_canonical(seed: int, index: int, attempt: int = 0):
    """One random canonical part: ``(solid, groups_by_probe, params, thicknesses)``."""
    import cadquery as cq

    rng = np.random.default_rng([seed, index, attempt, 3])
    kind = str(rng.choice(CANONICAL_TYPES, p=_WEIGHTS))
    scale = float(10 ** rng.uniform(-1, 1)) if rng.random() < 0.3 else 1.0
    wp, groups, params, th = _BUILDERS[kind](rng, scale)
    solids = wp.solids().vals()
    if len(solids) != 1 or not solids[0].isValid():
        raise ValueError(f"{kind}: not one valid solid")
    params["scale"] = scale
    return solids[0], groups, params, th


def generate_canonical(out, n: int, seed: int = 3, progress: bool = True) -> list[str]:
    """Write ``n`` canonical parts as a MidSurf folder (``canon_NNNNN``), split 80/10/10."""
    from midsurf_lib.brep import load_step, save_step
    from midsurf_lib.compose import compose
    from midsurf_lib.dataset import ModelMeta, atomic_write_text, write_relations, write_split
    from midsurf_lib.synth.probes import probe_faces

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    names = []
    for i in range(n):
        name = f"canon_{i:05d}"
        names.append(name)
        if (out / f"{name}.json").exists():
            continue
        for attempt in range(20):
            try:
                solid, groups, params, th = build_canonical(seed, i, attempt)
                save_step(solid.wrapped, out / f"{name}.step")
                model = load_step(out / f"{name}.step", name=name)
                rel = set()
                ok = True
                for pa, pb in groups:
                    fa, fb = set(probe_faces(model, pa)), set(probe_faces(model, pb))
                    if fa & fb:
                        ok = False
                    rel |= {tuple(sorted((x, y))) for x in fa for y in fb}
                comp = compose(sorted(rel))
                if not ok or not comp.is_valid or len(comp.groups) != len(groups):
                    raise ValueError("probes did not give distinct groups")
                break
            except Exception:  # noqa: BLE001 - a failed draw is redrawn, like synth-2
                continue
        else:
            raise RuntimeError(f"{name}: no valid part in 20 attempts")
        category = "constant" if len(th) <= 1 else "variable"
        meta = ModelMeta(
            category=category,
            multi_wall=len(th) > 1,
            generator="canonical",
            parameters={k: (float(v) if isinstance(v, (float, np.floating)) else v) for k, v in params.items()},
            thicknesses=tuple(float(x) for x in th),
            n_faces=model.n_faces,
            extra={"kind": "synth-3", "seed": seed, "index": i, "attempt": attempt},
        )
        write_relations(out / f"{name}.txt", sorted(rel))
        atomic_write_text(out / f"{name}.json", json.dumps(meta.to_json(), indent=1, sort_keys=True) + "\n")
        if progress:
            print(f"{name} {params['type']:8s} N={model.n_faces:3d} R={len(rel):3d} G={len(comp.groups)}", flush=True)
    k_val, k_test = max(1, n // 10), max(1, n // 10)
    write_split(out, {"train": names[: n - k_val - k_test], "val": names[n - k_val - k_test : n - k_test], "test": names[n - k_test :]})
    return names
