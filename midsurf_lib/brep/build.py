"""A solid to a :class:`~midsurf_lib.brep.model.Model`: tessellate, sample every face, find adjacency.

:func:`load_step` and :func:`iter_step_solids` read STEP files through :mod:`.step`;
:func:`model_from_shape` does the work for any OCP or cadquery solid, remeshing faces the
first tessellation missed (:data:`REMESH_SCHEDULE`).
"""

from __future__ import annotations

import os
import tempfile
import warnings
from pathlib import Path
from typing import Any, Iterator

import numpy as np
from OCP.Bnd import Bnd_Box
from OCP.BRepAdaptor import BRepAdaptor_Surface
from OCP.BRepBndLib import BRepBndLib
from OCP.BRepGProp import BRepGProp
from OCP.BRepMesh import BRepMesh_IncrementalMesh
from OCP.GProp import GProp_GProps
from OCP.ShapeAnalysis import ShapeAnalysis_FreeBounds
from OCP.TopAbs import TopAbs_EDGE, TopAbs_REVERSED, TopAbs_SOLID
from OCP.TopoDS import TopoDS

from midsurf_lib.brep.adjacency import _adjacency, _edge_map
from midsurf_lib.brep.model import CURVE_TYPES, SURFACE_TYPES, Model, SampleConfig, _ro
from midsurf_lib.brep.sampling import (
    _FaceMesh,
    _area_samples_all,
    _read_triangulation,
    _triangulate_face,
    _uv_mask_classified,
    _uv_masks_from_triangulations,
    _uv_params,
    _uv_samples,
    _wire_stats,
)
from midsurf_lib.brep.step import (
    _as_topods,
    _count,
    _solids,
    face_map,
    file_hash,
    read_step_shape,
    save_step,
    select_solid,
)
from midsurf_lib.errors import MidSurfError, MidSurfWarning

__all__ = ["REMESH_SCHEDULE", "iter_step_solids", "load_step", "model_from_shape"]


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

    Returns
    -------
    Model
        Faces in canonical order (see :mod:`midsurf_lib.brep`) with their tessellation,
        UV samples, areas and the face-adjacency graph, all NumPy arrays; ``content_hash``
        is the file's SHA-256 (the feature cache key).

    Examples
    --------
    >>> model = load_step("data/samples/synth_00000.step")     # doctest: +SKIP
    >>> model.name, model.n_faces, model.adj_edges.shape       # doctest: +SKIP
    ('synth_00000', 45, (90, 2))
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
