"""Learned baselines that replace only the face-pair scorer (paper Sec. 6.4.2).

Every baseline shares MidSurfNet's protocol: the complete unordered-pair domain, the
per-model balanced class weighting, an operating threshold chosen by the exact
tie-aware sweep on validation, and (for the neural ones) AdamW with the paper's settings
and checkpoints ranked by validation macro AP, then F1, then precision.

* :class:`XGBoostBaseline`: gradient-boosted trees on the concatenated handcrafted pair
  evidence ``[c_ij, x_ij, eta_ij]`` (18 columns), each row weighted so that both classes
  of every model carry equal total weight (the balanced loss of the paper, as weights).
* :class:`MLPBaseline`: a plain MLP on the same 18 columns trained with the balanced loss.
* :class:`UVNetPairBaseline`: a general-purpose B-Rep face encoder in the style of
  UV-Net (a 2-D CNN over each face's 10x10 UV grid of points, normals and trimming mask,
  then graph convolution over the face-adjacency graph) with the symmetric pair head
  ``[e_i + e_j, |e_i - e_j|, e_i * e_j]``. The paper used the B-Rep Transformer, whose
  code is not public; this is *not* that model, and is named for what it is.

Each fitted baseline exposes ``score(features) -> P [N, N]`` (symmetric, zero diagonal)
and ``theta``, so :class:`midsurf_lib.pipeline.Scorer` can wrap it.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from typing import Callable, Sequence

import numpy as np
import torch
from torch import nn

from midsurf_lib.errors import MidSurfError
from midsurf_lib.features.bundle import CRITERIA_NAMES, ETA_NAMES, SHAPE_NAMES, PairFeatures, pair_index
from midsurf_lib.metrics import average_precision, balanced_weights, best_threshold, pair_labels
from midsurf_lib.train import TrainConfig, balanced_loss

__all__ = [
    "handcrafted",
    "HANDCRAFTED_NAMES",
    "LearnedConfig",
    "XGBoostConfig",
    "XGBoostBaseline",
    "MLPBaseline",
    "UVNetPairBaseline",
    "uv_face_grids",
    "cached_uv_grids",
    "selection_metrics",
]

def handcrafted(features: PairFeatures) -> np.ndarray:
    """The concatenated handcrafted pair evidence ``[c, x, eta]``, float32 ``[P, 18]``."""
    return np.concatenate([features.criteria, features.shape, features.eta], axis=1).astype(np.float32)


#: Column names of :func:`handcrafted`.
HANDCRAFTED_NAMES = tuple(CRITERIA_NAMES) + tuple(SHAPE_NAMES) + tuple(ETA_NAMES)


def _to_matrix(n: int, p: np.ndarray) -> np.ndarray:
    mat = np.zeros((n, n), dtype=np.float64)
    iu = np.triu_indices(n, 1)
    mat[iu] = p
    mat.T[iu] = p
    return mat


def _sigmoid(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    return np.where(x >= 0, 1.0 / (1.0 + np.exp(-np.abs(x))), np.exp(-np.abs(x)) / (1.0 + np.exp(-np.abs(x))))


def selection_metrics(probs: Sequence[np.ndarray], labels: Sequence[np.ndarray]) -> dict:
    """Checkpoint-selection metrics: macro AP, then F1 / precision / recall at the swept theta."""
    aps = [average_precision(p, y) for p, y in zip(probs, labels)]
    used = [a for a in aps if not np.isnan(a)]
    th = best_threshold(np.concatenate(probs), np.concatenate(labels))
    return {
        "ap": float(np.mean(used)) if used else float("nan"),
        "f1": th.f1,
        "precision": th.precision,
        "recall": th.recall,
        "theta": th.theta,
    }


def _rank(m: dict) -> tuple:
    return tuple(-np.inf if np.isnan(m[k]) else m[k] for k in ("ap", "f1", "precision"))


def _check_items(items, what):
    out = []
    for k, item in enumerate(items):
        if not isinstance(item, (tuple, list)) or len(item) != 2 or not isinstance(item[0], PairFeatures):
            raise MidSurfError(f"{what}[{k}]: expected (PairFeatures, relations)")
        out.append((item[0], pair_labels(item[1], item[0].n_faces)))
    return out


# ---------------------------------------------------------------------------- XGBoost


@dataclass(frozen=True)
class XGBoostConfig:
    """Gradient-boosted trees (``hist``) on the 18 handcrafted columns."""

    n_estimators: int = 300
    max_depth: int = 6
    learning_rate: float = 0.1
    subsample: float = 0.8
    colsample_bytree: float = 1.0
    n_jobs: int = 2
    seed: int = 1003

    def booster_params(self) -> dict:
        """The ``xgboost.train`` parameters of this config (binary logistic, ``hist``)."""
        return {
            "objective": "binary:logistic",
            "eval_metric": "logloss",
            "tree_method": "hist",
            "max_depth": self.max_depth,
            "eta": self.learning_rate,
            "subsample": self.subsample,
            "colsample_bytree": self.colsample_bytree,
            "nthread": self.n_jobs,
            "seed": self.seed,
        }


@dataclass
class XGBoostBaseline:
    """XGBoost on ``[c, x, eta]``; per-model balanced sample weights; theta on validation.

    ``design`` maps a bundle to its pair columns ``[P, D]`` (default :func:`handcrafted`,
    named :data:`HANDCRAFTED_NAMES`); probes that try other pair inputs pass their own
    function (``feature_names`` then ``None`` or their ``D`` names).
    """

    config: XGBoostConfig = field(default_factory=XGBoostConfig)
    theta: float = 0.5
    val_metrics: dict = field(default_factory=dict)
    fit_seconds: float = 0.0
    booster: object = None
    name: str = "XGBoost (handcrafted features)"
    design: Callable = handcrafted
    feature_names: tuple | None = HANDCRAFTED_NAMES

    def _matrix(self, x: np.ndarray, **kw):
        import xgboost as xgb

        names = list(self.feature_names) if self.feature_names is not None else None
        return xgb.DMatrix(x, feature_names=names, **kw)

    def fit(self, train: Sequence, val: Sequence) -> "XGBoostBaseline":
        import xgboost as xgb

        t0 = time.perf_counter()
        tr = _check_items(train, "train")
        X = np.concatenate([self.design(f) for f, _ in tr])
        y = np.concatenate([lab for _, lab in tr]).astype(np.float32)
        w = np.concatenate([balanced_weights(lab) for _, lab in tr])
        c = self.config
        dtrain = self._matrix(X, label=y, weight=w * len(tr))
        self.booster = xgb.train(c.booster_params(), dtrain, num_boost_round=c.n_estimators)
        va = _check_items(val, "val")
        probs = [self._probs(f) for f, _ in va]
        self.val_metrics = selection_metrics(probs, [lab for _, lab in va])
        self.theta = self.val_metrics["theta"]
        self.fit_seconds = time.perf_counter() - t0
        return self

    def _probs(self, features: PairFeatures) -> np.ndarray:
        if self.booster is None:
            raise MidSurfError("XGBoostBaseline is not fitted")
        if features.n_pairs == 0:
            return np.zeros(0)
        return self.booster.predict(self._matrix(self.design(features))).astype(np.float64)

    def score(self, features: PairFeatures) -> np.ndarray:
        return _to_matrix(features.n_faces, self._probs(features))


# ------------------------------------------------------------------ neural baselines


@dataclass(frozen=True)
class LearnedConfig:
    """Training settings shared by the neural baselines (the paper's optimiser).

    The optimiser defaults are MidSurfNet's (:class:`midsurf_lib.train.TrainConfig`).
    """

    epochs: int = TrainConfig.epochs
    lr: float = TrainConfig.lr
    betas: tuple = TrainConfig.betas
    eps: float = TrainConfig.eps
    weight_decay: float = TrainConfig.weight_decay
    lr_min: float = TrainConfig.lr_min
    clip: float = TrainConfig.clip
    seed: int = TrainConfig.seed
    hidden: tuple = (128, 128)


class _PairMLP(nn.Module):
    def __init__(self, in_dim: int, hidden: Sequence[int]):
        super().__init__()
        layers, d = [], in_dim
        for h in hidden:
            layers += [nn.Linear(d, h), nn.SiLU()]
            d = h
        layers.append(nn.Linear(d, 1))
        self.net = nn.Sequential(*layers)

    def forward(self, x):
        return self.net(x).squeeze(-1)


def _fit_into(baseline, net: nn.Module, train_items, val_items, t0: float):
    """Train ``net`` with :func:`_fit_neural` and record the outcome on ``baseline``."""
    baseline.net = net
    baseline.val_metrics, baseline.history = _fit_neural(net, net, train_items, val_items, baseline.config)
    baseline.theta = baseline.val_metrics["theta"]
    baseline.fit_seconds = time.perf_counter() - t0
    return baseline


def _fit_neural(net: nn.Module, logits_fn, train_items, val_items, cfg: LearnedConfig):
    """One model per step, balanced loss, AdamW + cosine, clipping, (AP, F1, P) selection."""
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, betas=cfg.betas, eps=cfg.eps, weight_decay=cfg.weight_decay)
    steps = max(1, cfg.epochs * len(train_items))
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=steps, eta_min=cfg.lr_min)
    rng = np.random.default_rng(cfg.seed)
    best, best_state, history = None, None, []
    for epoch in range(cfg.epochs):
        net.train()
        total = 0.0
        for k in rng.permutation(len(train_items)):
            item, lab = train_items[k]
            if len(lab) == 0:
                continue
            loss = balanced_loss(logits_fn(item), torch.as_tensor(lab))
            opt.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(net.parameters(), cfg.clip)
            opt.step()
            sched.step()
            total += float(loss.detach())
        net.eval()
        with torch.no_grad():
            probs = [_sigmoid(logits_fn(item).double().numpy()) for item, _ in val_items]
        m = selection_metrics(probs, [lab for _, lab in val_items])
        m.update(epoch=epoch + 1, loss=total / max(1, len(train_items)))
        history.append(m)
        if best is None or _rank(m) > _rank(best):
            best = m
            best_state = {k: v.detach().clone() for k, v in net.state_dict().items()}
    net.load_state_dict(best_state)
    net.eval()
    return best, history


@dataclass
class _NeuralBaseline:
    """State shared by the neural baselines: config, selected theta, record of the fit."""

    config: LearnedConfig = field(default_factory=LearnedConfig)
    theta: float = 0.5
    val_metrics: dict = field(default_factory=dict)
    history: list = field(default_factory=list)
    fit_seconds: float = 0.0
    net: nn.Module = None


@dataclass
class MLPBaseline(_NeuralBaseline):
    """A plain MLP on ``[c, x, eta]`` trained with the balanced pair loss."""

    name: str = "MLP (handcrafted features)"

    def fit(self, train: Sequence, val: Sequence) -> "MLPBaseline":
        t0 = time.perf_counter()
        torch.manual_seed(self.config.seed)
        net = _PairMLP(len(HANDCRAFTED_NAMES), self.config.hidden)
        tr = [(torch.from_numpy(handcrafted(f)), lab) for f, lab in _check_items(train, "train")]
        va = [(torch.from_numpy(handcrafted(f)), lab) for f, lab in _check_items(val, "val")]
        return _fit_into(self, net, tr, va, t0)

    def score(self, features: PairFeatures) -> np.ndarray:
        if self.net is None:
            raise MidSurfError("MLPBaseline is not fitted")
        with torch.no_grad():
            s = self.net(torch.from_numpy(handcrafted(features))).double().numpy()
        return _to_matrix(features.n_faces, _sigmoid(s))


# ------------------------------------------------------------- UV-Net-style encoder

#: Channels of the per-face UV grid fed to the CNN: points (centred, / L), normals, mask.
UV_CHANNELS = ("x", "y", "z", "nx", "ny", "nz", "inside")


def uv_face_grids(model) -> np.ndarray:
    """Per-face UV-grid input ``[N, 7, G, G]`` float32 from a :class:`~midsurf_lib.brep.Model`.

    Points are centred on the model's bounding-box centre and divided by ``L``, so the
    input is translation- and scale-normalised (as UV-Net normalises solids).
    """
    centre = model.bounds.mean(axis=0)
    pts = (model.uv_points - centre) / model.diag
    mask = model.uv_mask[..., None].astype(np.float64)
    grid = np.concatenate([pts * mask, model.uv_normals * mask, mask], axis=-1)
    return np.ascontiguousarray(grid.transpose(0, 3, 1, 2), dtype=np.float32)


def cached_uv_grids(step_path, cache_dir, load_model=None) -> np.ndarray:
    """:func:`uv_face_grids` of a STEP file, cached as ``cache_dir/uv/HASH.npy``.

    The key is the file's content hash, so a renamed or copied file hits the cache and
    an edited one does not. ``load_model()`` (optional) returns the already loaded
    :class:`~midsurf_lib.brep.Model`; by default the file is loaded here. The entry is
    written atomically (temporary file, then rename).
    """
    import io
    from pathlib import Path

    from midsurf_lib.brep import file_hash, load_step
    from midsurf_lib.io import write_bytes

    path = Path(cache_dir) / "uv" / f"{file_hash(step_path)[:16]}.npy"
    if path.exists():
        return np.load(path, allow_pickle=False)
    grids = uv_face_grids(load_model() if load_model else load_step(step_path))
    buf = io.BytesIO()
    np.save(buf, grids, allow_pickle=False)
    write_bytes(path, buf.getvalue())
    return grids


class _UVNetEncoder(nn.Module):
    """UV-grid CNN per face + 2 graph convolutions over the face-adjacency graph."""

    def __init__(self, emb: int = 64):
        super().__init__()
        from torch_geometric.nn import SAGEConv

        c = len(UV_CHANNELS)
        self.cnn = nn.Sequential(
            nn.Conv2d(c, 32, 3, padding=1), nn.BatchNorm2d(32), nn.SiLU(),
            nn.Conv2d(32, 64, 3, padding=1), nn.BatchNorm2d(64), nn.SiLU(),
            nn.Conv2d(64, emb, 3, padding=1), nn.BatchNorm2d(emb), nn.SiLU(),
            nn.AdaptiveMaxPool2d(1),
        )  # fmt: skip
        self.gnn1 = SAGEConv(emb, emb)
        self.gnn2 = SAGEConv(emb, emb)
        self.act = nn.SiLU()
        self.head = nn.Sequential(nn.Linear(3 * emb, 128), nn.SiLU(), nn.Linear(128, 64), nn.SiLU(), nn.Linear(64, 1))

    def forward(self, item):
        grids, edge_index, pairs = item
        h = self.cnn(grids).flatten(1)
        if edge_index.numel():
            h = h + self.act(self.gnn1(h, edge_index))
            h = h + self.act(self.gnn2(h, edge_index))
        ei, ej = h[pairs[:, 0]], h[pairs[:, 1]]
        return self.head(torch.cat([ei + ej, (ei - ej).abs(), ei * ej], dim=1)).squeeze(-1)


@dataclass
class UVNetPairBaseline(_NeuralBaseline):
    """UV-Net-style face encoder + symmetric pair head, trained end to end.

    ``fit`` takes ``(PairFeatures, relations)`` items like the other baselines plus the
    matching per-face UV grids (:func:`uv_face_grids`), one ``[N, 7, G, G]`` array per item.
    """

    name: str = "UV-Net-style encoder + pair head"

    @staticmethod
    def _item(features: PairFeatures, grids: np.ndarray):
        if grids.shape[0] != features.n_faces:
            raise MidSurfError(f"{features.name}: {grids.shape[0]} UV grids for {features.n_faces} faces")
        return (
            torch.from_numpy(np.asarray(grids, dtype=np.float32)),
            torch.as_tensor(features.edge_index, dtype=torch.long),
            torch.as_tensor(pair_index(features.n_faces)),
        )

    def fit(self, train: Sequence, val: Sequence, train_grids: Sequence, val_grids: Sequence) -> "UVNetPairBaseline":
        t0 = time.perf_counter()
        torch.manual_seed(self.config.seed)
        net = _UVNetEncoder()
        tr = [(self._item(f, g), lab) for (f, lab), g in zip(_check_items(train, "train"), train_grids)]
        va = [(self._item(f, g), lab) for (f, lab), g in zip(_check_items(val, "val"), val_grids)]
        return _fit_into(self, net, tr, va, t0)

    def score(self, features: PairFeatures, grids: np.ndarray) -> np.ndarray:
        if self.net is None:
            raise MidSurfError("UVNetPairBaseline is not fitted")
        with torch.no_grad():
            s = self.net(self._item(features, grids)).double().numpy()
        return _to_matrix(features.n_faces, _sigmoid(s))


def config_dict(obj) -> dict:
    """JSON-friendly config of a baseline (for tables and logs)."""
    return asdict(obj.config)
