"""``compute_features``: every pair and node feature of one model, in pair order."""

from __future__ import annotations

import numpy as np

from midsurf_lib.features import criteria, labeller, shape, topology
from midsurf_lib.features.bundle import PairFeatures, pair_index
from midsurf_lib.features.config import FeatureConfig, config_key

__all__ = ["compute_features"]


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
        ``edge_attr`` [2E, 4]; ``dist`` [N, N]; ``overlap`` [N, N]; ``min_dist`` [N, N]; ``face_width``, ``patch_width`` [N];
        ``gauge`` [P, 3]; ``labeller`` [P, 8].
    """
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
        gauge_angle_deg=config.gauge_angle_deg,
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
        face_width=shape.face_widths(model).astype(np.float32),
        patch_width=shape.patch_widths(model).astype(np.float32),
        gauge=crit["gauge"].astype(np.float32),
        labeller=labeller.pair_measurements(model).astype(np.float32),
    )
