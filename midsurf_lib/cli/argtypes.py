"""``argparse`` types of the shell and pairing commands: bounded numbers and readable input files.

A value these refuse is a usage error (one line, status 2) before any work starts,
whichever route (``--pairing best`` included) would use it later.

>>> at_least(1, hi=100)("7")
7
>>> input_file("checkpoint")(".")
Traceback (most recent call last):
...
argparse.ArgumentTypeError: .: is a directory, expected a checkpoint file
"""

from __future__ import annotations

import argparse
import math
import os

__all__ = ["at_least", "input_file"]


def at_least(lo, kind=int, strict: bool = True, hi=None):
    """A number of ``kind`` that is ``>= lo`` (``> lo`` for floats unless ``strict`` is
    False) and, with ``hi``, at most ``hi``."""

    def parse(text):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        above = v > lo if strict else v >= lo
        if (kind is float and not (math.isfinite(v) and above)) or (kind is int and v < lo):
            raise argparse.ArgumentTypeError(f"must be {'>' if kind is float and strict else '>='} {lo}, got {text}")
        if hi is not None and v > hi:
            raise argparse.ArgumentTypeError(f"must be <= {hi}, got {text}")
        return v

    return parse


def input_file(what: str):
    """A path to an existing, readable regular file (``what`` names it in the message:
    ``"checkpoint"`` gives ``PATH: is a directory, expected a checkpoint file``)."""

    def parse(text):
        from midsurf_lib.io import special_kind

        try:
            st = os.stat(text)
        except FileNotFoundError:
            raise argparse.ArgumentTypeError(f"{text}: {what} file not found") from None
        except OSError as exc:
            raise argparse.ArgumentTypeError(f"{text}: cannot be read ({exc.strerror})") from None
        if os.path.isdir(text):
            raise argparse.ArgumentTypeError(f"{text}: is a directory, expected a {what} file")
        kind = special_kind(st.st_mode)
        if kind:
            raise argparse.ArgumentTypeError(f"{text}: is {kind}, expected a {what} file")
        if not os.access(text, os.R_OK):
            raise argparse.ArgumentTypeError(f"{text}: {what} file is not readable")
        return text

    return parse
