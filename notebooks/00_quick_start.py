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
# # 00 · Quick start: a thin-walled part, its face pairs and its face groups
#
# **What you will learn.**
#
# * how the kit reads a thin-walled part: faces with canonical ids, a tessellation and a
#   face-adjacency graph (`midsurf_lib.brep.Model`);
# * what a label is: a *support relation*, two faces whose regions directly oppose
#   across one wall, and how the labels compose into reference face groups;
# * how to inspect a part in the **face-pair viewer**: faces coloured by group (the two
#   sides of a wall in a light and a dark shade of one colour, lateral faces grey,
#   non-bipartite components red), a face's partners and their scores, and a threshold
#   slider that re-decides every pair and recomposes the groups live.

# %% tags=["parameters"]
from midsurf_lib.viz import configure_backend, fast_mode

FAST = fast_mode()             # MIDSURF_FAST=1: small part, static 3D view (the tests)
SAMPLE = None                  # a name from data/samples; None picks a small one
BACKEND = configure_backend()  # "trame" (interactive) in JupyterLab, "static" otherwise
print(f"3D backend: {BACKEND}")

# %% [markdown]
# ## 1 · Load a sample part
# `load_example` takes a labelled part from `data/samples` (a shelled box built with
# cadquery when the folder is absent). Face ids are the order in which Open CASCADE
# explores the solid's faces; every array of the model is indexed by them.

# %%
from midsurf_lib.viz.examples import load_example

example = load_example(SAMPLE, max_faces=60 if FAST else None)
model = example.model
print(model.describe())
print(f"kind: {example.kind}; labels from {example.source}; designed thickness {example.thicknesses}")

# %% [markdown]
# ## 2 · Labels and reference groups
# The labels are support relations `(i, j)`. Composing them (Algorithm 1, notebook 05)
# gives the reference groups `(A_k, B_k)`: the two sides of each wall region. Faces in
# no relation are *lateral* (rims, end caps, hole walls).

# %%
relations = example.relations
reference = example.reference
lateral = reference.lateral_faces(model.n_faces)
print(f"{len(relations)} support relations -> {len(reference.groups)} reference groups, {len(lateral)} lateral faces")
for k, (a, b) in enumerate(reference.groups[:6]):
    print(f"  group {k}: {a} <-> {b}")

# %% [markdown]
# The viewer in *annotate* mode composes the labels. Turn the part, type a face id
# to see its partners, or add and remove relations and save them as a new label file.
# Tick *mid-surface* to see the shell that `midsurf_lib.midsurface` builds from the
# reference groups (coloured by local thickness; the solid turns translucent).

# %%
from midsurf_lib.midsurface import build_midsurface
from midsurf_lib.viz.widgets import PairViewer

shell = build_midsurface(model, reference)
reference_viewer = PairViewer(model, annotations=relations, midsurface=shell, backend=BACKEND)
reference_viewer

# %% [markdown]
# ## 3 · Score every pair
# **Uses `midsurf_lib.pipeline` with the shipped MidSurfNet checkpoint**
# (`midsurf_lib/weights/midsurfnet.pt`: features, then MidSurfNet, then the decision at
# its validation-selected threshold). If that checkpoint cannot be loaded, the cell says
# why and falls back to one classical criterion used as a score: the smaller of the two
# directional overlaps `min(o_ij, o_ji)`.

# %%
import numpy as np

from midsurf_lib.errors import MidSurfError

try:  # the full pairing chain (midsurf_lib.pipeline)
    from midsurf_lib.pipeline import load_scorer, pair_model
    result = pair_model(model, load_scorer())
    scores, theta, method = result.scores, result.theta, result.method
except (ImportError, MidSurfError) as exc:
    from midsurf_lib.features import CRIT_OVERLAP_MIN, FeatureConfig, compute_features
    from midsurf_lib.viz.state import scores_from_pairs
    print(f"learned scorer not available ({exc}); scoring pairs by min(o_ij, o_ji)")
    features = compute_features(model, FeatureConfig(rays_per_face=128 if FAST else 512))
    scores = scores_from_pairs(features.criteria[:, CRIT_OVERLAP_MIN], model.n_faces)
    theta, method = 0.5, "overlap criterion"

# %%
from IPython.display import Image

from midsurf_lib.viz.figures import figure_png, score_heatmap

Image(figure_png(score_heatmap(scores, labels=relations, theta=theta, title=f"{method}: {model.name}")))

# %% [markdown]
# ## 4 · The face-pair viewer
# Move **theta**: every pair with `p_ij >= theta` is a support edge, and the groups are
# recomposed at once. Type a face id (or click a face in the interactive view) to
# outline it in yellow and its retained partners in cyan, with their scores listed.
# Tick *score heatmap* to colour every face by its score with the selected face.

# %%
viewer = PairViewer(model, scores, theta=theta, annotations=relations, backend=BACKEND)
viewer

# %% [markdown]
# Results in named variables: the predicted composition at the operating threshold
# and whether it equals the reference (same groups, sides up to exchange, no
# non-bipartite component: the model is *completed*).

# %%
from midsurf_lib.compose import groups_equal

predicted = viewer.state.composition
completed = groups_equal(predicted, reference)
print(viewer.state.summary_text())
print("completed (equals the reference):", completed)

# %% [markdown]
# ## Results

# %%
assert model.n_faces > 0 and len(relations) > 0 and len(reference.groups) > 0 and len(shell.triangles) > 0
assert scores.shape == (model.n_faces, model.n_faces) and np.allclose(scores, scores.T)
assert predicted == viewer.state.composition and isinstance(completed, bool)
assert viewer.state.set_theta(1.01).summary()["edges"] == 0  # above every score: no edges
viewer.state.set_theta(theta)
print("all results present")

# %% [markdown]
# ## What to try next
# * Set `SAMPLE` to another name from `data/samples` (a multi-wall part is the
#   interesting case) and rerun.
# * Find the threshold range in which the viewer's groups equal the reference; where
#   does the first non-bipartite (red) component appear?
# * Open any STEP file with `midsurf_lib.brep.load_step` and pass the model to
#   `PairViewer`.
# * Notebook 01 shows why fixed distance / normal / overlap thresholds fail on parts with
#   several wall thicknesses; notebook 05 walks through the composition step by step.
