"""Pair features of a model: criteria, shape vector, attributed topology, eta.

``compute_features(model, config)`` turns a :class:`~midsurf_lib.brep.Model` into a
:class:`~midsurf_lib.features.bundle.PairFeatures` bundle covering all ``N (N - 1) / 2``
unordered face pairs (no candidate pruning):

- :mod:`~midsurf_lib.features.criteria`: ``c_ij = [d_ij / L, n_ij, min o, max o]``;
- :mod:`~midsurf_lib.features.shape`: ``x_ij`` (7 comparisons + 3 availability flags);
- :mod:`~midsurf_lib.features.topology`: node/edge attributes, hop distances ``D``,
  all-shortest-route sizes and ``eta_ij``;
- :mod:`~midsurf_lib.features.cache`: on-disk cache keyed by the STEP content hash and
  the configuration (:func:`load_or_compute`, :func:`build_cache`).

>>> import cadquery as cq
>>> from midsurf_lib.brep import model_from_shape
>>> feats = compute_features(model_from_shape(cq.Workplane().box(100, 60, 2)))
>>> feats.criteria.shape, feats.shape.shape, feats.eta.shape
((15, 4), (15, 10), (15, 4))
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from midsurf_lib.brep import SampleConfig
from midsurf_lib.features.bundle import (
    AVAIL_INNER,
    AVAIL_OUTER,
    AVAIL_SURFACE,
    CRIT_DIST,
    CRIT_NORMAL,
    CRIT_OVERLAP_MAX,
    CRIT_OVERLAP_MIN,
    CRITERIA_NAMES,
    EDGE_ATTR_NAMES,
    ETA_NAMES,
    SHAPE_AVAIL,
    SHAPE_CMP,
    SHAPE_NAMES,
    PairFeatures,
    pair_index,
    pair_position,
    route_mask,
)

__all__ = [
    "FeatureConfig",
    "compute_features",
    "load_or_compute",
    "build_cache",
    "PairFeatures",
    "pair_index",
    "pair_position",
    "route_mask",
    "CRITERIA_NAMES",
    "CRIT_DIST",
    "CRIT_NORMAL",
    "CRIT_OVERLAP_MIN",
    "CRIT_OVERLAP_MAX",
    "SHAPE_NAMES",
    "SHAPE_CMP",
    "SHAPE_AVAIL",
    "AVAIL_SURFACE",
    "AVAIL_OUTER",
    "AVAIL_INNER",
    "ETA_NAMES",
    "EDGE_ATTR_NAMES",
]


@dataclass(frozen=True)
class FeatureConfig:
    """Every choice of the feature extraction (the cache key hashes all of it).

    Attributes
    ----------
    rays_per_face : int
        Target number of stratified inward rays per face for the overlaps and normal
        cosines (``criteria``). 512 keeps the overlap quadrature error well under 1 %.
    ray_eps : float
        Ray start offset inside the solid, fraction of the diagonal ``L``.
    ray_backend : str
        ``"embree"`` (default) or ``"numpy"`` (brute-force reference, small models only).
    coarse_points : int
        Samples per face in the coarse all-pairs distance pass.
    refine_radius, refine_thickness : float
        Pairs whose distance lower bound is below
        ``min(refine_radius * L, refine_thickness * t)`` (``t`` = median inward ray
        path, the typical wall thickness) get refined distances; farther pairs keep the
        coarse value (error bound in :mod:`~midsurf_lib.features.criteria`).
    refine_points, refine_triangles : int
        Points per face and partner, and nearest triangles per point, of the exact
        point-to-triangle pass.
    curvature_tol : float
        ``|K| L^2`` above which a UV point counts as positively / negatively curved.
    min_valid_uv : int
        UV points inside the trimmed face needed for surface evidence to be available.
    sample : SampleConfig
        How STEP files are sampled when the cache loads them (:func:`load_or_compute`).
    """

    rays_per_face: int = 512
    ray_eps: float = 1e-5
    ray_backend: str = "embree"
    coarse_points: int = 16
    refine_radius: float = 0.25
    refine_thickness: float = 8.0
    refine_points: int = 4
    refine_triangles: int = 12
    curvature_tol: float = 1e-6
    min_valid_uv: int = 1
    sample: SampleConfig = SampleConfig()


def compute_features(model, config: FeatureConfig = FeatureConfig()) -> PairFeatures:
    """All pair and node features of one model.

    Parameters
    ----------
    model : Model
    config : FeatureConfig

    Returns
    -------
    PairFeatures
        ``criteria`` [P, 4], ``shape`` [P, 10], ``eta`` [P, 4] in
        :func:`pair_index` order; ``node_attr`` [N, F]; ``edge_index`` [2, 2E];
        ``edge_attr`` [2E, 4]; ``dist`` [N, N]; ``overlap`` [N, N]; ``min_dist`` [N, N].
    """
    from midsurf_lib.features import criteria, shape, topology
    from midsurf_lib.features.cache import config_key

    n = model.n_faces
    pairs = pair_index(n)
    crit = criteria.criteria_matrices(
        model,
        rays_per_face=config.rays_per_face,
        ray_eps=config.ray_eps,
        coarse_points=config.coarse_points,
        refine_radius=config.refine_radius,
        refine_points=config.refine_points,
        refine_thickness=config.refine_thickness,
        refine_triangles=config.refine_triangles,
        backend=config.ray_backend,
    )
    desc = shape.face_shape_descriptors(model, config.curvature_tol, config.min_valid_uv)
    x = shape.shape_vectors(desc, pairs)
    dist = topology.hop_distances(n, model.adj_edges)
    routes = topology.route_sizes(dist)
    eta = topology.eta_features(dist, model.adj_edges, routes, pairs)
    node_attr = topology.node_attributes(model, dist)
    edge_index, edge_attr = topology.edge_features(model)
    overlap = crit["overlap"].astype(np.float32)
    np.fill_diagonal(overlap, 0.0)
    return PairFeatures(
        name=model.name,
        n_faces=n,
        diag=float(model.diag),
        criteria=crit["criteria"].astype(np.float32),
        shape=x.astype(np.float32),
        eta=eta.astype(np.float32),
        node_attr=node_attr,
        node_attr_names=topology.NODE_ATTR_NAMES,
        edge_index=edge_index,
        edge_attr=edge_attr,
        dist=dist,
        overlap=overlap,
        min_dist=crit["min_dist"].astype(np.float32),
        config_key=config_key(config, model.config),
    )


def load_or_compute(step_path, cache_dir, config: FeatureConfig = FeatureConfig()) -> PairFeatures:
    """Features of a STEP file, from the cache when present (see :mod:`.cache`)."""
    from midsurf_lib.features.cache import load_or_compute as _impl

    return _impl(step_path, cache_dir, config)


def build_cache(paths, cache_dir, config: FeatureConfig = FeatureConfig(), jobs: int = 2, scheduler=None, progress=True):
    """Build the cache for many STEP files (see :func:`.cache.build_cache`)."""
    from midsurf_lib.features.cache import build_cache as _impl

    return _impl(paths, cache_dir, config, jobs=jobs, scheduler=scheduler, progress=progress)
