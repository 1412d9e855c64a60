"""Small helpers the teaching notebooks share (03, 04, 06-10).

A notebook may only import ``midsurf_lib``, ``numpy`` and ``IPython`` and keeps every
function it defines under seven lines; whatever is longer, or needs the standard
library (temporary folders, files), lives here. Each helper is a thin layer over the
library's public functions, so a notebook cell still reads as the library call it is.

>>> from midsurf_lib.teaching.lessons import pair_evidence
>>> from midsurf_lib.train import synthetic_model
>>> features, relations = synthetic_model(8, seed=0)
>>> sorted(pair_evidence(features, 0, 1))
['criteria', 'eta', 'route', 'shape']
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from midsurf_lib.compose import Composition
from midsurf_lib.errors import MidSurfError
from midsurf_lib.paths import FIGURES_DIR

__all__ = [
    "figures_dir",
    "pair_evidence",
    "read_table",
    "route_composition",
    "route_faces",
    "sample_scorer",
    "scorer_records",
    "scratch_dir",
    "worst_records",
    "write_edited_copy",
]


def figures_dir() -> Path:
    """The repository's ``figures/`` folder, where ``midsurf experiments run`` writes tables."""
    return FIGURES_DIR


def scratch_dir(prefix: str = "midsurf_lesson_") -> Path:
    """A new, empty temporary folder (caches, runs, tables a notebook should not keep)."""
    return Path(tempfile.mkdtemp(prefix=prefix))


def route_faces(features, i: int, j: int) -> np.ndarray:
    """Faces (endpoints excluded) on *some* shortest face-adjacency route from ``i`` to ``j``.

    The all-shortest-route context of the topology stream: face ``k`` belongs to it when
    ``D[i, k] + D[k, j] == D[i, j]`` (:func:`midsurf_lib.features.bundle.route_mask`).
    Empty when ``i`` and ``j`` lie in different components.
    """
    from midsurf_lib.features.bundle import route_mask

    mask = route_mask(np.asarray(features.dist), np.array([[int(i), int(j)]]))[0]
    return np.flatnonzero(mask)


def pair_evidence(features, i: int, j: int) -> dict:
    """Everything the scorer reads about one pair, by name.

    Returns ``{"criteria": {name: value}, "shape": {...}, "eta": {...}, "route": faces}``
    with the column names of :mod:`midsurf_lib.features.bundle` (order of ``i, j`` does
    not matter: pair quantities are symmetric).
    """
    from midsurf_lib.features.bundle import (
        CRITERIA_NAMES,
        ETA_NAMES,
        SHAPE_NAMES,
        pair_position,
    )

    a, b = sorted((int(i), int(j)))
    if a == b or not 0 <= a < b < features.n_faces:
        raise MidSurfError(f"pair_evidence: ({i}, {j}) is not a pair of two faces of {features.name}")
    p = int(pair_position(a, b, features.n_faces))
    named = lambda names, row: {n: float(v) for n, v in zip(names, row)}
    return {
        "criteria": named(CRITERIA_NAMES, features.criteria[p]),
        "shape": named(SHAPE_NAMES, features.shape[p]),
        "eta": named(ETA_NAMES, features.eta[p]),
        "route": route_faces(features, a, b),
    }


def route_composition(features, i: int, j: int) -> Composition:
    """A colouring of the route context of ``(i, j)`` for :func:`~midsurf_lib.viz.scene.render_image`.

    The pair is drawn as one group (face ``i`` light, ``j`` dark), the faces on its
    shortest routes as a red "component", every other face grey.
    """
    route = tuple(int(k) for k in route_faces(features, i, j))
    return Composition(groups=(((int(i),), (int(j),)),), non_bipartite=(route,) if route else ())


def sample_scorer(train, val, epochs: int = 3, out_dir=None, checkpoint=None):
    """The shipped MidSurfNet when its checkpoint exists, else a tiny one trained now.

    Parameters
    ----------
    train, val : sequence of (PairFeatures, relations)
        Used only when no checkpoint is found.
    epochs : int
        Training budget of the fallback (a few epochs: a demonstration, not a result).
    out_dir : path, optional
        Where the fallback writes ``log.csv`` and ``best.pt``.
    checkpoint : path, optional
        Default :data:`midsurf_lib.pipeline.DEFAULT_CHECKPOINT`.

    Returns
    -------
    midsurf_lib.pipeline.Scorer
        ``info["source"]`` is ``"checkpoint"`` or ``"trained here"``.
    """
    from midsurf_lib.pipeline import DEFAULT_CHECKPOINT, Scorer, load_scorer
    from midsurf_lib.scorer import predict
    from midsurf_lib.train import TrainConfig, fit

    path = Path(checkpoint) if checkpoint else DEFAULT_CHECKPOINT
    if path.exists():
        s = load_scorer(path)
        return Scorer(s.name, s.score, s.theta, {**s.info, "source": "checkpoint"})
    res = fit(list(train), list(val), None, TrainConfig(epochs=int(epochs), progress=False), out_dir=out_dir)
    net, theta = res.model, float(res.theta)
    info = {"source": "trained here", "epochs": int(epochs), "val": res.best, "out_dir": str(out_dir or "")}
    return Scorer("MidSurfNet", lambda f: predict(net, f, theta)[0], theta, info)


def scorer_records(items: Sequence, score, theta: float) -> list:
    """Per-model :class:`~midsurf_lib.metrics.ModelRecord` of a scorer on evaluation items.

    ``score`` is a :class:`~midsurf_lib.pipeline.Scorer`, a ``TrainResult`` (its model
    and threshold are used), or a callable ``features -> P [N, N]`` with ``theta``.
    """
    from midsurf_lib.evaluation import evaluate_scores
    from midsurf_lib.scorer import predict

    if hasattr(score, "model") and hasattr(score, "theta"):  # a TrainResult
        net, theta = score.model, float(score.theta)
        return evaluate_scores(items, lambda f: predict(net, f, theta)[0], theta)
    if hasattr(score, "score"):  # a pipeline.Scorer
        return evaluate_scores(items, score.score, float(score.theta))
    return evaluate_scores(items, score, float(theta))


def read_table(path) -> str | None:
    """The text of a generated Markdown table, or None when it has not been generated."""
    path = Path(path)
    return path.read_text() if path.is_file() else None


def worst_records(records: Sequence, k: int = 5) -> list:
    """The ``k`` hardest models: not completed first, then by rising pair F1."""
    return sorted(records, key=lambda r: (bool(r.completed), r.prf.f1, r.name))[: int(k)]


def write_edited_copy(root, sample, relations, split: str = "test") -> Path:
    """Write ``sample`` with new ``relations`` as a one-model MidSurf dataset in ``root``.

    The STEP file and metadata are copied, the relations replaced, and ``split.json``
    lists the model under ``split``. Returns ``root`` (read it back with
    :class:`~midsurf_lib.dataset.Dataset`).
    """
    from midsurf_lib.dataset import write_sample, write_split

    root = Path(root)
    write_sample(root, sample.name, sample.step_path, [tuple(map(int, r)) for r in relations], sample.meta)
    write_split(root, {split: [sample.name]})
    return root
