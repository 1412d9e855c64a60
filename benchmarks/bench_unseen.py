"""STEP to a checked shell on real parts the kit never tuned on (issue 34).

Parts from ``../shared/realdata_sheet`` and ``../shared/realdata_more`` (never
``../shared/realdata``, where the kit's defaults were tuned), chosen by the catalogue
alone (``SOURCES.tsv``: a wall-like kind, at most 150 faces, a diagonal 25 to 60
thicknesses ``t0 = 2V/A`` so that the solid reference fits the default budget, at most
two parts per source repository), before any was run. Per part, in child processes, with default options:

1. ``midsurf midsurface PART --out D/PART.vtu --png D/PART.png`` (the verdict, warnings,
   thickness classes; the PNG to look at);
2. ``midsurf modal PART --from-json D/PART.json --lumps --out D/modal`` (the same shell,
   not paired or meshed again; exit 3 when it refuses the shell, with the reason).

Prints one table (shell alone and ``--lumps`` against the solid, DOF ratios, how the modes
were matched) and the done-when counts of issue 34::

    nice -n 10 .venv/bin/python benchmarks/bench_unseen.py [--only NAME ...] [--table-only]
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
SHARED = REPO.parent / "shared"
OUT = Path("/tmp/midsurf_unseen")
KINDS = ("bent_sheet_metal", "flat_plate", "molded_shell", "enclosure")


def pick(max_faces: int = 150, lo: float = 25.0, hi: float = 60.0, per_repo: int = 2) -> list[Path]:
    """The parts of the two catalogues that pass the selection rule, at most ``per_repo``
    per source repository (the first by name), sorted by name."""
    out, seen = [], {}
    for d in ("realdata_sheet", "realdata_more"):
        tsv = SHARED / d / "SOURCES.tsv"
        if not tsv.is_file():
            continue
        for r in csv.DictReader(tsv.open(), delimiter="\t"):
            try:
                ratio = float(r["bbox_diag_mm"]) / float(r["t0_mm"])
                nf = int(r["n_faces"])
            except (KeyError, ValueError):
                continue
            if r.get("kind") in KINDS and nf <= max_faces and lo <= ratio <= hi:
                out.append((r["source_repo"], SHARED / d / r["file"]))
    keep = []
    for repo, p in sorted(out, key=lambda x: x[1].stem):
        seen[repo] = seen.get(repo, 0) + 1
        if seen[repo] <= per_repo:
            keep.append(p)
    return keep


def run_part(step: Path, d: Path, timeout: float) -> dict:
    d.mkdir(parents=True, exist_ok=True)
    cli = [sys.executable, "-m", "midsurf_lib.cli"]
    t0 = time.perf_counter()
    ms = subprocess.run(cli + ["midsurface", str(step), "--out", str(d / f"{step.stem}.vtu"), "--png", str(d / f"{step.stem}.png")],
                        cwd=REPO, capture_output=True, text=True, timeout=timeout)  # fmt: skip
    res = {"midsurface_rc": ms.returncode, "midsurface_s": time.perf_counter() - t0, "midsurface_out": ms.stdout[-3000:]}
    if ms.returncode != 0:
        res["error"] = (ms.stderr or ms.stdout).strip().splitlines()[-1][-300:]
        return res
    t0 = time.perf_counter()
    try:
        mo = subprocess.run(cli + ["modal", str(step), "--from-json", str(d / f"{step.stem}.json"), "--lumps", "--out",
                                   str(d / "modal"), "--quiet"], cwd=REPO, capture_output=True, text=True, timeout=timeout)  # fmt: skip
        res["modal_rc"] = mo.returncode
        if mo.returncode not in (0, 3):
            res["error"] = (mo.stderr or mo.stdout).strip().splitlines()[-1][-300:]
    except subprocess.TimeoutExpired:
        res["modal_rc"], res["error"] = None, f"modal not done within {timeout:.0f} s"
    res["modal_s"] = time.perf_counter() - t0
    mj = d / "modal" / "modal.json"
    if mj.is_file():
        res["modal"] = json.loads(mj.read_text())
    res["report"] = json.loads((d / f"{step.stem}.json").read_text())
    return res


def row(name: str, res: dict) -> dict:
    rep = res.get("report", {})
    mo = res.get("modal", {})
    sh, so, mx = mo.get("shell", {}), mo.get("solid", {}), mo.get("mixed", {})
    c, cm = mo.get("comparison"), mo.get("comparison_mixed")
    v = rep.get("verdict", {})
    sec = len(rep.get("thickness_classes", []))
    src = rep.get("pairing", {}).get("source", "")
    src = "model" if src.startswith("MidSurfNet") else src
    return {"part": name, "error": res.get("error", ""), "source": src.split(" (best")[0].replace("rules:", ""),
            "built": len(rep.get("pairing", {}).get("built", [])), "status": v.get("status", ""),
            "solvable": v.get("solvable"), "warnings": v.get("warnings", []), "cracks": len(rep.get("cracks", [])),
            "tAV": rep.get("volume_ratio"), "sections": sec, "tris": rep.get("n_triangles"),
            "refused": res.get("modal_rc") == 3, "refusal": mo.get("error", ""), "rigid": sh.get("n_rigid"),
            "pieces": sh.get("n_components"), "mech": len(sh.get("near_mechanisms", [])),
            "shell_dof": sh.get("n_dof"), "solid_dof": so.get("n_dof"), "solid_note": so.get("skipped", ""),
            "mixed_dof": mx.get("n_dof"),
            "err": None if not c else c["max_rel_error"], "mean": None if not c else c["freq_rel"],
            "match": "" if not c else c["matching"] + (f" (-{len(c.get('excluded', []))} spurious)" if c.get("excluded") else ""),
            "err_l": None if not cm else cm["max_rel_error"], "mean_l": None if not cm else cm["freq_rel"],
            "match_l": "" if not cm else cm["matching"] + (f" (-{len(cm.get('excluded', []))} spurious)" if cm.get("excluded") else ""),
            "s": res.get("midsurface_s", 0) + res.get("modal_s", 0)}  # fmt: skip


def table(rows) -> str:
    pct = lambda x: "-" if x is None else f"{100 * x:.2f} %"  # noqa: E731
    head = ["part", "groups from (shells built)", "verdict", "warnings", "tA/V", "sections", "triangles", "rigid",
            "shell DOF / solid DOF", "shell: mean / worst", "matched", "lumps DOF", "lumps: mean / worst", "matched", "s"]  # fmt: skip
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        if r["error"] and not r["status"]:
            out.append(f"| {r['part']} | error: {r['error'][:160]} |" + " |" * (len(head) - 2))
            continue
        ratio = f"{r['shell_dof']} / {r['solid_dof']}" if r["solid_dof"] else f"{r['shell_dof'] or '-'} / skipped ({r['solid_note'][:70]})"
        status = r["status"].split(":")[0] + (f" ({r['refusal'][:0]}refused by modal)" if r["refused"] else "")
        warn = "; ".join(w[:70] for w in r["warnings"]) or "-"
        out.append(f"| {r['part']} | {r['source']} ({r['built']}) | {status} | {warn} | "
                   f"{'-' if r['tAV'] is None else format(r['tAV'], '.3f')} | {r['sections']} | {r['tris']} | {r['rigid']} | {ratio} | "
                   f"{pct(r['mean'])} / {pct(r['err'])} | {r['match']} | {r['mixed_dof'] or '-'} | {pct(r['mean_l'])} / {pct(r['err_l'])} | "
                   f"{r['match_l']} | {r['s']:.0f} |")  # fmt: skip
    return "\n".join(out)


def counts(rows) -> str:
    ok = [r for r in rows if r["status"]]
    solid = [r for r in ok if r["err"] is not None]
    fair = [r for r in solid if r["solid_dof"] and r["shell_dof"] and r["solid_dof"] >= 5 * r["shell_dof"]]
    fair_l = [r for r in rows if r["err_l"] is not None and r["mixed_dof"] and r["solid_dof"] >= 5 * r["mixed_dof"]]
    one = [r for r in ok if r["solvable"] and r["rigid"] == 6]
    refused = [r for r in ok if r["refused"]]
    warned_v = [r for r in ok if any("t*A/V" in w for w in r["warnings"])]
    return (f"{len(rows)} parts, {len(ok)} with a shell: {len(one)} one piece with six rigid modes, {len(refused)} refused "
            f"by modal with the reason (the same verdict as midsurface's), {sum(r['cracks'] > 0 for r in ok)} with a crack "
            f"inside a wall reported, {len(warned_v)} warned for t*A/V; sections max {max((r['sections'] for r in ok), default=0)}; "
            f"{len(solid)} compared with a solid: shell alone within 5 % on every compared mode "
            f"{sum(r['err'] <= 0.05 for r in fair)} of {len(fair)} (parts with >= 5x fewer DOF than the solid), "
            f"with lumps {sum(r['err_l'] <= 0.05 for r in fair_l)} of {len(fair_l)}; MAC-matched: shell "
            f"{sum(r['match'].startswith('mac') for r in solid)} of {len(solid)}, lumps "
            f"{sum(r['match_l'].startswith('mac') for r in rows if r['err_l'] is not None)} of "
            f"{sum(r['err_l'] is not None for r in rows)} (the rest say so)")  # fmt: skip


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--only", nargs="*", default=None)
    ap.add_argument("--timeout", type=float, default=600.0)
    ap.add_argument("--table-only", action="store_true")
    ap.add_argument("--skip-done", action="store_true", help="skip parts whose bench.json is already there")
    args = ap.parse_args(argv)
    steps = pick()
    if not steps:
        print("no parts of ../shared/realdata_sheet or ../shared/realdata_more present; nothing to do")
        return 0
    out = Path(args.out)
    todo = [s for s in steps if s.stem in set(args.only)] if args.only else steps
    if not args.table_only:
        for k, step in enumerate(todo, 1):
            if args.skip_done and (out / step.stem / "bench.json").is_file():
                continue
            print(f"[{k}/{len(todo)}] {step.stem} ...", end=" ", flush=True)
            try:
                res = run_part(step, out / step.stem, args.timeout)
            except subprocess.TimeoutExpired:
                res = {"error": f"midsurface not done within {args.timeout:.0f} s"}
            (out / step.stem).mkdir(parents=True, exist_ok=True)
            (out / step.stem / "bench.json").write_text(json.dumps(res, indent=1))
            r = row(step.stem, res)
            print(f"{r['s']:.0f} s: {r['error'][:100] or r['status'][:40]}, worst {r['err']}, lumps {r['err_l']}", flush=True)
    rows = [row(s.stem, json.loads((out / s.stem / "bench.json").read_text())) for s in steps
            if (out / s.stem / "bench.json").is_file()]  # fmt: skip
    print()
    print(table(rows))
    print()
    print(counts(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
