r"""MidSurfNet: the dual-stream learned face-pair scorer (paper Secs. 4.2-4.3).

The scorer reads one model's :class:`~midsurf_lib.features.bundle.PairFeatures` and
returns one fused logit per unordered face pair, in the bundle's pair order
(``np.triu_indices(N, 1)``). It follows the PyG link-prediction layout: face tokens are
*encoded* once by the topology GNN, then every pair is *decoded* from the tokens and its
pair features.

Geometry stream (Sec. 4.2.1-4.2.2)
    .. math::

        b_{ij} &= \Phi_\mathrm{crit}(\mathbf c_{ij}), \qquad
        a_{ij} = \Phi_\mathrm{shape}(\mathbf x_{ij}), \qquad
        q_{ij} = \tanh(a_{ij}/2),\\
        (w^+_{ij}, w^-_{ij}) &= \sigma\big(\Phi_\mathrm{cond}
            ([\mathbf c_{ij} \,\|\, \sigma(b_{ij}) \,\|\, |q_{ij}| \,\|\, \mathbf x_{ij}])\big),\\
        r_{ij} &= v_{ij}\,\big(w^+_{ij} q_{ij}\,[q_{ij}\ge 0] + w^-_{ij} q_{ij}\,[q_{ij}<0]\big),
        \qquad \hat g_{ij} = b_{ij} + r_{ij},

    with :math:`v_{ij}` the maximum of the three availability indicators, so
    :math:`|r_{ij}| < 1`.

Attributed-topology stream (Sec. 4.2.3)
    Three message-passing layers (:class:`FaceConv`) turn node attributes and edge
    attributes into 96-d tokens :math:`\mathbf t_i`; the topo-pair feature

    .. math::

        \mathbf z_{ij} = [\mathbf t_i+\mathbf t_j \,\|\, |\mathbf t_i-\mathbf t_j| \,\|\,
        \mathbf t_i\odot\mathbf t_j \,\|\, \operatorname{mean}_{k\in\mathcal P_{ij}}\mathbf t_k
        \,\|\, \operatorname{max}_{k\in\mathcal P_{ij}}\mathbf t_k \,\|\, \boldsymbol\eta_{ij}]
        \in \mathbb R^{484}

    (pooled terms are zero when the all-shortest-route set :math:`\mathcal P_{ij}` is
    empty) is mapped by the Topo-Pair Scorer to :math:`u_{ij}` and
    :math:`\rho_{ij} = \sigma(\cdot)`.

Pair-conditioned gate (Sec. 4.3)
    .. math::

        \mathbf m_{ij} = [\hat g, u, |\hat g-u|, \sigma(\hat g), \sigma(u), \rho]_{ij},\qquad
        \omega_{ij} = \sigma(\Phi_\mathrm{gate}(\mathbf m_{ij})),\qquad
        s_{ij} = \hat g_{ij} + \omega_{ij}(u_{ij} - \hat g_{ij}).

Memory
    Route pooling never materialises an ``N x N x N`` tensor. Pairs are decoded in blocks
    of consecutive rows of the upper triangle (so block outputs concatenate in pair
    order; at most ``pair_chunk`` pairs each). Mean pooling uses the route sets
    ``{k != i, j : D_ik + D_kj = D_ij}`` as a sparse bag per pair (the decode never
    materialises ``z``: the first Topo-Pair layer is applied block-wise, and its
    sum / mean blocks act on projected tokens, see "fast decode structures" below;
    :func:`_route_mean` is the dense-mask form of the same mean). Max pooling is exact
    and cheap through the recursion

    .. math::

        \mathcal P_{ia} = \bigcup_{b \in \mathcal N(a),\, D_{ib} = D_{ia}-1}
        \big(\{b\} \cup \mathcal P_{ib}\big) \quad (D_{ia} \ge 2),
        \qquad \mathcal P_{ia} = \emptyset \quad (D_{ia} \le 1 \text{ or cross-component}),

    evaluated level by level (in :math:`D_{ia}`) under ``no_grad`` for the block's rows
    ``i``; it yields the *index* of the maximising face per channel (smallest face id on
    exact ties), and the pooled value is gathered from the tokens with gradients. Cost
    ``O(N E d)`` time and ``O(J N d)`` memory for ``J`` rows per block (exact for float32
    tokens, which the packed keys compare bit-exactly; the decode runs it on int16
    per-channel ranks of those keys, the same order).

Choices where the paper is open (all kept in :class:`ScorerConfig`)
    * MLPs use SiLU; geometry MLPs are plain ``Linear``/SiLU stacks
      (``crit_hidden=(64, 64)``, ``shape_hidden=(32, 32)``, ``cond_hidden=(32,)``); the
      Topo-Pair Scorer (``topo_hidden=(128, 64)``) and the GNN use LayerNorm after each
      hidden ``Linear`` because the 484-d feature mixes sums, products and statistics of
      different scales; the gate is ``6 -> 16 -> 1``.
    * :class:`FaceConv` aggregates edge-conditioned messages by mean and max and updates
      residually with LayerNorm (see its docstring).
    * *W/O Criterion* replaces :math:`b_{ij}` by one learned scalar and drops
      :math:`\mathbf c_{ij}` from :math:`\Phi_\mathrm{cond}`'s input; *W/O Shape* sets
      :math:`r=0` (no shape head, no auxiliary shape loss); *W/O Topology GNN* builds tokens
      from node attributes with residual MLP blocks of the same depth and width (no
      message passing, no edge attributes); *W/O R_topo* drops :math:`\rho` from the gate
      input (5-d); *Global Fusion* uses one learned :math:`\omega=\sigma(\cdot)` (initial
      logit -3); single-stream variants output :math:`s=\hat g` or :math:`s=u`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, fields, replace

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor, nn
from torch_geometric.nn import MessagePassing

from midsurf_lib.errors import MidSurfError
from midsurf_lib.features.bundle import SHAPE_AVAIL, PairFeatures, pair_index

__all__ = [
    "ABLATIONS",
    "FaceConv",
    "MidSurfNet",
    "ScorerConfig",
    "ScorerInput",
    "ScorerOutput",
    "as_input",
    "predict",
    "route_max_index",
    "score_pairs",
    "sigmoid64",
]

_ACTIVATIONS = {"silu": nn.SiLU, "relu": nn.ReLU, "gelu": nn.GELU}


# ------------------------------------------------------------------------- config


@dataclass(frozen=True)
class ScorerConfig:
    """Architecture and ablation switches of :class:`MidSurfNet`.

    Attributes
    ----------
    node_attr_dim : int
        Number of node-attribute columns ``F`` (``PairFeatures.node_attr.shape[1]``;
        22 = ``len(features.topology.NODE_ATTR_NAMES)``, :func:`~midsurf_lib.train.fit`
        takes it from the data).
    edge_attr_dim : int
        Edge-attribute columns (4: concave / smooth / convex one-hot, dihedral / pi).
    token_dim : int
        Face-token width ``d`` (96 in the paper).
    gnn_layers : int
        Message-passing layers (3 in the paper).
    gnn_aggr : tuple of str
        Neighbourhood aggregations of :class:`FaceConv`, concatenated.
    crit_hidden, shape_hidden, cond_hidden, topo_hidden, gate_hidden : tuple of int
        Hidden widths of :math:`\\Phi_\\mathrm{crit}`, :math:`\\Phi_\\mathrm{shape}`,
        :math:`\\Phi_\\mathrm{cond}`, the Topo-Pair Scorer and :math:`\\Phi_\\mathrm{gate}`.
    activation : str
        ``silu`` | ``relu`` | ``gelu``.
    amp_init : float
        Initial conditional shape amplitudes :math:`w^\\pm` (0.05).
    gate_bias_init : float
        Initial gate output bias (-3, so :math:`\\omega \\approx 0.047`).
    use_criterion, use_shape : bool
        Geometry mechanisms (ablations *W/O Criterion*, *W/O Shape*).
    geometry_stream, topology_stream : bool
        Keep the stream (*Topology Stream Only* / *Geometry Stream Only* turn one off).
    topology_encoder : str
        ``gnn`` (message passing) or ``mlp`` (*W/O Topology GNN*).
    use_endpoint, use_route, use_eta : bool
        Terms of :math:`\\mathbf z_{ij}` (*W/O Endpoint Relation*, *W/O Shortest-Route*,
        *W/O Structural Statistics*).
    use_rho : bool
        Feed :math:`\\rho_{ij}` to the gate (*W/O R_topo* sets False).
    fusion : str
        ``pair`` (pair-conditioned gate) or ``global`` (one learned :math:`\\omega`).
    pair_chunk : int
        Most pairs decoded per block.
    route_rows_budget : int
        Most ``rows x N`` entries of one block's max-pooling recursion (memory is about
        ``12 * token_dim`` bytes per entry).
    """

    node_attr_dim: int = 22
    edge_attr_dim: int = 4
    token_dim: int = 96
    gnn_layers: int = 3
    gnn_aggr: tuple = ("mean", "max")
    crit_hidden: tuple = (64, 64)
    shape_hidden: tuple = (32, 32)
    cond_hidden: tuple = (32,)
    topo_hidden: tuple = (128, 64)
    gate_hidden: tuple = (16,)
    activation: str = "silu"
    amp_init: float = 0.05
    gate_bias_init: float = -3.0
    use_criterion: bool = True
    use_shape: bool = True
    geometry_stream: bool = True
    topology_stream: bool = True
    topology_encoder: str = "gnn"
    use_endpoint: bool = True
    use_route: bool = True
    use_eta: bool = True
    use_rho: bool = True
    fusion: str = "pair"
    pair_chunk: int = 8192
    route_rows_budget: int = 1 << 18

    def __post_init__(self):
        for key in ("crit_hidden", "shape_hidden", "cond_hidden", "topo_hidden", "gate_hidden", "gnn_aggr"):
            object.__setattr__(self, key, tuple(getattr(self, key)))
        if not (self.geometry_stream or self.topology_stream):
            raise MidSurfError("ScorerConfig: at least one stream must be kept")
        if self.geometry_stream and not (self.use_criterion or self.use_shape):
            raise MidSurfError("ScorerConfig: the geometry stream needs the criterion or the shape head")
        if self.topology_stream and not (self.use_endpoint or self.use_route or self.use_eta):
            raise MidSurfError("ScorerConfig: the topo-pair feature would be empty")
        if self.topology_encoder not in ("gnn", "mlp"):
            raise MidSurfError(f"ScorerConfig: topology_encoder must be 'gnn' or 'mlp', got {self.topology_encoder!r}")
        if self.fusion not in ("pair", "global"):
            raise MidSurfError(f"ScorerConfig: fusion must be 'pair' or 'global', got {self.fusion!r}")
        if self.activation not in _ACTIVATIONS:
            raise MidSurfError(f"ScorerConfig: unknown activation {self.activation!r}")
        if not 0.0 < self.amp_init < 1.0:
            raise MidSurfError("ScorerConfig: amp_init must lie in (0, 1)")
        if self.node_attr_dim < 1 or self.token_dim < 1 or self.gnn_layers < 0:
            raise MidSurfError("ScorerConfig: node_attr_dim and token_dim must be >= 1, gnn_layers >= 0")
        if self.pair_chunk < 1 or self.route_rows_budget < 1:
            raise MidSurfError("ScorerConfig: pair_chunk and route_rows_budget must be >= 1")

    @property
    def fused(self) -> bool:
        """Both streams present (so a gate or global mixture fuses them)."""
        return self.geometry_stream and self.topology_stream

    @property
    def topo_pair_dim(self) -> int:
        """Width of :math:`\\mathbf z_{ij}` (484 for the full model)."""
        d = self.token_dim
        return 3 * d * self.use_endpoint + 2 * d * self.use_route + 4 * self.use_eta

    @property
    def gate_in_dim(self) -> int:
        return 6 if self.use_rho else 5

    def to_dict(self) -> dict:
        """Plain-JSON form (tuples become lists)."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, d: dict) -> ScorerConfig:
        """Inverse of :meth:`to_dict`; unknown keys raise :class:`MidSurfError`."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise MidSurfError(f"ScorerConfig: unknown field(s) {unknown}")
        try:
            return cls(**d)
        except TypeError as exc:
            raise MidSurfError(f"ScorerConfig: {exc}") from None


_FULL = ScorerConfig()
#: The rows of the paper's Table 4 (ablation of the learned face-pair scorer).
ABLATIONS: dict[str, ScorerConfig] = {
    "W/O Criterion": replace(_FULL, use_criterion=False),
    "W/O Shape": replace(_FULL, use_shape=False),
    "Geometry Stream Only": replace(_FULL, topology_stream=False),
    "W/O Topology GNN": replace(_FULL, topology_encoder="mlp"),
    "W/O Endpoint Relation": replace(_FULL, use_endpoint=False),
    "W/O Shortest-Route": replace(_FULL, use_route=False),
    "W/O Structural Statistics": replace(_FULL, use_eta=False),
    "W/O R_topo": replace(_FULL, use_rho=False),
    "Topology Stream Only": replace(_FULL, geometry_stream=False),
    "Global Fusion": replace(_FULL, fusion="global"),
    "Full Model": _FULL,
}


# ---------------------------------------------------------------------- inputs/outputs


def _check_finite(name: str, key: str, t: Tensor) -> None:
    if t.numel() and not bool(torch.isfinite(t).all()):
        bad = int((~torch.isfinite(t)).sum())
        raise MidSurfError(f"{name}: scorer input '{key}' contains {bad} NaN/inf value(s)")


@dataclass(frozen=True, eq=False)
class ScorerInput:
    """Torch view of one model's features (what :meth:`MidSurfNet.forward` reads).

    Shapes: ``criteria [P, 4]``, ``shape [P, 10]``, ``eta [P, 4]``, ``node_attr [N, F]``,
    ``edge_index [2, 2E]``, ``edge_attr [2E, 4]``, ``dist [N, N]`` (int32, sentinel N).
    """

    name: str
    n_faces: int
    criteria: Tensor
    shape: Tensor
    eta: Tensor
    node_attr: Tensor
    edge_index: Tensor
    edge_attr: Tensor
    dist: Tensor
    #: Per-input structures that depend only on the graph and the block plan (index
    #: tensors, route-set structure, finiteness check), filled lazily by the scorer. Not
    #: an init field, so ``replace`` / :meth:`to` start with an empty cache.
    cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def n_pairs(self) -> int:
        return self.n_faces * (self.n_faces - 1) // 2

    @classmethod
    def from_features(cls, f: PairFeatures) -> ScorerInput:
        """Convert a bundle (float32 / int64 / int32 tensors; arrays that already have the
        right dtype are shared, not copied)."""
        def flt(a):
            return torch.as_tensor(np.ascontiguousarray(a, dtype=np.float32))

        return cls(
            name=f.name,
            n_faces=int(f.n_faces),
            criteria=flt(f.criteria),
            shape=flt(f.shape),
            eta=flt(f.eta),
            node_attr=flt(f.node_attr),
            edge_index=torch.as_tensor(np.asarray(f.edge_index, dtype=np.int64)).reshape(2, -1),
            edge_attr=flt(f.edge_attr).reshape(-1, f.edge_attr.shape[-1] if f.edge_attr.ndim == 2 else 4),
            dist=torch.as_tensor(np.asarray(f.dist, dtype=np.int32)),
        )

    def to(self, device) -> ScorerInput:
        """The same input on another torch device."""
        keys = ("criteria", "shape", "eta", "node_attr", "edge_index", "edge_attr", "dist")
        return replace(self, **{k: getattr(self, k).to(device) for k in keys})

    def validate(self, cfg: ScorerConfig) -> None:
        """Finite values and shapes matching ``cfg``; raise :class:`MidSurfError`."""
        n, p = self.n_faces, self.n_pairs
        for key, shp in (("criteria", (p, 4)), ("shape", (p, 10)), ("eta", (p, 4)), ("dist", (n, n))):
            t = getattr(self, key)
            if tuple(t.shape) != shp:
                raise MidSurfError(f"{self.name}: scorer input '{key}' has shape {tuple(t.shape)}, expected {shp}")
        if cfg.topology_stream and tuple(self.node_attr.shape) != (n, cfg.node_attr_dim):
            raise MidSurfError(
                f"{self.name}: node_attr has shape {tuple(self.node_attr.shape)}, "
                f"the scorer expects ({n}, {cfg.node_attr_dim})"
            )
        if self.edge_attr.shape[0] != self.edge_index.shape[1] or self.edge_attr.shape[-1] != cfg.edge_attr_dim:
            raise MidSurfError(f"{self.name}: edge_attr has shape {tuple(self.edge_attr.shape)}")
        # finiteness is checked once per tensor state: the stamp holds each tensor's
        # identity, storage and in-place version counter, so a modified tensor is rechecked
        stamp = tuple(
            (id(t), t.data_ptr(), t._version)
            for t in (getattr(self, k) for k in ("criteria", "shape", "eta", "node_attr", "edge_attr"))
        )
        if self.cache.get("finite") == stamp:
            return
        for key in ("criteria", "shape", "eta", "node_attr", "edge_attr"):
            _check_finite(self.name, key, getattr(self, key))
        self.cache["finite"] = stamp


def as_input(data) -> ScorerInput:
    """Accept a :class:`PairFeatures` or a :class:`ScorerInput`."""
    if isinstance(data, ScorerInput):
        return data
    if isinstance(data, PairFeatures):
        return ScorerInput.from_features(data)
    raise MidSurfError(f"scorer input must be PairFeatures or ScorerInput, got {type(data).__name__}")


@dataclass
class ScorerOutput:
    """All per-pair quantities ``[P]`` (``None`` where an ablation removes the term).

    ``s`` fused logit; ``g`` geometry logit :math:`\\hat g`; ``u`` topology logit; ``a`` raw
    shape logit; ``v`` shape availability (0/1); ``b`` criterion baseline; ``r`` bounded
    shape correction; ``omega`` gate weight; ``rho`` topology-conditioning signal.
    """

    s: Tensor
    g: Tensor | None = None
    u: Tensor | None = None
    a: Tensor | None = None
    v: Tensor | None = None
    b: Tensor | None = None
    r: Tensor | None = None
    omega: Tensor | None = None
    rho: Tensor | None = None


# --------------------------------------------------------------------------- layers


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


# --------------------------------------------------------------------- route pooling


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


# ---------------------------------------------------------------------------- model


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
                self.crit_mlp = _mlp(4, cfg.crit_hidden, 1, act)
            else:
                self.crit_const = nn.Parameter(torch.zeros(()))
            if cfg.use_shape:
                self.shape_mlp = _mlp(10, cfg.shape_hidden, 1, act)
                self.cond_mlp = _mlp(4 * cfg.use_criterion + 12, cfg.cond_hidden, 2, act)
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
    def _geometry(self, c: Tensor, x: Tensor):
        cfg = self.config
        if cfg.use_criterion:
            b = self.crit_mlp(c).squeeze(-1)
        else:
            b = self.crit_const.expand(c.shape[0])
        v = x[:, SHAPE_AVAIL].amax(dim=-1) if x.shape[0] else x.new_zeros(0)
        if not cfg.use_shape:
            return b, b, None, v, torch.zeros_like(b)
        a = self.shape_mlp(x).squeeze(-1)
        q = torch.tanh(0.5 * a)
        parts = ([c] if cfg.use_criterion else []) + [torch.sigmoid(b)[:, None], q.abs()[:, None], x]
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
            if cfg.geometry_stream:
                out["g"], out["b"], out["a"], out["v"], out["r"] = self._geometry(inp.criteria[sl], inp.shape[sl])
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
                    omega = torch.sigmoid(self.gate_mlp(torch.stack(m, dim=-1)).squeeze(-1))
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


# ---------------------------------------------------------------------- inference


@torch.no_grad()
def score_pairs(model: MidSurfNet, data) -> np.ndarray:
    """Fused logits ``s`` ``[P]`` (float64) in pair order, in eval mode, no gradients."""
    was = model.training
    model.eval()
    try:
        s = model(data).s
    finally:
        model.train(was)
    return s.double().cpu().numpy()


def sigmoid64(s: np.ndarray) -> np.ndarray:
    """Numerically stable float64 logistic (saturates only beyond |s| ~ 37)."""
    s = np.asarray(s, dtype=np.float64)
    out = np.empty_like(s)
    pos = s >= 0
    out[pos] = 1.0 / (1.0 + np.exp(-s[pos]))
    e = np.exp(s[~pos])
    out[~pos] = e / (1.0 + e)
    return out


def predict(model_nn: MidSurfNet, features, theta: float) -> tuple[np.ndarray, np.ndarray]:
    """Pair-score matrix and retained support relations at one threshold.

    Parameters
    ----------
    model_nn : MidSurfNet
    features : PairFeatures or ScorerInput
    theta : float
        Operating point; pairs with :math:`p_{ij} \\ge \\theta` are retained
        (Eq. pair_decision).

    Returns
    -------
    P : float64 [N, N]
        :math:`p_{ij} = \\sigma(s_{ij})`, symmetric, zero diagonal.
    edges : int64 [K, 2]
        Retained pairs ``i < j`` in pair order.
    """
    inp = as_input(features)
    n = inp.n_faces
    p = sigmoid64(score_pairs(model_nn, inp))
    mat = np.zeros((n, n), dtype=np.float64)
    iu = np.triu_indices(n, 1)
    mat[iu] = p
    mat.T[iu] = p
    keep = p >= float(theta)
    return mat, pair_index(n)[keep]
