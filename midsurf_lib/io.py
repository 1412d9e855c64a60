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
        for test, what in _KINDS:
            if test(st.st_mode):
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
            raise MidSurfError(f"{given}: is a file, expected a folder")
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
    target = check_output_file(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.{os.getpid()}.", suffix=suffix, dir=target.parent)
    except OSError as exc:
        raise MidSurfError(f"{path}: cannot be written ({_reason(exc)})") from None
    os.close(fd)
    try:
        writer(Path(tmp))
        try:
            mode = stat.S_IMODE(os.stat(target).st_mode)
        except OSError:
            mode = default_file_mode()
        os.chmod(tmp, mode)
        check_output_file(target)  # still a regular file (or absent) right before the rename
        os.replace(tmp, target)
    except OSError as exc:
        raise MidSurfError(f"{path}: cannot be written ({_reason(exc)})") from None
    finally:
        if os.path.lexists(tmp):
            os.unlink(tmp)
    return target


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
