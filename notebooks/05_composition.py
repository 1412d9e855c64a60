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
# # 05 · Composition: from support relations to m-to-n face groups
#
# **What you will learn.** A scorer only says which face pairs *support* each other
# across one wall. Algorithm 1 of the paper turns that support graph into opposing face
# groups `(A_k, B_k)` with no geometry and no threshold: take each connected component
# and two-colour it by breadth-first search. You will see
#
# 1. one-to-one, one-to-many and m-to-n groups come out of the same rule;
# 2. the result does not depend on face numbering or edge order;
# 3. an odd cycle (three faces all paired with each other) cannot be two-coloured: a
#    *non-bipartite* component, which the kit reports as a composition failure;
# 4. on a real part, what removing or adding a single relation does to the groups.

# %% tags=["parameters"]
from midsurf_lib.viz import configure_backend, fast_mode

FAST = fast_mode()
BACKEND = configure_backend()  # "static" in fast mode, "trame" in JupyterLab
SEED = 0

# %% [markdown]
# ## 1 · Three kinds of groups
# Faces 0 and 1 oppose face 2 (a one-to-one pair would be a single edge); faces 3, 4 on
# one side and 5, 6, 7 on the other overlap like a brick wall, so no face pairs with all
# of the other side, yet the component is connected and bipartite: one 2-to-3 group.

# %%
import numpy as np
from IPython.display import Image

from midsurf_lib.compose import compose, groups_equal, side_labels
from midsurf_lib.viz.figures import figure_png, support_graph

edges = [(0, 2), (1, 2), (3, 5), (3, 6), (4, 6), (4, 7), (8, 9)]
groups = compose(edges)
print(groups.groups)
Image(figure_png(support_graph(edges, groups, n_faces=11)))

# %% [markdown]
# Each group is stored canonically: both sides sorted, side `A` holds the smallest face
# id, groups sorted by that id. `side_labels` gives each face its (group, side);
# -1 marks lateral faces (10 here), which support nothing.

# %%
labels = side_labels(groups, 11)
print(labels.T)

# %% [markdown]
# ## 2 · Order does not matter
# Shuffle the edges, flip their orientation, renumber the faces: the groups are the
# same (up to the renumbering). A greedy merge of pairs, as rule-based pipelines do,
# does not have this property.

# %%
rng = np.random.default_rng(SEED)
shuffled = [tuple(e[::-1]) if rng.random() < 0.5 else e for e in rng.permutation(edges).tolist()]
order_invariant = groups_equal(compose(shuffled), groups)
print("same groups after shuffling:", order_invariant)

# %% [markdown]
# ## 3 · A non-bipartite component
# Add the edge (5, 7) between two faces of the same side: the cycle 5-3-6-4-7-5 has five
# edges, so no two-colouring exists. The whole component is reported in `non_bipartite`
# and yields no group; the other groups are untouched.

# %%
failing = compose(edges + [(5, 7)])
print("groups:", failing.groups)
print("non-bipartite:", failing.non_bipartite, "valid:", failing.is_valid)
Image(figure_png(support_graph(edges + [(5, 7)], failing, n_faces=11)))

# %% [markdown]
# ## 4 · On a part
# The labelled support relations of a sample part compose into its reference groups.
# Drop one relation and its group splits or disappears; join one face to both sides of
# another group (a triangle, the shortest odd cycle) and the component turns red.

# %%
from midsurf_lib.teaching.examples import load_example
from midsurf_lib.viz.figures import grouping_panel
from midsurf_lib.viz.scene import render_image

example = load_example(max_faces=60 if FAST else None)
reference = example.reference
dropped = compose(example.relations[1:])
(a0, *_), (b0, *_) = reference.groups[0]
a1 = reference.groups[1][0][0]
broken = compose(np.vstack([example.relations, [[a0, a1], [b0, a1]]]))
print(f"{example.name}: reference {len(reference.groups)} groups; "
      f"one relation dropped {len(dropped.groups)}; odd cycle -> {len(broken.non_bipartite)} non-bipartite")

# %%
from midsurf_lib.viz.legend import with_colour_key

views = {name: render_image(example.model, comp, window_size=(360, 280))
         for name, comp in {"reference": reference, "one relation dropped": dropped, "odd cycle added": broken}.items()}
Image(figure_png(with_colour_key(grouping_panel(views, title=example.name))))

# %% [markdown]
# ## Results
# The named results this notebook produces (checked by `tests/test_notebooks.py`).

# %%
assert groups.groups == (((0, 1), (2,)), ((3, 4), (5, 6, 7)), ((8,), (9,)))
assert order_invariant
assert failing.non_bipartite == ((3, 4, 5, 6, 7),) and not failing.is_valid
assert len(reference.groups) > 0 and reference.is_valid
assert len(broken.non_bipartite) >= 1
print("all results present")

# %% [markdown]
# ## What to try next
# * Write your own support graph with a 3-to-3 brick pattern and check it forms one group.
# * Find the smallest edge you can add to `edges` that makes two groups merge.
# * In the face-pair viewer of notebook 00, switch to *annotate*, add a relation between
#   two faces of one side and watch the group turn red.
# * Notebook 04 shows how the learned scorer's threshold changes the
#   support graph, and so the groups, on the same part.
