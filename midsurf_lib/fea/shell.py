"""Shell model of a mid-surface: pyfe3d Tria3DSG elements, free-free modes.

A :class:`ShellMesh` is what the mid-surface builder produces: nodes in millimetres,
triangles as node indices and one thickness per triangle. :func:`assemble_shell` builds
the global stiffness and consistent mass matrices with pyfe3d's discrete-shear-gap
triangle (6 dofs per node: ``u, v, w, rx, ry, rz``; one ``isotropic_plate`` property per
distinct thickness), and :func:`shell_modes` solves the free-free eigenproblem.

Examples
--------
>>> import numpy as np
>>> mesh = ShellMesh(
...     nodes=np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]),
...     triangles=np.array([[0, 1, 2]]),
...     thickness=np.array([1.0]),
... )
>>> mesh.n_nodes, mesh.n_triangles
(3, 1)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from midsurf_lib.errors import MidSurfError
from midsurf_lib.fea.config import STEEL, FEAConfig, Material, mm_to_m
from midsurf_lib.fea.modal import ModalResult, count_components, modal_result

#: Degrees of freedom per shell node (u, v, w, rx, ry, rz).
SHELL_DOF = 6


@dataclass(frozen=True)
class ShellMesh:
    """Triangulated mid-surface with per-element thickness, in millimetres.

    Args:
        nodes: node coordinates [mm].
        triangles: node indices of each triangle (0-based).
        thickness: wall thickness of each triangle [mm], positive.

    Shapes:
        nodes: [n, 3] float; triangles: [m, 3] int; thickness: [m] float.

    Raises:
        MidSurfError: on NaN/inf coordinates, wrong shapes, indices out of range,
            repeated nodes in a triangle, degenerate (zero-area) triangles or a
            non-positive thickness.
    """

    nodes: np.ndarray
    triangles: np.ndarray
    thickness: np.ndarray

    @classmethod
    def from_midsurface(cls, shell) -> "ShellMesh":
        """The mesh of a built mid-surface (:class:`midsurf_lib.midsurface.ShellModel`, or
        anything with ``nodes``, ``triangles`` and per-element ``thickness``), unused
        nodes dropped. (The conversion lives here so that the mid-surface package does
        not import the FEA one.)"""
        used, inv = np.unique(np.asarray(shell.triangles), return_inverse=True)
        return cls(nodes=np.asarray(np.asarray(shell.nodes)[used], dtype=float), triangles=inv.reshape(-1, 3).astype(np.int64),
                   thickness=np.asarray(shell.thickness, dtype=float))  # fmt: skip

    def __post_init__(self) -> None:
        nodes = np.asarray(self.nodes, dtype=float)
        tris = np.asarray(self.triangles)
        thick = np.asarray(self.thickness, dtype=float)
        if thick.ndim == 0:
            thick = np.full(len(tris), float(thick))
        if nodes.ndim != 2 or nodes.shape[1] != 3 or len(nodes) < 3:
            raise MidSurfError(f"ShellMesh: nodes must have shape [n>=3, 3], got {nodes.shape}")
        if not np.isfinite(nodes).all():
            raise MidSurfError("ShellMesh: nodes contain NaN or infinite coordinates")
        if tris.ndim != 2 or tris.shape[1] != 3 or len(tris) == 0:
            raise MidSurfError(f"ShellMesh: triangles must have shape [m>=1, 3], got {tris.shape}")
        if not np.issubdtype(tris.dtype, np.integer):
            if not np.all(np.isfinite(tris)) or not np.all(tris == np.round(tris)):
                raise MidSurfError("ShellMesh: triangle indices must be integers")
        tris = tris.astype(np.int64)
        if tris.min() < 0 or tris.max() >= len(nodes):
            raise MidSurfError(
                f"ShellMesh: triangle indices out of range [0, {len(nodes)}): min {tris.min()}, max {tris.max()}"
            )
        if np.any((tris[:, 0] == tris[:, 1]) | (tris[:, 1] == tris[:, 2]) | (tris[:, 0] == tris[:, 2])):
            raise MidSurfError("ShellMesh: a triangle repeats a node")
        if thick.shape != (len(tris),):
            raise MidSurfError(
                f"ShellMesh: thickness must have one value per triangle ({len(tris)}), got {thick.shape}"
            )
        if not np.isfinite(thick).all() or np.any(thick <= 0):
            raise MidSurfError("ShellMesh: thickness must be finite and positive for every triangle")
        area2 = np.linalg.norm(
            np.cross(nodes[tris[:, 1]] - nodes[tris[:, 0]], nodes[tris[:, 2]] - nodes[tris[:, 0]]), axis=1
        )
        scale = np.ptp(nodes, axis=0).max()
        if np.any(area2 <= 1e-12 * scale**2):
            raise MidSurfError(f"ShellMesh: {int(np.sum(area2 <= 1e-12 * scale**2))} degenerate triangles")
        for name, value in (("nodes", nodes), ("triangles", tris), ("thickness", thick)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return len(self.nodes)

    @property
    def n_triangles(self) -> int:
        """Number of triangles."""
        return len(self.triangles)

    def areas_mm2(self) -> np.ndarray:
        """Triangle areas [mm^2], shape [m]."""
        p = self.nodes
        t = self.triangles
        return 0.5 * np.linalg.norm(np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]]), axis=1)

    def volume_mm3(self) -> float:
        """Shell volume ``sum(area * thickness)`` [mm^3]."""
        return float(np.sum(self.areas_mm2() * self.thickness))


@dataclass(frozen=True)
class AssembledShell:
    """Assembled shell: global matrices in SI and the element stiffness blocks.

    Args:
        mesh: the mesh it was built from (mm).
        material: the material (SI).
        K: stiffness [N/m, N, N m per dof pair].
        M: consistent mass [kg, kg m, kg m^2].
        element_rows, element_cols, element_values: each element's 18x18 stiffness
            block as global (row, col, value) triplets, used for modal strain energy.

    Shapes:
        K, M: [6n, 6n] CSC; element_*: [m, 324].
    """

    mesh: ShellMesh
    material: Material
    K: sp.csc_matrix = field(repr=False)
    M: sp.csc_matrix = field(repr=False)
    element_rows: np.ndarray = field(repr=False)
    element_cols: np.ndarray = field(repr=False)
    element_values: np.ndarray = field(repr=False)

    @property
    def n_dof(self) -> int:
        """Number of degrees of freedom (6 per node)."""
        return self.K.shape[0]


def assemble_shell(mesh: ShellMesh, material: Material = STEEL) -> AssembledShell:
    """Assemble stiffness and consistent mass of a Tria3DSG shell model.

    Lengths are converted with :func:`~midsurf_lib.fea.config.mm_to_m`; each distinct
    thickness gets one ``pyfe3d.shellprop_utils.isotropic_plate`` property.

    Args:
        mesh: mid-surface mesh in millimetres.
        material: isotropic material in SI.

    Returns:
        The assembled model.

    Shapes:
        mesh.nodes [n, 3] -> K, M [6n, 6n].
    """
    from pyfe3d import DOUBLE, INT, Tria3DSG, Tria3DSGData, Tria3DSGProbe
    from pyfe3d.shellprop_utils import isotropic_plate

    n = mesh.n_nodes
    m = mesh.n_triangles
    x = np.ascontiguousarray(mm_to_m(mesh.nodes).ravel(), dtype=DOUBLE)
    thick_m = mm_to_m(mesh.thickness)
    distinct, prop_index = np.unique(thick_m, return_inverse=True)
    props = [isotropic_plate(thickness=float(h), E=material.E, nu=material.nu, rho=material.rho) for h in distinct]

    data = Tria3DSGData()
    size_k = data.KC0_SPARSE_SIZE
    size_m = data.M_SPARSE_SIZE
    Kr = np.zeros(size_k * m, dtype=INT)
    Kc = np.zeros(size_k * m, dtype=INT)
    Kv = np.zeros(size_k * m, dtype=DOUBLE)
    Mr = np.zeros(size_m * m, dtype=INT)
    Mc = np.zeros(size_m * m, dtype=INT)
    Mv = np.zeros(size_m * m, dtype=DOUBLE)
    probe = Tria3DSGProbe()
    for e, (n1, n2, n3) in enumerate(mesh.triangles):
        elem = Tria3DSG(probe)
        elem.eid = e
        elem.n1, elem.n2, elem.n3 = int(n1), int(n2), int(n3)
        elem.c1, elem.c2, elem.c3 = SHELL_DOF * int(n1), SHELL_DOF * int(n2), SHELL_DOF * int(n3)
        elem.init_k_KC0 = e * size_k
        elem.init_k_M = e * size_m
        elem.update_rotation_matrix(x)
        elem.update_probe_xe(x)
        elem.update_area()
        prop = props[prop_index[e]]
        elem.update_KC0(Kr, Kc, Kv, prop)
        elem.update_M(Mr, Mc, Mv, prop)
    ndof = SHELL_DOF * n
    K = sp.coo_matrix((Kv, (Kr, Kc)), shape=(ndof, ndof)).tocsc()
    M = sp.coo_matrix((Mv, (Mr, Mc)), shape=(ndof, ndof)).tocsc()
    return AssembledShell(
        mesh=mesh,
        material=material,
        K=K,
        M=M,
        element_rows=Kr.reshape(m, size_k),
        element_cols=Kc.reshape(m, size_k),
        element_values=Kv.reshape(m, size_k),
    )


def shell_translations(mode_shapes: np.ndarray, n_nodes: int) -> np.ndarray:
    """Nodal translations ``(u, v, w)`` of shell mode shapes.

    Args:
        mode_shapes: shell eigenvectors, 6 dofs per node, one mode per column.
        n_nodes: number of shell nodes.

    Returns:
        Translations per node and mode.

    Shapes:
        mode_shapes: [6n, k] -> [n, 3, k].
    """
    k = mode_shapes.shape[1]
    return mode_shapes.reshape(n_nodes, SHELL_DOF, k)[:, :3, :]


def shell_element_energy(model: AssembledShell, mode_shapes: np.ndarray) -> np.ndarray:
    """Modal strain energy of each triangle, ``0.5 phi_e^T K_e phi_e``.

    Args:
        model: assembled shell model.
        mode_shapes: eigenvectors, one per column.

    Returns:
        Strain energy per element and mode [J for unit modal mass]; each column sums
        to ``0.5 omega^2`` for M-normalised modes.

    Shapes:
        mode_shapes: [6n, k] -> [m, k].
    """
    phi = np.asarray(mode_shapes, dtype=float)
    r = model.element_rows
    c = model.element_cols
    v = model.element_values
    out = np.empty((v.shape[0], phi.shape[1]))
    for k in range(phi.shape[1]):  # one mode at a time keeps the [m, 324] temporaries small
        out[:, k] = 0.5 * np.sum(v * phi[r, k] * phi[c, k], axis=1)
    return out


def shell_modes(
    mesh: ShellMesh,
    material: Material = STEEL,
    config: FEAConfig | None = None,
) -> ModalResult:
    """Free-free modes of a shell mid-surface model.

    Args:
        mesh: mid-surface mesh with per-triangle thickness (mm).
        material: isotropic material (SI).
        config: modal settings (number of modes, rigid-body cut-off, eigensolver);
            ``None`` uses ``FEAConfig()``.

    Returns:
        The flexible modes and the rigid-body frequencies; ``result.model`` holds
        the :class:`AssembledShell`.

    Raises:
        MidSurfError: when ``config.strict_rigid`` and the model does not have
            exactly six rigid-body modes (e.g. a junction left open).
    """
    import time

    config = FEAConfig() if config is None else config
    t0 = time.perf_counter()
    model = assemble_shell(mesh, material)
    t_assemble = time.perf_counter() - t0
    info = {
        "kind": "shell",
        "element": "pyfe3d Tria3DSG",
        "n_nodes": mesh.n_nodes,
        "n_elements": mesh.n_triangles,
        "thicknesses_mm": tuple(float(h) for h in np.unique(mesh.thickness)),
        "mass_kg": material.rho * mm_to_m(1.0) ** 3 * mesh.volume_mm3(),
        "assemble_time_s": t_assemble,
    }
    size = float(np.linalg.norm(np.ptp(mesh.nodes, axis=0)))
    shift = config.shift_for(float(mesh.thickness.min()), size, material)
    name = f"shell ({mesh.n_triangles} triangles)"
    parts = count_components(mesh.triangles, mesh.n_nodes)
    return modal_result(model.K, model.M, config, info, model=model, name=name, shift_hz=shift, n_components=parts)
