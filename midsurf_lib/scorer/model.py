"""``MidSurfNet``: the geometry stream, the attributed-topology stream and the pair-conditioned gate."""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn

from midsurf_lib.features.bundle import ETA_GRAPH_DISTANCE, SHAPE_AVAIL
from midsurf_lib.scorer.config import _ACTIVATIONS, ScorerConfig
from midsurf_lib.scorer.inputs import ScorerInput, ScorerOutput, as_input
from midsurf_lib.scorer.layers import _TokenBlock, FaceConv, PiecewiseLinearEncoding, _mlp, _reset_all
from midsurf_lib.scorer.routes import (
    _BagSum,
    _BlockPlan,
    _block_plans,
    _decode_keys,
    _route_max_faces,
    _route_max_keys,
    _route_mean,
    _token_ranks,
)

__all__ = ["MidSurfNet", "TOPOLOGY_PARAMS", "freeze_parameters", "widen_state"]

#: Parameter-name prefixes of the topology stream (``TrainConfig.freeze``, ``--freeze-topology``).
TOPOLOGY_PARAMS = ("node_encoder.", "layers.", "topo_mlp.")


def freeze_parameters(model: nn.Module, prefixes) -> None:
    """Turn off ``requires_grad`` of every parameter whose name starts with a prefix.

    Raises
    ------
    MidSurfError
        A prefix that names no parameter (a typo would otherwise freeze nothing).
    """
    from midsurf_lib.errors import MidSurfError

    names = [n for n, _ in model.named_parameters()]
    for pre in prefixes:
        if not any(n.startswith(pre) for n in names):
            raise MidSurfError(f"TrainConfig.freeze: no parameter starts with {pre!r}")
    for name, p in model.named_parameters():
        if any(name.startswith(pre) for pre in prefixes):
            p.requires_grad_(False)


def widen_state(state: dict, model: nn.Module) -> dict:
    """Fit a ``state_dict`` into ``model`` whose first layers take extra trailing inputs.

    Every tensor must match the model's shape, except 2-D weights that have the same
    rows and fewer columns: those are copied into the first columns and the new
    columns start at zero, so the widened model computes exactly what the old one did
    (used to fine-tune the shipped weights with ``use_aspect``).

    Raises
    ------
    MidSurfError
        A missing or unexpected key, or a shape that cannot be widened.
    """
    from midsurf_lib.errors import MidSurfError

    target = model.state_dict()
    if set(state) != set(target):
        diff = sorted(set(state) ^ set(target))
        raise MidSurfError(f"widen_state: the weights and the model have different tensors ({diff[:4]})")
    out = {}
    for key, ref in target.items():
        src = state[key]
        if tuple(src.shape) == tuple(ref.shape):
            out[key] = src
        elif src.ndim == 2 and ref.ndim == 2 and src.shape[0] == ref.shape[0] and src.shape[1] < ref.shape[1]:
            wide = torch.zeros_like(ref)
            wide[:, : src.shape[1]] = src
            out[key] = wide
        else:
            raise MidSurfError(f"widen_state: {key} has shape {tuple(src.shape)}, the model needs {tuple(ref.shape)}")
    return out


class MidSurfNet(nn.Module):
    r"""The learned face-pair scorer (see the module docstring for the equations).

    Args:
        config (ScorerConfig): Architecture and ablation switches.

    Shapes:
        - **input:** one model's :class:`PairFeatures` or :class:`ScorerInput`
          (``P = N(N-1)/2`` pairs in ``np.triu_indices(N, 1)`` order)
        - **output:** :class:`ScorerOutput` with tensors :math:`(P,)`

    Example:
        >>> net = MidSurfNet(ScorerConfig(node_attr_dim=8))
        >>> sum(p.numel() for p in net.parameters()) > 0
        True
    """

    def __init__(self, config: ScorerConfig = ScorerConfig()):
        super().__init__()
        self.config = cfg = config
        act = cfg.activation
        d = cfg.token_dim
        if cfg.geometry_stream:
            if cfg.use_criterion:
                if cfg.crit_bins:
                    self.crit_encoder = PiecewiseLinearEncoding(4 + cfg.extra_pair_dim, cfg.crit_bins)
                self.crit_mlp = _mlp(cfg.crit_in_dim, cfg.crit_hidden, 1, act)
            else:
                self.crit_const = nn.Parameter(torch.zeros(()))
            if cfg.use_shape:
                self.shape_mlp = _mlp(10, cfg.shape_hidden, 1, act)
                self.cond_mlp = _mlp(4 * cfg.use_criterion + 12 + cfg.extra_pair_dim, cfg.cond_hidden, 2, act)
        if cfg.topology_stream:
            self.node_encoder = nn.Sequential(nn.Linear(cfg.node_attr_dim, d), nn.LayerNorm(d), _ACTIVATIONS[act]())
            if cfg.topology_encoder == "gnn":
                self.layers = nn.ModuleList(
                    [FaceConv(d, cfg.edge_attr_dim, cfg.gnn_aggr, act) for _ in range(cfg.gnn_layers)]
                )
            else:
                self.layers = nn.ModuleList([_TokenBlock(d, act) for _ in range(cfg.gnn_layers)])
            self.topo_mlp = _mlp(cfg.topo_pair_dim, cfg.topo_hidden, 2 if cfg.use_rho else 1, act, norm=True)
        if cfg.fused:
            if cfg.fusion == "pair":
                self.gate_mlp = _mlp(cfg.gate_in_dim, cfg.gate_hidden, 1, act)
            else:
                self.gate_logit = nn.Parameter(torch.zeros(()))
        self.reset_parameters()

    def reset_parameters(self):
        """Default init everywhere, then the paper's special initialisations:
        zero shape-head output layer, amplitudes ``amp_init``, gate output weights zero
        with bias ``gate_bias_init``."""
        cfg = self.config
        _reset_all(self)
        with torch.no_grad():
            if hasattr(self, "crit_const"):
                self.crit_const.zero_()
            if hasattr(self, "shape_mlp"):
                self.shape_mlp[-1].weight.zero_()
                self.shape_mlp[-1].bias.zero_()
                self.cond_mlp[-1].weight.zero_()
                self.cond_mlp[-1].bias.fill_(math.log(cfg.amp_init / (1.0 - cfg.amp_init)))
            if hasattr(self, "gate_mlp"):
                self.gate_mlp[-1].weight.zero_()
                self.gate_mlp[-1].bias.fill_(cfg.gate_bias_init)
            if hasattr(self, "gate_logit"):
                self.gate_logit.fill_(cfg.gate_bias_init)

    # ------------------------------------------------------------------ encode
    def encode(self, inp: ScorerInput) -> Tensor:
        """Face tokens :math:`\\mathbf t` of shape ``[N, token_dim]``."""
        t = self.node_encoder(inp.node_attr)
        for layer in self.layers:
            t = layer(t, inp.edge_index, inp.edge_attr)
        return t

    # ------------------------------------------------------------------ decode
    def _tail(self, inp: ScorerInput, sl: slice) -> list:
        """Extra pair inputs of the variants (``use_aspect``, ``use_hops``, ``use_patch``, ``use_gauge``,
        ``use_labeller``), in that order."""
        cfg = self.config
        tail = [inp.aspect[sl]] if cfg.use_aspect else []
        if cfg.use_hops:
            tail.append(inp.eta[sl][:, ETA_GRAPH_DISTANCE : ETA_GRAPH_DISTANCE + 1])
        if cfg.use_patch:
            tail.append(inp.patch_aspect[sl])
        if cfg.use_gauge:
            tail.append(inp.gauge[sl])
        if cfg.use_labeller:
            tail.append(inp.labeller[sl])
        return tail

    def criterion_columns(self, data, sl: slice | None = None) -> Tensor:
        """The criterion MLP's raw input columns ``[c, *variant columns]`` (before any
        ``crit_bins`` encoding) of the pairs in ``sl``, all pairs by default."""
        inp = as_input(data)
        sl = slice(0, inp.n_pairs) if sl is None else sl
        tail = self._tail(inp, sl)
        return torch.cat([inp.criteria[sl], *tail], dim=-1) if tail else inp.criteria[sl]

    @torch.no_grad()
    def fit_encoding(self, inputs, labels) -> None:
        """Fit the criterion inputs' bin edges (``crit_bins``) to training models.

        Each model's pairs are weighted as in the balanced loss (half the weight of a
        model on its wall pairs, half on the rest), so every model counts the same and
        the edges are dense where the walls are. Without ``crit_bins`` this does nothing.

        Parameters
        ----------
        inputs : sequence of ScorerInput or PairFeatures
        labels : sequence of bool tensors [P], one per model
        """
        from midsurf_lib.metrics import balanced_weights

        if not hasattr(self, "crit_encoder"):
            return
        cols, weights = [], []
        for data, y in zip(inputs, labels):
            inp = as_input(data)
            if inp.n_pairs == 0:
                continue
            cols.append(self.criterion_columns(inp).cpu())
            weights.append(torch.from_numpy(balanced_weights(torch.as_tensor(y).cpu().numpy())))
        if not cols:
            from midsurf_lib.errors import MidSurfError

            raise MidSurfError("fit_encoding: no model with at least two faces")
        self.crit_encoder.fit(torch.cat(cols), torch.cat(weights))

    def _geometry(self, c: Tensor, x: Tensor, tail: list = ()):
        cfg = self.config
        # the variants' columns go last, so widening a paper checkpoint pads the end
        if cfg.use_criterion:
            z = torch.cat([c, *tail], dim=-1) if tail else c
            b = self.crit_mlp(self.crit_encoder(z) if cfg.crit_bins else z).squeeze(-1)
        else:
            b = self.crit_const.expand(c.shape[0])
        v = x[:, SHAPE_AVAIL].amax(dim=-1) if x.shape[0] else x.new_zeros(0)
        if not cfg.use_shape:
            return b, b, None, v, torch.zeros_like(b)
        a = self.shape_mlp(x).squeeze(-1)
        q = torch.tanh(0.5 * a)
        parts = ([c] if cfg.use_criterion else []) + [torch.sigmoid(b)[:, None], q.abs()[:, None], x, *tail]
        w = torch.sigmoid(self.cond_mlp(torch.cat(parts, dim=-1)))
        r = v * torch.where(q >= 0, w[:, 0] * q, w[:, 1] * q)
        return b + r, b, a, v, r

    def _topo_pair(self, t_pad: Tensor, inp: ScorerInput, i0: int, i1: int, sl: slice):
        """``z`` for the pairs of rows ``[i0, i1)`` (pair slice ``sl``)."""
        cfg = self.config
        n = inp.n_faces
        dev = t_pad.device
        rows = torch.arange(i0, i1, device=dev)
        counts = n - 1 - rows
        pi = torch.repeat_interleave(rows, counts)
        pj = torch.cat([torch.arange(i + 1, n, device=dev) for i in range(i0, i1)])
        t = t_pad[:n]
        parts = []
        if cfg.use_endpoint:
            ti, tj = t[pi], t[pj]
            parts += [ti + tj, (ti - tj).abs(), ti * tj]
        if cfg.use_route:
            parts.append(_route_mean(t, inp.dist, pi, pj, i0, i1))
            dist = inp.dist
            keys = _route_max_keys(t.detach(), dist, inp.edge_index, rows)  # [J * N, d]
            sel = _decode_keys(keys.index_select(0, (pi - i0) * n + pj), n)  # [C, d]
            parts.append(torch.gather(t_pad, 0, sel))
        if cfg.use_eta:
            parts.append(inp.eta[sl])
        return torch.cat(parts, dim=-1)

    def _topo_weights(self, tokens: Tensor):
        """Per-forward pieces of the split first Topo-Pair layer: the bag table
        ``[A; B]`` (projected tokens) and the weight of the dense blocks of ``z``."""
        cfg = self.config
        d = cfg.token_dim
        w = self.topo_mlp[0].weight  # [H, topo_pair_dim], column blocks in z order
        table, dense, col = [], [], 0
        if cfg.use_endpoint:
            table.append(tokens @ w[:, :d].t())  # A = t W_sum^T
            dense.append(w[:, d : 3 * d])  # |t_i - t_j|, t_i * t_j
            col = 3 * d
        if cfg.use_route:
            table.append(tokens @ w[:, col : col + d].t())  # B = t W_mean^T
            dense.append(w[:, col + d : col + 2 * d])  # max
            col += 2 * d
        if cfg.use_eta:
            dense.append(w[:, col : col + 4])
        tab = torch.cat(table, dim=0) if len(table) > 1 else (table[0] if table else None)
        return tab, torch.cat(dense, dim=1).t() if len(dense) > 1 else dense[0].t()

    def _topo_hidden(self, t_pad, table, w_dense, ranks, inp: ScorerInput, plan: _BlockPlan) -> Tensor:
        """First Topo-Pair layer ``W z + b`` of one block without materialising ``z``."""
        cfg = self.config
        n = inp.n_faces
        t = t_pad[:n]
        parts = []
        if cfg.use_endpoint:
            ti, tj = t.index_select(0, plan.pi), t.index_select(0, plan.pj)
            parts += [(ti - tj).abs(), ti * tj]
        if cfg.use_route:
            face = _route_max_faces(ranks[0], ranks[1], plan.levels, plan.i1 - plan.i0, plan.flat)
            parts.append(torch.gather(t_pad, 0, face))
        if cfg.use_eta:
            parts.append(inp.eta[plan.sl])
        z = torch.cat(parts, dim=-1) if len(parts) > 1 else parts[0]
        h = torch.addmm(self.topo_mlp[0].bias, z, w_dense)
        if plan.bag is not None:
            h = h + _BagSum.apply(table, plan.bag)
        return h

    def decode(self, tokens: Tensor | None, inp: ScorerInput) -> ScorerOutput:
        """Pair logits from tokens and pair features, block by block (see module docs)."""
        cfg = self.config
        keys = ("s", "g", "u", "a", "v", "b", "r", "omega", "rho")
        acc: dict[str, list] = {k: [] for k in keys}
        t_pad = table = w_dense = ranks = None
        if tokens is not None:
            t_pad = torch.cat([tokens, tokens.new_zeros(1, tokens.shape[1])], dim=0)
            table, w_dense = self._topo_weights(tokens)
            if cfg.use_route:
                ranks = _token_ranks(tokens.detach())
        for plan in _block_plans(inp, cfg):
            sl = plan.sl
            out = {}
            tail = self._tail(inp, sl)  # the variants' extra pair inputs, shared by geometry and gate
            if cfg.geometry_stream:
                out["g"], out["b"], out["a"], out["v"], out["r"] = self._geometry(inp.criteria[sl], inp.shape[sl], tail)
            else:
                x = inp.shape[sl]
                out["v"] = x[:, SHAPE_AVAIL].amax(dim=-1)
            if cfg.topology_stream:
                h = self._topo_hidden(t_pad, table, w_dense, ranks, inp, plan)
                y = self.topo_mlp[1:](h)
                out["u"] = y[:, 0]
                if cfg.use_rho:
                    out["rho"] = torch.sigmoid(y[:, 1])
            if cfg.fused:
                g, u = out["g"], out["u"]
                if cfg.fusion == "pair":
                    m = [g, u, (g - u).abs(), torch.sigmoid(g), torch.sigmoid(u)]
                    if cfg.use_rho:
                        m.append(out["rho"])
                    gin = torch.cat([torch.stack(m, dim=-1), *tail], dim=-1)
                    omega = torch.sigmoid(self.gate_mlp(gin).squeeze(-1))
                else:
                    omega = torch.sigmoid(self.gate_logit).expand_as(g)
                out["omega"] = omega
                out["s"] = g + omega * (u - g)
            else:
                out["s"] = out["g"] if cfg.geometry_stream else out["u"]
            for k in keys:
                acc[k].append(out.get(k))
        result = {}
        for k in keys:
            vals = acc[k]
            if not vals:  # no pairs (N < 2)
                result[k] = inp.criteria.new_zeros(0) if k in ("s", "v") else None
            elif vals[0] is None:
                result[k] = None
            else:
                result[k] = torch.cat(vals) if len(vals) > 1 else vals[0]
        if result["g"] is None and cfg.geometry_stream:
            result["g"] = result["s"]
        return ScorerOutput(**result)

    def forward(self, data) -> ScorerOutput:
        """Score every unordered pair of one model.

        Raises
        ------
        MidSurfError
            NaN/inf or mismatched shapes in the input.
        """
        inp = as_input(data)
        inp.validate(self.config)
        tokens = self.encode(inp) if self.config.topology_stream else None
        return self.decode(tokens, inp)
