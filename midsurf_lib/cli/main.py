"""The ``midsurf`` parser and entry point: global options, command groups, error handling.

Global options come before the command (``midsurf -v pair PART.step``):

``--version``
    print the kit's version and exit;
``-v`` / ``--verbose``
    show the library's diagnostics on stderr (``-v`` info, ``-vv`` debug);
``-q`` / ``--quiet``
    errors only (no warnings from the library's loggers).

Diagnostics go through :mod:`logging` (the ``midsurf`` logger of the command and the
``midsurf_lib.*`` loggers of the library); what a command prints as its result stays on
stdout.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys

import midsurf_lib
from midsurf_lib.cli import data, experiments, features, pairing, shell, training
from midsurf_lib.errors import MidSurfError, one_line_warnings

__all__ = ["build_parser", "configure_logging", "main"]

#: The command's own logger; library modules log under ``midsurf_lib.<module>``.
log = logging.getLogger("midsurf")
#: Loggers that the verbosity flags set (the command's and the library's).
LOGGERS = ("midsurf", "midsurf_lib")


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line (``midsurf pair: error: ...``), exit 2."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see `{self.prog} --help`)\n")


def build_parser(argv=None) -> argparse.ArgumentParser:
    """The full ``midsurf`` parser.

    Parameters
    ----------
    argv : sequence of str, optional
        Accepted for compatibility and ignored: every command group is registered,
        since none imports a heavy library before its command runs.

    Returns
    -------
    argparse.ArgumentParser

    Examples
    --------
    >>> args = build_parser().parse_args(["pair", "part.step", "--theta", "0.5"])
    >>> args.command, args.theta
    ('pair', 0.5)
    """
    parser = _Parser(prog="midsurf", description="MidSurf Kit: learned face pairing and mid-surfaces")
    parser.add_argument("--version", action="version", version=f"midsurf {midsurf_lib.__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="show diagnostics (-v info, -vv debug)")
    parser.add_argument("-q", "--quiet", dest="log_quiet", action="store_true", help="errors only, no warnings")
    sub = parser.add_subparsers(dest="command", required=True)
    data.register_info(sub)
    pairing.register_demo(sub)
    data.register(sub)
    features.register(sub)
    pairing.register_pair(sub)
    training.register(sub)
    pairing.register_evaluate(sub)
    experiments.register(sub)
    shell.register(sub)
    return parser


def configure_logging(verbose: int = 0, quiet: bool = False) -> int:
    """Send the ``midsurf`` and ``midsurf_lib`` loggers to stderr at the level the flags ask for.

    Parameters
    ----------
    verbose : int
        Number of ``-v`` flags: 0 warnings, 1 info, 2 or more debug.
    quiet : bool
        Errors only (wins over ``verbose``).

    Returns
    -------
    int
        The logging level set.
    """
    level = logging.ERROR if quiet else (logging.WARNING, logging.INFO)[verbose] if verbose < 2 else logging.DEBUG
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("midsurf: %(levelname)s: %(message)s"))
    for name in LOGGERS:
        logger = logging.getLogger(name)
        for old in [h for h in logger.handlers if getattr(h, "_midsurf", False)]:
            logger.removeHandler(old)
        handler._midsurf = True
        logger.addHandler(handler)
        logger.setLevel(level)
        logger.propagate = False
    return level


def main(argv=None) -> int:
    """Run ``midsurf`` with ``argv`` (default ``sys.argv[1:]``) and return the exit status.

    Errors the kit foresees (:class:`~midsurf_lib.errors.MidSurfError`) and file-system
    errors are one line on stderr with status 2; a closed pipe ends quietly (141), an
    interrupt with 130; usage errors exit with 2 from the parser.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments after the program name.

    Returns
    -------
    int
        The exit status.

    Examples
    --------
    >>> main(["data", "stats", "data/samples"])  # doctest: +SKIP
    | models | faces (mean) | ...
    0
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    configure_logging(args.verbose, args.log_quiet)
    one_line_warnings()
    log.debug("command %s", args.command)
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
