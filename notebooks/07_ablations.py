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
# # 07 · Ablations of the scorer (Table 4)
#
# **What you will learn.**
#
# * which switches of `ScorerConfig` each row of the paper's ablation table turns off:
#   the criterion or shape heads, either stream, the GNN, each term of the topo-pair
#   feature (endpoints, shortest-route pooling, structural statistics), the gate's
#   `rho_ij` input, and pair-conditioned versus global fusion;
# * the protocol that makes the rows comparable: same data, pair domain, budget and
#   checkpoint rule, each variant choosing its own validation threshold
#   (`midsurf_lib.train.run_ablations`);
# * how a row of Table 4 is made, by training a few rows live for a tiny budget, and how
#   the stored `figures/tables/table4_ablations.md` was made from the same functions on
#   the full synthetic benchmark.
#
# The live rows train for one epoch (fast mode) or three on the twelve parts of
# `data/samples`: they show the machinery, not the paper's conclusions. The stored table
# is the measurement.

# %% tags=["parameters"]
# needs: samples, midsurf_lib.train.run_ablations
from midsurf_lib.train import TrainConfig
from midsurf_lib.viz import configure_backend, fast_mode
from midsurf_lib.teaching.examples import samples_dir
from midsurf_lib.teaching.lessons import figures_dir, scratch_dir

FAST = fast_mode()
BACKEND = configure_backend()
ROOT = samples_dir()
CACHE = ROOT.parent / "cache" / "features"   # the feature cache shared with `midsurf` commands
STORED = figures_dir() / "tables" / "table4_ablations.md"
WORK = scratch_dir("midsurf_07_")
ROWS = ("Full Model", "Geometry Stream Only", "W/O Shortest-Route")  # the rows trained live (keys of ABLATIONS)
TRAIN = TrainConfig(epochs=1 if FAST else 3, progress=False)             # the suite's stored rows: 3 epochs each

# %% [markdown]
# ## 1 · What each row switches off
# Every row is a `ScorerConfig`; the differences from the full model are the ablation.

# %%
from midsurf_lib.scorer import ABLATIONS

full = ABLATIONS["Full Model"].to_dict()
switches = {row: {k: v for k, v in cfg.to_dict().items() if v != full[k]} for row, cfg in ABLATIONS.items()}
for row, diff in switches.items():
    print(f"  {row:28s} {diff or '(reference)'}")

# %% [markdown]
# ## 2 · Train a few rows, here
# `run_ablations` trains each requested row in its own folder under `out_root` (each
# resumable there) with the same `TrainConfig`: same data, pair domain, budget,
# balanced loss and checkpoint rule (validation macro AP, then F1, then precision). Each
# variant then picks its own threshold on validation by the same F1 rule, and scores the
# test parts at it; `summary_row` pools the test parts' records into one table row.

# %%
from IPython.display import Markdown

from midsurf_lib.evaluation import load_items, summary_row
from midsurf_lib.experiments import PAIR_COLS
from midsurf_lib.metrics import markdown_table
from midsurf_lib.train import run_ablations
from midsurf_lib.teaching.lessons import read_table, scorer_records

items = {s: load_items(ROOT, s, CACHE) for s in ("train", "val", "test")}
pairs = {s: [(it.features, it.relations) for it in its] for s, its in items.items()}
trained = run_ablations(pairs["train"], pairs["val"], WORK / "ablations", names=ROWS, config=TRAIN)
rows = [summary_row(name, scorer_records(items["test"], res, res.theta)) for name, res in trained.items()]
live_table = markdown_table(rows, PAIR_COLS)
print(f"{len(rows)} rows trained for {TRAIN.epochs} epoch(s) on {len(pairs['train'])} parts, "
      f"tested on {len(items['test'])}; each row's validation threshold:")
thresholds = {name: round(float(res.theta), 3) for name, res in trained.items()}
print(thresholds)

# %%
Markdown(live_table)

# %% [markdown]
# ## 3 · How the stored Table 4 was made
# `midsurf experiments run --suite paper --stages ablations` calls the same
# `run_ablations` on the generated benchmark (1,102 training and 236 test parts of
# `data/generated/midsurf_synth`), one stage `ablation/<row>` per row with its trained
# model, its threshold and its test records in `runs/experiments/ablation/<row>/`. Each
# row was trained for 3 epochs (`--ablation-epochs 3`, to fit a 2-core CPU; the paper
# trains 100), in two calls that shared the rows between the two cores; `write_tables`
# then wrote `figures/tables/table4_ablations.md` with a caption naming the commands and
# the budget. The stored caption and table:

# %%
stored = read_table(STORED)
print(stored.split("\n")[0] if stored else "not generated in this checkout: run the command above")

# %%
Markdown(stored or "*(not generated in this checkout)*")

# %% [markdown]
# ## 4 · Reading the table
# Each row has its own threshold, picked on validation by the same F1 rule, so the
# pair F1 compares operating points fairly; macro AP is threshold-free. Compare a row with
# the Full Model row of the same budget, never with a model trained longer. For
# orientation, the paper's Table 4 (full benchmark, 100 epochs): the full model reaches
# F1 0.873; without the criterion features it falls furthest of the single-mechanism rows
# (0.819); either stream alone is clearly weaker (geometry only 0.813, with high
# precision; topology only 0.794, with high recall); a single global gate weight comes
# close (0.862). The live rows above, after one or three epochs on six training parts,
# cannot show any of this: they show how a row is computed.

# %% [markdown]
# ## Results

# %%
assert "Full Model" in ABLATIONS and switches["Full Model"] == {}
assert switches["Geometry Stream Only"] == {"topology_stream": False}
assert "| method |" in live_table and (stored is None or "| method |" in stored)
assert len(rows) == len(ROWS) and all(0.0 <= r[k] <= 1.0 for r in rows for k in ("precision", "recall", "f1"))
assert set(thresholds) == set(ROWS) and all(0.0 <= t <= 1.0 for t in thresholds.values())
print("all results present")

# %% [markdown]
# ## What to try next
# * Add `"W/O R_topo"` and `"Global Fusion"` to `ROWS`: both change only the gate.
# * Train with `TrainConfig(epochs=10)`: do the rows change order?
# * Build your own variant, e.g. `dataclasses.replace(ABLATIONS["Full Model"], gnn_layers=1)`,
#   and train it with `midsurf_lib.train.fit`.
# * The full table comes from `midsurf experiments run --suite paper --stages ablations`.
