"""``midsurf experiments run`` and ``midsurf figures``: the paper's comparison suite.

The suite lives in :mod:`midsurf_lib.experiments`, which imports the geometry and the
learners; so that ``midsurf --help`` stays fast, the options here default to ``None``
and each handler fills what was not given from :class:`~midsurf_lib.experiments.SuiteConfig`
(the values, and so the behaviour, are the suite's defaults).
"""

from __future__ import annotations

import dataclasses
import json
import shlex
import sys
import time
from pathlib import Path

from midsurf_lib.errors import MidSurfError

__all__ = ["cmd_figures", "cmd_run", "register"]

#: SuiteConfig fields that ``experiments run`` and ``figures`` take from the command line when given.
_PATH_OPTIONS = ("data", "cache", "out", "figures")


def _given(args, names, defaults) -> dict:
    """``{name: value}`` of the options, each from ``args`` when given, else from ``defaults``."""
    return {n: getattr(args, n) if getattr(args, n) is not None else getattr(defaults, n) for n in names}


def cmd_figures(args) -> int:
    """Regenerate every table and figure from stored experiment artifacts."""
    from midsurf_lib.experiments import SuiteConfig, regenerate_figures

    d = SuiteConfig()
    cfg = SuiteConfig(**_given(args, _PATH_OPTIONS, d),
                      realdata=args.realdata if args.realdata else None,
                      stages=d.stages if args.realdata else tuple(s for s in d.stages if s != "realdata"))  # fmt: skip
    found = regenerate_figures(cfg)
    print(f"regenerated tables and figures in {cfg.figures}/ from {len(found)} stage(s): {', '.join(found)}")
    from midsurf_lib.fea.case_study import regenerate as fea_regenerate

    fea_regenerate(Path(cfg.out) / "fea_case", Path(cfg.figures))
    return 0


def cmd_run(args) -> int:
    """Run (or resume) the comparison suite and print its summary table."""
    from midsurf_lib.experiments import COMPLETION_COLS, PAIR_COLS, SuiteConfig, run_suite, wall_so_far
    from midsurf_lib.io import write_text
    from midsurf_lib.metrics import markdown_table

    if args.suite != "paper":
        raise MidSurfError(f"unknown suite {args.suite!r} (only 'paper')")
    d = SuiteConfig()
    stages = tuple(args.stages.split(",")) if args.stages else SuiteConfig.stages
    cfg = SuiteConfig(**_given(args, _PATH_OPTIONS + ("epochs", "xgb_rounds", "realdata"), d),
                      ablation_epochs=args.ablation_epochs, baseline_epochs=args.baseline_epochs,
                      threads=args.threads, max_models=args.max_models, stages=stages,
                      ablation_rows=tuple(args.ablation_rows.split(",")) if args.ablation_rows else None,
                      max_epochs=args.max_epochs)  # fmt: skip
    command = "midsurf experiments " + " ".join(shlex.quote(a) for a in sys.argv[2:])
    t0 = time.perf_counter()
    rows = run_suite(cfg, command)
    write_text(Path(cfg.out) / "suite.json", json.dumps(
        {"command": command, "wall_s": wall_so_far(Path(cfg.out), time.perf_counter() - t0), "config": dataclasses.asdict(cfg)},
        indent=1) + "\n")  # fmt: skip
    print(markdown_table(list(rows.values()), PAIR_COLS + COMPLETION_COLS))
    return 0


def register(sub) -> None:
    """Add ``experiments`` (with ``run``) and ``figures`` to the top-level subparsers."""
    exp = sub.add_parser("experiments", help="run the paper's comparison suite (resumable)")
    esub = exp.add_subparsers(dest="experiments_command", required=True)
    p = esub.add_parser("run")
    p.add_argument("--suite", default="paper")
    p.add_argument("--data", default=None)
    p.add_argument("--cache", default=None)
    p.add_argument("--out", default=None)
    p.add_argument("--figures", default=None)
    p.add_argument("--epochs", type=int, default=None, help="MidSurfNet epochs (paper: 100)")
    p.add_argument("--ablation-epochs", type=int, default=None, help="default: --epochs")
    p.add_argument("--baseline-epochs", type=int, default=None, help="MLP / UV-Net epochs; default: --epochs")
    p.add_argument("--xgb-rounds", type=int, default=None)
    p.add_argument("--threads", type=int, default=None)
    p.add_argument("--max-models", type=int, default=None, help="use only the first K models of each split (quick runs)")
    p.add_argument("--realdata", default=None)
    p.add_argument("--stages", default=None, help="comma list of: midsurfnet,rules,learned,ablations,realdata,fea")
    p.add_argument("--max-epochs", type=int, default=None,
                   help="train at most K more MidSurfNet epochs in this call (0: evaluate what is trained); "
                        "the stage is recorded as partial and a later call continues it")
    p.add_argument("--ablation-rows", default=None,
                   help="comma list of Table 4 rows to train in this call (slugs such as w_o_shape); default: all")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("figures", help="regenerate every table and figure in figures/ from experiment artifacts")
    p.add_argument("--data", default=None)
    p.add_argument("--cache", default=None)
    p.add_argument("--out", default=None)
    p.add_argument("--figures", default=None)
    p.add_argument("--realdata", default=None, help="also redo the real-part table from this folder")
    p.set_defaults(func=cmd_figures)
