"""Rule-based face-pairing pipelines: classical criteria, MidSurfer-style, Woo-style.

Each pipeline is a *complete* pipeline, as in the paper's Sec. 6.4.1: it decides which
unordered face pairs are support relations **and** assembles them into opposing face
groups with its own greedy, order-dependent merge. Those groupings are deliberately not
produced by :func:`midsurf_lib.compose.compose`: that rule-based grouping depends on
processing order and thresholds while the deterministic composition does not is the
grouping-stability comparison of the paper (Fig. QS_FP-e). :func:`grouping_outcomes`
runs a pipeline over several orders and threshold settings and counts the distinct
groupings it returns.

Common interface
----------------
Every pipeline has a frozen config dataclass and is called as
``run(model, features, config) -> RuleResult`` (:func:`run` dispatches on the config
type). A :class:`RuleResult` holds

- ``edges`` [K, 2] (``i < j``, sorted): the pairs that pass the pipeline's pair tests,
  its pair-level prediction (what precision / recall / F1 are computed on);
- ``accepted`` [K]: which of those the greedy merge accepted into a group;
- ``groups``: the pipeline's own grouping, in creation order; :func:`to_composition`
  turns it into the canonical form of :class:`~midsurf_lib.compose.Composition`;
- ``scores`` [N, N] or ``None``: a symmetric soft score, ``>= 0.5`` exactly for the pairs
  in ``edges`` (diagonal 0);
- ``seconds``: wall time of the pipeline (features excluded); ``failed`` / ``reason``
  when the pipeline gave up (Woo-style splitter failure or explosion); ``info``: the
  pipeline's intermediate numbers (detected thickness, per-stage counts, cells).

The pipelines read only :class:`~midsurf_lib.features.bundle.PairFeatures` arrays
(``min_dist`` in mm, directional ``overlap``, the normal-cosine column of ``criteria``,
hop distances ``dist``), the model's face areas and adjacency, and, for the Woo-style
splitter only, ``Model.shape``.

Criteria (paper Sec. 3.2)
-------------------------
With ``d_ij`` the minimum face distance, ``n_ij`` the normal cosine and ``o_ij`` the
directional overlap, a pair passes the classical tests when::

    d_ij <= t_wall,    180 - angle(nu_i, nu_j) <= tau_n  (i.e. n_ij <= -cos tau_n),
    min(o_ij, o_ji) >= tau_o.

Greedy merge (:func:`greedy_merge`)
-----------------------------------
Pairs are processed in a given order (``"distance"``: ascending ``d_ij``; ``"id"``: pair
index order; ``"reverse-id"``; ``"overlap"``: descending min overlap; ``"random"`` or
``"random:SEED"``). A pair ``(i, j)`` with both faces free opens a new group ``({i}, {j})``;
with one face in group ``k`` the free face joins the opposite side of ``k``; with both in
the same group it is accepted only when they already sit on opposite sides; with the two
faces in different groups it is rejected (``merge="reject"``) or the two groups are
merged with consistent sides (``merge="merge"``). So the result depends on the order.

Limitations by design (they show in the comparison table)
---------------------------------------------------------
- Classical: one global ``t_wall``; the min-overlap test rejects a large face opposed
  by several smaller ones.
- MidSurfer-style: a *single* thickness mode (the dominant peak of the candidate-distance
  histogram); walls of another thickness are missed unless the complementary pass
  recovers them (multi-wall models are unsupported, as in the paper).
- Woo-style: one global constant thickness; variable-thickness walls are missed and the
  splitter can fail or explode; both are recorded as ``failed``.

Modules
-------
:mod:`~midsurf_lib.baselines.rules.result` (``RuleResult``),
:mod:`~midsurf_lib.baselines.rules.config` (the four configs),
:mod:`~midsurf_lib.baselines.rules.inputs` (the arrays the pipelines read),
:mod:`~midsurf_lib.baselines.rules.thickness` (thickness modes),
:mod:`~midsurf_lib.baselines.rules.merge` (the greedy merge), one module per pipeline
(:mod:`~midsurf_lib.baselines.rules.classical`, :mod:`~midsurf_lib.baselines.rules.midsurfer`,
:mod:`~midsurf_lib.baselines.rules.woo` with its cell splitter
:mod:`~midsurf_lib.baselines.rules.woo_cells`), :mod:`~midsurf_lib.baselines.rules.dispatch`
(``run``) and :mod:`~midsurf_lib.baselines.rules.stability` (the grouping-stability study).
"""

from midsurf_lib.baselines.rules.classical import run_classical
from midsurf_lib.baselines.rules.config import MERGE_RULES, ORDERS, SUPPORTED_CATEGORIES, ClassicalConfig, MidSurferConfig, ThicknessConfig, WooConfig
from midsurf_lib.baselines.rules.dispatch import run
from midsurf_lib.baselines.rules.merge import greedy_merge, pair_order
from midsurf_lib.baselines.rules.midsurfer import run_midsurfer
from midsurf_lib.baselines.rules.result import RuleResult, canonical_groups, to_composition
from midsurf_lib.baselines.rules.stability import GroupingOutcome, grouping_outcomes, threshold_grid
from midsurf_lib.baselines.rules.thickness import ThicknessModes, detect_thickness
from midsurf_lib.baselines.rules.woo import run_woo

__all__ = [
    "MERGE_RULES",
    "ORDERS",
    "SUPPORTED_CATEGORIES",
    "ClassicalConfig",
    "GroupingOutcome",
    "MidSurferConfig",
    "RuleResult",
    "ThicknessConfig",
    "ThicknessModes",
    "WooConfig",
    "canonical_groups",
    "detect_thickness",
    "greedy_merge",
    "grouping_outcomes",
    "pair_order",
    "run",
    "run_classical",
    "run_midsurfer",
    "run_woo",
    "threshold_grid",
    "to_composition",
]
