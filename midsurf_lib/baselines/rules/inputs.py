"""The arrays every rule pipeline reads from a model and its pair features."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from midsurf_lib.errors import MidSurfError
from midsurf_lib.features.bundle import CRIT_NORMAL, PairFeatures

@dataclass(frozen=True, eq=False)
class _Inputs:
    """The dense matrices every pipeline reads, checked once."""

    n: int
    diag: float
    d: np.ndarray  # [N, N] min distance, mm
    cos: np.ndarray  # [N, N] normal cosine
    o: np.ndarray  # [N, N] directional overlap
    omin: np.ndarray  # [N, N]
    omax: np.ndarray  # [N, N]
    hops: np.ndarray  # [N, N]
    area: np.ndarray  # [N]
    iu: tuple  # triu indices


def _inputs(model, features) -> _Inputs:
    name = getattr(model, "name", "model")
    if not all(hasattr(model, a) for a in ("n_faces", "area", "adj_edges", "diag")):
        raise MidSurfError(
            f"rule-based pipeline: expected a Model, got {type(model).__name__}"
        )
    if not isinstance(features, PairFeatures):
        raise MidSurfError(
            f"{name}: features must be a PairFeatures bundle, got {type(features).__name__}"
        )
    n = int(model.n_faces)
    if features.n_faces != n:
        raise MidSurfError(
            f"{name}: feature bundle '{features.name}' has {features.n_faces} faces but the model has {n}; "
            "they belong to different models"
        )
    p = n * (n - 1) // 2
    arrays = {
        "min_dist": (features.min_dist, (n, n)),
        "overlap": (features.overlap, (n, n)),
        "dist": (features.dist, (n, n)),
        "criteria": (features.criteria, (p, 4)),
    }
    for key, (arr, shp) in arrays.items():
        arr = np.asarray(arr)
        if arr.shape != shp:
            raise MidSurfError(
                f"{name}: features '{key}' has shape {arr.shape}, expected {shp}"
            )
        if not np.all(np.isfinite(arr)):
            bad = int((~np.isfinite(arr)).sum())
            raise MidSurfError(
                f"{name}: features '{key}' contain {bad} NaN/inf value(s)"
            )
    if np.any(np.asarray(features.min_dist) < 0):
        raise MidSurfError(f"{name}: features 'min_dist' hold negative distances")
    o_arr = np.asarray(features.overlap)
    if np.any(o_arr < -1e-6) or np.any(o_arr > 1 + 1e-6):
        raise MidSurfError(f"{name}: features 'overlap' hold values outside [0, 1]")
    area = np.asarray(model.area, dtype=float)
    if area.shape != (n,) or not np.all(np.isfinite(area)):
        raise MidSurfError(f"{name}: model face areas are missing or not finite")
    iu = np.triu_indices(n, 1)
    d = np.asarray(features.min_dist, dtype=float)
    d = 0.5 * (d + d.T)
    cos = np.zeros((n, n))
    cos[iu] = features.criteria[:, CRIT_NORMAL]
    cos = cos + cos.T
    o = np.asarray(features.overlap, dtype=float)
    return _Inputs(
        n=n,
        diag=float(model.diag),
        d=d,
        cos=cos,
        o=o,
        omin=np.minimum(o, o.T),
        omax=np.maximum(o, o.T),
        hops=np.asarray(features.dist),
        area=area,
        iu=iu,
    )


def _adjacency_lists(model, n: int) -> list[set]:
    adj = [set() for _ in range(n)]
    for a, b in np.asarray(model.adj_edges, dtype=np.int64).reshape(-1, 2):
        if a != b:
            adj[int(a)].add(int(b))
            adj[int(b)].add(int(a))
    return adj


def _antiparallel(cos: np.ndarray, tau_n_deg: float) -> np.ndarray:
    """``180 - angle <= tau_n``, i.e. ``cos <= -cos(tau_n)`` (with a tiny slack)."""
    return cos <= -math.cos(math.radians(tau_n_deg)) + 1e-9
