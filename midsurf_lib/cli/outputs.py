"""The output plan of one command: every file it reads and writes, checked before any work.

A command first names its inputs (:meth:`OutputPlan.read`: the STEP files, groups
files, the checkpoint) and then every destination (:meth:`OutputPlan.file`,
:meth:`OutputPlan.folder`), derived ones included (``NAME.json`` beside a mesh, the
files of ``modal --out DIR``, each batch part's files). Each destination is checked
(:func:`midsurf_lib.io.check_output_file`: no folder or special file where a file
goes, a writable parent) and compared with everything named before it, so no output
replaces an input of the run or another output of the run. Two parts of a batch with
one name (``in/a.step`` and ``dup/a.step``) would write one set of files: that is
refused too, naming both parts.

Paths are compared by their resolved form (symbolic links followed) and, for files
that exist, by device and inode (hard links).

>>> import os, tempfile
>>> d = tempfile.mkdtemp()
>>> step = os.path.join(d, "part.step"); _ = open(step, "w").write("x")
>>> plan = OutputPlan()
>>> plan.read(step, "the input STEP file")
>>> plan.file(step, "--json")  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
midsurf_lib.errors.MidSurfError: .../part.step: --json would overwrite the input STEP file
"""

from __future__ import annotations

import os
from pathlib import Path

from midsurf_lib.errors import MidSurfError

__all__ = ["OutputPlan"]

#: Added to the message when two parts of one batch would write the same file.
SAME_NAME_HINT = "parts of one batch need distinct file names: rename one, or run them separately"


def _keys(path) -> list[tuple]:
    """What identifies ``path``: its resolved form and, when it exists, its device and inode."""
    keys: list[tuple] = [("path", os.path.realpath(path))]
    try:
        st = os.stat(path)
        keys.append(("inode", st.st_dev, st.st_ino))
    except OSError:
        pass
    return keys


class OutputPlan:
    """The inputs and outputs of one run; see the module docstring."""

    def __init__(self) -> None:
        self._seen: dict[tuple, tuple[str, object]] = {}  # key -> (description, part or None)

    def _claim(self, path, what: str, part=None, output: bool = True) -> None:
        keys = _keys(path)
        for k in keys:
            if k in self._seen:
                other, other_part = self._seen[k]
                if not output:
                    return  # the same input named twice (one groups file for two parts): fine
                hint = f" ({SAME_NAME_HINT})" if part is not None and other_part is not None else ""
                raise MidSurfError(f"{path}: {what} would overwrite {other}{hint}")
        for k in keys:
            self._seen[k] = (what, part)

    def read(self, path, what: str) -> None:
        """Name an input of the run (it must never be written)."""
        self._claim(path, what, output=False)

    def file(self, path, what: str, part=None) -> Path:
        """Check and claim an output file; returns it as a :class:`~pathlib.Path`.

        Parameters
        ----------
        path : path-like
        what : str
            How the messages name it (``"--json"``, ``"the mesh of in/a.step"``).
        part : optional
            The batch part it belongs to (two parts claiming one file: the message
            says to rename one).

        Raises
        ------
        MidSurfError
            A folder, special file or unwritable parent at ``path``
            (:func:`~midsurf_lib.io.check_output_file`), or a path that an input or an
            earlier output of the run already names.
        """
        from midsurf_lib.io import check_output_file

        check_output_file(path)
        self._claim(path, what, part)
        return Path(path)

    def folder(self, path, what: str) -> Path:
        """Check an output folder (:func:`~midsurf_lib.io.check_output_dir`); not an input file."""
        from midsurf_lib.io import check_output_dir

        check_output_dir(path)
        for k in _keys(path):
            if k in self._seen:
                raise MidSurfError(f"{path}: {what} names {self._seen[k][0]}, expected a folder")
        return Path(path)
