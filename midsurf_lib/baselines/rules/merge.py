"""The greedy, order-dependent merge of accepted pairs into face groups, and the pipelines' shared packing."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np

from midsurf_lib.baselines.rules.config import _check_merge, _check_order
from midsurf_lib.baselines.rules.inputs import _Inputs
from midsurf_lib.baselines.rules.result import RuleResult
from midsurf_lib.errors import MidSurfError

__all__ = ["greedy_merge", "pair_order"]


def pair_order(
    order: str,
    pairs: np.ndarray,
    d: np.ndarray | None = None,
    omin: np.ndarray | None = None,
    seed: int = 0,
) -> np.ndarray:
    """Processing order of candidate pairs, as indices into ``pairs``.

    Parameters
    ----------
    order : str
        ``"distance"`` (ascending ``d``, ties by pair), ``"id"`` (by ``(i, j)``),
        ``"reverse-id"``, ``"overlap"`` (descending ``omin``, ties by pair),
        ``"random"`` (seeded by ``seed``) or ``"random:SEED"``.
    pairs : int [K, 2]
    d, omin : float [K], optional
        Per-pair distance / min overlap (needed by the orders that use them).
    seed : int
    """
    _check_order("pair_order", order)
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    k = len(pairs)
    base, _, s = order.partition(":")
    by_id = np.lexsort((pairs[:, 1], pairs[:, 0])) if k else np.zeros(0, dtype=np.int64)
    if base == "id":
        return by_id
    if base == "reverse-id":
        return by_id[::-1].copy()
    if base == "distance":
        if d is None:
            raise MidSurfError("pair_order: order 'distance' needs the pair distances")
        return np.lexsort((pairs[:, 1], pairs[:, 0], np.asarray(d)))
    if base == "overlap":
        if omin is None:
            raise MidSurfError("pair_order: order 'overlap' needs the pair overlaps")
        return np.lexsort((pairs[:, 1], pairs[:, 0], -np.asarray(omin)))
    rng = np.random.default_rng(int(s) if s else int(seed))
    return by_id[rng.permutation(k)]


def greedy_merge(
    pairs: np.ndarray,
    n_faces: int,
    merge: str = "reject",
    groups: Sequence | None = None,
):
    """Greedily merge ordered candidate pairs into opposing face groups.

    Parameters
    ----------
    pairs : int [K, 2]
        Candidate pairs *in processing order*.
    n_faces : int
    merge : {"reject", "merge"}
        What to do with a pair whose faces already lie in two different groups.
    groups : sequence of (A, B), optional
        Groups to start from (their faces are then "used").

    Returns
    -------
    accepted : bool [K]
        Which pairs were accepted (in the given order).
    groups : list of (tuple, tuple)
        The groups, in creation order, each side sorted.

    Examples
    --------
    The last pair of a chain joins two groups: rejected, or merged with ``"merge"``.

    >>> acc, g = greedy_merge([(0, 1), (2, 3), (1, 2)], 4)
    >>> acc.tolist(), g
    ([True, True, False], [((0,), (1,)), ((2,), (3,))])
    >>> greedy_merge([(0, 1), (2, 3), (1, 2)], 4, merge="merge")[1]
    [((0, 2), (1, 3))]
    """
    _check_merge("greedy_merge", merge)
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    if len(pairs) and (pairs.min() < 0 or pairs.max() >= n_faces):
        raise MidSurfError(
            f"greedy_merge: a pair holds a face id outside 0..{n_faces - 1}"
        )
    gid = np.full(n_faces, -1, dtype=np.int64)
    side = np.zeros(n_faces, dtype=np.int64)
    members: list[
        list[set]
    ] = []  # members[k] = [side 0 set, side 1 set]; empty when absorbed
    for a, b in groups or ():
        k = len(members)
        members.append([set(), set()])
        for s_, faces in enumerate((a, b)):
            for f in faces:
                f = int(f)
                if gid[f] >= 0:
                    raise MidSurfError(
                        f"greedy_merge: face {f} appears in two initial groups"
                    )
                gid[f], side[f] = k, s_
                members[k][s_].add(f)
    accepted = np.zeros(len(pairs), dtype=bool)
    for r, (i, j) in enumerate(pairs.tolist()):
        if i == j:
            continue
        gi, gj = gid[i], gid[j]
        if gi < 0 and gj < 0:
            k = len(members)
            members.append([{i}, {j}])
            gid[i], side[i], gid[j], side[j] = k, 0, k, 1
        elif gi >= 0 and gj < 0:
            gid[j], side[j] = gi, 1 - side[i]
            members[gi][side[j]].add(j)
        elif gj >= 0 and gi < 0:
            gid[i], side[i] = gj, 1 - side[j]
            members[gj][side[i]].add(i)
        elif gi == gj:
            if side[i] == side[j]:
                continue  # same side of one group: a conflict
        elif merge == "reject":
            continue
        else:  # absorb the later group into the earlier one with consistent sides
            keep, drop = (gi, gj) if gi < gj else (gj, gi)
            flip = side[i] == side[j]
            for s_ in (0, 1):
                for f in members[drop][s_]:
                    ns = 1 - s_ if flip else s_
                    gid[f], side[f] = keep, ns
                    members[keep][ns].add(f)
            members[drop] = [set(), set()]
        accepted[r] = True
    out = [(tuple(sorted(m[0])), tuple(sorted(m[1]))) for m in members if m[0] or m[1]]
    return accepted, out


# ----------------------------------------------------------------------- helpers


def _margin_score(
    x: _Inputs, d_margin: np.ndarray, tau_n: float, o_margin: np.ndarray
) -> np.ndarray:
    """Soft symmetric score ``0.5 + 0.5 * clip(min margin, -1, 1)``; diagonal 0."""
    c = math.cos(math.radians(tau_n))
    m_n = (-x.cos - c) / max(1.0 - c, 1e-12)
    m = np.minimum(np.minimum(d_margin, m_n), o_margin)
    s = 0.5 + 0.5 * np.clip(m, -1.0, 1.0)
    s = 0.5 * (s + s.T)
    np.fill_diagonal(s, 0.0)
    return s


def _merge(x: _Inputs, pairs, order_cfg):
    """Sort and deduplicate ``pairs``, greedy-merge them in the configured order."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    if len(pairs):
        pairs = np.unique(np.sort(pairs, axis=1), axis=0)
    d = x.d[pairs[:, 0], pairs[:, 1]] if len(pairs) else np.zeros(0)
    om = x.omin[pairs[:, 0], pairs[:, 1]] if len(pairs) else np.zeros(0)
    perm = pair_order(order_cfg.order, pairs, d, om, order_cfg.seed)
    acc_perm, groups = greedy_merge(pairs[perm], x.n, order_cfg.merge)
    accepted = np.zeros(len(pairs), dtype=bool)
    accepted[perm] = acc_perm
    return pairs, accepted, groups, perm


def _pack(
    pipeline,
    model,
    x,
    pairs,
    accepted,
    groups,
    t0,
    scores,
    info,
    config,
    failed=False,
    reason="",
):
    return RuleResult(
        pipeline=pipeline,
        name=getattr(model, "name", ""),
        n_faces=x.n,
        edges=pairs,
        accepted=accepted,
        groups=tuple(groups),
        scores=scores,
        seconds=time.perf_counter() - t0,
        failed=failed,
        reason=reason,
        info=dict(info or {}),
        config=config,
    )
