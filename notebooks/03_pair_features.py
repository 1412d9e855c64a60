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
# # 03 · Pair features: criteria, shape and topology
#
# **What you will learn.** MidSurfNet never sees the B-Rep itself; it reads one bundle of
# arrays per part, `PairFeatures`, built once by `compute_features` and cached. For every
# unordered face pair `(i, j)` the bundle holds
#
# * the **criterion vector** `c_ij` (4 numbers: distance over the part diagonal, normal
#   cosine, the smaller and the larger directional overlap), the evidence classical rules
#   threshold;
# * the **shape vector** `x_ij` (10 numbers: seven comparisons of the two faces' curvature,
#   boundaries, inner loops and areas, plus three 0/1 flags saying which comparisons could
#   be computed at all);
# * the **structural statistics** `eta_ij` (4 numbers from the face-adjacency graph);
#
# and for every face a row of node attributes, plus the hop-distance matrix `D` of the
# face-adjacency graph. From `D` the topology stream takes the **all-shortest-route
# context** of a pair: the faces on any shortest path between `i` and `j`. You will see
# each part on a labelled sample and draw that route context on the part.

# %% tags=["parameters"]
# needs: midsurf_lib.features.compute_features
from midsurf_lib.features import FeatureConfig
from midsurf_lib.viz import configure_backend, fast_mode

FAST = fast_mode()
BACKEND = configure_backend()
FEATURES = FeatureConfig(rays_per_face=128 if FAST else 512)
SAMPLE = None                  # a name from data/samples; None picks a small labelled part
MAX_FACES = 60 if FAST else None

# %% [markdown]
# ## 1 · One bundle per part
# `P = N (N - 1) / 2` pairs in upper-triangle order (`pair_index`); every pair array has
# one row per pair, every node array one row per face.

# %%
import numpy as np

from midsurf_lib.features import compute_features, pair_index
from midsurf_lib.teaching.examples import load_example
from midsurf_lib.viz.state import relations_matrix

example = load_example(SAMPLE, max_faces=MAX_FACES)
model = example.model
features = compute_features(model, FEATURES)
pairs = pair_index(model.n_faces)
positive = relations_matrix(example.relations, model.n_faces)[pairs[:, 0], pairs[:, 1]] > 0
print(f"{example.name}: {model.n_faces} faces, {features.n_pairs} pairs, {positive.sum()} labelled relations")
for name in ("criteria", "shape", "eta", "node_attr", "edge_index", "edge_attr", "dist"):
    print(f"  {name:10s} {getattr(features, name).shape}")

# %% [markdown]
# ## 2 · Criteria and shape, with names
# Column names live in `midsurf_lib.features.bundle` (`CRITERIA_NAMES`, `SHAPE_NAMES`,
# `ETA_NAMES`); `pair_evidence` returns one pair's values by name. Compare a labelled
# relation with an unrelated pair of the same part.

# %%
from midsurf_lib.teaching.lessons import pair_evidence

support_pair = tuple(int(v) for v in pairs[np.flatnonzero(positive)[0]])
other_pair = tuple(int(v) for v in pairs[np.flatnonzero(~positive)[len(pairs) // 3]])
evidence = {p: pair_evidence(features, *p) for p in (support_pair, other_pair)}
for block in ("criteria", "shape", "eta"):
    print(f"{block}:  {'':22s}support {support_pair}   other {other_pair}")
    for key in evidence[support_pair][block]:
        print(f"    {key:22s} {evidence[support_pair][block][key]:+10.3f}   {evidence[other_pair][block][key]:+10.3f}")

# %% [markdown]
# Averaged over all pairs, the labelled relations stand apart in the criteria (close,
# opposed, overlapping) but not perfectly: pairs across a rib or a step can look the
# same. The three availability flags say how often each shape comparison exists; a
# missing comparison is a zero with its flag at 0, never a guess.

# %%
from midsurf_lib.features.bundle import CRITERIA_NAMES, SHAPE_AVAIL, SHAPE_NAMES

mean_pos, mean_neg = features.criteria[positive].mean(0), features.criteria[~positive].mean(0)
print("criterion         support    others")
for k, name in enumerate(CRITERIA_NAMES):
    print(f"  {name:14s} {mean_pos[k]:+8.3f}  {mean_neg[k]:+8.3f}")
availability = dict(zip(SHAPE_NAMES[SHAPE_AVAIL], features.shape[:, SHAPE_AVAIL].mean(0)))
print("share of pairs with each shape comparison available:", {k: round(float(v), 2) for k, v in availability.items()})

# %% [markdown]
# ## 3 · Topology: the face-adjacency graph
# `dist[i, j]` is the number of hops between faces on the adjacency graph (`N` marks two
# faces in different components). Two skins of one wall are rarely neighbours: they are
# joined through a rim, so their distance is typically 2 or more.

# %%
from midsurf_lib.features.bundle import EDGE_ATTR_NAMES

hops = features.dist[pairs[:, 0], pairs[:, 1]]
hops_support = np.bincount(hops[positive], minlength=int(hops.max()) + 1)
edge_types = dict(zip(EDGE_ATTR_NAMES[:3], (features.edge_attr[:, :3].sum(0) // 2).astype(int).tolist()))
print(f"{features.edge_index.shape[1] // 2} adjacency edges by convexity: {edge_types}")
print("hop distance of the labelled relations (count per distance):", dict(enumerate(hops_support.tolist())))
print("node attributes:", ", ".join(features.node_attr_names))

# %%
from IPython.display import Image

from midsurf_lib.viz.figures import figure_png, grouping_panel, score_heatmap

Image(figure_png(score_heatmap(features.dist / max(int(hops.max()), 1), labels=example.relations,
                               title=f"{example.name}: hop distance D / max (labels ringed)")))

# %% [markdown]
# ## 4 · The all-shortest-route context
# For a pair `(i, j)` the topology stream pools face tokens over
# `P_ij = {k : D_ik + D_kj = D_ij}` (endpoints excluded): every face on *some* shortest
# route. Below, a labelled pair with a short route, drawn in two shades of one colour,
# its route faces red, the rest grey: for the two skins of a wall the route runs through
# the rim faces between them. (A pair far apart on the graph has a wide route context.)

# %%
from midsurf_lib.teaching.lessons import route_composition, route_faces
from midsurf_lib.viz.legend import group_shades, with_colour_key
from midsurf_lib.viz.scene import LATERAL_RGB, NON_BIPARTITE_RGB, render_image

LIGHT, DARK = group_shades()  # the two shades of one group's hue
ROUTE_KEY = {"the pair / one side of a wall": LIGHT, "the pair / the other side": DARK,
             "other faces / lateral face": LATERAL_RGB, "route faces (left)": NON_BIPARTITE_RGB}

routes = {tuple(int(v) for v in p): route_faces(features, *p) for p in pairs[positive]}
route_pair = min((p for p in routes if len(routes[p])), key=lambda p: len(routes[p]), default=support_pair)
route = route_faces(features, *route_pair)
print(f"pair {route_pair}: D = {features.dist[route_pair]}, {len(route)} faces on its shortest routes: {route.tolist()}")
views = {f"route context of {route_pair}": render_image(model, route_composition(features, *route_pair), window_size=(420, 320)),
         "reference groups": render_image(model, example.reference, window_size=(420, 320))}
Image(figure_png(with_colour_key(grouping_panel(views, title=example.name), ROUTE_KEY)))

# %% [markdown]
# The statistics `eta_ij` summarise the same graph for the gate: the normalised graph
# distance, how much the two neighbourhoods overlap, how much of the part the routes
# cover, and how balanced the two degrees are.

# %%
from midsurf_lib.features.bundle import ETA_NAMES

eta_pos, eta_neg = features.eta[positive].mean(0), features.eta[~positive].mean(0)
for k, name in enumerate(ETA_NAMES):
    print(f"  {name:18s} support {eta_pos[k]:+.3f}   others {eta_neg[k]:+.3f}")

# %% [markdown]
# ## Results

# %%
assert features.criteria.shape == (features.n_pairs, 4) and features.shape.shape == (features.n_pairs, 10)
assert features.eta.shape == (features.n_pairs, 4) and features.dist.shape == (model.n_faces, model.n_faces)
assert set(np.unique(features.shape[:, SHAPE_AVAIL])) <= {0.0, 1.0}
assert mean_pos[1] < mean_neg[1]  # labelled relations have opposed normals
assert route_pair[0] not in route and route_pair[1] not in route
assert np.all(features.dist[route_pair[0], route] + features.dist[route, route_pair[1]] == features.dist[route_pair])
print("all results present")

# %% [markdown]
# ## What to try next
# * Pick a multi-wall sample (`SAMPLE = "synth_00008"`) and compare the criteria of its
#   thin and thick walls: which columns separate them, which do not?
# * Find a labelled pair whose route context is empty (adjacent faces): what does the
#   topology stream see then?
# * Lower `FEATURES.rays_per_face` to 16 and watch the overlap columns get noisy.
# * Notebook 04 trains MidSurfNet on exactly these arrays.
