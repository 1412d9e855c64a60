"""The ``midsurf`` command.

Sub-commands are registered by the modules that implement them (each exposes
``register(subparsers)``), so this file only wires the groups together::

    midsurf info PART.step              describe a STEP solid (faces, adjacency, sizes)
    midsurf data stats DIR              Table-1 statistics of a MidSurf-format folder
    midsurf data generate / audit       synthetic benchmark (midsurf_lib.synth.cli)
    midsurf features build DIR          pair-feature cache (midsurf_lib.features.cli)
    midsurf pair / train / evaluate     the learned scorer (midsurf_lib.pipeline_cli)
    midsurf experiments run             the paper's comparison suite (midsurf_lib.experiments)
    midsurf demo                        the main job on the bundled sample
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import os
import sys
from pathlib import Path

from midsurf_lib.errors import MidSurfError, one_line_warnings

#: Modules that add to the ``midsurf data`` group.
DATA_PLUGINS = ("midsurf_lib.synth.cli",)
#: Modules that add top-level command groups.
TOP_PLUGINS = ("midsurf_lib.features.cli", "midsurf_lib.pipeline_cli", "midsurf_lib.experiments", "midsurf_lib.shell_cli")

#: Top-level commands of the plugins that are slow to import (the features package loads
#: OpenCASCADE), with their one-line help: `midsurf --help` lists them without importing
#: the plugin, and a command imports only its own plugin. A plugin missing here is
#: always imported. tests/test_shell_cli.py checks this table against the plugins.
LAZY_COMMANDS = {
    "features": ("midsurf_lib.features.cli", "pair-feature cache"),
    "pair": ("midsurf_lib.pipeline_cli", "pair the faces of a STEP solid with a trained scorer"),
    "train": ("midsurf_lib.pipeline_cli", "train MidSurfNet on a MidSurf-format dataset (resumable)"),
    "evaluate": ("midsurf_lib.pipeline_cli", "evaluate a checkpoint on a dataset split"),
    "experiments": ("midsurf_lib.experiments", "run the paper's comparison suite (resumable)"),
    "figures": ("midsurf_lib.experiments", "regenerate every table and figure in figures/ from experiment artifacts"),
}

SAMPLES_DIR = Path(__file__).resolve().parent.parent / "data" / "samples"


def _plugins(names):
    """Import the plugin modules that exist (a missing file is a capability not yet built)."""
    for name in names:
        if importlib.util.find_spec(name) is not None:
            yield importlib.import_module(name)


def cmd_info(args) -> int:
    from midsurf_lib.brep import load_step

    model = load_step(args.step, solid_index=args.solid)
    print(model.describe())
    if importlib.util.find_spec("midsurf_lib.shellcheck") is not None:
        importlib.import_module("midsurf_lib.shellcheck").print_thickness(model)
    return 0


def cmd_data_stats(args) -> int:
    from midsurf_lib.dataset import dataset_stats, format_stats_table

    stats = dataset_stats(args.dir, n_faces_from_step=args.from_step)
    print(format_stats_table(stats))
    return 0


def cmd_demo(args) -> int:
    """Describe the bundled sample; later stages extend this with the full chain."""
    from midsurf_lib.dataset import Dataset, dataset_stats, format_stats_table

    root = Path(args.samples)
    ds = Dataset(root)
    print(f"MidSurf Kit demo on {root} ({len(ds)} models)\n")
    print(format_stats_table(dataset_stats(root)))
    print()
    demo = importlib.util.find_spec("midsurf_lib.pipeline_cli")
    if demo is not None:
        return importlib.import_module("midsurf_lib.pipeline_cli").run_demo(ds, args)
    for name in ds.names():
        sample = ds.sample(name)
        model = sample.load_model()
        ref = sample.reference()
        print(model.describe())
        print(
            f"  kind {sample.meta.kind}; {len(sample.relations)} support relations -> "
            f"{len(ref.groups)} reference groups, {len(ref.lateral_faces(model.n_faces))} lateral faces\n"
        )
    return 0


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line (``midsurf pair: error: ...``), exit 2."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see `{self.prog} --help`)\n")


def build_parser(argv=None) -> argparse.ArgumentParser:
    """The full parser; with ``argv`` the ``data`` plugins load only when ``data`` is in it."""
    parser = _Parser(prog="midsurf", description="MidSurf Kit: learned face pairing and mid-surfaces")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("info", help="describe one STEP solid")
    p.add_argument("step")
    p.add_argument("--solid", type=int, default=None, help="solid index for multi-body files")
    p.set_defaults(func=cmd_info)

    p = sub.add_parser("demo", help="run the main job on the bundled sample")
    p.add_argument("--samples", default=str(SAMPLES_DIR))
    p.set_defaults(func=cmd_demo)

    data = sub.add_parser("data", help="MidSurf-format datasets")
    data_sub = data.add_subparsers(dest="data_command", required=True)
    p = data_sub.add_parser("stats", help="print the Table-1 statistics of a dataset folder")
    p.add_argument("dir")
    p.add_argument("--from-step", action="store_true", help="count faces from the STEP files, not the metadata")
    p.set_defaults(func=cmd_data_stats)
    if argv is None or "data" in argv:  # the data plugins import cadquery (about 2 s of start-up)
        for mod in _plugins(DATA_PLUGINS):
            mod.register(data_sub)
    command = next((a for a in argv if not a.startswith("-")), None) if argv is not None else None
    for name in TOP_PLUGINS:
        lazy = [c for c, (m, _) in LAZY_COMMANDS.items() if m == name]
        if argv is None or not lazy or command in lazy:
            for mod in _plugins((name,)):
                mod.register(sub)
        else:  # listed in --help only; this call does not run them
            for c in lazy:
                sub.add_parser(c, help=LAZY_COMMANDS[c][1])
    return parser


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    one_line_warnings()
    try:
        rc = int(args.func(args) or 0)
        sys.stdout.flush()
        return rc
    except MidSurfError as exc:
        print(f"midsurf: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # The reader of our output went away (`midsurf pair x.step | head`): stop quietly,
        # and point stdout at devnull so the interpreter's own flush at exit cannot fail.
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return 141
    except KeyboardInterrupt:
        print("midsurf: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:
        # A file-system problem no check foresaw (disk full, a folder removed mid-run): one line.
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"midsurf: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
