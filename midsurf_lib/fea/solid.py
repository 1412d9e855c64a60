"""Solid reference: gmsh tetrahedra of a STEP solid, scikit-fem P2 elasticity, free-free modes.

Pipeline: :func:`mesh_step` (gmsh, linear tets, mm) -> :func:`assemble_solid`
(scikit-fem ``ElementVector(ElementTetP2())`` on a linear ``MeshTet`` in metres,
``linear_elasticity`` stiffness with ``intorder=2`` and consistent mass
``rho u.v`` with ``intorder=4``, assembled from scalar-basis integrals per pair of
components) -> :func:`solid_modes` (shift-invert eigensolve,
rigid-body check). :func:`probe_solid_modes` samples mode translations at arbitrary
points (the shell nodes, for MAC) and :func:`solid_element_energy` gives the modal
strain energy per tetrahedron.

Units: gmsh is told ``Geometry.OCCTargetUnit = "MM"``, so whatever unit a STEP file
declares, the mesh comes back in millimetres, the kit's unit; the single conversion to
SI is :func:`~midsurf_lib.fea.config.mm_to_m` in :func:`assemble_solid` (asking gmsh for
``"M"`` instead would hide a second conversion inside the mesher).

Mesh-size rule: ``h = thickness / elements_through_thickness`` (default 2, see
:meth:`~midsurf_lib.fea.config.FEAConfig.solid_mesh_size_mm`), passed to gmsh as
``Mesh.MeshSizeMax``, so the thinnest wall has at least two P2 tetrahedra across it.
"""

from __future__ import annotations

import os
import time
import uuid
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Iterator

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from midsurf_lib.errors import MidSurfError
from midsurf_lib.fea.config import STEEL, FEAConfig, Material, mm_to_m
from midsurf_lib.fea.modal import ModalResult, count_components, modal_result

#: gmsh element type of the 4-node (linear) tetrahedron.
_GMSH_TET4 = 4
#: Allowed relative mismatch between mesh and STEP volume/mass.
MASS_RTOL = 0.01
#: Allowed mismatch between mesh and STEP bounding boxes, relative to the box diagonal.
BBOX_RTOL = 1e-3
#: The mesh box may lie inside the STEP box by up to this many mesh sizes more: OpenCASCADE
#: boxes of B-spline and curved faces are conservative (control points, tolerances) and a
#: linear tetrahedral mesh cuts the corners of curved faces (chord error), so on real parts
#: the mesh box is slightly smaller (0.21 mm on a 1 mm-meshed expansion-card shell). A
#: mesh that reaches *outside* the STEP box is still held to ``BBOX_RTOL``.
BBOX_SHRINK_H = 1.0


@dataclass(frozen=True)
class TetMesh:
    """Linear tetrahedral mesh of a STEP solid, in millimetres.

    Args:
        points: vertex coordinates [mm].
        tets: vertex indices of each tetrahedron.
        mesh_size_mm: the ``Mesh.MeshSizeMax`` it was generated with [mm].
        step_volume_mm3: volume of the STEP solid(s) as OpenCASCADE computes it [mm^3].
        step_bbox_mm: bounding box of the STEP geometry, ``[[xmin, ymin, zmin], [xmax, ...]]``.
        mesher: gmsh's 3D algorithm that made it (``"delaunay"``, or ``"netgen"`` when the
            Delaunay mesher refused the surface mesh, see :func:`mesh_step`).

    Shapes:
        points: [n, 3]; tets: [m, 4]; step_bbox_mm: [2, 3].
    """

    points: np.ndarray = field(repr=False)
    tets: np.ndarray = field(repr=False)
    mesh_size_mm: float
    step_volume_mm3: float
    step_bbox_mm: np.ndarray = field(repr=False)
    mesher: str = "delaunay"

    @property
    def n_points(self) -> int:
        """Number of vertices."""
        return len(self.points)

    @property
    def n_tets(self) -> int:
        """Number of tetrahedra."""
        return len(self.tets)

    def volume_mm3(self) -> float:
        """Total volume of the tetrahedra [mm^3]."""
        p = self.points[self.tets]
        d = np.einsum("ij,ij->i", np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), p[:, 3] - p[:, 0])
        return float(np.sum(np.abs(d)) / 6.0)


@contextmanager
def _gmsh_model() -> Iterator[object]:
    """A fresh, silent gmsh model; initialises/finalises gmsh if nobody else has.

    Safe to use repeatedly and inside a program that already runs gmsh: then only a
    new model is added and removed again.
    """
    import signal
    import threading

    import gmsh

    owns = not gmsh.isInitialized()
    # gmsh.initialize may set SIGINT to SIG_DFL and gmsh.finalize never restores it
    # (Ctrl-C would then kill the process without a word): keep the caller's handler
    main = threading.current_thread() is threading.main_thread()
    handler = signal.getsignal(signal.SIGINT) if main else None
    if owns:
        gmsh.initialize(readConfigFiles=False, interruptible=False)
        if handler is not None:
            signal.signal(signal.SIGINT, handler)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.Verbosity", 1)
        gmsh.model.add(f"midsurf_fea_{uuid.uuid4().hex[:8]}")
        try:
            yield gmsh
        finally:
            gmsh.model.remove()
    finally:
        if owns:
            gmsh.finalize()
            if handler is not None:
                signal.signal(signal.SIGINT, handler)


class _RefusedSurfaceMesh(MidSurfError):
    """gmsh's volume mesher refused the surface mesh (coincident facets of two faces)."""


_REFUSED = ("overlapping facets", "PLC Error", "self-intersecting")


def _mesh_once(path: str, mesh_size_mm: float, algorithm_3d: int | None):
    """One gmsh session: import, check, mesh; nodes, elements, STEP volume and box."""
    with _gmsh_model() as gmsh:
        gmsh.option.setString("Geometry.OCCTargetUnit", "MM")
        try:
            gmsh.model.occ.importShapes(path)
            gmsh.model.occ.synchronize()
        except Exception as err:  # gmsh raises plain Exception
            raise MidSurfError(f"{path}: gmsh could not read the STEP file ({err})") from err
        volumes = gmsh.model.getEntities(3)
        if not volumes:
            n_faces = len(gmsh.model.getEntities(2))
            raise MidSurfError(
                f"{path}: the STEP file has no solid volume ({n_faces} surfaces only); "
                "export the solid (e.g. cadquery wp.solids().val()), not a shell/surface model"
            )
        step_volume = float(sum(gmsh.model.occ.getMass(3, tag) for _, tag in volumes))
        bbox = np.array(gmsh.model.getBoundingBox(-1, -1), dtype=float).reshape(2, 3)
        gmsh.option.setNumber("Mesh.MeshSizeMax", float(mesh_size_mm))
        gmsh.option.setNumber("Mesh.ElementOrder", 1)
        before = gmsh.option.getNumber("Mesh.Algorithm3D")
        try:
            if algorithm_3d is not None:
                gmsh.option.setNumber("Mesh.Algorithm3D", algorithm_3d)
            gmsh.model.mesh.generate(3)
        except Exception as err:
            if any(k in str(err) for k in _REFUSED):
                raise _RefusedSurfaceMesh(str(err)) from None
            raise MidSurfError(f"{path}: gmsh failed to mesh the solid ({err})") from err
        finally:  # gmsh options are global: leave them as found
            gmsh.option.setNumber("Mesh.Algorithm3D", before)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        types, _, node_tags = gmsh.model.mesh.getElements(3)
    return tags, coords, types, node_tags, step_volume, bbox


def mesh_step(step_path: str | os.PathLike, mesh_size_mm: float) -> TetMesh:
    """Tetrahedral mesh of the solid(s) in a STEP file.

    gmsh imports the file with ``Geometry.OCCTargetUnit = "MM"`` (the kit's unit,
    whatever unit the file declares), meshes with ``Mesh.MeshSizeMax = mesh_size_mm``
    and returns the linear tetrahedra with node tags remapped to ``0..n-1``. When gmsh's
    Delaunay mesher refuses the surface mesh (two exactly coincident facets of adjacent
    faces, "overlapping facets" / "PLC Error", seen on real parts), the volume is meshed
    again with the Netgen algorithm (``Mesh.Algorithm3D = 4``), which accepts it; the
    caller's mass and bounding-box checks (:func:`solid_modes`) still apply.

    Args:
        step_path: path of a STEP file holding at least one solid.
        mesh_size_mm: largest element size [mm].

    Returns:
        The mesh and the STEP's volume and bounding box.

    Raises:
        MidSurfError: file missing or unreadable, no volume in it (e.g. a shell
            exported as a surface model), or a mesh without tetrahedra.
    """
    path = os.fspath(step_path)
    if not os.path.isfile(path):
        raise MidSurfError(f"{path}: STEP file not found")
    if not (np.isfinite(mesh_size_mm) and mesh_size_mm > 0):
        raise MidSurfError(f"{path}: mesh size must be positive, got {mesh_size_mm}")
    import gmsh as _gmsh

    owned = not _gmsh.isInitialized()
    mesher = "delaunay"
    try:
        tags, coords, types, node_tags, step_volume, bbox = _mesh_once(path, mesh_size_mm, None)
    except _RefusedSurfaceMesh as err:
        # a failed Delaunay run leaves gmsh unable to mesh anything in that session (no
        # tetrahedra from any algorithm), so Netgen needs a session of its own
        if not owned:
            raise MidSurfError(f"{path}: gmsh failed to mesh the solid ({err}); a retry with Netgen needs "
                               "a fresh gmsh session (call mesh_step outside gmsh.initialize())") from None  # fmt: skip
        mesher = "netgen"
        try:
            tags, coords, types, node_tags, step_volume, bbox = _mesh_once(path, mesh_size_mm, 4)
        except _RefusedSurfaceMesh as err2:
            raise MidSurfError(f"{path}: gmsh failed to mesh the solid ({err}; Netgen: {err2})") from None
    tet_tags = [nt for ty, nt in zip(types, node_tags, strict=True) if ty == _GMSH_TET4]
    if not tet_tags or sum(len(t) for t in tet_tags) == 0:
        raise MidSurfError(f"{path}: gmsh produced no tetrahedra (is the volume closed?)")
    tets_tagged = np.concatenate(tet_tags).astype(np.int64).reshape(-1, 4)
    coords = np.asarray(coords, dtype=float).reshape(-1, 3)
    lookup = np.full(int(np.max(tags)) + 1, -1, dtype=np.int64)
    lookup[np.asarray(tags, dtype=np.int64)] = np.arange(len(tags))
    tets_all = lookup[tets_tagged]
    used, tets = np.unique(tets_all, return_inverse=True)
    return TetMesh(
        points=coords[used],
        tets=tets.reshape(-1, 4),
        mesh_size_mm=float(mesh_size_mm),
        step_volume_mm3=step_volume,
        step_bbox_mm=bbox,
        mesher=mesher,
    )


@dataclass(frozen=True)
class SolidModel:
    """Assembled solid: scikit-fem bases and global matrices in SI.

    Args:
        mesh: the tetrahedral mesh (mm).
        material: the material (SI).
        basis: vector basis used for the stiffness (``intorder=2``) and probing.
        K: stiffness matrix [N/m].
        M: consistent mass matrix [kg].

    Shapes:
        K, M: [n_dof, n_dof] CSC, ``n_dof = 3 * (vertices + edges)`` for P2.
    """

    mesh: TetMesh
    material: Material
    basis: object = field(repr=False)
    K: sp.csc_matrix = field(repr=False)
    M: sp.csc_matrix = field(repr=False)

    @property
    def n_dof(self) -> int:
        """Number of degrees of freedom."""
        return self.K.shape[0]

    def total_mass(self) -> float:
        """Mass ``1_x^T M 1_x`` of a unit translation along x [kg]."""
        ones = np.zeros(self.n_dof)
        ones[self.basis.split_indices()[0]] = 1.0  # Lagrange basis: u_x = 1 everywhere
        return float(ones @ (self.M @ ones))


def _elasticity_forms(material: Material):
    """Bilinear forms of stiffness and mass for the material (SI), on a vector basis.

    The reference definition: :func:`assemble_solid` computes the same matrices from
    scalar-basis integrals (:func:`_assemble_by_components`); a test compares the two.
    """
    from skfem import BilinearForm
    from skfem.helpers import dot
    from skfem.models.elasticity import lame_parameters, linear_elasticity

    stiffness = linear_elasticity(*lame_parameters(material.E, material.nu))
    rho = material.rho

    @BilinearForm
    def mass(u, v, _):
        return rho * dot(u, v)

    return stiffness, mass


def assemble_solid(mesh: TetMesh, material: Material = STEEL, order: int = 2) -> SolidModel:
    """Assemble P2 (or P1) linear elasticity stiffness and consistent mass.

    The vertices are converted to metres with :func:`~midsurf_lib.fea.config.mm_to_m`.

    Args:
        mesh: linear tetrahedral mesh in millimetres.
        material: isotropic material in SI.
        order: 2 for ``ElementTetP2`` (default), 1 for ``ElementTetP1``.

    Returns:
        The assembled model.
    """
    from skfem import Basis, ElementTetP1, ElementTetP2, ElementVector, MeshTet

    skmesh = MeshTet(np.ascontiguousarray(mm_to_m(mesh.points).T), np.ascontiguousarray(mesh.tets.T))
    scalar = ElementTetP2() if order == 2 else ElementTetP1()
    basis_k = Basis(skmesh, ElementVector(scalar), intorder=2)
    K, M = _assemble_by_components(skmesh, scalar, basis_k, material)
    return SolidModel(mesh=mesh, material=material, basis=basis_k, K=K, M=M)


def _assemble_by_components(skmesh, scalar, basis_k, material: Material) -> tuple[sp.csc_matrix, sp.csc_matrix]:
    """Stiffness and mass of the vector field from scalar-basis integrals.

    The same matrices as ``asm(linear_elasticity, vector basis)`` and ``asm(rho u.v,
    vector basis)`` (equal to round-off, 1e-16 relative), about twice as fast:
    with ``G_ab[i, j] = int d_a phi_i d_b phi_j`` (scalar basis, ``intorder=2``) the
    block of components ``(a, b)`` is ``lambda G_ab + mu G_ba + mu delta_ab sum_c G_cc``
    (the nine ``G_ab`` share the element-wise index arrays, so K needs no more memory
    than the vector assembly), and the mass is the scalar ``rho phi_i phi_j``
    (``intorder=4``) on each component.
    """
    from skfem import Basis, BilinearForm, asm
    from skfem.models.elasticity import lame_parameters

    lam, mu = lame_parameters(material.E, material.nu)
    rho = material.rho
    idx = np.stack(basis_k.split_indices())  # [3, n_scalar]: vector dof of (component, scalar dof)
    n = basis_k.N
    basis_s = Basis(skmesh, scalar, intorder=2)
    G, indices = {}, None
    for a in range(3):
        for b in range(3):  # unsummed element contributions: the same indices for every form
            coo = BilinearForm(lambda u, v, _, a=a, b=b: v.grad[a] * u.grad[b]).coo_data(basis_s)
            if indices is None:
                indices = coo.indices
            elif not np.array_equal(coo.indices, indices):
                raise MidSurfError("solid assembly: the component integrals have different index patterns")
            G[a, b] = coo.data
            del coo
    row, col = indices
    trace = G[0, 0] + G[1, 1] + G[2, 2]
    rows, cols, vals = [], [], []
    for a in range(3):
        for b in range(3):  # one block per pair of components, all on the scalar pattern
            rows.append(idx[a][row])
            cols.append(idx[b][col])
            vals.append(lam * G[a, b] + mu * G[b, a] + (mu * trace if a == b else 0.0))
    del G, trace, indices, row, col
    K = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsc()
    del rows, cols, vals
    ms = asm(BilinearForm(lambda u, v, _: rho * u * v), Basis(skmesh, scalar, intorder=4)).tocoo()
    M = sp.coo_matrix(
        (np.tile(ms.data, 3), (idx[:, ms.row].ravel(), idx[:, ms.col].ravel())), shape=(n, n)
    ).tocsc()
    return K, M


def check_bbox(mesh_bbox: np.ndarray, step_bbox: np.ndarray, h: float, where: str = "solid") -> None:
    """Check a tetrahedral mesh's bounding box against the STEP's.

    The mesh box may reach outside the STEP box by ``BBOX_RTOL`` of the diagonal, and
    lie inside it by that plus ``BBOX_SHRINK_H * h`` (conservative OpenCASCADE boxes,
    chord error of the linear mesh on curved faces).

    Raises:
        MidSurfError: naming both boxes and the tolerances.

    Shapes:
        mesh_bbox, step_bbox: [2, 3] (min row, max row) in mm.
    """
    mesh_bbox, step_bbox = np.asarray(mesh_bbox, float), np.asarray(step_bbox, float)
    diag = float(np.linalg.norm(step_bbox[1] - step_bbox[0]))
    tol_out = BBOX_RTOL * diag + 1e-6
    tol_in = tol_out + BBOX_SHRINK_H * float(h)
    inside = np.concatenate([mesh_bbox[0] - step_bbox[0], step_bbox[1] - mesh_bbox[1]])  # > 0: mesh inside
    if np.any(inside < -tol_out) or np.any(inside > tol_in):
        raise MidSurfError(
            f"{where}: mesh bounding box {np.round(mesh_bbox, 4).tolist()} differs from the STEP's "
            f"{np.round(step_bbox, 4).tolist()} (allowed: {tol_out:.3g} mm outside, {tol_in:.3g} mm inside)"
        )


def solid_modes(
    step_path: str | os.PathLike,
    thickness_mm: float,
    material: Material = STEEL,
    config: FEAConfig | None = None,
) -> ModalResult:
    """Free-free modes of the solid in a STEP file (the reference for shell models).

    Args:
        step_path: STEP file with one solid (mm).
        thickness_mm: thinnest wall thickness [mm]; sets the mesh size by the rule
            ``h = thickness_mm / config.elements_through_thickness``.
        material: isotropic material (SI).
        config: mesh and modal settings; ``None`` uses ``FEAConfig()``.

    Returns:
        The modal result; ``mesh_info`` records the mesh size, counts, the mesh mass
        against ``rho * V_step`` and the bounding boxes; ``model`` is the
        :class:`SolidModel`.

    Raises:
        MidSurfError: no volume / no tetrahedra, a mass or bounding-box mismatch with
            the STEP, or (with ``config.strict_rigid``) not exactly six rigid modes.
    """
    config = FEAConfig() if config is None else config
    h = config.solid_mesh_size_mm(thickness_mm)
    t0 = time.perf_counter()
    mesh = mesh_step(step_path, h)
    t_mesh = time.perf_counter() - t0
    t0 = time.perf_counter()
    model = assemble_solid(mesh, material, config.element_order)
    t_assemble = time.perf_counter() - t0
    mass = model.total_mass()
    step_mass = material.rho * mm_to_m(1.0) ** 3 * mesh.step_volume_mm3
    if abs(mass - step_mass) > MASS_RTOL * step_mass:
        raise MidSurfError(
            f"{os.fspath(step_path)}: mesh mass {mass:.6g} kg differs from rho*V_step {step_mass:.6g} kg "
            f"by more than {MASS_RTOL:.0%}"
        )
    mesh_bbox = np.stack([mesh.points.min(axis=0), mesh.points.max(axis=0)])
    diag = float(np.linalg.norm(mesh.step_bbox_mm[1] - mesh.step_bbox_mm[0]))
    check_bbox(mesh_bbox, mesh.step_bbox_mm, h, os.fspath(step_path))
    info = {
        "kind": "solid",
        "element": f"scikit-fem ElementVector(ElementTetP{config.element_order})",
        "mesh_size_mm": h,
        "thickness_mm": float(thickness_mm),
        "elements_through_thickness": config.elements_through_thickness,
        "n_nodes": mesh.n_points,
        "n_elements": mesh.n_tets,
        "mesher": mesh.mesher,
        "mass_kg": mass,
        "step_mass_kg": step_mass,
        "bbox_mm": mesh_bbox,
        "step_bbox_mm": mesh.step_bbox_mm,
        "mesh_time_s": t_mesh,
        "assemble_time_s": t_assemble,
    }
    name = f"solid {os.path.basename(os.fspath(step_path))}"
    shift = config.shift_for(thickness_mm, diag, material)
    parts = count_components(mesh.tets, mesh.n_points)
    return modal_result(model.K, model.M, config, info, model=model, name=name, shift_hz=shift, n_components=parts)


def _locate(mesh_m: np.ndarray, tets: np.ndarray, x: np.ndarray, tol: float = 1e-6, k: int = 32):
    """Tetrahedron containing each point (by barycentric coordinates).

    Args:
        mesh_m: vertices [n, 3]; tets: [m, 4]; x: query points [p, 3] (same unit).
        tol: accepted negative barycentric coordinate (points on the boundary).
        k: number of nearest tetrahedron centroids tried per point.

    Returns:
        ``(cells [p], found [p] bool)``.
    """
    v = mesh_m[tets]  # [m, 4, 3]
    tree = cKDTree(v.mean(axis=1))
    k = min(k, len(tets))
    _, cand = tree.query(x, k=k)
    cand = cand.reshape(len(x), k)
    T = np.transpose(v[:, 1:] - v[:, :1], (0, 2, 1))  # [m, 3, 3], columns = edges
    Tinv = np.linalg.inv(T)
    rel = x[:, None, :] - v[cand, 0]  # [p, k, 3]
    lam = np.einsum("pkij,pkj->pki", Tinv[cand], rel)
    bary_min = np.minimum(lam.min(axis=2), 1.0 - lam.sum(axis=2))  # [p, k]
    best = np.argmax(bary_min, axis=1)
    cells = cand[np.arange(len(x)), best]
    found = bary_min[np.arange(len(x)), best] >= -tol
    return cells, found


def probe_solid_modes(result: ModalResult, points_mm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Translations of the solid's flexible modes at given points.

    Args:
        result: a solid modal result (``result.model`` is a :class:`SolidModel`).
        points_mm: query points [mm], e.g. the nodes of a shell mid-surface.

    Returns:
        ``(translations, found)``: displacement of each mode at each point, zero
        where the point lies outside the solid mesh (``found`` False).

    Shapes:
        points_mm: [p, 3] -> translations [p, 3, k], found [p].
    """
    from scipy.sparse import coo_matrix

    model = result.model
    if not isinstance(model, SolidModel):
        raise MidSurfError("probe: the result does not carry a SolidModel")
    basis = model.basis
    x_m = mm_to_m(np.asarray(points_mm, dtype=float).reshape(-1, 3))
    cells, found = _locate(mm_to_m(model.mesh.points), model.mesh.tets, x_m)
    out = np.zeros((len(x_m), 3, result.mode_shapes.shape[1]))
    if not found.any():
        return out, found
    xs = x_m[found].T  # [3, q]
    cs = cells[found]
    ref = basis.mapping.invF(xs[:, :, np.newaxis], tind=cs)
    phis = np.array([basis.elem.gbasis(basis.mapping, ref, j, tind=cs)[0] for j in range(basis.Nbfun)]).ravel()
    q = xs.shape[1]
    rows = np.tile(np.arange(3 * q), basis.Nbfun)
    cols = basis.element_dofs[:, np.tile(cs, 3)].ravel()
    P = coo_matrix((phis, (rows, cols)), shape=(3 * q, basis.N)).tocsr()
    vals = (P @ result.mode_shapes).reshape(3, q, -1)  # component-major rows
    out[found] = np.transpose(vals, (1, 0, 2))
    return out, found


def solid_element_energy(model: SolidModel, mode_shapes: np.ndarray) -> np.ndarray:
    """Modal strain energy of each tetrahedron, ``0.5 int eps:C:eps``.

    Args:
        model: assembled solid model.
        mode_shapes: eigenvectors, one per column.

    Returns:
        Strain energy per tetrahedron and mode; each column sums to
        ``0.5 phi^T K phi``.

    Shapes:
        mode_shapes: [n_dof, k] -> [m, k].
    """
    from skfem import Functional
    from skfem.helpers import ddot, sym_grad, trace
    from skfem.models.elasticity import lame_parameters

    lam, mu = lame_parameters(model.material.E, model.material.nu)

    @Functional
    def energy(w):
        eps = sym_grad(w["u"])
        return 0.5 * (lam * trace(eps) ** 2 + 2.0 * mu * ddot(eps, eps))

    basis = model.basis
    cols = [energy.elemental(basis, u=basis.interpolate(mode_shapes[:, k])) for k in range(mode_shapes.shape[1])]
    return np.stack(cols, axis=1)
