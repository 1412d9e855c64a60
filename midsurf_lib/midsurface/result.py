"""The shell model a build returns, its junction report and its exports (VTU, Abaqus, Nastran).

Exports are atomic (temporary file in the same folder, then ``os.replace``) and are
checked by reading them back with meshio in the tests.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from midsurf_lib.errors import MidSurfError
from midsurf_lib.midsurface.config import MidSurfaceConfig

__all__ = ["Gap", "GroupInfo", "ShellModel", "thickness_classes", "cluster_thickness"]


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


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

    ``side`` is 0 when side A was meshed, 1 for side B (-1: none); ``coverage`` the
    fraction of the meshed side's area that sees the other side; ``thickness`` the
    median thickness; ``n_triangles`` and ``n_pieces`` describe the trimmed patch before
    joining; ``status`` is ``"ok"`` or why the group gave no surface (its sides never
    oppose, for instance a wrong pairing): such a group is skipped, not an error,
    unless no group gives a surface.
    """

    side: int
    coverage: float
    coverage_other: float
    thickness: float
    n_triangles: int
    n_pieces: int
    status: str = "ok"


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
    def failed_groups(self) -> tuple:
        """``(group index, reason)`` of the groups that gave no surface."""
        return tuple((k, i.status) for k, i in enumerate(self.group_info) if i.status != "ok")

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
            if info.status != "ok":
                lines.append(f"  group {k}: NO SURFACE ({info.status})")
                continue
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

    def to_inp(self, path: str | os.PathLike, n_modes: int | None = 12) -> Path:
        """Write an Abaqus input file, atomically.

        S3 elements, one ELSET ``T<k>`` and one ``*SHELL SECTION`` per thickness class
        (thickness rounded to ``config.thickness_tol``; 5 integration points), an elastic
        material with density, and, when ``n_modes`` is given, a ``*FREQUENCY`` step for
        the free-free modes. Node ``i`` and triangle ``e`` of this model are node
        ``i + 1`` and element ``e + 1`` of the file (unused nodes dropped first).
        """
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
        if n_modes:
            out += ["*STEP, NAME=MODES", "*FREQUENCY, EIGENSOLVER=LANCZOS", f"{int(n_modes)},", "*END STEP"]
        text = "\n".join(out) + "\n"
        return _atomic(path, lambda tmp: Path(tmp).write_text(text))

    def to_bdf(self, path: str | os.PathLike, n_modes: int | None = 12) -> Path:
        """Write a Nastran input file, atomically.

        Large-field ``GRID*`` nodes, ``CTRIA3`` elements carrying the ``PSHELL`` id of
        their thickness class (one ``PSHELL`` per class, thickness rounded to
        ``config.thickness_tol``), one ``MAT1``; with ``n_modes`` a ``SOL 103`` deck
        (``METHOD`` and ``EIGRL`` for that many modes), else bulk data only. Node and
        element ids are 1-based indices of this model (unused nodes dropped first).
        """
        nodes, tris = _compact(self.nodes, self.triangles)
        cls, values = thickness_classes(self.thickness, self.config.thickness_tol)
        c = self.config
        out = ["$ MidSurf Kit mid-surface shell model (units mm N s)"]
        if n_modes:
            out += ["SOL 103", "CEND", "METHOD = 1", "BEGIN BULK", f"EIGRL   1                       {int(n_modes):<8d}"]
        else:
            out += ["BEGIN BULK"]
        out.append(f"MAT1    1       {_f8(c.youngs_modulus)}        {_f8(c.poisson_ratio)}{_f8(c.density)}")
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


def cluster_thickness(thickness: np.ndarray, weights: np.ndarray, tol: float, rel_tol: float = 0.04,
                      max_classes: int = 20) -> np.ndarray:
    """Element thicknesses merged into a few classes: tapered walls get bands.

    The thicknesses, rounded to ``tol``, are swept in increasing order and a new class
    starts where one exceeds the class's smallest by more than ``rel_tol``; each class
    takes the ``weights``-weighted mean (the element areas: ``t * A`` of every class is
    kept), rounded to ``tol``. While there are more than ``max_classes`` classes,
    ``rel_tol`` grows by half.

    >>> cluster_thickness(np.array([2.0, 2.02, 2.05, 4.0]), np.ones(4), 0.01).tolist()
    [2.02, 2.02, 2.02, 4.0]
    >>> len(set(cluster_thickness(np.linspace(1, 3, 400), np.ones(400), 0.01, max_classes=8))) <= 8
    True
    """
    t = np.asarray(thickness, float)
    if t.size == 0:
        return t.copy()
    w = np.asarray(weights, float)
    rounded = np.round(np.round(t / tol) * tol, 12)
    values, inv = np.unique(rounded, return_inverse=True)
    inv = inv.reshape(-1)
    vw = np.bincount(inv, weights=w, minlength=len(values))
    r = float(rel_tol)
    while True:
        cls = np.zeros(len(values), np.int64)
        start = values[0]
        for i, v in enumerate(values[1:], 1):
            if v > start * (1.0 + r) + 1e-12:
                cls[i], start = cls[i - 1] + 1, v
            else:
                cls[i] = cls[i - 1]
        if cls[-1] + 1 <= max(int(max_classes), 1):
            break
        r *= 1.5
    tw = np.bincount(cls, weights=vw * values)
    ws = np.bincount(cls, weights=vw)
    rep = np.where(ws > 0, tw / np.maximum(ws, 1e-300), np.bincount(cls, weights=values) / np.bincount(cls))
    return np.round(np.round(rep / tol) * tol, 12)[cls[inv]]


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
    from midsurf_lib.io import write_with  # refuses special files, keeps the umask

    return write_with(path, lambda tmp: write(str(tmp)), suffix=Path(path).suffix)


def _compact(nodes: np.ndarray, tris: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    used, inv = np.unique(tris, return_inverse=True)
    return np.asarray(nodes[used], dtype=float), inv.reshape(-1, 3).astype(np.int64)
