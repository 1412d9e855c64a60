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
# # 09 · From face groups to a shell model, and its modal check
#
# **What you will learn.**
#
# * how `build_midsurface` turns opposing face groups `(A_k, B_k)` into a shell mesh: one
#   patch halfway between the two sides of each group, with the local wall thickness on
#   every triangle, and patches joined at the junctions;
# * how to export it (VTU for ParaView, with `thickness` and `group_id` cell data);
# * the FEA case study: the free-free modes of the **shell** model against a **solid**
#   tetrahedral reference of the same part, compared mode by mode (matched by MAC), and
#   summarised as `freq-rel`, the mean relative error of the first five flexible
#   frequencies.
#
# Fast mode meshes the solid coarsely (elements about 1.5 wall thicknesses long, quadratic
# tetrahedra) and asks for fewer digits from the eigensolver, so the whole check takes
# well under a minute; the full setting uses two elements through the thickness.

# %% tags=["parameters"]
# needs: samples, midsurf_lib.fea.solid_modes
from midsurf_lib.fea import FEAConfig
from midsurf_lib.viz import configure_backend, fast_mode
from midsurf_lib.viz.examples import samples_dir
from midsurf_lib.viz.lessons import scratch_dir

FAST = fast_mode()
BACKEND = configure_backend()
ROOT = samples_dir()
SAMPLE = "synth_00009"          # a constant-thickness sheet-metal part (21 faces)
WORK = scratch_dir("midsurf_09_")
FEA = FEAConfig(n_modes=6 if FAST else 10, eig_tol=1e-6 if FAST else 1e-10, strict_rigid=False)
COARSEN = 3.0 if FAST else 1.0  # solid mesh size = COARSEN * t / 2 (1.0: two elements through t)
N_COMPARE = 5                   # flexible modes in freq-rel

# %% [markdown]
# ## 1 · The part and its reference groups

# %%
import numpy as np

from midsurf_lib.dataset import Dataset

sample = Dataset(ROOT).sample(SAMPLE)
model = sample.load_model()
reference = sample.reference()
thickness = min(sample.meta.thicknesses)
print(f"{SAMPLE} ({sample.meta.generator}, {sample.meta.kind}): {model.n_faces} faces, "
      f"{len(reference.groups)} groups, designed thickness {list(sample.meta.thicknesses)} mm")

# %% [markdown]
# ## 2 · Build the mid-surface
# `alpha = 0.5` puts the surface halfway between sides A and B. The summary lists per
# group how much of each side found its opposite (coverage) and the thickness range.
# Without joining (`join=False`) every patch stops where its two sides stop opposing,
# and the junctions stay open: one disconnected piece per group (count the components),
# which a free-free modal analysis would see as separate bodies.

# %%
from midsurf_lib.midsurface import build_midsurface

shell = build_midsurface(model, reference)
open_shell = build_midsurface(model, reference, join=False)
print(shell.summary())
print(f"joined: {shell.n_components} component(s), {shell.n_nodes} nodes; not joined: {open_shell.n_components} components, "
      f"{open_shell.n_nodes} nodes")

# %%
from IPython.display import Image

from midsurf_lib.viz.figures import figure_png, grouping_panel
from midsurf_lib.viz.scene import render_image

views = {"reference groups": render_image(model, reference, window_size=(360, 280)),
         "mid-surface (coloured by thickness)": render_image(model, reference, midsurface=shell, layers={"midsurface": True},
                                                             window_size=(360, 280))}
Image(figure_png(grouping_panel(views, title=SAMPLE)))

# %% [markdown]
# ## 3 · Export
# `to_vtu` writes an unstructured grid with the cell data `thickness` and `group_id`;
# `to_inp` and `to_bdf` write Abaqus and Nastran decks with one shell section per
# thickness class.

# %%
vtu_path = shell.to_vtu(WORK / f"{SAMPLE}_midsurface.vtu")
print(vtu_path, f"{vtu_path.stat().st_size / 1024:.0f} KiB")

# %% [markdown]
# ## 4 · Shell modes
# Free-free: no supports, so six rigid-body modes near 0 Hz come first and are split off;
# a shell with an open junction would show more than six. The shell elements carry the
# per-triangle thickness of the mid-surface.

# %%
from midsurf_lib.fea import ShellMesh, shell_modes

shell_result = shell_modes(ShellMesh.from_midsurface(shell), config=FEA)
print(f"shell: {shell_result.n_dof} dofs, {shell_result.n_rigid} rigid modes (ok: {shell_result.rigid_ok}), "
      f"flexible {np.round(shell_result.frequencies[:N_COMPARE], 1)} Hz, {shell_result.solve_time:.1f} s")

# %% [markdown]
# ## 5 · The solid reference
# gmsh meshes the STEP solid with tetrahedra; scikit-fem assembles linear elasticity
# (steel). The mesh size follows the thinnest wall: `h = thickness / 2`, which this
# notebook scales by `COARSEN` in fast mode.

# %%
from midsurf_lib.fea import solid_modes

solid_result = solid_modes(sample.step_path, thickness_mm=thickness * COARSEN, config=FEA)
info = solid_result.mesh_info
print(f"solid: {info['n_elements']} tets, h {info['mesh_size_mm']:.2f} mm, {solid_result.n_dof} dofs, "
      f"mass {info['mass_kg']:.4f} kg (STEP {info['step_mass_kg']:.4f} kg), {solid_result.solve_time:.1f} s")

# %% [markdown]
# ## 6 · Compare: freq-rel
# Each shell mode is matched with the solid mode whose shape is most alike (MAC on the
# translations, the solid sampled at the shell nodes); where no reliable match exists the
# comparison falls back to sorted order and says why.

# %%
from IPython.display import Markdown

from midsurf_lib.fea import compare_modes
from midsurf_lib.metrics import markdown_table

comparison = compare_modes(shell_result, solid_result, n=N_COMPARE)
freq_rel = comparison.freq_rel
rows = [{"mode": k + 1, "shell Hz": fs, "solid Hz": fo, "rel. error": e, "MAC": m}
        for k, (fs, fo, e, m) in enumerate(zip(comparison.shell_hz, comparison.solid_hz, comparison.rel_errors, comparison.mac))]
print(f"freq-rel = {freq_rel:.4f} ({100 * freq_rel:.2f} %), matching by {comparison.matching} {comparison.reason}")
Markdown(markdown_table(rows, floatfmt=".3f"))

# %% [markdown]
# ## 7 · The case study on test parts
# The same check on four test parts of different families, each with MidSurfNet's
# composition and two alternatives that the rule-based pipelines return for it
# (`midsurf experiments run --suite paper --stages midsurfnet,fea`). The per-mode errors
# share one axis per part, and the strain-energy heatmaps (mode 1) share one colour scale
# per part. A wrong grouping leaves out or misplaces walls, and the frequencies show it.
# Look at the bracket with thick blocks, too: no composition can make a shell model of a
# solid block, so every one of its shells misses their mass and stiffness.

# %%
from IPython.display import Image

from midsurf_lib.viz.lessons import figures_dir, read_table

case_table = read_table(figures_dir() / "tables" / "fea_case.md")
case_png = figures_dir() / "fea_case.png"
print("stored case study:", "found" if case_table else "not found (run the command above)")
Markdown(case_table) if case_table else None

# %%
Image(filename=str(case_png)) if case_png.exists() else None

# %% [markdown]
# ## 8 · Your own part
# The whole chain on a part nobody here modelled: a real bent-sheet motor bracket from
# `../shared/realdata` (the section says so and moves on when that folder is absent).
# Point `MY_PART` at your own STEP file to do the same. From a shell it is two commands:
#
# ```bash
# midsurf midsurface PART.step --out PART.inp --png PART.png   # shell mesh + quality report
# midsurf modal PART.step                                       # shell vs solid, MAC-matched
# midsurf modal PART.step --lumps                               # also the shell with the material it leaves out
# ```
#
# The report answers what an engineer checks first: is the shell one connected piece per
# set of touching walls (`wall sets`), where are the junctions left open (size and
# location), does `t * A` of the shell account for the solid's volume, and which
# thickness classes the deck will carry. The groups come from `PAIRING`: `"best"`, the
# commands' default, builds a shell from the shipped MidSurfNet model's groups and from
# each rule-based pipeline's and keeps the one that checks out best (connected per wall
# set, `t * A` closest to the volume, no group held by one or two nodes, fewest open
# junctions; `own_report["pairing"]["candidates"]` lists them). Fast mode uses the
# MidSurfer-style rule pipeline alone (one shell instead of four) and solves the shell
# only; the full setting adds the P2 solid reference (about half a minute for this
# bracket). The element size follows the dominant wall thickness `t` and the part's
# diagonal `L`: `clip(L / 80, t, 4 t)`.
#
# A shell leaves out what is not a wall: bosses, blocks, a lug or a flange the grouping
# left lateral. `--lumps` (here: `lumps=True` in the full setting) keeps that material as
# P2 tetrahedra, cut from the solid reference's mesh where the walls' slabs end and tied
# to the nearest shell triangle by rigid offsets, and compares that model with the solid
# too. A patch that is less than three thicknesses across (a ring or a rim that the
# grouping paired across both short sides, so two crossed strips stand for one rod) is
# no plate either: the lumps model leaves it out of the shell and keeps its material as
# a lump as well. A tied node follows the whole shell triangle it is tied to, so where a
# lump touches the shell along a band narrower than an element (a rod on a plate's rim),
# the tie would hold an element-wide band and the model would come out too stiff: the
# triangles that carry ties are split in four, twice by default (`--tie-refine N`). The
# report gives the lumps' share of the volume, the number of narrow triangles and the
# shell's triangle count after the splits, so you can see how much of the model is still
# solid.

# %%
from IPython.display import display

from midsurf_lib.brep import load_step
from midsurf_lib.features import FeatureConfig, compute_features
from midsurf_lib.shellcheck import (
    BEST_CHOICES,
    best_shell,
    build_shell,
    format_report,
    groups_for,
    modal_check,
    modal_markdown,
    shell_report,
    wall_thickness,
)
from midsurf_lib.viz.examples import real_parts

MY_PART = next((p for p in real_parts() if p.stem == "openamr_motor_bracket"), None)
PAIRING = "midsurfer" if FAST else "best"
own_report = own_modal = None
if MY_PART is None:
    print("no real part here (../shared/realdata is absent): set MY_PART to a STEP file of your own")
else:
    own_model = load_step(MY_PART)
    own_features = compute_features(own_model, FeatureConfig())
    own_thickness = wall_thickness(own_model, own_features)
    own_size = 4.0 if FAST else None
    if PAIRING in BEST_CHOICES:
        own_groups, own_shell, own_report = best_shell(own_model, own_features, BEST_CHOICES[PAIRING],
                                                       thickness_mm=own_thickness.dominant, mesh_size=own_size)
    else:
        own_groups, own_pairing = groups_for(own_model, PAIRING, features=own_features)
        own_shell = build_shell(own_model, own_groups, thickness_mm=own_thickness.dominant, mesh_size=own_size)
        own_report = shell_report(own_model, own_shell, own_groups, own_pairing)
    print(format_report(own_report))
    own_modal = modal_check(MY_PART, own_model, own_shell, thickness_mm=own_thickness.dominant, n_modes=6,
                             shell_only=FAST, lumps=not FAST)
    display(Markdown(modal_markdown(own_modal)))

# %% [markdown]
# ## Results

# %%
assert len(shell.triangles) > 0 and shell.n_nodes > 0 and vtu_path.exists()
assert np.all(np.asarray(shell.thickness) > 0) and shell.n_components == 1 and open_shell.n_components > 1
assert len(shell_result.frequencies) >= N_COMPARE and len(solid_result.frequencies) >= N_COMPARE
assert abs(info["mass_kg"] - info["step_mass_kg"]) < 0.05 * info["step_mass_kg"]
assert len(comparison.rel_errors) == N_COMPARE and 0.0 <= freq_rel < 0.2
if own_report is not None:
    assert own_report["n_components"] == own_report["n_wall_sets"] and own_modal["shell"]["n_rigid"] == 6 * own_report["n_components"]
print("all results present")

# %% [markdown]
# ## What to try next
# * Set `COARSEN = 1.0` (two elements through the thickness): how much does `freq_rel`
#   change, and how much slower is the solid?
# * Try a variable-thickness sample (`SAMPLE = "synth_00004"`, a tapered wall): the shell
#   carries the local thickness per triangle.
# * Build the mid-surface from *predicted* groups (`pair_model(model, scorer).composition`)
#   and compare its `freq_rel` with the reference groups'.
# * Open the VTU file in ParaView and colour by `thickness`.
# * `midsurf_lib.fea.case_study.run_case` repeats sections 4-6 for several compositions
#   of one part (MidSurfNet's and rule-based ones) against one solid reference, as in the
#   paper's FEA figure.
