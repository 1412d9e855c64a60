r"""Route pooling over all shortest routes, without an ``N x N x N`` tensor (paper Sec. 4.2.3).

The mean and max of the face tokens over the route set
:math:`\mathcal P_{ij} = \{k \ne i, j : D_{ik} + D_{kj} = D_{ij}\}` of every pair, and the
structures the fast decode of :class:`~midsurf_lib.scorer.MidSurfNet` builds once per input
(weighted bags, route levels, block plans). The method is described under "Memory" in
:mod:`midsurf_lib.scorer`; :func:`route_max_index` is the exact max-pooling recursion and
:func:`_route_mean` the dense-mask reference of the mean.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor

from midsurf_lib.scorer.config import ScorerConfig
from midsurf_lib.scorer.inputs import ScorerInput

__all__ = ["route_max_index"]


def _row_blocks(n: int, pair_chunk: int, rows_budget: int) -> list[tuple[int, int]]:
    """Consecutive row ranges ``[i0, i1)`` of the upper triangle (at least one row each)."""
    blocks, i0 = [], 0
    max_rows = max(1, rows_budget // max(n, 1))
    while i0 < n - 1:
        i1, pairs = i0, 0
        while i1 < n - 1 and (i1 == i0 or (pairs + (n - 1 - i1) <= pair_chunk and i1 - i0 < max_rows)):
            pairs += n - 1 - i1
            i1 += 1
        blocks.append((i0, i1))
        i0 = i1
    return blocks


_LOW = (1 << 31) - 1


def _ordered_keys(tokens: Tensor) -> Tensor:
    """Pack (value, face id) into int64 keys whose order is (value, then smaller id).

    The float32 bit pattern is mapped to a signed int32 with the same order as the
    value (negative floats get their magnitude bits flipped), shifted into the high
    half; the low half holds ``2**31 - 1 - k`` so ties go to the smallest face id ``k``.
    """
    n = tokens.shape[0]
    bits = tokens.detach().contiguous().to(torch.float32).view(torch.int32).to(torch.int64)
    ordered = torch.where(bits >= 0, bits, bits ^ 0x7FFFFFFF)
    face = torch.arange(n, dtype=torch.int64, device=tokens.device)[:, None]
    return ordered * (1 << 32) + (_LOW - face)


_EMPTY = torch.iinfo(torch.int64).min


@torch.no_grad()
def _route_max_keys(tokens: Tensor, dist: Tensor, edge_index: Tensor, rows: Tensor) -> Tensor:
    """Packed maximiser keys ``[J * N, d]`` of the route recursion (``_EMPTY``: empty set)."""
    n, d = tokens.shape
    j = rows.numel()
    key = torch.full((j * n, d), _EMPTY, dtype=torch.int64, device=tokens.device)
    if not (edge_index.numel() and j):
        return key
    tkey = _ordered_keys(tokens)
    src, dst = edge_index[0], edge_index[1]
    dr = dist.index_select(0, rows)  # [J, N]
    lev_a, lev_b = dr.index_select(1, src), dr.index_select(1, dst)  # [J, 2E]
    ok = (lev_b == lev_a - 1) & (lev_a >= 2) & (lev_a < n)
    jj, ee = ok.nonzero(as_tuple=True)
    if not jj.numel():
        return key
    level = lev_a[jj, ee]
    order = torch.argsort(level, stable=True)
    jj, ee, level = jj[order], ee[order], level[order]
    b_node = dst[ee]
    target = jj * n + src[ee]  # flat (row, a)
    source = jj * n + b_node  # flat (row, b): final one level earlier
    _, counts = torch.unique_consecutive(level, return_counts=True)
    start = 0
    for cnt in counts.tolist():
        sl = slice(start, start + cnt)
        start += cnt
        cand = torch.maximum(tkey.index_select(0, b_node[sl]), key.index_select(0, source[sl]))
        key.scatter_reduce_(0, target[sl, None].expand_as(cand), cand, reduce="amax", include_self=True)
    return key


def _decode_keys(key: Tensor, n: int) -> Tensor:
    idx = _LOW - (key & 0xFFFFFFFF)
    return idx.masked_fill_(key == _EMPTY, n)


def route_max_index(tokens: Tensor, dist: Tensor, edge_index: Tensor, rows: Tensor) -> Tensor:
    r"""Index of the maximising face of :math:`\mathcal P_{ia}` per channel.

    Exact recursion over :math:`D_{ia}` levels (see the module docstring), evaluated
    without gradients; ties go to the smallest face id. Values and ids travel together
    as packed int64 keys (:func:`_ordered_keys`), so each level is one gather, one
    maximum and one ``scatter_reduce(amax)``.

    Args:
        tokens (Tensor): :math:`(N, d)` face tokens (values only).
        dist (Tensor): :math:`(N, N)` integer hop distances, sentinel ``N``.
        edge_index (Tensor): :math:`(2, 2E)` both directions.
        rows (Tensor): :math:`(J,)` the faces ``i``.

    Shapes:
        - **output:** :math:`(J, N, d)` int64; the value ``N`` marks an empty route set.
    """
    n, d = tokens.shape
    key = _route_max_keys(tokens, dist, edge_index, rows)
    return _decode_keys(key, n).view(rows.numel(), n, d)


def _route_mean(t: Tensor, dist: Tensor, pi: Tensor, pj: Tensor, i0: int, i1: int) -> Tensor:
    r"""Mean token over :math:`\mathcal P_{ij}` for the pairs of rows ``[i0, i1)``.

    ``M[c, k] = [D_ik + D_kj = D_ij]`` always contains both endpoints (and only them for
    adjacent or cross-component pairs), so one product ``M @ [t | 1]`` gives the sum
    and the count, and the endpoints are removed analytically:
    ``mean = (sum - t_i - t_j) / (count - 2)``, zero when ``count = 2``. The mask is
    built row by row with broadcasting in int16/int32 (no gathers of distance rows).
    """
    n, d = t.shape
    dt = torch.int16 if 2 * n < torch.iinfo(torch.int16).max else torch.int32
    dd = dist.to(dt)
    mask = torch.empty((pi.numel(), n), dtype=torch.bool, device=t.device)
    r0 = 0
    for i in range(i0, i1):
        r1 = r0 + n - 1 - i
        torch.eq(dd[i + 1 :] + dd[i], dd[i, i + 1 :, None], out=mask[r0:r1])
        r0 = r1
    aug = torch.cat([t, t.new_ones(n, 1)], dim=1)
    acc = mask.to(t.dtype) @ aug
    cnt = acc[:, d] - 2.0
    total = acc[:, :d] - t[pi] - t[pj]
    keep = (cnt > 0.5).to(t.dtype)
    return total * (keep / cnt.clamp(min=1.0))[:, None]


# ------------------------------------------------------------- fast decode structures
#
# The decode path below is the same function as ``_topo_pair`` followed by
# ``topo_mlp`` (identical parameters), rearranged for speed:
#
# * the first Topo-Pair Linear is split by blocks of z (W z = sum_b W_b z_b); the terms
#   that are linear in the tokens are projected *before* the gather:
#   ``W_sum (t_i + t_j) = A_i + A_j`` and ``W_mean mean_P t = mean_P B`` with
#   ``A = t W_sum^T``, ``B = t W_mean^T``;
# * those two terms are one weighted bag sum per pair over the table ``[A; B]``
#   (entries i, j with weight 1 and the route faces k of P_ij with weight 1/|P_ij|):
#   a sparse product evaluated with ``embedding_bag`` (its backward is the bag sum of
#   the transposed structure), instead of the dense ``[C, N]`` mask product;
# * the route max recursion runs on per-channel int16/int32 *ranks* of the packed keys
#   (same order: value, then smaller face id), with one ``index_copy_`` per level for the
#   first predecessor of every target and ``scatter_reduce(amax)`` only for the others;
# * everything that depends only on the graph (pair indices, route sets, level
#   structure) is built once per input and block plan and kept in ``ScorerInput.cache``
#   (for inputs up to ``_CACHE_MAX_FACES`` faces; larger inputs build it per block).

_CACHE_MAX_FACES = 600


class _Bag:
    """Weighted bag structure of one block: bag ``c`` sums ``w[e] * table[idx[e]]`` over
    its entries ``e in [off[c], off[c+1])``; the transpose is built on first backward."""

    __slots__ = ("_t", "idx", "n_bags", "off", "w")

    def __init__(self, idx: Tensor, off: Tensor, w: Tensor, n_bags: int):
        self.idx, self.off, self.w, self.n_bags = idx, off, w, n_bags
        self._t = None

    def transposed(self, n_rows: int):
        if self._t is None or self._t[3] != n_rows:
            counts = torch.diff(self.off, append=self.off.new_tensor([self.idx.numel()]))
            bag_of = torch.repeat_interleave(torch.arange(self.n_bags, device=self.idx.device), counts)
            order = torch.argsort(self.idx, stable=True)
            cnt = torch.bincount(self.idx, minlength=n_rows)
            dt = self.idx.dtype
            self._t = (bag_of[order].to(dt), (torch.cumsum(cnt, 0) - cnt).to(dt), self.w[order], n_rows)
        return self._t[:3]


class _BagSum(torch.autograd.Function):
    """``out[c] = sum_e w[e] table[idx[e]]`` with an exact transposed-bag backward."""

    @staticmethod
    def forward(ctx, table: Tensor, bag: _Bag) -> Tensor:
        ctx.bag, ctx.n_rows = bag, table.shape[0]
        return F.embedding_bag(bag.idx, table, bag.off, mode="sum", per_sample_weights=bag.w.to(table.dtype))

    @staticmethod
    def backward(ctx, grad: Tensor):
        tidx, toff, tw = ctx.bag.transposed(ctx.n_rows)
        g = F.embedding_bag(tidx, grad.contiguous(), toff, mode="sum", per_sample_weights=tw.to(grad.dtype))
        return g, None


def _block_pairs(n: int, i0: int, i1: int, dev) -> tuple[Tensor, Tensor]:
    """``(pi, pj)`` of the upper-triangle rows ``[i0, i1)`` in pair order."""
    rows = torch.arange(i0, i1, device=dev)
    counts = n - 1 - rows
    pi = torch.repeat_interleave(rows, counts)
    start = torch.cumsum(counts, 0) - counts
    pj = torch.arange(pi.numel(), device=dev) - torch.repeat_interleave(start, counts) + pi + 1
    return pi, pj


def _compact_dist(dist: Tensor) -> Tensor:
    """``dist`` in the narrowest integer type with the sentinel ``N`` replaced by
    ``S = 2 * max finite + 1``; ``D_ik + D_kj = D_ij`` holds for exactly the same
    ``(i, j, k)`` (a finite sum never reaches ``S``, ``S + x = S`` only for ``x = 0``)."""
    n = dist.shape[0]
    finite = dist < n
    dmax = int(dist[finite].max()) if bool(finite.any()) else 0
    sent = 2 * dmax + 1
    for dt in (torch.int8, torch.int16, torch.int32):
        if 2 * sent < torch.iinfo(dt).max:
            break
    return torch.where(finite, dist, torch.full_like(dist, sent)).to(dt)


def _route_sets(dd: Tensor, pi: Tensor, pj: Tensor, i0: int, i1: int) -> tuple[Tensor, Tensor]:
    """Nonzeros ``(c, k)`` of ``[D_ik + D_kj = D_ij]`` without the endpoints ``k = i, j``
    (sorted by pair, then face); ``dd`` from :func:`_compact_dist`."""
    n = dd.shape[0]
    c_n = pi.numel()
    mask = torch.empty((c_n, n), dtype=torch.bool, device=dd.device)
    cpu = dd.device.type == "cpu"  # numpy's small-int compare and flatnonzero are several times faster
    a, m = (dd.numpy(), mask.numpy()) if cpu else (dd, mask)
    eq = np.equal if cpu else torch.eq
    r0 = 0
    for i in range(i0, i1):
        r1 = r0 + n - 1 - i
        eq(a[i + 1 :] + a[i], a[i, i + 1 :, None], out=m[r0:r1])
        r0 = r1
    flat = torch.from_numpy(np.flatnonzero(m)) if cpu else mask.view(-1).nonzero().squeeze(1)
    c, k = flat // n, flat % n
    keep = (k != pi[c]) & (k != pj[c])  # drop the endpoints (always in the mask)
    return c[keep], k[keep]


def _build_bag(n: int, dd, pi: Tensor, pj: Tensor, i0: int, i1: int, endpoint: bool, route: bool) -> _Bag:
    """Bag of the endpoint-sum (table rows ``[0, N)``) and route-mean (rows ``[N, 2N)``,
    or ``[0, N)`` without endpoints) terms; ``dd`` from :func:`_compact_dist` (route only)."""
    c_n = pi.numel()
    dev = pi.device
    e = 2 if endpoint else 0
    length = torch.full((c_n,), e, dtype=torch.int64, device=dev)
    if route:
        c, k = _route_sets(dd, pi, pj, i0, i1)
        s = torch.bincount(c, minlength=c_n)
        length += s
    off = torch.cumsum(length, 0) - length
    total = int(length.sum())
    idx = torch.empty(total, dtype=torch.int64, device=dev)
    w = torch.empty(total, dtype=torch.float32, device=dev)
    if endpoint:
        idx[off], idx[off + 1] = pi, pj
        w[off], w[off + 1] = 1.0, 1.0
    if route and c.numel():
        pos = torch.arange(c.numel(), device=dev) + e * (c + 1)
        idx[pos] = k + (n if endpoint else 0)
        w[pos] = (1.0 / s.to(torch.float32))[c]
    if total < torch.iinfo(torch.int32).max:  # int32 halves the cache; embedding_bag takes it
        idx, off = idx.to(torch.int32), off.to(torch.int32)
    return _Bag(idx, off, w, c_n)


def _route_levels(dist: Tensor, edge_index: Tensor, i0: int, i1: int) -> list:
    """Level structure of the max recursion for rows ``[i0, i1)``: per level
    ``D_ia = 2, 3, ...`` the ``(b, flat (row, b), flat (row, a))`` of the first
    predecessor of every target and of the remaining predecessors."""
    n = dist.shape[0]
    j = i1 - i0
    if not (edge_index.numel() and j):
        return []
    src, dst = edge_index[0], edge_index[1]
    dr = dist[i0:i1].to(torch.int64)
    lev_a, lev_b = dr.index_select(1, src), dr.index_select(1, dst)
    ok = (lev_b == lev_a - 1) & (lev_a >= 2) & (lev_a < n)
    jj, ee = ok.nonzero(as_tuple=True)
    if not jj.numel():
        return []
    level = lev_a[jj, ee]
    target = jj * n + src[ee]
    order = torch.argsort(level * (j * n) + target, stable=True)
    level, target = level[order], target[order]
    b_node = dst[ee[order]]
    source = jj[order] * n + b_node
    first = torch.ones_like(target, dtype=torch.bool)
    first[1:] = target[1:] != target[:-1]
    _, counts = torch.unique_consecutive(level, return_counts=True)
    out, start = [], 0
    for cnt in counts.tolist():
        sl = slice(start, start + cnt)
        start += cnt
        f = first[sl]
        rest = ~f
        b1 = (b_node[sl][rest], source[sl][rest], target[sl][rest]) if bool(rest.any()) else None
        out.append(((b_node[sl][f], source[sl][f], target[sl][f]), b1))
    # int32 halves the cache; index_select takes it as is, index_copy_ / scatter get int64
    return [tuple(None if g is None else tuple(x.to(torch.int32) for x in g) for g in lv) for lv in out]


def _token_ranks(tokens: Tensor) -> tuple[Tensor, Tensor]:
    """Per-channel ranks of the packed keys (:func:`_ordered_keys`) and the inverse
    ``face[rank, c]``; rank order is value order with ties to the smaller face id."""
    n, d = tokens.shape
    order = torch.argsort(_ordered_keys(tokens), dim=0)
    kdt = torch.int16 if n < torch.iinfo(torch.int16).max else torch.int32
    rank = torch.empty((n, d), dtype=kdt, device=tokens.device)
    rank.scatter_(0, order, torch.arange(n, dtype=kdt, device=tokens.device)[:, None].expand(n, d).contiguous())
    return rank, order


@torch.no_grad()
def _route_max_faces(rank: Tensor, order: Tensor, levels: list, j: int, flat: Tensor) -> Tensor:
    """Maximising face ``[C, d]`` of the route sets at the flat ``(row, a)`` positions
    ``flat`` (value ``N``: empty set)."""
    n, d = rank.shape
    key = torch.full((j * n, d), -1, dtype=rank.dtype, device=rank.device)
    for (b0, s0, t0), rest in levels:
        key.index_copy_(0, t0.to(torch.int64), torch.maximum(rank.index_select(0, b0), key.index_select(0, s0)))
        if rest is not None:
            b1, s1, t1 = rest
            cand = torch.maximum(rank.index_select(0, b1), key.index_select(0, s1))
            key.scatter_reduce_(0, t1.to(torch.int64)[:, None].expand_as(cand), cand, reduce="amax", include_self=True)
    sel = key.index_select(0, flat)
    face = order.gather(0, sel.clamp(min=0).to(torch.int64))
    return face.masked_fill_(sel < 0, n)


class _BlockPlan:
    """Static structure of one decode block (rows ``[i0, i1)``, pair slice ``sl``)."""

    __slots__ = ("bag", "flat", "i0", "i1", "levels", "pi", "pj", "sl")

    def __init__(self, inp: ScorerInput, cfg: ScorerConfig, i0: int, i1: int, sl: slice):
        n = inp.n_faces
        dev = inp.dist.device
        self.i0, self.i1, self.sl = i0, i1, sl
        self.pi, self.pj = _block_pairs(n, i0, i1, dev)
        self.bag = None
        if cfg.use_endpoint or cfg.use_route:
            dd = None
            if cfg.use_route:
                dd = inp.cache.get(("compact_dist", str(dev)))
                if dd is None:
                    dd = inp.cache[("compact_dist", str(dev))] = _compact_dist(inp.dist)
            self.bag = _build_bag(n, dd, self.pi, self.pj, i0, i1, cfg.use_endpoint, cfg.use_route)
        self.levels, self.flat = None, None
        if cfg.use_route:
            self.levels = _route_levels(inp.dist, inp.edge_index, i0, i1)
            self.flat = ((self.pi - i0) * n + self.pj).to(torch.int32)
        self.pi, self.pj = self.pi.to(torch.int32), self.pj.to(torch.int32)


def _block_plans(inp: ScorerInput, cfg: ScorerConfig):
    """Block plans of ``inp`` (cached on the input for at most ``_CACHE_MAX_FACES`` faces;
    otherwise built one block at a time)."""
    n = inp.n_faces
    key = ("plans", cfg.pair_chunk, cfg.route_rows_budget, cfg.topology_stream,
           cfg.use_endpoint, cfg.use_route, str(inp.dist.device))  # fmt: skip
    plans = inp.cache.get(key)
    if plans is not None:
        yield from plans
        return
    cache = n <= _CACHE_MAX_FACES
    built, start = [], 0
    for i0, i1 in _row_blocks(n, cfg.pair_chunk, cfg.route_rows_budget):
        c_pairs = (i1 - i0) * (2 * n - 1 - i0 - i1) // 2
        sl = slice(start, start + c_pairs)
        start += c_pairs
        if cfg.topology_stream:
            plan = _BlockPlan(inp, cfg, i0, i1, sl)
        else:
            plan = _BlockPlan.__new__(_BlockPlan)
            plan.i0, plan.i1, plan.sl = i0, i1, sl
        if cache:
            built.append(plan)
        yield plan
    if cache:
        inp.cache[key] = built
