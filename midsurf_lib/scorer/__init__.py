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

Modules
    :mod:`~midsurf_lib.scorer.config` (``ScorerConfig``, ``ABLATIONS``),
    :mod:`~midsurf_lib.scorer.inputs` (``ScorerInput``, ``ScorerOutput``),
    :mod:`~midsurf_lib.scorer.layers` (MLPs, ``FaceConv``),
    :mod:`~midsurf_lib.scorer.routes` (route pooling and the fast decode structures),
    :mod:`~midsurf_lib.scorer.model` (``MidSurfNet``),
    :mod:`~midsurf_lib.scorer.inference` (``score_pairs``, ``sigmoid64``, ``predict``).
    Checkpoints hold state dicts only (:mod:`midsurf_lib.checkpoint`), so where a class
    lives does not change what loads.
"""

from midsurf_lib.scorer.config import ABLATIONS, ScorerConfig
from midsurf_lib.scorer.inference import predict, score_pairs, sigmoid64
from midsurf_lib.scorer.inputs import ScorerInput, ScorerOutput, as_input, pair_aspect, pair_gauge
from midsurf_lib.scorer.layers import FaceConv
from midsurf_lib.scorer.model import TOPOLOGY_PARAMS, MidSurfNet, freeze_parameters, widen_state
from midsurf_lib.scorer.routes import route_max_index

__all__ = [
    "ABLATIONS",
    "FaceConv",
    "TOPOLOGY_PARAMS",
    "MidSurfNet",
    "ScorerConfig",
    "ScorerInput",
    "ScorerOutput",
    "as_input",
    "freeze_parameters",
    "pair_aspect",
    "pair_gauge",
    "predict",
    "route_max_index",
    "score_pairs",
    "sigmoid64",
    "widen_state",
]
