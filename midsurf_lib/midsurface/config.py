"""Settings of the mid-surface builder (:class:`MidSurfaceConfig`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from midsurf_lib.errors import MidSurfError

__all__ = ["MidSurfaceConfig"]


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
        pieces (a flange ends ``t/2`` short; an unpaired inner fillet of radius ``r``
        adds ``r``: the default closes L-junctions with fillets up to ``r = 2 t``).
        Only pieces adjacent in the solid are joined, so a larger reach does not
        connect walls that merely come close.
    min_join_angle_deg : float
        Extension only towards pieces at least this angle away from the extension
        direction's plane (coplanar and tangent pieces are welded, not extended).
    weld_tol : float
        Nodes closer than ``weld_tol * t_min`` are merged; boundary nodes closer than
        that to another piece's boundary edge are inserted into it.
    gap_window : float
        Pieces adjacent in the solid whose boundaries stay farther apart than
        ``gap_window * t + h`` are not a junction (a whole wall is missing between
        them, e.g. an unpaired curved wall) and are not listed as gaps.
    gap_tol : float
        Connected junctions whose boundaries still stay more than ``gap_tol * t`` apart
        are reported in :attr:`ShellModel.gaps` too.
    thickness_tol : float
        Thickness classes of the exports (``*SHELL SECTION``, ``PSHELL``) round the
        element thickness to this absolute tolerance [mm].
    thickness_rel_tol, max_thickness_classes : float, int
        Element thicknesses within ``thickness_rel_tol`` of a class's smallest are
        merged into it (area-weighted mean), the tolerance growing until at most
        ``max_thickness_classes`` remain (tapered walls get bands; the solver and the
        exports use the same merged thicknesses).
    youngs_modulus, poisson_ratio, density : float
        Material written to the ``.inp`` and ``.bdf`` files, in mm-N-s units
        (MPa, -, t/mm^3; steel by default).
    """

    element_size: float | None = None
    size_per_thickness: float = 1.0
    max_elements: int = 200_000
    max_normal_angle_deg: float = 60.0
    coverage_tie: float = 0.01
    join_reach: float = 2.5
    min_join_angle_deg: float = 20.0
    weld_tol: float = 0.1
    gap_window: float = 4.0
    gap_tol: float = 0.01
    thickness_tol: float = 0.01
    thickness_rel_tol: float = 0.04
    max_thickness_classes: int = 20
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
            "gap_window",
            "gap_tol",
            "thickness_tol",
            "thickness_rel_tol",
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
        if int(self.max_thickness_classes) < 1:
            raise MidSurfError("MidSurfaceConfig.max_thickness_classes must be at least 1")
        if int(self.max_elements) < 10:
            raise MidSurfError("MidSurfaceConfig.max_elements must be at least 10")
