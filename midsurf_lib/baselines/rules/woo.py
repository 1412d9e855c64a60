"""The Woo-style pipeline: split the solid into cells with extended face planes, pair faces across cells.

The Open CASCADE cell splitter is :mod:`~midsurf_lib.baselines.rules.woo_cells` (imported
when the pipeline runs).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from midsurf_lib.baselines.rules.config import WooConfig
from midsurf_lib.baselines.rules.inputs import _Inputs, _antiparallel, _inputs
from midsurf_lib.baselines.rules.merge import _merge, _pack
from midsurf_lib.baselines.rules.result import RuleResult
from midsurf_lib.baselines.rules.thickness import _detect
from midsurf_lib.features.bundle import PairFeatures

__all__ = ["run_woo"]


def _woo_pairs(model, x: _Inputs, config: WooConfig, t0: float):
    """Split, pair within cells; ``(pairs [K, 2], info, failed, reason)`` (no merge)."""
    from midsurf_lib.baselines.rules import woo_cells

    info: dict = {}
    if config.t_const is not None:
        t = float(config.t_const)
    else:
        modes = _detect(x, config.thickness)
        info["thickness_modes"] = modes.values.tolist()
        t = modes.dominant
    info["thickness"] = t
    empty = np.zeros((0, 2), dtype=np.int64)
    if t is None:
        info["note"] = "no thickness mode"
        return empty, info, False, ""
    deadline = t0 + config.time_limit_s
    try:
        cells = woo_cells.split_cells(model, config, deadline=deadline)
        info.update(
            n_tools=cells.n_tools,
            n_unextended=cells.n_skipped,
            n_cells=len(cells.cells),
            split_seconds=cells.seconds,
        )
        allowed = (
            _antiparallel(x.cos, config.tau_n)
            & (x.omax >= config.tau_o)
            & (x.d <= t * (1.0 + config.tol) + 1e-9 * x.diag)
        )
        found = woo_cells.pair_cells(
            cells, t, config.tol, allowed, face_dist=x.d, deadline=deadline
        )
    except woo_cells.WooFailure as exc:
        info["failure"] = str(exc)
        return empty, info, True, str(exc)
    pairs = np.array(sorted(found), dtype=np.int64).reshape(-1, 2)
    info["n_pairs"] = len(pairs)
    return pairs, info, False, ""


def run_woo(
    model,
    features: PairFeatures,
    config: WooConfig = WooConfig(),
    _cache: dict | None = None,
) -> RuleResult:
    """Woo-style divide-and-conquer pipeline (paper Sec. 6.4.1, after Woo et al. 2014).

    The solid is split into cells at its concave edges (OCCT ``BRepAlgoAPI_Splitter``
    with the extended surfaces of the faces meeting at concave edges as tools, see
    :func:`midsurf_lib.baselines.rules.woo_cells.split_cells`); within each cell, two face pieces
    coming from different original faces pair when their distance is within
    ``tol * t`` of the single constant thickness ``t``, their faces' normals are
    antiparallel within ``tau_n`` and they see each other (``tau_o``). Pairs are mapped
    back to the original face ids and greedily merged. A splitter failure, too many
    tools or cells, or the time limit gives ``failed=True`` and no pairs.

    Surfaces that cannot be extended (B-splines are kept within their own parameter
    bounds) cut little or nothing; ``info`` reports the tools and cells.
    """
    t0 = time.perf_counter()
    x = _inputs(model, features)
    key = replace(config, order="id", seed=0, merge="reject")
    if _cache is not None and key in _cache:
        pairs, info, failed, reason = _cache[key]
        info = dict(info, cached=True)
    else:
        pairs, info, failed, reason = _woo_pairs(model, x, config, t0)
        if _cache is not None:
            _cache[key] = (pairs, info, failed, reason)
    if failed or not len(pairs):
        return _pack(
            "woo",
            model,
            x,
            pairs,
            np.zeros(len(pairs), dtype=bool),
            [],
            t0,
            None,
            info,
            config,
            failed=failed,
            reason=reason,
        )
    pairs, accepted, groups, _ = _merge(x, pairs, config)
    return _pack("woo", model, x, pairs, accepted, groups, t0, None, info, config)
