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
# # 04 · The scorer and its training
#
# **What you will learn.**
#
# * how MidSurfNet turns the arrays of notebook 03 into one logit per face pair: a
#   **geometry stream** (criteria baseline `b_ij` plus a bounded shape correction
#   `r_ij`), an **attributed-topology stream** (a 3-layer GNN makes 96-d face tokens; a
#   pair reads its endpoints, its route context and `eta_ij`) and a **pair-conditioned
#   gate** `omega_ij` that mixes them, `s_ij = g_ij + omega_ij (u_ij - g_ij)`;
# * the **balanced loss**: positives and negatives weigh half each, whatever their
#   counts, summed over the fused, geometry, topology and shape logits (weights
#   1 / 0.5 / 0.5 / 0.25);
# * how training selects its checkpoint and its operating threshold `theta` on the
#   validation split (exact, tie-aware F1 sweep), and how to read the learning curves.
#
# In fast mode the model trains for a few epochs on the dozen parts of `data/samples`:
# enough to see every piece move, not a result. `midsurf train` runs the paper's
# 100-epoch protocol on the full benchmark.

# %% tags=["parameters"]
# needs: samples, midsurf_lib.train.fit
from midsurf_lib.features import FeatureConfig
from midsurf_lib.scorer import ScorerConfig
from midsurf_lib.train import TrainConfig
from midsurf_lib.viz import configure_backend, fast_mode
from midsurf_lib.teaching.examples import samples_dir

FAST = fast_mode()
BACKEND = configure_backend()
ROOT = samples_dir()
FEATURES = FeatureConfig(rays_per_face=64 if FAST else 512)
SCORER = ScorerConfig()  # the full model (node_attr_dim 22, 96-d tokens, 3 GNN layers)
TRAIN = TrainConfig(epochs=2 if FAST else 100, progress=not FAST)  # AdamW 3e-4, cosine, clip 1, seed 1003

# %% [markdown]
# ## 1 · Features for every split
# `load_items` computes (or reads from a cache keyed by the STEP content hash and the
# feature config) the `PairFeatures` of each model of one split, with its labels and
# kind. The cache here is a temporary folder.

# %%
import numpy as np

from midsurf_lib.evaluation import load_items
from midsurf_lib.teaching.lessons import scratch_dir

WORK = scratch_dir("midsurf_04_")
items = {split: load_items(ROOT, split, WORK / "cache", FEATURES) for split in ("train", "val", "test")}
data = {split: [(it.features, it.relations) for it in its] for split, its in items.items()}
print({split: len(its) for split, its in items.items()}, "models;",
      sum(it.features.n_pairs for it in items["train"]), "training pairs")

# %% [markdown]
# ## 2 · The network, stream by stream
# Parameters per sub-network: `crit_mlp`, `shape_mlp` and `cond_mlp` form the geometry
# stream; `node_encoder`, `layers` (the GNN) and `topo_mlp` the topology stream;
# `gate_mlp` is the 6 -> 16 -> 1 gate.

# %%
from midsurf_lib.scorer import MidSurfNet, as_input

net = MidSurfNet(SCORER)
sizes = {name: sum(p.numel() for p in m.parameters()) for name, m in net.named_children()}
print(sizes, f"total {sum(sizes.values())}")
print(f"topo-pair feature z_ij: {SCORER.topo_pair_dim} numbers; gate input: {SCORER.gate_in_dim}")

# %% [markdown]
# One forward pass of the *untrained* network on a training part. Every intermediate is
# returned (`ScorerOutput`): the gate starts nearly closed (`omega ~ sigmoid(-3) = 0.047`),
# so at first the fused logit is essentially the geometry logit; the shape correction
# starts at (or near) zero and can never exceed `|r| < 1`.

# %%
features0, relations0 = data["train"][0]
out = net(as_input(features0))
omega0 = out.omega.detach().numpy()
r0 = out.r.detach().numpy()
print(f"{features0.name}: {len(out.s)} pair logits; omega mean {omega0.mean():.3f}; |r| max {abs(r0).max():.3f}")

# %% [markdown]
# ## 3 · The balanced loss
# A part has far more unrelated pairs than support relations. `balanced_loss` averages
# the positives and the negatives separately and weighs each half by 1/2, so all-zero
# logits cost `log 2` whatever the imbalance. `total_loss` adds the four terms.

# %%
from midsurf_lib.metrics import pair_labels
from midsurf_lib.train import balanced_loss, total_loss

y0 = out.s.new_tensor(pair_labels(relations0, features0.n_faces)).bool()
zero_loss = float(balanced_loss(out.s.detach() * 0.0, y0))
loss0, parts0 = total_loss(out, y0, TRAIN.loss_weights)
print(f"positives {int(y0.sum())} of {len(y0)}; loss of zero logits {zero_loss:.4f} (log 2 = {np.log(2):.4f})")
print("untrained loss terms:", {k: round(v, 4) for k, v in parts0.items()}, f"total {float(loss0.detach()):.4f}")

# %% [markdown]
# ## 4 · Train
# `fit` runs one model per optimisation step, validates after every epoch, and keeps the
# checkpoint with the best validation macro AP (then F1, then precision). It writes
# `log.csv`, `best.pt` and a resumable `resume.pt` to `out_dir`.

# %%
from midsurf_lib.train import fit

result = fit(data["train"], data["val"], SCORER, TRAIN, out_dir=WORK / "run")
print(f"{result.epochs_run} epochs; selected epoch {result.best['epoch']}: val AP {result.best['ap']:.3f}, "
      f"F1 {result.best['f1']:.3f} at theta {result.theta:.3f}")

# %% [markdown]
# ## 5 · Learning curves
# Left: the four loss terms per epoch (log scale). Right: validation AP, F1, precision and
# recall; the dashed line marks the selected checkpoint. With a handful of parts and
# epochs the curves are short and noisy; run the paper's 100 epochs to see them settle.

# %%
from IPython.display import Image

from midsurf_lib.viz.figures import figure_png, learning_curves, read_log_csv

log = read_log_csv(WORK / "run" / "log.csv")
Image(figure_png(learning_curves(log, metrics=["val_ap", "val_f1", "val_precision", "val_recall"],
                                 title=f"MidSurfNet on data/samples ({TRAIN.epochs} epochs)")))

# %% [markdown]
# ## 6 · The threshold sweep
# The operating threshold is chosen once, on validation pairs pooled over all validation
# models: the cut with the highest F1 (ties to higher precision), over the distinct
# score values, so tied pairs always fall on the same side. The same `theta` is then
# used on every test part. (After a few epochs the scores still crowd around 0.5, so the
# curves change abruptly there; the sweep finds the cut all the same.)

# %%
from midsurf_lib.metrics import best_threshold
from midsurf_lib.scorer import predict
from midsurf_lib.viz.figures import threshold_sweep

val_p = np.concatenate([predict(result.model, f, result.theta)[0][np.triu_indices(f.n_faces, 1)] for f, _ in data["val"]])
val_y = np.concatenate([pair_labels(r, f.n_faces) for f, r in data["val"]])
chosen = best_threshold(val_p, val_y)
grid = np.unique(np.r_[0.0, val_p, 1.0])  # every distinct score is a candidate cut
sweep = np.array([[(val_y & (val_p >= t)).sum() / max((val_p >= t).sum(), 1), (val_y & (val_p >= t)).sum() / val_y.sum()]
                  for t in grid])
Image(figure_png(threshold_sweep(grid, sweep[:, 0], sweep[:, 1], selected=chosen.theta, title="validation pairs")))

# %% [markdown]
# ## 7 · On the test parts
# Pair metrics pooled over the test models at the validation threshold, and whether
# each part's composed groups equal its reference groups (completion).

# %%
from midsurf_lib.metrics import summarize
from midsurf_lib.teaching.lessons import scorer_records

records = scorer_records(items["test"], result, result.theta)
test_summary = summarize(records)
print(f"test: P {test_summary['precision']:.3f}  R {test_summary['recall']:.3f}  F1 {test_summary['f1']:.3f}  "
      f"macro AP {test_summary['macro_ap']:.3f}")
for r in records:
    print(f"  {r.name} ({r.kind}, {r.n_faces} faces): F1 {r.prf.f1:.3f}, completed {r.completed}")

# %% [markdown]
# ## Results

# %%
assert set(sizes) == {"crit_mlp", "shape_mlp", "cond_mlp", "node_encoder", "layers", "topo_mlp", "gate_mlp"}
assert SCORER.topo_pair_dim == 484 and SCORER.gate_in_dim == 6
assert abs(omega0.mean() - 1 / (1 + np.exp(3.0))) < 0.05 and abs(r0).max() < 1.0
assert abs(zero_loss - np.log(2)) < 1e-6
assert len(log["epoch"]) == TRAIN.epochs and np.all(np.isfinite(log["loss"]))
assert abs(chosen.theta - result.theta) < 1e-9 and 0.0 <= chosen.f1 <= 1.0
assert test_summary["models"] == len(items["test"]) and 0.0 <= test_summary["f1"] <= 1.0
print("all results present")

# %% [markdown]
# ## What to try next
# * Train longer (`TrainConfig(epochs=30)`): when does validation AP stop improving?
# * Set `loss_weights=(1, 0, 0, 0)`: only the fused logit is supervised. Does the gate
#   still learn to open?
# * Plot `out.omega` of the trained model against the criteria of notebook 03: which
#   pairs lean on topology?
# * Notebook 07 switches parts of the network off (the paper's ablations).
