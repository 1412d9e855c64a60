"""Units, material and configuration of the FEA check.

Every length the kit hands to the FEA is in millimetres, the unit of its STEP files.
Matrices are assembled in SI (metre, kilogram, second, pascal) so frequencies come out
in hertz. The conversion happens in exactly one place, :func:`mm_to_m`, with the factor
:data:`MM_TO_M`; nothing else in :mod:`midsurf_lib.fea` scales lengths.

Examples
--------
>>> mm_to_m(2.0)
0.002
>>> STEEL.E, STEEL.nu, STEEL.rho
(210000000000.0, 0.3, 7850.0)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from midsurf_lib.errors import MidSurfError

#: Metres per millimetre: the single unit conversion of the FEA (STEP mm -> SI m).
MM_TO_M: float = 1.0e-3

#: Eigensolvers (sparse factorisations of the shift-invert operator) that a config may name.
EIGENSOLVERS: tuple[str, ...] = ("auto", "pardiso", "superlu")


def mm_to_m(x):
    """Convert lengths from millimetres (STEP, shell meshes) to metres (SI).

    This is the only unit conversion of the FEA: meshes, thicknesses and mesh sizes
    pass through it on their way into the stiffness and mass matrices.

    Args:
        x: a length or an array of lengths in millimetres.

    Returns:
        The same lengths in metres (a float for a scalar input, else an ndarray).

    Shapes:
        any -> same shape.
    """
    if np.isscalar(x):
        return float(x) * MM_TO_M
    return np.asarray(x, dtype=float) * MM_TO_M


@dataclass(frozen=True)
class Material:
    """Isotropic linear-elastic material in SI units.

    Args:
        E: Young's modulus [Pa].
        nu: Poisson's ratio [-], in (-1, 0.5).
        rho: density [kg/m^3].
    """

    E: float
    nu: float
    rho: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.E) and self.E > 0):
            raise MidSurfError(f"Material: Young's modulus must be positive, got E={self.E}")
        if not (np.isfinite(self.nu) and -1.0 < self.nu < 0.5):
            raise MidSurfError(f"Material: Poisson's ratio must lie in (-1, 0.5), got nu={self.nu}")
        if not (np.isfinite(self.rho) and self.rho > 0):
            raise MidSurfError(f"Material: density must be positive, got rho={self.rho}")


#: Structural steel, the default material of the FEA check.
STEEL = Material(E=210.0e9, nu=0.3, rho=7850.0)


@dataclass(frozen=True)
class FEAConfig:
    """Settings of a free-free modal analysis (solid reference or shell model).

    Args:
        mesh_size_mm: upper bound on the solid tetrahedron size [mm]; ``None`` leaves
            it to the thickness rule alone (see ``elements_through_thickness``).
        elements_through_thickness: the solid mesh size is
            ``h = min(mesh_size_mm, thickness_mm / elements_through_thickness)``, so a
            wall of thickness ``t`` gets at least this many elements across it
            (default 2, the minimum the kit accepts).
        element_order: polynomial order of the solid tetrahedra, 1 (P1) or 2 (P2,
            the default; P1 tets lock in bending and are for quick looks only).
        n_modes: number of flexible modes wanted (computed on top of the rigid ones).
        rigid_cutoff_hz: modes with ``|f|`` below this are rigid-body modes [Hz].
        shift_hz: the shift-invert shift is ``sigma = -(2 pi shift_hz)^2``; negative,
            so ``K - sigma M`` is symmetric positive definite (free-free K is singular).
            ``None`` (default) picks it per part, see :meth:`shift_for`: a shift far
            below the first flexible frequency makes the factorisation nearly singular
            and ARPACK then returns inaccurate flexible modes.
        eigensolver: factorisation of ``K - sigma M``: ``"auto"`` (PARDISO when
            pypardiso is installed, else SuperLU), ``"pardiso"`` or ``"superlu"``.
        eig_tol: relative accuracy of the Ritz values asked of ARPACK (``tol`` of
            :func:`scipy.sparse.linalg.eigsh`; 0 means machine precision). The
            eigenvalue error is of order ``eig_tol^2``, so 1e-10 already gives
            frequencies far beyond the discretisation error, with fewer solves.
        strict_rigid: when True a model without exactly six rigid-body modes raises
            :class:`~midsurf_lib.errors.MidSurfError`; when False it is only flagged
            in :attr:`ModalResult.rigid_ok`.
    """

    mesh_size_mm: float | None = None
    elements_through_thickness: int = 2
    element_order: int = 2
    n_modes: int = 10
    rigid_cutoff_hz: float = 1.0
    shift_hz: float | None = None
    eigensolver: str = "auto"
    eig_tol: float = 1e-10
    strict_rigid: bool = True

    def __post_init__(self) -> None:
        if self.elements_through_thickness < 2:
            raise MidSurfError("FEAConfig: elements_through_thickness must be >= 2")
        if self.element_order not in (1, 2):
            raise MidSurfError(f"FEAConfig: element_order must be 1 or 2, got {self.element_order}")
        if self.n_modes < 1:
            raise MidSurfError("FEAConfig: n_modes must be >= 1")
        if self.mesh_size_mm is not None and not self.mesh_size_mm > 0:
            raise MidSurfError(f"FEAConfig: mesh_size_mm must be positive, got {self.mesh_size_mm}")
        if self.shift_hz is not None and not self.shift_hz > 0:
            raise MidSurfError(f"FEAConfig: shift_hz must be positive, got {self.shift_hz}")
        if self.eigensolver not in EIGENSOLVERS:
            raise MidSurfError(f"FEAConfig: eigensolver must be one of {EIGENSOLVERS}, got {self.eigensolver!r}")

    def solid_mesh_size_mm(self, thickness_mm: float) -> float:
        """Solid mesh size [mm] for a wall of the given thickness.

        Rule: ``h = thickness_mm / elements_through_thickness``, capped by
        ``mesh_size_mm`` when set.

        Args:
            thickness_mm: the thinnest wall thickness of the part [mm].

        Returns:
            The largest tetrahedron edge length to request from gmsh [mm].
        """
        if not (np.isfinite(thickness_mm) and thickness_mm > 0):
            raise MidSurfError(f"solid mesh size: thickness must be positive, got {thickness_mm}")
        h = float(thickness_mm) / self.elements_through_thickness
        if self.mesh_size_mm is not None:
            h = min(h, float(self.mesh_size_mm))
        return h

    def shift_for(self, thickness_mm: float, size_mm: float, material: Material) -> float:
        """Shift-invert shift [Hz] for a part: ``shift_hz`` if set, else a bending estimate.

        The estimate ``f_ref = t / D^2 * sqrt(E / rho) / (2 pi)`` (``t`` the thinnest
        wall, ``D`` the bounding-box diagonal, both in metres) is the order of the
        first plate-bending frequency, a few times below it for plates and brackets;
        it is floored at ``10 * rigid_cutoff_hz``.

        Args:
            thickness_mm: thinnest wall [mm].
            size_mm: bounding-box diagonal [mm].
            material: the material.

        Returns:
            The shift as a frequency [Hz].
        """
        if self.shift_hz is not None:
            return float(self.shift_hz)
        t = mm_to_m(thickness_mm)
        d = mm_to_m(size_mm)
        f_ref = t / d**2 * np.sqrt(material.E / material.rho) / (2.0 * np.pi)
        return float(max(f_ref, 10.0 * self.rigid_cutoff_hz))
