"""B-Rep layer: STEP in/out, canonical face ids, per-face samples, face adjacency.

This is the only module of the kit (with ``synth/`` and the Woo-style baseline, which
build or split solids) that touches Open CASCADE objects. Everything downstream receives
a :class:`Model`: a frozen bundle of NumPy arrays indexed by canonical face id.

Canonical face ids
------------------
Face ``i`` is the ``i``-th face met by ``TopExp_Explorer(shape, TopAbs_FACE)``, keeping
the first occurrence and dropping later faces that are ``IsSame`` as an earlier one.
This is the order of ``TopTools_IndexedMapOfShape`` filled by ``TopExp.MapShapes_s``
and of occwl's ``EntityMapper``, which the MidSurf annotation tool and data loader use.
Writing a shape to STEP and reading it back preserves the order (tested).

Orientation
-----------
Normals are *outward*: the surface normal is flipped when the face is ``REVERSED`` in
the solid. Triangles of the tessellation are wound counter-clockwise seen from outside.

Convexity of an edge shared by faces ``f1`` and ``f2`` (see :func:`edge_convexity`):
with ``t`` the edge tangent oriented as the edge is used in ``f1`` (material on the
left of the boundary when looking along the outward normal), ``s = (n1 x n2) . t``;
the edge is *smooth* when the angle between the two outward normals is below
``AdjacencyConfig.smooth_angle_deg`` (default 1 degree), else *convex* when ``s > 0``
and *concave* otherwise. The dihedral angle stored is the angle between the outward
normals (0 for smooth, pi/2 for a box edge).
"""

from __future__ import annotations

import hashlib
import math
import os
import re
import tempfile
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from midsurf_lib.errors import MidSurfError, MidSurfWarning
from midsurf_lib.io import write_bytes

# OCP imports are grouped here so the rest of the module reads as plain Python.
from OCP.Bnd import Bnd_Box
from OCP.BRep import BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Curve, BRepAdaptor_Curve2d, BRepAdaptor_Surface
from OCP.BRepBndLib import BRepBndLib
from OCP.BRepGProp import BRepGProp
from OCP.BRepLProp import BRepLProp_SLProps
from OCP.BRepMesh import BRepMesh_IncrementalMesh
from OCP.BRepTools import BRepTools
from OCP.BRepTopAdaptor import BRepTopAdaptor_FClass2d
from OCP.GProp import GProp_GProps
from OCP.gp import gp_Pnt2d, gp_TrsfForm
from OCP.GeomAbs import GeomAbs_Plane
from OCP.IFSelect import IFSelect_RetDone
from OCP.Interface import Interface_Static
from OCP.ShapeAnalysis import ShapeAnalysis_FreeBounds
from OCP.STEPControl import STEPControl_AsIs, STEPControl_Reader, STEPControl_Writer
from OCP.TopAbs import (
    TopAbs_EDGE,
    TopAbs_FACE,
    TopAbs_IN,
    TopAbs_ON,
    TopAbs_REVERSED,
    TopAbs_SHELL,
    TopAbs_SOLID,
    TopAbs_WIRE,
)
from OCP.TopExp import TopExp, TopExp_Explorer
from OCP.TopLoc import TopLoc_Location
from OCP.TopoDS import TopoDS, TopoDS_Shape
from OCP.TopTools import TopTools_IndexedMapOfShape

_TRSF_IDENTITY, _TRSF_TRANSLATION = gp_TrsfForm.gp_Identity, gp_TrsfForm.gp_Translation

__all__ = [
    "SURFACE_TYPES",
    "CURVE_TYPES",
    "CONVEXITY",
    "SampleConfig",
    "Model",
    "load_step",
    "iter_step_solids",
    "model_from_shape",
    "save_step",
    "read_step_shape",
    "face_map",
    "select_solid",
    "file_hash",
    "occt_baseline_seconds",
]

#: Surface-type names, indexed by ``Model.surface_type`` (GeomAbs_SurfaceType order).
SURFACE_TYPES = (
    "plane",
    "cylinder",
    "cone",
    "sphere",
    "torus",
    "bezier",
    "bspline",
    "revolution",
    "extrusion",
    "offset",
    "other",
)
#: Curve-type names, indexed by ``Model.outer_edge_types`` columns (GeomAbs_CurveType order).
CURVE_TYPES = (
    "line",
    "circle",
    "ellipse",
    "hyperbola",
    "parabola",
    "bezier",
    "bspline",
    "offset",
    "other",
)
#: Edge convexity codes used in ``Model.adj_convexity``.
CONVEXITY = {"concave": -1, "smooth": 0, "convex": 1}


@dataclass(frozen=True)
class SampleConfig:
    """How a model is sampled and tessellated.

    Attributes
    ----------
    uv_grid : int
        Points per parameter direction of the UV grid (UV-Net uses 10).
    n_surface_samples : int
        Area-weighted surface samples per face (drawn on the tessellation).
    linear_deflection : float
        Tessellation chordal tolerance as a fraction of the bounding-box diagonal ``L``.
    max_linear_deflection : float
        Absolute cap on the chordal tolerance, in model units (mm). Thin walls need the
        tessellation finer than their thickness for distances and rays to be meaningful.
    angular_deflection : float
        Tessellation angular tolerance in radians.
    smooth_angle_deg : float
        Edges whose outward normals differ by less than this are *smooth*.
    min_face_area : float
        Faces with area below ``min_face_area * L**2`` are degenerate (an error).
    seed : int
        Seed of the area-weighted sampler (results are deterministic).
    """

    uv_grid: int = 10
    n_surface_samples: int = 64
    linear_deflection: float = 1e-3
    max_linear_deflection: float = 0.05
    angular_deflection: float = 0.2
    smooth_angle_deg: float = 1.0
    min_face_area: float = 1e-12
    seed: int = 0


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Model:
    """An immutable thin-walled B-Rep model, as arrays indexed by canonical face id.

    Shapes use ``N`` faces, ``G`` UV-grid points per direction, ``S`` surface samples per
    face, ``V`` tessellation vertices, ``T`` triangles and ``E`` adjacency edges.

    Attributes
    ----------
    name, source : str
        Model name and the file it came from (``""`` for in-memory shapes).
    content_hash : str
        SHA-256 of the STEP file's bytes (or of the exported STEP for in-memory shapes).
    surface_type : int array [N]
        Index into :data:`SURFACE_TYPES`.
    area : float array [N]
    centroid : float array [N, 3]
    bbox : float array [N, 2, 3]
        Per-face axis-aligned box, ``[min, max]``.
    uv_points, uv_normals : float arrays [N, G, G, 3]
        UV-grid sample over the face's parameter bounds; normals outward and unit.
    uv_mask : bool array [N, G, G]
        True where the grid point lies inside the trimmed face.
    uv_gauss, uv_mean : float arrays [N, G, G]
        Gaussian and mean curvature at the grid points (0 where undefined); the mean
        curvature sign follows the outward normal.
    sample_points, sample_normals : float arrays [N, S, 3]
        Area-weighted samples on the face's triangles with outward unit normals.
    tri_vertices : float array [V, 3]
    tri_faces : int array [T, 3]
        Outward-wound triangles.
    tri_face_id : int array [T]
        Face id of each triangle.
    outer_edge_types : int array [N, len(CURVE_TYPES)]
        Counts of edge curve types on the outer wire.
    n_outer_edges, n_inner_loops, n_inner_edges : int arrays [N]
    outer_length, inner_length : float arrays [N]
        Total edge length of the outer wire and of all inner wires.
    adj_edges : int array [E, 2]
        Face-adjacency graph: one row ``(i, j)``, ``i < j``, per pair of distinct faces
        sharing at least one B-Rep edge.
    adj_convexity : int array [E]
        :data:`CONVEXITY` code of the pair (majority over the shared edges, by length).
    adj_dihedral : float array [E]
        Angle between outward normals at the shared edges, radians (length-weighted mean).
    adj_length : float array [E]
        Total length of the shared edges.
    self_adjacent : bool array [N]
        Faces that share an edge with themselves (seam edges of closed surfaces).
    diag : float
        Bounding-box diagonal ``L`` of the solid.
    volume, total_area : float
    bounds : float array [2, 3]
    config : SampleConfig
    shape : TopoDS_Shape
    unmeshed_faces : tuple of int
        Faces that no deflection could tessellate (see :func:`_remesh_face`): their
        triangles are a placeholder grid over the face's UV samples, and the pairing
        pipeline keeps them lateral (never paired).
        The solid itself, for B-Rep-level code only (builders, splitters). Everything
        past the B-Rep layer uses the arrays.
    """

    name: str
    source: str
    content_hash: str
    surface_type: np.ndarray
    area: np.ndarray
    centroid: np.ndarray
    bbox: np.ndarray
    uv_points: np.ndarray
    uv_normals: np.ndarray
    uv_mask: np.ndarray
    uv_gauss: np.ndarray
    uv_mean: np.ndarray
    sample_points: np.ndarray
    sample_normals: np.ndarray
    tri_vertices: np.ndarray
    tri_faces: np.ndarray
    tri_face_id: np.ndarray
    outer_edge_types: np.ndarray
    n_outer_edges: np.ndarray
    n_inner_loops: np.ndarray
    n_inner_edges: np.ndarray
    outer_length: np.ndarray
    inner_length: np.ndarray
    adj_edges: np.ndarray
    adj_convexity: np.ndarray
    adj_dihedral: np.ndarray
    adj_length: np.ndarray
    self_adjacent: np.ndarray
    diag: float
    volume: float
    total_area: float
    bounds: np.ndarray
    config: SampleConfig
    shape: Any = field(repr=False, compare=False)
    unmeshed_faces: tuple = field(default=(), compare=False)

    @property
    def n_faces(self) -> int:
        """Number of faces ``N``."""
        return int(self.area.shape[0])

    @property
    def n_pairs(self) -> int:
        """Number of unordered face pairs ``N (N - 1) / 2``."""
        n = self.n_faces
        return n * (n - 1) // 2

    def face_mesh(self, face_id: int) -> tuple[np.ndarray, np.ndarray]:
        """Vertices and triangles of one face (triangles index the returned vertices)."""
        self.check_face_id(face_id)
        tris = self.tri_faces[self.tri_face_id == face_id]
        used, inverse = np.unique(tris, return_inverse=True)
        return self.tri_vertices[used], inverse.reshape(-1, 3)

    def check_face_id(self, face_id: int) -> None:
        """Raise :class:`MidSurfError` when ``face_id`` is not a face of this model."""
        if not (0 <= int(face_id) < self.n_faces):
            raise MidSurfError(
                f"{self.name}: face id {face_id} out of range (model has {self.n_faces} faces, ids 0..{self.n_faces - 1})"
            )

    def describe(self) -> str:
        """A few lines summarising the model (used by ``midsurf info`` and the demo)."""
        types = np.bincount(self.surface_type, minlength=len(SURFACE_TYPES))
        type_txt = ", ".join(f"{SURFACE_TYPES[k]} {c}" for k, c in enumerate(types) if c)
        conv = {v: k for k, v in CONVEXITY.items()}
        cc = np.bincount(self.adj_convexity + 1, minlength=3)
        conv_txt = ", ".join(f"{conv[k - 1]} {c}" for k, c in enumerate(cc))
        lo, hi = self.bounds
        return "\n".join(
            [
                f"model {self.name}: {self.n_faces} faces, {self.n_pairs} unordered pairs",
                f"  size {hi[0] - lo[0]:.2f} x {hi[1] - lo[1]:.2f} x {hi[2] - lo[2]:.2f}, diagonal L = {self.diag:.2f}",
                f"  volume {self.volume:.2f}, area {self.total_area:.2f}",
                f"  surfaces: {type_txt}",
                f"  adjacency: {len(self.adj_edges)} face pairs ({conv_txt})",
                f"  tessellation: {len(self.tri_vertices)} vertices, {len(self.tri_faces)} triangles"
                + (f" (faces {list(self.unmeshed_faces)} not tessellated: kept lateral)" if self.unmeshed_faces else ""),
            ]
        )


# --------------------------------------------------------------------------- STEP I/O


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


def _solids(shape: TopoDS_Shape) -> list[TopoDS_Shape]:
    m = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_SOLID, m)
    return [TopoDS.Solid_s(m.FindKey(i)) for i in range(1, m.Extent() + 1)]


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
    """
    solids = _solids(shape)
    if not solids:
        n_faces = _count(shape, TopAbs_FACE)
        n_shells = _count(shape, TopAbs_SHELL)
        if n_faces == 0:
            raise MidSurfError(f"{where}: empty model (no solid and no faces)")
        what = f"{n_shells} shell(s)" if n_shells else f"{n_faces} loose face(s)"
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


def load_step(
    path: str | os.PathLike,
    solid_index: int | None = None,
    config: SampleConfig = SampleConfig(),
    name: str | None = None,
) -> Model:
    """Load one solid of a STEP file as a :class:`Model`.

    Parameters
    ----------
    path
        STEP file (``.step``/``.stp``), in millimetres.
    solid_index
        Which solid to take when the file holds several; ``None`` requires exactly one.
    config
        Sampling and tessellation settings.
    name
        Model name; the file stem by default.

    Raises
    ------
    MidSurfError
        For a missing, empty, non-STEP or corrupt file, a file with no solid (surface
        model), several solids without ``solid_index``, an open (non-closed) solid,
        an empty model or degenerate faces. The message names the file and the problem.
    """
    path = Path(path)
    shape = read_step_shape(path)
    solid = select_solid(shape, str(path), solid_index)
    return model_from_shape(
        solid, name=name or path.stem, source=str(path), content_hash=file_hash(path), config=config
    )


def iter_step_solids(path: str | os.PathLike, config: SampleConfig = SampleConfig()) -> Iterator[Model]:
    """Yield one :class:`Model` per solid of a multi-body STEP file (``NAME#k``)."""
    path = Path(path)
    shape = read_step_shape(path)
    solids = _solids(shape)
    if not solids:
        select_solid(shape, str(path), None)  # raises the right message
    digest = file_hash(path)
    for k, solid in enumerate(solids):
        yield model_from_shape(
            solid, name=f"{path.stem}#{k}", source=str(path), content_hash=f"{digest}#{k}", config=config
        )


def face_map(shape: TopoDS_Shape) -> TopTools_IndexedMapOfShape:
    """The canonical face map: ``FindKey(i + 1)`` is face ``i`` (see the module docstring)."""
    m = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_FACE, m)
    return m


# ----------------------------------------------------------------------- per-face data


def _face_normal_props(props: BRepLProp_SLProps, reversed_: bool):
    if not props.IsNormalDefined():
        return None
    n = props.Normal()
    v = np.array([n.X(), n.Y(), n.Z()])
    return -v if reversed_ else v


@dataclass(frozen=True)
class _FaceMesh:
    """One face's stored triangulation, read once: located nodes, UV nodes, triangles."""

    nodes: np.ndarray  # [V, 3], in the shape's frame (the face location applied)
    uv: np.ndarray | None  # [V, 2], or None without UV nodes
    triangles: np.ndarray  # [T, 3], 0-based, as stored (not re-wound)


def _read_triangulation(face) -> _FaceMesh | None:
    """The face's triangulation as arrays (``None`` when the face has none).

    Nodes are read with one ``Coord()`` call each; the location is applied in NumPy when
    it is the identity or a translation (the same IEEE operations as
    ``gp_Pnt.Transformed``: nothing, or one addition per coordinate) and through OCCT
    otherwise.
    """
    loc = TopLoc_Location()
    tri = BRep_Tool.Triangulation_s(face, loc)
    if tri is None:
        return None
    nn, nt = tri.NbNodes(), tri.NbTriangles()
    trsf = loc.Transformation()
    form = trsf.Form()
    node = tri.Node
    if form == _TRSF_IDENTITY or form == _TRSF_TRANSLATION:
        nodes = np.array([node(k).Coord() for k in range(1, nn + 1)], dtype=np.float64).reshape(-1, 3)
        if form == _TRSF_TRANSLATION:
            nodes = nodes + np.array(trsf.TranslationPart().Coord())
    else:
        nodes = np.array([node(k).Transformed(trsf).Coord() for k in range(1, nn + 1)], dtype=np.float64).reshape(-1, 3)
    uv = None
    if tri.HasUVNodes():
        uvnode = tri.UVNode
        uv = np.array([uvnode(k).Coord() for k in range(1, nn + 1)], dtype=np.float64).reshape(-1, 2)
    triangle = tri.Triangle
    tris = np.array([triangle(k).Get() for k in range(1, nt + 1)], dtype=np.int64).reshape(-1, 3) - 1
    return _FaceMesh(nodes, uv, tris)


def _uv_mask_from_triangulation(mesh: _FaceMesh | None, us, vs):
    """Trimming mask of a UV grid from the face triangulation's UV nodes (vectorised).

    A grid point is inside when it lies in some UV triangle (with a small tolerance), so
    the mask follows the tessellated trimming boundary. ``None`` when the triangulation
    carries no UV nodes. See :func:`_uv_masks_from_triangulations`, which this calls.
    """
    if mesh is None or mesh.uv is None:
        return None
    out = np.zeros((1, len(us), len(vs)), dtype=bool)
    _uv_masks_from_triangulations([(0, us, vs, mesh)], out)
    return out[0]


def _uv_masks_from_triangulations(items, out: np.ndarray) -> None:
    """:func:`_uv_mask_from_triangulation` of many faces in one vectorised pass.

    ``items`` are ``(face id, us, vs, mesh)`` with UV nodes; ``out[face id]`` (bool
    ``[G, G]``) is set. Only (grid point, triangle) combinations where the point lies in
    the triangle's UV box, widened far beyond what the tolerance and rounding can reach
    (see ``margin``), are tested; the test itself is the same arithmetic for every
    combination, so the mask equals the one of testing every grid point against every
    triangle.
    """
    if not items:
        return
    g = len(items[0][1])
    us_t = np.array([it[1] for it in items])  # [F, G]
    vs_t = np.array([it[2] for it in items])
    scale = np.array([max(us[-1] - us[0], vs[-1] - vs[0], 1e-300) for _, us, vs, _ in items])
    tol_f = 1e-9 * scale
    corners, owner = [], []
    for k, (_, _, _, mesh) in enumerate(items):
        corners.append(mesh.uv[mesh.triangles])  # [T, 3, 2]
        owner.append(np.full(len(mesh.triangles), k, dtype=np.int64))
    corners = np.concatenate(corners)
    owner = np.concatenate(owner)
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    v0, v1 = b - a, c - a
    den = v0[:, 0] * v1[:, 1] - v0[:, 1] * v1[:, 0]
    ok = np.abs(den) > 1e-300
    a, b, c, v0, v1, den, owner = a[ok], b[ok], c[ok], v0[ok], v1[ok], den[ok], owner[ok]
    tol = tol_f[owner]
    rel = tol / np.abs(den) ** 0.5
    # A point whose barycentric coordinates are all >= -r lies within 2 r w_u (2 r w_v)
    # of the triangle's box along u (v), w_u, w_v being the box's sides. The rounding
    # error of the computed coordinates is below 3 eps |d| |v1| / |den| <= 3 eps
    # sqrt(2) (e + w) w / |den| (e = the grid's diagonal, w = the larger side): below
    # 1e-4 except for needle triangles ((e + w) w > 1e11 |den|), which are tested
    # against the whole grid. The margin, (2 rel + 1e-2) w_u + tol, is far wider.
    lo = np.minimum(np.minimum(a, b), c)
    hi = np.maximum(np.maximum(a, b), c)
    side = hi - lo
    extent = np.hypot(us_t[:, -1] - us_t[:, 0], vs_t[:, -1] - vs_t[:, 0])[owner]
    # grid index ranges of the widened boxes (triangles are grouped by face)
    lo_m = lo - ((2.0 * rel + 1e-2)[:, None] * side + tol[:, None])
    hi_m = hi + ((2.0 * rel + 1e-2)[:, None] * side + tol[:, None])
    i0, i1, j0, j1 = (np.empty(len(owner), dtype=np.int64) for _ in range(4))
    bounds = np.searchsorted(owner, np.arange(len(items) + 1))
    for k in np.flatnonzero(np.diff(bounds)):
        sl = slice(bounds[k], bounds[k + 1])
        i0[sl] = np.searchsorted(us_t[k], lo_m[sl, 0], side="left")
        i1[sl] = np.searchsorted(us_t[k], hi_m[sl, 0], side="right")
        j0[sl] = np.searchsorted(vs_t[k], lo_m[sl, 1], side="left")
        j1[sl] = np.searchsorted(vs_t[k], hi_m[sl, 1], side="right")
    w = side.max(axis=1)
    needle = (extent + w) * w > 1e11 * np.abs(den)
    i0[needle], i1[needle], j0[needle], j1[needle] = 0, g, 0, g
    nb = np.maximum(j1 - j0, 0)
    cnt = np.maximum(i1 - i0, 0) * nb
    flat_out = np.zeros(len(items) * g * g, dtype=bool)
    if cnt.sum():
        r = np.repeat(np.arange(len(cnt)), cnt)
        off = np.arange(cnt.sum()) - (np.cumsum(cnt) - cnt)[r]
        qa = i0[r] + off // nb[r]
        qb = j0[r] + off % nb[r]
        f = owner[r]
        d0 = us_t[f, qa] - a[r, 0]
        d1 = vs_t[f, qb] - a[r, 1]
        l1 = (d0 * v1[r, 1] - d1 * v1[r, 0]) / den[r]
        l2 = (v0[r, 0] * d1 - v0[r, 1] * d0) / den[r]
        rr = rel[r]
        hit = (l1 >= -rr) & (l2 >= -rr) & (l1 + l2 <= 1 + rr)
        flat_out[(f[hit] * g + qa[hit]) * g + qb[hit]] = True
    masks = flat_out.reshape(len(items), g, g)
    for k, (i, _, _, _) in enumerate(items):
        out[i] = masks[k]


def _uv_params(face, g: int):
    """The UV grid of a face: ``g`` values over its parameter bounds in each direction."""
    umin, umax, vmin, vmax = BRepTools.UVBounds_s(face)
    return np.linspace(umin, umax, g), np.linspace(vmin, vmax, g)


def _uv_mask_classified(face, us, vs):
    """Trimming mask of a UV grid by OCCT's 2D classifier (faces without UV nodes)."""
    classifier = BRepTopAdaptor_FClass2d(face, 1e-7)
    mask = np.zeros((len(us), len(vs)), dtype=bool)
    for a, u in enumerate(us):
        for b, v in enumerate(vs):
            state = classifier.Perform(gp_Pnt2d(u, v))
            mask[a, b] = state == TopAbs_IN or state == TopAbs_ON
    return mask


def _uv_grid(face, surf: BRepAdaptor_Surface, g: int, reversed_: bool, mesh: _FaceMesh | None = None):
    us, vs = _uv_params(face, g)
    mask = _uv_mask_from_triangulation(mesh, us, vs)
    if mask is None:
        mask = _uv_mask_classified(face, us, vs)
    pts, nrm, gauss, mean = _uv_samples(surf, us, vs, reversed_)
    return pts, nrm, mask, gauss, mean


def _uv_samples(surf: BRepAdaptor_Surface, us, vs, reversed_: bool):
    """Points, outward normals, Gaussian and mean curvature on the UV grid ``us x vs``."""
    g = len(us)
    gauss = np.zeros((g, g))
    mean = np.zeros((g, g))
    if surf.GetType() == GeomAbs_Plane:
        ax = surf.Plane().Position()
        o, x, y = (np.array([d.X(), d.Y(), d.Z()]) for d in (ax.Location(), ax.XDirection(), ax.YDirection()))
        uu, vv = np.meshgrid(us, vs, indexing="ij")
        pts = o + uu[..., None] * x + vv[..., None] * y
        n = np.cross(x, y)
        n = -n if reversed_ else n
        return pts, np.broadcast_to(n, (g, g, 3)).copy(), gauss, mean
    # One BRepLProp_SLProps evaluation per grid point; the values are gathered in lists
    # and converted once (the per-point NumPy work used to cost more than OCCT's).
    props = BRepLProp_SLProps(surf, 2, 1e-9)
    set_params, value, normal_defined, normal = props.SetParameters, props.Value, props.IsNormalDefined, props.Normal
    curv_defined, gaussian, mean_curv = props.IsCurvatureDefined, props.GaussianCurvature, props.MeanCurvature
    sign = -1.0 if reversed_ else 1.0
    pts, nrm, kh = [], [], []
    zero3, zero2 = (0.0, 0.0, 0.0), (0.0, 0.0)
    for u in us:
        for v in vs:
            set_params(u, v)
            pts.append(value().Coord())
            if normal_defined():
                n = normal().Coord()
                nrm.append((-n[0], -n[1], -n[2]) if reversed_ else n)
            else:
                nrm.append(zero3)
            # OCCT's mean curvature is signed w.r.t. the surface normal; flip with it.
            kh.append((gaussian(), sign * mean_curv()) if curv_defined() else zero2)
    kh = np.array(kh, dtype=np.float64).reshape(g, g, 2)
    pts = np.array(pts, dtype=np.float64).reshape(g, g, 3)
    nrm = np.array(nrm, dtype=np.float64).reshape(g, g, 3)
    return pts, nrm, kh[..., 0].copy(), kh[..., 1].copy()


def _triangulate_face(mesh: _FaceMesh | None, reversed_: bool):
    if mesh is None:
        return None, None
    tris = mesh.triangles[:, [0, 2, 1]] if reversed_ else mesh.triangles.copy()
    return mesh.nodes, tris


def _wire_stats(face, emap=None, lengths: dict | None = None):
    outer = BRepTools.OuterWire_s(face)
    types = np.zeros(len(CURVE_TYPES), dtype=np.int64)
    n_outer = 0
    outer_len = 0.0
    n_inner_loops = 0
    n_inner_edges = 0
    inner_len = 0.0
    exp = TopExp_Explorer(face, TopAbs_WIRE)
    while exp.More():
        wire = TopoDS.Wire_s(exp.Current())
        is_outer = (not outer.IsNull()) and wire.IsSame(outer)
        if not is_outer:
            n_inner_loops += 1
        eexp = TopExp_Explorer(wire, TopAbs_EDGE)
        while eexp.More():
            edge = TopoDS.Edge_s(eexp.Current())
            eexp.Next()
            if BRep_Tool.Degenerated_s(edge):
                continue
            length = _edge_length(edge) if emap is None else _cached_edge_length(edge, emap, lengths)
            if is_outer:
                n_outer += 1
                outer_len += length
                ctype = int(BRepAdaptor_Curve(edge).GetType())
                types[min(ctype, len(CURVE_TYPES) - 1)] += 1
            else:
                n_inner_edges += 1
                inner_len += length
        exp.Next()
    return types, n_outer, outer_len, n_inner_loops, n_inner_edges, inner_len


def _edge_length(edge) -> float:
    props = GProp_GProps()
    BRepGProp.LinearProperties_s(edge, props)
    return float(props.Mass())


def _cached_edge_length(edge, emap, lengths: dict) -> float:
    """:func:`_edge_length`, computed once per edge of ``emap`` (the length does not
    depend on the orientation the edge is met with)."""
    k = emap.FindIndex(edge)
    length = lengths.get(k)
    if length is None:
        length = lengths[k] = _edge_length(edge)
    return length


def _area_samples_all(verts, tris, counts, n, rng):
    """:func:`_area_samples` of every face in turn, with the geometry vectorised over faces.

    ``verts``/``tris`` hold the triangles of all faces, face after face (``counts`` per
    face). The random draws are made face by face in the same order and the arithmetic is
    row-wise, so the samples are those of calling :func:`_area_samples` on each face.
    """
    a, b, c = verts[tris[:, 0]], verts[tris[:, 1]], verts[tris[:, 2]]
    cross = np.cross(b - a, c - a)
    dbl_area = np.linalg.norm(cross, axis=1)
    normals = cross / np.maximum(dbl_area[:, None], 1e-300)
    nf = len(counts)
    starts = np.cumsum(counts) - counts
    pick = np.zeros((nf, n), dtype=np.int64)
    r1 = np.zeros((nf, n))
    r2 = np.zeros((nf, n))
    drawn = np.zeros(nf, dtype=bool)
    for i in range(nf):
        st, ct = int(starts[i]), int(counts[i])
        w = dbl_area[st : st + ct]
        total = w.sum()
        if ct == 0 or total <= 0:
            continue  # zero samples and no draws, as in _area_samples
        pick[i] = st + rng.choice(ct, size=n, p=w / total)
        r1[i] = np.sqrt(rng.random(n))
        r2[i] = rng.random(n)
        drawn[i] = True
    pts = np.zeros((nf, n, 3))
    nrm = np.zeros((nf, n, 3))
    k, q1, q2 = pick[drawn], r1[drawn][..., None], r2[drawn][..., None]
    pts[drawn] = (1 - q1) * a[k] + q1 * (1 - q2) * b[k] + q1 * q2 * c[k]
    nrm[drawn] = normals[k]
    return pts, nrm


def _area_samples(verts, tris, n, rng):
    a, b, c = verts[tris[:, 0]], verts[tris[:, 1]], verts[tris[:, 2]]
    cross = np.cross(b - a, c - a)
    dbl_area = np.linalg.norm(cross, axis=1)
    if len(tris) == 0 or dbl_area.sum() <= 0:
        return np.zeros((n, 3)), np.zeros((n, 3))
    normals = cross / np.maximum(dbl_area[:, None], 1e-300)
    k = rng.choice(len(tris), size=n, p=dbl_area / dbl_area.sum())
    r1 = np.sqrt(rng.random(n))[:, None]
    r2 = rng.random(n)[:, None]
    pts = (1 - r1) * a[k] + r1 * (1 - r2) * b[k] + r1 * r2 * c[k]
    return pts, normals[k]


# --------------------------------------------------------------------------- adjacency


class _FaceCache:
    """Per-face adaptors and per-edge data reused by the convexity evaluation."""

    def __init__(self, fmap, emap):
        self.faces = [TopoDS.Face_s(fmap.FindKey(i + 1)) for i in range(fmap.Extent())]
        self.surfaces = [BRepAdaptor_Surface(f) for f in self.faces]
        self.planar = [s.GetType() == GeomAbs_Plane for s in self.surfaces]
        self.reversed = [f.Orientation() == TopAbs_REVERSED for f in self.faces]
        # orientation of each edge inside each face (edge index from emap)
        self.edge_sign: dict[tuple[int, int], float] = {}
        #: edge index -> ids of the faces using it (a seam edge lists its face twice)
        self.edge_faces: dict[int, list[int]] = {}
        for i, f in enumerate(self.faces):
            exp = TopExp_Explorer(f, TopAbs_EDGE)
            while exp.More():
                e = exp.Current()
                k = emap.FindIndex(e)
                self.edge_sign.setdefault((i, k), -1.0 if e.Orientation() == TopAbs_REVERSED else 1.0)
                self.edge_faces.setdefault(k, []).append(i)
                exp.Next()

    def curve2d(self, i: int, edge):
        """The pcurve adaptor of ``edge`` on face ``i`` (``None`` without a pcurve)."""
        try:
            return BRepAdaptor_Curve2d(edge, self.faces[i])
        except Exception:  # no pcurve on this face
            return None

    def normal(self, i: int, edge, t: float, curve2d: Any = False):
        """Outward normal of face ``i`` at parameter ``t`` of ``edge`` (via its pcurve).

        ``curve2d``: the edge's :meth:`curve2d` on face ``i``, when the caller has it.
        """
        try:
            c2d = BRepAdaptor_Curve2d(edge, self.faces[i]) if curve2d is False else curve2d
            if c2d is None:
                return None
            uv = c2d.Value(t)
        except Exception:  # no pcurve on this face
            return None
        props = BRepLProp_SLProps(self.surfaces[i], uv.X(), uv.Y(), 1, 1e-9)
        return _face_normal_props(props, self.reversed[i])


def edge_convexity(cache: _FaceCache, edge, k: int, i: int, j: int, smooth_angle_deg: float = 1.0) -> tuple[int, float]:
    """Convexity code and dihedral angle (between outward normals) of edge ``k`` of faces i, j.

    Evaluated at the middle of the edge, and also at its quarter points unless both faces
    are planar; the code is the majority vote and the angle the mean (see the module
    docstring for the convention).
    """
    curve = BRepAdaptor_Curve(edge)
    t0, t1 = curve.FirstParameter(), curve.LastParameter()
    sign = cache.edge_sign.get((i, k), 1.0)
    fracs = (0.5,) if (cache.planar[i] and cache.planar[j]) else (0.25, 0.5, 0.75)
    votes, angles = [], []
    c1, c2 = cache.curve2d(i, edge), cache.curve2d(j, edge)
    for frac in fracs:
        t = t0 + frac * (t1 - t0)
        n1 = cache.normal(i, edge, t, c1)
        n2 = cache.normal(j, edge, t, c2)
        if n1 is None or n2 is None:
            continue
        d = curve.DN(t, 1)
        tan = sign * np.array([d.X(), d.Y(), d.Z()])
        ang = math.acos(float(np.clip(n1 @ n2, -1.0, 1.0)))
        angles.append(ang)
        if math.degrees(ang) < smooth_angle_deg:
            votes.append(0)
        else:
            c = n1[1] * n2[2] - n1[2] * n2[1], n1[2] * n2[0] - n1[0] * n2[2], n1[0] * n2[1] - n1[1] * n2[0]
            votes.append(1 if c[0] * tan[0] + c[1] * tan[1] + c[2] * tan[2] > 0 else -1)
    if not votes:
        return 0, 0.0
    # majority vote, ties to the smaller code; mean angle summed left to right (the same
    # values as np.unique + argmax and np.mean of at most 3 values, without their cost;
    # not sum(), which compensates rounding from Python 3.12 on)
    total = 0.0
    for ang in angles:
        total += ang
    return max(sorted(set(votes)), key=votes.count), total / len(angles)


def _edge_map(shape) -> TopTools_IndexedMapOfShape:
    emap = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_EDGE, emap)
    return emap


def _adjacency(shape, fmap, smooth_angle_deg: float, emap=None, lengths: dict | None = None):
    emap = _edge_map(shape) if emap is None else emap
    lengths = {} if lengths is None else lengths
    cache = _FaceCache(fmap, emap)
    n = fmap.Extent()
    self_adj = np.zeros(n, dtype=bool)
    acc: dict[tuple[int, int], list] = {}
    for k in range(1, emap.Extent() + 1):
        edge = TopoDS.Edge_s(emap.FindKey(k))
        if BRep_Tool.Degenerated_s(edge):
            continue
        ids = cache.edge_faces.get(k, [])
        keys = sorted(set(ids))
        for i in keys:
            if ids.count(i) > 1:  # seam edge: the face meets itself
                self_adj[i] = True
        if len(keys) < 2:
            continue
        length = _cached_edge_length(edge, emap, lengths)
        for a in range(len(keys)):
            for b in range(a + 1, len(keys)):
                i, j = keys[a], keys[b]
                code, ang = edge_convexity(cache, edge, k, i, j, smooth_angle_deg)
                acc.setdefault((i, j), []).append((code, ang, length))
    pairs = sorted(acc)
    edges = np.array(pairs, dtype=np.int64).reshape(-1, 2)
    conv = np.zeros(len(pairs), dtype=np.int64)
    dihedral = np.zeros(len(pairs))
    total_len = np.zeros(len(pairs))
    for r, key in enumerate(pairs):
        conv[r], dihedral[r], total_len[r] = _merge_edges(acc[key])
    return edges, conv, dihedral, total_len, self_adj


def _merge_edges(recs: list) -> tuple[int, float, float]:
    """Convexity (length-weighted majority, ties to the larger code), length-weighted mean
    dihedral and total length of the ``(code, angle, length)`` records of one face pair.

    Fewer than 8 records (nearly always) are summed left to right in Python, which is
    what NumPy's sums do below 8 elements, so both branches give the same values.
    """
    if len(recs) < 8:
        score = {-1: 0.0, 0: 0.0, 1: 0.0}
        num = den = 0.0
        for code, ang, length in recs:
            w = max(length, 1e-12)
            score[code] += w
            num += ang * w
            den += w
        return max(score, key=lambda c: (score[c], c)), num / den, den
    w = np.array([max(rec[2], 1e-12) for rec in recs])
    codes = np.array([rec[0] for rec in recs])
    score = {c: w[codes == c].sum() for c in (-1, 0, 1)}
    code = max(score, key=lambda c: (score[c], c))
    return code, float(np.average([rec[1] for rec in recs], weights=w)), float(w.sum())


# ------------------------------------------------------------------------------- model


def _check_closed(solid, where: str) -> None:
    fb = ShapeAnalysis_FreeBounds(solid, 1e-6, False, False)
    closed = fb.GetClosedWires()
    opened = fb.GetOpenWires()
    n_free = _count(closed, TopAbs_EDGE) + _count(opened, TopAbs_EDGE)
    if n_free:
        raise MidSurfError(f"{where}: open shell: the solid has {n_free} free (unshared) edge(s), so it does not enclose a volume")


def _tessellate(shape, diag: float, config: SampleConfig) -> None:
    defl = min(config.linear_deflection * diag, config.max_linear_deflection)
    BRepMesh_IncrementalMesh(shape, defl, False, config.angular_deflection, True).Perform()


#: Settings tried, in order, on a face the first tessellation left without triangles:
#: ``(linear deflection as a multiple of the model's, or relative when the flag is set,
#: relative?, angular deflection)``. Narrow cones of printed parts fail at the default
#: angular deflection and mesh at 0.5 rad.
REMESH_SCHEDULE = ((1.0, False, 0.5), (4.0, False, 0.5), (10.0, False, 1.0), (0.05, True, 0.8), (0.2, True, 1.0))


def _remesh_face(face, diag: float, config: SampleConfig) -> _FaceMesh | None:
    """Tessellate one face again with coarser and then relative deflections.

    Returns the first triangulation that has triangles, or ``None`` when every setting of
    :data:`REMESH_SCHEDULE` fails (the caller then keeps the face as a lateral face).
    """
    base = min(config.linear_deflection * diag, config.max_linear_deflection)
    for lin, relative, ang in REMESH_SCHEDULE:
        BRepMesh_IncrementalMesh(face, lin if relative else lin * base, relative, max(ang, config.angular_deflection), False).Perform()
        mesh = _read_triangulation(face)
        if mesh is not None and len(mesh.triangles):
            return mesh
    return None


def _uv_grid_mesh(points: np.ndarray, normals: np.ndarray, mask: np.ndarray):
    """Placeholder triangles of a face from its UV grid ``[G, G, 3]``.

    The cells whose four corners lie inside the trimmed face (``mask``), or every cell
    when none does; each triangle wound to agree with the sampled normals. ``(None,
    None)`` when the grid holds no triangle of positive area.
    """
    g = points.shape[0]
    idx = np.arange(g * g).reshape(g, g)
    inside = mask[:-1, :-1] & mask[1:, :-1] & mask[:-1, 1:] & mask[1:, 1:]
    if not inside.any():
        inside = np.ones_like(inside)
    a, b = np.nonzero(inside)
    v00, v10, v01, v11 = idx[a, b], idx[a + 1, b], idx[a, b + 1], idx[a + 1, b + 1]
    tris = np.concatenate([np.stack([v00, v10, v11], 1), np.stack([v00, v11, v01], 1)])
    verts, nrm = points.reshape(-1, 3), normals.reshape(-1, 3)
    if not np.all(np.isfinite(verts)):
        return None, None
    cross = np.cross(verts[tris[:, 1]] - verts[tris[:, 0]], verts[tris[:, 2]] - verts[tris[:, 0]])
    keep = np.linalg.norm(cross, axis=1) > 0
    tris, cross = tris[keep], cross[keep]
    if len(tris) == 0:
        return None, None
    flip = np.einsum("ij,ij->i", cross, nrm[tris].sum(axis=1)) < 0
    tris[flip] = tris[flip][:, [0, 2, 1]]
    used, inverse = np.unique(tris, return_inverse=True)
    return verts[used], inverse.reshape(-1, 3).astype(np.int64)


def occt_baseline_seconds(path: str | os.PathLike, config: SampleConfig = SampleConfig()) -> float:
    """Seconds OCCT alone needs to read a STEP solid and tessellate it as :func:`load_step` does.

    This is the reference the kit's speed targets are stated against (benchmarks/).
    """
    from time import perf_counter

    t0 = perf_counter()
    solid = select_solid(read_step_shape(path), str(path), None)
    box = Bnd_Box()
    BRepBndLib.Add_s(solid, box, True)
    x0, y0, z0, x1, y1, z1 = box.Get()
    _tessellate(solid, math.dist((x0, y0, z0), (x1, y1, z1)), config)
    return perf_counter() - t0


def model_from_shape(
    shape: Any,
    name: str = "model",
    source: str = "",
    content_hash: str | None = None,
    config: SampleConfig = SampleConfig(),
) -> Model:
    """Build a :class:`Model` from an in-memory solid (OCP or cadquery).

    ``content_hash`` defaults to the hash of the deterministic STEP export of the shape.
    """
    shape = _as_topods(shape)
    where = source or name
    if shape.ShapeType() != TopAbs_SOLID:
        shape = select_solid(shape, where, None)
    fmap = face_map(shape)
    n = fmap.Extent()
    if n == 0:
        raise MidSurfError(f"{where}: empty model (the solid has no faces)")
    _check_closed(shape, where)

    vprops = GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, vprops)
    volume = abs(float(vprops.Mass()))
    box = Bnd_Box()
    BRepBndLib.Add_s(shape, box, True)
    xmin, ymin, zmin, xmax, ymax, zmax = box.Get()
    bounds = np.array([[xmin, ymin, zmin], [xmax, ymax, zmax]])
    diag = float(np.linalg.norm(bounds[1] - bounds[0]))
    if not np.isfinite(diag) or diag <= 0:
        raise MidSurfError(f"{where}: empty model (zero-size bounding box)")
    if volume <= 1e-12 * diag**3:
        raise MidSurfError(f"{where}: the solid has no volume ({volume:g})")

    _tessellate(shape, diag, config)

    g = config.uv_grid
    s = config.n_surface_samples
    rng = np.random.default_rng(config.seed)
    surface_type = np.zeros(n, dtype=np.int64)
    area = np.zeros(n)
    centroid = np.zeros((n, 3))
    fbox = np.zeros((n, 2, 3))
    uv_p = np.zeros((n, g, g, 3))
    uv_n = np.zeros((n, g, g, 3))
    uv_m = np.zeros((n, g, g), dtype=bool)
    uv_k = np.zeros((n, g, g))
    uv_h = np.zeros((n, g, g))
    edge_types = np.zeros((n, len(CURVE_TYPES)), dtype=np.int64)
    n_outer = np.zeros(n, dtype=np.int64)
    n_inner_loops = np.zeros(n, dtype=np.int64)
    n_inner_edges = np.zeros(n, dtype=np.int64)
    outer_len = np.zeros(n)
    inner_len = np.zeros(n)
    all_v, all_t, all_id = [], [], []
    offset = 0
    emap = _edge_map(shape)
    lengths: dict[int, float] = {}  # edge index in emap -> length, shared with _adjacency
    mask_items: list = []
    unmeshed: list[int] = []
    for i in range(n):
        face = TopoDS.Face_s(fmap.FindKey(i + 1))
        reversed_ = face.Orientation() == TopAbs_REVERSED
        surf = BRepAdaptor_Surface(face)
        surface_type[i] = min(int(surf.GetType()), len(SURFACE_TYPES) - 1)
        props = GProp_GProps()
        BRepGProp.SurfaceProperties_s(face, props)
        area[i] = float(props.Mass())
        if not np.isfinite(area[i]) or area[i] <= config.min_face_area * diag**2:
            raise MidSurfError(f"{where}: degenerate face {i} (area {area[i]:g})")
        c = props.CentreOfMass()
        centroid[i] = (c.X(), c.Y(), c.Z())
        fb = Bnd_Box()
        BRepBndLib.Add_s(face, fb, True)
        x0, y0, z0, x1, y1, z1 = fb.Get()
        fbox[i] = [[x0, y0, z0], [x1, y1, z1]]
        mesh = _read_triangulation(face)
        if mesh is None or len(mesh.triangles) == 0:
            mesh = _remesh_face(face, diag, config)  # None when no setting meshes it
        us, vs = _uv_params(face, g)
        if mesh is None or mesh.uv is None:
            uv_m[i] = _uv_mask_classified(face, us, vs)
        else:
            mask_items.append((i, us, vs, mesh))  # all at once after the loop
        uv_p[i], uv_n[i], uv_k[i], uv_h[i] = _uv_samples(surf, us, vs, reversed_)
        verts, tris = _triangulate_face(mesh, reversed_)
        if verts is None or len(tris) == 0:
            verts, tris = _uv_grid_mesh(uv_p[i], uv_n[i], uv_m[i])
            if verts is None:
                raise MidSurfError(f"{where}: degenerate face {i}: it could not be tessellated")
            unmeshed.append(i)
            warnings.warn(
                f"{where}: face {i} could not be tessellated at any deflection; it is kept as a lateral face "
                "(never paired; a placeholder mesh from its UV grid stands in for its triangles)",
                MidSurfWarning,
                stacklevel=2,
            )
        all_v.append(verts)
        all_t.append(tris + offset)
        all_id.append(np.full(len(tris), i, dtype=np.int64))
        offset += len(verts)
        (edge_types[i], n_outer[i], outer_len[i], n_inner_loops[i], n_inner_edges[i], inner_len[i]) = _wire_stats(face, emap, lengths)

    _uv_masks_from_triangulations(mask_items, uv_m)
    tri_v, tri_f, tri_id = np.concatenate(all_v), np.concatenate(all_t), np.concatenate(all_id)
    smp_p, smp_n = _area_samples_all(tri_v, tri_f, np.bincount(tri_id, minlength=n), s, rng)
    adj, conv, dihedral, adj_len, self_adj = _adjacency(shape, fmap, config.smooth_angle_deg, emap, lengths)
    if content_hash is None:
        with tempfile.TemporaryDirectory() as tmp:
            content_hash = file_hash(save_step(shape, Path(tmp) / "m.step"))
    return Model(
        name=name,
        source=source,
        content_hash=content_hash,
        surface_type=_ro(surface_type),
        area=_ro(area),
        centroid=_ro(centroid),
        bbox=_ro(fbox),
        uv_points=_ro(uv_p),
        uv_normals=_ro(uv_n),
        uv_mask=_ro(uv_m),
        uv_gauss=_ro(uv_k),
        uv_mean=_ro(uv_h),
        sample_points=_ro(smp_p),
        sample_normals=_ro(smp_n),
        tri_vertices=_ro(tri_v),
        tri_faces=_ro(tri_f),
        tri_face_id=_ro(tri_id),
        outer_edge_types=_ro(edge_types),
        n_outer_edges=_ro(n_outer),
        n_inner_loops=_ro(n_inner_loops),
        n_inner_edges=_ro(n_inner_edges),
        outer_length=_ro(outer_len),
        inner_length=_ro(inner_len),
        adj_edges=_ro(adj),
        adj_convexity=_ro(conv),
        adj_dihedral=_ro(dihedral),
        adj_length=_ro(adj_len),
        self_adjacent=_ro(self_adj),
        diag=diag,
        volume=volume,
        total_area=float(area.sum()),
        bounds=_ro(bounds),
        config=config,
        shape=shape,
        unmeshed_faces=tuple(unmeshed),
    )
