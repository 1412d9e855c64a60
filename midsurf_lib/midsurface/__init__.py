"""Mid-surface construction: opposing face groups -> one connected shell mesh with thickness.

For every group ``(A, B)`` of opposing faces (:mod:`midsurf_lib.compose`), the mid-surface
is the locus of the paper's Eq. (1), ``(1 - alpha) Dist(P, A) = alpha Dist(P, B)``
(Section 3.1): ``alpha = 0`` lies on side A, ``alpha = 1`` on side B, ``0.5`` (default)
is the centred mid-surface. The patches of all groups are then joined at the junctions
(T, L, corners, bends) so that the shell model is one connected structure wherever the
solid is, and exported for FEA (VTU, Abaqus ``.inp``, Nastran ``.bdf``).

Algorithm
---------
1. **Side choice.** Inward rays from the model's area samples of each side (Embree via
   ``embreex``) measure the fraction of the side that *sees* the other side (first hit
   on a face of the other side, hit normal opposing). The side with the larger covered
   fraction is meshed; near-ties go to the side made of fewer connected faces, then to
   A. Lateral faces (in no group) produce no surface.
2. **Remeshing.** The chosen sides are meshed with gmsh on the exact B-Rep surfaces at
   element size ``h`` (``MidSurfaceConfig.element_size``, by default
   ``size_per_thickness`` times the smallest group thickness, coarsened if the mesh
   would exceed ``max_elements``). Node normals are the exact surface normals, turned
   outward with the model's outward-wound tessellation.
3. **Projection and trimming.** Every node ``p`` with outward normal ``n`` casts a ray
   along ``-n``. It *sees* the other side when the first hit is a face of that side with
   an opposing normal; the hit distance ``t`` is refined on the exact surface (plane
   intersection for planar faces, gmsh closest point plus tangent plane otherwise). The
   node moves to ``p - a t n`` with ``a = alpha`` when meshing side A and ``1 - alpha``
   for side B. Triangles whose three nodes see the other side are kept, and triangles
   straddling the trim line are clipped at the crossing found by bisection with rays:
   the patch is trimmed to where the sides oppose, along a clean line. Groups whose
   sides never oppose are skipped and reported (``ShellModel.failed_groups``). A
   triangle carries the mean of its nodes'
   thicknesses (the median where they differ by more than 10 %, so a thickness step is
   not smeared). Curved walls follow the curvature because every node moves along its
   own normal.
4. **Joining** (``join=True``). Each group's mesh is split into connected *pieces*. For
   each boundary edge of a piece, the outward in-surface direction ``d`` is intersected
   with the tangent plane of every other piece nearby (within ``join_reach`` times the
   larger thickness, at an angle of at least ``min_join_angle_deg``); the nearest plane
   wins. Boundary nodes move to their plane along ``d`` (one plane) or to the point
   where their own surface meets two planes (corners of three walls). This is the
   *extend and trim* rule: for planar walls the nodes land exactly on the intersection
   line of the mid-planes (extension up to ``join_reach`` thicknesses, which also
   bridges unpaired fillets, and pull-back of an overshoot by at most half a
   thickness). Only pieces adjacent in the solid are joined. Nodes closer
   than ``weld_tol`` times the thickness are then welded and every boundary node lying
   on another piece's boundary edge is inserted into that edge (the triangle is split),
   so the junction is conforming: T-junctions share nodes between all three pieces.
   Tangent junctions (a flange meeting a bend) need no extension; welding and stitching
   connect them. Parallel walls that continue with an offset (a joggle, separately
   paired steps) are connected by a ruled strip between their facing boundaries.
5. **Gap report.** Two pieces form a junction when their faces are adjacent in the
   solid (sharing an edge, directly or through a lateral face) and their boundaries
   come within ``gap_window`` thicknesses of each other (adjacency through a lateral
   face counts only when no third piece links the two directly). For every junction the smallest distance
   between the two boundaries is measured (0 when they share nodes); junctions whose
   pieces share no node, touching or not, are listed in :attr:`ShellModel.gaps`.
   :attr:`ShellModel.n_components` counts connected components.

With ``join=False`` step 4 is skipped, which demonstrates an open junction: on an
L-bracket each flange ends half a thickness short of the other mid-plane and the gap
between the two patch boundaries is ``t / sqrt(2)``.

Examples
--------
>>> import cadquery as cq
>>> from midsurf_lib.brep import model_from_shape
>>> model = model_from_shape(cq.Workplane().box(100, 60, 2).solids().val())
>>> top = int(model.centroid[:, 2].argmax()); bottom = int(model.centroid[:, 2].argmin())
>>> shell = build_midsurface(model, [((top,), (bottom,))])
>>> shell.n_components, round(float(shell.thickness.mean()), 6), round(float(abs(shell.nodes[:, 2]).max()), 6)
(1, 2.0, 0.0)
"""

from midsurf_lib.midsurface.build import build_midsurface
from midsurf_lib.midsurface.complete import complete_groups
from midsurf_lib.midsurface.config import MidSurfaceConfig
from midsurf_lib.midsurface.result import Gap, GroupInfo, ShellModel, cluster_thickness, thickness_classes

__all__ = [
    "complete_groups",
    "MidSurfaceConfig",
    "Gap",
    "GroupInfo",
    "ShellModel",
    "build_midsurface",
    "thickness_classes",
    "cluster_thickness",
]
