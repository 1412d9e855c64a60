"""The ``midsurf`` parser (midsurf_lib.cli): global options, every command wired, fast start-up."""

from __future__ import annotations

import argparse
import importlib.metadata
import logging
import subprocess
import sys

import pytest

import midsurf_lib
from midsurf_lib.cli import build_parser, main
from midsurf_lib.cli.main import configure_logging

from conftest import REPO, SAMPLES

HEAVY = ("OCP", "torch", "cadquery", "pyvista", "gmsh")


def _leaves(parser: argparse.ArgumentParser, prefix=()):
    """(command words, leaf parser) of every runnable command."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield prefix, parser
        return
    for name, child in subs[0].choices.items():
        yield from _leaves(child, prefix + (name,))


def test_every_command_has_a_handler():
    leaves = dict(_leaves(build_parser()))
    expected = {("info",), ("demo",), ("data", "stats"), ("data", "generate"), ("data", "audit"), ("features", "build"),
                ("pair",), ("train",), ("evaluate",), ("experiments", "run"), ("figures",), ("midsurface",), ("modal",)}  # fmt: skip
    assert set(leaves) == expected
    for words, p in leaves.items():
        assert callable(p.get_default("func")), words


def test_version_is_the_package_metadata(capsys):
    assert midsurf_lib.__version__ == importlib.metadata.version("midsurf-kit")
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"midsurf {midsurf_lib.__version__}"


def test_verbosity_flags_set_the_loggers(capsys):
    assert configure_logging(0) == logging.WARNING
    assert configure_logging(1) == logging.INFO
    assert configure_logging(3) == logging.DEBUG
    assert configure_logging(2, quiet=True) == logging.ERROR
    # one handler however often it is configured, on the command's and the library's loggers
    for name in ("midsurf", "midsurf_lib"):
        assert sum(getattr(h, "_midsurf", False) for h in logging.getLogger(name).handlers) == 1
    plain = main(["data", "stats", str(SAMPLES)]), capsys.readouterr()
    loud = main(["-vv", "data", "stats", str(SAMPLES)]), capsys.readouterr()
    assert plain[0] == loud[0] == 0
    assert loud[1].out == plain[1].out  # the result on stdout does not change
    assert "midsurf: DEBUG: command data" in loud[1].err and "DEBUG" not in plain[1].err
    logging.getLogger("midsurf_lib.pipeline").info("probe")
    assert "midsurf: INFO: probe" in capsys.readouterr().err  # library loggers follow the flags
    main(["-q", "data", "stats", str(SAMPLES)])
    capsys.readouterr()
    logging.getLogger("midsurf_lib.pipeline").warning("probe")
    assert "probe" not in capsys.readouterr().err
    configure_logging(0)


def test_experiments_defaults_come_from_the_suite_config():
    from midsurf_lib.cli.experiments import _PATH_OPTIONS, _given
    from midsurf_lib.experiments import SuiteConfig

    d = SuiteConfig()
    args = build_parser().parse_args(["experiments", "run"])
    assert _given(args, _PATH_OPTIONS + ("epochs", "xgb_rounds", "realdata"), d) == {
        "data": d.data, "cache": d.cache, "out": d.out, "figures": d.figures,
        "epochs": d.epochs, "xgb_rounds": d.xgb_rounds, "realdata": d.realdata}  # fmt: skip
    args = build_parser().parse_args(["figures", "--out", "x"])
    assert _given(args, _PATH_OPTIONS, d)["out"] == "x"
    stages = next(a for a in dict(_leaves(build_parser()))[("experiments", "run")]._actions if a.dest == "stages")
    assert stages.help == "comma list of: " + ",".join(d.stages)


@pytest.mark.parametrize("argv", [["--help"], ["pair", "x.step"], ["train", "--data", "d", "--out", "o"],
                                  ["experiments", "run"], ["data", "generate", "--out", "o"], ["features", "build", "d"]])  # fmt: skip
def test_parsing_imports_no_heavy_library(argv):
    code = (f"import sys; from midsurf_lib.cli import build_parser; p = build_parser(); "
            f"p.parse_args({argv!r}) if {argv!r} != ['--help'] else None; "
            f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_python_m_runs_the_command():
    out = subprocess.run([sys.executable, "-m", "midsurf_lib.cli", "--version"], cwd=REPO, capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == f"midsurf {midsurf_lib.__version__}"


@pytest.mark.parametrize("bad", ["0", "-1e-3", "nan", "inf", "fast"])
def test_train_rejects_a_bad_learning_rate(bad, capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["train", "--data", "d", "--out", "o", "--lr", bad])
    assert "--lr" in capsys.readouterr().err


def test_train_variant_flags_parse():
    args = build_parser().parse_args(["train", "--data", "d", "--out", "o", "--aspect", "--hops", "--lr", "1e-3"])
    assert args.aspect and args.hops and args.lr == 1e-3 and args.seed is None
    args = build_parser().parse_args(["train", "--data", "d", "--out", "o", "--bins", "16", "--no-shape", "--seed", "7"])
    assert args.bins == 16 and args.no_shape and args.seed == 7
