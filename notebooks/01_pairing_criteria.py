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
# # 01 · Pairing criteria, and where fixed thresholds fail
#
# **What you will learn.** Classical face pairing (Sec. 3.2 of the paper) accepts a pair
# of faces when three measurements pass thresholds:
#
# * **distance** `d_ij`: the two faces are at most one wall thickness apart;
# * **normal** `n_ij`: their outward normals point in opposite directions (cosine near -1);
# * **overlap** `o_ij`: a large part of each face projects onto the other along its normal
#   (directional, so both `min(o_ij, o_ji)` and `max(o_ij, o_ji)` are kept).
#
# The kit computes all three for *every* pair (`compute_features(model).criteria`,
# columns `CRIT_DIST` = `d/L`, `CRIT_NORMAL`, `CRIT_OVERLAP_MIN`, `CRIT_OVERLAP_MAX`).
# You will see where labelled support relations sit among all pairs, move the three
# thresholds yourself, and find that a part with several wall thicknesses has no
# setting that keeps every relation and nothing else: the motivation for a learned scorer
# that uses the criteria as evidence rather than tests.

# %% tags=["parameters"]
# needs: midsurf_lib.features.compute_features
from midsurf_lib.features import FeatureConfig
from midsurf_lib.viz import configure_backend, fast_mode

FAST = fast_mode()
BACKEND = configure_backend()
FEATURES = FeatureConfig(rays_per_face=128 if FAST else 512)
MAX_FACES = 70 if FAST else None       # real parts larger than this are skipped
N_REAL = 1 if FAST else 6              # how many real parts to look at
D_MAX, N_MAX, O_MIN = 3.0, -0.9, 0.5   # starting thresholds: mm, normal cosine, min overlap

# %% [markdown]
# ## 1 · The criteria of a labelled part

# %%
import numpy as np

from midsurf_lib.features import CRIT_DIST, CRIT_NORMAL, CRIT_OVERLAP_MIN, compute_features, pair_index
from midsurf_lib.teaching.examples import load_example
from midsurf_lib.viz.state import relations_matrix

example = load_example(max_faces=MAX_FACES)
features = compute_features(example.model, FEATURES)
pairs = pair_index(example.model.n_faces)
positive = relations_matrix(example.relations, example.model.n_faces)[pairs[:, 0], pairs[:, 1]] > 0
distance_mm = features.criteria[:, CRIT_DIST] * features.diag
print(f"{example.name} ({example.kind}): {len(pairs)} pairs, {positive.sum()} support relations")

# %% [markdown]
# The labelled relations, with their three measurements. Walls of one thickness give one
# distance; a multi-wall part gives several.

# %%
for (i, j), d, n, o in list(zip(pairs[positive], distance_mm[positive], features.criteria[positive, CRIT_NORMAL],
                                features.criteria[positive, CRIT_OVERLAP_MIN]))[:12]:
    print(f"  ({i:3d}, {j:3d})  d = {d:6.3f} mm   n = {n:+.3f}   min overlap = {o:.2f}")

# %%
from IPython.display import Image

from midsurf_lib.viz.figures import criteria_scatter, figure_png

Image(figure_png(criteria_scatter(distance_mm, features.criteria[:, CRIT_NORMAL], positive, xlabel="distance [mm]",
                                  x_threshold=D_MAX, y_threshold=N_MAX, title=example.name)))

# %% [markdown]
# ## 2 · Real parts
# Unlabelled real parts from `../shared/realdata` (skipped when the folder is absent):
# no precision or recall, but the rule's accepted pairs show how the same thresholds
# behave on geometry nobody here designed.

# %%
from midsurf_lib.brep import load_step
from midsurf_lib.teaching.examples import real_parts

real_files = real_parts(max_faces=MAX_FACES)[:N_REAL]
real = {f.stem: compute_features(load_step(f), FEATURES) for f in real_files}
print(f"{len(real)} real part(s):", ", ".join(f"{k} ({v.n_faces} faces)" for k, v in real.items()) or "none found")

# %% [markdown]
# ## 3 · Move the thresholds
# The table gives, per part, the pairs the fixed-threshold rule accepts and, for the
# labelled part, its precision, recall and F1. The scatter shows the accept box.

# %%
from midsurf_lib.viz.widgets import rule_report, threshold_explorer

parts = {example.name: {"criteria": features.criteria, "diag": features.diag, "positive": positive}}
parts.update({name: {"criteria": f.criteria, "diag": f.diag, "positive": None} for name, f in real.items()})
threshold_explorer(parts, d_max=D_MAX, n_max=N_MAX, o_min=O_MIN)

# %% [markdown]
# ## 4 · One distance threshold for all walls
# Sweep the distance threshold with the normal and overlap thresholds fixed. Recall
# reaches 1 only once `d_max` passes the *thickest* wall. From there on, every pair of
# opposed, overlapping faces closer than `d_max` is accepted too: on a part whose
# thin walls run close to other faces (ribs beside a wall, a boss over a floor) that
# costs precision, and the best `d_max` differs from part to part. Compare the curve
# with the real part's accepted-pair count in the table above.

# %%
from midsurf_lib.viz.figures import threshold_sweep

d_grid = np.linspace(0.0, 3.0 * max(example.thicknesses or (distance_mm[positive].max(),)), 61)
sweep = [rule_report({example.name: parts[example.name]}, d, N_MAX, O_MIN)[0] for d in d_grid]
best_d = float(d_grid[int(np.argmax([r["f1"] for r in sweep]))])
print(f"best fixed d_max on {example.name}: {best_d:.2f} mm (F1 {max(r['f1'] for r in sweep):.3f}); "
      f"designed thicknesses {example.thicknesses}")
Image(figure_png(threshold_sweep(d_grid, [r["precision"] for r in sweep], [r["recall"] for r in sweep],
                                 selected=best_d, xlabel="distance threshold d_max [mm]", title=example.name)))

# %% [markdown]
# ## 5 · Thickness histograms
# Left: distances of the labelled pairs, one peak per designed wall thickness (red lines
# from the metadata). Right: for the real parts, every pair that looks like the two skins
# of a wall (normals opposed, overlapping): several peaks mean several wall thicknesses,
# and a single `d_max` has to sit above the largest of them.

# %%
from midsurf_lib.viz.figures import thickness_histogram

labelled_distances = distance_mm[positive]
Image(figure_png(thickness_histogram(labelled_distances, nominal=example.thicknesses, bins=30,
                                     title=f"{example.name}: labelled pairs")))

# %%
skins = {name: f.criteria[(f.criteria[:, CRIT_NORMAL] <= -0.95) & (f.criteria[:, CRIT_OVERLAP_MIN] >= 0.3)]
         for name, f in real.items()}
real_distances = np.concatenate([c[:, CRIT_DIST] * real[n].diag for n, c in skins.items()] or [np.zeros(0)])
print(f"{len(real_distances)} skin-like pairs on {len(real)} real part(s)")
Image(figure_png(thickness_histogram(real_distances, bins=40, title="real parts: skin-like pairs"))) if len(real_distances) else None

# %% [markdown]
# ## Results

# %%
assert features.criteria.shape == (len(pairs), 4) and positive.sum() == len(example.relations)
assert np.all(labelled_distances >= 0) and np.all(features.criteria[positive, CRIT_NORMAL] < 0)
assert len(sweep) == len(d_grid) and 0.0 <= best_d <= d_grid[-1]
assert set(rule_report(parts, D_MAX, N_MAX, O_MIN)[0]) >= {"part", "accepted", "precision", "recall", "f1"}
print("all results present")

# %% [markdown]
# ## What to try next
# * Pick a multi-wall sample (`load_example("NAME")`) and look for a `d_max` with F1 = 1.
# * Tighten `N_MAX` to -0.99: which labelled relations are lost (curved or tapered walls)?
# * Raise `O_MIN`: m-to-n groups, where a face overlaps only part of each partner, fail first.
# * Notebook 04 trains MidSurfNet on the same criteria, used as evidence
#   instead of tests.
