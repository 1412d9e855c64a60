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
# # 10 · Failure cases: find them, read the evidence, fix the labels
#
# **What you will learn.**
#
# * how to rank the evaluated parts from worst to best (not completed first, then by
#   pair F1) and open the worst one;
# * how to list its mistakes: false positives (retained pairs that are not support
#   relations) and false negatives (relations below `theta`), and see what they do to the
#   composed groups;
# * how to read one pair's **evidence**: its criteria, shape comparisons, structural
#   statistics and route context, the inputs the scorer saw;
# * how to edit pairs in the viewer's **annotation mode** (`PairViewerState`), save them
#   in the MidSurf format to a new dataset folder and read it back with `Dataset`;
# * why real parts are the truth: where a scorer trained only on generated parts fails
#   on the labelled real benchmark, and what the shipped scorer does on the same parts.
#
# The scorer is the shipped checkpoint when present, else a model trained here for one
# epoch in fast mode, which makes plenty of mistakes to look at.

# %% tags=["parameters"]
# needs: samples
from midsurf_lib.viz import configure_backend, fast_mode
from midsurf_lib.teaching.examples import samples_dir
from midsurf_lib.teaching.lessons import scratch_dir

FAST = fast_mode()
BACKEND = configure_backend()
ROOT = samples_dir()
CACHE = ROOT.parent / "cache" / "features"
WORK = scratch_dir("midsurf_10_")
FALLBACK_EPOCHS = 1 if FAST else 30
N_WORST = 5

# %% [markdown]
# ## 1 · Rank the parts

# %%
from midsurf_lib.evaluation import load_items
from midsurf_lib.teaching.lessons import sample_scorer, scorer_records, worst_records

items = {s: load_items(ROOT, s, CACHE) for s in ("train", "val", "test")}
pairs = {s: [(it.features, it.relations) for it in its] for s, its in items.items()}
scorer = sample_scorer(pairs["train"], pairs["val"], epochs=FALLBACK_EPOCHS, out_dir=WORK / "run")
evaluated = {it.name: it for s in (("train", "val", "test") if scorer.info["source"] == "checkpoint" else ("val", "test"))
             for it in items[s]}
records = scorer_records(list(evaluated.values()), scorer, scorer.theta)
worst = worst_records(records, N_WORST)
print(f"MidSurfNet ({scorer.info['source']}), theta {scorer.theta:.3f}; worst {len(worst)} of {len(records)} parts:")
for r in worst:
    print(f"  {r.name} {r.kind:10s} {r.n_faces:3d} faces  F1 {r.prf.f1:.3f}  FP {r.prf.fp:3d}  FN {r.prf.fn:3d}  "
          f"groups {r.matched}/{r.n_ref_groups} matched  completed {r.completed}")

# %% [markdown]
# ## 2 · The mistakes of the worst part

# %%
from midsurf_lib.compose import compose
from midsurf_lib.dataset import Dataset
from midsurf_lib.pipeline import decide

case = evaluated[worst[0].name]
sample = Dataset(ROOT).sample(case.name)
model = sample.load_model()
scores = scorer.score(case.features)
predicted_edges = decide(scores, scorer.theta)
labelled = {tuple(sorted(map(int, r))) for r in case.relations}
retained = {tuple(map(int, e)) for e in predicted_edges}
false_pos, false_neg = sorted(retained - labelled), sorted(labelled - retained)
predicted = compose(predicted_edges)
print(f"{case.name}: {len(retained)} retained, {len(labelled)} labelled; {len(false_pos)} FP, {len(false_neg)} FN")
print(f"predicted groups {len(predicted.groups)}, non-bipartite {len(predicted.non_bipartite)}; reference {len(sample.reference().groups)}")
print("highest-scoring FP:", sorted(false_pos, key=lambda p: -scores[p])[:5])
print("lowest-scoring FN:", sorted(false_neg, key=lambda p: scores[p])[:5])

# %%
from IPython.display import Image

from midsurf_lib.viz.figures import figure_png, grouping_panel, score_heatmap
from midsurf_lib.viz.scene import render_image

views = {"reference": render_image(model, sample.reference(), window_size=(360, 280)),
         f"predicted at theta {scorer.theta:.2f}": render_image(model, predicted, window_size=(360, 280))}
Image(figure_png(grouping_panel(views, title=case.name)))

# %%
Image(figure_png(score_heatmap(scores, labels=case.relations, theta=scorer.theta, title=f"{case.name}: scores")))

# %% [markdown]
# ## 3 · One pair's evidence
# Take the most confident mistake (the highest-scoring false positive, else the
# lowest-scoring false negative) and print what the scorer read about it. Compare with
# notebook 03: close, opposed, overlapping faces that are *not* labelled are often two
# skins of different walls, or a skin and a rib face.

# %%
from midsurf_lib.teaching.lessons import pair_evidence, route_composition

mistakes = sorted(false_pos, key=lambda p: -scores[p]) or sorted(false_neg, key=lambda p: scores[p])
focus = mistakes[0] if mistakes else tuple(map(int, case.relations[0]))
evidence = pair_evidence(case.features, *focus)
print(f"pair {focus}: p = {scores[focus]:.3f}, labelled: {focus in labelled}")
for block in ("criteria", "shape", "eta"):
    print(f"  {block}: " + ", ".join(f"{k} {v:+.3f}" for k, v in evidence[block].items()))
print(f"  route context ({len(evidence['route'])} faces): {evidence['route'].tolist()}")
Image(figure_png(grouping_panel({f"pair {focus} and its route": render_image(model, route_composition(case.features, *focus),
                                                                             window_size=(420, 320))}, title=case.name)))

# %% [markdown]
# ## 4 · Fix the pairs in annotation mode
# The viewer's state can be driven from code as well as by clicking. Start the
# annotation set from the prediction (`adopt_edges`), then toggle every false positive
# off and every false negative on. The composition recomputes after each edit; in
# JupyterLab, do the same by clicking faces in the viewer's *annotate* mode.

# %%
from IPython.display import display

from midsurf_lib.viz.widgets import PairViewer

viewer = PairViewer(model, scores, theta=scorer.theta, annotations=case.relations, backend=BACKEND)
state = viewer.state.set_mode("annotate").adopt_edges()
for i, j in false_pos + false_neg:
    state.toggle_relation(i, j)
print(state.summary_text())
display(viewer)

# %% [markdown]
# ## 5 · Save in the MidSurf format and read it back
# `write_edited_copy` writes a one-model dataset (STEP copied, relations replaced,
# metadata kept, `split.json`); `save_annotations` writes a relations file on its own,
# here 1-based for tools that count from one.

# %%
from midsurf_lib.compose import groups_equal
from midsurf_lib.teaching.lessons import write_edited_copy

edited_root = write_edited_copy(WORK / "edited", sample, sorted(state.annotations))
reread = Dataset(edited_root).sample(case.name)
one_based = state.save_annotations(WORK / f"{case.name}_1based.txt", one_based=True)
print(f"wrote {edited_root}: {sorted(p.name for p in edited_root.iterdir())}")
print(f"re-read {len(reread.relations)} relations; equals the labels: {groups_equal(reread.reference(), sample.reference())}")

# %% [markdown]
# ## 6 · Real parts: the failures a synthetic score hides
# Everything above ranks *generated* parts, where a scorer can look perfect by learning
# the generator. `data/realbench` holds 128 real parts from 17 public sources, labelled by
# a gauge-aware ray labeller plus an audit (`docs/real_benchmark.md`), and split by
# **source repository**, so its test split is CAD nobody here tuned on. The stored table
# below was made by the command in its caption (`figures/tables/real_test.md`); we read
# it, list the test parts where the scorer trained on synthetic parts only failed, and
# look at one of them with both scorers.
#
# Most of the shipped scorer's extra pairs on these parts are faces that face each other
# across material but are thicker than they are wide (ledges around cut-outs, rib tops
# against the plate below, blocks): nothing in its inputs compares a pair's distance
# with the size of its faces (`benchmarks/real_false_pairs.py` counts them).

# %%
from midsurf_lib.metrics import markdown_table
from midsurf_lib.realbench.lesson import regressions, stored_model_rows, stored_rows

real_rows = stored_rows("real_test")
print(markdown_table(real_rows, ["method", "precision", "recall", "f1", "completion_all"]))
real_models = stored_model_rows("real_test")
BEFORE = next(r["method"] for r in real_rows if "synth-2 only" in r["method"])
AFTER = next(r["method"] for r in real_rows if r["method"].startswith("MidSurfNet, shipped"))
real_cases = regressions(real_models, BEFORE, AFTER)
print(f"\nworst real test parts for '{BEFORE}', and the shipped scorer on the same parts:")
for a, b in real_cases[:N_WORST]:
    print(f"  {a['name'][:44]:44s} {a['n_faces']:4d} faces | before F1 {a['f1']:.3f}, groups {a['groups_pred']:3d} of "
          f"{a['groups_ref']:3d} | after F1 {b['f1']:.3f}, groups {b['groups_pred']:3d}, completed {bool(b['completed'])}")

# %% [markdown]
# The geometry is not in the repository (the parts keep their own licences and live in
# `../shared`); without it the next cell only says so. With it, it draws the smallest of
# the five worst parts: labels, then the synthetic-only scorer, then the shipped one.

# %%
from midsurf_lib.dataset import Dataset
from midsurf_lib.pipeline import load_scorer, pair_model
from midsurf_lib.realbench.lesson import real_benchmark_dir
from midsurf_lib.teaching.examples import real_parts

real_case = min(real_cases[:N_WORST], key=lambda ab: ab[0]["n_faces"])[0]["name"] if real_cases else None
real_views = {}
if real_case and real_parts():
    real_sample = Dataset(real_benchmark_dir()).sample(real_case)
    real_model = real_sample.load_model()
    synth_only = load_scorer(real_benchmark_dir().parents[1] / "midsurf_lib" / "weights" / "midsurfnet_synth2.pt")
    real_views["labels"] = render_image(real_model, real_sample.reference(), window_size=(320, 260))
    for label, sc in (("synth-2 scorer", synth_only), ("shipped scorer", load_scorer())):
        comp = pair_model(real_model, sc).composition
        real_views[f"{label}: {len(comp.groups)} groups"] = render_image(real_model, comp, window_size=(320, 260))
    display(Image(figure_png(grouping_panel(real_views, title=real_case))))
else:
    print("../shared/realdata is absent: the real parts cannot be drawn here (the table above still holds).")

# %% [markdown]
# ### What the real-part variant still gets wrong
# The real-part variant `midsurfnet_real.pt` is the best learned scorer on this split.
# It uses the geometry stream only (not the paper's architecture) and reads three more
# things: the pair distance over the face widths and over the smooth-patch widths, and
# the ray gauge, the length of the rays that cross the material from one face to the
# other. Even so, most variable-thickness test parts are still not group-exact.
#
# Keep in mind what the labels are: the output of a ray-gauge labeller whose rule is
# "enough opposing coverage, and thinner than wide" (since `ray-gauge-3` the coverage
# of a face is summed over its partners of one thickness). So every error below is a
# disagreement with that rule. Many of them sit close to the rule's limit
# (`benchmarks/label_margin_probe.py`).
#
# The variant's per-part rows are in `figures/tables/real_test_aspect_models.csv`, with
# the command in `figures/tables/real_test_aspect.md`. They show that a few parts hold
# most of the errors. The missed pairs are walls pieced from strips or sliver faces,
# scored just under the threshold. The false pairs are strips and small fillets next to
# a skin.

# %%
variant_models = stored_model_rows("real_test_aspect")
VARIANT = next((r["method"] for r in variant_models if r["method"].startswith("midsurfnet_real (")), None)
variant_rows = sorted((r for r in variant_models if r["method"] == VARIANT), key=lambda r: -(r["fp"] + r["fn"]))
n_fp, n_fn = sum(r["fp"] for r in variant_rows), sum(r["fn"] for r in variant_rows)
print(f"{VARIANT}: {n_fp} false and {n_fn} missed pairs over {len(variant_rows)} test parts, "
      f"{sum(r['completed'] for r in variant_rows)} parts exact")
for r in variant_rows[:N_WORST]:
    print(f"  {r['name'][:44]:44s} {r['kind']:10s} {r['relations']:3d} labelled pairs | false {r['fp']:3d}, missed {r['fn']:3d}")
near = [r for r in variant_rows if not r["completed"] and r["fp"] + r["fn"] <= 3]
print(f"{len(near)} incomplete parts are off by at most 3 pairs: {', '.join(r['name'] for r in near)}")

# %% [markdown]
# ## 7 · Two label conventions
# A score is agreement with a label set, and the two benchmarks here were labelled two
# ways: synthetic parts from the generator's construction tags (only the walls it built
# count), real parts by the ray labeller (any face pair that is thin against its width).
# Run on the same 236 synthetic test parts, the two agree only to pair F1 0.893
# (`benchmarks/label_convention_probe.py`, labeller `ray-gauge-3`). The renders below,
# made with `ray-gauge-2` by
# `benchmarks/render_label_sets.py --diff`, show per part the relations both give, those
# only the labeller gives and those only the generator gives. Which reading would a shell
# model need: the slats between vent slots paired across (labeller), or left to the wall?
# An egg-crate panel's cell walls (generator), or its top and bottom (labeller)?

# %%
from midsurf_lib.paths import REPO

convention_figures = sorted((REPO / "figures" / "label_convention").glob("*.png"))
for fig_path in convention_figures:
    display(Image(filename=str(fig_path), width=720))

# %% [markdown]
# ## Results

# %%
assert len(worst) == min(N_WORST, len(records)) and worst[0].prf.f1 <= max(r.prf.f1 for r in records)
assert not worst[0].completed or all(r.completed for r in records)
assert set(false_pos).isdisjoint(labelled) and set(false_neg) <= labelled
assert set(evidence) == {"criteria", "shape", "eta", "route"}
assert state.annotations == labelled and state.mode == "annotate"
assert {tuple(map(int, r)) for r in reread.relations} == labelled
assert groups_equal(reread.reference(), sample.reference()) and one_based.exists()
assert real_rows and {BEFORE, AFTER} <= {r["method"] for r in real_rows} and real_cases
assert not real_parts() or len(real_views) == 3
assert len(convention_figures) >= 2
assert VARIANT and len(variant_rows) == len({r["name"] for r in variant_rows}) and n_fp + n_fn > 0
print("all results present")

# %% [markdown]
# ## What to try next
# * Open the second-worst part (`worst[1]`): are its mistakes of the same kind?
# * Instead of fixing every mistake, toggle only the false positives off: which groups
#   appear, and is the part completed?
# * Lower `theta` until a non-bipartite component appears on the worst part; which pair
#   closes the odd cycle?
# * Label a real part from `../shared/realdata` with the viewer and save it next to the
#   samples with `write_edited_copy`.
# * Pick one part of section 7 and decide, face by face, which convention you would
#   teach; then count how many relations of `data/realbench` follow the other one
#   (`benchmarks/slat_pairs.py` counts the slats).
