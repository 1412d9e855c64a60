"""``midsurf info``, ``midsurf data stats``, ``midsurf data generate`` and ``midsurf data audit``.

Each subcommand sets ``func`` to a handler taking the parsed arguments and returning
an exit status; the handlers import the geometry and generator modules themselves.
"""

from __future__ import annotations

import argparse
import sys

__all__ = ["register", "register_info", "cmd_info", "cmd_data_stats", "cmd_generate", "cmd_audit"]


def cmd_info(args) -> int:
    """Describe one STEP solid and its wall thickness."""
    from midsurf_lib.brep import load_step
    from midsurf_lib.shellcheck import print_thickness

    model = load_step(args.step, solid_index=args.solid)
    print(model.describe())
    print_thickness(model)
    return 0


def cmd_data_stats(args) -> int:
    """Print the Table-1 statistics of a MidSurf-format folder."""
    from midsurf_lib.dataset import dataset_stats, format_stats_table

    stats = dataset_stats(args.dir, n_faces_from_step=args.from_step)
    print(format_stats_table(stats))
    return 0


def _fractions(text: str) -> tuple:
    try:
        vals = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected three comma-separated fractions, got {text!r}") from None
    if len(vals) != 3 or abs(sum(vals) - 1.0) > 1e-6 or min(vals) < 0:
        raise argparse.ArgumentTypeError(f"split fractions must be three non-negative numbers summing to 1, got {text!r}")
    return vals


def cmd_generate(args) -> int:
    """Generate (or resume) a synthetic dataset and print its Table-1 statistics."""
    from midsurf_lib.synth.generate import config_for, generate

    cfg = config_for(args.generator, n=args.n, seed=args.seed, small=args.small, cover=args.cover, kind_per_index=args.kind_per_index, fractions=args.split)
    res = generate(args.out, cfg, jobs=args.jobs, progress=not args.quiet)
    print(res["table"])
    print(f"\n{res['built']} model(s) built, {res['regenerated']} near-duplicate(s) regenerated, {res['seconds']:.1f} s")
    return 0


def cmd_audit(args) -> int:
    """Audit a dataset folder; non-zero exit status when any model fails."""
    from midsurf_lib.synth.audit import audit_dataset, format_audit

    if args.render and not args.out:
        print("--render needs --out PNGDIR", file=sys.stderr)
        return 2
    rep = audit_dataset(args.dir, jobs=args.jobs, progress=not args.quiet, render=args.render, png_dir=args.out, seed=args.seed)
    print(format_audit(rep))
    return 0 if not rep["failed"] and rep["split_ok"] else 1


def register_info(sub) -> None:
    """Add ``info`` to the top-level subparsers."""
    p = sub.add_parser("info", help="describe one STEP solid")
    p.add_argument("step")
    p.add_argument("--solid", type=int, default=None, help="solid index for multi-body files")
    p.set_defaults(func=cmd_info)


def register(sub) -> None:
    """Add the ``data`` group (``stats``, ``generate``, ``audit``) to the top-level subparsers."""
    data = sub.add_parser("data", help="MidSurf-format datasets")
    data_sub = data.add_subparsers(dest="data_command", required=True)
    p = data_sub.add_parser("stats", help="print the Table-1 statistics of a dataset folder")
    p.add_argument("dir")
    p.add_argument("--from-step", action="store_true", help="count faces from the STEP files, not the metadata")
    p.set_defaults(func=cmd_data_stats)
    register_synth(data_sub)


def register_synth(subparsers) -> None:
    """Add ``generate`` and ``audit`` to the ``midsurf data`` subparsers."""
    g = subparsers.add_parser("generate", help="generate the synthetic MidSurf benchmark (resumable, deterministic)")
    g.add_argument("--out", required=True, help="dataset folder (an interrupted run there is resumed)")
    g.add_argument("--n", type=int, default=1575, help="number of models (default 1575)")
    g.add_argument("--seed", type=int, default=0, help="master seed (default 0)")
    g.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    g.add_argument("--small", action="store_true", help="small parts (at most 60 faces)")
    g.add_argument("--cover", action="store_true", help="cycle through all families and kinds")
    g.add_argument("--kind-per-index", action=argparse.BooleanOptionalAction, default=True,
                   help="draw kind and family once per model, not per attempt, so kind shares match the targets "
                        "(default; --no-kind-per-index redraws them per attempt, as generator synth-1 did)")
    g.add_argument("--split", type=_fractions, default=(0.70, 0.15, 0.15), help="train,val,test fractions (default 0.7,0.15,0.15)")
    g.add_argument("--generator", choices=("synth-2", "synth-4"), default="synth-2",
                   help="synth-2: the benchmark families (default); synth-4: real-like moulded shells and bent sheet metal")
    g.add_argument("--quiet", action="store_true", help="no progress bar")
    g.set_defaults(func=cmd_generate)
    a = subparsers.add_parser("audit", help="check label invariants of a dataset and render a few models")
    a.add_argument("dir", help="dataset folder")
    a.add_argument("--render", type=int, default=0, metavar="K", help="render K models (needs --out)")
    a.add_argument("--out", default=None, metavar="PNGDIR", help="folder for the renders")
    a.add_argument("--seed", type=int, default=0, help="which models to render")
    a.add_argument("--jobs", type=int, default=1, help="worker processes")
    a.add_argument("--quiet", action="store_true", help="no progress bar")
    a.set_defaults(func=cmd_audit)
