"""``ScorerConfig``: every choice of MidSurfNet, and the ablation rows of the paper's Table 4."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace

from torch import nn

from midsurf_lib.errors import MidSurfError

__all__ = ["ABLATIONS", "ScorerConfig"]


_ACTIVATIONS = {"silu": nn.SiLU, "relu": nn.ReLU, "gelu": nn.GELU}

#: Neighbourhood aggregations of :class:`~midsurf_lib.scorer.layers.FaceConv`
#: (``ScorerConfig.gnn_aggr``); the names and formulas are PyTorch Geometric's (``add`` is ``sum``).
AGGREGATIONS = ("sum", "add", "mean", "min", "max", "var", "std")

#: Columns of :func:`~midsurf_lib.scorer.inputs.pair_gauge` (``ScorerConfig.use_gauge``).
GAUGE_COLUMNS = 7
#: Columns of ``PairFeatures.labeller`` (``ScorerConfig.use_labeller``).
LABELLER_COLUMNS = 8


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
        Neighbourhood aggregations of :class:`FaceConv`, concatenated: ``sum`` (``add``),
        ``mean``, ``min``, ``max``, ``var``, ``std`` (PyTorch Geometric's names and formulas).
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
    use_aspect : bool
        Not in the paper (off by default): append the pair's aspect ``[d / (d + w_min),
        d / (d + w_max)]`` (``d`` the pair distance, ``w`` the face widths ``2A/P``) to the
        criterion MLP, the conditional shape weights and the gate, so a pair thicker than
        its faces are wide can be told from a wall. The paper's inputs normalise ``d`` by
        the part's diagonal only; on real parts that cannot separate a 1 mm ledge strip
        1.5 mm from the opposite skin from a wall (issue 15, ``benchmarks/RESULTS.md``).
        Needs bundles with ``face_width`` (feature version 2).
    use_hops : bool
        Not in the paper (off by default): append the pair's hop distance
        ``eta[:, graph_distance]`` (``D_ij / N``) to the same three inputs (faces next to
        each other in the face graph are seldom the two skins of one wall); the paper keeps
        that statistic in the topology stream only, whose pair logit transfers poorly to
        real parts. On its own it changes little (real val macro AP 0.738 with it,
        0.722 without, one run each; ``benchmarks/RESULTS.md``, issue 15 third pass).
    use_patch : bool
        Not in the paper (off by default): append the pair's aspect over the faces'
        smooth-patch widths (``pair_aspect(f, "patch_width")``: faces joined by tangent
        edges count as one patch) after the other extra columns. A wall the B-Rep splits
        into strips gets the width of the whole wall, a strip bounded by sharp edges keeps
        its own. In an XGBoost probe on the real train split it lifted real test F1 from
        0.830 to 0.870 (``benchmarks/patch_aspect_probe.py``). Needs bundles with
        ``patch_width`` (feature version 3).
    use_gauge : bool
        Not in the paper (off by default): append the pair's ray-gauge inputs
        (:func:`~midsurf_lib.scorer.inputs.pair_gauge`, 7 columns: the opposing-ray
        coverages ``min / max f``, the ray gauge ``t / L`` and ``t`` over the face and
        smooth-patch widths) after the other extra columns. ``d`` is the *closest*
        distance of two faces, ``t`` the median length of the rays that cross the
        material from one to the other: a fillet beside the plane it pairs against has
        ``d`` near 0 whatever the wall's thickness, and a strip tilted against a face has
        overlap without opposition. These are the measurements the real-part labeller
        decides with, so on ``data/realbench`` they also bring the scorer closer to the
        labels' convention (``benchmarks/gauge_feature_probe.py``). Needs bundles with
        ``gauge`` (feature version 4).
    use_labeller : bool
        Not in the paper (off by default): append the wall labeller's reading of the pair
        (``PairFeatures.labeller``, 8 columns: its decision, whether the pair is a
        candidate, its two coverages, its thinness and backing tests as ``r / (1 + r)``,
        the pair's thickness over the diagonal and whether a face of it closes a larger
        wall) after the other extra columns. The labeller is a rule that follows
        ``docs/convention.md`` closely but not everywhere; with its reading as input, a
        scorer trained on construction and audited labels learns where the rule is wrong
        instead of relearning the rule. Needs bundles with ``labeller`` (feature version 5).
    crit_bins : int
        Not in the paper (0, off, by default): encode each input column of the criterion
        MLP piecewise-linearly over ``crit_bins`` quantile bins of the training pairs
        (:class:`~midsurf_lib.scorer.layers.PiecewiseLinearEncoding`, bin edges fitted by
        :func:`~midsurf_lib.train.fit` and stored with the weights). On the real train
        split a 64-64 MLP over ``[c, aspect]`` reaches pooled real val AP 0.707 on the
        raw columns and 0.830 on this encoding, against 0.855 for XGBoost on the same
        columns (``benchmarks/learner_gap_probe.py``): the raw MLP underfits thresholds
        that trees find at once.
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
    use_aspect: bool = False
    use_hops: bool = False
    use_patch: bool = False
    use_gauge: bool = False
    use_labeller: bool = False
    crit_bins: int = 0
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
        if self.topology_stream and self.topology_encoder == "gnn" and (
            not self.gnn_aggr or any(a not in AGGREGATIONS for a in self.gnn_aggr)
        ):
            raise MidSurfError(f"ScorerConfig: gnn_aggr must be some of {', '.join(AGGREGATIONS)}, got {list(self.gnn_aggr)}")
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
        if self.crit_bins < 0 or self.crit_bins == 1:
            raise MidSurfError(f"ScorerConfig: crit_bins must be 0 (raw inputs) or >= 2, got {self.crit_bins}")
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
    def extra_pair_dim(self) -> int:
        """Columns appended to the geometry and gate inputs: aspect (2), hop distance (1), patch aspect (2),
        ray gauge (7), labeller (8)."""
        return (2 * self.use_aspect + self.use_hops + 2 * self.use_patch + GAUGE_COLUMNS * self.use_gauge
                + LABELLER_COLUMNS * self.use_labeller)

    @property
    def crit_in_dim(self) -> int:
        """Input width of the criterion MLP (times ``crit_bins`` when encoded)."""
        return (4 + self.extra_pair_dim) * max(self.crit_bins, 1)

    @property
    def gate_in_dim(self) -> int:
        return (6 if self.use_rho else 5) + self.extra_pair_dim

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
