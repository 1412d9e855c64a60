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
"""

from midsurf_lib.brep.build import iter_step_solids, load_step, model_from_shape
from midsurf_lib.brep.model import CONVEXITY, CURVE_TYPES, SURFACE_TYPES, Model, SampleConfig
from midsurf_lib.brep.step import face_map, file_hash, read_step_shape, save_step, select_solid
from midsurf_lib.brep.timing import occt_baseline_seconds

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
