"""Wall-thickness modes from the histogram of candidate pair distances (MidSurfer-style detection)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from midsurf_lib.baselines.rules.config import ThicknessConfig
from midsurf_lib.baselines.rules.inputs import _Inputs, _antiparallel, _inputs
from midsurf_lib.features.bundle import PairFeatures

__all__ = ["ThicknessModes", "detect_thickness"]


@dataclass(frozen=True, eq=False)
class ThicknessModes:
    """Detected wall-thickness modes of one model.

    Attributes
    ----------
    values : float [M]
        Mode thicknesses (mm), strongest first.
    weights : float [M]
        Fraction of the total candidate weight each mode holds.
    distances, candidate_weights : float [C]
        The candidate pair distances and weights the histogram was built from.
    pairs : int [C, 2]
        The candidate pairs.
    bin_edges : float [B + 1]
    histogram : float [B]
    """

    values: np.ndarray
    weights: np.ndarray
    distances: np.ndarray
    candidate_weights: np.ndarray
    pairs: np.ndarray
    bin_edges: np.ndarray
    histogram: np.ndarray

    @property
    def dominant(self) -> float | None:
        """The strongest mode, or None when there was no candidate pair."""
        return float(self.values[0]) if len(self.values) else None


def _detect(x: _Inputs, cfg: ThicknessConfig) -> ThicknessModes:
    i, j = x.iu
    d = x.d[i, j]
    eps = 1e-9 * max(x.diag, 1e-300)
    cand = (
        (d > eps)
        & (d <= cfg.cand_max_rel * x.diag)
        & (x.hops[i, j] != 1)
        & _antiparallel(x.cos[i, j], cfg.cand_tau_n)
        & (x.omax[i, j] >= cfg.cand_overlap)
    )
    ci, cj, cd = i[cand], j[cand], d[cand]
    if cfg.weight == "area":
        w = 0.5 * (x.o[ci, cj] * x.area[ci] + x.o[cj, ci] * x.area[cj])
    else:
        w = np.ones(len(cd))
    pairs = np.stack([ci, cj], axis=1).astype(np.int64)
    empty = np.zeros(0)
    if len(cd) == 0 or w.sum() <= 0:
        return ThicknessModes(empty, empty, cd, w, pairs, empty, empty)
    step = math.log1p(cfg.bin_rel)
    lo, hi = math.log(cd.min()), math.log(cd.max())
    nb = max(1, math.floor((hi - lo) / step) + 1)
    edges = np.exp(lo + step * np.arange(nb + 1))
    k = np.clip(((np.log(cd) - lo) / step).astype(np.int64), 0, nb - 1)
    hist = np.bincount(k, weights=w, minlength=nb).astype(float)
    total = float(hist.sum())
    left = hist.copy()
    values, weights = [], []
    while left.max() > 0:
        b = int(np.argmax(left))  # first maximum: deterministic
        if left[b] < cfg.min_fraction * total and values:
            break
        sel = (k >= b - 1) & (k <= b + 1) & (left[np.clip(k, 0, nb - 1)] > 0)
        values.append(float(np.average(cd[sel], weights=w[sel])))
        weights.append(float(w[sel].sum() / total))
        left[max(b - 1, 0) : b + 2] = 0.0
    return ThicknessModes(
        np.array(values), np.array(weights), cd, w, pairs, edges, hist
    )


def detect_thickness(
    model, features: PairFeatures, config: ThicknessConfig = ThicknessConfig()
) -> ThicknessModes:
    """Wall-thickness modes from the histogram of candidate pair distances.

    See :class:`ThicknessConfig` for the candidates and the histogram. The dominant
    mode is MidSurfer's automatic thickness; the others are what a single-mode pipeline
    cannot represent (multi-wall models).
    """
    return _detect(_inputs(model, features), config)
