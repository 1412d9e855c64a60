"""STEP in and out: read a file into an OCP shape, pick its solid, write a shape, hash a file.

Reading reports every problem of the file as a one-line :class:`~midsurf_lib.errors.MidSurfError`
(missing, empty, not STEP, corrupt, no solid, several solids); writing is atomic and, by
default, deterministic (no time stamp, product names after the file). :func:`face_map`
is the canonical face order (see :mod:`midsurf_lib.brep`).

A file without a solid whose shells are all closed (a ``SHELL_BASED_SURFACE_MODEL``
holding a ``CLOSED_SHELL``, as several CAD exporters write solids, cadquery's
``cq.exporters.export`` among them) gives the solids those shells bound, with a
:class:`~midsurf_lib.errors.MidSurfWarning` that says so; open shells and loose faces
are refused.
"""

from __future__ import annotations

import hashlib
import os
import re
import tempfile
import warnings
from pathlib import Path
from typing import Any

from OCP.IFSelect import IFSelect_RetDone
from OCP.Interface import Interface_Static
from OCP.STEPControl import STEPControl_AsIs, STEPControl_Reader, STEPControl_Writer
from OCP.TopAbs import TopAbs_FACE, TopAbs_SHELL, TopAbs_SOLID
from OCP.TopExp import TopExp
from OCP.TopoDS import TopoDS, TopoDS_Shape
from OCP.TopTools import TopTools_IndexedMapOfShape

from midsurf_lib.errors import MidSurfError, MidSurfWarning
from midsurf_lib.io import special_kind, write_bytes

__all__ = ["face_map", "file_hash", "read_step_shape", "save_step", "select_solid"]


def file_hash(path: str | os.PathLike) -> str:
    """SHA-256 hex digest of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _check_step_file(path: Path) -> None:
    if not path.exists():
        raise MidSurfError(f"{path}: file not found")
    if path.is_dir():
        raise MidSurfError(f"{path}: is a directory, expected a STEP file")
    kind = special_kind(path.stat().st_mode)
    if kind:  # reading a FIFO would wait for a writer; a device is no STEP file
        raise MidSurfError(f"{path}: is {kind}, expected a STEP file")
    if path.stat().st_size == 0:
        raise MidSurfError(f"{path}: file is empty")
    with open(path, "rb") as fh:
        head = fh.read(4096)
    if b"ISO-10303-21" not in head:
        raise MidSurfError(f"{path}: not a STEP file (no ISO-10303-21 header)")


def read_step_shape(path: str | os.PathLike) -> TopoDS_Shape:
    """Read a STEP file into one OCP shape (a compound when the file holds several roots).

    Raises
    ------
    MidSurfError
        Missing, empty, non-STEP or corrupt file, or a file that transfers no shape.
    """
    path = Path(path)
    _check_step_file(path)
    reader = STEPControl_Reader()
    try:
        with _occt_stdout() as said:  # OCCT prints parse errors (ANSI-coloured) to stdout
            status = reader.ReadFile(str(path))
    except Exception as exc:  # OCP raises Standard_Failure subclasses on broken files
        raise MidSurfError(f"{path}: corrupt STEP file ({exc})") from None
    if status != IFSelect_RetDone:
        why = said.first_error() or f"reader status {int(status)}"
        raise MidSurfError(f"{path}: corrupt STEP file ({why})")
    try:
        n_roots = reader.TransferRoots()
        shape = reader.OneShape()
    except Exception as exc:
        raise MidSurfError(f"{path}: STEP entities could not be transferred ({exc})") from None
    if n_roots == 0 or shape is None or shape.IsNull():
        raise MidSurfError(f"{path}: the STEP file contains no shape (empty model)")
    return shape


def _solids(shape: TopoDS_Shape, where: str | None = None) -> list[TopoDS_Shape]:
    """The solids of ``shape``; without any, the solids its shells bound when every shell
    is closed (with a :class:`MidSurfWarning` naming ``where``)."""
    m = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_SOLID, m)
    solids = [TopoDS.Solid_s(m.FindKey(i)) for i in range(1, m.Extent() + 1)]
    if solids:
        return solids
    m = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_SHELL, m)
    shells = [TopoDS.Shell_s(m.FindKey(i)) for i in range(1, m.Extent() + 1)]
    if not shells or any(_n_free_edges(sh) for sh in shells):
        return []
    solids = [_solid_of(sh, where or "the shape") for sh in shells]
    warnings.warn(f"{where or 'the shape'}: no solid in the file, only {len(shells)} closed shell(s) (a surface model); "
                  "using the solid each one bounds", MidSurfWarning, stacklevel=3)  # fmt: skip
    return solids


def _n_free_edges(shape: TopoDS_Shape) -> int:
    """Edges of ``shape`` used by one face only (0: the faces close up)."""
    from OCP.ShapeAnalysis import ShapeAnalysis_FreeBounds
    from OCP.TopAbs import TopAbs_EDGE

    fb = ShapeAnalysis_FreeBounds(shape, 1e-6, False, False)
    return _count(fb.GetClosedWires(), TopAbs_EDGE) + _count(fb.GetOpenWires(), TopAbs_EDGE)


def _solid_of(shell: TopoDS_Shape, where: str) -> TopoDS_Shape:
    """The solid a closed shell bounds, oriented outward (its faces keep their order)."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeSolid
    from OCP.BRepCheck import BRepCheck_Analyzer
    from OCP.BRepLib import BRepLib

    try:
        solid = BRepBuilderAPI_MakeSolid(shell).Solid()
        oriented = BRepLib.OrientClosedSolid_s(solid)
    except Exception as exc:  # noqa: BLE001 - OCCT's Standard_Failure on a shell it cannot close
        raise MidSurfError(f"{where}: a closed shell that bounds no solid ({type(exc).__name__})") from None
    if not oriented or not BRepCheck_Analyzer(solid).IsValid():
        raise MidSurfError(f"{where}: a closed shell that bounds no valid solid (a surface model, not a thin-walled solid)")
    return solid


def _count(shape: TopoDS_Shape, kind) -> int:
    m = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, kind, m)
    return m.Extent()


def select_solid(shape: TopoDS_Shape, where: str, solid_index: int | None = None) -> TopoDS_Shape:
    """The one solid of ``shape`` to work on, or a :class:`MidSurfError` that says why there is none.

    Parameters
    ----------
    shape : TopoDS_Shape
        A shape read from a STEP file (:func:`read_step_shape`).
    where : str
        What to name in the error message (usually the file path).
    solid_index : int, optional
        Which solid of a multi-body file; required when there are several.

    A shape without solids whose shells are all closed gives the solids they bound
    (with a :class:`MidSurfWarning`); see the module docstring.
    """
    solids = _solids(shape, where)
    if not solids:
        n_faces = _count(shape, TopAbs_FACE)
        n_shells = _count(shape, TopAbs_SHELL)
        if n_faces == 0:
            raise MidSurfError(f"{where}: empty model (no solid and no faces)")
        what = f"{n_shells} shell(s), not all closed" if n_shells else f"{n_faces} loose face(s)"
        raise MidSurfError(
            f"{where}: no solid in the model, only {what} (a surface model, not a thin-walled solid)"
        )
    if solid_index is None:
        if len(solids) > 1:
            raise MidSurfError(
                f"{where}: {len(solids)} solids found (an assembly or multi-body part); "
                f"pick one with --solid K, K in 0..{len(solids) - 1} (solid_index=K in Python)"
            )
        return solids[0]
    if not (0 <= solid_index < len(solids)):
        raise MidSurfError(f"{where}: solid {solid_index} out of range ({len(solids)} solids: 0..{len(solids) - 1})")
    return solids[solid_index]


def save_step(shape: Any, path: str | os.PathLike, deterministic: bool = True) -> Path:
    """Write a shape (OCP shape or cadquery object) to a STEP file, atomically.

    Parameters
    ----------
    shape
        A ``TopoDS_Shape``, a cadquery ``Shape`` (``.wrapped``) or ``Workplane``
        (its first solid is taken: exporting a Workplane can produce a surface model).
    path
        Destination; written to a temporary file in the same folder, then renamed.
    deterministic
        Replace the time stamp in the STEP header by a fixed one, so the same shape
        gives byte-identical files.
    """
    shape = _as_topods(shape)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with _quiet_occt():
        return _save_step(shape, path, deterministic)


class _occt_stdout:
    """Capture what OCCT writes to file descriptor 1 inside a block (C++ ``std::cout``).

    The STEP parser reports syntax errors there, ANSI-coloured, which would mix with the
    command's own output; the text is kept so the error message can quote it
    (:meth:`first_error`).
    """

    def __enter__(self):
        import sys

        self.text = ""
        self._saved = None
        try:
            sys.stdout.flush()
            self._tmp = tempfile.TemporaryFile()
            self._saved = os.dup(1)
            os.dup2(self._tmp.fileno(), 1)
        except (OSError, ValueError, AttributeError):  # no real fd 1 (some notebook front ends)
            self._saved = None
        return self

    def __exit__(self, *exc):
        if self._saved is not None:
            os.dup2(self._saved, 1)
            os.close(self._saved)
            self._tmp.seek(0)
            self.text = self._tmp.read().decode("utf-8", "replace")
            self._tmp.close()
        return False

    def first_error(self) -> str:
        """The first ``ERR`` line OCCT printed, without colour codes and asterisks."""
        for line in re.sub(r"\x1b\[[0-9;]*m", "", self.text).splitlines():
            if "ERR" in line or "Fail" in line:
                return " ".join(line.replace("*", " ").split())
        return ""


class _quiet_occt:
    """Silence OCCT's message printers (the STEP writer's statistics) inside a block."""

    def __enter__(self):
        from OCP.Message import Message, Message_Gravity

        self._printers = [(p, p.GetTraceLevel()) for p in Message.DefaultMessenger_s().Printers()]
        for p, _ in self._printers:
            p.SetTraceLevel(Message_Gravity.Message_Fail)
        return self

    def __exit__(self, *exc):
        for p, level in self._printers:
            p.SetTraceLevel(level)
        return False


def _save_step(shape, path: Path, deterministic: bool) -> Path:
    writer = STEPControl_Writer()
    Interface_Static.SetCVal_s("write.step.unit", "MM")
    Interface_Static.SetCVal_s("write.step.schema", "AP214IS")
    # OCCT numbers products per process ("... translator 7.9 N"): name it after the file.
    Interface_Static.SetCVal_s("write.step.product.name", path.stem)
    writer.Transfer(shape, STEPControl_AsIs)
    with tempfile.TemporaryDirectory() as tmp:
        raw = Path(tmp) / "out.step"
        if writer.Write(str(raw)) != IFSelect_RetDone:
            raise MidSurfError(f"{path}: STEP writer failed")
        text = raw.read_text(encoding="latin-1")
    if deterministic:
        text = re.sub(r"(FILE_NAME\('[^']*',')[^']*(')", r"\g<1>1970-01-01T00:00:00\g<2>", text, count=1)
        # OCCT appends a per-process counter to product names ("part 1", "part 2").
        stem = re.sub(r"[^A-Za-z0-9_.-]", "_", path.stem)
        text = re.sub(
            r"(= PRODUCT\(')[^']*(',\s*')[^']*(')", lambda m: f"{m.group(1)}{stem}{m.group(2)}{stem}{m.group(3)}", text
        )
    return write_bytes(path, text.encode("latin-1"))


def _as_topods(shape: Any) -> TopoDS_Shape:
    if isinstance(shape, TopoDS_Shape):
        return shape
    if hasattr(shape, "solids") and hasattr(shape, "vals"):  # cadquery Workplane
        solids = shape.solids().vals()
        if not solids:
            raise MidSurfError("cadquery Workplane holds no solid")
        shape = solids[0] if len(solids) == 1 else shape.val()
    if hasattr(shape, "wrapped"):
        return shape.wrapped
    raise MidSurfError(f"cannot convert {type(shape).__name__} to an OCP shape")


def face_map(shape: TopoDS_Shape) -> TopTools_IndexedMapOfShape:
    """The canonical face map: ``FindKey(i + 1)`` is face ``i`` (see the module docstring)."""
    m = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_FACE, m)
    return m
