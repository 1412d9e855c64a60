"""``midsurf pair``, ``midsurf train``, ``midsurf evaluate`` and the demo's main job."""

from __future__ import annotations

import dataclasses
import json
import shlex
import sys
import time
from pathlib import Path

from midsurf_lib.errors import MidSurfError, positive_int, probability
from midsurf_lib.features.cli import DEFAULT_CACHE


def cmd_pair(args) -> int:
    from midsurf_lib.io import check_output_file, dumps_json
    from midsurf_lib.pipeline import load_scorer, pair_step, write_json

    steps = args.step if isinstance(args.step, list) else [args.step]
    if len(steps) > 1 or Path(steps[0]).is_dir():  # several parts: one JSON each, a summary table
        from midsurf_lib.shell_cli import pair_many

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


def _ship(result, dest: Path, command: str) -> None:
    from midsurf_lib.checkpoint import save_checkpoint

    names = tuple(f"attr{k}" for k in range(result.model.config.node_attr_dim))
    src = result.out_dir / "best.json" if result.out_dir else None
    if src and src.exists():
        names = tuple(json.loads(src.read_text())["node_attr_names"])
    save_checkpoint(dest, result.model, result.theta, names, metrics=result.best, command=command,
                    extra={"epochs_completed": len(result.history)})  # fmt: skip


def _init_state(path, scfg):
    """Weights of a checkpoint to fine-tune from (``--init``), checked against the config."""
    if not path:
        return None
    from midsurf_lib.checkpoint import load_checkpoint

    ck = load_checkpoint(path)
    if ck.config.to_dict() != scfg.to_dict():
        raise MidSurfError(f"{path}: --init checkpoint has another scorer config than this run")
    return ck.model.state_dict()


def cmd_train(args) -> int:
    from midsurf_lib.evaluation import load_items
    from midsurf_lib.io import check_output_dir, check_output_file
    from midsurf_lib.scorer import ABLATIONS, ScorerConfig
    from midsurf_lib.train import TrainConfig, fit, load_mixture

    check_output_dir(args.out)
    if args.ship:
        check_output_file(args.ship)
    t0 = time.perf_counter()
    splits = {}
    for split in ("train", "val"):
        items, skipped = load_mixture(args.data, split, args.cache, skip_errors=args.skip_broken)
        for name, why in skipped:
            print(f"skipped {split} model {name}: {why}", file=sys.stderr)
        splits[split] = items
    train, val = splits["train"], splits["val"]
    print(f"features ready: {len(train)} train / {len(val)} val models ({time.perf_counter() - t0:.1f} s)")
    n_attr = int(train[0][0].node_attr.shape[1])
    if args.ablation:
        if args.ablation not in ABLATIONS:
            raise MidSurfError(f"unknown ablation {args.ablation!r}; choose from {sorted(ABLATIONS)}")
        scfg = dataclasses.replace(ABLATIONS[args.ablation], node_attr_dim=n_attr)
    else:
        scfg = ScorerConfig(node_attr_dim=n_attr)
    cfg = TrainConfig(epochs=args.epochs, num_threads=args.threads)
    command = "midsurf train " + " ".join(shlex.quote(a) for a in sys.argv[2:])
    res = fit(train, val, scfg, cfg, out_dir=args.out, resume=not args.restart, max_epochs=args.max_epochs,
              command=command, init_state=_init_state(args.init, scfg))  # fmt: skip
    print(f"trained {res.epochs_run} epoch(s) in this call; best epoch {res.best.get('epoch')}: "
          f"val AP {res.best.get('ap', float('nan')):.4f}, F1 {res.best.get('f1', float('nan')):.4f}, theta {res.theta:.4f}")  # fmt: skip
    if args.ship:
        _ship(res, Path(args.ship), command)
        print(f"shipped checkpoint -> {args.ship}")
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


def run_demo(ds, args) -> int:
    """The main job on the bundled sample: pair every model with the shipped scorer."""
    from midsurf_lib.compose import groups_equal
    from midsurf_lib.pipeline import DEFAULT_CHECKPOINT, load_scorer, pair_model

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


def register(sub) -> None:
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

    p = sub.add_parser("train", help="train MidSurfNet on a MidSurf-format dataset (resumable)")
    p.add_argument("--data", required=True, nargs="+", metavar="DIR[:limit=N][:repeat=K]",
                   help="one or more MidSurf folders; ':limit=N' keeps the first N models of each split, "
                   "':repeat=K' lists each training model K times per epoch")  # fmt: skip
    p.add_argument("--init", default=None, help="start from this checkpoint's weights (fine-tuning)")
    p.add_argument("--out", required=True, help="run folder (resume.pt, log.csv, best.pt)")
    p.add_argument("--cache", default=DEFAULT_CACHE)
    p.add_argument("--epochs", type=positive_int, default=100)
    p.add_argument("--max-epochs", type=positive_int, default=None, help="stop after this many epochs in this call")
    p.add_argument("--ablation", default=None, help="train an ablation variant (see scorer.ABLATIONS)")
    p.add_argument("--threads", type=positive_int, default=None)
    p.add_argument("--ship", default=None, help="also write the selected checkpoint here")
    p.add_argument("--skip-broken", action="store_true", help="leave out (and list) models that fail to load")
    p.add_argument("--restart", action="store_true", help="ignore the resume state in --out and train from epoch 0")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("evaluate", help="evaluate a checkpoint on a dataset split")
    p.add_argument("--checkpoint", default=None, help="default: the shipped model")
    p.add_argument("--data", required=True)
    p.add_argument("--split", default="test", choices=("train", "val", "test"))
    p.add_argument("--cache", default=DEFAULT_CACHE)
    p.add_argument("--theta", type=probability, default=None, help="override the checkpoint's threshold (0..1)")
    p.add_argument("--out", default=None, help="folder for metrics.json and metrics.md")
    p.add_argument("--skip-broken", action="store_true", help="leave out (and list) models that fail to load")
    p.set_defaults(func=cmd_evaluate)
