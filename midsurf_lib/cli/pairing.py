"""``midsurf pair``, ``midsurf evaluate`` and ``midsurf demo``: the learned scorer on parts and splits."""

from __future__ import annotations

import sys
from pathlib import Path

from midsurf_lib.errors import MidSurfError, probability
from midsurf_lib.paths import DEFAULT_CACHE, SAMPLES_DIR

__all__ = ["cmd_demo", "cmd_evaluate", "cmd_pair", "register_demo", "register_evaluate", "register_pair"]


def cmd_pair(args) -> int:
    from midsurf_lib.io import check_output_file, dumps_json
    from midsurf_lib.pipeline import load_scorer, pair_step, write_json

    steps = args.step if isinstance(args.step, list) else [args.step]
    if len(steps) > 1 or Path(steps[0]).is_dir():  # several parts: one JSON each, a summary table
        from midsurf_lib.cli.shell import pair_many

        return pair_many(args, steps)
    args.step = steps[0]
    seen = {Path(args.step).resolve(): "the input STEP file"}
    for option, out in (("--json", args.json), ("--png", args.png), ("--html", args.html)):
        if out:
            check_output_file(out)  # every output path before any work, so none fails after another was written
            key = Path(out).resolve()
            if key in seen:
                raise MidSurfError(f"{out}: {option} would overwrite {seen[key]}")
            seen[key] = option
    scorer = load_scorer(args.checkpoint)
    res = pair_step(args.step, scorer, solid_index=args.solid, theta=args.theta)
    data = res.to_json()
    if args.json:
        write_json(res, args.json)
        print(res.summary())
    else:
        print(dumps_json(data, indent=1))
    if args.png or args.html:
        from midsurf_lib.viz import scene

        for path, write in ((args.png, scene.render_png), (args.html, scene.export_html)):
            if not path:
                continue
            try:
                write(res.model, res.composition, path)
            except MidSurfError:
                raise
            except Exception as exc:  # noqa: BLE001 - a render failure (no OpenGL, no trame) is one line too
                why = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
                raise MidSurfError(f"{path}: could not be rendered ({type(exc).__name__}{': ' + why if why else ''})") from None
            print(f"wrote {path}", file=sys.stderr)
    return 0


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
                   "(one NAME.json/.png/.html per part) and a summary table is printed")
    p.add_argument("--checkpoint", default=None, help="default: the shipped model")
    p.add_argument("--theta", type=probability, default=None, help="override the checkpoint's threshold (0..1)")
    p.add_argument("--solid", type=int, default=None, help="solid index for multi-body files")
    p.add_argument("--json", default=None, help="write the result here instead of printing it")
    p.add_argument("--png", default=None, help="render the composed groups to this PNG")
    p.add_argument("--html", default=None, help="write an interactive HTML view here")
    p.set_defaults(func=cmd_pair)


def register_evaluate(sub) -> None:
    """Add ``evaluate`` to the top-level subparsers."""
    p = sub.add_parser("evaluate", help="evaluate a checkpoint on a dataset split")
    p.add_argument("--checkpoint", default=None, help="default: the shipped model")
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
