"""Several parts in one command (``midsurf pair DIR``, ``midsurf midsurface DIR``).

A batch command builds one job per part, all checked before any work (see
:mod:`midsurf_lib.cli.outputs`), and maps one per-part function over them: part in,
:class:`PartRecord` out. :func:`run_part` is the one place where the failure of a part
(of any kind: a bad STEP file or groups file, a mesher or render failure, a file that
cannot be written) becomes that part's record, so the batch goes on with the next
part; :func:`run_batch` prints each part's result (stdout) or error (stderr, one line)
as it comes. The per-part functions are module-level and take picklable arguments, so
the parts run on a process pool (``--jobs``, :mod:`midsurf_lib.parallel`).
"""

from __future__ import annotations

import functools
import logging
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

from midsurf_lib.errors import MidSurfError

__all__ = ["PartRecord", "STEP_SUFFIXES", "batch_jobs", "expand_steps", "failure_line", "run_part", "run_batch",
           "rendered"]  # fmt: skip

log = logging.getLogger("midsurf")
STEP_SUFFIXES = (".step", ".stp")


@dataclass(frozen=True)
class PartRecord:
    """What one part of a batch gave.

    Attributes
    ----------
    name : str
        The part's name (its file name without the suffix).
    step : str
        The STEP file.
    report : dict or None
        What the summary table shows of it (``None`` when it failed).
    text : str
        What to print for it on stdout.
    error : str or None
        One line saying why it failed.
    """

    name: str
    step: str
    report: dict | None = field(default=None, repr=False)
    text: str = field(default="", repr=False)
    error: str | None = None


def expand_steps(items) -> list[Path]:
    """STEP files named or contained (not recursively) in the given paths, in order.

    Raises
    ------
    MidSurfError
        A path that does not exist, is a special file (a FIFO, a device) or is a folder
        without ``.step`` / ``.stp`` files.
    """
    from midsurf_lib.io import special_kind

    out: list[Path] = []
    for it in items:
        p = Path(it)
        if p.is_dir():
            found = sorted(q for q in p.iterdir() if q.is_file() and q.suffix.lower() in STEP_SUFFIXES)
            if not found:
                raise MidSurfError(f"{p}: folder holds no .step/.stp file")
            out += found
        elif p.is_file():
            out.append(p)
        elif os.path.exists(p):
            raise MidSurfError(f"{p}: is {special_kind(os.stat(p).st_mode) or 'not a regular file'}, "
                               "expected a STEP file or a folder")  # fmt: skip
        else:
            raise MidSurfError(f"{p}: no such STEP file or folder")
    seen, uniq = set(), []
    for p in out:
        if p.resolve() not in seen:
            seen.add(p.resolve())
            uniq.append(p)
    return uniq


def failure_line(exc: BaseException) -> str:
    """One line for an exception: the kit's message, a file-system error with its path,
    or the type and first line of anything else."""
    if isinstance(exc, MidSurfError):
        return str(exc)
    if isinstance(exc, OSError):
        where = f"{exc.filename}: " if exc.filename else ""
        return f"{where}{exc.strerror or exc}"
    first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return f"unexpected {type(exc).__name__}" + (f": {first}" if first else "")


def rendered(path, render):
    """A writer for :meth:`midsurf_lib.io.StagedFiles.write_with` that renders a picture
    with ``render(tmp_path)``; a failure of the renderer (no OpenGL, no trame) becomes
    one :class:`MidSurfError` naming ``path``."""

    def write(tmp):
        try:
            render(tmp)
        except MidSurfError:
            raise
        except Exception as exc:  # noqa: BLE001 - a render failure of any kind is one line
            why = failure_line(exc).removeprefix("unexpected ")
            raise MidSurfError(f"{path}: could not be rendered ({why})") from None

    return write


def run_part(work, job, args) -> PartRecord:
    """``work(job, args)``, or the record of its failure (the one place a part's failure
    is caught; Ctrl-C and exits still end the run)."""
    try:
        return work(job, args)
    except Exception as exc:  # noqa: BLE001 - any failure of one part is that part's result
        if not isinstance(exc, (MidSurfError, OSError)):
            log.debug("%s failed", job.step, exc_info=True)
        return PartRecord(name=Path(job.step).stem, step=str(job.step), error=failure_line(exc))


def run_batch(work, jobs, args, progress: bool = True) -> list[PartRecord]:
    """Map ``work`` over ``jobs`` (through :func:`run_part`), printing each result as it comes.

    With ``args.jobs`` above 1 (default: all cores, :func:`midsurf_lib.parallel.default_jobs`)
    the parts run on that many worker processes (:func:`midsurf_lib.parallel.map_items`;
    each writes its own files, which are the ones a serial run writes), else one after
    another in this process (larger STEP files handed out first, so the longest part does
    not start last). A part's text goes to stdout, a failure to stderr as
    ``STEP: error: MESSAGE``, in the order the parts finish; with ``progress`` (and more
    than one job) a progress bar runs on stderr. A worker that dies on a part fails that
    part only.

    Returns
    -------
    list of PartRecord
        In the order of ``jobs``.
    """
    from midsurf_lib.parallel import Failure, map_items

    bar = None
    if progress and len(jobs) > 1:
        from tqdm import tqdm

        bar = tqdm(total=len(jobs), unit="part", file=sys.stderr, dynamic_ncols=True)
    records: list = [None] * len(jobs)

    def show(k: int, rec) -> None:
        if isinstance(rec, Failure):  # the worker died, or the record could not travel back
            rec = PartRecord(name=Path(jobs[k].step).stem, step=str(jobs[k].step), error=str(rec))
        records[k] = rec
        say = bar.write if bar is not None else print
        if rec.error is not None:
            say(f"{rec.step}: error: {rec.error}", file=sys.stderr)
        elif rec.text:
            say(rec.text, file=sys.stdout)
        if bar is not None:
            bar.update(1)

    try:
        map_items(functools.partial(run_part, work, args=args), jobs, jobs=batch_jobs(args, len(jobs)), on_result=show,
                  cost=_step_bytes)  # fmt: skip
    finally:
        if bar is not None:
            bar.close()
    return records


def _step_bytes(job) -> float:
    """A part's expected work for the pool's order: the size of its STEP file."""
    try:
        return float(os.path.getsize(job.step))
    except OSError:
        return 0.0


def batch_jobs(args, n_parts: int) -> int:
    """Worker processes for ``n_parts`` parts: ``--jobs``, default all cores, never more than the parts."""
    from midsurf_lib.parallel import default_jobs

    return max(1, min(getattr(args, "jobs", None) or default_jobs(), n_parts))
