"""``midsurf midsurface`` and ``midsurf modal``: a STEP file to a checked shell model.

::

    midsurf midsurface PART.step --out PART.inp [--png P] [--html H] [--mesh-size S]
                       [--pairing best|best-rule|model|midsurfer|classical|woo] [--groups FILE]
    midsurf midsurface parts/ --out shells/ --format bdf        (one mesh + JSON per part)
    midsurf modal PART.step [--modes K] [--shell-only] [--groups FILE] [--out DIR]

The chain and its reports live in :mod:`midsurf_lib.shellcheck`; this module parses the
arguments, loops over the parts and writes the files (through :mod:`midsurf_lib.io`).
Heavy libraries (gmsh, pyvista, torch) are imported inside the commands only.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from midsurf_lib.errors import MidSurfError

__all__ = ["register", "expand_steps", "cmd_midsurface", "cmd_modal", "pair_many", "EXIT_NOT_CONNECTED"]

#: Exit status of ``midsurf modal`` when the shell is not connected (no solve done).
EXIT_NOT_CONNECTED = 3
MESH_FORMATS = ("inp", "bdf", "vtu")
STEP_SUFFIXES = (".step", ".stp")


def expand_steps(items) -> list[Path]:
    """STEP files named or contained (not recursively) in the given paths, in order."""
    out: list[Path] = []
    for it in items:
        p = Path(it)
        if p.is_dir():
            found = sorted(q for q in p.iterdir() if q.is_file() and q.suffix.lower() in STEP_SUFFIXES)
            if not found:
                raise MidSurfError(f"{p}: folder holds no .step/.stp file")
            out += found
        elif p.is_file():
            out.append(p)
        else:
            raise MidSurfError(f"{p}: no such STEP file or folder")
    seen, uniq = set(), []
    for p in out:
        if p.resolve() not in seen:
            seen.add(p.resolve())
            uniq.append(p)
    return uniq


def _progress(iterable, total: int, enabled: bool):
    if not enabled or total < 2:
        return iterable
    from tqdm import tqdm

    return tqdm(iterable, total=total, unit="part", file=sys.stderr, dynamic_ncols=True)


def _groups_file_for(groups_arg, step: Path, batch: bool):
    """The groups file of one part: the given file, or NAME.txt / NAME.json in a folder."""
    if groups_arg is None:
        return None
    g = Path(groups_arg)
    if g.is_dir():
        for suffix in (".txt", ".json"):
            cand = g / (step.stem + suffix)
            if cand.is_file():
                return cand
        raise MidSurfError(f"{g}: no {step.stem}.txt or {step.stem}.json groups file for {step.name}")
    if batch:
        raise MidSurfError("--groups must be a folder (one NAME.txt / NAME.json per part) when several parts are given")
    return g


def _prepare(step: Path, args, groups_file):
    """Load, pair, measure the thickness and build the shell of one part."""
    from midsurf_lib.brep import load_step
    from midsurf_lib.features import FeatureConfig, compute_features
    from midsurf_lib.shellcheck import BEST_CHOICES, build_shell, groups_for, shell_report, wall_thickness

    t0 = time.perf_counter()
    model = load_step(step, solid_index=args.solid)
    features = compute_features(model, FeatureConfig())
    t_load = time.perf_counter() - t0
    thick = wall_thickness(model, features)
    t0 = time.perf_counter()
    if args.pairing in BEST_CHOICES and groups_file is None:
        from midsurf_lib.shellcheck import best_shell

        comp, shell, rep = best_shell(model, features, BEST_CHOICES[args.pairing], checkpoint=args.checkpoint,
                                      theta=args.theta, complete=args.complete, mesh_size=args.mesh_size,
                                      thickness_mm=thick.dominant, max_elements=args.max_elements)  # fmt: skip
        pinfo = rep["pairing"]
    else:
        comp, pinfo = groups_for(model, args.pairing, groups_file, args.checkpoint, args.theta, features=features,
                                 complete=args.complete)  # fmt: skip
        if not comp.groups:
            raise MidSurfError(
                f"{model.name}: {pinfo['source']} found no face groups ({len(comp.non_bipartite)} non-bipartite "
                "component(s)); try --pairing best (or midsurfer, classical, woo) or give --groups FILE"
            )
        t0 = time.perf_counter()
        shell = build_shell(model, comp, mesh_size=args.mesh_size, thickness_mm=thick.dominant, max_elements=args.max_elements)
        rep = shell_report(model, shell, comp, pinfo)
    t_shell = time.perf_counter() - t0
    rep["wall_thickness_modes"] = [[round(t, 4), round(w, 4)] for t, w in thick.modes]
    rep["timings_s"].update(load_and_features=round(t_load, 3), pairing=round(pinfo["seconds"], 3), shell=round(t_shell, 3))
    return model, comp, shell, rep, thick


def _write_mesh(shell, path: Path, fmt: str, n_modes: int) -> Path:
    from midsurf_lib import io

    if fmt == "vtu":
        mesh = shell.to_meshio()
        return io.write_with(path, lambda tmp: mesh.write(str(tmp), file_format="vtu"), suffix=".vtu")
    writer = shell.to_inp if fmt == "inp" else shell.to_bdf
    return io.write_with(path, lambda tmp: writer(tmp, n_modes=n_modes), suffix="." + fmt)


def _out_plan(args, steps, batch: bool):
    """(mesh path, format, json path, png path, html path) per part; checks the outputs first."""
    from midsurf_lib import io

    out = Path(args.out)
    plans = []
    if batch or out.is_dir() or (not out.suffix and args.format):
        io.check_output_dir(out)
        fmt = args.format or "vtu"
        for s in steps:
            base = out / s.stem
            plans.append((base.with_suffix("." + fmt), fmt, base.with_suffix(".json"),
                          (Path(args.png) / f"{s.stem}.png") if args.png else None,
                          (Path(args.html) / f"{s.stem}.html") if args.html else None))  # fmt: skip
        for d in (args.png, args.html):
            if d:
                io.check_output_dir(d)
        return plans
    fmt = args.format or out.suffix.lower().lstrip(".")
    if fmt not in MESH_FORMATS:
        raise MidSurfError(f"{out}: unknown mesh format {out.suffix!r}; use .inp, .bdf or .vtu (or --format)")
    js = Path(args.json) if args.json else out.with_suffix(".json")
    for p in (out, js, args.png, args.html):
        if p:
            io.check_output_file(p)
    return [(out, fmt, js, Path(args.png) if args.png else None, Path(args.html) if args.html else None)]


def _pictures(model, comp, shell, png, html, face_ids: bool, report=None) -> list[str]:
    from midsurf_lib.viz.shell_views import export_shell_html, render_shell_png

    done = []
    if png:
        render_shell_png(model, comp, shell, png, report=report, face_ids=face_ids)
        done.append(str(png))
    if html:
        export_shell_html(model, comp, shell, html, report=report)
        done.append(str(html))
    return done


def _summary_table(rows) -> str:
    head = ["part", "faces", "groups", "triangles", "h [mm]", "components", "wall sets", "open junctions",
            "max gap [mm]", "tA/V", "s"]  # fmt: skip
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['model']} | error: {r['error'][:80]} |" + " |" * (len(head) - 2))
            continue
        gaps = [j["size_mm"] for j in r["open_junctions"]]
        vr = r.get("volume_ratio")
        lines.append(
            f"| {r['model']} | {r['n_faces']} | {r['n_groups']} | {r['n_triangles']} | {r['element_size_mm']:.3g} | "
            f"{r['n_components']} | {r['n_wall_sets']} | {len(gaps)} | {max(gaps, default=0):.3g} | "
            f"{'' if vr is None else f'{vr:.3f}'} | {r['timings_s'].get('total_cli', 0):.1f} |"
        )
    return "\n".join(lines)


def cmd_midsurface(args) -> int:
    from midsurf_lib import io
    from midsurf_lib.shellcheck import format_report

    steps = expand_steps(args.steps)
    batch = len(steps) > 1 or any(Path(x).is_dir() for x in args.steps)  # a folder: --out is a folder
    plans = _out_plan(args, steps, batch)
    rows, n_bad = [], 0
    for step, (mesh_path, fmt, js, png, html) in _progress(list(zip(steps, plans)), len(steps), not args.quiet):
        t0 = time.perf_counter()
        try:
            model, comp, shell, rep, _ = _prepare(step, args, _groups_file_for(args.groups, step, batch))
            _write_mesh(shell, mesh_path, fmt, args.modes_in_deck)
            rep["mesh_file"] = str(mesh_path)
            rep["pictures"] = _pictures(model, comp, shell, png, html, args.face_ids, rep)
            rep["timings_s"]["total_cli"] = round(time.perf_counter() - t0, 3)
            io.write_json(js, rep)
        except MidSurfError as exc:
            if not batch:
                raise
            n_bad += 1
            rows.append({"model": step.stem, "error": str(exc)})
            print(f"{step.name}: error: {exc}", file=sys.stderr)
            continue
        rows.append(rep)
        text = (format_report(rep) + f"\n  wrote {mesh_path} ({fmt}), {js}" + "".join(f", {p}" for p in rep["pictures"])
                + f" ({rep['timings_s']['total_cli']:.1f} s wall time)")
        if batch and not args.quiet:
            from tqdm import tqdm

            tqdm.write(text, file=sys.stdout)
        else:
            print(text)
    if batch:
        print()
        print(_summary_table(rows))
        ok = sum(1 for r in rows if "error" not in r and r["connected_as_walls"])
        print(f"\n{len(rows)} part(s): {ok} with one component per wall set, {n_bad} failed")
    return 1 if n_bad else 0


def cmd_modal(args) -> int:
    from midsurf_lib import io
    from midsurf_lib.shellcheck import format_report, modal_check, modal_figure, modal_markdown, shell_verdict

    t_start = time.perf_counter()
    steps = expand_steps([args.step])
    if len(steps) != 1:
        raise MidSurfError(f"{args.step}: `midsurf modal` takes one STEP file ({len(steps)} found)")
    step = steps[0]
    out = Path(args.out) if args.out else step.parent / f"{step.stem}_modal"  # beside the input, not the current folder
    io.check_output_dir(out)
    note = (lambda msg: None) if args.quiet else (lambda msg: print(f"midsurf modal: {msg} ...", file=sys.stderr, flush=True))
    if args.from_json:
        from midsurf_lib.brep import load_step
        from midsurf_lib.shellcheck import read_shell, wall_thickness

        note(f"reading the shell of {args.from_json}")
        model = load_step(step, solid_index=args.solid)
        shell, rep = read_shell(args.from_json, step, model)
        thick = wall_thickness(model)
    else:
        note("pairing and building the shell")
        model, comp, shell, rep, thick = _prepare(step, args, _groups_file_for(args.groups, step, False))
    print(format_report(rep))
    result = {"shell_report": rep}
    verdict = rep.get("verdict") or shell_verdict(rep)
    if not verdict["solvable"] and not args.allow_open:
        # the solid is one body: a shell in several pieces is compared with nothing it models
        names = "; ".join(f"groups {j['groups'][0]}-{j['groups'][1]} ({j['size_mm']:.3g} mm at "
                          f"({', '.join(f'{x:.1f}' for x in j['location_mm'])}))" for j in rep["open_junctions"])  # fmt: skip
        sets = "" if rep["n_wall_sets"] == 1 else (
            f" The groups form {rep['n_wall_sets']} wall sets that no grouped wall links "
            f"({'; '.join(str(w) for w in rep['wall_sets'][:6])}): walls between them are missing from the grouping.")  # fmt: skip
        msg = (f"{model.name}: {verdict['status']}; open junction(s): {names or 'none'}.{sets} "
               "Not solving a loose shell (it would show extra rigid-body modes); fix the groups, or pass "
               "--allow-open to solve each piece on its own.")  # fmt: skip
        result["error"] = msg
        io.write_json(out / "modal.json", result)
        print(f"midsurf: {msg}", file=sys.stderr)
        return EXIT_NOT_CONNECTED
    t_wall = min([t for t, w in thick.modes if w >= 0.1] or [rep["thickness_range_mm"][0]])
    res = modal_check(step, model, shell, thickness_mm=t_wall, n_modes=args.modes, shell_only=args.shell_only,
                      max_solid_dof=args.max_solid_dof, lumps=args.lumps, narrow_width=args.narrow_width,
                      tie_refine=args.tie_refine, progress=note)  # fmt: skip
    results = res.pop("_results", {})
    result.update(res)
    md = modal_markdown(res)
    io.write_json(out / "modal.json", result)
    io.write_text(out / "modal.md", md)
    fig = modal_figure(res)
    io.write_with(out / "modal.png", lambda tmp: fig.savefig(tmp, format="png", dpi=130), suffix=".png")
    print()
    print(md)
    sh = res["shell"]
    print(f"rigid-body modes: shell {sh['n_rigid']}"
          + (f", solid {res['solid']['n_rigid']}" if "n_rigid" in res.get("solid", {}) else ""))
    written = [out / "modal.json", out / "modal.md", out / "modal.png"]
    if "mixed" in results:
        from midsurf_lib.shellcheck import lumps_figure

        lfig = lumps_figure(results["mixed"], model.name)
        io.write_with(out / "lumps.png", lambda tmp: lfig.savefig(tmp, format="png", dpi=110), suffix=".png")
        written.append(out / "lumps.png")
    print("wrote " + ", ".join(str(p) for p in written) + f" ({time.perf_counter() - t_start:.1f} s wall time)")
    return 0


def pair_many(args, items) -> int:
    """``midsurf pair`` on several parts: the scorer loads once, one JSON per part, a table.

    ``--json``, ``--png`` and ``--html`` name folders here (``NAME.json`` ...); without
    ``--json`` only the table is printed.
    """
    from midsurf_lib import io
    from midsurf_lib.pipeline import load_scorer, pair_step, write_json

    steps = expand_steps(items)
    for d in (args.json, args.png, args.html):
        if d:
            io.check_output_dir(d)
    scorer = load_scorer(args.checkpoint)
    lines = ["| part | faces | relations | groups | lateral | non-bipartite | s |", "|---|---:|---:|---:|---:|---:|---:|"]
    n_bad = 0
    for step in _progress(steps, len(steps), True):
        try:
            res = pair_step(step, scorer, solid_index=args.solid, theta=args.theta)
            if args.json:
                write_json(res, Path(args.json) / f"{step.stem}.json")
            if args.png or args.html:
                from midsurf_lib.viz import scene

                if args.png:
                    from midsurf_lib.viz.shell_views import render_shell_png

                    render_shell_png(res.model, res.composition, None, Path(args.png) / f"{step.stem}.png",
                                     face_ids=getattr(args, "face_ids", False))  # fmt: skip
                if args.html:
                    scene.export_html(res.model, res.composition, Path(args.html) / f"{step.stem}.html")
        except MidSurfError as exc:
            n_bad += 1
            lines.append(f"| {step.stem} | error: {str(exc)[:100]} | | | | | |")
            continue
        c = res.composition
        lines.append(f"| {step.stem} | {res.model.n_faces} | {len(res.edges)} | {len(c.groups)} | {len(res.lateral_faces)} | "
                     f"{len(c.non_bipartite)} | {sum(res.timings.values()):.2f} |")  # fmt: skip
    print("\n".join(lines))
    print(f"\n{len(steps)} part(s), {n_bad} failed" + (f"; JSON in {args.json}" if args.json else ""))
    return 1 if n_bad else 0


def _at_least(lo, kind=int, strict: bool = True):
    """argparse type: a number of ``kind`` that is ``>= lo`` (``> lo`` for floats unless
    ``strict`` is False)."""
    import argparse
    import math

    def parse(text):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        above = v > lo if strict else v >= lo
        if (kind is float and not (math.isfinite(v) and above)) or (kind is int and v < lo):
            raise argparse.ArgumentTypeError(f"must be {'>' if kind is float and strict else '>='} {lo}, got {text}")
        return v

    return parse


def _common(p) -> None:
    from midsurf_lib.shellcheck import BEST_CHOICES, DEFAULT_MAX_ELEMENTS, PAIRING_SOURCES

    p.add_argument("--pairing", default="best", choices=PAIRING_SOURCES + tuple(BEST_CHOICES),
                   help="where the face groups come from when --groups is not given: best (default: the "
                        "shipped MidSurfNet model and every rule pipeline, keeping the shell that is connected "
                        "per wall set, accounts best for the solid volume, holds no group by one or two nodes "
                        "and has fewest open junctions), best-rule (the same over the rule pipelines only), "
                        "or one source: the model, model-real (the real-part variant midsurfnet_real.pt) or a "
                        "rule-based pipeline")  # fmt: skip
    p.add_argument("--groups", default=None, help="face groups from a file: a MidSurf label file NAME.txt "
                   "(support relations, one 'i j' per line) or the JSON of `midsurf pair --json`; "
                   "with several parts, a folder holding one such file per part")  # fmt: skip
    p.add_argument("--complete", action="store_true",
                   help="add to the pairing's groups the lateral faces that continue a side of a group at another "
                        "thickness (a recess, a pad) before building the shell (off by default: on some real parts "
                        "the added faces give pieces that are not joined, see benchmarks/RESULTS.md)")  # fmt: skip
    p.add_argument("--checkpoint", default=None, help="scorer checkpoint for --pairing model (default: shipped)")
    p.add_argument("--theta", type=float, default=None, help="override the checkpoint's threshold")
    p.add_argument("--solid", type=int, default=None, help="solid index for multi-body files")
    p.add_argument("--mesh-size", type=_at_least(0, float), default=None,
                   help="shell element size [mm] (default: clip(diagonal/80, t, 4t) for the dominant thickness t)")
    p.add_argument("--max-elements", type=_at_least(10), default=DEFAULT_MAX_ELEMENTS,
                   help=f"triangle budget; the element size grows to meet it (default {DEFAULT_MAX_ELEMENTS})")


def register(sub) -> None:
    p = sub.add_parser("midsurface", help="STEP part(s) -> joined mid-surface shell mesh (.inp/.bdf/.vtu) + quality report")
    p.add_argument("steps", nargs="+", help="STEP file(s) or folder(s) of STEP files")
    p.add_argument("--out", required=True, help="mesh file (.inp, .bdf, .vtu); a folder when several parts are given")
    p.add_argument("--format", default=None, choices=MESH_FORMATS, help="mesh format (default: from --out's suffix; vtu for a folder)")
    p.add_argument("--json", default=None, help="report file (default: the mesh path with .json)")
    p.add_argument("--png", default=None, help="picture of the groups and the shell (a folder for several parts)")
    p.add_argument("--html", default=None, help="interactive offline HTML view (a folder for several parts)")
    p.add_argument("--face-ids", action="store_true", help="label the faces with their ids in the PNG")
    p.add_argument("--modes-in-deck", type=_at_least(0), default=12, help="modes asked for in the .inp/.bdf frequency step")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    _common(p)
    p.set_defaults(func=cmd_midsurface)

    p = sub.add_parser("modal", help="free-free modes of the mid-surface shell vs the solid reference (MAC-matched)")
    p.add_argument("step", help="STEP file")
    p.add_argument("--modes", type=_at_least(1), default=6, help="elastic modes to compare (default 6)")
    p.add_argument("--shell-only", action="store_true", help="no solid reference")
    p.add_argument("--out", default=None, help="folder for modal.json, modal.md, modal.png (and lumps.png with --lumps; "
                   "default NAME_modal beside the STEP file)")
    p.add_argument("--from-json", default=None, metavar="REPORT",
                   help="reuse the shell of `midsurf midsurface` (its JSON report and the .vtu/.inp mesh it names) "
                        "instead of pairing and meshing again")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.add_argument("--max-solid-dof", type=_at_least(0), default=500_000,
                   help="skip the solid reference when its estimated P2 DOF count exceeds this (default 500000)")
    p.add_argument("--allow-open", action="store_true",
                   help="when the shell is in several pieces, solve each piece on its own (six rigid-body modes "
                        "each; no comparison with the solid)")
    p.add_argument("--lumps", action="store_true",
                   help="also solve the shell with the material it leaves out (bosses, blocks, lateral flanges) as "
                        "tied solid lumps, on the solid reference's tetrahedra, and compare it too")
    p.add_argument("--narrow-width", type=_at_least(0.0, float, strict=False), default=None, metavar="R",
                   help="with --lumps: wall patches less than R thicknesses across (rings, rims) are lumped too "
                        "(default 3; 0: none)")
    p.add_argument("--tie-refine", type=int, choices=range(5), default=None, metavar="N",
                   help="with --lumps: split the shell triangles that lumps are tied to in four, N times, "
                        "0 to 4 (default 2; 0: none)")  # fmt: skip
    _common(p)
    p.set_defaults(func=cmd_modal)
