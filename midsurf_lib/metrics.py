r"""Pair, group and completion metrics, threshold selection and breakdowns (paper Sec. 6.2).

Pair level
    Precision, recall and F1 over unordered pairs, *pooled* (micro) over all pairs of
    all models (:func:`pair_prf`, :func:`pooled_prf`); macro per-model average precision
    (:func:`average_precision`, :func:`macro_average_precision`), threshold-free.

Threshold
    :func:`best_threshold` is the exact, tie-aware sweep of the training protocol: every
    distinct score is a candidate cut, a pair is predicted positive when
    :math:`p \ge \theta`, and the best F1 wins (ties: higher precision).

Group level (beyond the paper's manual Completion Rate)
    A model is *completed* when the composed groups equal the reference groups exactly
    (same face sets, sides up to exchange) and no non-bipartite component appears
    (:func:`group_metrics`). :func:`completion_rates` reports per kind and overall;
    multi-wall models are a subset of the variable-thickness category, so they count in
    both the ``variable`` and ``multi-wall`` rows.

Breakdowns
    By face count (:data:`FACE_BINS`, the paper's Fig. 7c bins) and by pair density
    :math:`100|\mathcal E^*|/\binom N2` in % (:data:`DENSITY_BINS`, fixed edges chosen
    here because the paper gives none: 0, 0.25, 0.5, 1, 2, 5, 100; quantile-free so
    that methods and datasets share them), each with pooled P/R/F1 and the
    false-positive-to-ground-truth ratio FP/GT.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from midsurf_lib.compose import Composition
from midsurf_lib.decision import retained
from midsurf_lib.errors import MidSurfError

__all__ = [
    "DENSITY_BINS",
    "FACE_BINS",
    "PRF",
    "ModelRecord",
    "Threshold",
    "average_precision",
    "balanced_weights",
    "best_threshold",
    "breakdown",
    "completion_rates",
    "group_metrics",
    "macro_average_precision",
    "markdown_table",
    "model_record",
    "pair_labels",
    "pair_prf",
    "pooled_prf",
    "summarize",
]

#: Face-count bins ``[lo, hi)``; the last one is closed, ``[200, 250]``.
FACE_BINS = ((3, 21), (21, 50), (50, 100), (100, 150), (150, 200), (200, 250))
#: Pair-density bins in % (``[lo, hi)``, last closed).
DENSITY_BINS = ((0.0, 0.25), (0.25, 0.5), (0.5, 1.0), (1.0, 2.0), (2.0, 5.0), (5.0, 100.0))


# ------------------------------------------------------------------------ pair level


@dataclass(frozen=True)
class PRF:
    """Pooled counts and rates. Precision is 0 when nothing is predicted, recall 0 when
    there are no positives, F1 0 when both are 0."""

    tp: int
    fp: int
    fn: int

    @property
    def precision(self) -> float:
        return self.tp / (self.tp + self.fp) if self.tp + self.fp else 0.0

    @property
    def recall(self) -> float:
        return self.tp / (self.tp + self.fn) if self.tp + self.fn else 0.0

    @property
    def f1(self) -> float:
        d = 2 * self.tp + self.fp + self.fn
        return 2 * self.tp / d if d else 0.0

    @property
    def fp_gt(self) -> float:
        """False positives per ground-truth relation (nan without positives)."""
        gt = self.tp + self.fn
        return self.fp / gt if gt else float("nan")

    def __add__(self, other: PRF) -> PRF:
        return PRF(self.tp + other.tp, self.fp + other.fp, self.fn + other.fn)

    def as_dict(self) -> dict:
        return {
            "precision": self.precision,
            "recall": self.recall,
            "f1": self.f1,
            "tp": self.tp,
            "fp": self.fp,
            "fn": self.fn,
            "fp_gt": self.fp_gt,
        }


def pair_labels(relations, n_faces: int) -> np.ndarray:
    """0/1 label per unordered pair (``np.triu_indices(n, 1)`` order) from relations ``[R, 2]``."""
    rel = np.asarray(relations, dtype=np.int64).reshape(-1, 2)
    lab = np.zeros(n_faces * (n_faces - 1) // 2, dtype=bool)
    if len(rel):
        if rel.min() < 0 or rel.max() >= n_faces or np.any(rel[:, 0] == rel[:, 1]):
            raise MidSurfError(f"relations hold a self pair or a face id outside 0..{n_faces - 1}")
        i, j = rel.min(axis=1), rel.max(axis=1)
        lab[i * n_faces - i * (i + 1) // 2 + (j - i - 1)] = True
    return lab


def balanced_weights(labels) -> np.ndarray:
    """Per-pair weights giving each present class of one model total weight 1/2.

    The weighting of the balanced loss (``train.balanced_loss``), as sample weights: used
    by the XGBoost baseline and to fit the scorer's input encoding. One class only: every
    pair ``1 / P``.

    >>> balanced_weights(np.array([1, 0, 0, 0])).tolist()
    [0.5, 0.16666666666666666, 0.16666666666666666, 0.16666666666666666]
    """
    pos = np.asarray(labels).astype(bool)
    w = np.zeros(len(pos), dtype=np.float64)
    n_pos, n_neg = int(pos.sum()), int((~pos).sum())
    if n_pos and n_neg:
        w[pos], w[~pos] = 0.5 / n_pos, 0.5 / n_neg
    elif n_pos or n_neg:
        w[:] = 1.0 / len(pos)
    return w


def pair_prf(pred, labels) -> PRF:
    """Counts of one model (or any pooled arrays): ``pred``, ``labels`` boolean ``[P]``."""
    pred = np.asarray(pred, dtype=bool)
    labels = np.asarray(labels, dtype=bool)
    if pred.shape != labels.shape:
        raise MidSurfError(f"prediction shape {pred.shape} differs from label shape {labels.shape}")
    tp = int(np.count_nonzero(pred & labels))
    return PRF(tp=tp, fp=int(np.count_nonzero(pred)) - tp, fn=int(np.count_nonzero(labels)) - tp)


def pooled_prf(models: Iterable[tuple]) -> PRF:
    """Micro P/R/F1 over ``(pred, labels)`` per model: counts summed over all pairs."""
    total = PRF(0, 0, 0)
    for pred, lab in models:
        total = total + pair_prf(pred, lab)
    return total


def average_precision(scores, labels) -> float:
    r"""Average precision of one model, tie-aware and threshold-free.

    .. math:: \mathrm{AP} = \sum_k (R_k - R_{k-1})\, P_k

    over the distinct score values in decreasing order (all pairs sharing a score enter
    together), as in scikit-learn. Returns ``nan`` when the model has no positive pair.

    >>> average_precision([0.9, 0.8, 0.1], [1, 0, 1])
    0.8333333333333333
    """
    s = np.asarray(scores, dtype=np.float64).ravel()
    y = np.asarray(labels, dtype=bool).ravel()
    if s.shape != y.shape:
        raise MidSurfError("scores and labels differ in length")
    npos = int(y.sum())
    if npos == 0:
        return float("nan")
    tp, npred, _ = _sweep(s, y)
    prec = tp / npred
    rec = tp / npos
    drec = np.diff(np.concatenate([[0.0], rec]))
    return float(np.sum(drec * prec))


def macro_average_precision(models: Iterable[tuple]) -> tuple[float, int, int]:
    """Mean per-model AP over ``(scores, labels)``.

    Models without a positive pair have no defined AP and are *skipped* (not counted as
    0 or 1). Returns ``(mean AP, models used, models skipped)``; the mean is ``nan``
    when no model has a positive.
    """
    aps = [average_precision(s, y) for s, y in models]
    used = [a for a in aps if not np.isnan(a)]
    mean = float(np.mean(used)) if used else float("nan")
    return mean, len(used), len(aps) - len(used)


def _sweep(s: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cut at each distinct score (decreasing): cumulative TP, predicted count, cut value.

    Ties enter together: the cut after a run of equal scores is the run's last index.
    """
    order = np.argsort(-s, kind="stable")
    s_sorted = s[order]
    tp_cum = np.cumsum(y[order])
    last = np.concatenate([np.nonzero(s_sorted[1:] != s_sorted[:-1])[0], [len(s_sorted) - 1]])
    return tp_cum[last].astype(np.float64), (last + 1).astype(np.float64), s_sorted[last]


@dataclass(frozen=True)
class Threshold:
    """Result of :func:`best_threshold`."""

    theta: float
    f1: float
    precision: float
    recall: float


def best_threshold(scores, labels) -> Threshold:
    r"""Exact tie-aware F1-optimal threshold over pooled pairs.

    Candidate cuts are the distinct score values; at cut :math:`\theta` the pairs with
    :math:`p \ge \theta` are predicted positive, so tied pairs are always on the same
    side. The cut with the highest F1 wins, ties broken by the higher precision
    (F1 and precision together determine the predicted set, so the choice is unique).
    Vectorised: one sort and cumulative sums.

    Without any positive label every cut has F1 = 0; the returned
    :math:`\theta` is then just above the highest score (predict nothing), with all
    rates 0.

    >>> best_threshold([0.9, 0.8, 0.8, 0.1], [1, 1, 0, 0])
    Threshold(theta=0.8, f1=0.8, precision=0.6666666666666666, recall=1.0)
    """
    s = np.asarray(scores, dtype=np.float64).ravel()
    y = np.asarray(labels, dtype=bool).ravel()
    if s.shape != y.shape:
        raise MidSurfError("scores and labels differ in length")
    if s.size == 0:
        raise MidSurfError("best_threshold needs at least one scored pair")
    if not np.all(np.isfinite(s)):
        raise MidSurfError("best_threshold: scores contain NaN/inf")
    npos = int(y.sum())
    if npos == 0:
        return Threshold(theta=float(np.nextafter(s.max(), np.inf)), f1=0.0, precision=0.0, recall=0.0)
    tp, npred, cut = _sweep(s, y)
    f1 = 2.0 * tp / (npred + npos)
    prec = tp / npred
    k = np.lexsort((prec, f1))[-1]  # primary f1, secondary precision
    return Threshold(
        theta=float(cut[k]), f1=float(f1[k]), precision=float(prec[k]), recall=float(tp[k] / npos)
    )


# ----------------------------------------------------------------------- group level


def group_metrics(pred: Composition, ref: Composition) -> dict:
    """Exact-match group metrics of one model.

    Groups are compared as canonical ``(A, B)`` pairs (both compositions come from
    :func:`midsurf_lib.compose.compose`, whose side order is canonical, so exchanging
    sides cannot create a mismatch). Returns ``completed`` (groups equal as sets and no
    predicted non-bipartite component), ``matched``, ``n_pred``, ``n_ref``,
    ``group_precision`` (matched / predicted, 0 when none predicted) and
    ``group_recall`` (matched / reference, 0 when none).
    """
    canon = lambda g: (tuple(sorted(g[0])), tuple(sorted(g[1])))
    pset = {tuple(sorted(canon(g))) for g in pred.groups}
    rset = {tuple(sorted(canon(g))) for g in ref.groups}
    matched = len(pset & rset)
    return {
        "completed": bool(pset == rset and not pred.non_bipartite),
        "matched": matched,
        "n_pred": len(pset),
        "n_ref": len(rset),
        "n_non_bipartite": len(pred.non_bipartite),
        "group_precision": matched / len(pset) if pset else 0.0,
        "group_recall": matched / len(rset) if rset else 0.0,
    }


@dataclass(frozen=True)
class ModelRecord:
    """Evaluation of one model at one threshold (see :func:`model_record`)."""

    name: str
    kind: str  # constant | variable | multi-wall
    n_faces: int
    n_gt: int
    prf: PRF
    ap: float
    completed: bool
    matched: int
    n_pred_groups: int
    n_ref_groups: int

    @property
    def density(self) -> float:
        """Pair density 100 |E*| / C(N, 2) in %."""
        c = self.n_faces * (self.n_faces - 1) / 2
        return 100.0 * self.n_gt / c if c else 0.0


def model_record(name: str, kind: str, n_faces: int, probs, relations, theta: float, pred_edges=None) -> ModelRecord:
    """Score one model: pair counts at ``theta``, AP, composition against the reference.

    ``probs`` are the pair scores ``[P]`` in pair order; ``relations`` the labelled
    support relations ``[R, 2]``; ``pred_edges`` (optional) overrides the predicted
    relations (default: pairs with ``probs >= theta``).
    """
    from midsurf_lib.compose import compose
    from midsurf_lib.features.bundle import pair_index

    if kind not in ("constant", "variable", "multi-wall"):
        raise MidSurfError(f"{name}: unknown model kind {kind!r}")
    p = np.asarray(probs, dtype=np.float64)
    labels = pair_labels(relations, n_faces)
    if p.shape != labels.shape:
        raise MidSurfError(f"{name}: {p.shape[0]} scores for {labels.shape[0]} pairs")
    pred = retained(p, theta)
    edges = pair_index(n_faces)[pred] if pred_edges is None else np.asarray(pred_edges).reshape(-1, 2)
    g = group_metrics(compose(edges), compose(relations))
    return ModelRecord(
        name=name,
        kind=kind,
        n_faces=int(n_faces),
        n_gt=int(labels.sum()),
        prf=pair_prf(pred, labels),
        ap=average_precision(p, labels),
        completed=g["completed"],
        matched=g["matched"],
        n_pred_groups=g["n_pred"],
        n_ref_groups=g["n_ref"],
    )


def completion_rates(records: Sequence[ModelRecord]) -> dict:
    """Completion Rate per kind and overall: ``{row: (completed, models, rate)}``.

    Rows ``constant``, ``variable`` (includes multi-wall models), ``multi-wall`` and
    ``all``; the rate is ``nan`` for an empty row.
    """
    rows = {
        "constant": [r for r in records if r.kind == "constant"],
        "variable": [r for r in records if r.kind in ("variable", "multi-wall")],
        "multi-wall": [r for r in records if r.kind == "multi-wall"],
        "all": list(records),
    }
    out = {}
    for key, lst in rows.items():
        done = sum(r.completed for r in lst)
        out[key] = (done, len(lst), done / len(lst) if lst else float("nan"))
    return out


def _bin_label(lo, hi, last: bool) -> str:
    return f"[{lo:g}, {hi:g}]" if last else f"[{lo:g}, {hi:g})"


def breakdown(records: Sequence[ModelRecord], by: str = "faces") -> list[dict]:
    """Pooled pair metrics per bin of face count (``by="faces"``) or pair density
    (``by="density"``).

    Each row: ``bin``, ``models``, ``precision``, ``recall``, ``f1``, ``fp_gt`` (pooled
    FP / pooled GT) and ``completion``; rates are nan for an empty bin. Models outside every bin (e.g. fewer than 3 or
    more than 250 faces) go to a final ``outside`` row, present only when non-empty.
    """
    if by == "faces":
        bins, key = FACE_BINS, (lambda r: r.n_faces)
    elif by == "density":
        bins, key = DENSITY_BINS, (lambda r: r.density)
    else:
        raise MidSurfError(f"breakdown: by must be 'faces' or 'density', got {by!r}")
    members: list[list] = [[] for _ in bins]
    outside = []
    for r in records:
        x = key(r)
        for b, (lo, hi) in enumerate(bins):
            last = b == len(bins) - 1
            if lo <= x < hi or (last and x == hi):
                members[b].append(r)
                break
        else:
            outside.append(r)
    rows = []
    groups = [(_bin_label(lo, hi, b == len(bins) - 1), m) for b, ((lo, hi), m) in enumerate(zip(bins, members))]
    if outside:
        groups.append(("outside", outside))
    for label, lst in groups:
        prf = sum((r.prf for r in lst), PRF(0, 0, 0))
        nan = float("nan")
        rows.append(
            {
                "bin": label,
                "models": len(lst),
                "precision": prf.precision if lst else nan,
                "recall": prf.recall if lst else nan,
                "f1": prf.f1 if lst else nan,
                "fp_gt": prf.fp_gt,
                "completion": (sum(r.completed for r in lst) / len(lst)) if lst else float("nan"),
            }
        )
    return rows


def summarize(records: Sequence[ModelRecord]) -> dict:
    """Everything one table row needs: pooled P/R/F1, macro AP (with the number of
    models skipped for having no positive), group precision/recall pooled over models,
    and the completion rates."""
    prf = sum((r.prf for r in records), PRF(0, 0, 0))
    aps = [r.ap for r in records if not np.isnan(r.ap)]
    matched = sum(r.matched for r in records)
    npred = sum(r.n_pred_groups for r in records)
    nref = sum(r.n_ref_groups for r in records)
    return {
        "models": len(records),
        **prf.as_dict(),
        "macro_ap": float(np.mean(aps)) if aps else float("nan"),
        "ap_models_skipped": len(records) - len(aps),
        "group_precision": matched / npred if npred else 0.0,
        "group_recall": matched / nref if nref else 0.0,
        "completion": completion_rates(records),
    }


def markdown_table(rows: Sequence[dict], columns: Sequence[str] | None = None, floatfmt: str = ".4f") -> str:
    """Format dict rows as a GitHub Markdown table (floats with ``floatfmt``, nan as ``-``).

    >>> print(markdown_table([{"bin": "[3, 21)", "f1": 0.5}]))
    | bin | f1 |
    |---|---|
    | [3, 21) | 0.5000 |
    """
    if not rows:
        return ""
    cols = list(columns) if columns else list(rows[0].keys())

    def fmt(v):
        if isinstance(v, (bool, np.bool_)):
            return "yes" if v else "no"
        if isinstance(v, (float, np.floating)):
            return "-" if np.isnan(v) else format(float(v), floatfmt)
        if isinstance(v, tuple) and len(v) == 3:  # (completed, total, rate)
            return "-" if not v[1] else f"{100 * v[2]:.2f}% ({v[0]}/{v[1]})"
        return str(v)

    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(fmt(r.get(c, "")) for c in cols) + " |" for r in rows]
    return "\n".join(lines)
