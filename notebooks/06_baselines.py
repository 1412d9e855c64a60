# ---
# jupyter:
#   jupytext:
#     cell_metadata_filter: tags,-all
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 06 · Rule-based and learned baselines (Tables 2 and 3)
#
# **What you will learn.**
#
# * the three **rule-based pipelines** the paper compares with: classical criteria with a
#   greedy merge, a MidSurfer-style pipeline (one detected wall thickness) and a Woo-style
#   divide-and-conquer; each makes its own groups, so their completion rate is measured
#   on their own grouping;
# * the **learned baselines** that replace only the scorer (XGBoost and an MLP on the
#   handcrafted pair features, a UV-Net-style encoder with a pair head): same split,
#   same pair domain, same class weighting, same validation threshold rule;
# * why a rule-based grouping depends on the order in which pairs are merged and on its
#   thresholds, while Algorithm 1 gives one answer for one support graph;
# * how one row of those tables is made, by computing two rows live (the MidSurfer-style
#   pipeline and the XGBoost baseline on the test parts of `data/samples`), and how the
#   stored tables in `figures/tables` were made from the same functions on the full
#   synthetic benchmark.
#
# The live rows take seconds on three small test parts: they show how a row is computed,
# not how good a method is. The stored tables are the measurement.

# %% tags=["parameters"]
# needs: samples, midsurf_lib.experiments.rule_records
from midsurf_lib.viz import configure_backend, fast_mode
from midsurf_lib.teaching.examples import samples_dir
from midsurf_lib.teaching.lessons import figures_dir

FAST = fast_mode()
BACKEND = configure_backend()
ROOT = samples_dir()
CACHE = ROOT.parent / "cache" / "features"  # the feature cache shared with the `midsurf` commands
STORED = figures_dir() / "tables"           # written by `midsurf experiments run --suite paper`
XGB_ROUNDS = 20 if FAST else 300            # boosting rounds of the live XGBoost row (the suite: 300)

# %% [markdown]
# ## 1 · Two rows, computed here
# A row of Table 2 or 3 is a summary of one **record per test part**: the part's pair
# counts (true / false positives, false negatives against its labels), its average
# precision when the method gives scores, and whether its composed groups equal the
# labelled ones. `summary_row` pools the pair counts over all parts (micro precision,
# recall, F1), averages the AP over parts (macro) and counts completed parts per
# category.
#
# **A rule-based row.** `rule_records` runs a rule pipeline on each test part; the
# pipeline decides its own pairs *and* its own groups (MidSurfer-style: one detected wall
# thickness, hierarchical filters, its own grouping).

# %%
from midsurf_lib.baselines.rules import MidSurferConfig
from midsurf_lib.dataset import Dataset
from midsurf_lib.evaluation import load_items, summary_row
from midsurf_lib.experiments import rule_records

dataset = Dataset(ROOT)
items = {split: load_items(ROOT, split, CACHE) for split in ("train", "val", "test")}
rule_recs, rule_info = rule_records(items["test"], lambda name: dataset.sample(name).load_model(), MidSurferConfig(),
                                    "MidSurfer-style")
for r in rule_recs:
    print(f"  {r.name} ({r.kind}, {r.n_faces} faces): tp {r.prf.tp}, fp {r.prf.fp}, fn {r.prf.fn}; "
          f"groups {r.matched}/{r.n_ref_groups} matched, completed {r.completed}")
print(rule_info)

# %% [markdown]
# **A learned row.** The XGBoost baseline replaces only the scorer: it learns a pair
# score from the handcrafted columns `[c, x, eta]` of the training parts (balanced
# weights per part), picks its threshold on the validation parts by the same F1 rule as
# MidSurfNet, and the groups come from Algorithm 1, as for every learned row.

# %%
from midsurf_lib.baselines.learned import XGBoostBaseline, XGBoostConfig
from midsurf_lib.teaching.lessons import scorer_records

pairs = {s: [(it.features, it.relations) for it in its] for s, its in items.items()}
xgb = XGBoostBaseline(XGBoostConfig(n_estimators=XGB_ROUNDS)).fit(pairs["train"], pairs["val"])
xgb_recs = scorer_records(items["test"], xgb.score, xgb.theta)
print(f"XGBoost: {XGB_ROUNDS} rounds on {len(pairs['train'])} training parts, theta {xgb.theta:.3f} from validation")

# %%
from IPython.display import Markdown

from midsurf_lib.experiments import COMPLETION_COLS, PAIR_COLS
from midsurf_lib.metrics import markdown_table

live_rows = [summary_row(f"MidSurfer-style, live on {len(rule_recs)} sample test parts", rule_recs),
             summary_row(f"XGBoost ({XGB_ROUNDS} rounds), live on {len(xgb_recs)} sample test parts", xgb_recs)]
Markdown(markdown_table(live_rows, PAIR_COLS + COMPLETION_COLS))

# %% [markdown]
# ## 2 · How the stored tables were made
# `midsurf experiments run --suite paper --stages rules,learned` does exactly what
# section 1 did, for every method, on the test split of the generated benchmark (236
# parts of `data/generated/midsurf_synth`): stage `rules/<pipeline>` calls
# `rule_records` with each pipeline's config; stages `xgboost`, `mlp` and `uvnet` fit
# their baseline on the training split, choose theta on validation and score the test
# parts. Each stage saves its records in `runs/experiments/<stage>/records.json` (a
# rerun loads them instead of recomputing), and `write_tables` turns the records of every
# stage on record into `figures/tables/table2_rule_based.md` and
# `table3_learned_baselines.md` (with CSV twins), with a caption naming the commands,
# epochs, data and wall time. `make figures` redraws them from the records alone. The
# caption of each stored table, then the table:

# %%
from midsurf_lib.teaching.lessons import read_table

stored = {k: read_table(STORED / f"{k}.md") for k in ("table2_rule_based", "table3_learned_baselines")}
for name, text in stored.items():
    print(f"{name}: " + (text.split("\n")[0] if text else "not generated in this checkout (run the command above)"))

# %% [markdown]
# ### Table 2: rule-based pipelines (stored)
# Pair metrics are measured before composition; the completion columns use each
# pipeline's own groups. The MidSurfer- and Woo-style pipelines assume one wall
# thickness, so the variable and multi-wall columns are where they fall short.

# %%
Markdown(stored["table2_rule_based"] or "*(not generated in this checkout)*")

# %% [markdown]
# ### Table 3: learned baselines (stored)
# All replace only the scorer; groups always come from Algorithm 1. Compare the XGBoost
# row with the live one above: same code, 236 parts instead of three, 300 rounds.

# %%
Markdown(stored["table3_learned_baselines"] or "*(not generated in this checkout)*")

# %% [markdown]
# ## 3 · One part, many rule-based groupings
# A greedy merge takes pairs one at a time and stops a face from joining a second group,
# so the result depends on the order of the pairs and on the thresholds. Run the
# classical pipeline on one test part over seven orders and a small threshold grid and
# count the distinct groupings it returns.

# %%
from midsurf_lib.baselines.rules import ClassicalConfig, grouping_outcomes, run, threshold_grid

part = max(items["test"], key=lambda it: it.features.n_faces)
part_model = dataset.sample(part.name).load_model()
outcomes = grouping_outcomes(part_model, part.features, threshold_grid=threshold_grid(t_wall=(1.5, 2.5, 4.0), tau_o=(0.3, 0.6)))
classical = run(part_model, part.features, ClassicalConfig())
print(f"{part.name} ({part.kind}): {len(outcomes)} distinct groupings over {sum(o.count for o in outcomes)} runs")
for o in outcomes[:5]:
    print(f"  {o.count:3d} runs -> {len(o.groups)} groups{' (failed)' if o.failed else ''}")

# %%
from IPython.display import Image

from midsurf_lib.compose import Composition, compose
from midsurf_lib.viz.figures import figure_png, grouping_panel
from midsurf_lib.viz.legend import with_colour_key
from midsurf_lib.viz.scene import render_image

views = {"reference (Algorithm 1 on the labels)": render_image(part_model, compose(part.relations), window_size=(320, 240))}
views.update({f"rule result {k + 1} ({o.count} runs)": render_image(part_model, Composition(o.groups, ()), window_size=(320, 240))
              for k, o in enumerate(outcomes[:3])})
Image(figure_png(with_colour_key(grouping_panel(views, ncols=4, title=f"{part.name}: rule-based groupings"))))

# %% [markdown]
# ## Results

# %%
assert len(rule_recs) == len(xgb_recs) == len(items["test"]) > 0
assert all(0.0 <= r[k] <= 1.0 for r in live_rows for k in ("precision", "recall", "f1"))
assert sum(r.prf.tp for r in rule_recs) <= sum(r.n_gt for r in rule_recs) and 0.0 <= xgb.theta <= 1.0
assert all(t is None or "| method |" in t for t in stored.values())
assert len(outcomes) >= 1 and sum(o.count for o in outcomes) >= 7 and classical.composition() is not None
print("all results present")

# %% [markdown]
# ## What to try next
# * Compute the other rule rows live: `ClassicalConfig()` and `WooConfig()` from
#   `midsurf_lib.baselines.rules` in place of `MidSurferConfig()`.
# * Raise `XGB_ROUNDS`: does the live row move towards the stored one? (Three test parts
#   cannot tell.)
# * Widen the threshold grid of section 3 (`threshold_grid(t_wall=..., tau_o=..., ...)`)
#   on a multi-wall part: how many groupings does one part admit?
# * Run `midsurf experiments run --suite paper --stages rules,learned` on the generated
#   benchmark (`midsurf data generate` first) to rebuild the stored tables.
# * Notebook 07 does the same for the ablations of the scorer (Table 4).
