"""The decision rule: a pair is a support edge when its score reaches the threshold.

Every stage that turns scores into edges (the pipeline, the metrics, the interactive
views and the score-matrix figure) uses these two functions, so the rule
``p_ij >= theta`` (paper, the retained set E-hat) is written once.

>>> import numpy as np
>>> P = np.array([[0.0, 0.7, 0.2], [0.7, 0.0, 0.5], [0.2, 0.5, 0.0]])
>>> support_edges(P, 0.5).tolist()
[[0, 1], [1, 2]]
>>> retained(np.array([0.2, 0.5, 0.7]), 0.5).tolist()
[False, True, True]
"""

from __future__ import annotations

import numpy as np

__all__ = ["retained", "support_edges"]


def retained(scores, theta: float) -> np.ndarray:
    """Boolean mask of the scores that are retained at ``theta`` (``scores >= theta``).

    Parameters
    ----------
    scores : array_like
        Pair scores of any shape.
    theta : float
        Operating threshold; a score equal to it is retained.
    """
    return np.asarray(scores) >= theta


def support_edges(P: np.ndarray, theta: float) -> np.ndarray:
    """Support edges ``{(i, j) : i < j, p_ij >= theta}`` of a symmetric matrix as ``[E, 2]`` int64.

    Parameters
    ----------
    P : ndarray, shape (N, N)
        Symmetric pair scores (only the upper triangle is read).
    theta : float
        Operating threshold.

    Returns
    -------
    ndarray, shape (E, 2)
        Pairs ``i < j`` in pair order (row-major upper triangle).

    Examples
    --------
    >>> P = np.array([[0.0, 0.9, 0.4], [0.9, 0.0, 0.4], [0.4, 0.4, 0.0]])
    >>> support_edges(P, 0.4).tolist()
    [[0, 1], [0, 2], [1, 2]]
    >>> support_edges(P, 0.5).tolist()
    [[0, 1]]
    """
    i, j = np.triu_indices(P.shape[0], 1)
    keep = retained(P[i, j], theta)
    return np.stack([i[keep], j[keep]], axis=1).astype(np.int64)
