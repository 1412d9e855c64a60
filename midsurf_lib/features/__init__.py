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
from midsurf_lib.features.compute import compute_features
from midsurf_lib.features.config import FeatureConfig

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


def load_or_compute(step_path, cache_dir, config: FeatureConfig = FeatureConfig()) -> PairFeatures:
    """Features of a STEP file, from the cache when present (see :mod:`.cache`)."""
    from midsurf_lib.features.cache import load_or_compute as _impl

    return _impl(step_path, cache_dir, config)


def build_cache(paths, cache_dir, config: FeatureConfig = FeatureConfig(), jobs: int = 2, scheduler=None, progress=True):
    """Build the cache for many STEP files (see :func:`.cache.build_cache`)."""
    from midsurf_lib.features.cache import build_cache as _impl

    return _impl(paths, cache_dir, config, jobs=jobs, scheduler=scheduler, progress=progress)
