"""The STEP -> shell -> modal chain on every real part: groups, shell components, gaps, rigid modes, freq-rel.

Runs ``midsurf modal PART --allow-open`` once per part in a child process with a wall-time
cap (a solid reference that does not finish in time is recorded as skipped, and the
shell alone is solved again), then writes one Markdown table from the per-part
``modal.json`` files::

    nice -n 10 .venv/bin/python benchmarks/bench_real_chain.py                 # all parts
    .venv/bin/python benchmarks/bench_real_chain.py --table-only               # redraw the table

Groups come from ``--pairing`` (default ``best``, as for ``midsurf modal``) or from ``--groups DIR`` (label files); the table names the source that gave
each part's groups (the winner for ``best``/``best-rule``) and how many lateral faces
the completion step added (only with ``--complete``).
The done-when counts of issue 17 are printed at the end: parts whose shell has one
connected component per wall set *and* exactly 6 rigid-body modes per component, or
whose open junctions are all named; parts with a solid reference whose first elastic
frequencies are all within 5 %.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
REALDATA = REPO.parent / "shared" / "realdata"
OUT = REPO / "benchmarks" / "real_chain"


def run_part(step: Path, out: Path, args) -> dict:
    base = [sys.executable, "-m", "midsurf_lib.cli", "modal", str(step), "--allow-open", "--modes", str(args.modes),
            "--out", str(out), "--max-solid-dof", str(args.max_solid_dof), "--max-elements", str(args.max_elements)]  # fmt: skip
    base += ["--groups", str(args.groups)] if args.groups else ["--pairing", args.pairing]
    base += ["--complete"] if args.complete else []
    base += ["--lumps"] if args.lumps else []
    t0 = time.perf_counter()
    note = ""
    try:
        proc = subprocess.run(base, cwd=REPO, capture_output=True, text=True, timeout=args.part_timeout)
        rc = proc.returncode
        tail = (proc.stderr or proc.stdout)[-400:]
    except subprocess.TimeoutExpired:
        note = f"solid reference skipped: not done within the {args.part_timeout:.0f} s cap"
        proc = subprocess.run(base + ["--shell-only"], cwd=REPO, capture_output=True, text=True, timeout=args.part_timeout)
        rc = proc.returncode
        tail = (proc.stderr or proc.stdout)[-400:]
    wall = time.perf_counter() - t0
    path = out / "modal.json"
    res = json.loads(path.read_text()) if path.exists() and rc == 0 else {"error": tail.strip()}
    if note:
        res.setdefault("solid", {})["skipped"] = note
    res["wall_s"] = wall
    res["rc"] = rc
    path.parent.mkdir(parents=True, exist_ok=True)
    (out / "bench.json").write_text(json.dumps(res, indent=1))
    return res


def row(name: str, res: dict) -> dict:
    if "shell_report" not in res:
        return {"part": name, "error": res.get("error", "?")[-160:]}
    rep, sh, so = res["shell_report"], res.get("shell", {}), res.get("solid", {})
    cmp = res.get("comparison")
    mcmp, mx = res.get("comparison_mixed"), res.get("mixed", {})
    oj = rep["open_junctions"]
    n_rigid = sh.get("n_rigid")
    comps = rep["n_components"]
    connected = rep["connected_as_walls"]
    rigid_ok = n_rigid == 6 * comps
    src = rep.get("pairing", {}).get("source", "")
    src = "model" if src.startswith("MidSurfNet") else src.split(" ")[0].replace("rules:", "")
    return {
        "part": name,
        "source": src,
        "completed": len(rep.get("pairing", {}).get("completed_faces", [])),
        "faces": rep["n_faces"],
        "groups": rep["n_groups"],
        "lateral": rep.get("n_lateral_faces"),
        "tris": rep["n_triangles"],
        "h": rep["element_size_mm"],
        "comps": comps,
        "wall_sets": rep["n_wall_sets"],
        "open": len(oj),
        "max_gap": max((j["size_mm"] for j in oj), default=0.0),
        "tAV": rep.get("volume_ratio"),
        "rigid": n_rigid,
        "shell_dof": sh.get("n_dof"),
        "shell_s": sh.get("seconds"),
        "solid_dof": so.get("n_dof"),
        "solid_s": so.get("seconds"),
        "solid_note": so.get("skipped", ""),
        "freq_rel": cmp["freq_rel"] if cmp else None,
        "max_err": cmp["max_rel_error"] if cmp else None,
        "n_cmp": len(cmp["modes"]) if cmp else 0,
        "matching": cmp["matching"] if cmp else "",
        "chain_ok": bool((connected and rigid_ok) or (not connected and len(oj) > 0)),
        "connected_ok": bool(connected and rigid_ok),
        "within5": bool(cmp and cmp["max_rel_error"] <= 0.05),
        "lumps": "mixed" in res,
        "mixed_dof": mx.get("n_dof"),
        "narrow": mx.get("n_narrow_triangles"),
        "mixed_tris": mx.get("n_shell_triangles"),
        "mixed_note": mx.get("skipped", ""),
        "lump_share": mx["lateral_volume_mm3"] / rep["solid_volume_mm3"] if "lateral_volume_mm3" in mx else None,
        "mixed_rigid": mx.get("n_rigid"),
        "mixed_freq_rel": mcmp["freq_rel"] if mcmp else None,
        "mixed_max_err": mcmp["max_rel_error"] if mcmp else None,
        "mixed_matching": mcmp["matching"] if mcmp else "",
        "within5_mixed": bool(mcmp and mcmp["max_rel_error"] <= 0.05),
    }


def lumps_table(rows) -> str:
    """The shell-with-lumps columns (``--lumps``) beside the shell's error."""
    head = ["part", "shell freq-rel", "shell max err", "lumps DOF / solid DOF", "lump volume / V", "narrow triangles lumped",
            "shell triangles after splitting the tied ones", "rigid modes", "lumps freq-rel", "lumps max err", "MAC-matched"]  # fmt: skip
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    pct = lambda x: "-" if x is None else f"{100 * x:.2f} %"  # noqa: E731
    for r in rows:
        if "error" in r or not r.get("lumps"):
            continue
        if r["mixed_dof"] is None:
            out.append(f"| {r['part']} | {pct(r['freq_rel'])} | {pct(r['max_err'])} | skipped ({r['mixed_note'][:80]}) |"
                       + " |" * (len(head) - 4))  # fmt: skip
            continue
        share = "-" if r["lump_share"] is None else f"{r['lump_share']:.3f}"
        narrow = "-" if r.get("narrow") is None else f"{r['narrow']} of {r['tris']}"
        out.append(f"| {r['part']} | {pct(r['freq_rel'])} | {pct(r['max_err'])} | {r['mixed_dof']} / {r['solid_dof']} | "
                   f"{share} | {narrow} | {r.get('mixed_tris') or '-'} | {r['mixed_rigid']} | {pct(r['mixed_freq_rel'])} | {pct(r['mixed_max_err'])} | {r['mixed_matching']} |")
    return "\n".join(out)


def table(rows) -> str:
    head = ["part", "groups from", "faces", "groups", "completed", "lateral", "triangles", "h [mm]", "shell comps / wall sets", "open junctions (max gap mm)",
            "tA/V", "rigid modes", "shell DOF / s", "solid DOF / s", "freq-rel", "max err", "MAC-matched"]  # fmt: skip
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        if "error" in r:
            out.append(f"| {r['part']} | error: {r['error'].splitlines()[-1] if r['error'] else ''} |" + " |" * (len(head) - 2))
            continue
        note = r["solid_note"].split("; ")[0].replace(str(REPO.parent) + "/shared/realdata/", "")
        solid = f"{r['solid_dof']} / {r['solid_s']:.0f}" if r["solid_dof"] else f"skipped ({note[:110]})"
        fr = f"{100 * r['freq_rel']:.2f} % ({r['n_cmp']})" if r["freq_rel"] is not None else "-"
        me = f"{100 * r['max_err']:.2f} %" if r["max_err"] is not None else "-"
        out.append(
            f"| {r['part']} | {r['source']} | {r['faces']} | {r['groups']} | {r['completed']} | {r['lateral']} | {r['tris']} | {r['h']:.3g} | {r['comps']} / {r['wall_sets']} | "
            f"{r['open']} ({r['max_gap']:.3g}) | {'' if r['tAV'] is None else format(r['tAV'], '.3f')} | {r['rigid']} | "
            f"{r['shell_dof']} / {r['shell_s']:.0f} | {solid} | {fr} | {me} | {r['matching']} |"
        )
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--realdata", default=str(REALDATA))
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--pairing", default="best")
    ap.add_argument("--groups", default=None, help="folder of NAME.txt label files instead of --pairing")
    ap.add_argument("--complete", action="store_true", help="pass --complete (add lateral faces that continue a group's side)")
    ap.add_argument("--modes", type=int, default=6)
    ap.add_argument("--max-solid-dof", type=int, default=400_000)
    ap.add_argument("--max-elements", type=int, default=15_000)
    ap.add_argument("--part-timeout", type=float, default=600.0)
    ap.add_argument("--only", nargs="*", default=None, help="part names (stems) to run")
    ap.add_argument("--table-only", action="store_true", help="only redraw the table from the stored JSON files")
    ap.add_argument("--lumps", action="store_true", help="pass --lumps (also solve the shell with tied solid lumps)")
    args = ap.parse_args(argv)
    root, out = Path(args.realdata), Path(args.out)
    if not root.is_dir():
        print(f"{root}: real parts not present; nothing to do")
        return 0
    steps = sorted(root.glob("*.step"))
    if args.only:
        steps = [s for s in steps if s.stem in set(args.only)]
    if not args.table_only:
        for k, step in enumerate(steps, 1):
            print(f"[{k}/{len(steps)}] {step.stem} ...", end=" ", flush=True)
            res = run_part(step, out / step.stem, args)
            r = row(step.stem, res)
            print(f"{res['wall_s']:.0f} s: " + (r.get("error", "")[-120:] if "error" in r else
                  f"comps {r['comps']}/{r['wall_sets']}, open {r['open']}, rigid {r['rigid']}, "
                  f"freq-rel {r['freq_rel']}, solid {r['solid_dof'] or r['solid_note']}"), flush=True)  # fmt: skip
    rows = []
    for step in sorted(root.glob("*.step")):
        p = out / step.stem / "bench.json"
        if p.exists():
            rows.append(row(step.stem, json.loads(p.read_text())))
    print()
    print(table(rows))
    ok = [r for r in rows if r.get("chain_ok")]
    conn = [r for r in rows if r.get("connected_ok")]
    with_solid = [r for r in rows if r.get("freq_rel") is not None]
    w5 = [r for r in with_solid if r["within5"]]
    print(f"\n{len(rows)} parts: {len(conn)} connected (one component per wall set, 6 rigid modes each); "
          f"{len(ok)} connected or with every open junction named; "
          f"{len(with_solid)} with a solid reference, {len(w5)} of them with all compared elastic modes within 5 %")  # fmt: skip
    mixed = [r for r in rows if r.get("mixed_freq_rel") is not None]
    if mixed:
        print()
        print(lumps_table(rows))
        print(f"\nshell with lumps: {len(mixed)} compared with the solid, "
              f"{sum(r['within5_mixed'] for r in mixed)} with all compared elastic modes within 5 % "
              f"(the shell alone: {sum(r['within5'] for r in mixed)} of the same parts)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
