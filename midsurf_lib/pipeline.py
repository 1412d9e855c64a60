"""The whole face-pairing chain for one part: load -> features -> score -> decide -> compose.

>>> from midsurf_lib.pipeline import pair_step            # doctest: +SKIP
>>> result = pair_step("part.step")                        # doctest: +SKIP
>>> result.composition.groups                              # doctest: +SKIP

Any scorer works if it maps a :class:`~midsurf_lib.features.bundle.PairFeatures` to a
symmetric probability matrix; :func:`load_scorer` gives the shipped MidSurfNet.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from midsurf_lib.brep import Model, SampleConfig
from midsurf_lib.compose import Composition, compose
from midsurf_lib.decision import support_edges
from midsurf_lib.errors import MidSurfError, check_probability
from midsurf_lib.paths import WEIGHTS_DIR

__all__ = [
    "PairingResult",
    "Scorer",
    "ScorerProcess",
    "checkpoint_path",
    "DEFAULT_CHECKPOINT",
    "REAL_CHECKPOINT",
    "load_scorer",
    "pair_model",
    "pair_step",
    "decide",
]

log = logging.getLogger(__name__)

#: The shipped checkpoint (state dict + JSON side file), installed with the package.
DEFAULT_CHECKPOINT = WEIGHTS_DIR / "midsurfnet.pt"
#: The real-part variant (geometry stream only, with face and patch aspect and hop distance; not the
#: paper's architecture): better on the real test split, worse on synthetic parts
#: (``benchmarks/RESULTS.md``, issue 15). Pass it as ``--checkpoint``.
REAL_CHECKPOINT = WEIGHTS_DIR / "midsurfnet_real.pt"


def decide(scores: np.ndarray, theta: float) -> np.ndarray:
    """Support edges ``[K, 2]`` (``i < j``) with ``p_ij >= theta`` from a symmetric matrix."""
    scores = np.asarray(scores, dtype=np.float64)
    if scores.ndim != 2 or scores.shape[0] != scores.shape[1]:
        raise MidSurfError(f"score matrix must be square, got shape {scores.shape}")
    if not np.all(np.isfinite(scores)):
        raise MidSurfError("score matrix contains NaN/inf")
    return support_edges(scores, check_probability(theta))


@dataclass(frozen=True)
class Scorer:
    """A named pair scorer: ``score(features) -> P [N, N]`` and its operating point."""

    name: str
    score: Callable
    theta: float
    info: dict = field(default_factory=dict)


def load_scorer(checkpoint: str | Path | None = None) -> Scorer:
    """The MidSurfNet scorer of a checkpoint (the shipped one by default).

    Parameters
    ----------
    checkpoint : str or Path, optional
        A ``.pt`` file written by :func:`midsurf_lib.checkpoint.save_checkpoint` (``midsurf
        train --ship``); default :data:`DEFAULT_CHECKPOINT`. It is read with
        ``torch.load(weights_only=True)``, never unpickling code.

    Returns
    -------
    Scorer
        ``score(features) -> P [N, N]`` (symmetric pair probabilities, zero diagonal), the
        checkpoint's validation-selected ``theta``, and ``info`` (path, metrics).

    Raises
    ------
    MidSurfError
        The file is missing or is not a MidSurfNet checkpoint.

    Examples
    --------
    >>> scorer = load_scorer()                     # doctest: +SKIP
    >>> scorer.name, round(scorer.theta, 4)        # doctest: +SKIP
    ('MidSurfNet', 0.999)
    """
    from midsurf_lib.checkpoint import load_checkpoint
    from midsurf_lib.scorer import predict

    path = checkpoint_path(checkpoint)
    ck = load_checkpoint(path)
    net, theta = ck.model, float(ck.theta)

    def score(features):
        return predict(net, features, theta)[0]

    return Scorer(name="MidSurfNet", score=score, theta=theta, info={"checkpoint": str(path), "metrics": ck.metrics})


def checkpoint_path(checkpoint: str | Path | None = None) -> Path:
    """``checkpoint``, or :data:`DEFAULT_CHECKPOINT` when it is ``None``, checked to exist
    (without loading it, so without importing torch).

    Raises
    ------
    MidSurfError
        No such file.
    """
    path = Path(checkpoint) if checkpoint else DEFAULT_CHECKPOINT
    if not path.exists():
        raise MidSurfError(
            f"{path}: checkpoint not found"
            + (" (no shipped model in this installation; train one with `midsurf train`)" if checkpoint is None else "")
        )
    return path


class ScorerProcess:
    """:func:`load_scorer` in a worker process, loading from the moment this is made.

    Importing torch and reading the checkpoint take as long as reading a small part, so
    ``midsurf pair`` starts the scorer here first and reads and featurises the STEP file
    in this process meanwhile (OCP and torch load on the two cores at once); the pairs
    are then scored in the worker and the probabilities come back. The scores are the
    ones :func:`load_scorer` gives in this process (same code, same thread count).

    Parameters
    ----------
    checkpoint : str or Path, optional
        As for :func:`load_scorer` (a missing file is an error here, at once).

    Examples
    --------
    >>> with ScorerProcess() as pending:                            # doctest: +SKIP
    ...     res = pair_step("part.step", pending)     # the scorer is awaited after the features
    """

    def __init__(self, checkpoint: str | Path | None = None):
        from functools import partial

        from midsurf_lib.parallel import Worker

        self.path = checkpoint_path(checkpoint)
        self._worker = Worker(_served, initializer=partial(_serve, str(self.path)))
        self._scorer: Scorer | None = None

    def scorer(self) -> Scorer:
        """The loaded :class:`Scorer` (waits for the worker the first time).

        Raises
        ------
        MidSurfError
            The checkpoint does not load, or the worker died.
        """
        if self._scorer is None:
            name, theta, info = self._ask(None)
            self._scorer = Scorer(name=name, score=self._ask, theta=theta, info={**info, "process": self._worker.pid})
        return self._scorer

    def _ask(self, request):
        from midsurf_lib.parallel import Failure

        if self._worker.conn.closed:
            raise MidSurfError(f"{self.path}: the scorer process is closed")
        res = self._worker.call(request)
        if isinstance(res, Failure):
            raise MidSurfError(str(res) if res.kind == "MidSurfError" else f"{self.path}: the scorer process failed ({res})")
        return res

    def close(self) -> None:
        """End the worker (at once: it holds no files, and waiting for torch to unload
        would only add to the caller's wall time)."""
        self._worker.kill()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


#: What a :class:`ScorerProcess` worker loaded (``scorer``) or failed with (``error``).
_SERVED: dict = {}


def _serve(checkpoint: str) -> None:
    try:
        _SERVED["scorer"] = load_scorer(checkpoint)
    except Exception as exc:  # noqa: BLE001 - reported on the first request, as a one-line failure
        _SERVED["error"] = exc


def _served(request):
    """``None``: the scorer's (name, theta, info); features: their probability matrix."""
    if "error" in _SERVED:
        raise _SERVED["error"]
    sc = _SERVED["scorer"]
    if request is None:
        return sc.name, sc.theta, sc.info
    return sc.score(request)


@dataclass(frozen=True, eq=False)
class PairingResult:
    """Everything one pairing run produced, with per-stage timings in seconds."""

    model: Model
    features: object
    scores: np.ndarray
    theta: float
    edges: np.ndarray
    composition: Composition
    method: str
    timings: dict

    @property
    def lateral_faces(self) -> tuple:
        return self.composition.lateral_faces(self.model.n_faces)

    def to_json(self) -> dict:
        """Groups, lateral faces and non-bipartite components, plus the edges and scores."""
        i, j = (self.edges[:, 0], self.edges[:, 1]) if len(self.edges) else (np.zeros(0, int), np.zeros(0, int))
        return {
            "model": self.model.name,
            "source": self.model.source,
            "n_faces": self.model.n_faces,
            "method": self.method,
            "theta": self.theta,
            **self.composition.to_json(),
            "lateral_faces": list(self.lateral_faces),
            "support_relations": [[int(a), int(b), round(float(self.scores[a, b]), 6)] for a, b in zip(i, j)],
            "timings_s": {k: round(v, 4) for k, v in self.timings.items()},
        }

    def summary(self, seconds: float | None = None) -> str:
        """One line: faces, relations, groups, lateral faces, non-bipartite components and a time.

        The time is ``seconds`` when given (``midsurf pair`` gives the wall time of the
        whole command, start-up included), else the sum of the stage timings.
        """
        c = self.composition
        t = sum(self.timings.values()) if seconds is None else seconds
        return (
            f"{self.model.name}: {self.model.n_faces} faces, {len(self.edges)} support relations at theta={self.theta:.3f} -> "
            f"{len(c.groups)} groups, {len(self.lateral_faces)} lateral faces, {len(c.non_bipartite)} non-bipartite components "
            f"({t:.2f} s)"
        )


def pair_model(model: Model, scorer: Scorer, feature_config=None, theta: float | None = None, features=None) -> PairingResult:
    """Run features (unless given), scoring, decision and composition on a loaded model.

    Parameters
    ----------
    model : Model
        A loaded solid (:func:`~midsurf_lib.brep.load_step`,
        :func:`~midsurf_lib.brep.model_from_shape`).
    scorer : Scorer or ScorerProcess
        MidSurfNet (:func:`load_scorer`) or any ``Scorer`` wrapping a baseline; a
        :class:`ScorerProcess` is awaited after the feature stage (the wait is
        ``timings["scorer_wait"]``).
    feature_config : FeatureConfig, optional
        Feature settings (default ``FeatureConfig()``, the ones the shipped model was trained on).
    theta : float, optional
        Decision threshold in [0, 1]; default ``scorer.theta``. A pair is a support edge
        when ``p_ij >= theta`` (:func:`midsurf_lib.decision.support_edges`).
    features : PairFeatures, optional
        Precomputed features of ``model`` (skips the feature stage).

    Returns
    -------
    PairingResult
        Scores, support edges, the composition (groups, non-bipartite components),
        lateral faces and per-stage timings; faces that could not be tessellated are
        kept lateral.

    Examples
    --------
    >>> import cadquery as cq                                        # doctest: +SKIP
    >>> from midsurf_lib.brep import model_from_shape                # doctest: +SKIP
    >>> model = model_from_shape(cq.Workplane().box(100, 60, 2))     # doctest: +SKIP
    >>> res = pair_model(model, load_scorer())                       # doctest: +SKIP
    >>> res.composition.groups                                       # doctest: +SKIP
    (((0,), (1,)),)
    """
    from midsurf_lib.features import FeatureConfig, compute_features

    timings = {}
    if features is None:
        t0 = time.perf_counter()
        features = compute_features(model, feature_config or FeatureConfig())
        timings["features"] = time.perf_counter() - t0
    if isinstance(scorer, ScorerProcess):  # loaded in its worker while this process read the part
        t0 = time.perf_counter()
        scorer = scorer.scorer()
        timings["scorer_wait"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    scores = np.asarray(scorer.score(features), dtype=np.float64)
    timings["score"] = time.perf_counter() - t0
    if scores.shape != (model.n_faces, model.n_faces):
        raise MidSurfError(f"{model.name}: scorer returned shape {scores.shape} for {model.n_faces} faces")
    unmeshed = list(getattr(model, "unmeshed_faces", ()))
    if unmeshed:  # faces no deflection could tessellate stay lateral (brep warned about each)
        scores = scores.copy()
        scores[unmeshed, :] = 0.0
        scores[:, unmeshed] = 0.0
    t0 = time.perf_counter()
    th = scorer.theta if theta is None else float(theta)
    edges = decide(scores, th)
    comp = compose(edges)
    timings["compose"] = time.perf_counter() - t0
    log.info("%s: %d faces, %d support edges, %d groups at theta %.4f (%s)", model.name, model.n_faces, len(edges),
             len(comp.groups), th, ", ".join(f"{k} {v:.2f} s" for k, v in timings.items()))
    return PairingResult(model, features, scores, th, edges, comp, scorer.name, timings)


def pair_step(
    path: str | Path,
    scorer: Scorer | None = None,
    solid_index: int | None = None,
    sample_config: SampleConfig = SampleConfig(),
    theta: float | None = None,
) -> PairingResult:
    """Pair the faces of one STEP solid end to end (load, features, score, compose).

    Parameters
    ----------
    path : str or Path
        STEP file (millimetres).
    scorer : Scorer or ScorerProcess, optional
        Default: the shipped MidSurfNet (:func:`load_scorer`).
    solid_index : int, optional
        Which solid of a multi-body file; required when there are several.
    sample_config : SampleConfig
        How faces are sampled and tessellated (the default is what the features expect).
    theta : float, optional
        Decision threshold; default the scorer's.

    Returns
    -------
    PairingResult
        As :func:`pair_model`, with the load time in ``timings["load"]``;
        :meth:`PairingResult.to_json` is what ``midsurf pair --json`` writes.

    Raises
    ------
    MidSurfError
        An unreadable, empty or open STEP file, no solid or several without
        ``solid_index``, a missing checkpoint; the message names the file.

    Examples
    --------
    >>> res = pair_step("data/samples/synth_00000.step")             # doctest: +SKIP
    >>> res.model.n_faces, len(res.edges), len(res.composition.groups)  # doctest: +SKIP
    (45, 6, 6)
    >>> res.lateral_faces[:5]                                        # doctest: +SKIP
    (1, 2, 3, 6, 8)
    """
    from midsurf_lib.brep import load_step  # OCP: imported on the first STEP file, not with this module

    t0 = time.perf_counter()
    model = load_step(path, solid_index=solid_index, config=sample_config)
    t_load = time.perf_counter() - t0
    res = pair_model(model, scorer or load_scorer(), theta=theta)
    res.timings["load"] = t_load
    return res


def write_json(result: PairingResult, path: str | Path) -> Path:
    """Write :meth:`PairingResult.to_json` safely, as strict JSON (:func:`midsurf_lib.io.write_json`)."""
    from midsurf_lib.io import write_json as put

    return put(path, result.to_json())
