"""Mid-surface construction: opposing face groups -> one connected shell mesh with thickness.

For every group ``(A, B)`` of opposing faces (:mod:`midsurf_lib.compose`), the mid-surface
is the locus of the paper's Eq. (1), ``(1 - alpha) Dist(P, A) = alpha Dist(P, B)``
(Section 3.1): ``alpha = 0`` lies on side A, ``alpha = 1`` on side B, ``0.5`` (default)
is the centred mid-surface. The patches of all groups are then joined at the junctions
(T, L, corners, bends) so that the shell model is one connected structure wherever the
solid is, and exported for FEA (VTU, Abaqus ``.inp``, Nastran ``.bdf``).

Algorithm
---------
1. **Side choice.** Inward rays from the model's area samples of each side (Embree via
   ``embreex``) measure the fraction of the side that *sees* the other side (first hit
   on a face of the other side, hit normal opposing). The side with the larger covered
   fraction is meshed; near-ties go to the side made of fewer connected faces, then to
   A. Lateral faces (in no group) produce no surface.
2. **Remeshing.** The chosen sides are meshed with gmsh on the exact B-Rep surfaces at
   element size ``h`` (``MidSurfaceConfig.element_size``, by default
   ``size_per_thickness`` times the smallest group thickness, coarsened if the mesh
   would exceed ``max_elements``). Node normals are the exact surface normals, turned
   outward with the model's outward-wound tessellation.
3. **Projection and trimming.** Every node ``p`` with outward normal ``n`` casts a ray
   along ``-n``. It *sees* the other side when the first hit is a face of that side with
   an opposing normal; the hit distance ``t`` is refined on the exact surface (plane
   intersection for planar faces, gmsh closest point plus tangent plane otherwise). The
   node moves to ``p - a t n`` with ``a = alpha`` when meshing side A and ``1 - alpha``
   for side B. Triangles whose three nodes see the other side are kept: the patch is
   trimmed to where the sides oppose. A triangle carries the mean of its nodes'
   thicknesses (the median where they differ by more than 10 %, so a thickness step is
   not smeared). Curved walls follow the curvature because every node moves along its
   own normal.
4. **Joining** (``join=True``). Each group's mesh is split into connected *pieces*. For
   each boundary edge of a piece, the outward in-surface direction ``d`` is intersected
   with the tangent plane of every other piece nearby (within ``join_reach`` times the
   larger thickness, at an angle of at least ``min_join_angle_deg``); the nearest plane
   wins. Boundary nodes move to their plane along ``d`` (one plane) or to the point
   where their own surface meets two planes (corners of three walls). This is the
   *extend and trim* rule: for planar walls the nodes land exactly on the intersection
   line of the mid-planes (both extension and pull-back of an overshoot). Nodes closer
   than ``weld_tol`` times the thickness are then welded and every boundary node lying
   on another piece's boundary edge is inserted into that edge (the triangle is split),
   so the junction is conforming: T-junctions share nodes between all three pieces.
   Tangent junctions (a flange meeting a bend) need no extension; welding and stitching
   connect them.
5. **Gap report.** Two pieces form a junction when their faces are adjacent in the
   solid (sharing an edge, directly or through a lateral face) and their meshes come
   within reach of each other (adjacency through a lateral face counts only when no
   third piece links the two directly). For every junction the smallest distance
   between the two boundaries is measured (0 when they share nodes); junctions whose
   pieces share no node, touching or not, are listed in :attr:`ShellModel.gaps`.
   :attr:`ShellModel.n_components` counts connected components.

With ``join=False`` step 4 is skipped, which demonstrates an open junction: on an
L-bracket each flange ends half a thickness short of the other mid-plane and the gap
between the two patch boundaries is ``t / sqrt(2)``.

Examples
--------
>>> import cadquery as cq
>>> from midsurf_lib.brep import model_from_shape
>>> model = model_from_shape(cq.Workplane().box(100, 60, 2).solids().val())
>>> top = int(model.centroid[:, 2].argmax()); bottom = int(model.centroid[:, 2].argmin())
>>> shell = build_midsurface(model, [((top,), (bottom,))])
>>> shell.n_components, round(float(shell.thickness.mean()), 6), round(float(abs(shell.nodes[:, 2]).max()), 6)
(1, 2.0, 0.0)
"""

from __future__ import annotations

import math
import os
import tempfile
import time
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from midsurf_lib.errors import MidSurfError

__all__ = [
    "MidSurfaceConfig",
    "Gap",
    "GroupInfo",
    "ShellModel",
    "build_midsurface",
    "thickness_classes",
]


# ----------------------------------------------------------------------------- config


@dataclass(frozen=True)
class MidSurfaceConfig:
    """How mid-surfaces are meshed, trimmed, joined and reported.

    Attributes
    ----------
    element_size : float or None
        Target triangle edge length [mm]. ``None``: ``size_per_thickness`` times the
        smallest group thickness.
    size_per_thickness : float
        Element size per unit of the smallest thickness when ``element_size`` is None.
    max_elements : int
        Upper bound on the estimated number of triangles; ``h`` is coarsened to meet it.
    max_normal_angle_deg : float
        A ray from one side *sees* the other side when the first hit is on the other
        side and the outward normal there is within this angle of the ray direction.
    coverage_tie : float
        Coverage fractions closer than this count as a tie in the side choice.
    join_reach : float
        Largest node move at a junction, in units of the larger thickness of the two
        pieces (a flange ends ``t/2`` short; a fillet radius adds to that).
    min_join_angle_deg : float
        Extension only towards pieces at least this angle away from the extension
        direction's plane (coplanar and tangent pieces are welded, not extended).
    weld_tol : float
        Nodes closer than ``weld_tol * t_min`` are merged; boundary nodes closer than
        that to another piece's boundary edge are inserted into it.
    gap_tol : float
        Connected junctions whose boundaries still stay more than ``gap_tol * t`` apart
        are reported in :attr:`ShellModel.gaps` too.
    thickness_tol : float
        Thickness classes of the exports (``*SHELL SECTION``, ``PSHELL``) round the
        element thickness to this absolute tolerance [mm].
    youngs_modulus, poisson_ratio, density : float
        Material written to the ``.inp`` and ``.bdf`` files, in mm-N-s units
        (MPa, -, t/mm^3; steel by default).
    """

    element_size: float | None = None
    size_per_thickness: float = 1.0
    max_elements: int = 200_000
    max_normal_angle_deg: float = 60.0
    coverage_tie: float = 0.01
    join_reach: float = 1.5
    min_join_angle_deg: float = 20.0
    weld_tol: float = 0.1
    gap_tol: float = 0.01
    thickness_tol: float = 0.01
    youngs_modulus: float = 210_000.0
    poisson_ratio: float = 0.3
    density: float = 7.85e-9

    def __post_init__(self) -> None:
        for name in (
            "size_per_thickness",
            "max_normal_angle_deg",
            "join_reach",
            "min_join_angle_deg",
            "weld_tol",
            "gap_tol",
            "thickness_tol",
            "youngs_modulus",
            "density",
        ):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise MidSurfError(f"MidSurfaceConfig.{name} must be finite and positive, got {v!r}")
        if self.element_size is not None and not (math.isfinite(self.element_size) and self.element_size > 0):
            raise MidSurfError(f"MidSurfaceConfig.element_size must be finite and positive, got {self.element_size!r}")
        if not (math.isfinite(self.coverage_tie) and self.coverage_tie >= 0):
            raise MidSurfError("MidSurfaceConfig.coverage_tie must be finite and >= 0")
        if not (-1.0 < self.poisson_ratio < 0.5):
            raise MidSurfError("MidSurfaceConfig.poisson_ratio must lie in (-1, 0.5)")
        if int(self.max_elements) < 10:
            raise MidSurfError("MidSurfaceConfig.max_elements must be at least 10")


# ---------------------------------------------------------------------------- results


@dataclass(frozen=True)
class Gap:
    """An open junction: two pieces adjacent in the solid whose meshes do not meet.

    ``group_a``/``group_b`` index the groups given to :func:`build_midsurface` (equal
    when two pieces of one group fail to meet); ``size`` is the smallest distance
    between the two boundaries [mm] (0 when they share nodes); ``thickness`` the larger
    of the two thicknesses; ``connected`` whether the two pieces share nodes (a
    junction whose patches touch without shared nodes is still open for FEA).
    """

    group_a: int
    group_b: int
    size: float
    thickness: float
    connected: bool = False

    def __iter__(self):  # unpack as (group_a, group_b, size)
        return iter((self.group_a, self.group_b, self.size))


@dataclass(frozen=True)
class GroupInfo:
    """What happened to one group: which side was meshed and how much of it opposes.

    ``side`` is 0 when side A was meshed, 1 for side B; ``coverage`` the fraction of the
    meshed side's area that sees the other side; ``thickness`` the median thickness;
    ``n_triangles`` and ``n_pieces`` describe the trimmed patch before joining.
    """

    side: int
    coverage: float
    coverage_other: float
    thickness: float
    n_triangles: int
    n_pieces: int


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class ShellModel:
    """Triangulated mid-surface shell with per-element thickness (millimetres).

    Attributes
    ----------
    nodes : float array [n, 3]
    triangles : int array [m, 3]
        Wound so the normal points from the mid-surface towards side A of its group.
    thickness : float array [m]
        Local wall thickness of each triangle (distance between the two sides).
    group_id : int array [m]
        Index of the group (in the order given) each triangle comes from.
    gaps : tuple of Gap
        Junctions left open: pieces that share no node (touching or not) or whose
        boundaries stay more than ``gap_tol * t`` apart; empty when all are closed.
    junctions : tuple of Gap
        Every junction found, open or closed (``size`` 0 when they share nodes).
    n_components : int
        Connected components of the mesh.
    alpha : float
    config : MidSurfaceConfig
    joined : bool
        Whether junction joining ran.
    groups : tuple
        The groups built, ``((A, B), ...)``.
    group_info : tuple of GroupInfo
    skipped : tuple of tuple[int, ...]
        Non-bipartite components of the composition (no surface built for them).
    element_size : float
        The element size used [mm].
    unmeshed_faces : tuple of int
        Faces of a meshed side that gmsh returned no triangles for (their area is
        missing from the shell; listed so the loss is visible).
    timings : dict
        Seconds spent per stage (side choice, gmsh meshing, projection, joining, gaps).
    """

    nodes: np.ndarray
    triangles: np.ndarray
    thickness: np.ndarray
    group_id: np.ndarray
    gaps: tuple
    junctions: tuple
    n_components: int
    alpha: float
    config: MidSurfaceConfig
    joined: bool
    groups: tuple
    group_info: tuple
    skipped: tuple = ()
    element_size: float = 0.0
    unmeshed_faces: tuple = ()
    timings: dict = field(default_factory=dict, compare=False)

    @property
    def n_nodes(self) -> int:
        return int(len(self.nodes))

    @property
    def n_triangles(self) -> int:
        return int(len(self.triangles))

    @property
    def max_gap(self) -> float:
        """Largest open junction gap [mm] (0 when none)."""
        return max((g.size for g in self.gaps), default=0.0)

    def areas(self) -> np.ndarray:
        """Triangle areas [mm^2], shape [m]."""
        p, t = self.nodes, self.triangles
        return 0.5 * np.linalg.norm(np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]]), axis=1)

    def area(self) -> float:
        return float(self.areas().sum())

    def volume(self) -> float:
        """Shell volume ``sum(area * thickness)`` [mm^3] (compare with the solid's)."""
        return float(np.sum(self.areas() * self.thickness))

    def summary(self) -> str:
        lines = [
            f"shell model: {self.n_nodes} nodes, {self.n_triangles} triangles, {len(self.groups)} groups, "
            f"{self.n_components} component(s), alpha {self.alpha:g}, h {self.element_size:.3g} mm, "
            f"{'joined' if self.joined else 'not joined'}",
            f"  thickness {self.thickness.min():.4g}..{self.thickness.max():.4g} mm, area {self.area():.6g} mm^2, "
            f"volume {self.volume():.6g} mm^3",
        ]
        for k, info in enumerate(self.group_info):
            lines.append(
                f"  group {k}: side {'AB'[info.side]} meshed, coverage {info.coverage:.3f} "
                f"(other side {info.coverage_other:.3f}), t {info.thickness:.4g}, {info.n_triangles} tris, "
                f"{info.n_pieces} piece(s)"
            )
        for g in self.gaps:
            lines.append(f"  GAP between groups {g.group_a} and {g.group_b}: {g.size:.4g} mm ({g.size / g.thickness:.3g} t)")
        if self.skipped:
            lines.append(f"  skipped non-bipartite components: {list(self.skipped)}")
        if self.unmeshed_faces:
            lines.append(f"  faces gmsh did not mesh (missing from the shell): {list(self.unmeshed_faces)}")
        return "\n".join(lines)

    # ---------------------------------------------------------------- conversions

    def to_shell_mesh(self):
        """The :class:`midsurf_lib.fea.shell.ShellMesh` of this model (unused nodes dropped)."""
        from midsurf_lib.fea.shell import ShellMesh

        nodes, tris = _compact(self.nodes, self.triangles)
        return ShellMesh(nodes=nodes, triangles=tris, thickness=np.asarray(self.thickness, dtype=float))

    def to_meshio(self):
        """A ``meshio.Mesh`` with cell data ``thickness`` and ``group_id``."""
        import meshio

        nodes, tris = _compact(self.nodes, self.triangles)
        return meshio.Mesh(
            nodes,
            [("triangle", tris)],
            cell_data={"thickness": [np.asarray(self.thickness, float)], "group_id": [np.asarray(self.group_id)]},
        )

    def to_pyvista(self):
        """A ``pyvista.PolyData`` with cell data ``thickness`` and ``group_id``."""
        import pyvista as pv

        nodes, tris = _compact(self.nodes, self.triangles)
        faces = np.column_stack([np.full(len(tris), 3), tris]).ravel()
        mesh = pv.PolyData(nodes, faces)
        mesh.cell_data["thickness"] = np.asarray(self.thickness, float)
        mesh.cell_data["group_id"] = np.asarray(self.group_id)
        return mesh

    # -------------------------------------------------------------------- exports

    def to_vtu(self, path: str | os.PathLike) -> Path:
        """Write a VTU file (triangles, cell data ``thickness`` and ``group_id``), atomically."""
        mesh = self.to_meshio()
        return _atomic(path, lambda tmp: mesh.write(tmp, file_format="vtu"))

    def to_inp(self, path: str | os.PathLike) -> Path:
        """Write an Abaqus input file: S3 elements, one ELSET and ``*SHELL SECTION`` per
        thickness class (thickness rounded to ``config.thickness_tol``), an elastic material."""
        nodes, tris = _compact(self.nodes, self.triangles)
        cls, values = thickness_classes(self.thickness, self.config.thickness_tol)
        c = self.config
        out = [
            "*HEADING",
            f"MidSurf Kit mid-surface shell model: {len(nodes)} nodes, {len(tris)} S3 elements, "
            f"{len(values)} thickness classes, units mm N s",
            "*NODE, NSET=NALL",
        ]
        out += [f"{i + 1}, {x:.12g}, {y:.12g}, {z:.12g}" for i, (x, y, z) in enumerate(nodes)]
        eid = np.arange(1, len(tris) + 1)
        for k in range(len(values)):
            sel = np.flatnonzero(cls == k)
            out.append(f"*ELEMENT, TYPE=S3, ELSET=T{k + 1}")
            out += [f"{eid[e]}, {a + 1}, {b + 1}, {d + 1}" for e, (a, b, d) in zip(sel, tris[sel])]
        out += [
            "*MATERIAL, NAME=MAT1",
            "*ELASTIC",
            f"{c.youngs_modulus:.12g}, {c.poisson_ratio:.12g}",
            "*DENSITY",
            f"{c.density:.12g}",
        ]
        for k, v in enumerate(values):
            out += [f"*SHELL SECTION, ELSET=T{k + 1}, MATERIAL=MAT1", f"{v:.12g}, 5"]
        text = "\n".join(out) + "\n"
        return _atomic(path, lambda tmp: Path(tmp).write_text(text))

    def to_bdf(self, path: str | os.PathLike) -> Path:
        """Write a Nastran bulk data file: large-field ``GRID*``, ``CTRIA3`` with the
        ``PSHELL`` id of its thickness class, one ``PSHELL`` per class, ``MAT1``."""
        nodes, tris = _compact(self.nodes, self.triangles)
        cls, values = thickness_classes(self.thickness, self.config.thickness_tol)
        c = self.config
        out = [
            "$ MidSurf Kit mid-surface shell model (units mm N s)",
            "SOL 103",
            "CEND",
            "BEGIN BULK",
            f"MAT1    1       {_f8(c.youngs_modulus)}        {_f8(c.poisson_ratio)}{_f8(c.density)}",
        ]
        for k, v in enumerate(values):
            out.append(f"PSHELL  {k + 1:<8d}1       {_f8(v)}1               1")
        for i, (x, y, z) in enumerate(nodes):
            out.append(f"GRID*   {i + 1:<16d}{'':<16s}{_f16(x):>16s}{_f16(y):>16s}")
            out.append(f"*       {_f16(z):>16s}")
        for e, ((a, b, d), k) in enumerate(zip(tris, cls)):
            out.append(f"CTRIA3  {e + 1:<8d}{k + 1:<8d}{a + 1:<8d}{b + 1:<8d}{d + 1:<8d}")
        out.append("ENDDATA")
        text = "\n".join(out) + "\n"
        return _atomic(path, lambda tmp: Path(tmp).write_text(text))


def thickness_classes(thickness: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Class index per element and class thickness: thickness rounded to ``tol``.

    >>> thickness_classes(np.array([2.0, 2.001, 4.0]), 0.01)
    (array([0, 0, 1]), array([2., 4.]))
    """
    t = np.asarray(thickness, dtype=float)
    rounded = np.round(t / tol) * tol
    values, cls = np.unique(np.round(rounded, 12), return_inverse=True)
    return cls.reshape(-1), values


def _f16(v: float) -> str:
    return np.format_float_scientific(float(v), exp_digits=2, precision=9, unique=False).replace("e", "E")


def _f8(v: float) -> str:
    """A Nastran small-field real (at most 8 characters, with a decimal point)."""
    v = float(v)
    for prec in range(7, 0, -1):
        s = f"{v:.{prec}g}"
        if "e" in s:
            mant, exp = s.split("e")
            if "." not in mant:
                mant += "."
            s = f"{mant}{int(exp):+d}"
        elif "." not in s:
            s += "."
        if len(s) <= 8:
            return f"{s:<8s}"
    raise MidSurfError(f"cannot write {v} in an 8-character Nastran field")


def _atomic(path: str | os.PathLike, write) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.stem + ".", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def _compact(nodes: np.ndarray, tris: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    used, inv = np.unique(tris, return_inverse=True)
    return np.asarray(nodes[used], dtype=float), inv.reshape(-1, 3).astype(np.int64)


# ------------------------------------------------------------------------ validation


def _normalise_groups(model, groups) -> tuple[tuple, tuple]:
    skipped: tuple = ()
    if hasattr(groups, "groups") and hasattr(groups, "non_bipartite"):
        skipped = tuple(tuple(int(f) for f in c) for c in groups.non_bipartite)
        groups = groups.groups
    try:
        groups = list(groups)
    except TypeError:
        raise MidSurfError(f"{model.name}: groups must be a Composition or a sequence of (A, B) pairs") from None
    if not groups:
        raise MidSurfError(f"{model.name}: no face groups given, nothing to build")
    out, seen = [], {}
    for k, g in enumerate(groups):
        try:
            a, b = g
            a = [_as_face_id(model, f) for f in np.atleast_1d(np.asarray(a, dtype=object))]
            b = [_as_face_id(model, f) for f in np.atleast_1d(np.asarray(b, dtype=object))]
        except MidSurfError:
            raise
        except Exception:
            raise MidSurfError(f"{model.name}: group {k} is not a pair of face-id sequences: {g!r}") from None
        if not a or not b:
            raise MidSurfError(f"{model.name}: group {k} has an empty side ({len(a)} | {len(b)} faces)")
        for f in a + b:
            if f in seen:
                raise MidSurfError(f"{model.name}: face {f} appears in group {seen[f]} and group {k}")
            seen[f] = k
        if len(set(a)) != len(a) or len(set(b)) != len(b):
            raise MidSurfError(f"{model.name}: group {k} repeats a face")
        out.append((tuple(sorted(a)), tuple(sorted(b))))
    return tuple(out), skipped


def _as_face_id(model, f) -> int:
    try:
        v = float(f)
    except (TypeError, ValueError):
        raise MidSurfError(f"{model.name}: face id {f!r} is not a number") from None
    if not math.isfinite(v) or v != int(v):
        raise MidSurfError(f"{model.name}: face id {f!r} is not an integer")
    model.check_face_id(int(v))
    return int(v)


# ------------------------------------------------------------------------ ray casting


class _Rays:
    """First-hit queries against the model's tessellation (Embree), exact in float64."""

    def __init__(self, model):
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh

        self.v = np.asarray(model.tri_vertices, dtype=float)
        self.f = np.asarray(model.tri_faces, dtype=np.int64)
        self.face_id = np.asarray(model.tri_face_id, dtype=np.int64)
        a, b, c = self.v[self.f[:, 0]], self.v[self.f[:, 1]], self.v[self.f[:, 2]]
        cr = np.cross(b - a, c - a)
        self.tri_normal = cr / np.maximum(np.linalg.norm(cr, axis=1), 1e-300)[:, None]
        self.scene = rtcore_scene.EmbreeScene()
        TriangleMesh(self.scene, np.ascontiguousarray(self.v[self.f], dtype=np.float32))
        cfg = model.config
        self.deflection = min(cfg.linear_deflection * model.diag, cfg.max_linear_deflection)
        self.eps = 1e-6 * model.diag

    def first(self, origins: np.ndarray, dirs: np.ndarray, skip_faces: np.ndarray | None = None):
        """Triangle index (-1 on a miss) and distance of the first hit of each ray.

        Hits on ``skip_faces`` (bool per face id) closer than a few tessellation
        deflections are skipped: an origin on the exact surface of a convex face can lie
        just outside its own chordal tessellation.
        """
        o = np.asarray(origins, float).copy()
        d = np.asarray(dirs, float)
        n = len(o)
        prim = np.full(n, -1, dtype=np.int64)
        dist = np.full(n, np.inf)
        if n == 0:
            return prim, dist
        travelled = np.zeros(n)
        todo = np.arange(n)
        for _ in range(4):
            start = o[todo] + self.eps * d[todo]
            res = self.scene.run(
                np.ascontiguousarray(start, dtype=np.float32), np.ascontiguousarray(d[todo], dtype=np.float32), output=1
            )
            p = res["primID"].astype(np.int64)
            hit = p >= 0
            t = np.full(len(todo), np.inf)
            t[hit] = self._exact_t(start[hit], d[todo][hit], p[hit])
            again = np.zeros(len(todo), dtype=bool)
            if skip_faces is not None:
                own = hit & skip_faces[self.face_id[np.maximum(p, 0)]] & (travelled[todo] + t < 4 * self.deflection + 10 * self.eps)
                again = own
            fin = ~again
            prim[todo[fin]] = np.where(hit[fin], p[fin], -1)
            dist[todo[fin]] = np.where(hit[fin], travelled[todo[fin]] + self.eps + t[fin], np.inf)
            if not again.any():
                break
            moved = todo[again]
            step = t[again] + self.eps
            o[moved] = start[again] + step[:, None] * d[moved]
            travelled[moved] += self.eps + step
            todo = moved
        return prim, dist

    def _exact_t(self, o, d, p):
        a = self.v[self.f[p, 0]]
        nrm = self.tri_normal[p]
        den = np.einsum("ij,ij->i", d, nrm)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.einsum("ij,ij->i", a - o, nrm) / den
        bad = ~np.isfinite(t) | (t < 0)
        if bad.any():  # grazing hits: fall back to Embree's own distance
            res = self.scene.run(
                np.ascontiguousarray(o[bad], np.float32), np.ascontiguousarray(d[bad], np.float32), output=1
            )
            t[bad] = res["tfar"].astype(float)
        return t


# ----------------------------------------------------------------------------- gmsh


_GMSH_NUMBERS = (
    "General.Terminal",
    "Mesh.MeshSizeMax",
    "Mesh.MeshSizeMin",
    "Mesh.MeshSizeFromCurvature",
    "Mesh.MeshSizeExtendFromBoundary",
    "Mesh.Algorithm",
    "Mesh.MeshOnlyVisible",
)
_GMSH_STRINGS = ("Geometry.OCCTargetUnit",)


def _write_brep(shape, path: Path) -> Path:
    """The solid as an OCCT ``.brep`` file for gmsh (exact geometry, no unit conversion,
    no STEP translator); the module's only Open CASCADE call."""
    from OCP.BRepTools import BRepTools

    if not BRepTools.Write_s(shape, str(path)):
        raise MidSurfError(f"could not write the solid to {path}")
    return path


class _Gmsh:
    """The chosen sides meshed with gmsh on the exact surfaces; one model per build."""

    def __init__(self, model, faces: Sequence[int], h: float):
        import gmsh

        self.gmsh = gmsh
        self._own = not gmsh.isInitialized()
        if self._own:
            gmsh.initialize(readConfigFiles=False)
        self._prev_model = None
        try:
            self._prev_model = gmsh.model.getCurrent()
        except Exception:
            self._prev_model = None
        self.name = f"midsurf_{id(self)}"
        # options this builder sets are restored on close (gmsh state is global)
        self._saved_num = {k: gmsh.option.getNumber(k) for k in _GMSH_NUMBERS}
        self._saved_str = {k: gmsh.option.getString(k) for k in _GMSH_STRINGS}
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add(self.name)
        try:
            with tempfile.TemporaryDirectory() as tmp:
                path = _write_brep(model.shape, Path(tmp) / "solid.brep")
                gmsh.option.setString("Geometry.OCCTargetUnit", "")
                gmsh.model.occ.importShapes(str(path))
            gmsh.model.occ.synchronize()
            self.tag = self._match_faces(model)
            keep = {self.tag[f] for f in faces}
            # mesh only the chosen sides (the other surfaces stay for exact distance queries)
            hide = [(2, t) for _, t in gmsh.model.getEntities(2) if t not in keep]
            gmsh.model.setVisibility(gmsh.model.getEntities(3) + hide, 0, recursive=False)
            gmsh.option.setNumber("Mesh.MeshOnlyVisible", 1)
            gmsh.option.setNumber("Mesh.MeshSizeMax", h)
            gmsh.option.setNumber("Mesh.MeshSizeMin", 0.2 * h)
            gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 12)
            gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
            gmsh.option.setNumber("Mesh.Algorithm", 6)
            gmsh.model.mesh.generate(2)
        except Exception as exc:
            self.close()
            if isinstance(exc, MidSurfError):
                raise
            raise MidSurfError(f"{model.name}: gmsh could not mesh the mid-surface sides ({exc})") from None

    def _match_faces(self, model) -> dict[int, int]:
        gm = self.gmsh.model
        ents = [t for _, t in gm.getEntities(2)]
        if len(ents) != model.n_faces:
            raise MidSurfError(f"{model.name}: gmsh sees {len(ents)} faces, the model has {model.n_faces}")
        cent = np.array([gm.occ.getCenterOfMass(2, t) for t in ents])
        area = np.array([gm.occ.getMass(2, t) for t in ents])
        scale = model.diag
        cost = np.linalg.norm(model.centroid[:, None, :] - cent[None], axis=2) / scale + np.abs(
            model.area[:, None] - area[None]
        ) / np.maximum(model.area[:, None], 1e-30)
        from scipy.optimize import linear_sum_assignment

        r, c = linear_sum_assignment(cost)
        if cost[r, c].max() > 1e-3:
            raise MidSurfError(f"{model.name}: could not match gmsh surfaces to canonical face ids")
        return {int(i): int(ents[j]) for i, j in zip(r, c)}

    def face_mesh(self, face: int):
        """Node tags, coordinates, surface normals (unoriented) and triangles of a face."""
        gm = self.gmsh.model
        tag = self.tag[face]
        ntags, xyz, par = gm.mesh.getNodes(2, tag, includeBoundary=True, returnParametricCoord=True)
        ntags = np.asarray(ntags, dtype=np.int64)
        xyz = np.asarray(xyz, float).reshape(-1, 3)
        nrm = np.asarray(gm.getNormal(tag, par), float).reshape(-1, 3)
        etypes, _, enodes = gm.mesh.getElements(2, tag)
        tris = np.zeros((0, 3), dtype=np.int64)
        for et, en in zip(etypes, enodes):
            if et == 2:
                tris = np.asarray(en, dtype=np.int64).reshape(-1, 3)
        return ntags, xyz, nrm, tris

    def closest(self, face: int, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Closest points on the exact surface of ``face`` and the unit normals there."""
        gm = self.gmsh.model
        tag = self.tag[face]
        cp, par = gm.getClosestPoint(2, tag, np.asarray(points, float).ravel().tolist())
        nrm = np.asarray(gm.getNormal(tag, par), float).reshape(-1, 3)
        return np.asarray(cp, float).reshape(-1, 3), nrm

    def close(self) -> None:
        gmsh = self.gmsh
        try:
            gmsh.model.setCurrent(self.name)
            gmsh.model.remove()
        except Exception:
            pass
        for k, v in self._saved_num.items():
            gmsh.option.setNumber(k, v)
        for k, v in self._saved_str.items():
            gmsh.option.setString(k, v)
        if self._own:
            try:
                gmsh.finalize()
            except Exception:
                pass
        elif self._prev_model:
            try:
                gmsh.model.setCurrent(self._prev_model)
            except Exception:
                pass


# ----------------------------------------------------------------------- side choice


def _see(rays: _Rays, model, origins, normals, own: np.ndarray, other: np.ndarray, cos_max: float):
    """Which rays from ``origins`` along ``-normals`` see the ``other`` side; distances."""
    d = -np.asarray(normals, float)
    prim, dist = rays.first(origins, d, skip_faces=own)
    hit = prim >= 0
    fid = np.where(hit, rays.face_id[np.maximum(prim, 0)], -1)
    ok = hit & other[np.maximum(fid, 0)]
    cosang = np.einsum("ij,ij->i", rays.tri_normal[np.maximum(prim, 0)], d)
    ok &= cosang >= cos_max
    return ok, dist, fid, prim


def _face_components(model, faces: Sequence[int]) -> int:
    s = set(faces)
    idx = {f: k for k, f in enumerate(faces)}
    rows, cols = [], []
    for i, j in np.asarray(model.adj_edges).reshape(-1, 2):
        if int(i) in s and int(j) in s:
            rows.append(idx[int(i)])
            cols.append(idx[int(j)])
    g = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(len(faces), len(faces)))
    return int(connected_components(g, directed=False)[0])


# --------------------------------------------------------------------------- builder


@dataclass
class _Piece:
    group: int
    nodes: np.ndarray  # [n, 3] mid-surface positions
    normals: np.ndarray  # [n, 3] unit normals (towards side A)
    tris: np.ndarray  # [m, 3]
    thick: np.ndarray  # [m]
    node_t: np.ndarray  # [n]
    faces: frozenset  # solid faces it came from (both sides)


def build_midsurface(
    model,
    groups,
    alpha: float = 0.5,
    *,
    join: bool = True,
    config: MidSurfaceConfig | None = None,
) -> ShellModel:
    """Build the shell model of a thin-walled solid from its opposing face groups.

    Parameters
    ----------
    model : midsurf_lib.brep.Model
    groups : Composition or sequence of (A, B)
        Opposing face groups (face ids). A :class:`~midsurf_lib.compose.Composition`'s
        non-bipartite components are skipped and reported in ``ShellModel.skipped``.
    alpha : float in [0, 1]
        Offset of the mid-surface between side A (0) and side B (1).
    join : bool
        Join the patches at junctions (extend, trim, weld, stitch). ``False`` leaves
        every patch trimmed to where its sides oppose, so junctions stay open.
    config : MidSurfaceConfig

    Returns
    -------
    ShellModel

    Raises
    ------
    MidSurfError
        Face ids out of range or repeated, an empty side, no groups, NaN or an alpha
        outside [0, 1], a model with non-finite geometry, or groups whose sides never
        oppose (no triangle left).
    """
    config = config or MidSurfaceConfig()
    try:
        alpha = float(alpha)
    except (TypeError, ValueError):
        raise MidSurfError(f"alpha must be a number in [0, 1], got {alpha!r}") from None
    if not (math.isfinite(alpha) and 0.0 <= alpha <= 1.0):
        raise MidSurfError(f"alpha must be a finite number in [0, 1], got {alpha!r}")
    if not np.isfinite(model.tri_vertices).all() or not np.isfinite(model.sample_points).all():
        raise MidSurfError(f"{model.name}: the model's tessellation contains NaN or infinite coordinates")
    groups, skipped = _normalise_groups(model, groups)
    clock = [time.perf_counter()]
    timings: dict = {}

    def lap(name):
        now = time.perf_counter()
        timings[name] = now - clock[0]
        clock[0] = now

    rays = _Rays(model)
    cos_max = math.cos(math.radians(config.max_normal_angle_deg))
    n_faces = model.n_faces

    # 1. side choice on the model's area samples
    choice = []
    for k, (a, b) in enumerate(groups):
        masks = [np.zeros(n_faces, bool), np.zeros(n_faces, bool)]
        masks[0][list(a)] = True
        masks[1][list(b)] = True
        cov, ts = [], []
        for s, side in enumerate((a, b)):
            pts = model.sample_points[list(side)].reshape(-1, 3)
            nrm = model.sample_normals[list(side)].reshape(-1, 3)
            ok, dist, _, _ = _see(rays, model, pts, nrm, masks[s], masks[1 - s], cos_max)
            w = np.repeat(model.area[list(side)], model.sample_points.shape[1])
            cov.append(float(np.sum(w * ok) / np.sum(w)))
            ts.append(dist[ok])
        t_all = np.concatenate(ts)
        if len(t_all) == 0:
            raise MidSurfError(f"{model.name}: the sides of group {k} {groups[k]} do not oppose anywhere")
        ncomp = [_face_components(model, a), _face_components(model, b)]
        if abs(cov[0] - cov[1]) <= config.coverage_tie:
            side = 0 if ncomp[0] <= ncomp[1] else 1
        else:
            side = 0 if cov[0] > cov[1] else 1
        choice.append((side, cov[side], cov[1 - side], float(np.median(t_all)), masks, float(np.percentile(t_all, 5))))

    t_min = min(c[5] for c in choice)
    mesh_faces = [f for (a, b), c in zip(groups, choice) for f in (a, b)[c[0]]]
    if config.element_size is not None:
        h = float(config.element_size)
    else:
        h = config.size_per_thickness * t_min
    mesh_area = float(model.area[mesh_faces].sum())
    h = max(h, math.sqrt(2.31 * mesh_area / int(config.max_elements)))

    # 2-3. remesh chosen sides, project, trim
    lap("rays_setup_and_side_choice")
    gm = _Gmsh(model, mesh_faces, h)
    lap("gmsh_mesh")
    try:
        pieces, infos = [], []
        gm.unmeshed = []
        for k, ((a, b), (side, cov, cov_o, t_med, masks, _)) in enumerate(zip(groups, choice)):
            own, other = masks[side], masks[1 - side]
            gp = _group_patch(model, rays, gm, (a, b)[side], own, other, cos_max)
            if gp is None:
                raise MidSurfError(f"{model.name}: group {k}: no mesh triangle of the chosen side sees the other side")
            p, n, tris, t_node, ok, hit_faces = gp
            a_s = alpha if side == 0 else 1.0 - alpha
            mid = p - (a_s * t_node)[:, None] * n
            keep = ok[tris].all(axis=1)
            tris = tris[keep]
            if side == 1:  # wind every patch with its normal towards side A
                tris = tris[:, [0, 2, 1]]
                n = -n
            if len(tris) == 0:
                raise MidSurfError(f"{model.name}: group {k}: the sides do not oppose over any mesh triangle")
            tt = t_node[tris]
            spread = tt.max(1) - tt.min(1)
            thick = np.where(spread <= 0.1 * tt.mean(1), tt.mean(1), np.median(tt, axis=1))
            faces = frozenset((a + b))
            comps = _components(tris, len(mid))
            n_p = 0
            for c in np.unique(comps):
                sel = comps == c
                used, inv = np.unique(tris[sel], return_inverse=True)
                if len(used) < 3:
                    continue
                pieces.append(
                    _Piece(k, mid[used], n[used], inv.reshape(-1, 3), thick[sel], t_node[used], faces)
                )
                n_p += 1
            infos.append(GroupInfo(side, cov, cov_o, float(np.median(thick)), int(len(tris)), n_p))
        unmeshed = tuple(gm.unmeshed)
    finally:
        gm.close()

    lap("project_and_trim")
    # 4. join, 5. gaps
    nodes = np.concatenate([pc.nodes for pc in pieces])
    normals = np.concatenate([pc.normals for pc in pieces])
    off = np.cumsum([0] + [len(pc.nodes) for pc in pieces])
    tris = np.concatenate([pc.tris + o for pc, o in zip(pieces, off)])
    thick = np.concatenate([pc.thick for pc in pieces])
    tri_piece = np.concatenate([np.full(len(pc.tris), i) for i, pc in enumerate(pieces)])
    node_piece = np.concatenate([np.full(len(pc.nodes), i) for i, pc in enumerate(pieces)])
    piece_t = np.array([np.median(pc.thick) for pc in pieces])
    pairs = _junction_candidates(model, groups, pieces)
    if join:
        nodes = _extend(nodes, normals, tris, tri_piece, node_piece, piece_t, pairs, config, h)
        nodes, tris, tri_piece, thick = _weld_and_stitch(nodes, tris, tri_piece, thick, config.weld_tol * t_min)
        tris, tri_piece, thick = _bridge(nodes, tris, tri_piece, thick, pieces, piece_t, pairs, config)
    lap("join")
    junctions = _junction_gaps(nodes, tris, tri_piece, pieces, piece_t, pairs, config, h)
    gaps = tuple(g for g in junctions if not g.connected or g.size > config.gap_tol * g.thickness)
    nodes, tris = _compact(nodes, tris)
    group_id = np.array([pieces[p].group for p in tri_piece], dtype=np.int64)
    n_comp = int(connected_components(_node_graph(tris, len(nodes)), directed=False)[0])
    lap("gaps")
    timings["total"] = sum(timings.values())
    return ShellModel(
        nodes=_ro(nodes),
        triangles=_ro(tris),
        thickness=_ro(thick.astype(float)),
        group_id=_ro(group_id),
        gaps=gaps,
        junctions=tuple(junctions),
        n_components=n_comp,
        alpha=alpha,
        config=config,
        joined=bool(join),
        groups=groups,
        group_info=tuple(infos),
        skipped=skipped,
        unmeshed_faces=unmeshed,
        element_size=float(h),
        timings=timings,
    )


def _group_patch(model, rays, gm, side_faces, own, other, cos_max):
    """Nodes, outward normals, triangles of one side's gmsh mesh, and what each node sees."""
    tag_index: dict[int, int] = {}
    pts, nsum, tris_all = [], [], []
    for f in side_faces:
        ntags, xyz, nrm, tris = gm.face_mesh(f)
        if len(tris) == 0:
            gm.unmeshed.append(int(f))
            continue
        # orient the surface normals outward with the model's outward-wound tessellation
        sel = rays.face_id == f
        cent = rays.v[rays.f[sel]].mean(axis=1)
        _, near = cKDTree(cent).query(xyz)
        sign = np.sign(np.einsum("ij,ij->i", nrm, rays.tri_normal[sel][near]).sum()) or 1.0
        nrm = sign * nrm
        local = np.empty(len(ntags), dtype=np.int64)
        for i, tg in enumerate(ntags):
            j = tag_index.get(int(tg))
            if j is None:
                j = len(pts)
                tag_index[int(tg)] = j
                pts.append(xyz[i])
                nsum.append(np.zeros(3))
            nsum[j] = nsum[j] + nrm[i]
            local[i] = j
        pos = {int(tg): i for i, tg in enumerate(ntags)}
        t_loc = np.array([[local[pos[int(x)]] for x in row] for row in tris], dtype=np.int64).reshape(-1, 3)
        # wind outward
        P = np.asarray(pts)
        cr = np.cross(P[t_loc[:, 1]] - P[t_loc[:, 0]], P[t_loc[:, 2]] - P[t_loc[:, 0]])
        nn = np.asarray(nsum)[t_loc].sum(axis=1)
        flip = np.einsum("ij,ij->i", cr, nn) < 0
        t_loc[flip] = t_loc[flip][:, [0, 2, 1]]
        tris_all.append(t_loc)
    if not tris_all:
        return None
    p = np.asarray(pts)
    n = np.asarray(nsum)
    n /= np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]
    tris = np.concatenate(tris_all)
    ok, dist, fid, prim = _see(rays, model, p, n, own, other, cos_max)
    if not ok.all():
        # a node on an edge of its face can shoot exactly through an edge of the other
        # side (a flange meeting a bend at the tangent line); retry from just inside
        centre = np.zeros_like(p)
        count = np.zeros(len(p))
        tc = p[tris].mean(axis=1)
        for c in range(3):
            np.add.at(centre, tris[:, c], tc)
            np.add.at(count, tris[:, c], 1)
        bad = np.flatnonzero(~ok & (count > 0))
        if len(bad):
            inward = centre[bad] / count[bad, None] - p[bad]
            o2 = p[bad] + 1e-3 * inward
            ok2, dist2, fid2, _ = _see(rays, model, o2, n[bad], own, other, cos_max)
            ok[bad[ok2]] = True
            dist[bad[ok2]] = dist2[ok2] + np.einsum("ij,ij->i", o2[ok2] - p[bad[ok2]], -n[bad[ok2]])
            fid[bad[ok2]] = fid2[ok2]
    dist = _refine_distance(model, gm, p, -n, dist, fid, ok, rays)
    ok &= np.isfinite(dist) & (dist > 0)
    t = np.where(ok, dist, 0.0)
    hit = set(np.unique(fid[ok]).tolist())
    p, n, tris, t, ok = _clip_to_opposition(model, rays, gm, p, n, tris, t, ok, own, other, cos_max)
    return p, n, tris, t, ok, hit


def _clip_to_opposition(model, rays, gm, p, n, tris, t, ok, own, other, cos_max, steps: int = 8, snap: float = 0.15):
    """Cut triangles that straddle the trim line instead of dropping them.

    On every mesh edge from a node that sees the other side to one that does not, the
    crossing is found by bisection with rays (``steps`` halvings, from interpolated
    points and normals); crossings closer than ``snap`` (fraction of the edge) to the
    seeing node are snapped onto it. Each straddling triangle is then clipped to its
    seeing part (a triangle or a quadrilateral split in two), sharing the crossing nodes
    with its neighbours, so the patch boundary follows the trim line within
    ``2**-steps`` of an element instead of a staircase of whole triangles.
    """
    cnt = ok[tris].sum(axis=1)
    partial = np.flatnonzero((cnt > 0) & (cnt < 3))
    if len(partial) == 0:
        return p, n, tris, t, ok
    e = np.concatenate([tris[partial][:, [0, 1]], tris[partial][:, [1, 2]], tris[partial][:, [2, 0]]])
    e = e[ok[e[:, 0]] != ok[e[:, 1]]]
    e = np.where(ok[e[:, 0]][:, None], e, e[:, ::-1])  # (seeing, blind)
    e = np.unique(e, axis=0)
    v, w = e[:, 0], e[:, 1]
    lo = np.zeros(len(e))
    hi = np.ones(len(e))
    t_lo = t[v].copy()
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        q = (1 - mid)[:, None] * p[v] + mid[:, None] * p[w]
        nq = (1 - mid)[:, None] * n[v] + mid[:, None] * n[w]
        nq /= np.maximum(np.linalg.norm(nq, axis=1), 1e-300)[:, None]
        sees, dist, _, _ = _see(rays, model, q, nq, own, other, cos_max)
        sees &= np.isfinite(dist)
        lo = np.where(sees, mid, lo)
        hi = np.where(sees, hi, mid)
        t_lo = np.where(sees, dist, t_lo)
    snapped = lo < snap
    new = np.flatnonzero(~snapped)
    q = (1 - lo[new])[:, None] * p[v[new]] + lo[new][:, None] * p[w[new]]
    nq = (1 - lo[new])[:, None] * n[v[new]] + lo[new][:, None] * n[w[new]]
    nq /= np.maximum(np.linalg.norm(nq, axis=1), 1e-300)[:, None]
    base = len(p)
    cross = {}
    for k, (a, b) in enumerate(e):
        cross[(int(a), int(b))] = int(a) if snapped[k] else None
    for r, k in enumerate(new):
        cross[(int(e[k, 0]), int(e[k, 1]))] = base + r
    p = np.concatenate([p, q])
    n = np.concatenate([n, nq])
    t = np.concatenate([t, t_lo[new]])
    ok = np.concatenate([ok, np.ones(len(new), bool)])
    out = []
    for tri in tris[partial]:
        poly = []
        for u, x in ((tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0])):
            u, x = int(u), int(x)
            if ok[u]:
                poly.append(u)
            if ok[u] != ok[x]:
                poly.append(cross[(u, x)] if ok[u] else cross[(x, u)])
        clean = [a for k, a in enumerate(poly) if a != poly[k - 1]] if len(poly) > 1 else poly
        for k in range(1, len(clean) - 1):
            out.append((clean[0], clean[k], clean[k + 1]))
    keep = np.setdiff1d(np.arange(len(tris)), partial)
    tris = np.concatenate([tris[keep], np.array(out, dtype=np.int64).reshape(-1, 3)])
    tris = tris[(tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2])]
    return p, n, tris, t, ok


def _refine_distance(model, gm, o, d, dist, fid, ok, rays):
    """Hit distances on the exact surface for curved hit faces (tangent-plane step)."""
    dist = dist.copy()
    for f in np.unique(fid[ok]):
        if model.surface_type[f] == 0:  # planar: the tessellation is exact
            continue
        sel = np.flatnonzero(ok & (fid == f))
        q = o[sel] + dist[sel, None] * d[sel]
        try:
            qs, m = gm.closest(int(f), q)
        except Exception:
            continue
        den = np.einsum("ij,ij->i", d[sel], m)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.einsum("ij,ij->i", qs - o[sel], m) / den
        good = np.isfinite(t) & (np.abs(t - dist[sel]) < 4 * rays.deflection + 1e-9 * model.diag)
        dist[sel[good]] = t[good]
    return dist


def _node_graph(tris: np.ndarray, n: int):
    r = np.concatenate([tris[:, 0], tris[:, 1], tris[:, 2]])
    c = np.concatenate([tris[:, 1], tris[:, 2], tris[:, 0]])
    return coo_matrix((np.ones(len(r)), (r, c)), shape=(n, n))


def _components(tris: np.ndarray, n: int) -> np.ndarray:
    """Connected-component label of each triangle (through shared nodes)."""
    _, lab = connected_components(_node_graph(tris, n), directed=False)
    return lab[tris[:, 0]]


def _boundary_edges(tris: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Edges used by exactly one triangle ``[b, 2]`` (as wound) and that triangle's index."""
    e = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    owner = np.tile(np.arange(len(tris)), 3)
    lo, hi = e.min(axis=1), e.max(axis=1)
    key = lo * (int(e.max(initial=0)) + 1) + hi
    _, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
    sel = cnt[inv.reshape(-1)] == 1
    return e[sel], owner[sel]


def _first_unique_rows(a: np.ndarray) -> np.ndarray:
    """Sorted indices of the first occurrence of each distinct row of an int array."""
    if len(a) == 0:
        return np.zeros(0, dtype=np.int64)
    order = np.lexsort(a.T[::-1])
    sa = a[order]
    new = np.ones(len(a), dtype=bool)
    new[1:] = np.any(sa[1:] != sa[:-1], axis=1)
    # first occurrence in the original order within each run of equal rows
    run = np.cumsum(new) - 1
    first = np.full(run[-1] + 1, len(a))
    np.minimum.at(first, run, order)
    return np.sort(first)


# --------------------------------------------------------------------------- joining


def _junction_candidates(model, groups, pieces) -> set:
    """Pairs of pieces whose solid faces are adjacent (directly or via a lateral face)."""
    grouped = {f for a, b in groups for f in (*a, *b)}
    nbr: dict[int, set] = defaultdict(set)
    for i, j in np.asarray(model.adj_edges).reshape(-1, 2):
        nbr[int(i)].add(int(j))
        nbr[int(j)].add(int(i))
    reach: list[set] = []
    for pc in pieces:
        r = set(pc.faces)
        for f in pc.faces:
            r |= nbr[f]
            for g in nbr[f]:
                if g not in grouped:  # through a lateral face
                    r |= nbr[g]
        reach.append(r)
    n = len(pieces)
    direct = np.zeros((n, n), dtype=bool)
    lateral = np.zeros((n, n), dtype=bool)
    for i in range(n):
        near = set(pieces[i].faces)
        for f in pieces[i].faces:
            near |= nbr[f]
        for j in range(n):
            if j != i and near & pieces[j].faces:
                direct[i, j] = True
            elif j != i and reach[i] & pieces[j].faces:
                lateral[i, j] = True
    # through a lateral face only when no third piece already links the two directly
    two_step = (direct.astype(int) @ direct.astype(int)) > 0
    pair = direct | (lateral & ~two_step)
    return {(i, j) for i in range(n) for j in range(i + 1, n) if pair[i, j] or pair[j, i]}


def _edge_directions(nodes, tris, be, owner):
    """Outward in-surface unit direction of each boundary edge and its midpoint."""
    a, b = nodes[be[:, 0]], nodes[be[:, 1]]
    t = tris[owner]
    third = np.where(
        (t[:, 0] != be[:, 0]) & (t[:, 0] != be[:, 1]), t[:, 0], np.where((t[:, 1] != be[:, 0]) & (t[:, 1] != be[:, 1]), t[:, 1], t[:, 2])
    )
    c = nodes[third]
    nt = np.cross(nodes[t[:, 1]] - nodes[t[:, 0]], nodes[t[:, 2]] - nodes[t[:, 0]])
    d = np.cross(b - a, nt)
    d /= np.maximum(np.linalg.norm(d, axis=1), 1e-300)[:, None]
    m = 0.5 * (a + b)
    flip = np.einsum("ij,ij->i", d, m - c) < 0
    d[flip] = -d[flip]
    return d, m


def _extend(nodes, normals, tris, tri_piece, node_piece, piece_t, pairs, config, h):
    """Move boundary nodes of each piece onto the neighbouring pieces' surfaces."""
    nodes = nodes.copy()
    if not pairs:
        return nodes
    partners: dict[int, set] = defaultdict(set)
    for i, j in pairs:
        partners[i].add(j)
        partners[j].add(i)
    be, owner = _boundary_edges(tris)
    d, m = _edge_directions(nodes, tris, be, owner)
    # planes of a neighbour are taken at its boundary nodes: a tangent neighbour (a bend
    # after a flange) is parallel there and is left to welding
    trees = {}
    bpiece = tri_piece[owner]
    for p in partners:
        idx = np.unique(be[bpiece == p])
        if len(idx):
            trees[p] = (cKDTree(nodes[idx]), idx)
    weld = config.weld_tol * float(np.min(piece_t))
    sin_min = math.sin(math.radians(config.min_join_angle_deg))
    # per boundary edge: the plane (piece, point, normal) it extends to, found for all
    # edges of a piece against one neighbour at a time; the nearest plane wins
    node_planes: dict[int, list] = defaultdict(list)
    for p in np.unique(bpiece):
        edges = np.flatnonzero(bpiece == p)
        best_s = np.full(len(edges), np.inf)
        best_q = np.full(len(edges), -1)
        best_pt = np.zeros((len(edges), 3))
        best_n = np.zeros((len(edges), 3))
        me, de = m[edges], d[edges]
        for q in partners.get(int(p), ()):
            if q not in trees:
                continue
            reach = config.join_reach * max(piece_t[p], piece_t[q])
            tree, idx = trees[q]
            dist, j = tree.query(me)
            ok = (dist <= reach + h) & (dist > weld)
            if not ok.any():
                continue
            qpt, qn = nodes[idx[j]], normals[idx[j]]
            sv = np.full(len(edges), np.inf)
            for _ in range(2):  # re-linearise at the landing point once (curved neighbours)
                den = np.einsum("ij,ij->i", de, qn)
                ok &= np.abs(den) >= sin_min
                with np.errstate(divide="ignore", invalid="ignore"):
                    sv = np.where(ok, np.einsum("ij,ij->i", qpt - me, qn) / den, np.inf)
                ok &= np.abs(sv) <= reach
                land = me + np.where(ok, sv, 0.0)[:, None] * de
                dist2, j2 = tree.query(land)
                ok &= dist2 <= reach + h
                qpt, qn = nodes[idx[j2]], normals[idx[j2]]
            better = ok & (np.abs(sv) < np.abs(best_s))
            best_s[better] = sv[better]
            best_q[better] = q
            best_pt[better] = qpt[better]
            best_n[better] = qn[better]
        for k in np.flatnonzero(best_q >= 0):
            e = edges[k]
            for v in be[e]:
                node_planes[int(v)].append((int(best_q[k]), best_pt[k], best_n[k], d[e]))
    moved = nodes.copy()
    for v, planes in node_planes.items():
        # one plane per neighbouring piece and direction (merge near-parallel planes)
        uniq = []
        for q, qpt, qn, de in planes:
            for u in uniq:
                if abs(float(u[2] @ qn)) > math.cos(math.radians(10)):
                    u[3].append(de)
                    break
            else:
                uniq.append([q, qpt, qn, [de]])
        b = nodes[v]
        p = int(node_piece[v])
        reach = config.join_reach * max([piece_t[p]] + [piece_t[u[0]] for u in uniq])
        target = None
        if len(uniq) >= 2:
            nb = normals[v]
            A = np.vstack([nb] + [u[2] for u in uniq])
            rhs = np.array([nb @ b] + [u[2] @ u[1] for u in uniq])
            sol, _, rank, sv = np.linalg.lstsq(A, rhs, rcond=None)
            if rank == 3 and sv[-1] > 0.2 and np.linalg.norm(sol - b) <= math.sqrt(2) * reach + 1e-12:
                target = sol
        if target is None:
            best = None
            for q, qpt, qn, des in uniq:
                dd = np.sum(des, axis=0)
                dd /= max(np.linalg.norm(dd), 1e-300)
                den = float(dd @ qn)
                if abs(den) < sin_min:
                    continue
                s = float((qpt - b) @ qn) / den
                if abs(s) <= reach and (best is None or abs(s) < abs(best)):
                    best = s
                    target = b + s * dd
        if target is not None:
            moved[v] = target
    return moved


def _weld_and_stitch(nodes, tris, tri_piece, thick, tol):
    """Merge nodes within ``tol``; insert boundary nodes into other pieces' boundary edges."""
    for _ in range(3):
        nodes, tris, tri_piece, thick = _weld(nodes, tris, tri_piece, thick, tol)
        nodes, tris, tri_piece, thick, n_split = _stitch(nodes, tris, tri_piece, thick, tol)
        if n_split == 0:
            break
    nodes, tris, tri_piece, thick = _weld(nodes, tris, tri_piece, thick, tol)
    return nodes, tris, tri_piece, thick


def _weld(nodes, tris, tri_piece, thick, tol):
    pairs = cKDTree(nodes).query_pairs(tol, output_type="ndarray")
    if len(pairs):
        g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(nodes), len(nodes)))
        _, lab = connected_components(g, directed=False)
        cnt = np.bincount(lab)
        centre = np.zeros((lab.max() + 1, 3))
        np.add.at(centre, lab, nodes)
        centre /= cnt[:, None]
        multi = cnt[lab] > 1
        nodes = np.where(multi[:, None], centre[lab], nodes)
        # representative: first node of each cluster
        first = np.full(lab.max() + 1, -1)
        for i in range(len(lab) - 1, -1, -1):
            first[lab[i]] = i
        tris = first[lab][tris]
    return _clean(nodes, tris, tri_piece, thick)


def _clean(nodes, tris, tri_piece, thick):
    ok = (tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2])
    p = nodes
    a2 = np.linalg.norm(np.cross(p[tris[:, 1]] - p[tris[:, 0]], p[tris[:, 2]] - p[tris[:, 0]]), axis=1)
    scale = float(np.ptp(nodes, axis=0).max()) if len(nodes) else 1.0
    ok &= a2 > 1e-10 * scale**2
    tris, tri_piece, thick = tris[ok], tri_piece[ok], thick[ok]
    # identical triangles from overlapping pieces: keep one
    first = _first_unique_rows(np.sort(tris, axis=1))
    return nodes, tris[first], tri_piece[first], thick[first]


def _stitch(nodes, tris, tri_piece, thick, tol):
    be, owner = _boundary_edges(tris)
    if len(be) == 0:
        return nodes, tris, tri_piece, thick, 0
    bnodes = np.unique(be)
    node_pieces: dict[int, set] = defaultdict(set)
    for (a, b), o in zip(be, owner):
        node_pieces[int(a)].add(int(tri_piece[o]))
        node_pieces[int(b)].add(int(tri_piece[o]))
    tree = cKDTree(nodes[bnodes])
    a, b = nodes[be[:, 0]], nodes[be[:, 1]]
    mid = 0.5 * (a + b)
    half = 0.5 * np.linalg.norm(b - a, axis=1)
    splits: dict[int, list] = defaultdict(list)
    for e in range(len(be)):
        cand = tree.query_ball_point(mid[e], half[e] + tol)
        if not cand:
            continue
        pe = int(tri_piece[owner[e]])
        ab = b[e] - a[e]
        L2 = float(ab @ ab)
        if L2 <= 0:
            continue
        for ci in cand:
            v = int(bnodes[ci])
            if v == be[e, 0] or v == be[e, 1] or pe in node_pieces[v]:
                continue
            s = float((nodes[v] - a[e]) @ ab) / L2
            if s <= 1e-6 or s >= 1 - 1e-6:
                continue
            if np.linalg.norm(a[e] + s * ab - nodes[v]) > tol:
                continue
            if np.linalg.norm(nodes[v] - a[e]) <= tol or np.linalg.norm(nodes[v] - b[e]) <= tol:
                continue
            splits[e].append((s, v))
    if not splits:
        return nodes, tris, tri_piece, thick, 0
    by_tri: dict[int, list] = defaultdict(list)
    for e, lst in splits.items():
        by_tri[int(owner[e])].append(e)
    new_t, new_p, new_th = [], [], []
    drop = np.zeros(len(tris), bool)
    for t_idx, edges in by_tri.items():
        # split one edge per triangle per pass (others are handled in the next pass)
        e = edges[0]
        va, vb = int(be[e, 0]), int(be[e, 1])
        tri = tris[t_idx]
        vc = int([x for x in tri if x != va and x != vb][0])
        chain = [va] + [v for _, v in sorted(splits[e])] + [vb]
        # keep the winding of the original triangle (va -> vb is its wound edge order)
        for u, w in zip(chain[:-1], chain[1:]):
            new_t.append((u, w, vc))
            new_p.append(tri_piece[t_idx])
            new_th.append(thick[t_idx])
        drop[t_idx] = True
    tris = np.concatenate([tris[~drop], np.array(new_t, dtype=np.int64).reshape(-1, 3)])
    tri_piece = np.concatenate([tri_piece[~drop], np.array(new_p, dtype=tri_piece.dtype)])
    thick = np.concatenate([thick[~drop], np.array(new_th, dtype=float)])
    return nodes, tris, tri_piece, thick, len(by_tri)


def _bridge(nodes, tris, tri_piece, thick, pieces, piece_t, pairs, config):
    """Close junctions between parallel, offset pieces with a strip of triangles.

    Walls that continue with an offset (a joggle, a stepped plate made of separate
    walls) have parallel mid-surfaces that no extension can reach. When two junction
    pieces still share no node, the parts of their boundaries that face each other
    (nodes within ``1.25 * d + weld_tol * t`` of the other boundary, ``d`` the smallest
    distance, and ``d <= join_reach * t``) are zipped into a ruled strip. The strip's
    elements carry the smaller of the two thicknesses.
    """
    if not pairs:
        return tris, tri_piece, thick
    new_t, new_p, new_th = [], [], []
    be, owner = _boundary_edges(tris)
    ep = tri_piece[owner]
    piece_nodes = [set(np.unique(tris[tri_piece == p]).tolist()) for p in range(len(pieces))]
    for i, j in sorted(pairs):
        if piece_nodes[i] & piece_nodes[j]:
            continue
        ei, ej = be[ep == i], be[ep == j]
        if len(ei) == 0 or len(ej) == 0:
            continue
        t = float(min(piece_t[i], piece_t[j]))
        d = min(_boundary_distance(nodes, ei, ej), _boundary_distance(nodes, ej, ei))
        if not (d <= config.join_reach * max(piece_t[i], piece_t[j])):
            continue
        lim = 1.25 * d + config.weld_tol * t
        ci = _facing_chain(nodes, ei, ej, lim)
        cj = _facing_chain(nodes, ej, ei, lim)
        if ci is None or cj is None:
            continue
        strip = _zip_chains(nodes, ci, cj)
        if not strip:
            continue
        new_t += strip
        new_p += [i] * len(strip)
        new_th += [t] * len(strip)
        used = {v for tri in strip for v in tri}
        piece_nodes[i] |= used
        piece_nodes[j] |= used
    if not new_t:
        return tris, tri_piece, thick
    tris = np.concatenate([tris, np.array(new_t, dtype=np.int64)])
    tri_piece = np.concatenate([tri_piece, np.array(new_p, dtype=tri_piece.dtype)])
    thick = np.concatenate([thick, np.array(new_th, dtype=float)])
    _, tris, tri_piece, thick = _clean(nodes, tris, tri_piece, thick)
    return tris, tri_piece, thick


def _facing_chain(nodes, e1, e2, lim):
    """Longest chain of boundary edges ``e1`` whose two nodes lie within ``lim`` of ``e2``."""
    near = {}
    for v in np.unique(e1):
        near[int(v)] = _boundary_distance(nodes, np.array([[v, v]]), e2) <= lim
    sel = [tuple(map(int, e)) for e in e1 if near[int(e[0])] and near[int(e[1])]]
    if not sel:
        return None
    nbr: dict[int, list] = defaultdict(list)
    for a, b in sel:
        nbr[a].append(b)
        nbr[b].append(a)
    seen, best = set(), None
    for start in nbr:
        if start in seen:
            continue
        # walk a component; start from an end (degree 1) when there is one
        comp, stack = [], [start]
        while stack:
            v = stack.pop()
            if v in seen:
                continue
            seen.add(v)
            comp.append(v)
            stack += nbr[v]
        ends = [v for v in comp if len(nbr[v]) == 1]
        v = ends[0] if ends else comp[0]
        chain, prev = [v], None
        while True:
            nxt = [w for w in nbr[v] if w != prev and w not in chain]
            if not nxt:
                break
            prev, v = v, nxt[0]
            chain.append(v)
        if len(chain) >= 2 and (best is None or len(chain) > len(best)):
            best = chain
    return best


def _zip_chains(nodes, ci, cj):
    """Triangles of a ruled strip between two polylines (advancing-front zipper)."""
    pi, pj = nodes[ci], nodes[cj]
    # arc-length parameter of chain i; chain j projected onto it
    seg = np.linalg.norm(np.diff(pi, axis=0), axis=1)
    si = np.concatenate([[0.0], np.cumsum(seg)])
    sj = np.empty(len(cj))
    for k, x in enumerate(pj):
        a, b = pi[:-1], pi[1:]
        ab = b - a
        u = np.clip(np.einsum("ij,ij->i", x - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0, 1)
        dist = np.linalg.norm(a + u[:, None] * ab - x, axis=1)
        m = int(np.argmin(dist))
        sj[k] = si[m] + u[m] * seg[m]
    if sj[0] > sj[-1]:
        cj, sj = cj[::-1], sj[::-1]
    if np.any(np.diff(sj) < -1e-9):
        return []
    out = []
    a, b = 0, 0
    while a < len(ci) - 1 or b < len(cj) - 1:
        adv_i = b == len(cj) - 1 or (a < len(ci) - 1 and si[a + 1] <= sj[b + 1])
        if adv_i:
            out.append((ci[a], ci[a + 1], cj[b]))
            a += 1
        else:
            out.append((ci[a], cj[b + 1], cj[b]))
            b += 1
    return out


# ------------------------------------------------------------------------------ gaps


def _junction_gaps(nodes, tris, tri_piece, pieces, piece_t, pairs, config, h):
    """Smallest boundary-to-boundary distance of each junction (0 when nodes are shared)."""
    out = []
    if not pairs:
        return out
    be, owner = _boundary_edges(tris)
    ep = tri_piece[owner]
    piece_nodes = {}
    for p in range(len(pieces)):
        piece_nodes[p] = set(np.unique(tris[tri_piece == p]).tolist())
    for i, j in sorted(pairs):
        t = float(max(piece_t[i], piece_t[j]))
        reach = config.join_reach * t + h
        connected = bool(piece_nodes[i] & piece_nodes[j])
        if connected:
            gap = 0.0
        else:
            gap = min(_boundary_distance(nodes, be[ep == i], be[ep == j]), _boundary_distance(nodes, be[ep == j], be[ep == i]))
        if gap > 2 * reach:  # not close in space: no junction between these pieces
            continue
        out.append(Gap(pieces[i].group, pieces[j].group, float(gap), t, connected))
    return out


def _boundary_distance(nodes, e1, e2) -> float:
    """Smallest distance from the nodes of edges ``e1`` to the segments ``e2``."""
    if len(e1) == 0 or len(e2) == 0:
        return math.inf
    pts = nodes[np.unique(e1)]
    a, b = nodes[e2[:, 0]], nodes[e2[:, 1]]
    best = math.inf
    mid = 0.5 * (a + b)
    tree = cKDTree(mid)
    k = min(8, len(e2))
    _, idx = tree.query(pts, k=k)
    idx = np.asarray(idx).reshape(len(pts), -1)
    for c in range(idx.shape[1]):
        aa, bb = a[idx[:, c]], b[idx[:, c]]
        ab = bb - aa
        s = np.clip(np.einsum("ij,ij->i", pts - aa, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0, 1)
        dist = np.linalg.norm(aa + s[:, None] * ab - pts, axis=1)
        best = min(best, float(dist.min()))
    return best
