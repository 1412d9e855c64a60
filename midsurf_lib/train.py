r"""Training protocol of MidSurfNet (paper Sec. 4.5).

Loss (per model, all unordered pairs, no subsampling)
    .. math::

        \ell_\mathrm{bal}(x;\mathcal J) = \frac{1}{2|\mathcal J_+|}\sum_{\mathcal J_+}
        \operatorname{softplus}(-x) + \frac{1}{2|\mathcal J_-|}\sum_{\mathcal J_-}
        \operatorname{softplus}(x),

    the mean over the one class present when the other is empty, 0 for an empty domain;

    .. math::

        \mathcal L = \ell_\mathrm{bal}(s;\mathcal I) + 0.5\,\ell_\mathrm{bal}(\hat g;\mathcal I)
        + 0.5\,\ell_\mathrm{bal}(u;\mathcal I) + 0.25\,\ell_\mathrm{bal}(a;\mathcal I_\mathrm{sh}),
        \qquad \mathcal I_\mathrm{sh} = \{v_{ij} = 1\}.

    Terms whose logit an ablation removes are dropped (single-stream variants keep
    :math:`s` and their own stream's term).

Optimisation
    AdamW (lr 3e-4, betas (0.9, 0.95), eps 1e-10, weight decay 1e-4 on all parameters),
    cosine annealing to 1e-6 over all optimisation steps (stepped once per model, the
    paper leaves per-step vs per-epoch open), gradient-norm clipping at 1.0, 100 epochs,
    seed 1003, one model per step. The model order of epoch ``e`` is the permutation
    drawn from ``numpy.random.default_rng([seed, e])``, so a resumed run replays exactly
    the same order.

Checkpoint selection
    After every ``eval_every`` epochs (and after the last) all validation pairs are
    scored, :func:`~midsurf_lib.metrics.best_threshold` selects :math:`\theta` on the
    pooled float64 probabilities, and the checkpoint is ranked by the tuple
    (macro AP, F1, precision), lexicographically; a later checkpoint must be strictly
    better to replace the best.

Files in ``out_dir``
    ``resume.pt`` (atomic, every epoch; ``weights_only``-loadable), ``log.csv`` (one row
    per epoch), ``best.pt`` / ``best.json`` (the shipped checkpoint,
    :mod:`midsurf_lib.checkpoint`). Restarting :func:`fit` with the same arguments
    continues after the last completed epoch and ends with the same weights, history
    and selection as an uninterrupted run.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from midsurf_lib.dataset import atomic_write_bytes, atomic_write_text
from midsurf_lib.errors import MidSurfError
from midsurf_lib.features.bundle import PairFeatures
from midsurf_lib.metrics import average_precision, best_threshold, pair_labels
from midsurf_lib.scorer import (TOPOLOGY_PARAMS, MidSurfNet, ScorerConfig, ScorerInput, ScorerOutput, as_input,
                                freeze_parameters, sigmoid64)  # fmt: skip
from midsurf_lib.training_data import load_mixture, load_split, parse_data_spec, synthetic_dataset, synthetic_model  # noqa: F401 (re-exported: the data side of training)

__all__ = [
    "TOPOLOGY_PARAMS",
    "LOG_COLUMNS",
    "TrainConfig",
    "TrainResult",
    "balanced_loss",
    "evaluate",
    "fit",
    "load_mixture",
    "load_split",
    "parse_data_spec",
    "model_records",
    "run_ablations",
    "synthetic_dataset",
    "synthetic_model",
    "total_loss",
]

LOG_COLUMNS = (
    "epoch", "loss", "loss_s", "loss_g", "loss_u", "loss_a", "lr",
    "val_ap", "val_f1", "val_precision", "val_recall", "theta", "is_best", "time_s",
)  # fmt: skip


@dataclass(frozen=True)
class TrainConfig:
    """Optimisation and selection settings (defaults: the paper's).

    Attributes
    ----------
    epochs, lr, betas, eps, weight_decay, lr_min, clip, seed
        As in Sec. 4.5.
    loss_weights : tuple
        Weights of the ``s``, ``g``, ``u`` and ``a`` terms.
    eval_every : int
        Validate every this many epochs (and after the last).
    deterministic : bool
        Call ``torch.use_deterministic_algorithms(True, warn_only=True)`` during fit.
    num_threads : int or None
        ``torch.set_num_threads`` during fit (None: leave as is).
    progress : bool
        Show a tqdm progress bar.
    freeze : tuple of str
        Parameter-name prefixes kept fixed (not optimised, no weight decay), e.g.
        :data:`TOPOLOGY_PARAMS` to fine-tune the geometry stream and the gate only. Every
        prefix must name at least one parameter.
    device : str
        Torch device of the model and inputs (``cpu``; ``cuda`` where available). Not part
        of the run identity: a run resumed on another device continues, but is bitwise
        identical only on the same device.
    """

    epochs: int = 100
    lr: float = 3e-4
    betas: tuple = (0.9, 0.95)
    eps: float = 1e-10
    weight_decay: float = 1e-4
    lr_min: float = 1e-6
    clip: float = 1.0
    seed: int = 1003
    loss_weights: tuple = (1.0, 0.5, 0.5, 0.25)
    eval_every: int = 1
    deterministic: bool = True
    num_threads: int | None = None
    progress: bool = True
    freeze: tuple = ()
    device: str = "cpu"

    def __post_init__(self):
        object.__setattr__(self, "betas", tuple(self.betas))
        object.__setattr__(self, "freeze", tuple(self.freeze))
        object.__setattr__(self, "loss_weights", tuple(self.loss_weights))
        if self.epochs < 1 or self.eval_every < 1:
            raise MidSurfError("TrainConfig: epochs and eval_every must be >= 1")
        if len(self.loss_weights) != 4:
            raise MidSurfError("TrainConfig: loss_weights needs four weights (s, g, u, a)")

    def run_key(self) -> dict:
        """Fields that define the run (a resume must match them)."""
        d = asdict(self)
        for k in ("progress", "num_threads", "device"):
            d.pop(k)
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items()}


# ------------------------------------------------------------------------------ loss


def balanced_loss(x: torch.Tensor, y: torch.Tensor, domain: torch.Tensor | None = None) -> torch.Tensor:
    """Balanced pair loss :math:`\\ell_\\mathrm{bal}` of one model.

    Parameters
    ----------
    x : float tensor [P]
        Logits.
    y : bool tensor [P]
        Labels.
    domain : bool tensor [P], optional
        Restrict to these pairs (:math:`\\mathcal J`); default all.

    Returns
    -------
    Scalar tensor: half the positive mean of ``softplus(-x)`` plus half the negative
    mean of ``softplus(x)``; the mean over the single present class; 0 (with a graph to
    ``x``) for an empty domain.
    """
    y = y.to(torch.bool)
    if domain is not None:
        domain = domain.to(torch.bool)
        x, y = x[domain], y[domain]
    pos, neg = y, ~y
    n_pos, n_neg = int(pos.sum()), int(neg.sum())
    if n_pos and n_neg:
        return 0.5 * F.softplus(-x[pos]).mean() + 0.5 * F.softplus(x[neg]).mean()
    if n_pos:
        return F.softplus(-x[pos]).mean()
    if n_neg:
        return F.softplus(x[neg]).mean()
    return x.sum() * 0.0


def total_loss(out: ScorerOutput, labels: torch.Tensor, weights=(1.0, 0.5, 0.5, 0.25)) -> tuple[torch.Tensor, dict]:
    """:math:`\\mathcal L_\\mathrm{total}` and its parts (floats; nan for absent terms)."""
    ws, wg, wu, wa = weights
    parts = {"loss_s": balanced_loss(out.s, labels)}
    loss = ws * parts["loss_s"]
    if out.g is not None:
        parts["loss_g"] = balanced_loss(out.g, labels)
        loss = loss + wg * parts["loss_g"]
    if out.u is not None:
        parts["loss_u"] = balanced_loss(out.u, labels)
        loss = loss + wu * parts["loss_u"]
    if out.a is not None:
        parts["loss_a"] = balanced_loss(out.a, labels, domain=out.v >= 0.5)
        loss = loss + wa * parts["loss_a"]
    floats = {k: float("nan") for k in ("loss_s", "loss_g", "loss_u", "loss_a")}
    floats.update({k: float(v.detach()) for k, v in parts.items()})
    return loss, floats


# ------------------------------------------------------------------------ evaluation


@dataclass
class _Item:
    name: str
    inp: ScorerInput
    labels: torch.Tensor  # bool [P]


def _prepare(items: Sequence, what: str) -> list[_Item]:
    out = []
    for k, item in enumerate(items):
        if not isinstance(item, (tuple, list)) or len(item) != 2:
            raise MidSurfError(f"{what}[{k}]: expected (PairFeatures, relations)")
        feats, rel = item
        inp = as_input(feats)
        lab = pair_labels(rel, inp.n_faces)
        out.append(_Item(inp.name, inp, torch.as_tensor(lab)))
    return out


@torch.no_grad()
def _scores(model: MidSurfNet, items: Sequence[_Item]) -> list[np.ndarray]:
    was = model.training
    model.eval()
    try:
        return [model(it.inp).s.double().cpu().numpy() for it in items]
    finally:
        model.train(was)


def evaluate(model: MidSurfNet, items: Sequence) -> dict:
    """Validation metrics of the checkpoint-selection rule.

    ``items`` are ``(PairFeatures, relations)`` pairs. Returns ``ap`` (macro per-model
    AP; models without positives skipped, counted in ``ap_skipped``), ``f1``,
    ``precision``, ``recall`` and ``theta`` of the exact tie-aware sweep over the
    pooled float64 probabilities.
    """
    prepared = items if items and isinstance(items[0], _Item) else _prepare(items, "items")
    return _evaluate(model, prepared)


def model_records(model: MidSurfNet, items: Sequence, theta: float, kinds: Sequence[str] | None = None) -> list:
    """Per-model :class:`~midsurf_lib.metrics.ModelRecord` s at a fixed threshold.

    ``items`` are ``(PairFeatures, relations)``; ``kinds`` the model kinds
    (``constant`` | ``variable`` | ``multi-wall``, e.g. ``Sample.meta.kind``; default
    ``variable``). Feed the result to :func:`~midsurf_lib.metrics.summarize` and
    :func:`~midsurf_lib.metrics.breakdown` for the test tables.
    """
    from midsurf_lib.metrics import model_record

    prepared = _prepare(items, "items")
    kinds = list(kinds) if kinds is not None else ["variable"] * len(prepared)
    if len(kinds) != len(prepared):
        raise MidSurfError(f"model_records: {len(kinds)} kinds for {len(prepared)} models")
    logits = _scores(model, prepared)
    return [
        model_record(it.name, kind, it.inp.n_faces, sigmoid64(s), rel, theta)
        for it, s, kind, (_, rel) in zip(prepared, logits, kinds, items)
    ]


def _evaluate(model: MidSurfNet, items: Sequence[_Item]) -> dict:
    if not items:
        return {"ap": float("nan"), "ap_skipped": 0, "f1": float("nan"), "precision": float("nan"),
                "recall": float("nan"), "theta": 0.5}  # fmt: skip
    logits = _scores(model, items)
    aps = [average_precision(s, it.labels.cpu().numpy()) for s, it in zip(logits, items)]
    used = [a for a in aps if not np.isnan(a)]
    probs = np.concatenate([sigmoid64(s) for s in logits])
    labels = np.concatenate([it.labels.cpu().numpy() for it in items])
    if probs.size == 0:
        th = None
    else:
        th = best_threshold(probs, labels)
    return {
        "ap": float(np.mean(used)) if used else float("nan"),
        "ap_skipped": len(aps) - len(used),
        "f1": th.f1 if th else float("nan"),
        "precision": th.precision if th else float("nan"),
        "recall": th.recall if th else float("nan"),
        "theta": th.theta if th else 0.5,
    }


def _rank_key(m: dict) -> tuple:
    return tuple(-np.inf if (m[k] is None or np.isnan(m[k])) else m[k] for k in ("ap", "f1", "precision"))


# ---------------------------------------------------------------------------- fitting


@dataclass
class TrainResult:
    """Outcome of :func:`fit`: the best model (eval mode) and the run's record."""

    model: MidSurfNet
    theta: float
    best: dict
    history: list
    out_dir: Path | None = None
    epochs_run: int = 0  # epochs trained in this call


def _fingerprint(cfg: TrainConfig, scfg: ScorerConfig, train: Sequence[_Item], val: Sequence[_Item]) -> str:
    return json.dumps(
        {
            "train": cfg.run_key(),
            "scorer": scfg.to_dict(),
            "train_models": [(it.name, it.inp.n_faces) for it in train],
            "val_models": [(it.name, it.inp.n_faces) for it in val],
        },
        sort_keys=True,
    )


def _write_log(path: Path, history: list) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=LOG_COLUMNS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for row in history:
        w.writerow({k: ("" if isinstance(v, float) and np.isnan(v) else v) for k, v in row.items()})
    atomic_write_text(path, buf.getvalue())


def _save_resume(path: Path, state: dict) -> None:
    buf = io.BytesIO()
    torch.save(state, buf)
    atomic_write_bytes(path, buf.getvalue())


def fit(
    train: Sequence,
    val: Sequence,
    scorer_config: ScorerConfig | None = None,
    config: TrainConfig = TrainConfig(),
    out_dir=None,
    resume: bool = True,
    max_epochs: int | None = None,
    command: str = "",
    init_state: dict | None = None,
) -> TrainResult:
    """Train MidSurfNet on in-memory models and select the best checkpoint.

    Parameters
    ----------
    train, val : sequence of (PairFeatures or ScorerInput, relations [R, 2])
        One entry per model; models with fewer than two faces are dropped from ``train``.
    scorer_config : ScorerConfig, optional
        Default: the full model with ``node_attr_dim`` taken from the first model.
    config : TrainConfig
    out_dir : path, optional
        Where ``resume.pt``, ``log.csv`` and ``best.pt`` go; without it nothing is
        written and nothing can be resumed.
    resume : bool
        Continue from ``out_dir/resume.pt`` when present (it must belong to the same
        run: same configs and models, else :class:`MidSurfError`).
    max_epochs : int, optional
        Train at most this many epochs in this call (then return, resumable), e.g. to
        split a run into sessions; the schedule still spans ``config.epochs``.
    command : str
        Training command line, stored in the shipped checkpoint.
    init_state : dict, optional
        A ``state_dict`` to start from (fine-tuning) instead of the seeded
        initialisation; part of the run's identity (a resume must use the same one).

    Returns
    -------
    TrainResult
        With the best checkpoint's weights loaded (or the latest ones when training
        stopped before the first validation).
    """
    from tqdm.auto import tqdm

    from midsurf_lib.checkpoint import save_checkpoint

    tr = [it for it in _prepare(train, "train") if it.inp.n_pairs > 0]
    va = _prepare(val, "val")
    if not tr:
        raise MidSurfError("fit: no training model with at least two faces")
    attr_names = tuple(train[0][0].node_attr_names) if isinstance(train[0][0], PairFeatures) else ()
    if scorer_config is None:
        scorer_config = ScorerConfig(node_attr_dim=int(tr[0].inp.node_attr.shape[1]))
    for it in tr + va:
        it.inp.validate(scorer_config)
    if not attr_names:
        attr_names = tuple(f"attr{k}" for k in range(scorer_config.node_attr_dim))

    prev_det = torch.are_deterministic_algorithms_enabled()
    prev_warn = torch.is_deterministic_algorithms_warn_only_enabled()
    prev_threads = torch.get_num_threads()
    bar = None
    if config.deterministic:
        torch.use_deterministic_algorithms(True, warn_only=True)
    if config.num_threads:
        torch.set_num_threads(config.num_threads)
    try:
        torch.manual_seed(config.seed)
        model = MidSurfNet(scorer_config)
        if init_state is not None:
            try:
                model.load_state_dict(init_state)
            except RuntimeError as exc:
                raise MidSurfError(f"fit: init_state does not match the scorer config ({exc})".splitlines()[0]) from None
        else:
            model.fit_encoding([it.inp for it in tr], [it.labels for it in tr])  # crit_bins only
        freeze_parameters(model, config.freeze)
        model = model.to(config.device)
        for it in tr + va:
            it.inp, it.labels = it.inp.to(config.device), it.labels.to(config.device)
        opt = torch.optim.AdamW(
            [p for p in model.parameters() if p.requires_grad], lr=config.lr, betas=config.betas, eps=config.eps, weight_decay=config.weight_decay
        )
        total_steps = config.epochs * len(tr)
        sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=total_steps, eta_min=config.lr_min)
        fingerprint = _fingerprint(config, scorer_config, tr, va)
        if init_state is not None:
            digest = hashlib.sha256()
            for k in sorted(init_state):
                digest.update(k.encode())
                digest.update(init_state[k].detach().cpu().contiguous().numpy().tobytes())
            fingerprint += "|init:" + digest.hexdigest()
        start_epoch, history, best, best_state = 0, [], None, None
        out = Path(out_dir) if out_dir is not None else None
        resume_path = out / "resume.pt" if out else None
        if out:
            out.mkdir(parents=True, exist_ok=True)
        if out and resume and resume_path.exists():
            try:
                st = torch.load(resume_path, map_location="cpu", weights_only=True)
            except Exception as exc:  # noqa: BLE001 - any failure means an unusable state
                first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
                raise MidSurfError(
                    f"{resume_path}: unreadable resume state ({type(exc).__name__}: {first}); "
                    "delete it or start over (midsurf train --restart, or resume=False in Python)"
                ) from None
            if st.get("fingerprint") != fingerprint:
                raise MidSurfError(
                    f"{resume_path}: resume state belongs to a different run (configs or models differ); "
                    "use another --out or pass --restart (out_dir / resume=False in Python)"
                )
            model.load_state_dict(st["model"])
            opt.load_state_dict(st["optimizer"])
            sched.load_state_dict(st["scheduler"])
            torch.set_rng_state(st["torch_rng"])
            start_epoch, history = int(st["epoch"]), list(st["history"])
            best, best_state = st["best"], st["best_state"]

        end_epoch = config.epochs if max_epochs is None else min(config.epochs, start_epoch + max_epochs)
        bar = tqdm(
            total=(end_epoch - start_epoch) * len(tr),
            disable=not config.progress,
            desc="train",
            unit="model",
            dynamic_ncols=True,
        )
        model.train()
        for epoch in range(start_epoch, end_epoch):
            t0 = time.perf_counter()
            order = np.random.default_rng([config.seed, epoch]).permutation(len(tr))
            sums = {k: 0.0 for k in ("loss", "loss_s", "loss_g", "loss_u", "loss_a")}
            for k in order:
                it = tr[int(k)]
                out_k = model(it.inp)
                loss, parts = total_loss(out_k, it.labels, config.loss_weights)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                torch.nn.utils.clip_grad_norm_(model.parameters(), config.clip)
                opt.step()
                sched.step()
                sums["loss"] += float(loss.detach())
                for key, v in parts.items():
                    sums[key] += v
                bar.update(1)
            row = {"epoch": epoch + 1, **{k: v / len(tr) for k, v in sums.items()}, "lr": sched.get_last_lr()[0]}
            evaluated = (epoch + 1) % config.eval_every == 0 or epoch + 1 == config.epochs
            is_best = False
            if evaluated and va:
                m = _evaluate(model, va)
                row.update(val_ap=m["ap"], val_f1=m["f1"], val_precision=m["precision"],
                           val_recall=m["recall"], theta=m["theta"])  # fmt: skip
                if best is None or _rank_key(m) > _rank_key(best):
                    is_best = True
                    best = {"epoch": epoch + 1, **m}
                    best_state = {k: v.detach().clone() for k, v in model.state_dict().items()}
            elif evaluated and not va:  # no validation data: the last epoch is the selection
                is_best = True
                best = {"epoch": epoch + 1, "ap": float("nan"), "f1": float("nan"), "precision": float("nan"),
                        "recall": float("nan"), "theta": 0.5, "ap_skipped": 0}  # fmt: skip
                best_state = {k: v.detach().clone() for k, v in model.state_dict().items()}
            row["is_best"] = int(is_best)
            row["time_s"] = time.perf_counter() - t0
            for key in ("val_ap", "val_f1", "val_precision", "val_recall", "theta"):
                row.setdefault(key, float("nan"))
            history.append(row)
            bar.set_postfix(epoch=epoch + 1, loss=f"{row['loss']:.4f}", ap=f"{row['val_ap']:.4f}")
            if out:
                if is_best:
                    tmp_model = MidSurfNet(scorer_config)
                    tmp_model.load_state_dict(best_state)
                    save_checkpoint(
                        out / "best.pt", tmp_model, best["theta"], attr_names,
                        metrics={k: v for k, v in best.items() if k != "epoch"}, command=command,
                        extra={"epoch": best["epoch"], "train_config": config.run_key()},
                    )  # fmt: skip
                _write_log(out / "log.csv", history)
                _save_resume(
                    resume_path,
                    {
                        "fingerprint": fingerprint,
                        "epoch": epoch + 1,
                        "model": model.state_dict(),
                        "optimizer": opt.state_dict(),
                        "scheduler": sched.state_dict(),
                        "torch_rng": torch.get_rng_state(),
                        "history": history,
                        "best": best,
                        "best_state": best_state,
                    },
                )
        final = MidSurfNet(scorer_config)
        final.load_state_dict(best_state if best_state is not None else model.state_dict())
        final.eval()
        return TrainResult(
            model=final,
            theta=float(best["theta"]) if best else 0.5,
            best=dict(best) if best else {},
            history=history,
            out_dir=out,
            epochs_run=end_epoch - start_epoch,
        )
    finally:
        if bar is not None:
            bar.close()
        torch.use_deterministic_algorithms(prev_det, warn_only=prev_warn)
        torch.set_num_threads(prev_threads)


def run_ablations(
    train: Sequence,
    val: Sequence,
    out_root,
    names: Sequence[str] | None = None,
    config: TrainConfig = TrainConfig(),
    base: ScorerConfig | None = None,
    command: str = "",
) -> dict:
    """Train the rows of the paper's ablation table, each with the same protocol.

    Every variant keeps the pair domain, data, budget and checkpoint rule and selects
    its own threshold on validation; each row trains in ``out_root/<slug>`` and is
    resumable there.

    Parameters
    ----------
    names : sequence of str, optional
        Keys of :data:`~midsurf_lib.scorer.ABLATIONS` (default: all rows).
    base : ScorerConfig, optional
        Non-ablation fields (widths, ``node_attr_dim``, chunking) to apply to every row;
        default: ``node_attr_dim`` from the data.

    Returns
    -------
    dict name -> TrainResult
    """
    from dataclasses import fields as dc_fields
    from dataclasses import replace as dc_replace

    from midsurf_lib.scorer import ABLATIONS

    switches = {
        "use_criterion", "use_shape", "geometry_stream", "topology_stream", "topology_encoder",
        "use_endpoint", "use_route", "use_eta", "use_rho", "fusion",
    }  # fmt: skip
    if base is None:
        first = as_input(train[0][0])
        base = ScorerConfig(node_attr_dim=int(first.node_attr.shape[1]))
    shared = {f.name: getattr(base, f.name) for f in dc_fields(ScorerConfig) if f.name not in switches}
    results = {}
    for name in names or list(ABLATIONS):
        if name not in ABLATIONS:
            raise MidSurfError(f"run_ablations: unknown row {name!r}; rows are {list(ABLATIONS)}")
        cfg = dc_replace(ABLATIONS[name], **shared)
        slug = "".join(c if c.isalnum() else "_" for c in name.lower()).strip("_")
        results[name] = fit(train, val, cfg, config, out_dir=Path(out_root) / slug, command=command)
    return results


# ------------------------------------------------------------------------ data loading
