"""The kit's single exception type.

Every problem the kit detects in its input (a missing or corrupt STEP file, a shell
instead of a solid, a face id out of range, NaN features, a file that is not a
checkpoint, ...) is raised as :class:`MidSurfError`, with a message that names the
file (or object) and the problem, so callers can catch one type.
"""

from __future__ import annotations


class MidSurfError(Exception):
    """An input the kit cannot process, with a message naming what and why."""


class MidSurfWarning(UserWarning):
    """A problem the kit recovered from (a rebuilt cache entry, a face kept as lateral
    because it could not be tessellated), with a message naming what and why. The
    ``midsurf`` command prints each as one line, ``midsurf: warning: ...``."""


def one_line_warnings() -> None:
    """Show :class:`MidSurfWarning` as ``midsurf: warning: MESSAGE`` on stderr (one line,
    no source line); other warnings keep Python's format. The CLI and its workers call it."""
    import sys
    import warnings

    if getattr(warnings.showwarning, "_midsurf", False):
        return
    previous = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, MidSurfWarning):
            print(f"midsurf: warning: {message}", file=file or sys.stderr)
        else:
            previous(message, category, filename, lineno, file, line)

    show._midsurf = True
    warnings.showwarning = show


def check_probability(value, what: str = "theta") -> float:
    """``value`` as a float in ``[0, 1]``; anything else (NaN, inf, -1, 2, text) is an error.

    The one validator of thresholds and probabilities, used by the ``--theta`` options,
    the decision rule and the checkpoint loader.

    >>> check_probability("0.25")
    0.25
    >>> check_probability(float("nan"))
    Traceback (most recent call last):
    ...
    midsurf_lib.errors.MidSurfError: theta must be a probability in [0, 1], got nan
    """
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise MidSurfError(f"{what} must be a probability in [0, 1], got {value!r}") from None
    if not (0.0 <= x <= 1.0):  # False for NaN too
        raise MidSurfError(f"{what} must be a probability in [0, 1], got {value}")
    return x


def probability(text: str) -> float:
    """``argparse`` type for probability options (``--theta 0.4``); see :func:`check_probability`."""
    import argparse

    try:
        return check_probability(text, "value")
    except MidSurfError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def positive_int(text: str) -> int:
    """``argparse`` type for counts that must be at least 1 (``--jobs``, ``--epochs``, ...)."""
    import argparse

    try:
        value = int(text)
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {value}")
    return value


def positive_float(text: str) -> float:
    """``argparse`` type for finite values above 0 (``--lr``)."""
    import argparse
    import math

    try:
        value = float(text)
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value
