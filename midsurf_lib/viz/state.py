"""The logic of the face-pair viewer, without any display.

:class:`PairViewerState` holds what the viewer shows: a symmetric score matrix ``P``,
the threshold ``theta``, the support edges it retains, their composition (Algorithm 1),
the selected face and an editable set of annotated support relations. The pyvista and
ipywidgets views in :mod:`midsurf_lib.viz.widgets` only read it and call its methods,
so everything a user can do is tested here without a screen.

>>> import numpy as np
>>> P = np.array([[0, .9, .2], [.9, 0, .6], [.2, .6, 0]])
>>> s = PairViewerState(P, theta=0.5)
>>> s.edges.tolist()
[[0, 1], [1, 2]]
>>> s.set_theta(0.7).composition.groups
(((0,), (1,)),)
>>> [(p.face, p.score) for p in s.select_face(1)]
[(0, 0.9), (2, 0.6)]
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from midsurf_lib.compose import Composition, compose, side_labels
from midsurf_lib.decision import retained, support_edges
from midsurf_lib.errors import MidSurfError

__all__ = ["PairViewerState", "Partner", "relations_matrix", "retained_edges", "scores_from_pairs"]


def scores_from_pairs(values: np.ndarray, n_faces: int) -> np.ndarray:
    """A symmetric ``[N, N]`` matrix from per-pair values in :func:`pair_index` order.

    ``values`` is ``[P]`` with ``P = N (N - 1) / 2`` (the upper triangle, row-major, as in
    :mod:`midsurf_lib.features.bundle`); the diagonal is 0.

    >>> scores_from_pairs(np.array([1., 2., 3.]), 3).tolist()
    [[0.0, 1.0, 2.0], [1.0, 0.0, 3.0], [2.0, 3.0, 0.0]]
    """
    values = np.asarray(values, dtype=float).reshape(-1)
    if values.size != n_faces * (n_faces - 1) // 2:
        raise MidSurfError(f"expected {n_faces * (n_faces - 1) // 2} pair values for {n_faces} faces, got {values.size}")
    out = np.zeros((n_faces, n_faces))
    i, j = np.triu_indices(n_faces, 1)
    out[i, j] = values
    out[j, i] = values
    return out


def relations_matrix(relations: Iterable, n_faces: int) -> np.ndarray:
    """Binary symmetric ``[N, N]`` matrix with 1 on the given support relations."""
    out = np.zeros((n_faces, n_faces))
    arr = np.asarray(list(relations) if not isinstance(relations, np.ndarray) else relations, dtype=np.int64)
    arr = arr.reshape(-1, 2)
    if len(arr):
        out[arr[:, 0], arr[:, 1]] = 1.0
        out[arr[:, 1], arr[:, 0]] = 1.0
    np.fill_diagonal(out, 0.0)
    return out


def retained_edges(P: np.ndarray, theta: float) -> np.ndarray:
    """Support edges ``{(i, j) : i < j, p_ij >= theta}`` as ``[E, 2]`` (paper, Eq. for E-hat)."""
    return support_edges(P, theta)


@dataclass(frozen=True)
class Partner:
    """A candidate partner of the selected face.

    Attributes
    ----------
    face : int
        The other face.
    score : float
        ``p_ij``.
    retained : bool
        ``p_ij >= theta`` (the pair is a support edge at the current threshold).
    annotated : bool
        The pair is in the annotation set.
    """

    face: int
    score: float
    retained: bool
    annotated: bool


class PairViewerState:
    """Everything the face-pair viewer shows, as plain Python.

    Parameters
    ----------
    scores : float array [N, N], optional
        Symmetric pair scores ``P`` (diagonal ignored). When omitted, the annotation set
        is the only source of edges (``P`` becomes its 0/1 matrix).
    theta : float
        Operating threshold; a pair is retained when ``p_ij >= theta``.
    n_faces : int, optional
        Number of faces; taken from ``scores`` or ``model.n_faces`` when omitted.
    model : optional
        A :class:`midsurf_lib.brep.Model` (only ``n_faces`` is read here; views draw it).
    annotations : iterable of (i, j), optional
        Initial support relations of the annotation set (for example the labels).
    mode : ``"scores"`` or ``"annotate"``
        Which edges are composed: the thresholded scores, or the annotation set.

    Attributes
    ----------
    edges : int array [E, 2]
        Current edges (``i < j``).
    composition : Composition
        ``compose(edges)``.
    selected : int or None
        The selected face.
    annotations : set of (int, int)
        The annotation set (pairs with ``i < j``).
    dirty : bool
        The annotation set changed since it was last saved or loaded.
    """

    MODES = ("scores", "annotate")

    def __init__(
        self,
        scores: np.ndarray | None = None,
        theta: float = 0.5,
        *,
        n_faces: int | None = None,
        model=None,
        annotations: Iterable | None = None,
        mode: str | None = None,
    ):
        if n_faces is None:
            if scores is not None:
                n_faces = int(np.asarray(scores).shape[0])
            elif model is not None:
                n_faces = int(model.n_faces)
            else:
                raise MidSurfError("PairViewerState needs scores, n_faces or a model")
        self.n_faces = int(n_faces)
        self.model = model
        if model is not None and int(model.n_faces) != self.n_faces:
            raise MidSurfError(f"model has {model.n_faces} faces but the viewer was given {self.n_faces}")
        self.annotations: set[tuple[int, int]] = set()
        for a, b in (annotations if annotations is not None else ()):
            self._check(a), self._check(b)
            if a != b:
                self.annotations.add((min(int(a), int(b)), max(int(a), int(b))))
        self.has_scores = scores is not None
        if scores is None:
            self.P = relations_matrix(sorted(self.annotations), self.n_faces)
        else:
            P = np.array(scores, dtype=float)
            if P.shape != (self.n_faces, self.n_faces):
                raise MidSurfError(f"scores must be [{self.n_faces}, {self.n_faces}], got {list(P.shape)}")
            if not np.allclose(P, P.T, atol=1e-6, equal_nan=True):
                raise MidSurfError("scores must be symmetric (p_ij = p_ji)")
            if not np.all(np.isfinite(P)):
                raise MidSurfError("scores contain NaN or inf")
            np.fill_diagonal(P, 0.0)
            self.P = P
        self.mode = mode or ("scores" if self.has_scores else "annotate")
        if self.mode not in self.MODES:
            raise MidSurfError(f"mode must be one of {self.MODES}, got {self.mode!r}")
        self.theta = float(theta)
        self.selected: int | None = None
        self.dirty = False
        self._listeners: list[Callable[[PairViewerState, str], None]] = []
        self._recompose()

    # ---------------------------------------------------------------- internals
    def _check(self, face) -> int:
        f = int(face)
        if not 0 <= f < self.n_faces:
            raise MidSurfError(f"face id {face} out of range (model has {self.n_faces} faces, ids 0..{self.n_faces - 1})")
        return f

    def _recompose(self) -> None:
        if self.mode == "scores":
            self.edges = retained_edges(self.P, self.theta)
        else:
            self.edges = np.array(sorted(self.annotations), dtype=np.int64).reshape(-1, 2)
        self.composition: Composition = compose(self.edges)

    def _emit(self, what: str) -> None:
        for fn in list(self._listeners):
            fn(self, what)

    def observe(self, callback: Callable[[PairViewerState, str], None]) -> None:
        """Call ``callback(state, what)`` after every change (``what``: theta, select, annotate, mode, load)."""
        self._listeners.append(callback)

    # ---------------------------------------------------------------- read-only views
    @property
    def labels(self) -> np.ndarray:
        """Per-face ``[N, 2]`` (group, side); group -1 lateral, -2 non-bipartite (``side_labels``)."""
        return side_labels(self.composition, self.n_faces)

    def summary(self) -> dict:
        """Counts shown next to the view (edges, groups, lateral faces, non-bipartite components)."""
        c = self.composition
        return {
            "theta": self.theta,
            "mode": self.mode,
            "edges": len(self.edges),
            "groups": len(c.groups),
            "lateral": len(c.lateral_faces(self.n_faces)),
            "non_bipartite": len(c.non_bipartite),
            "annotations": len(self.annotations),
            "selected": self.selected,
        }

    def summary_text(self) -> str:
        s = self.summary()
        src = f"theta = {s['theta']:.3f}" if s["mode"] == "scores" else "annotation set"
        return (
            f"{src}: {s['edges']} support edges -> {s['groups']} groups, "
            f"{s['non_bipartite']} non-bipartite, {s['lateral']} lateral faces"
        )

    # ---------------------------------------------------------------- actions
    def set_theta(self, theta: float) -> PairViewerState:
        """Re-threshold and recompose. Returns ``self``."""
        self.theta = float(theta)
        self._recompose()
        self._emit("theta")
        return self

    def set_mode(self, mode: str) -> PairViewerState:
        """Compose the thresholded scores (``"scores"``) or the annotation set (``"annotate"``)."""
        if mode not in self.MODES:
            raise MidSurfError(f"mode must be one of {self.MODES}, got {mode!r}")
        self.mode = mode
        self._recompose()
        self._emit("mode")
        return self

    def select_face(self, face: int | None, top: int | None = None, min_score: float = 0.0) -> list[Partner]:
        """Select a face; return its partners sorted by decreasing score.

        Partners are the faces ``j`` with ``p_ij > min_score`` or an annotated pair
        ``(i, j)``; ``top`` keeps the first ones. ``face=None`` clears the selection.
        """
        if face is None:
            self.selected = None
            self._emit("select")
            return []
        self.selected = self._check(face)
        out = self.partners(self.selected, top=top, min_score=min_score)
        self._emit("select")
        return out

    def partners(self, face: int, top: int | None = None, min_score: float = 0.0) -> list[Partner]:
        """Partners of ``face`` without changing the selection (see :meth:`select_face`)."""
        i = self._check(face)
        row = self.P[i]
        ann = {b if a == i else a for a, b in self.annotations if i in (a, b)}
        cand = [j for j in range(self.n_faces) if j != i and (row[j] > min_score or j in ann)]
        cand.sort(key=lambda j: (-row[j], j))
        if top is not None:
            cand = cand[:top]
        return [Partner(int(j), float(row[j]), bool(retained(row[j], self.theta)), j in ann) for j in cand]

    def toggle_relation(self, i: int, j: int) -> bool:
        """Add the support relation ``(i, j)`` to the annotation set, or remove it.

        Returns True when the relation is now present.
        """
        a, b = self._check(i), self._check(j)
        if a == b:
            raise MidSurfError(f"a support relation needs two different faces, got ({i}, {j})")
        key = (min(a, b), max(a, b))
        present = key not in self.annotations
        if present:
            self.annotations.add(key)
        else:
            self.annotations.discard(key)
        self.dirty = True
        if not self.has_scores:
            self.P = relations_matrix(sorted(self.annotations), self.n_faces)
        self._recompose()
        self._emit("annotate")
        return present

    def adopt_edges(self) -> PairViewerState:
        """Replace the annotation set with the current thresholded edges (start editing from a prediction)."""
        self.annotations = {(int(a), int(b)) for a, b in retained_edges(self.P, self.theta)}
        self.dirty = True
        self._recompose()
        self._emit("annotate")
        return self

    def save_annotations(self, path: str | os.PathLike, one_based: bool = False):
        """Write the annotation set as a MidSurf relations file, atomically.

        Uses :func:`midsurf_lib.dataset.write_relations` (sorted ``i j`` lines, temporary
        file + rename). Returns the path.
        """
        from midsurf_lib.dataset import write_relations

        out = write_relations(path, sorted(self.annotations), one_based=one_based)
        self.dirty = False
        return out

    def load_annotations(self, path: str | os.PathLike, one_based: bool = False) -> PairViewerState:
        """Replace the annotation set with a relations file (validated against ``n_faces``)."""
        from midsurf_lib.dataset import read_relations

        rel = read_relations(path, n_faces=self.n_faces, one_based=one_based)
        self.annotations = {(int(a), int(b)) for a, b in rel}
        self.dirty = False
        if not self.has_scores:
            self.P = relations_matrix(rel, self.n_faces)
        self._recompose()
        self._emit("load")
        return self
