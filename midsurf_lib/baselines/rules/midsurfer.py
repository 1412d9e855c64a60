"""The MidSurfer-style pipeline: one detected thickness mode, then a complementary pass."""

from __future__ import annotations

import time

import numpy as np

from midsurf_lib.baselines.rules.config import MidSurferConfig
from midsurf_lib.baselines.rules.inputs import _adjacency_lists, _antiparallel, _inputs
from midsurf_lib.baselines.rules.merge import _margin_score, _merge, _pack
from midsurf_lib.baselines.rules.result import RuleResult
from midsurf_lib.baselines.rules.thickness import _detect
from midsurf_lib.features.bundle import PairFeatures

__all__ = ["run_midsurfer"]


def run_midsurfer(
    model, features: PairFeatures, config: MidSurferConfig = MidSurferConfig()
) -> RuleResult:
    """MidSurfer-style pipeline (paper Sec. 6.4.1, after Ye et al.).

    1. *Automatic thickness*: the ``mode_rank``-th mode (default: the dominant one) of
       :func:`detect_thickness`.
    2. *Hierarchical filtering*: distance ``|d - t| <= tol t``, then normal
       (``tau_n``), then min overlap (``tau_o``); survivors are greedily merged.
    3. *Adjacency-guided complementary pairing*: a face ``u`` still in no group that is
       adjacent (one B-Rep edge) to faces of exactly one side ``S`` of group ``k`` is
       paired with the faces ``v`` of the opposite side of ``k`` (and with free faces
       adjacent only to that opposite side) that pass the relaxed thresholds; ``u``
       joins side ``S`` and a free ``v`` the other side. Repeated until stable.

    ``info`` holds the modes, the thickness used, per-stage counts and the complementary
    pairs. Only one thickness is ever used: walls of another thickness are missed unless
    a complementary pass happens to reach them (the documented multi-wall limitation).
    """
    t0 = time.perf_counter()
    x = _inputs(model, features)
    modes = _detect(x, config.thickness)
    info: dict = {
        "thickness_modes": modes.values.tolist(),
        "mode_weights": modes.weights.tolist(),
    }
    if config.mode_rank >= len(modes.values):
        info["thickness"] = None
        info["note"] = (
            "no thickness mode"
            if not len(modes.values)
            else f"only {len(modes.values)} thickness mode(s)"
        )
        empty = np.zeros((0, 2), dtype=np.int64)
        scores = np.zeros((x.n, x.n))
        return _pack(
            "midsurfer",
            model,
            x,
            empty,
            np.zeros(0, dtype=bool),
            [],
            t0,
            scores,
            info,
            config,
        )
    t = float(modes.values[config.mode_rank])
    info["thickness"] = t
    i, j = x.iu
    s1 = np.abs(x.d[i, j] - t) <= config.tol * t
    s2 = s1 & _antiparallel(x.cos[i, j], config.tau_n)
    s3 = s2 & (x.omin[i, j] >= config.tau_o)
    info.update(
        n_stage_distance=int(s1.sum()),
        n_stage_normal=int(s2.sum()),
        n_stage_overlap=int(s3.sum()),
    )
    strict = np.stack([i[s3], j[s3]], axis=1)
    strict, strict_acc, groups, _ = _merge(x, strict, config)

    # -- adjacency-guided complementary pairing
    relaxed = (
        (np.abs(x.d - t) <= config.relaxed_tol * t)
        & _antiparallel(x.cos, config.relaxed_tau_n)
        & (x.omax >= config.relaxed_tau_o)
    )
    np.fill_diagonal(relaxed, False)
    adj = _adjacency_lists(model, x.n)
    gid = np.full(x.n, -1, dtype=np.int64)
    side = np.zeros(x.n, dtype=np.int64)
    members = [[set(a), set(b)] for a, b in groups]
    for k, (a, b) in enumerate(groups):
        gid[list(a)], side[list(a)] = k, 0
        gid[list(b)], side[list(b)] = k, 1
    comp_pairs: list[tuple[int, int]] = []
    for _ in range(config.max_rounds):
        changed = False
        for u in range(x.n):
            if gid[u] >= 0:
                continue
            touch = {(int(gid[w]), int(side[w])) for w in adj[u] if gid[w] >= 0}
            ks = {k for k, _ in touch}
            if len(ks) != 1 or len(touch) != 1:
                continue  # adjacent to no group, to several, or to both sides: ambiguous
            ((k, s_),) = touch
            other = members[k][1 - s_]
            cands = set(other)
            # free faces adjacent only to the opposite side of k
            for w in other:
                for v in adj[w]:
                    if gid[v] < 0 and v != u:
                        tv = {
                            (int(gid[z]), int(side[z])) for z in adj[v] if gid[z] >= 0
                        }
                        if tv == {(k, 1 - s_)}:
                            cands.add(v)
            hits = sorted(v for v in cands if relaxed[u, v])
            if not hits:
                continue
            gid[u], side[u] = k, s_
            members[k][s_].add(u)
            for v in hits:
                if gid[v] < 0:
                    gid[v], side[v] = k, 1 - s_
                    members[k][1 - s_].add(v)
                comp_pairs.append((min(u, v), max(u, v)))
            changed = True
        if not changed:
            break
    comp = np.array(sorted(set(comp_pairs)), dtype=np.int64).reshape(-1, 2)
    info["n_complementary"] = len(comp)
    info["complementary_pairs"] = comp.tolist()
    pairs = np.concatenate([strict, comp]) if len(comp) else strict
    acc = (
        np.concatenate([strict_acc, np.ones(len(comp), dtype=bool)])
        if len(comp)
        else strict_acc
    )
    order = (
        np.lexsort((pairs[:, 1], pairs[:, 0]))
        if len(pairs)
        else np.zeros(0, dtype=np.int64)
    )
    pairs, acc = pairs[order], acc[order]
    groups_out = [
        (tuple(sorted(m[0])), tuple(sorted(m[1]))) for m in members if m[0] or m[1]
    ]
    scores = _margin_score(
        x,
        1.0 - np.abs(x.d - t) / max(config.tol * t, 1e-300),
        config.tau_n,
        (x.omin - config.tau_o) / max(1.0 - config.tau_o, 1e-12),
    )
    if len(comp):
        scores[comp[:, 0], comp[:, 1]] = np.maximum(scores[comp[:, 0], comp[:, 1]], 0.5)
        scores[comp[:, 1], comp[:, 0]] = scores[comp[:, 0], comp[:, 1]]
    return _pack(
        "midsurfer", model, x, pairs, acc, groups_out, t0, scores, info, config
    )
