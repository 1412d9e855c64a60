"""``--pairing best`` at the cost of about one shell (issue 35): time and choice per part.

For every part (default: the 20 of ``../shared/realdata``), measured in one run after
loading, features and the thickness histogram (shared by every path):

- ``best``: :func:`~midsurf_lib.shellcheck.best_shell` as ``midsurf midsurface`` runs it
  (candidates ranked by cheap checks, shells for the few in the running);
- ``alone``: the chosen candidate alone (its pairing, shell and report);
- ``common``: loading, features and the thickness histogram, which ``midsurface`` does
  on either path (the ratio "with the common part" is the whole command's);
- the choice of ``best`` before this change: :data:`RECORDED`, or with ``--exhaustive``
  every candidate's shell built (``exhaustive=True``) and the choice the key before
  issue 34 makes among them (connected per wall set, t*A/V bucket, weak groups, open
  junctions, exact deviation).

Prints one row per part (times, ratio best / alone, shells built, the two choices) and
the totals::

    nice -n 10 .venv/bin/python benchmarks/bench_best.py [--parts DIR] [--only NAME ...]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
REALDATA = REPO.parent / "shared" / "realdata"


#: The choice of ``best`` before this change on the 20 parts of ``../shared/realdata``, as
#: recorded in benchmarks/RESULTS.md ("The whole chain again, default pairing, both
#: models", bench_real_chain.py --lumps); ``--exhaustive`` recomputes it instead.
RECORDED = {
    "framework_desktop_blank_tile": "rules:midsurfer",
    "framework_expansion_card_plate": "rules:midsurfer",
    "framework_expansion_card_shell": "rules:midsurfer",
    "framework_l13_hinge_part0": "model",
    "framework_l13_hinge_part4": "rules:classical",
    "framework_l13_top_cover_full": "rules:midsurfer",
    "openamr_back_panel": "rules:midsurfer",
    "openamr_base": "rules:midsurfer",
    "openamr_bracket_pt242": "model",
    "openamr_camera_upper_body": "model",
    "openamr_cover": "model",
    "openamr_cover_pt243": "model",
    "openamr_front_panel": "rules:midsurfer",
    "openamr_lidar_support": "rules:midsurfer",
    "openamr_motor_bracket": "rules:midsurfer",
    "openamr_plastic_cover": "rules:midsurfer",
    "openamr_side_panel": "rules:midsurfer",
    "openamr_support": "model",
    "openamr_wheel_bracket_inner": "rules:midsurfer",
    "openamr_wheel_bracket_outer": "model",
}


def old_key(c: dict, idx: int) -> tuple:
    """The ``shell_quality_key`` before issue 34 (no one-piece or crack terms), on a built candidate."""
    vr = c.get("volume_ratio")
    dev = abs(1.0 - vr) if vr is not None else math.inf
    return (not c["connected_as_walls"], round(dev / 0.05) if math.isfinite(dev) else math.inf,
            c.get("weak_groups", 0) > 0, c["open_junctions"], dev, idx)  # fmt: skip


def old_choice(cands: list) -> str:
    """The candidate the old key picks among the exhaustive run's candidates (a candidate
    with the same groups as an earlier one has the same report: the earlier one wins)."""
    built = [(old_key(c, i), c["source"]) for i, c in enumerate(cands) if c.get("status") == "built"]
    return min(built)[1] if built else "-"


def run_part(step: Path, exhaustive: bool = False) -> dict:
    from midsurf_lib.brep import load_step
    from midsurf_lib.features import FeatureConfig, compute_features
    from midsurf_lib.shellcheck import best_shell, build_shell, groups_for, shell_report, wall_thickness

    t0 = time.perf_counter()
    model = load_step(step)
    feats = compute_features(model, FeatureConfig())
    t_dom = wall_thickness(model, feats).dominant
    t_common = time.perf_counter() - t0  # what `midsurface` does before pairing, on either path
    t0 = time.perf_counter()
    _, _, rep = best_shell(model, feats, thickness_mm=t_dom)
    t_best = time.perf_counter() - t0
    src = rep["pairing"]["source"].split(" (best of")[0]
    chosen = "model" if src.startswith("MidSurfNet") else src
    t0 = time.perf_counter()
    comp, info = groups_for(model, chosen.replace("rules:", ""), features=feats)
    shell = build_shell(model, comp, thickness_mm=t_dom)
    alone = shell_report(model, shell, comp, info)
    t_alone = time.perf_counter() - t0
    t_exh, old = math.nan, RECORDED.get(step.stem, "-")
    if exhaustive:
        t0 = time.perf_counter()
        _, _, rex = best_shell(model, feats, thickness_mm=t_dom, exhaustive=True)
        t_exh, old = time.perf_counter() - t0, old_choice(rex["pairing"]["candidates"])
    return {"part": step.stem, "common_s": t_common, "best_s": t_best, "alone_s": t_alone, "exhaustive_s": t_exh, "chosen": chosen,
            "built": rep["pairing"]["built"], "old": old,
            "why": rep["pairing"]["why"], "vr": rep["volume_ratio"], "vr_alone": alone["volume_ratio"],
            "pieces": rep["n_components"], "n_cands": len(rep["pairing"]["candidates"]),
            "stages": {c["source"]: {k: c[k] for k in ("pairing_s", "checks_s", "shell_s") if k in c}
                       for c in rep["pairing"]["candidates"]}, }  # fmt: skip


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--parts", default=str(REALDATA))
    ap.add_argument("--only", nargs="*", default=None)
    ap.add_argument("--exhaustive", action="store_true", help="also build every candidate's shell and take the old "
                    "key's choice among them (instead of the recorded choices)")
    args = ap.parse_args(argv)
    root = Path(args.parts)
    if not root.is_dir():
        print(f"{root}: real parts not present; nothing to do")
        return 0
    steps = sorted(root.glob("*.step"))
    if args.only:
        steps = [s for s in steps if s.stem in set(args.only)]
    print("| part | load, features, thickness [s] | best [s] | chosen alone [s] | best / alone | with the common part | "
          "every shell [s] | shells built | chosen | old best's choice | t*A/V | pieces |")
    print("|---|---:|---:|---:|---:|---:|---:|---|---|---|---:|---:|")
    rows = []
    run_part(steps[0])  # warm-up: the scorer, gmsh and the first-call imports, paid once by any path
    for step in steps:
        try:
            r = run_part(step, args.exhaustive)
        except Exception as exc:  # noqa: BLE001 - a benchmark row, not a library path
            print(f"| {step.stem} | error: {str(exc)[:120]} |")
            continue
        rows.append(r)
        same = "same" if r["old"] == r["chosen"] else f"**{r['old']}**"
        both = (r["common_s"] + r["best_s"]) / (r["common_s"] + r["alone_s"])
        print(f"| {r['part']} | {r['common_s']:.1f} | {r['best_s']:.1f} | {r['alone_s']:.1f} | {r['best_s'] / r['alone_s']:.2f} | {both:.2f} | "
              f"{r['exhaustive_s']:.1f} | {len(r['built'])} ({', '.join(r['built'])}) | {r['chosen']} | {same} | "
              f"{r['vr']:.3f} | {r['pieces']} |", flush=True)  # fmt: skip
    if not rows:
        return 1
    tb, ta, te, tc = (sum(r[k] for r in rows) for k in ("best_s", "alone_s", "exhaustive_s", "common_s"))
    ratios = sorted(r["best_s"] / r["alone_s"] for r in rows)
    diff = [r for r in rows if r["old"] != r["chosen"]]
    print(f"\n{len(rows)} parts: best {tb:.1f} s, chosen alone {ta:.1f} s (ratio of the sums {tb / ta:.2f}; per part "
          f"median {ratios[len(ratios) // 2]:.2f}, max {ratios[-1]:.2f}, {sum(x <= 1.5 for x in ratios)} of {len(rows)} "
          f"at most 1.5); with load, features and thickness ({tc:.1f} s) on both paths: {(tc + tb) / (tc + ta):.2f}, "
          f"{sum((r['common_s'] + r['best_s']) / (r['common_s'] + r['alone_s']) <= 1.5 for r in rows)} of {len(rows)} parts "
          f"at most 1.5; every shell built {te:.1f} s ({te / tb:.2f} x best); "
          f"{sum(len(r['built']) for r in rows)} shells built of {sum(r['n_cands'] for r in rows)} candidates; "
          f"{len(rows) - len(diff)} of {len(rows)} with the old best's choice")  # fmt: skip
    for r in rows:
        print(f"  {r['part']} stages [s]: {r['stages']}")
    for r in diff:
        print(f"  {r['part']}: old {r['old']}, now {r['chosen']}: {r['why']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
