"""The MidSurf dataset format: reader, writer, validation, splits and statistics.

A dataset is one folder holding, per model ``NAME``:

``NAME.step``
    the solid (millimetres);
``NAME.txt``
    support relations, one per line: two face ids separated by whitespace or a comma,
    parentheses tolerated (``3 17``, ``3,17``, ``(3, 17)``); blank lines and ``#``
    comments are ignored; ids are 0-based canonical face ids (:mod:`midsurf_lib.brep`)
    unless read with ``one_based=True``;
``NAME.json``
    metadata: ``category`` (``constant`` | ``variable``), ``multi_wall`` (bool),
    ``generator``, ``parameters`` (dict), ``thicknesses`` (list of floats), optionally
    ``n_faces``;

plus ``split.json`` with ``{"train": [...], "val": [...], "test": [...]}``.

Writers are atomic (temporary file + rename) and write the JSON last, so a model whose
JSON exists is complete; :func:`write_sample` never leaves a half-written model behind.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from midsurf_lib.compose import Composition, compose
from midsurf_lib.errors import MidSurfError
from midsurf_lib.io import default_file_mode, write_bytes, write_text  # noqa: F401 - default_file_mode kept for old imports

__all__ = [
    "CATEGORIES",
    "ModelMeta",
    "Sample",
    "Dataset",
    "read_relations",
    "parse_relations",
    "write_relations",
    "write_sample",
    "write_split",
    "atomic_write_text",
    "atomic_write_bytes",
    "dataset_stats",
    "format_stats_table",
]

CATEGORIES = ("constant", "variable")
SPLITS = ("train", "val", "test")
_LINE = re.compile(r"^\(?\s*([+-]?\d+)\s*(?:,\s*|\s+)([+-]?\d+)\s*\)?$")


# ------------------------------------------------------------------ atomic file writes


# Safe writes live in :mod:`midsurf_lib.io`; these names stay for old imports.
atomic_write_bytes = write_bytes
atomic_write_text = write_text


# ---------------------------------------------------------------------- relations files


def parse_relations(
    text: str, where: str = "<relations>", n_faces: int | None = None, one_based: bool = False
) -> np.ndarray:
    """Parse support relations, validating every line.

    Parameters
    ----------
    text
        File content.
    where
        Name used in error messages (the file path).
    n_faces
        When given, ids must lie in ``0..n_faces-1`` (after the 1-based shift).
    one_based
        Ids in the text start at 1.

    Returns
    -------
    int array [R, 2]
        Relations with ``i < j``, in file order.

    Raises
    ------
    MidSurfError
        ``FILE:LINE: problem`` for a malformed line, a negative or out-of-range id,
        a self pair or a duplicate relation (either orientation).
    """
    seen: dict[tuple[int, int], int] = {}
    rows = []
    shift = 1 if one_based else 0
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        m = _LINE.match(line)
        if not m:
            raise MidSurfError(f"{where}:{lineno}: expected two face ids, got {raw.strip()!r}")
        a, b = int(m.group(1)) - shift, int(m.group(2)) - shift
        for v, txt in ((a, m.group(1)), (b, m.group(2))):
            if v < 0:
                base = "1-based" if one_based else "0-based"
                raise MidSurfError(f"{where}:{lineno}: face id {txt} is not a valid {base} id")
            if n_faces is not None and v >= n_faces:
                raise MidSurfError(
                    f"{where}:{lineno}: face id {txt} out of range (model has {n_faces} faces)"
                )
        if a == b:
            raise MidSurfError(f"{where}:{lineno}: self pair ({m.group(1)}, {m.group(2)})")
        key = (min(a, b), max(a, b))
        if key in seen:
            raise MidSurfError(f"{where}:{lineno}: duplicate relation {key} (first on line {seen[key]})")
        seen[key] = lineno
        rows.append(key)
    return np.array(rows, dtype=np.int64).reshape(-1, 2)


def read_relations(path: str | os.PathLike, n_faces: int | None = None, one_based: bool = False) -> np.ndarray:
    """Read and validate a ``NAME.txt`` support-relation file (see :func:`parse_relations`)."""
    path = Path(path)
    if not path.exists():
        raise MidSurfError(f"{path}: relation file not found")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise MidSurfError(f"{path}: unreadable relation file ({exc.strerror if isinstance(exc, OSError) else 'not UTF-8 text'})") from None
    return parse_relations(text, str(path), n_faces, one_based)


def write_relations(path: str | os.PathLike, relations: Iterable, one_based: bool = False) -> Path:
    """Write relations, one ``i j`` per line, sorted, atomically."""
    arr = np.asarray(list(relations) if not isinstance(relations, np.ndarray) else relations, dtype=np.int64)
    arr = np.sort(arr.reshape(-1, 2), axis=1)
    if len(arr):
        arr = np.unique(arr, axis=0)
    shift = 1 if one_based else 0
    text = "".join(f"{a + shift} {b + shift}\n" for a, b in arr)
    return atomic_write_text(path, text)


# --------------------------------------------------------------------------- metadata


@dataclass(frozen=True)
class ModelMeta:
    """Per-model metadata (``NAME.json``)."""

    category: str
    multi_wall: bool = False
    generator: str = "manual"
    parameters: dict = field(default_factory=dict)
    thicknesses: tuple = ()
    n_faces: int | None = None
    extra: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.category not in CATEGORIES:
            raise MidSurfError(f"category must be one of {CATEGORIES}, got {self.category!r}")
        if self.multi_wall and self.category != "variable":
            raise MidSurfError("multi_wall models are a subset of the variable category")

    @property
    def kind(self) -> str:
        """``constant``, ``variable`` or ``multi-wall`` (the finest category)."""
        return "multi-wall" if self.multi_wall else self.category

    def to_json(self) -> dict:
        d = asdict(self)
        d["thicknesses"] = [float(t) for t in self.thicknesses]
        extra = d.pop("extra")
        d.update(extra)
        return d

    @classmethod
    def from_json(cls, d: dict, where: str = "<meta>") -> "ModelMeta":
        if "category" not in d:
            raise MidSurfError(f"{where}: metadata has no 'category'")
        known = {"category", "multi_wall", "generator", "parameters", "thicknesses", "n_faces"}
        try:
            return cls(
                category=d["category"],
                multi_wall=bool(d.get("multi_wall", False)),
                generator=str(d.get("generator", "manual")),
                parameters=dict(d.get("parameters", {})),
                thicknesses=tuple(float(t) for t in d.get("thicknesses", ())),
                n_faces=d.get("n_faces"),
                extra={k: v for k, v in d.items() if k not in known},
            )
        except MidSurfError as exc:
            raise MidSurfError(f"{where}: {exc}") from None


@dataclass(frozen=True)
class Sample:
    """One model of a dataset: paths, relations and metadata (geometry loaded lazily)."""

    name: str
    step_path: Path
    relations: np.ndarray
    meta: ModelMeta

    def load_model(self, **kw):
        """Load the solid as a :class:`midsurf_lib.brep.Model`."""
        from midsurf_lib.brep import load_step

        model = load_step(self.step_path, name=self.name, **kw)
        if len(self.relations) and int(self.relations.max()) >= model.n_faces:
            raise MidSurfError(
                f"{self.step_path.with_suffix('.txt')}: face id {int(self.relations.max())} out of range "
                f"(model has {model.n_faces} faces)"
            )
        return model

    def reference(self) -> Composition:
        """Reference groups: the composition of the labelled relations."""
        return compose(self.relations)


# ---------------------------------------------------------------------------- dataset


class Dataset:
    """A MidSurf-format folder: per model ``NAME.step``, ``NAME.txt`` and ``NAME.json``, plus ``split.json``.

    Parameters
    ----------
    root
        The folder.
    one_based
        Relation files use 1-based ids.

    Raises
    ------
    MidSurfError
        The folder does not exist.

    Examples
    --------
    >>> ds = Dataset("data/samples")                          # doctest: +SKIP
    >>> len(ds), ds.names()[:2]                               # doctest: +SKIP
    (12, ['synth_00000', 'synth_00001'])
    >>> sample = ds.sample("synth_00000")                     # doctest: +SKIP
    >>> sample.meta.kind, len(sample.relations), len(sample.reference().groups)  # doctest: +SKIP
    ('constant', 6, 6)
    """

    def __init__(self, root: str | os.PathLike, one_based: bool = False):
        self.root = Path(root)
        self.one_based = one_based
        if not self.root.is_dir():
            raise MidSurfError(f"{self.root}: dataset folder not found")

    def names(self) -> list[str]:
        """Names of complete models (STEP, TXT and JSON present), sorted."""
        out = []
        for p in sorted(self.root.glob("*.json")):
            if p.name == "split.json":
                continue
            if p.with_suffix(".step").exists() and p.with_suffix(".txt").exists():
                out.append(p.stem)
        return out

    def incomplete(self) -> list[Path]:
        """Files missing from models that have a ``NAME.json`` (a model is complete only with
        all three; the writers put the JSON last, so these are damaged, not half-written)."""
        missing = []
        for p in sorted(self.root.glob("*.json")):
            if p.name == "split.json":
                continue
            missing += [q for q in (p.with_suffix(".step"), p.with_suffix(".txt")) if not q.exists()]
        return missing

    def __len__(self) -> int:
        return len(self.names())

    def split(self) -> dict[str, list[str]]:
        """The ``split.json`` lists (every name must exist)."""
        path = self.root / "split.json"
        if not path.exists():
            raise MidSurfError(f"{path}: split file not found")
        data = _read_json_object(path)
        names = set(self.names())
        out = {}
        for key in SPLITS:
            lst = data.get(key, [])
            if not isinstance(lst, list) or not all(isinstance(n, str) for n in lst):
                raise MidSurfError(f"{path}: split '{key}' is not a list of model names")
            missing = [n for n in lst if n not in names]
            if missing:
                raise MidSurfError(f"{path}: split '{key}' names missing models: {missing[:5]}")
            out[key] = lst
        seen: dict[str, str] = {}
        for key, lst in out.items():
            for n in lst:
                if n in seen:
                    raise MidSurfError(f"{path}: model {n} is in both '{seen[n]}' and '{key}'")
                seen[n] = key
        return out

    def meta(self, name: str) -> ModelMeta:
        path = self.root / f"{name}.json"
        if not path.exists():
            raise MidSurfError(f"{path}: metadata file not found")
        return ModelMeta.from_json(_read_json_object(path), str(path))

    def sample(self, name: str) -> Sample:
        """Relations and metadata of one model (validated; ids checked against ``n_faces``)."""
        meta = self.meta(name)
        step = self.root / f"{name}.step"
        if not step.exists():
            raise MidSurfError(f"{step}: STEP file not found")
        rel = read_relations(self.root / f"{name}.txt", n_faces=meta.n_faces, one_based=self.one_based)
        return Sample(name=name, step_path=step, relations=rel, meta=meta)

    def samples(self, split: str | None = None) -> list[Sample]:
        names = self.split()[split] if split else self.names()
        return [self.sample(n) for n in names]


def _read_json_object(path: Path) -> dict:
    """A JSON object from ``path``; any unreadable, non-UTF-8, invalid or non-object file is an error."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        why = exc.strerror if isinstance(exc, OSError) else f"invalid JSON ({exc})"
        raise MidSurfError(f"{path}: {why}") from None
    if not isinstance(data, dict):
        raise MidSurfError(f"{path}: expected a JSON object, got {type(data).__name__}")
    return data


def write_sample(
    root: str | os.PathLike,
    name: str,
    shape: Any,
    relations: Iterable,
    meta: ModelMeta,
) -> Path:
    """Write one model (STEP, then TXT, then JSON last), each file atomically.

    ``shape`` is an OCP/cadquery solid or the path of an existing STEP file to copy.
    Returns the JSON path.
    """
    from midsurf_lib.brep import save_step

    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    step = root / f"{name}.step"
    if isinstance(shape, (str, os.PathLike)):
        atomic_write_bytes(step, Path(shape).read_bytes())
    else:
        save_step(shape, step)
    write_relations(root / f"{name}.txt", relations)
    return atomic_write_text(root / f"{name}.json", json.dumps(meta.to_json(), indent=1, sort_keys=True) + "\n")


def write_split(root: str | os.PathLike, split: dict[str, Sequence[str]]) -> Path:
    """Write ``split.json`` atomically."""
    data = {k: list(split.get(k, [])) for k in SPLITS}
    return atomic_write_text(Path(root) / "split.json", json.dumps(data, indent=1) + "\n")


# ------------------------------------------------------------------------- statistics


def dataset_stats(root: str | os.PathLike, n_faces_from_step: bool = False) -> dict:
    """The statistics of the paper's Table 1 for a dataset folder.

    Face counts come from the metadata's ``n_faces`` when present, otherwise (or with
    ``n_faces_from_step``) from loading the STEP file's canonical face map.
    """
    ds = Dataset(root)
    missing = ds.incomplete()
    if missing:
        more = f" (and {len(missing) - 1} more missing file(s))" if len(missing) > 1 else ""
        what = "relation file" if missing[0].suffix == ".txt" else "STEP file"
        raise MidSurfError(f"{missing[0]}: {what} not found, but {missing[0].with_suffix('.json').name} exists{more}")
    names = ds.names()
    if not names:
        raise MidSurfError(f"{ds.root}: no complete models (NAME.step + NAME.txt + NAME.json)")
    faces, rels, cats, multi = [], [], [], []
    for n in names:
        s = ds.sample(n)
        nf = s.meta.n_faces
        if nf is None or n_faces_from_step:
            from midsurf_lib.brep import face_map, read_step_shape, select_solid

            nf = face_map(select_solid(read_step_shape(s.step_path), str(s.step_path), None)).Extent()
        faces.append(int(nf))
        rels.append(len(s.relations))
        cats.append(s.meta.category)
        multi.append(bool(s.meta.multi_wall))
    faces_a, rels_a = np.array(faces), np.array(rels)
    out = {
        "models": len(names),
        "faces_total": int(faces_a.sum()),
        "relations_total": int(rels_a.sum()),
        "faces_min": int(faces_a.min()),
        "faces_max": int(faces_a.max()),
        "faces_mean": float(faces_a.mean()),
        "relations_min": int(rels_a.min()),
        "relations_max": int(rels_a.max()),
        "relations_mean": float(rels_a.mean()),
        "constant": cats.count("constant"),
        "variable": cats.count("variable"),
        "multi_wall": int(sum(multi)),
    }
    if (ds.root / "split.json").exists():
        out["split"] = {k: len(v) for k, v in ds.split().items()}  # a broken split is an error
    else:
        out["split"] = None
    return out


def format_stats_table(stats: dict) -> str:
    """Markdown table in the layout of the paper's Table 1."""
    n = stats["models"]

    def pct(k):
        return f"{stats[k]:,} ({100.0 * stats[k] / n:.1f}%)"

    sp = stats.get("split")
    split_txt = " / ".join(f"{sp[k]:,}" for k in SPLITS) if sp else "(no split.json)"
    rows = [
        ("Total models", f"{n:,}"),
        ("Total faces", f"{stats['faces_total']:,}"),
        ("Total annotated support relations", f"{stats['relations_total']:,}"),
        ("Faces per model (min / max / mean)", f"{stats['faces_min']} / {stats['faces_max']} / {stats['faces_mean']:.1f}"),
        (
            "Support relations per model (min / max / mean)",
            f"{stats['relations_min']} / {stats['relations_max']} / {stats['relations_mean']:.1f}",
        ),
        ("Constant-thickness models", pct("constant")),
        ("Variable-thickness models", pct("variable")),
        ("Multi-wall-thickness models (subset of variable)", pct("multi_wall")),
        ("Train / Val / Test split", split_txt),
    ]
    w = max(len(r[0]) for r in rows)
    lines = [f"| {'Metric'.ljust(w)} | Value |", f"|{'-' * (w + 2)}|-------|"]
    lines += [f"| {k.ljust(w)} | {v} |" for k, v in rows]
    return "\n".join(lines)
