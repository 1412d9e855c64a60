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
# * how to read the resulting table.
#
# Fast mode trains only a few rows for one epoch on `data/samples`: the table shows the
# machinery, not the paper's conclusions. Full mode shows the stored
# `figures/tables/table4_ablations.md` of a suite run when it exists.

# %% tags=["parameters"]
# needs: samples, midsurf_lib.train.run_ablations
from midsurf_lib.train import TrainConfig
from midsurf_lib.viz import configure_backend, fast_mode
from midsurf_lib.viz.examples import samples_dir
from midsurf_lib.viz.lessons import figures_dir, scratch_dir

FAST = fast_mode()
BACKEND = configure_backend()
ROOT = samples_dir()
CACHE = ROOT.parent / "cache" / "features"   # the feature cache shared with `midsurf` commands
STORED = figures_dir() / "tables" / "table4_ablations.md"
WORK = scratch_dir("midsurf_07_")
ROWS = ("Full Model", "Geometry Stream Only", "W/O Shortest-Route") if FAST else None  # None: every row
TRAIN = TrainConfig(epochs=1 if FAST else 20, progress=not FAST)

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
# ## 2 · Train the rows
# `run_ablations` trains each requested row in its own folder under `out_root` (each
# resumable), with the same `TrainConfig`. Then every trained variant scores the test
# parts at its own validation threshold.

# %%
from IPython.display import Markdown

from midsurf_lib.evaluation import load_items, summary_row
from midsurf_lib.experiments import PAIR_COLS
from midsurf_lib.metrics import markdown_table
from midsurf_lib.train import run_ablations
from midsurf_lib.viz.lessons import read_table, scorer_records

stored = read_table(STORED)
use_stored = not FAST and stored is not None
items = {} if use_stored else {s: load_items(ROOT, s, CACHE) for s in ("train", "val", "test")}
pairs = {s: [(it.features, it.relations) for it in its] for s, its in items.items()}
trained = {} if use_stored else run_ablations(pairs["train"], pairs["val"], WORK / "ablations", names=ROWS, config=TRAIN)
rows = [summary_row(name, scorer_records(items["test"], res, res.theta)) for name, res in trained.items()]
table = stored if use_stored else markdown_table(rows, PAIR_COLS)
print("showing", "the stored Table 4" if use_stored else f"{len(rows)} rows trained for {TRAIN.epochs} epoch(s) here")

# %%
Markdown(table)

# %% [markdown]
# ## 3 · Reading the table
# Each row has its own threshold, picked on validation by the same F1 rule, so the
# pair F1 compares operating points fairly; macro AP is threshold-free. For orientation,
# the paper's Table 4 (full benchmark, 100 epochs): the full model reaches F1 0.873;
# without the criterion features it falls furthest of the single-mechanism rows (0.819);
# either stream alone is clearly weaker (geometry only 0.813, with high precision;
# topology only 0.794, with high recall); a single global gate weight comes close (0.862).
# Here, each variant's selected threshold:

# %%
thresholds = {name: round(float(res.theta), 3) for name, res in trained.items()}
print(thresholds or "stored table: each row's theta is in runs/experiments/ablation/<row>/records.json of the suite run")

# %% [markdown]
# ## Results

# %%
assert "Full Model" in ABLATIONS and switches["Full Model"] == {}
assert switches["Geometry Stream Only"] == {"topology_stream": False}
assert "| method |" in table
assert use_stored or (len(rows) == len(ROWS or ABLATIONS) and all(0.0 <= r["f1"] <= 1.0 for r in rows))
assert all(0.0 <= t <= 1.0 for t in thresholds.values())
print("all results present")

# %% [markdown]
# ## What to try next
# * Add `"W/O R_topo"` and `"Global Fusion"` to `ROWS`: both change only the gate.
# * Train with `TrainConfig(epochs=10)`: do the rows change order?
# * Build your own variant, e.g. `dataclasses.replace(ABLATIONS["Full Model"], gnn_layers=1)`,
#   and train it with `midsurf_lib.train.fit`.
# * The full table comes from `midsurf experiments run --suite paper --stages ablations`.
