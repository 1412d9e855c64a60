"""The classical pipeline: one global wall thickness, antiparallel normals, mutual overlap."""

from __future__ import annotations

import time

import numpy as np

from midsurf_lib.baselines.rules.config import ClassicalConfig
from midsurf_lib.baselines.rules.inputs import _antiparallel, _inputs
from midsurf_lib.baselines.rules.merge import _margin_score, _merge, _pack
from midsurf_lib.baselines.rules.result import RuleResult
from midsurf_lib.features.bundle import PairFeatures

__all__ = ["run_classical"]


def run_classical(
    model, features: PairFeatures, config: ClassicalConfig = ClassicalConfig()
) -> RuleResult:
    """Classical criteria pairing (distance, normal, min overlap) with a greedy merge.

    Parameters
    ----------
    model : Model
    features : PairFeatures
        The model's feature bundle.
    config : ClassicalConfig

    Returns
    -------
    RuleResult
        ``info`` holds ``t_wall`` (mm) and the number of pairs passing each test.
    """
    t0 = time.perf_counter()
    x = _inputs(model, features)
    t_wall = (
        float(config.t_wall)
        if config.t_wall is not None
        else config.t_wall_rel * x.diag
    )
    i, j = x.iu
    pass_d = x.d[i, j] <= t_wall
    pass_n = _antiparallel(x.cos[i, j], config.tau_n)
    pass_o = x.omin[i, j] >= config.tau_o
    ok = pass_d & pass_n & pass_o
    pairs = np.stack([i[ok], j[ok]], axis=1)
    pairs, accepted, groups, _ = _merge(x, pairs, config)
    scores = _margin_score(
        x,
        1.0 - x.d / t_wall,
        config.tau_n,
        (x.omin - config.tau_o) / max(1.0 - config.tau_o, 1e-12),
    )
    info = {
        "t_wall": t_wall,
        "n_pass_distance": int(pass_d.sum()),
        "n_pass_normal": int(pass_n.sum()),
        "n_pass_overlap": int(pass_o.sum()),
        "n_pairs": int(ok.sum()),
        "n_rejected_by_merge": int((~accepted).sum()),
    }
    return _pack(
        "classical", model, x, pairs, accepted, groups, t0, scores, info, config
    )
