"""Example parts for the notebooks and docs, found without the reader knowing where.

:func:`load_example` returns a labelled sample of ``data/samples`` when the folder is
there (a source checkout), otherwise it builds a small shelled box with cadquery and
labels it from its construction (each inner wall face opposes the outer face it was
offset from), so every notebook runs on a fresh clone.
:func:`real_parts` lists the unlabelled real STEP files of ``../shared/realdata`` when
present (empty otherwise; notebooks then skip those cells).

>>> ex = load_example()                                    # doctest: +SKIP
>>> ex.model.n_faces, len(ex.relations), ex.reference.groups[:1]   # doctest: +SKIP
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from midsurf_lib.compose import Composition, compose
from midsurf_lib.paths import REALDATA_DIR, SAMPLES_DIR

__all__ = ["REALDATA_DIR", "SAMPLES_DIR", "Example", "load_example", "real_parts", "samples_dir", "shelled_box"]


@dataclass(frozen=True, eq=False)
class Example:
    """A model with its labels.

    Attributes
    ----------
    name : str
    model : midsurf_lib.brep.Model
    relations : int array [R, 2]
        Labelled support relations (``i < j``).
    kind : str
        ``constant``, ``variable`` or ``multi-wall``.
    source : str
        ``"data/samples"`` or ``"cadquery"``.
    thicknesses : tuple of float
    """

    name: str
    model: object
    relations: np.ndarray
    kind: str
    source: str
    thicknesses: tuple = ()

    @property
    def reference(self) -> Composition:
        """Reference groups: the composition of the labels."""
        return compose(self.relations)


def samples_dir() -> Path | None:
    """``MIDSURF_SAMPLES`` or ``data/samples`` when it holds complete models, else None."""
    root = Path(os.environ.get("MIDSURF_SAMPLES", SAMPLES_DIR))
    return root if root.is_dir() and any(root.glob("*.json")) and any(root.glob("*.step")) else None


def shelled_box(length: float = 80.0, width: float = 60.0, height: float = 40.0, thickness: float = 2.0) -> Example:
    """An open box shelled inwards, labelled from its construction.

    Every inner face is the outer face offset by ``thickness``, so the pair (outer,
    inner) with parallel planes ``thickness`` apart and opposite normals is a support
    relation; the rim is lateral. The pairing uses only the construction (planes and
    offsets), not a pairing criterion.
    """
    import cadquery as cq

    from midsurf_lib.brep import model_from_shape

    solid = cq.Workplane().box(length, width, height).faces(">Z").shell(-thickness).val()
    model = model_from_shape(solid, name="shelled_box")
    normals = _face_normals(model)
    rel = []
    for i in range(model.n_faces):
        for j in range(i + 1, model.n_faces):
            opposite = float(normals[i] @ normals[j]) < -0.99
            gap = abs(float((model.centroid[j] - model.centroid[i]) @ normals[i]))
            if opposite and abs(gap - thickness) < 1e-6 * max(length, 1.0) + 1e-9:
                rel.append((i, j))
    return Example("shelled_box", model, np.array(rel, dtype=np.int64).reshape(-1, 2), "constant", "cadquery", (thickness,))


def _face_normals(model) -> np.ndarray:
    """Mean outward normal of each face from its area samples (planar faces: exact)."""
    n = np.asarray(model.sample_normals).mean(axis=1)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def load_example(name: str | None = None, max_faces: int | None = None) -> Example:
    """A labelled example: ``name`` from the samples, else the most telling one, else :func:`shelled_box`.

    Without a name: a multi-wall part before a variable one before a constant one, then
    the most support relations, then the fewest faces; ``max_faces`` skips larger samples
    (fast mode uses it).
    """
    root = samples_dir()
    if root is None:
        return shelled_box()
    from midsurf_lib.dataset import Dataset

    ds = Dataset(root)
    names = ds.names()
    if name is None:
        name = _pick(ds, names, max_faces)
    sample = ds.sample(name)
    model = sample.load_model()
    return Example(name, model, sample.relations, sample.meta.kind, "data/samples", tuple(sample.meta.thicknesses))


def _pick(ds, names, max_faces):
    """The most telling sample: multi-wall before variable before constant, then the most
    support relations, then the fewest faces (within ``max_faces`` when possible)."""
    metas = {n: ds.meta(n) for n in names}
    fits = [n for n in names if max_faces is None or (metas[n].n_faces or 0) <= max_faces] or names
    rank = {"multi-wall": 0, "variable": 1, "constant": 2}
    n_rel = {n: len(ds.sample(n).relations) for n in fits}
    return min(fits, key=lambda n: (rank.get(metas[n].kind, 3), -n_rel[n], metas[n].n_faces or 0, n))


def real_parts(max_faces: int | None = None) -> list[Path]:
    """STEP files of the real-part folder (``MIDSURF_REALDATA`` or ``../shared/realdata``), sorted; [] when absent."""
    root = Path(os.environ.get("MIDSURF_REALDATA", REALDATA_DIR))
    if not root.is_dir():
        return []
    files = sorted(root.glob("*.step"))
    if max_faces is None:
        return files
    from midsurf_lib.brep import face_map, read_step_shape

    return [f for f in files if face_map(read_step_shape(f)).Extent() <= max_faces]
