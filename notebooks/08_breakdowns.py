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
# # 08 · Quantitative breakdowns: where does pairing fail?
#
# **What you will learn.**
#
# * the **completion rate** per model type (constant, variable, multi-wall, all): a part
#   counts as completed only when its composed groups equal the reference groups exactly
#   and no non-bipartite component appears;
# * pair F1 and the false-positive / ground-truth ratio per **face-count bin**
#   ([3,21) [21,50) [50,100) ... [200,250]);
# * precision, recall and F1 per **pair-density bin**, density `100 |E*| / C(N, 2)`: the
#   share of all face pairs that are support relations (large parts are sparse);
# * how `midsurf_lib.metrics.breakdown` pools the per-model records and
#   `midsurf_lib.viz.figures` draws them.
#
# The scorer is the shipped MidSurfNet checkpoint when the installation has one, else a
# tiny model trained here for a few epochs. With the 12 samples most bins are empty; the
# same cells on the generated benchmark give the paper's panels.

# %% tags=["parameters"]
# needs: samples, midsurf_lib.metrics.breakdown
from midsurf_lib.viz import configure_backend, fast_mode
from midsurf_lib.teaching.examples import samples_dir
from midsurf_lib.teaching.lessons import scratch_dir

FAST = fast_mode()
BACKEND = configure_backend()
ROOT = samples_dir()
CACHE = ROOT.parent / "cache" / "features"
WORK = scratch_dir("midsurf_08_")
FALLBACK_EPOCHS = 1 if FAST else 30  # only used when no checkpoint is shipped

# %% [markdown]
# ## 1 · A scorer and its per-model records
# `ModelRecord` keeps, per part, the pair counts at the operating threshold, the
# average precision, and the group-level outcome. A trained-here scorer has seen the
# training split, so it is evaluated on validation and test only.

# %%
from midsurf_lib.evaluation import load_items
from midsurf_lib.teaching.lessons import sample_scorer, scorer_records

items = {s: load_items(ROOT, s, CACHE) for s in ("train", "val", "test")}
pairs = {s: [(it.features, it.relations) for it in its] for s, its in items.items()}
scorer = sample_scorer(pairs["train"], pairs["val"], epochs=FALLBACK_EPOCHS, out_dir=WORK / "run")
evaluated = [it for s in (("train", "val", "test") if scorer.info["source"] == "checkpoint" else ("val", "test")) for it in items[s]]
records = scorer_records(evaluated, scorer, scorer.theta)
print(f"MidSurfNet ({scorer.info['source']}, theta {scorer.theta:.3f}) on {len(records)} models")
for r in records:
    print(f"  {r.name} {r.kind:10s} {r.n_faces:3d} faces  density {r.density:5.2f}%  F1 {r.prf.f1:.3f}  completed {r.completed}")

# %% [markdown]
# For comparison, one classical criterion used as a score: `min(o_ij, o_ji)`, with its
# threshold chosen on the validation pairs by the same F1 rule. (A scorer trained for one
# epoch has learned little beyond this criterion yet, and its decisions may coincide
# with it pair for pair; a fully trained checkpoint should differ.)

# %%
import numpy as np

from midsurf_lib.features import CRIT_OVERLAP_MIN
from midsurf_lib.metrics import best_threshold, pair_labels
from midsurf_lib.viz.state import scores_from_pairs

overlap_score = lambda f: scores_from_pairs(f.criteria[:, CRIT_OVERLAP_MIN], f.n_faces)
overlap_theta = best_threshold(np.concatenate([f.criteria[:, CRIT_OVERLAP_MIN] for f, _ in pairs["val"]]),
                               np.concatenate([pair_labels(r, f.n_faces) for f, r in pairs["val"]])).theta
overlap_records = scorer_records(evaluated, overlap_score, overlap_theta)

# %% [markdown]
# ## 2 · Completion per model type
# Multi-wall parts are a subset of the variable ones. A single wrong pair can break a
# group, so completion is much stricter than pair F1.

# %%
from IPython.display import Image

from midsurf_lib.metrics import completion_rates
from midsurf_lib.viz.figures import completion_by_kind, figure_png

rates = {name: {k: v[2] for k, v in completion_rates(recs).items()}
         for name, recs in (("MidSurfNet", records), ("overlap criterion", overlap_records))}
print({name: {k: round(v, 2) for k, v in r.items()} for name, r in rates.items()})
Image(figure_png(completion_by_kind(rates, title="completion rate per model type")))

# %% [markdown]
# ## 3 · By face count
# Bars: pooled pair F1 per face-count bin; line: false positives per ground-truth
# relation (how much noise the composition has to survive). Empty bins are blank.

# %%
from midsurf_lib.metrics import breakdown
from midsurf_lib.viz.figures import metrics_by_face_bins

by_faces = breakdown(records, "faces")
by_faces_overlap = breakdown(overlap_records, "faces")
Image(figure_png(metrics_by_face_bins([r["bin"] for r in by_faces],
                                      {"MidSurfNet": [r["f1"] for r in by_faces], "overlap": [r["f1"] for r in by_faces_overlap]},
                                      {"MidSurfNet": [r["fp_gt"] for r in by_faces], "overlap": [r["fp_gt"] for r in by_faces_overlap]},
                                      counts=[r["models"] for r in by_faces], title="F1 and FP/GT by face count")))

# %% [markdown]
# ## 4 · By pair density
# Dense parts (few faces, many relations) are easy; sparse parts hide a few relations
# among many candidate pairs, where precision suffers first.

# %%
from midsurf_lib.metrics import markdown_table
from midsurf_lib.viz.figures import metrics_by_density_bins

by_density = breakdown(records, "density")
Image(figure_png(metrics_by_density_bins([r["bin"] for r in by_density],
                                         {k: [r[k] for r in by_density] for k in ("precision", "recall", "f1")},
                                         counts=[r["models"] for r in by_density], title="MidSurfNet by pair density")))

# %% [markdown]
# The same numbers as a table (non-empty bins only).

# %%
from IPython.display import Markdown

table_rows = [{"by": by, **r} for by, rows in (("faces", by_faces), ("density %", by_density)) for r in rows if r["models"]]
Markdown(markdown_table(table_rows, ["by", "bin", "models", "precision", "recall", "f1", "fp_gt", "completion"]))

# %% [markdown]
# ## Results

# %%
assert len(records) == len(evaluated) == len(overlap_records) and scorer.info["source"] in ("checkpoint", "trained here")
assert sum(r["models"] for r in by_faces) == len(records) and sum(r["models"] for r in by_density) == len(records)
assert set(rates["MidSurfNet"]) == {"constant", "variable", "multi-wall", "all"}
assert all(0.0 <= v <= 1.0 for v in rates["MidSurfNet"].values() if not np.isnan(v))
assert all(rec.density > 0 for rec in records) and 0.0 <= overlap_theta <= 1.0
print("all results present")

# %% [markdown]
# ## What to try next
# * Generate a larger benchmark (`midsurf data generate`) and point `ROOT` at it: the
#   face-count bins fill up.
# * Lower the operating threshold by 0.1 (`scorer_records(evaluated, scorer.score, t)`):
#   does completion rise or fall? Why can both happen?
# * Break the records down by generator (`Dataset(ROOT).meta(name).generator`).
# * Notebook 10 opens the worst of these parts one by one.
