"""``midsurf pair``, ``midsurf evaluate`` and ``midsurf demo``: the learned scorer on parts and splits.

``midsurf pair`` on one part prints its JSON (or writes it with ``--json``); on several
parts or a folder, ``--json``, ``--png`` and ``--html`` name folders (``NAME.json`` ...
per part) and a summary table is printed. Every destination is checked before any
work (:mod:`midsurf_lib.cli.outputs`); :func:`pair_part` pairs one part and writes its
files together at its end; in a batch a failed part is reported (table and stderr)
and the others go on, on ``--jobs`` worker processes (:mod:`midsurf_lib.cli.batch`). One
part prints the wall time of the whole command; its scorer loads in a worker process
(:class:`~midsurf_lib.pipeline.ScorerProcess`) while the part is read.
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from midsurf_lib.cli.argtypes import at_least, input_file
from midsurf_lib.cli.batch import PartRecord, batch_jobs, expand_steps, rendered, run_batch
from midsurf_lib.cli.outputs import OutputPlan
from midsurf_lib.errors import MidSurfError, probability
from midsurf_lib.paths import DEFAULT_CACHE, SAMPLES_DIR

__all__ = ["PairJob", "cmd_demo", "cmd_evaluate", "cmd_pair", "pair_part", "register_demo", "register_evaluate",
           "register_pair"]  # fmt: skip

_T_IMPORT = time.perf_counter()

#: Output options of ``pair``, with the suffix of their per-part files in a batch.
_OUTPUTS = (("json", "JSON"), ("png", "picture"), ("html", "HTML view"))


@dataclass(frozen=True)
class PairJob:
    """One part of ``midsurf pair``: the STEP file and its checked destinations."""

    step: Path
    json: Path | None = None
    png: Path | None = None
    html: Path | None = None
    batch: bool = False


#: Scorers loaded in this process for the current command, by checkpoint (a pool worker fills its own).
_SCORERS: dict = {}


def _scorer(checkpoint):
    """The scorer of ``checkpoint``, loaded once per command and process."""
    if checkpoint not in _SCORERS:
        from midsurf_lib.pipeline import load_scorer

        _SCORERS[checkpoint] = load_scorer(checkpoint)
    return _SCORERS[checkpoint]


def _pair_jobs(args, steps, batch: bool) -> list[PairJob]:
    plan = OutputPlan()
    for s in steps:
        plan.read(s, "the input STEP file")
    if args.checkpoint:
        plan.read(args.checkpoint, "the checkpoint")
    if not batch:
        return [PairJob(steps[0], **{k: plan.file(getattr(args, k), f"--{k}") for k, _ in _OUTPUTS if getattr(args, k)})]
    dirs = {k: plan.folder(getattr(args, k), f"--{k}") for k, _ in _OUTPUTS if getattr(args, k)}
    return [PairJob(s, batch=True, **{k: plan.file(dirs[k] / f"{s.stem}.{k}", f"the {what} of {s}", part=s)
                                      for k, what in _OUTPUTS if k in dirs}) for s in steps]  # fmt: skip


def pair_part(job: PairJob, args) -> PartRecord:
    """Pair one part and write its JSON and pictures together (a failure writes none)."""
    from midsurf_lib import io
    from midsurf_lib.pipeline import pair_step

    res = pair_step(job.step, _scorer(args.checkpoint), solid_index=args.solid, theta=args.theta)
    data = res.to_json()
    with io.StagedFiles() as staged:
        if job.json:
            staged.write_json(job.json, data)
        if job.png or job.html:
            from midsurf_lib.viz import scene

            if job.png and job.batch:
                from midsurf_lib.viz.shell_views import render_shell_png

                draw = lambda tmp: render_shell_png(res.model, res.composition, None, tmp,  # noqa: E731
                                                    face_ids=getattr(args, "face_ids", False))  # fmt: skip
            else:
                draw = lambda tmp: scene.render_png(res.model, res.composition, tmp)  # noqa: E731
            if job.png:
                staged.write_with(job.png, rendered(job.png, draw), suffix=".png")
            if job.html:
                staged.write_with(job.html, rendered(job.html, lambda tmp: scene.export_html(res.model, res.composition, tmp)),
                                  suffix=".html")  # fmt: skip
    c = res.composition
    row = {"faces": res.model.n_faces, "relations": len(res.edges), "groups": len(c.groups),
           "lateral": len(res.lateral_faces), "non_bipartite": len(c.non_bipartite), "seconds": sum(res.timings.values())}  # fmt: skip
    text = "" if job.batch else (res.summary(seconds=wall_seconds()) if job.json else io.dumps_json(data, indent=1))
    return PartRecord(name=job.step.stem, step=str(job.step), report=row, text=text)


def wall_seconds() -> float:
    """Seconds since this process started: the wall time of the command so far, interpreter
    start-up and imports included (Linux: from ``/proc``; elsewhere from the import of this
    module, which misses the interpreter's own start-up of a few tens of ms)."""
    try:
        ticks = int(Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()[19])
        return time.clock_gettime(time.CLOCK_BOOTTIME) - ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError, AttributeError):
        return time.perf_counter() - _T_IMPORT


def cmd_pair(args) -> int:
    from midsurf_lib.pipeline import ScorerProcess, checkpoint_path

    steps = expand_steps(args.step)
    batch = len(steps) > 1 or any(Path(x).is_dir() for x in args.step)  # several parts: folders and a table
    jobs = _pair_jobs(args, steps, batch)
    _SCORERS.clear()  # a checkpoint file may have changed since an earlier command of this process
    if not batch:
        job = jobs[0]
        # the scorer loads in a worker process while this one reads the part (torch and OCP
        # on two cores); a bad checkpoint is still a one-line error, before anything is written
        with ScorerProcess(args.checkpoint) as pending:
            _SCORERS[args.checkpoint] = pending
            try:
                print(pair_part(job, args).text)
            finally:
                _SCORERS.clear()
        for path in (job.png, job.html):
            if path:
                print(f"wrote {path}", file=sys.stderr)
        return 0
    checkpoint_path(args.checkpoint)  # a missing one is an error before any part is read
    if batch_jobs(args, len(jobs)) == 1 or args.checkpoint:
        _scorer(args.checkpoint)  # so is a bad one (the shipped one loads in the workers only, not here too)
    records = run_batch(pair_part, jobs, args)
    lines = ["| part | faces | relations | groups | lateral | non-bipartite | s |", "|---|---:|---:|---:|---:|---:|---:|"]
    for rec in records:
        r = rec.report
        lines.append(f"| {rec.name} | error: {rec.error[:100]} | | | | | |" if rec.error is not None else
                     f"| {rec.name} | {r['faces']} | {r['relations']} | {r['groups']} | {r['lateral']} | "
                     f"{r['non_bipartite']} | {r['seconds']:.2f} |")  # fmt: skip
    n_bad = sum(r.error is not None for r in records)
    print("\n".join(lines))
    print(f"\n{len(records)} part(s), {n_bad} failed" + (f"; JSON in {args.json}" if args.json else ""))
    return 1 if n_bad else 0


def cmd_evaluate(args) -> int:
    from midsurf_lib.evaluation import evaluate_scores, load_items, report_markdown, write_report
    from midsurf_lib.pipeline import load_scorer

    if args.out:
        from midsurf_lib.io import check_output_dir

        check_output_dir(args.out)  # before the evaluation, not after the metrics were printed
    scorer = load_scorer(args.checkpoint)
    items, skipped = load_items(args.data, args.split, args.cache, skip_errors=True)
    for name, why in skipped:
        print(f"skipped {args.split} model {name}: {why}", file=sys.stderr)
    if skipped and not args.skip_broken:
        raise MidSurfError(f"{len(skipped)} {args.split} model(s) failed to load (listed above); pass --skip-broken to leave them out")
    theta = scorer.theta if args.theta is None else args.theta
    records = evaluate_scores(items, scorer.score, theta)
    print(report_markdown(f"{scorer.name} on {args.split}", records))
    if args.out:
        write_report(args.out, scorer.name, records, extra={"split": args.split, "theta": theta, **scorer.info})
        print(f"wrote {args.out}/metrics.json and metrics.md")
    return 0


def cmd_demo(args) -> int:
    """The main job on the bundled sample: its statistics, then every model paired with the shipped scorer."""
    from midsurf_lib.compose import groups_equal
    from midsurf_lib.dataset import Dataset, dataset_stats, format_stats_table
    from midsurf_lib.pipeline import DEFAULT_CHECKPOINT, load_scorer, pair_model

    root = Path(args.samples)
    ds = Dataset(root)
    print(f"MidSurf Kit demo on {root} ({len(ds)} models)\n")
    print(format_stats_table(dataset_stats(root)))
    print()
    if not DEFAULT_CHECKPOINT.exists():
        print(f"(no shipped model at {DEFAULT_CHECKPOINT}: describing the sample only)\n")
        for name in ds.names():
            sample = ds.sample(name)
            model = sample.load_model()
            ref = sample.reference()
            print(model.describe())
            print(f"  kind {sample.meta.kind}; {len(sample.relations)} relations -> {len(ref.groups)} reference groups\n")
        return 0
    scorer = load_scorer()
    print(f"scorer: {scorer.name} ({scorer.info.get('checkpoint')}), theta = {scorer.theta:.4f}\n")
    done = 0
    names = ds.names()
    for name in names:
        sample = ds.sample(name)
        res = pair_model(sample.load_model(), scorer)
        ok = groups_equal(res.composition, sample.reference())
        done += ok
        print(f"{res.summary()}\n  reference: {len(sample.reference().groups)} groups; "
              f"{'COMPLETED (groups match the reference exactly)' if ok else 'not completed'}")  # fmt: skip
    print(f"\ncompleted {done} of {len(names)} sample models")
    return 0


def register_pair(sub) -> None:
    """Add ``pair`` to the top-level subparsers."""
    p = sub.add_parser("pair", help="pair the faces of a STEP solid with a trained scorer")
    p.add_argument("step", nargs="+", help="STEP file, or several / a folder: then --json, --png and --html name folders "
                   "(one NAME.json/.png/.html per part; two parts with one NAME are refused) and a summary table is printed")
    p.add_argument("--checkpoint", type=input_file("checkpoint"), default=None, help="default: the shipped model")
    p.add_argument("--theta", type=probability, default=None, help="override the checkpoint's threshold (0..1)")
    p.add_argument("--solid", type=at_least(0), default=None, help="solid index for multi-body files")
    p.add_argument("--json", default=None, help="write the result here instead of printing it")
    p.add_argument("--png", default=None, help="render the composed groups to this PNG")
    p.add_argument("--html", default=None, help="write an interactive HTML view here")
    p.add_argument("--jobs", type=at_least(1), default=None,
                   help="worker processes for several parts (default: all cores; 1: one after another in this process)")
    p.set_defaults(func=cmd_pair)


def register_evaluate(sub) -> None:
    """Add ``evaluate`` to the top-level subparsers."""
    p = sub.add_parser("evaluate", help="evaluate a checkpoint on a dataset split")
    p.add_argument("--checkpoint", type=input_file("checkpoint"), default=None, help="default: the shipped model")
    p.add_argument("--data", required=True)
    p.add_argument("--split", default="test", choices=("train", "val", "test"))
    p.add_argument("--cache", default=DEFAULT_CACHE)
    p.add_argument("--theta", type=probability, default=None, help="override the checkpoint's threshold (0..1)")
    p.add_argument("--out", default=None, help="folder for metrics.json and metrics.md")
    p.add_argument("--skip-broken", action="store_true", help="leave out (and list) models that fail to load")
    p.set_defaults(func=cmd_evaluate)


def register_demo(sub) -> None:
    """Add ``demo`` to the top-level subparsers."""
    p = sub.add_parser("demo", help="run the main job on the bundled sample")
    p.add_argument("--samples", default=str(SAMPLES_DIR))
    p.set_defaults(func=cmd_demo)
