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
# # 02 · The benchmark: part families, categories and construction labels
#
# **What you will learn.**
#
# * what a MidSurf-format dataset is: per model a STEP solid, a `.txt` file of support
#   relations and a `.json` of metadata, plus `split.json`;
# * the part **families** (generators) and the three **categories**: constant thickness,
#   variable thickness, and multi-wall (a subset of variable: walls of clearly different
#   designed thicknesses);
# * how the synthetic labels are made from the construction itself, not from a pairing
#   rule, so they can judge pairing rules;
# * the dataset statistics in the layout of the paper's Table 1.
#
# The committed `data/samples` folder is a dozen small parts; `midsurf data generate`
# writes the full benchmark in the same format.

# %% tags=["parameters"]
# needs: samples
from midsurf_lib.viz import configure_backend, fast_mode
from midsurf_lib.teaching.examples import samples_dir

FAST = fast_mode()
BACKEND = configure_backend()
ROOT = samples_dir()          # data/samples (or $MIDSURF_SAMPLES)
N_PICTURES = 4 if FAST else 12

# %% [markdown]
# ## 1 · The dataset folder

# %%
from midsurf_lib.dataset import Dataset

dataset = Dataset(ROOT)
names = dataset.names()
samples = [dataset.sample(n) for n in names]
print(f"{ROOT}: {len(names)} models; split", {k: len(v) for k, v in dataset.split().items()})
for s in samples:
    print(f"  {s.name}  {s.meta.generator:14s} {s.meta.kind:10s} {s.meta.n_faces:4d} faces "
          f"{len(s.relations):3d} relations  thickness {list(s.meta.thicknesses)}")

# %% [markdown]
# ## 2 · Table 1
# `dataset_stats` counts models, faces and relations per model, categories and the split;
# `format_stats_table` lays them out as in the paper.

# %%
from IPython.display import Markdown

from midsurf_lib.dataset import dataset_stats, format_stats_table

stats = dataset_stats(ROOT)
table = format_stats_table(stats)
Markdown(table)

# %% [markdown]
# ## 3 · How labels are made
# Every face of every primitive a generator builds is **tagged** when it is made:
# `(wall, side)` with side `+1` / `-1` for the two skins of a wall and `0` for lateral faces
# (rims, end caps, hole walls, thick blocks); the wall id points to its designed thickness.
# Booleans, shelling, fillets and splits run through Open CASCADE builders that keep
# history, and the tags follow every face to the final solid (split pieces inherit them,
# merged faces unite them). Two final faces are a **support relation** when they carry
# the same wall with opposite sides *and* a ray test confirms that their regions face
# each other at the designed thickness. So an m-to-n group appears exactly where a
# construction split one skin of a wall into several faces.
#
# The labelled relations compose into the reference groups; a label set must never be
# non-bipartite:

# %%
references = {s.name: s.reference() for s in samples}
all_valid = all(c.is_valid for c in references.values())
m_to_n = {n: sum(len(a) > 1 or len(b) > 1 for a, b in c.groups) for n, c in references.items()}
print("every reference composition is valid:", all_valid)
print("m-to-n groups per model:", {n: k for n, k in m_to_n.items() if k})

# %% [markdown]
# ## 4 · One part per family
# Faces coloured by reference group (two shades per group, lateral grey).

# %%
from IPython.display import Image

from midsurf_lib.viz.figures import figure_png, grouping_panel
from midsurf_lib.viz.legend import with_colour_key
from midsurf_lib.viz.scene import render_image

first_of_family = [s for k, s in enumerate(samples) if s.meta.generator not in {t.meta.generator for t in samples[:k]}]
first_of_family = first_of_family[:N_PICTURES]
pictures = {f"{s.meta.generator} ({s.meta.kind})": render_image(s.load_model(), references[s.name], window_size=(320, 240))
            for s in first_of_family}
Image(figure_png(with_colour_key(grouping_panel(pictures, ncols=4, title="families of data/samples"))))

# %% [markdown]
# ## 5 · Designed thicknesses
# Multi-wall parts carry walls whose designed thicknesses differ by a clear ratio; this is
# where a single distance threshold (notebook 01) has to span several peaks.

# %%
import numpy as np

from midsurf_lib.viz.figures import thickness_histogram

thicknesses = np.concatenate([np.asarray(s.meta.thicknesses, float) for s in samples])
Image(figure_png(thickness_histogram(thicknesses, bins=20, xlabel="designed wall thickness [mm]",
                                     title="designed thicknesses of all walls")))

# %% [markdown]
# ## Results

# %%
assert stats["models"] == len(names) and stats["relations_total"] == sum(len(s.relations) for s in samples)
assert stats["constant"] + stats["variable"] == len(names) and "Total models" in table
assert all_valid and len(pictures) >= 1 and len(thicknesses) >= len(names)
print("all results present")

# %% [markdown]
# ## What to try next
# * Generate a bigger benchmark (`midsurf data generate --help`) and point `ROOT` at it.
# * Find a sample with an m-to-n group and open it in the viewer of notebook 00
#   (`SAMPLE = "..."`): which construction step split the wall?
# * Write one model's relations with the viewer's annotation mode and check that
#   `Dataset` reads them back.
