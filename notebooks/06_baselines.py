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
# * how `midsurf_lib.experiments.run_suite` produces both tables.
#
# In fast mode the suite runs on the 3 test parts of `data/samples` with tiny training
# budgets, so the numbers say nothing about the methods; in full mode the notebook shows
# the tables that `midsurf experiments run --suite paper` wrote to `figures/tables`.

# %% tags=["parameters"]
# needs: samples, midsurf_lib.experiments.run_suite
from midsurf_lib.experiments import SuiteConfig
from midsurf_lib.viz import configure_backend, fast_mode
from midsurf_lib.viz.examples import samples_dir
from midsurf_lib.viz.lessons import figures_dir, scratch_dir

FAST = fast_mode()
BACKEND = configure_backend()
ROOT = samples_dir()
STORED = figures_dir() / "tables"        # the tables of a full suite run (full mode reads them)
WORK = scratch_dir("midsurf_06_")        # where the small suite writes (never the repository)
SUITE = SuiteConfig(
    data=str(ROOT), cache=str(ROOT.parent / "cache" / "features"), out=str(WORK / "runs"),
    figures=str(WORK / "figures"), epochs=2, baseline_epochs=2 if FAST else 20, xgb_rounds=20 if FAST else 300,
    realdata=None, stages=("rules", "learned"),
)

# %% [markdown]
# ## 1 · Run (or read) the comparison
# `run_suite` runs each stage once and stores its per-model records in `out/<stage>`, so
# a second call only rewrites the tables. With the stages `rules` and `learned` it writes
# `tables/table2_rule_based.md` and `tables/table3_learned_baselines.md` (MidSurfNet's
# row joins them when its stage is run too, as in the full suite).

# %%
from IPython.display import Markdown

from midsurf_lib.experiments import run_suite
from midsurf_lib.viz.lessons import read_table

stored = {k: read_table(STORED / f"{k}.md") for k in ("table2_rule_based", "table3_learned_baselines")}
use_stored = not FAST and all(stored.values())
rows = {} if use_stored else run_suite(SUITE, command="notebooks/06_baselines.py (fast mode)" if FAST else "notebooks/06_baselines.py")
tables = stored if use_stored else {k: read_table(WORK / "figures" / "tables" / f"{k}.md") for k in stored}
print("showing", "the stored full-suite tables" if use_stored else f"a small suite run in {WORK}")
print({stage: round(r["f1"], 3) for stage, r in rows.items()})

# %% [markdown]
# ### Table 2: rule-based pipelines
# Pair metrics are measured before composition; the completion columns use each
# pipeline's own groups. The MidSurfer- and Woo-style pipelines assume one wall
# thickness, so the variable and multi-wall columns are where they fall short.

# %%
Markdown(tables["table2_rule_based"])

# %% [markdown]
# ### Table 3: learned baselines
# All replace only the scorer; groups always come from Algorithm 1.

# %%
Markdown(tables["table3_learned_baselines"])

# %% [markdown]
# ## 2 · One part, many rule-based groupings
# A greedy merge takes pairs one at a time and stops a face from joining a second group,
# so the result depends on the order of the pairs and on the thresholds. Run the
# classical pipeline on one test part over seven orders and a small threshold grid and
# count the distinct groupings it returns.

# %%
from midsurf_lib.baselines.rules import (
    ClassicalConfig,
    grouping_outcomes,
    run,
    threshold_grid,
)
from midsurf_lib.dataset import Dataset
from midsurf_lib.evaluation import load_items

test_items = load_items(ROOT, "test", SUITE.cache)
part = max(test_items, key=lambda it: it.features.n_faces)
part_model = Dataset(ROOT).sample(part.name).load_model()
outcomes = grouping_outcomes(part_model, part.features, threshold_grid=threshold_grid(t_wall=(1.5, 2.5, 4.0), tau_o=(0.3, 0.6)))
classical = run(part_model, part.features, ClassicalConfig())
print(f"{part.name} ({part.kind}): {len(outcomes)} distinct groupings over {sum(o.count for o in outcomes)} runs")
for o in outcomes[:5]:
    print(f"  {o.count:3d} runs -> {len(o.groups)} groups{' (failed)' if o.failed else ''}")

# %%
from IPython.display import Image

from midsurf_lib.compose import Composition, compose
from midsurf_lib.viz.figures import figure_png, grouping_panel
from midsurf_lib.viz.scene import render_image

views = {"reference (Algorithm 1 on the labels)": render_image(part_model, compose(part.relations), window_size=(320, 240))}
views.update({f"rule result {k + 1} ({o.count} runs)": render_image(part_model, Composition(o.groups, ()), window_size=(320, 240))
              for k, o in enumerate(outcomes[:3])})
Image(figure_png(grouping_panel(views, ncols=4, title=f"{part.name}: rule-based groupings")))

# %% [markdown]
# ## Results

# %%
assert tables["table2_rule_based"] and "| method |" in tables["table2_rule_based"]
assert tables["table3_learned_baselines"] and "XGBoost" in tables["table3_learned_baselines"]
assert use_stored or {"rules/classical", "rules/midsurfer", "rules/woo", "xgboost", "mlp", "uvnet"} <= set(rows)
assert all(0.0 <= r["f1"] <= 1.0 for r in rows.values())
assert len(outcomes) >= 1 and sum(o.count for o in outcomes) >= 7 and classical.composition() is not None
print("all results present")

# %% [markdown]
# ## What to try next
# * Add `"midsurfnet"` to `stages` (and raise `epochs`) to get MidSurfNet's row in both
#   tables.
# * Widen the threshold grid of section 2 (`threshold_grid(t_wall=..., tau_o=..., ...)`)
#   on a multi-wall part: how many groupings does one part admit?
# * Run `midsurf experiments run --suite paper --stages rules,learned` on the generated
#   benchmark, then rerun this notebook without `MIDSURF_FAST`.
# * Notebook 07 does the same for the ablations of the scorer (Table 4).
