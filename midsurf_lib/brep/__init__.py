"""B-Rep layer: STEP in/out, canonical face ids, per-face samples, face adjacency.

This is the only package of the kit (with ``synth/`` and the Woo-style baseline, which
build or split solids) that touches Open CASCADE objects. Everything downstream receives
a :class:`Model`: a frozen bundle of NumPy arrays indexed by canonical face id.

Canonical face ids
------------------
Face ``i`` is the ``i``-th face met by ``TopExp_Explorer(shape, TopAbs_FACE)``, keeping
the first occurrence and dropping later faces that are ``IsSame`` as an earlier one.
This is the order of ``TopTools_IndexedMapOfShape`` filled by ``TopExp.MapShapes_s``
and of occwl's ``EntityMapper``, which the MidSurf annotation tool and data loader use.
Writing a shape to STEP and reading it back preserves the order (tested).

Orientation
-----------
Normals are *outward*: the surface normal is flipped when the face is ``REVERSED`` in
the solid. Triangles of the tessellation are wound counter-clockwise seen from outside.

Convexity of an edge shared by faces ``f1`` and ``f2`` (see :func:`~midsurf_lib.brep.adjacency.edge_convexity`):
with ``t`` the edge tangent oriented as the edge is used in ``f1`` (material on the
left of the boundary when looking along the outward normal), ``s = (n1 x n2) . t``;
the edge is *smooth* when the angle between the two outward normals is below
``AdjacencyConfig.smooth_angle_deg`` (default 1 degree), else *convex* when ``s > 0``
and *concave* otherwise. The dihedral angle stored is the angle between the outward
normals (0 for smooth, pi/2 for a box edge).

Modules
-------
:mod:`~midsurf_lib.brep.model` (``Model``, ``SampleConfig``; no OCP),
:mod:`~midsurf_lib.brep.step` (STEP in and out, solid selection, the face map),
:mod:`~midsurf_lib.brep.sampling` (per-face triangulations and UV samples),
:mod:`~midsurf_lib.brep.adjacency` (shared edges, convexity, dihedral angles),
:mod:`~midsurf_lib.brep.build` (``load_step``, ``model_from_shape``) and
:mod:`~midsurf_lib.brep.timing` (the OCCT-only reference time).

Imports
-------
Only :mod:`~midsurf_lib.brep.model` (no OCP) is imported with the package; the names
that need Open CASCADE (``load_step``, ``save_step``, ``file_hash``, ...) import their
module on first use, so code that only needs ``Model``, ``SURFACE_TYPES`` or
``SampleConfig`` (the features of a cached model, the scorer) does not load OCP's
bindings (0.8-1.7 s of start-up on the development machine, ``python -X importtime``).
"""

import importlib

from midsurf_lib.brep.model import CONVEXITY, CURVE_TYPES, SURFACE_TYPES, Model, SampleConfig

#: Public names of the OCP modules, imported on first use (PEP 562).
_LAZY = {
    "load_step": "build",
    "iter_step_solids": "build",
    "model_from_shape": "build",
    "save_step": "step",
    "read_step_shape": "step",
    "face_map": "step",
    "select_solid": "step",
    "file_hash": "step",
    "occt_baseline_seconds": "timing",
}


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "SURFACE_TYPES",
    "CURVE_TYPES",
    "CONVEXITY",
    "SampleConfig",
    "Model",
    "load_step",
    "iter_step_solids",
    "model_from_shape",
    "save_step",
    "read_step_shape",
    "face_map",
    "select_solid",
    "file_hash",
    "occt_baseline_seconds",
]
