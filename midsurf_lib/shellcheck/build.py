"""The shell of a grouping: default element size and the joined mid-surface.

``h = clip(L / 80, t, 4 t)`` from the dominant wall thickness ``t`` and the bounding-box
diagonal ``L`` (:func:`default_element_size`), with a budget of
:data:`DEFAULT_MAX_ELEMENTS` triangles on top; :func:`build_shell` calls
:func:`midsurf_lib.midsurface.build_midsurface` with them.
"""

from __future__ import annotations

import math

import numpy as np

from midsurf_lib.errors import MidSurfError

__all__ = ["DEFAULT_MAX_ELEMENTS", "default_element_size", "build_shell"]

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
    part, else the groups' median side distance). Returns the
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
    return build_midsurface(model, comp, config=cfg)
