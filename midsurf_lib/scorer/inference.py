"""Scoring with a trained MidSurfNet: logits, stable probabilities and the decision at one threshold."""

from __future__ import annotations

import numpy as np
import torch

from midsurf_lib.decision import retained
from midsurf_lib.features.bundle import pair_index
from midsurf_lib.scorer.inputs import as_input
from midsurf_lib.scorer.model import MidSurfNet

__all__ = ["predict", "score_pairs", "sigmoid64"]


@torch.no_grad()
def score_pairs(model: MidSurfNet, data) -> np.ndarray:
    """Fused logits ``s`` ``[P]`` (float64) in pair order, in eval mode, no gradients."""
    was = model.training
    model.eval()
    try:
        s = model(data).s
    finally:
        model.train(was)
    return s.double().cpu().numpy()


def sigmoid64(s: np.ndarray) -> np.ndarray:
    """Numerically stable float64 logistic (saturates only beyond |s| ~ 37)."""
    s = np.asarray(s, dtype=np.float64)
    out = np.empty_like(s)
    pos = s >= 0
    out[pos] = 1.0 / (1.0 + np.exp(-s[pos]))
    e = np.exp(s[~pos])
    out[~pos] = e / (1.0 + e)
    return out


def predict(model_nn: MidSurfNet, features, theta: float) -> tuple[np.ndarray, np.ndarray]:
    """Pair-score matrix and retained support relations at one threshold.

    Parameters
    ----------
    model_nn : MidSurfNet
    features : PairFeatures or ScorerInput
    theta : float
        Operating point; pairs with :math:`p_{ij} \\ge \\theta` are retained
        (Eq. pair_decision).

    Returns
    -------
    P : float64 [N, N]
        :math:`p_{ij} = \\sigma(s_{ij})`, symmetric, zero diagonal.
    edges : int64 [K, 2]
        Retained pairs ``i < j`` in pair order.
    """
    inp = as_input(features)
    n = inp.n_faces
    p = sigmoid64(score_pairs(model_nn, inp))
    mat = np.zeros((n, n), dtype=np.float64)
    iu = np.triu_indices(n, 1)
    mat[iu] = p
    mat.T[iu] = p
    keep = retained(p, float(theta))
    return mat, pair_index(n)[keep]
