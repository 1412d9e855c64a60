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
#   slider that re-decides every pair and recomposes the groups live;
# * why a threshold slider can only act where the scores are spread out, and what that
#   looks like on a real part the model has never seen.

# %% tags=["parameters"]
from midsurf_lib.viz import configure_backend, fast_mode

FAST = fast_mode()             # MIDSURF_FAST=1: small part, static 3D view (the tests)
SAMPLE = None                  # a name from data/samples; None picks a small one
REAL_PART = "pifinder_pifinder_diy_v2_step_s3"  # a real test part of data/realbench (sections 4-5)
BACKEND = configure_backend()  # "trame" (interactive) in JupyterLab, "static" otherwise
print(f"3D backend: {BACKEND}")

# %% [markdown]
# ## 1 · Load a sample part
# `load_example` takes a labelled part from `data/samples` (a shelled box built with
# cadquery when the folder is absent). Face ids are the order in which Open CASCADE
# explores the solid's faces; every array of the model is indexed by them.

# %%
from midsurf_lib.teaching.examples import load_example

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

# %% [markdown]
# Every 3D view below comes with a colour key (under the view) and a colour bar (in the
# view) for its scalar layer: the mid-surface's thickness here, the pair score later
# (`midsurf_lib.viz.legend`: `colour_key`, `add_colour_bar`).

# %%
from IPython.display import display

from midsurf_lib.midsurface import build_midsurface
from midsurf_lib.viz.legend import add_colour_bar, colour_key
from midsurf_lib.viz.widgets import PairViewer

shell = build_midsurface(model, reference)
reference_viewer = PairViewer(model, annotations=relations, midsurface=shell, backend=BACKEND)
add_colour_bar(reference_viewer, "midsurface", "thickness [mm]")
display(colour_key())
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
    scorer = load_scorer()
    result = pair_model(model, scorer)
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
# ## 4 · Where a threshold can act: the spread of the scores
# The decision `p_ij >= theta` changes only when `theta` crosses a score. So a slider
# can change the groups only at values where some pair's score lies: if every score is
# within a hair of 0 or 1, any theta between them gives the same groups and the slider
# looks dead. `spread` counts the pairs scored between 0.02 and 0.98 and lists the slider
# values (0.01 steps) at which the composition differs from the one a step below.

# %%
from midsurf_lib.viz.state import PairViewerState

THETAS = np.round(np.arange(0.01, 1.0, 0.01), 2)  # the slider's values strictly between 0 and 1


def spread(P):
    """Pairs scored inside (0.02, 0.98), and the thresholds at which the composition changes."""
    inside = int(((P > 0.02) & (P < 0.98))[np.triu_indices(len(P), 1)].sum())
    comps = [PairViewerState(P, float(t)).composition for t in THETAS]
    return inside, [float(t) for t, a, b in zip(THETAS[1:], comps, comps[1:]) if a != b]


sample_inside, sample_changes = spread(scores)
print(f"{example.name}: {sample_inside} of {len(scores) * (len(scores) - 1) // 2} pairs scored in (0.02, 0.98); "
      f"the groups change at theta = {sample_changes}")

# %% [markdown]
# The sample is from the synthetic family the shipped model was trained on, and the
# model is sure of nearly every pair there: the few uncertain pairs sit just above 0, so
# the groups change only at the low end of the slider (the list above), and between
# there and 1 the slider changes nothing. A student moving it sees a dead control.
#
# A real part shows the other side. `REAL_PART` is a PiFinder case part of the real test
# split of `data/realbench` (its source repository was never used for training,
# checkpoint choice or threshold selection) with walls of two thicknesses. The shipped
# model is unsure about many of its pairs, so the groups change across the whole range
# of the slider. (Without `../shared`, where the real STEP files live, the cell falls
# back to the sample.)

# %%
from midsurf_lib.compose import compose
from midsurf_lib.dataset import Dataset
from midsurf_lib.paths import REPO

real_step = REPO / "data" / "realbench" / f"{REAL_PART}.step"
if real_step.exists() and method == "MidSurfNet":  # a link into ../shared/realdata_more
    real = Dataset(real_step.parent).sample(REAL_PART)
    part, part_model, part_relations = REAL_PART, real.load_model(), real.relations
    part_scores = pair_model(part_model, scorer).scores
else:
    part, part_model, part_relations, part_scores = example.name, model, relations, scores
part_reference = compose(part_relations)
part_inside, part_changes = spread(part_scores)
iu = np.triu_indices(len(part_scores), 1)
print(f"{part}: {part_model.n_faces} faces, {len(part_relations)} labelled relations, {len(part_reference.groups)} labelled groups")
print(f"  {part_inside} of {len(iu[0])} pairs scored in (0.02, 0.98): {np.round(np.sort(part_scores[iu][(part_scores[iu] > 0.02) & (part_scores[iu] < 0.98)]), 2).tolist()}")
print(f"  the groups change at theta = {part_changes}")

# %% [markdown]
# The same part at a few thresholds, and at the model's operating point (chosen once on
# the real validation split): low thresholds keep uncertain pairs and merge or break
# groups, high ones drop them. `equals labels` says whether the composition is the
# labelled one.

# %%
from midsurf_lib.compose import groups_equal

sweep = {t: PairViewerState(part_scores, t) for t in (0.1, 0.3, 0.5, 0.7, 0.9, theta)}
for t, st in sweep.items():
    print(f"{st.summary_text()} | equals labels: {groups_equal(st.composition, part_reference)}")

# %% [markdown]
# ## 5 · The face-pair viewer
# Move **theta** on this part: every pair with `p_ij >= theta` is a support edge, and the
# groups are recomposed at once (try the values listed above). Type a face id (or click a
# face in the interactive view) to outline it in yellow and its retained partners in
# cyan, with their scores listed. Tick *score heatmap* to colour every face by its score
# with the selected face (colour bar on the right).

# %%
viewer = PairViewer(part_model, part_scores, theta=theta, annotations=part_relations, backend=BACKEND)
add_colour_bar(viewer, "heatmap", "pair score")
display(colour_key())
viewer

# %% [markdown]
# Results in named variables: the predicted composition at the operating threshold
# and whether it equals the labelled groups (same groups, sides up to exchange, no
# non-bipartite component: the part is *completed*).

# %%
predicted = viewer.state.composition
completed = groups_equal(predicted, part_reference)
print(viewer.state.summary_text())
print("completed (equals the labelled groups):", completed)

# %% [markdown]
# ## Results

# %%
assert model.n_faces > 0 and len(relations) > 0 and len(reference.groups) > 0 and len(shell.triangles) > 0
assert scores.shape == (model.n_faces, model.n_faces) and np.allclose(scores, scores.T)
assert part_scores.shape == (part_model.n_faces, part_model.n_faces) and np.allclose(part_scores, part_scores.T)
assert predicted == viewer.state.composition and isinstance(completed, bool)
if part == REAL_PART:  # what section 4 says: on the real part the slider acts between 0.05 and 0.95
    assert any(0.05 <= t <= 0.95 for t in part_changes), part_changes
assert viewer.state.set_theta(1.01).summary()["edges"] == 0  # above every score: no edges
viewer.state.set_theta(theta)
print("all results present")

# %% [markdown]
# ## What to try next
# * Set `SAMPLE` to another name from `data/samples` (a multi-wall part is the
#   interesting case) and rerun.
# * Set `REAL_PART` to another part of `data/realbench/manifest.tsv` (the `test` rows
#   were never used for training) and see how `spread` changes; which parts leave the
#   slider dead?
# * Find the threshold range in which the viewer's groups equal the reference; where
#   does the first non-bipartite (red) component appear?
# * Open any STEP file with `midsurf_lib.brep.load_step` and pass the model to
#   `PairViewer`.
# * Notebook 01 shows why fixed distance / normal / overlap thresholds fail on parts with
#   several wall thicknesses; notebook 05 walks through the composition step by step.
