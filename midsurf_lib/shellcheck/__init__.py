"""From a STEP file to a checked shell model: groups, mid-surface, quality report, modal check.

This package is the library behind ``midsurf midsurface`` and ``midsurf modal``
(:mod:`midsurf_lib.cli.shell`); every step is a plain function so a notebook can run
the same chain and look at the intermediate results.

Chain
-----
1. **Groups** (:func:`groups_for`): from a pairing source (the shipped MidSurfNet
   checkpoint, or one of the rule-based pipelines of :mod:`midsurf_lib.baselines.rules`)
   or from a file (:func:`read_groups_file`: a MidSurf label file of support relations,
   composed with Algorithm 1, or the JSON that ``midsurf pair --json`` writes).
2. **Element size** (:func:`default_element_size`): from the dominant wall thickness
   ``t`` and the bounding-box diagonal ``L`` of the part, ``h = clip(L / 80, t, 4 t)``
   (at least one thickness, so the shell is no finer than the theory it stands for; at
   most four, so a flange a few thicknesses wide still gets elements across it), and a
   budget of :data:`DEFAULT_MAX_ELEMENTS` triangles on top (the builder coarsens ``h``
   to meet it).
3. **Mid-surface** (:func:`midsurf_lib.midsurface.build_midsurface`, joined).
4. **Report** (:func:`shell_report`): connected components against the *wall sets*
   (groups linked by solid adjacency, directly or through one lateral face: the walls
   that should form one connected shell), every open junction with its size and
   location, ``t * A_shell`` against the solid volume, thickness classes.
5. **Modal check** (:func:`modal_check`): free-free modes of the shell (pyfe3d
   Tria3DSG) and, when it fits the budget, of the solid (P2 tetrahedra), matched by MAC;
   rigid-body modes are counted on both.

Modules
-------
:mod:`~midsurf_lib.shellcheck.sources` (pairing sources, groups files),
:mod:`~midsurf_lib.shellcheck.thickness` (wall-thickness histogram),
:mod:`~midsurf_lib.shellcheck.build` (element size, the joined shell),
:mod:`~midsurf_lib.shellcheck.report` (components, wall sets, open junctions, text report),
:mod:`~midsurf_lib.shellcheck.quality` (the verdict both commands give, t*A/V band, cracks
inside a wall, the cheap checks ``best`` ranks by),
:mod:`~midsurf_lib.shellcheck.best` (label-free ranking of candidate shells) and
:mod:`~midsurf_lib.shellcheck.modal` (shell against solid, free-free).

>>> wall_sets(3, [(0, 1)])
[[0, 1], [2]]
"""

from midsurf_lib.shellcheck.best import (
    BEST_CANDIDATES,
    BEST_CHOICES,
    BEST_RULE_CANDIDATES,
    best_rule_shell,
    best_shell,
    shell_quality_key,
)
from midsurf_lib.shellcheck.build import DEFAULT_MAX_ELEMENTS, ReadShell, build_shell, default_element_size, read_shell
from midsurf_lib.shellcheck.modal import (
    SOLID_DOF_PER_VOLUME,
    estimate_solid_dof,
    near_mechanisms,
    lumps_figure,
    modal_check,
    modal_figure,
    modal_markdown,
)
from midsurf_lib.shellcheck.quality import VOLUME_BAND, cheap_checks, shell_verdict, wall_cracks
from midsurf_lib.shellcheck.report import format_report, shell_report, wall_sets
from midsurf_lib.shellcheck.sources import PAIRING_SOURCES, groups_for, read_groups_file
from midsurf_lib.shellcheck.thickness import ThicknessSummary, print_thickness, wall_thickness

__all__ = [
    "PAIRING_SOURCES",
    "BEST_CANDIDATES",
    "BEST_CHOICES",
    "DEFAULT_MAX_ELEMENTS",
    "SOLID_DOF_PER_VOLUME",
    "ThicknessSummary",
    "read_groups_file",
    "groups_for",
    "shell_quality_key",
    "best_shell",
    "best_rule_shell",
    "wall_thickness",
    "print_thickness",
    "default_element_size",
    "build_shell",
    "ReadShell",
    "read_shell",
    "VOLUME_BAND",
    "cheap_checks",
    "shell_verdict",
    "wall_cracks",
    "near_mechanisms",
    "wall_sets",
    "shell_report",
    "format_report",
    "estimate_solid_dof",
    "modal_check",
    "modal_markdown",
    "modal_figure",
    "lumps_figure",
]
