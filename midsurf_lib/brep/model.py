"""``Model``: the frozen bundle of NumPy arrays a solid becomes, and ``SampleConfig``, how it is sampled.

Nothing here touches Open CASCADE: every array is indexed by canonical face id (see
:mod:`midsurf_lib.brep`), and the model is what every stage past the B-Rep layer reads.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from midsurf_lib.errors import MidSurfError

__all__ = ["CONVEXITY", "CURVE_TYPES", "Model", "SURFACE_TYPES", "SampleConfig"]


SURFACE_TYPES = (
    "plane",
    "cylinder",
    "cone",
    "sphere",
    "torus",
    "bezier",
    "bspline",
    "revolution",
    "extrusion",
    "offset",
    "other",
)
#: Curve-type names, indexed by ``Model.outer_edge_types`` columns (GeomAbs_CurveType order).
CURVE_TYPES = (
    "line",
    "circle",
    "ellipse",
    "hyperbola",
    "parabola",
    "bezier",
    "bspline",
    "offset",
    "other",
)
#: Edge convexity codes used in ``Model.adj_convexity``.
CONVEXITY = {"concave": -1, "smooth": 0, "convex": 1}


@dataclass(frozen=True)
class SampleConfig:
    """How a model is sampled and tessellated.

    Attributes
    ----------
    uv_grid : int
        Points per parameter direction of the UV grid (UV-Net uses 10).
    n_surface_samples : int
        Area-weighted surface samples per face (drawn on the tessellation).
    linear_deflection : float
        Tessellation chordal tolerance as a fraction of the bounding-box diagonal ``L``.
    max_linear_deflection : float
        Absolute cap on the chordal tolerance, in model units (mm). Thin walls need the
        tessellation finer than their thickness for distances and rays to be meaningful.
    angular_deflection : float
        Tessellation angular tolerance in radians.
    smooth_angle_deg : float
        Edges whose outward normals differ by less than this are *smooth*.
    min_face_area : float
        Faces with area below ``min_face_area * L**2`` are degenerate (an error).
    seed : int
        Seed of the area-weighted sampler (results are deterministic).
    """

    uv_grid: int = 10
    n_surface_samples: int = 64
    linear_deflection: float = 1e-3
    max_linear_deflection: float = 0.05
    angular_deflection: float = 0.2
    smooth_angle_deg: float = 1.0
    min_face_area: float = 1e-12
    seed: int = 0


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Model:
    """An immutable thin-walled B-Rep model, as arrays indexed by canonical face id.

    Shapes use ``N`` faces, ``G`` UV-grid points per direction, ``S`` surface samples per
    face, ``V`` tessellation vertices, ``T`` triangles and ``E`` adjacency edges.

    Attributes
    ----------
    name, source : str
        Model name and the file it came from (``""`` for in-memory shapes).
    content_hash : str
        SHA-256 of the STEP file's bytes (or of the exported STEP for in-memory shapes).
    surface_type : int array [N]
        Index into :data:`SURFACE_TYPES`.
    area : float array [N]
    centroid : float array [N, 3]
    bbox : float array [N, 2, 3]
        Per-face axis-aligned box, ``[min, max]``.
    uv_points, uv_normals : float arrays [N, G, G, 3]
        UV-grid sample over the face's parameter bounds; normals outward and unit.
    uv_mask : bool array [N, G, G]
        True where the grid point lies inside the trimmed face.
    uv_gauss, uv_mean : float arrays [N, G, G]
        Gaussian and mean curvature at the grid points (0 where undefined); the mean
        curvature sign follows the outward normal.
    sample_points, sample_normals : float arrays [N, S, 3]
        Area-weighted samples on the face's triangles with outward unit normals.
    tri_vertices : float array [V, 3]
    tri_faces : int array [T, 3]
        Outward-wound triangles.
    tri_face_id : int array [T]
        Face id of each triangle.
    outer_edge_types : int array [N, len(CURVE_TYPES)]
        Counts of edge curve types on the outer wire.
    n_outer_edges, n_inner_loops, n_inner_edges : int arrays [N]
    outer_length, inner_length : float arrays [N]
        Total edge length of the outer wire and of all inner wires.
    adj_edges : int array [E, 2]
        Face-adjacency graph: one row ``(i, j)``, ``i < j``, per pair of distinct faces
        sharing at least one B-Rep edge.
    adj_convexity : int array [E]
        :data:`CONVEXITY` code of the pair (majority over the shared edges, by length).
    adj_dihedral : float array [E]
        Angle between outward normals at the shared edges, radians (length-weighted mean).
    adj_length : float array [E]
        Total length of the shared edges.
    self_adjacent : bool array [N]
        Faces that share an edge with themselves (seam edges of closed surfaces).
    diag : float
        Bounding-box diagonal ``L`` of the solid.
    volume, total_area : float
    bounds : float array [2, 3]
    config : SampleConfig
    shape : TopoDS_Shape
    unmeshed_faces : tuple of int
        Faces that no deflection could tessellate (see :func:`_remesh_face`): their
        triangles are a placeholder grid over the face's UV samples, and the pairing
        pipeline keeps them lateral (never paired).
        The solid itself, for B-Rep-level code only (builders, splitters). Everything
        past the B-Rep layer uses the arrays.
    """

    name: str
    source: str
    content_hash: str
    surface_type: np.ndarray
    area: np.ndarray
    centroid: np.ndarray
    bbox: np.ndarray
    uv_points: np.ndarray
    uv_normals: np.ndarray
    uv_mask: np.ndarray
    uv_gauss: np.ndarray
    uv_mean: np.ndarray
    sample_points: np.ndarray
    sample_normals: np.ndarray
    tri_vertices: np.ndarray
    tri_faces: np.ndarray
    tri_face_id: np.ndarray
    outer_edge_types: np.ndarray
    n_outer_edges: np.ndarray
    n_inner_loops: np.ndarray
    n_inner_edges: np.ndarray
    outer_length: np.ndarray
    inner_length: np.ndarray
    adj_edges: np.ndarray
    adj_convexity: np.ndarray
    adj_dihedral: np.ndarray
    adj_length: np.ndarray
    self_adjacent: np.ndarray
    diag: float
    volume: float
    total_area: float
    bounds: np.ndarray
    config: SampleConfig
    shape: Any = field(repr=False, compare=False)
    unmeshed_faces: tuple = field(default=(), compare=False)

    @property
    def n_faces(self) -> int:
        """Number of faces ``N``."""
        return int(self.area.shape[0])

    @property
    def n_pairs(self) -> int:
        """Number of unordered face pairs ``N (N - 1) / 2``."""
        n = self.n_faces
        return n * (n - 1) // 2

    def face_mesh(self, face_id: int) -> tuple[np.ndarray, np.ndarray]:
        """Vertices and triangles of one face (triangles index the returned vertices)."""
        self.check_face_id(face_id)
        tris = self.tri_faces[self.tri_face_id == face_id]
        used, inverse = np.unique(tris, return_inverse=True)
        return self.tri_vertices[used], inverse.reshape(-1, 3)

    def check_face_id(self, face_id: int) -> None:
        """Raise :class:`MidSurfError` when ``face_id`` is not a face of this model."""
        if not (0 <= int(face_id) < self.n_faces):
            raise MidSurfError(
                f"{self.name}: face id {face_id} out of range (model has {self.n_faces} faces, ids 0..{self.n_faces - 1})"
            )

    def describe(self) -> str:
        """A few lines summarising the model (used by ``midsurf info`` and the demo)."""
        types = np.bincount(self.surface_type, minlength=len(SURFACE_TYPES))
        type_txt = ", ".join(f"{SURFACE_TYPES[k]} {c}" for k, c in enumerate(types) if c)
        conv = {v: k for k, v in CONVEXITY.items()}
        cc = np.bincount(self.adj_convexity + 1, minlength=3)
        conv_txt = ", ".join(f"{conv[k - 1]} {c}" for k, c in enumerate(cc))
        lo, hi = self.bounds
        return "\n".join(
            [
                f"model {self.name}: {self.n_faces} faces, {self.n_pairs} unordered pairs",
                f"  size {hi[0] - lo[0]:.2f} x {hi[1] - lo[1]:.2f} x {hi[2] - lo[2]:.2f}, diagonal L = {self.diag:.2f}",
                f"  volume {self.volume:.2f}, area {self.total_area:.2f}",
                f"  surfaces: {type_txt}",
                f"  adjacency: {len(self.adj_edges)} face pairs ({conv_txt})",
                f"  tessellation: {len(self.tri_vertices)} vertices, {len(self.tri_faces)} triangles"
                + (f" (faces {list(self.unmeshed_faces)} not tessellated: kept lateral)" if self.unmeshed_faces else ""),
            ]
        )
