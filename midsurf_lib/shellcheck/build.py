"""The shell of a grouping: default element size and the joined mid-surface.

``h = clip(L / 80, t, 4 t)`` from the dominant wall thickness ``t`` and the bounding-box
diagonal ``L`` (:func:`default_element_size`), with a budget of
:data:`DEFAULT_MAX_ELEMENTS` triangles on top; :func:`build_shell` calls
:func:`midsurf_lib.midsurface.build_midsurface` with them.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from midsurf_lib.errors import MidSurfError

__all__ = ["DEFAULT_MAX_ELEMENTS", "default_element_size", "build_shell", "group_runs", "ReadShell", "read_shell"]

#: Default triangle budget of ``midsurf midsurface`` (the builder coarsens h to meet it).
DEFAULT_MAX_ELEMENTS = 15_000


def _group_thickness(model, comp) -> float | None:
    """Area-weighted median distance between the sides of the groups (centroid distances)."""
    vals, w = [], []
    for a, b in comp.groups:
        ca = np.average(model.centroid[list(a)], axis=0, weights=model.area[list(a)])
        nb = model.sample_points[list(b)].reshape(-1, 3)
        d = np.min(np.linalg.norm(nb - ca, axis=1))
        vals.append(d)
        w.append(float(model.area[list(a)].sum()))
    if not vals:
        return None
    order = np.argsort(vals)
    cw = np.cumsum(np.asarray(w)[order])
    return float(np.asarray(vals)[order][np.searchsorted(cw, 0.5 * cw[-1])])


def default_element_size(thickness_mm: float, diagonal_mm: float) -> float:
    """Default shell element size [mm]: ``clip(diagonal / 80, t, 4 t)``.

    >>> default_element_size(2.0, 172.7)
    2.15875
    >>> default_element_size(0.8, 1000.0)
    3.2
    """
    t = float(thickness_mm)
    if not (math.isfinite(t) and t > 0):
        raise MidSurfError(f"element size: thickness must be positive, got {thickness_mm!r}")
    return float(min(max(float(diagonal_mm) / 80.0, t), 4.0 * t))


def build_shell(model, comp, mesh_size: float | None = None, thickness_mm: float | None = None,
                max_elements: int = DEFAULT_MAX_ELEMENTS, config=None):
    """Joined mid-surface of ``comp`` with the default (or given) element size.

    ``thickness_mm`` sets the default size (``None``: the dominant wall thickness of the
    part, else the groups' median side distance). A shell over ``max_elements``
    triangles is built again with ``h`` scaled by ``1.05 sqrt(n / max_elements)`` (at
    most twice), so the budget holds. Returns the
    :class:`~midsurf_lib.midsurface.ShellModel`.
    """
    import dataclasses

    from midsurf_lib.midsurface import MidSurfaceConfig, build_midsurface

    if not comp.groups:
        raise MidSurfError(f"{model.name}: no face groups to build a mid-surface from"
                           + (f" ({len(comp.non_bipartite)} non-bipartite component(s))" if comp.non_bipartite else ""))
    if mesh_size is None:
        t = thickness_mm if thickness_mm else _group_thickness(model, comp)
        mesh_size = default_element_size(t, float(model.diag)) if t else None
    base = config or MidSurfaceConfig()
    cfg = dataclasses.replace(base, element_size=mesh_size, max_elements=int(max_elements))
    shell = build_midsurface(model, comp, config=cfg)
    for _ in range(2):  # the builder's estimate misses small faces and fillets: hold the budget
        if shell.n_triangles <= int(max_elements):
            break
        h = shell.element_size * math.sqrt(shell.n_triangles / int(max_elements)) * 1.05
        shell = build_midsurface(model, comp, config=dataclasses.replace(cfg, element_size=h))
    return shell


def group_runs(group_id) -> list:
    """Run-length form ``[[group, count], ...]`` of the per-triangle group ids (the shell's
    triangles come group piece by group piece, so the list is short; the report keeps it
    for ``midsurf modal --from-json``).

    >>> group_runs([0, 0, 1, 1, 1, 0])
    [[0, 2], [1, 3], [0, 1]]
    """
    g = np.asarray(group_id, dtype=np.int64)
    if g.size == 0:
        return []
    cut = np.flatnonzero(np.diff(g)) + 1
    starts = np.concatenate([[0], cut])
    counts = np.diff(np.concatenate([starts, [g.size]]))
    return [[int(g[a]), int(c)] for a, c in zip(starts, counts)]


@dataclass(frozen=True)
class ReadShell:
    """A shell read back from the files ``midsurf midsurface`` wrote (mesh and report).

    Attributes
    ----------
    nodes, triangles, thickness, group_id : arrays
        As in :class:`~midsurf_lib.midsurface.ShellModel`.
    n_components : int
        From the report.
    """

    nodes: np.ndarray
    triangles: np.ndarray
    thickness: np.ndarray
    group_id: np.ndarray
    n_components: int


def _read_inp(path: Path):
    """Nodes, triangles and thickness of an ``.inp`` file written by ``ShellModel.to_inp``."""
    nodes, elems, sect, block, eset = [], [], {}, None, None
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("*"):
            head = [x.strip().upper() for x in line.split(",")]
            block, eset = head[0], next((x.split("=")[1] for x in head if x.startswith("ELSET=")), None)
            continue
        vals = [x.strip() for x in line.split(",") if x.strip()]
        if block == "*NODE":
            nodes.append([float(v) for v in vals[1:4]])
        elif block == "*ELEMENT":
            elems.append((int(vals[0]), [int(v) - 1 for v in vals[1:4]], eset))
        elif block == "*SHELL SECTION":
            sect[eset] = float(vals[0])
    elems.sort()
    if not nodes or not elems or any(e[2] not in sect for e in elems):
        raise ValueError("not a shell deck written by midsurf midsurface (nodes, S3 elements, shell sections)")
    return (np.array(nodes, float), np.array([e[1] for e in elems], np.int64),
            np.array([sect[e[2]] for e in elems], float))  # fmt: skip


def read_shell(json_path, step=None, model=None) -> tuple[ReadShell, dict]:
    """The shell and report of a ``midsurf midsurface`` run, read from its JSON report and
    the mesh file it names (``.vtu`` or ``.inp``), checked against the part.

    Raises
    ------
    MidSurfError
        When the report is missing or not a ``midsurface`` report, belongs to another part
        (name or face count), or its mesh file is missing, unreadable or does not match.
    """
    jp = Path(json_path)
    if not jp.is_file():
        raise MidSurfError(f"{jp}: midsurface report not found")
    try:
        rep = json.loads(jp.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise MidSurfError(f"{jp}: not valid JSON ({exc})") from None
    if not isinstance(rep, dict) or "mesh_file" not in rep or "group_runs" not in rep:
        raise MidSurfError(f"{jp}: not a report of `midsurf midsurface` (no mesh_file / group_runs; re-run midsurface)")
    if model is not None and (rep.get("model") != model.name or rep.get("n_faces") != model.n_faces):
        raise MidSurfError(f"{jp}: report of {rep.get('model')} ({rep.get('n_faces')} faces), not of {model.name} "
                           f"({model.n_faces} faces)")  # fmt: skip
    mesh = Path(rep["mesh_file"])
    if not mesh.is_absolute() and not mesh.is_file():
        mesh = jp.parent / mesh.name
    if not mesh.is_file():
        raise MidSurfError(f"{jp}: its mesh file {rep['mesh_file']} is missing")
    try:
        if mesh.suffix.lower() == ".vtu":
            import meshio

            m = meshio.read(str(mesh))
            tris = np.asarray(m.cells_dict["triangle"], np.int64)
            nodes, thick = np.asarray(m.points, float), np.asarray(m.cell_data_dict["thickness"]["triangle"], float)
        elif mesh.suffix.lower() == ".inp":
            nodes, tris, thick = _read_inp(mesh)
        else:
            raise ValueError("modal --from-json reads .vtu and .inp meshes (write one with midsurface --out NAME.vtu)")
    except (ValueError, KeyError, IndexError, OSError) as exc:
        raise MidSurfError(f"{mesh}: cannot read the shell mesh ({exc})") from None
    gid = np.repeat([g for g, _ in rep["group_runs"]], [c for _, c in rep["group_runs"]]).astype(np.int64)
    if len(tris) != rep.get("n_triangles") or len(gid) != len(tris):
        raise MidSurfError(f"{mesh}: {len(tris)} triangles, the report {jp} says {rep.get('n_triangles')} (files out of step)")
    return ReadShell(nodes, tris, thick, gid, int(rep["n_components"])), rep
