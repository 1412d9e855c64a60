"""``midsurf midsurface`` and ``midsurf modal``: a STEP file to a checked shell model.

::

    midsurf midsurface PART.step --out PART.inp [--png P] [--html H] [--mesh-size S]
                       [--pairing best|best-rule|model|midsurfer|classical|woo] [--groups FILE]
    midsurf midsurface parts/ --out shells/ --format bdf [--jobs N]   (one mesh + JSON per part)
    midsurf modal PART.step [--modes K] [--shell-only] [--groups FILE] [--out DIR]

The chain and its reports live in :mod:`midsurf_lib.shellcheck`; this module parses the
arguments, plans and checks every output before any work (:mod:`midsurf_lib.cli.outputs`),
maps :func:`midsurface_part` over the parts (:mod:`midsurf_lib.cli.batch`) and writes the
files of each part (or of the ``modal`` run) together at its end
(:class:`midsurf_lib.io.StagedFiles`). Heavy libraries (gmsh, pyvista, torch) are
imported inside the commands only.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

from midsurf_lib.cli.argtypes import at_least, input_file
from midsurf_lib.cli.batch import PartRecord, expand_steps, rendered, run_batch
from midsurf_lib.cli.outputs import OutputPlan
from midsurf_lib.errors import MidSurfError, probability

__all__ = ["register", "expand_steps", "cmd_midsurface", "cmd_modal", "midsurface_part", "ShellJob",
           "EXIT_NOT_CONNECTED"]  # fmt: skip

#: Exit status of ``midsurf modal`` when the shell is not connected (no solve done).
EXIT_NOT_CONNECTED = 3
MESH_FORMATS = ("inp", "bdf", "vtu")
#: The files of ``midsurf modal --out DIR``; one that a run does not write (``lumps.png``
#: without ``--lumps``, the pictures of a refused loose shell) is removed when the run's
#: files are committed, so the folder never mixes two runs.
MODAL_FILES = ("modal.json", "modal.md", "modal.png", "lumps.png")
#: Highest ``--modes``: ARPACK's shift-invert Lanczos is slow and unreliable for
#: hundreds of modes, and a shell-solid comparison of more means nothing.
MAX_MODES = 100


@dataclass(frozen=True)
class ShellJob:
    """One part of ``midsurf midsurface``: its input and its checked destinations.

    ``problem`` is why the part cannot run (its groups file is missing or malformed),
    found before any work; the part is then reported failed without being loaded.
    """

    step: Path
    mesh: Path
    fmt: str
    json: Path
    png: Path | None = None
    html: Path | None = None
    groups: Path | None = None
    problem: str | None = None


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


def _read_inputs(plan: OutputPlan, args, steps, batch: bool) -> list[tuple[Path | None, str | None]]:
    """Name every input of the run in ``plan``; the groups file of each part, checked
    before any work (:func:`~midsurf_lib.shellcheck.sources.parse_groups_file`), with the
    problem found (``None``: fine). A problem is an error at once for one part; in a
    batch it fails that part only."""
    from midsurf_lib.shellcheck.sources import parse_groups_file

    if batch and args.groups is not None and not Path(args.groups).is_dir():
        raise MidSurfError(f"{args.groups}: --groups must be a folder (one NAME.txt / NAME.json per part) when "
                           "several parts are given")  # fmt: skip
    for s in steps:
        plan.read(s, "the input STEP file")
    if args.checkpoint:
        plan.read(args.checkpoint, "the checkpoint")
    if getattr(args, "from_json", None):
        plan.read(args.from_json, "the --from-json report")
    found = []
    for s in steps:
        try:
            g = _groups_file_for(args.groups, s, batch)
            if g is not None:
                plan.read(g, "the groups file")
                parse_groups_file(g)
            found.append((g, None))
        except MidSurfError as exc:
            if not batch:
                raise
            found.append((None, str(exc)))
    return found


def _check_checkpoint(args) -> None:
    """Load ``--checkpoint`` once before any work, whichever pairing would use it, so a
    bad file is an error, not a failed candidate inside ``--pairing best``."""
    if args.checkpoint:
        from midsurf_lib.checkpoint import load_checkpoint

        load_checkpoint(args.checkpoint)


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


def _stage_mesh(staged, shell, path: Path, fmt: str, n_modes: int) -> None:
    if fmt == "vtu":
        mesh = shell.to_meshio()
        staged.write_with(path, lambda tmp: mesh.write(str(tmp), file_format="vtu"), suffix=".vtu")
    else:
        writer = shell.to_inp if fmt == "inp" else shell.to_bdf
        staged.write_with(path, lambda tmp: writer(tmp, n_modes=n_modes), suffix="." + fmt)


def _midsurface_jobs(args, steps, batch: bool) -> list[ShellJob]:
    """Every part's destinations, checked before any work (see :mod:`midsurf_lib.cli.outputs`).

    With several parts, or ``--out`` naming a folder, ``--out``, ``--json``, ``--png``
    and ``--html`` are folders holding ``NAME.<format>``, ``NAME.json``, ``NAME.png``
    and ``NAME.html`` per part (the reports beside the meshes unless ``--json`` names
    another folder); two parts with one ``NAME`` are refused.
    """
    plan = OutputPlan()
    groups = _read_inputs(plan, args, steps, batch)
    out = Path(args.out)
    if batch or out.is_dir() or (not out.suffix and args.format):
        fmt = args.format or "vtu"
        dirs = {"mesh": plan.folder(out, "--out")}
        for key in ("json", "png", "html"):
            if getattr(args, key):
                dirs[key] = plan.folder(getattr(args, key), f"--{key}")
        dirs.setdefault("json", dirs["mesh"])
        jobs = []
        for s, (g, problem) in zip(steps, groups):
            files = {key: plan.file(dirs[key] / f"{s.stem}.{suffix}", f"the {what} of {s}", part=s)
                     for key, suffix, what in (("mesh", fmt, "mesh"), ("json", "json", "report"), ("png", "png", "picture"),
                                               ("html", "html", "HTML view")) if key in dirs}  # fmt: skip
            jobs.append(ShellJob(s, files["mesh"], fmt, files["json"], files.get("png"), files.get("html"), g, problem))
        return jobs
    fmt = args.format or out.suffix.lower().lstrip(".")
    if fmt not in MESH_FORMATS:
        raise MidSurfError(f"{out}: unknown mesh format {out.suffix!r}; use .inp, .bdf or .vtu (or --format)")
    if out.suffix.lower() != "." + fmt:
        raise MidSurfError(f"{out}: --format {fmt} does not match the suffix {out.suffix!r} "
                           f"(name the file .{fmt}, or leave --format out)")  # fmt: skip
    mesh = plan.file(out, "--out")
    js = plan.file(args.json, "--json") if args.json else plan.file(out.with_suffix(".json"), "the report beside --out")
    png = plan.file(args.png, "--png") if args.png else None
    html = plan.file(args.html, "--html") if args.html else None
    return [ShellJob(steps[0], mesh, fmt, js, png, html, groups[0][0])]


def _stage_pictures(staged, model, comp, shell, png, html, face_ids: bool, report=None) -> list[str]:
    from midsurf_lib.viz.shell_views import export_shell_html, render_shell_png

    done = []
    if png:
        staged.write_with(png, rendered(png, lambda tmp: render_shell_png(model, comp, shell, tmp, report=report,
                                                                          face_ids=face_ids)), suffix=".png")  # fmt: skip
        done.append(str(png))
    if html:
        staged.write_with(html, rendered(html, lambda tmp: export_shell_html(model, comp, shell, tmp, report=report)),
                          suffix=".html")  # fmt: skip
        done.append(str(html))
    return done


def _summary_table(records) -> str:
    head = ["part", "faces", "groups", "triangles", "h [mm]", "components", "wall sets", "open junctions",
            "max gap [mm]", "tA/V", "s"]  # fmt: skip
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for rec in records:
        if rec.error is not None:
            lines.append(f"| {rec.name} | error: {rec.error[:80]} |" + " |" * (len(head) - 2))
            continue
        r = rec.report
        gaps = [j["size_mm"] for j in r["open_junctions"]]
        vr = r.get("volume_ratio")
        lines.append(
            f"| {r['model']} | {r['n_faces']} | {r['n_groups']} | {r['n_triangles']} | {r['element_size_mm']:.3g} | "
            f"{r['n_components']} | {r['n_wall_sets']} | {len(gaps)} | {max(gaps, default=0):.3g} | "
            f"{'' if vr is None else f'{vr:.3f}'} | {r['timings_s'].get('total_cli', 0):.1f} |"
        )
    return "\n".join(lines)


def midsurface_part(job: ShellJob, args) -> PartRecord:
    """One part of ``midsurf midsurface``: pair, build, check, then write its mesh, report
    and pictures together (:class:`~midsurf_lib.io.StagedFiles`: a failure leaves the
    part's old files as they were). Raises on failure; :func:`~midsurf_lib.cli.batch.run_part`
    turns that into the part's record in a batch."""
    from midsurf_lib import io
    from midsurf_lib.shellcheck import format_report

    if job.problem:
        raise MidSurfError(job.problem)
    t0 = time.perf_counter()
    model, comp, shell, rep, _ = _prepare(job.step, args, job.groups)
    with io.StagedFiles() as staged:
        _stage_mesh(staged, shell, job.mesh, job.fmt, args.modes_in_deck)
        rep["mesh_file"] = str(job.mesh)
        rep["pictures"] = _stage_pictures(staged, model, comp, shell, job.png, job.html, args.face_ids, rep)
        rep["timings_s"]["total_cli"] = round(time.perf_counter() - t0, 3)
        staged.write_json(job.json, rep)
    text = (format_report(rep) + f"\n  wrote {job.mesh} ({job.fmt}), {job.json}" + "".join(f", {p}" for p in rep["pictures"])
            + f" ({rep['timings_s']['total_cli']:.1f} s wall time)")  # fmt: skip
    return PartRecord(name=job.step.stem, step=str(job.step), report=rep, text=text)


def cmd_midsurface(args) -> int:
    steps = expand_steps(args.steps)
    batch = len(steps) > 1 or any(Path(x).is_dir() for x in args.steps)  # a folder: --out is a folder
    jobs = _midsurface_jobs(args, steps, batch)
    _check_checkpoint(args)
    if not batch:
        print(midsurface_part(jobs[0], args).text)
        return 0
    records = run_batch(midsurface_part, jobs, args, progress=not args.quiet)
    n_bad = sum(r.error is not None for r in records)
    ok = sum(1 for r in records if r.error is None and r.report["connected_as_walls"])
    print()
    print(_summary_table(records))
    print(f"\n{len(records)} part(s): {ok} with one component per wall set, {n_bad} failed")
    return 1 if n_bad else 0


def _loose_shell_message(model, rep, verdict) -> str:
    """Why ``modal`` does not solve a shell in several pieces, naming its open junctions."""
    names = "; ".join(f"groups {j['groups'][0]}-{j['groups'][1]} ({j['size_mm']:.3g} mm at "
                      f"({', '.join(f'{x:.1f}' for x in j['location_mm'])}))" for j in rep["open_junctions"])  # fmt: skip
    sets = "" if rep["n_wall_sets"] == 1 else (
        f" The groups form {rep['n_wall_sets']} wall sets that no grouped wall links "
        f"({'; '.join(str(w) for w in rep['wall_sets'][:6])}): walls between them are missing from the grouping.")  # fmt: skip
    return (f"{model.name}: {verdict['status']}; open junction(s): {names or 'none'}.{sets} "
            "Not solving a loose shell (it would show extra rigid-body modes); fix the groups, or pass "
            "--allow-open to solve each piece on its own.")  # fmt: skip


def cmd_modal(args) -> int:
    from midsurf_lib import io
    from midsurf_lib.shellcheck import format_report, modal_check, modal_figure, modal_markdown, shell_verdict

    t_start = time.perf_counter()
    steps = expand_steps([args.step])
    if len(steps) != 1:
        raise MidSurfError(f"{args.step}: `midsurf modal` takes one STEP file ({len(steps)} found)")
    step = steps[0]
    out = Path(args.out) if args.out else step.parent / f"{step.stem}_modal"  # beside the input, not the current folder
    plan = OutputPlan()
    ((groups_file, _),) = _read_inputs(plan, args, [step], False)
    plan.folder(out, "--out")
    files = {name: plan.file(out / name, f"{name} in --out") for name in MODAL_FILES}
    _check_checkpoint(args)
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
        model, comp, shell, rep, thick = _prepare(step, args, groups_file)
    print(format_report(rep))
    result = {"shell_report": rep}
    verdict = rep.get("verdict") or shell_verdict(rep)
    if not verdict["solvable"] and not args.allow_open:
        # the solid is one body: a shell in several pieces is compared with nothing it models
        msg = _loose_shell_message(model, rep, verdict)
        result["error"] = msg
        with io.StagedFiles() as staged:  # this run's answer, and no pictures of an earlier solve beside it
            staged.write_json(files["modal.json"], result)
            staged.write_text(files["modal.md"], f"### Free-free modes: {model.name}\n\nNot solved: {msg}\n")
            staged.remove_at_commit(files["modal.png"])
            staged.remove_at_commit(files["lumps.png"])
        print(f"midsurf: {msg}", file=sys.stderr)
        return EXIT_NOT_CONNECTED
    t_wall = min([t for t, w in thick.modes if w >= 0.1] or [rep["thickness_range_mm"][0]])
    res = modal_check(step, model, shell, thickness_mm=t_wall, n_modes=args.modes, shell_only=args.shell_only,
                      max_solid_dof=args.max_solid_dof, lumps=args.lumps, narrow_width=args.narrow_width,
                      tie_refine=args.tie_refine, progress=note)  # fmt: skip
    results = res.pop("_results", {})
    result.update(res)
    md = modal_markdown(res)
    with io.StagedFiles() as staged:  # all files of the run at the end: a failure leaves the old ones as they were
        staged.write_json(files["modal.json"], result)
        staged.write_text(files["modal.md"], md)
        fig = modal_figure(res)
        staged.write_with(files["modal.png"], lambda tmp: fig.savefig(tmp, format="png", dpi=130), suffix=".png")
        if "mixed" in results:
            from midsurf_lib.shellcheck import lumps_figure

            lfig = lumps_figure(results["mixed"], model.name)
            staged.write_with(files["lumps.png"], lambda tmp: lfig.savefig(tmp, format="png", dpi=110), suffix=".png")
        else:
            staged.remove_at_commit(files["lumps.png"])
        written = staged.targets
    print()
    print(md)
    sh = res["shell"]
    print(f"rigid-body modes: shell {sh['n_rigid']}"
          + (f", solid {res['solid']['n_rigid']}" if "n_rigid" in res.get("solid", {}) else ""))
    print("wrote " + ", ".join(str(out / p.name) for p in written) + f" ({time.perf_counter() - t_start:.1f} s wall time)")
    return 0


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
    p.add_argument("--checkpoint", type=input_file("checkpoint"), default=None,
                   help="scorer checkpoint for --pairing model and best (default: shipped); loaded before any work")
    p.add_argument("--theta", type=probability, default=None, help="override the checkpoint's threshold (0..1)")
    p.add_argument("--solid", type=at_least(0), default=None, help="solid index for multi-body files")
    p.add_argument("--mesh-size", type=at_least(0, float), default=None,
                   help="shell element size [mm] (default: clip(diagonal/80, t, 4t) for the dominant thickness t)")
    p.add_argument("--max-elements", type=at_least(10), default=DEFAULT_MAX_ELEMENTS,
                   help=f"triangle budget; the element size grows to meet it (default {DEFAULT_MAX_ELEMENTS})")


def register(sub) -> None:
    p = sub.add_parser("midsurface", help="STEP part(s) -> joined mid-surface shell mesh (.inp/.bdf/.vtu) + quality report")
    p.add_argument("steps", nargs="+", help="STEP file(s) or folder(s) of STEP files")
    p.add_argument("--out", required=True, help="mesh file (.inp, .bdf, .vtu); a folder when several parts are given "
                   "(NAME.<format> per part; two parts with one NAME are refused)")
    p.add_argument("--format", default=None, choices=MESH_FORMATS, help="mesh format (default: from --out's suffix; vtu for a folder)")
    p.add_argument("--json", default=None, help="report file (default: the mesh path with .json); a folder when --out is one")
    p.add_argument("--png", default=None, help="picture of the groups and the shell (a folder for several parts)")
    p.add_argument("--html", default=None, help="interactive offline HTML view (a folder for several parts)")
    p.add_argument("--face-ids", action="store_true", help="label the faces with their ids in the PNG")
    p.add_argument("--modes-in-deck", type=at_least(0), default=12, help="modes asked for in the .inp/.bdf frequency step")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--jobs", type=at_least(1), default=None,
                   help="worker processes for several parts (default: all cores; 1: one after another in this process)")
    _common(p)
    p.set_defaults(func=cmd_midsurface)

    p = sub.add_parser("modal", help="free-free modes of the mid-surface shell vs the solid reference (MAC-matched)")
    p.add_argument("step", help="STEP file")
    p.add_argument("--modes", type=at_least(1, hi=MAX_MODES), default=6,
                   help=f"elastic modes to compare, 1 to {MAX_MODES} (default 6)")
    p.add_argument("--shell-only", action="store_true", help="no solid reference")
    p.add_argument("--out", default=None, help="folder for modal.json, modal.md, modal.png (and lumps.png with --lumps; "
                   "default NAME_modal beside the STEP file)")
    p.add_argument("--from-json", default=None, metavar="REPORT",
                   help="reuse the shell of `midsurf midsurface` (its JSON report and the .vtu/.inp mesh it names) "
                        "instead of pairing and meshing again")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.add_argument("--max-solid-dof", type=at_least(0), default=500_000,
                   help="skip the solid reference when its estimated P2 DOF count exceeds this (default 500000)")
    p.add_argument("--allow-open", action="store_true",
                   help="when the shell is in several pieces, solve each piece on its own (six rigid-body modes "
                        "each; no comparison with the solid)")
    p.add_argument("--lumps", action="store_true",
                   help="also solve the shell with the material it leaves out (bosses, blocks, lateral flanges) as "
                        "tied solid lumps, on the solid reference's tetrahedra, and compare it too")
    p.add_argument("--narrow-width", type=at_least(0.0, float, strict=False), default=None, metavar="R",
                   help="with --lumps: wall patches less than R thicknesses across (rings, rims) are lumped too "
                        "(default 3; 0: none)")
    p.add_argument("--tie-refine", type=int, choices=range(5), default=None, metavar="N",
                   help="with --lumps: split the shell triangles that lumps are tied to in four, N times, "
                        "0 to 4 (default 2; 0: none)")  # fmt: skip
    _common(p)
    p.set_defaults(func=cmd_modal)
