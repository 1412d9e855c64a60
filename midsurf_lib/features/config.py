"""The feature configuration and its cache key.

:class:`FeatureConfig` holds every choice of the feature extraction; :func:`config_key`
hashes it (with the sampling configuration and :data:`FEATURE_VERSION`) into the short
key that names cache entries, so a changed choice never reads a stale entry.

>>> config_key(FeatureConfig()) == config_key(FeatureConfig(rays_per_face=512))
True
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass

from midsurf_lib.brep import SampleConfig

__all__ = ["FEATURE_VERSION", "FeatureConfig", "config_key"]

#: Version of the feature definitions; part of every cache key.
#: 2: bundles carry the face widths ``2 A / P`` (``PairFeatures.face_width``).
#: 3: and the widths of smooth-joined patches (``PairFeatures.patch_width``).
#: 4: and each pair's opposing-ray coverage and ray gauge (``PairFeatures.gauge``).
#: 5: and the wall labeller's reading of each pair (``PairFeatures.labeller``, ``ray-gauge-4``).
FEATURE_VERSION = 5


def config_key(config, sample_config=None) -> str:
    """Short (12 hex) hash of the feature and sampling configuration.

    ``sample_config`` defaults to ``config.sample``; pass the model's own
    :class:`~midsurf_lib.brep.SampleConfig` when it was sampled differently.
    """
    fc = asdict(config)
    fc["sample"] = asdict(sample_config if sample_config is not None else config.sample)
    blob = json.dumps({"version": FEATURE_VERSION, "config": fc}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:12]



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
    gauge_angle_deg : float
        A ray's first hit counts as *opposing* (``PairFeatures.gauge``) when the exit
        face's outward normal is within this angle of the ray (30 degrees, as the
        real-part labeller).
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
    gauge_angle_deg: float = 30.0
    coarse_points: int = 16
    refine_radius: float = 0.25
    refine_thickness: float = 8.0
    refine_points: int = 4
    refine_triangles: int = 12
    curvature_tol: float = 1e-6
    min_valid_uv: int = 1
    sample: SampleConfig = SampleConfig()
