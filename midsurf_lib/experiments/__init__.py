"""The paper's comparison suite on one protocol: ``midsurf experiments run --suite paper``.

Stages (each resumable: a stage whose ``records.json`` exists is loaded, not rerun;
training stages also resume mid-run through :func:`midsurf_lib.train.fit`):

1. ``midsurfnet``: the full model with the paper's protocol (``--epochs``), test records.
2. ``rules/<classical|midsurfer|woo>``: rule-based pipelines with their own grouping.
3. ``xgboost``, ``mlp``, ``uvnet``: learned baselines that replace only the scorer.
4. ``ablation/<row>``: every row of the paper's Table 4 (``--ablation-epochs``).
5. Tables (``figures/tables/table2_rule_based``, ``table3_learned_baselines``,
   ``table4_ablations``; Markdown + CSV), quantitative panels (``figures/quant_*.png``),
   the grouping-stability figure (``figures/grouping_stability.png``) and, when
   ``../shared/realdata`` exists, a per-part table on those real parts, scored against
   their real-benchmark labels (:mod:`midsurf_lib.experiments.real_parts`).

Every table is written with the command, epochs and wall time that produced it, and
holds every stage recorded under ``--out``, so a call that runs a few stages keeps the
rows of the others.

Modules: :mod:`~midsurf_lib.experiments.config` (``SuiteConfig``),
:mod:`~midsurf_lib.experiments.records` (stage records on disk),
:mod:`~midsurf_lib.experiments.suite` (the stages),
:mod:`~midsurf_lib.experiments.tables` (tables and figures),
:mod:`~midsurf_lib.experiments.fea_parts` (the FEA case-study parts) and
:mod:`~midsurf_lib.experiments.run` (``run_suite``, ``regenerate_figures``). The command
line is :mod:`midsurf_lib.cli.experiments`.
"""

from midsurf_lib.experiments.config import SuiteConfig
from midsurf_lib.experiments.fea_parts import composition_key, estimated_solid_dof, select_fea_parts, write_fea_case
from midsurf_lib.experiments.records import label_slug, load_stage, record_from_json, record_to_json, save_stage
from midsurf_lib.experiments.run import regenerate_figures, run_suite, wall_so_far
from midsurf_lib.experiments.suite import ablation_rows, rule_records, slug
from midsurf_lib.experiments.tables import (
    COMPLETION_COLS,
    PAIR_COLS,
    write_grouping_stability,
    write_panels,
    write_realdata,
    write_tables,
)

__all__ = [
    "COMPLETION_COLS",
    "PAIR_COLS",
    "SuiteConfig",
    "ablation_rows",
    "composition_key",
    "estimated_solid_dof",
    "label_slug",
    "load_stage",
    "record_from_json",
    "record_to_json",
    "regenerate_figures",
    "rule_records",
    "run_suite",
    "save_stage",
    "select_fea_parts",
    "slug",
    "wall_so_far",
    "write_fea_case",
    "write_grouping_stability",
    "write_panels",
    "write_realdata",
    "write_tables",
]

# Old private names, still imported by midsurf_lib.realbench.table.
_load_stage, _save_stage, _slug, _wall_so_far = load_stage, save_stage, slug, wall_so_far
