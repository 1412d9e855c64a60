"""FEA check of mid-surface models: free-free modes of a shell against a solid reference.

Typical use::

    from midsurf_lib.fea import ShellMesh, shell_modes, solid_modes, compare_modes

    solid = solid_modes("plate.step", thickness_mm=2.0)
    shell = shell_modes(ShellMesh(nodes_mm, triangles, thickness_mm))
    cmp = compare_modes(shell, solid, n=5)   # cmp.freq_rel, cmp.rel_errors, cmp.matching
    mesh = ShellMesh(nodes_mm, triangles, thickness_mm)
    mixed = mixed_modes(mesh, solid.model.mesh)  # the shell + the material it leaves out, tied on

Units: lengths in millimetres in, SI inside (:func:`mm_to_m` is the one conversion),
frequencies in hertz out.
"""

from midsurf_lib.fea.compare import ModeComparison, compare_modes, freq_rel, mac_matrix, modal_strain_energy
from midsurf_lib.fea.config import EIGENSOLVERS, MM_TO_M, STEEL, FEAConfig, Material, mm_to_m
from midsurf_lib.fea.linalg import Eigenpairs, factorize, pardiso_available, resolve_solver, shift_invert_eigsh
from midsurf_lib.fea.mixed import MixedModel, assemble_mixed, lateral_tets, mixed_modes
from midsurf_lib.fea.modal import N_RIGID, ModalResult, check_rigid_body, count_components, modal_result
from midsurf_lib.fea.shell import AssembledShell, ShellMesh, assemble_shell, shell_element_energy, shell_modes
from midsurf_lib.fea.solid import (
    SolidModel,
    TetMesh,
    assemble_solid,
    mesh_step,
    probe_solid_modes,
    solid_element_energy,
    solid_modes,
)

__all__ = [
    "AssembledShell",
    "EIGENSOLVERS",
    "MM_TO_M",
    "N_RIGID",
    "STEEL",
    "Eigenpairs",
    "FEAConfig",
    "Material",
    "MixedModel",
    "ModalResult",
    "ModeComparison",
    "ShellMesh",
    "SolidModel",
    "TetMesh",
    "assemble_mixed",
    "assemble_shell",
    "assemble_solid",
    "check_rigid_body",
    "count_components",
    "compare_modes",
    "factorize",
    "freq_rel",
    "lateral_tets",
    "mac_matrix",
    "mesh_step",
    "mm_to_m",
    "modal_result",
    "mixed_modes",
    "modal_strain_energy",
    "pardiso_available",
    "probe_solid_modes",
    "resolve_solver",
    "shell_element_energy",
    "shell_modes",
    "shift_invert_eigsh",
    "solid_element_energy",
    "solid_modes",
]
