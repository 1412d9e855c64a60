"""Building blocks of the streams: MLP stacks, the edge-conditioned ``FaceConv`` and the token MLP block.

``FaceConv`` is plain torch: the gather of neighbour tokens and the scatter aggregations
(:func:`scatter_aggregate`) are the few PyTorch Geometric operations it used, written with
the same torch kernels (``index_select``, ``scatter_add_``, ``scatter_reduce_``) in the same
order, so it gives the outputs of the PyG ``MessagePassing`` layer it replaces bit for bit
(``tests/scorer/test_layers_pyg.py``) with the same state-dict keys, and the scorer loads
without importing ``torch_geometric`` (and the ``torch._dynamo`` it pulls in, about 1.4 s).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import Tensor, nn

from midsurf_lib.scorer.config import _ACTIVATIONS, AGGREGATIONS

__all__ = ["AGGREGATIONS", "FaceConv", "PiecewiseLinearEncoding", "scatter_aggregate"]


def _mlp(in_dim: int, hidden: Sequence[int], out_dim: int, act: str, norm: bool = False) -> nn.Sequential:
    layers: list[nn.Module] = []
    d = in_dim
    for h in hidden:
        layers.append(nn.Linear(d, h))
        if norm:
            layers.append(nn.LayerNorm(h))
        layers.append(_ACTIVATIONS[act]())
        d = h
    layers.append(nn.Linear(d, out_dim))
    return nn.Sequential(*layers)


def _reset_all(module: nn.Module) -> None:
    for m in module.modules():
        if m is not module and hasattr(m, "reset_parameters"):
            m.reset_parameters()


class PiecewiseLinearEncoding(nn.Module):
    r"""Each input column becomes ``bins`` ramps between consecutive bin edges.

    .. math::

        e_{k,t}(x) = \operatorname{clip}\Big(\frac{x_k - b_{k,t-1}}{b_{k,t} - b_{k,t-1}}, 0, 1\Big),
        \qquad t = 1 \dots T,

    so an MLP on top can place a sharp threshold at any edge with one weight (Gorishniy
    et al., 2022, "On embeddings for numerical features in tabular deep learning"). The
    edges are a buffer (saved with the weights), evenly spaced on ``[0, 1]`` until
    :meth:`fit` sets them to weighted quantiles of training data. Equal edges give a step.

    Args:
        n_cols (int): Input columns.
        bins (int): Ramps per column ``T`` (>= 2).

    Shapes:
        - **input:** :math:`(P, \text{n\_cols})`
        - **output:** :math:`(P, \text{n\_cols} \cdot T)`, values in ``[0, 1]``

    Example:
        >>> enc = PiecewiseLinearEncoding(1, 2)
        >>> enc(torch.tensor([[0.25], [0.75]])).tolist()
        [[0.5, 0.0], [1.0, 0.5]]
    """

    def __init__(self, n_cols: int, bins: int):
        super().__init__()
        self.register_buffer("edges", torch.linspace(0.0, 1.0, bins + 1).repeat(n_cols, 1))

    def forward(self, x: Tensor) -> Tensor:
        lo, hi = self.edges[:, :-1], self.edges[:, 1:]
        ramps = (x[:, :, None] - lo) / (hi - lo).clamp(min=1e-12)
        return ramps.clamp(0.0, 1.0).flatten(1)

    @torch.no_grad()
    def fit(self, x: Tensor, weight: Tensor | None = None) -> None:
        """Set the edges to the weighted ``0, 1/T, ..., 1`` quantiles of ``x`` per column.

        Raises
        ------
        MidSurfError
            Wrong width, no rows, or non-finite values or weights.
        """
        from midsurf_lib.errors import MidSurfError

        n_cols, n_edges = self.edges.shape
        if x.ndim != 2 or x.shape[1] != n_cols or x.shape[0] == 0:
            raise MidSurfError(f"PiecewiseLinearEncoding.fit: need [P > 0, {n_cols}] values, got {tuple(x.shape)}")
        x = x.detach().to(torch.float64).cpu()
        w = torch.ones(x.shape[0], dtype=torch.float64) if weight is None else weight.detach().to(torch.float64).cpu()
        if not (torch.isfinite(x).all() and torch.isfinite(w).all()) or float(w.sum()) <= 0:
            raise MidSurfError("PiecewiseLinearEncoding.fit: non-finite values or weights, or zero total weight")
        levels = torch.linspace(0.0, 1.0, n_edges, dtype=torch.float64)
        for k in range(n_cols):
            col, order = torch.sort(x[:, k])
            cdf = torch.cumsum(w[order], 0) / w.sum()
            idx = torch.searchsorted(cdf, levels).clamp(max=len(col) - 1)
            q = col[idx]
            q[0], q[-1] = col[0], col[-1]
            self.edges[k] = q.to(self.edges)


def scatter_aggregate(src: Tensor, index: Tensor, n: int, reduce: str) -> Tensor:
    r"""Aggregate the rows of ``src`` into ``n`` rows by ``index`` (PyG's ``scatter`` semantics).

    .. math::

        \mathrm{out}_i = \operatorname{reduce}_{e:\, \mathrm{index}_e = i} \mathrm{src}_e,

    with ``sum`` (``add``), ``mean`` (sum over ``max(count, 1)``), ``min``, ``max``,
    ``var`` (mean of squares minus squared mean) or ``std`` (``sqrt(max(var, 1e-5))``, zero
    where that is the floor). Rows no index points at are zero for every reduction.

    Args:
        src (Tensor): Values per edge.
        index (Tensor): Target row per edge, int64, values in ``[0, n)``.
        n (int): Output rows.
        reduce (str): One of :data:`AGGREGATIONS`.

    Shapes:
        - **input:** src :math:`(E, C)`, index :math:`(E,)`
        - **output:** :math:`(n, C)`

    Example:
        >>> scatter_aggregate(torch.tensor([[1.0], [3.0], [5.0]]), torch.tensor([0, 0, 2]), 4, "mean").flatten().tolist()
        [2.0, 0.0, 5.0, 0.0]
    """
    size = (n, src.shape[1])
    idx = index.view(-1, 1).expand_as(src)
    if reduce in ("sum", "add"):
        return src.new_zeros(size).scatter_add_(0, idx, src)
    if reduce in ("min", "max"):
        return src.new_zeros(size).scatter_reduce_(0, idx, src, reduce="a" + reduce, include_self=False)
    if reduce not in AGGREGATIONS:
        from midsurf_lib.errors import MidSurfError

        raise MidSurfError(f"unknown aggregation {reduce!r}; use one of {', '.join(AGGREGATIONS)}")
    count = src.new_zeros(n).scatter_add_(0, index, src.new_ones(src.shape[0])).clamp_(min=1).view(-1, 1)
    mean = src.new_zeros(size).scatter_add_(0, idx, src) / count
    if reduce == "mean":
        return mean
    var = src.new_zeros(size).scatter_add_(0, idx, src * src) / count - mean * mean
    if reduce == "var":
        return var
    out = var.clamp(min=1e-5).sqrt()
    return out.masked_fill(out <= math.sqrt(1e-5), 0.0)


class FaceConv(nn.Module):
    r"""Edge-conditioned message passing on the face-adjacency graph.

    .. math::

        \mathbf m_{j\to i} = \mathbf W_m [\mathbf t_j \,\|\, \mathbf e_{ji}],\qquad
        \mathbf h_i = \big[\operatorname{mean}_{j\in\mathcal N(i)} \mathbf m_{j\to i}
        \,\|\, \operatorname{max}_{j\in\mathcal N(i)} \mathbf m_{j\to i}\big],\\
        \mathbf t_i' = \operatorname{LN}\big(\mathbf t_i +
        \mathbf W_2\,\mathrm{SiLU}(\mathbf W_1 [\mathbf t_i \,\|\, \mathbf h_i])\big).

    Isolated faces aggregate zeros. Permutation-equivariant in the faces. Edge ``e``
    carries a message from ``edge_index[0, e]`` (``j``) to ``edge_index[1, e]`` (``i``),
    PyG's ``source_to_target`` flow; the layer computes what the PyG ``MessagePassing``
    version did, with the same parameter names (``lin_msg``, ``update_mlp``, ``norm``).

    Args:
        dim (int): Token width ``d``.
        edge_dim (int): Edge-attribute width.
        aggr (tuple of str): Aggregations (:data:`AGGREGATIONS`), concatenated in this
            order (default mean and max).
        act (str): Activation.

    Shapes:
        - **input:** tokens :math:`(N, d)`, edge_index :math:`(2, 2E)`,
          edge_attr :math:`(2E, \text{edge\_dim})`
        - **output:** :math:`(N, d)`

    Example:
        >>> conv = FaceConv(8, 4)
        >>> conv(torch.randn(3, 8), torch.tensor([[0, 1], [1, 0]]), torch.randn(2, 4)).shape
        torch.Size([3, 8])
    """

    def __init__(self, dim: int, edge_dim: int, aggr: Sequence[str] = ("mean", "max"), act: str = "silu"):
        super().__init__()
        aggr = (aggr,) if isinstance(aggr, str) else tuple(aggr)
        bad = [a for a in aggr if a not in AGGREGATIONS]
        if not aggr or bad:
            from midsurf_lib.errors import MidSurfError

            raise MidSurfError(f"FaceConv: aggregations must be some of {', '.join(AGGREGATIONS)}, got {list(aggr)}")
        self.dim = dim
        self.aggr = aggr
        self.lin_msg = nn.Linear(dim + edge_dim, dim)
        self.update_mlp = _mlp(dim + dim * len(aggr), (dim,), dim, act)
        self.norm = nn.LayerNorm(dim)
        self.reset_parameters()

    def reset_parameters(self):
        self.lin_msg.reset_parameters()
        _reset_all(self.update_mlp)
        self.norm.reset_parameters()

    def forward(self, x: Tensor, edge_index: Tensor, edge_attr: Tensor) -> Tensor:
        msg = self.message(x.index_select(0, edge_index[0]), edge_attr)
        target = edge_index[1]
        hs = [scatter_aggregate(msg, target, x.size(0), a) for a in self.aggr]
        h = torch.cat(hs, dim=-1) if len(hs) > 1 else hs[0]
        return self.norm(x + self.update_mlp(torch.cat([x, h], dim=-1)))

    def message(self, x_j: Tensor, edge_attr: Tensor) -> Tensor:
        return self.lin_msg(torch.cat([x_j, edge_attr], dim=-1))


class _TokenBlock(nn.Module):
    """Residual MLP block without message passing (the *W/O Topology GNN* encoder)."""

    def __init__(self, dim: int, act: str):
        super().__init__()
        self.mlp = _mlp(dim, (dim,), dim, act)
        self.norm = nn.LayerNorm(dim)

    def reset_parameters(self):
        _reset_all(self.mlp)
        self.norm.reset_parameters()

    def forward(self, x, edge_index=None, edge_attr=None):
        return self.norm(x + self.mlp(x))
