"""Building blocks of the streams: MLP stacks, the edge-conditioned ``FaceConv`` and the token MLP block."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor, nn
from torch_geometric.nn import MessagePassing

from midsurf_lib.scorer.config import _ACTIVATIONS

__all__ = ["FaceConv"]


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


class FaceConv(MessagePassing):
    r"""Edge-conditioned message passing on the face-adjacency graph.

    .. math::

        \mathbf m_{j\to i} = \mathbf W_m [\mathbf t_j \,\|\, \mathbf e_{ji}],\qquad
        \mathbf h_i = \big[\operatorname{mean}_{j\in\mathcal N(i)} \mathbf m_{j\to i}
        \,\|\, \operatorname{max}_{j\in\mathcal N(i)} \mathbf m_{j\to i}\big],\\
        \mathbf t_i' = \operatorname{LN}\big(\mathbf t_i +
        \mathbf W_2\,\mathrm{SiLU}(\mathbf W_1 [\mathbf t_i \,\|\, \mathbf h_i])\big).

    Isolated faces aggregate zeros. Permutation-equivariant in the faces.

    Args:
        dim (int): Token width ``d``.
        edge_dim (int): Edge-attribute width.
        aggr (tuple of str): Aggregations, concatenated (default mean and max).
        act (str): Activation.

    Shapes:
        - **input:** tokens :math:`(N, d)`, edge_index :math:`(2, 2E)`,
          edge_attr :math:`(2E, \text{edge\_dim})`
        - **output:** :math:`(N, d)`
    """

    def __init__(self, dim: int, edge_dim: int, aggr: Sequence[str] = ("mean", "max"), act: str = "silu"):
        super().__init__(aggr=list(aggr) if len(aggr) > 1 else aggr[0])
        self.dim = dim
        self.lin_msg = nn.Linear(dim + edge_dim, dim)
        self.update_mlp = _mlp(dim + dim * len(aggr), (dim,), dim, act)
        self.norm = nn.LayerNorm(dim)
        self.reset_parameters()

    def reset_parameters(self):
        super().reset_parameters()
        self.lin_msg.reset_parameters()
        _reset_all(self.update_mlp)
        self.norm.reset_parameters()

    def forward(self, x: Tensor, edge_index: Tensor, edge_attr: Tensor) -> Tensor:
        h = self.propagate(edge_index, x=x, edge_attr=edge_attr, size=(x.size(0), x.size(0)))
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
