"""Safe file output: every file the kit writes goes through this module.

A write goes to a temporary file in the destination's folder and is renamed over the
destination, so a reader (or a run killed half-way) never sees a half-written file.
Before anything is written the destination is checked (:func:`check_output_file`):

- an existing directory, character or block device, FIFO or socket is refused, never
  replaced (``--json /dev/null`` run as root must not replace ``/dev/null``);
- a symbolic link is followed, so the link stays and its target is rewritten;
- a parent that is a regular file, a read-only folder or a missing folder that cannot be
  created is reported as one :class:`~midsurf_lib.errors.MidSurfError` naming the path.

The new file gets the permission bits ``open()`` would give it: those of the regular
file it replaces, else ``0o666`` less the process umask (``mkstemp`` alone gives 0600).

Commands call :func:`check_output_file` / :func:`check_output_dir` on every output path
before they start work, so a bad ``--png`` does not fail after the ``--json`` was written.
The files of one run are written through one :class:`StagedFiles`: each goes to a
temporary file beside its destination, and :meth:`StagedFiles.commit` renames them all
at the end, so a run that fails half-way leaves every earlier output as it was.

:func:`dumps_json` writes strict JSON: NaN and infinities become ``null`` (Python's
``json`` would write the non-standard tokens ``NaN`` / ``Infinity``), numpy scalars and
arrays become numbers and lists.

>>> dumps_json({"ap": float("nan"), "n": 3})
'{"ap": null, "n": 3}'
"""

from __future__ import annotations

import json
import math
import os
import re
import stat
import tempfile
from pathlib import Path
from typing import Any, Callable

from midsurf_lib.errors import MidSurfError

__all__ = [
    "check_output_file",
    "check_output_dir",
    "special_kind",
    "StagedFiles",
    "write_bytes",
    "write_text",
    "write_with",
    "write_json",
    "dumps_json",
    "jsonable",
    "default_file_mode",
    "remove_stale_temporaries",
]

_KINDS = (
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a FIFO"),
    (stat.S_ISSOCK, "a socket"),
)


def _umask() -> int:
    """The process umask, read without changing it where the OS allows."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def default_file_mode() -> int:
    """``0o666`` less the process umask (what ``open()`` gives a new file)."""
    return 0o666 & ~_umask()


def _reason(exc: OSError) -> str:
    return exc.strerror or type(exc).__name__


def _nearest_existing(folder: Path) -> Path:
    p = folder
    while not os.path.lexists(p) and p != p.parent:
        p = p.parent
    return p


def special_kind(mode: int) -> str | None:
    """What a file of ``st_mode`` ``mode`` is when it is neither a regular file nor a
    folder (``"a FIFO"``, ``"a character device"``, ...), else ``None``.

    >>> import stat
    >>> special_kind(stat.S_IFIFO), special_kind(stat.S_IFREG)
    ('a FIFO', None)
    """
    for test, what in _KINDS:
        if test(mode):
            return what
    return None


def check_output_file(path: str | os.PathLike) -> Path:
    """Check that ``path`` can be written as a regular file; return the path to write.

    Symbolic links are resolved (the returned path is the link's target). Nothing is
    created.

    Raises
    ------
    MidSurfError
        ``PATH: is a directory``, ``PATH: is a character device ... (refusing to
        replace it)``, ``PATH: cannot create folder ...: FILE is not a folder``,
        ``PATH: folder ... is not writable``.
    """
    given = Path(path)
    if str(path) == "":
        raise MidSurfError("empty output path")
    target = Path(os.path.realpath(given)) if given.is_symlink() else given
    try:
        st = os.stat(target)
    except FileNotFoundError:
        st = None
    except NotADirectoryError:
        st = None  # a parent is a file: reported below
    except OSError as exc:
        raise MidSurfError(f"{given}: cannot be written ({_reason(exc)})") from None
    if st is not None:
        if stat.S_ISDIR(st.st_mode):
            raise MidSurfError(f"{given}: is a directory, expected a file name")
        what = special_kind(st.st_mode)
        if what:
            raise MidSurfError(f"{given}: is {what}, not a regular file (refusing to replace it)")
    parent = target.parent
    anchor = _nearest_existing(parent)
    if not anchor.is_dir():
        raise MidSurfError(f"{given}: cannot create folder {parent}: {anchor} is not a folder")
    if not os.access(anchor, os.W_OK | os.X_OK):
        if anchor == parent:
            raise MidSurfError(f"{given}: folder {parent} is not writable")
        raise MidSurfError(f"{given}: cannot create folder {parent}: {anchor} is not writable")
    return target


def check_output_dir(path: str | os.PathLike) -> Path:
    """Check that ``path`` is a writable folder or can be created as one.

    Raises
    ------
    MidSurfError
        ``PATH: is a file, expected a folder``, ``PATH: ... is not writable``, ...
    """
    given = Path(path)
    if str(path) == "":
        raise MidSurfError("empty output folder")
    anchor = _nearest_existing(given)
    if anchor == given and given.exists():
        if not given.is_dir():
            what = special_kind(os.stat(given).st_mode) or "a file"
            raise MidSurfError(f"{given}: is {what}, expected a folder")
        if not os.access(given, os.W_OK | os.X_OK):
            raise MidSurfError(f"{given}: folder is not writable")
        return given
    if not anchor.is_dir():
        raise MidSurfError(f"{given}: cannot create folder: {anchor} is not a folder")
    if not os.access(anchor, os.W_OK | os.X_OK):
        raise MidSurfError(f"{given}: cannot create folder: {anchor} is not writable")
    return given


def write_with(path: str | os.PathLike, writer: Callable[[Path], Any], suffix: str = ".tmp") -> Path:
    """Safe-write ``path`` by calling ``writer(tmp_path)``, then renaming ``tmp_path``.

    ``writer`` writes the complete file at the temporary path it gets (a library that
    wants a file name: PIL, pyvista, matplotlib). ``suffix`` ends the temporary name (some
    writers choose the format from it). On any failure the temporary file is removed and
    the destination is left as it was. Returns the path written (a symlink's target).
    """
    with StagedFiles() as staged:
        target = staged.write_with(path, writer, suffix=suffix)
    return target


class StagedFiles:
    """The output files of one run, committed together.

    Each ``write_*`` call checks its destination (:func:`check_output_file`) and writes
    a temporary file beside it (``.NAME.PID.XXXXXXXX.SUFFIX``, which
    :func:`remove_stale_temporaries` recognises); :meth:`commit` checks every
    destination again and renames all temporaries over their destinations, and
    deletes the files given to :meth:`remove_at_commit` (stale files of the same set).
    :meth:`discard` (or leaving the ``with`` block by an exception) deletes the
    temporaries, so the destinations keep their old content.

    Examples
    --------
    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp())
    >>> with StagedFiles() as out:
    ...     _ = out.write_text(d / "a.md", "new")
    ...     (d / "a.md").exists()
    False
    >>> (d / "a.md").read_text()
    'new'
    """

    def __init__(self) -> None:
        self._staged: list[tuple[Path, Path, str]] = []  # (temporary, target, path as given)
        self._removals: list[Path] = []

    def __enter__(self) -> "StagedFiles":
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is None:
            self.commit()
        else:
            self.discard()
        return False

    @property
    def targets(self) -> list[Path]:
        """Destinations staged so far, in order."""
        return [t for _, t, _ in self._staged]

    def write_with(self, path: str | os.PathLike, writer: Callable[[Path], Any], suffix: str | None = None) -> Path:
        """Stage ``path``: ``writer(tmp_path)`` writes the whole file at a temporary path.

        ``suffix`` ends the temporary name (default: the destination's suffix, so a
        writer that picks the format from the name picks the right one). Returns the
        destination (a symlink's target); the file appears there at :meth:`commit`.
        """
        target = check_output_file(path)
        if target in self.targets:
            raise MidSurfError(f"{path}: written twice in one run")
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.{os.getpid()}.", dir=target.parent,
                                       suffix=suffix if suffix is not None else (target.suffix or ".tmp"))  # fmt: skip
        except OSError as exc:
            raise MidSurfError(f"{path}: cannot be written ({_reason(exc)})") from None
        os.close(fd)
        try:
            writer(Path(tmp))
        except OSError as exc:
            _unlink(tmp)
            raise MidSurfError(f"{path}: cannot be written ({_reason(exc)})") from None
        except BaseException:
            _unlink(tmp)
            raise
        self._staged.append((Path(tmp), target, str(path)))
        return target

    def write_bytes(self, path: str | os.PathLike, data: bytes) -> Path:
        """Stage ``data`` for ``path``."""

        def put(tmp: Path) -> None:
            with open(tmp, "wb") as fh:
                fh.write(data)

        return self.write_with(path, put)

    def write_text(self, path: str | os.PathLike, text: str) -> Path:
        """Stage UTF-8 ``text`` for ``path``."""
        return self.write_bytes(path, text.encode("utf-8"))

    def write_json(self, path: str | os.PathLike, obj: Any, indent: int | None = 1, **kw) -> Path:
        """Stage strict JSON (:func:`dumps_json`) plus a final newline for ``path``."""
        return self.write_text(path, dumps_json(obj, indent=indent, **kw) + "\n")

    def remove_at_commit(self, path: str | os.PathLike) -> None:
        """Delete the regular file ``path`` (if any) when the staged files are committed:
        a file of the same set that this run does not write again."""
        self._removals.append(Path(path))

    def commit(self) -> list[Path]:
        """Rename every staged file over its destination; returns the destinations.

        Every destination is checked once more first (still a regular file or absent),
        so a destination replaced by a folder meanwhile fails the whole commit, not
        half of it. Each new file gets the mode of the file it replaces, or
        :func:`default_file_mode`.
        """
        done = self.targets
        try:
            for tmp, target, given in self._staged:
                check_output_file(target)
                try:
                    mode = stat.S_IMODE(os.stat(target).st_mode)
                except OSError:
                    mode = default_file_mode()
                os.chmod(tmp, mode)
            for tmp, target, given in self._staged:
                try:
                    os.replace(tmp, target)
                except OSError as exc:
                    raise MidSurfError(f"{given}: cannot be written ({_reason(exc)})") from None
            for p in self._removals:
                if p not in self.targets and os.path.isfile(p) and not os.path.islink(p):
                    os.unlink(p)
        except OSError as exc:
            raise MidSurfError(f"{exc.filename or 'output'}: cannot be written ({_reason(exc)})") from None
        finally:
            self.discard()
        return done

    def discard(self) -> None:
        """Delete the temporaries not yet committed (destinations stay as they were)."""
        for tmp, _, _ in self._staged:
            _unlink(tmp)
        self._staged.clear()
        self._removals.clear()


def _unlink(path) -> None:
    try:
        if os.path.lexists(path):
            os.unlink(path)
    except OSError:
        pass


_TMP = re.compile(r"^\.(?P<name>.+)\.(?P<pid>\d+)\.[A-Za-z0-9_]{8}(?P<suffix>.*)$")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # someone else's live process
    return True


def remove_stale_temporaries(folder: str | os.PathLike) -> list[Path]:
    """Delete temporary files of :func:`write_with` in ``folder`` whose writer is dead.

    A process killed between creating its temporary file and the rename leaves
    ``.NAME.PID.XXXXXXXX.tmp`` behind; files of live processes are kept. Returns the
    files removed.
    """
    removed = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for e in entries:
        m = _TMP.match(e.name)
        if m and e.is_file(follow_symlinks=False) and not _alive(int(m.group("pid"))):
            try:
                os.unlink(e.path)
                removed.append(Path(e.path))
            except OSError:
                pass
    return removed


def write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Safe-write ``data`` to ``path`` (see the module docstring)."""

    def put(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            fh.write(data)

    return write_with(path, put)


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Safe-write UTF-8 ``text`` to ``path``."""
    return write_bytes(path, text.encode("utf-8"))


def jsonable(x: Any) -> Any:
    """``x`` with non-finite floats as ``None`` and numpy values as plain Python ones."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, (str, int, bool)) or x is None:
        return x
    if hasattr(x, "tolist") and callable(x.tolist):  # numpy arrays and scalars, torch tensors
        return jsonable(x.tolist())
    if hasattr(x, "item") and callable(x.item):
        return jsonable(x.item())
    if isinstance(x, os.PathLike):
        return os.fspath(x)
    return x


def dumps_json(obj: Any, **kw) -> str:
    """Strict JSON text of ``obj`` (NaN/inf as ``null``; ``allow_nan=False`` enforced)."""
    kw.setdefault("default", str)
    return json.dumps(jsonable(obj), allow_nan=False, **kw)


def write_json(path: str | os.PathLike, obj: Any, indent: int | None = 1, **kw) -> Path:
    """Safe-write strict JSON (:func:`dumps_json`) plus a final newline."""
    return write_text(path, dumps_json(obj, indent=indent, **kw) + "\n")
