"""Reproducible generation of the synthetic MidSurf benchmark.

Model ``i`` of a run with seed ``s`` is a pure function of ``(s, i)``: attempt ``a``
draws the kind, the family and its parameters from ``np.random.default_rng([s, i, a])``,
builds and labels the part, and is rejected (next attempt) when the build fails, the
solid is invalid, the face count leaves ``[min_faces, max_faces]``, the relation count
leaves ``[1, max_relations]``, the result is not exactly one solid, the composed reference groups are not bipartite, or the
achieved kind differs from the drawn one. Duplicates and near-duplicates (same face
count, volume and area within one quantisation bin of an earlier model, see
:func:`dedup_key`) are regenerated with the next attempt; the earlier index wins, so the
result does not depend on the number of processes.

Files are written with :func:`midsurf_lib.dataset.write_sample` (atomic, JSON last), so a
killed run leaves complete models or no model; rerunning the same command continues
where it stopped and gives byte-identical files.

Two generators share this machinery (:data:`GENERATORS`, ``GenerateConfig.generator``):
``synth-2`` (the eight benchmark families, the paper's Table 1 shape) and ``synth-4``
(real-like moulded shells and bent sheet metal, :mod:`~midsurf_lib.synth.moulded`,
:mod:`~midsurf_lib.synth.bent_sheet`, :mod:`~midsurf_lib.synth.sheet_tray`), whose labels
also pass the convention's thinness and backing rules
(:func:`~midsurf_lib.synth.wall_extent.apply_extent_rule`). ``synth-4`` draws the family
first and then a kind from that family's own shares.
"""

from __future__ import annotations

import json
import math
import multiprocessing as mp
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import numpy as np

from OCP.BRepCheck import BRepCheck_Analyzer
from OCP.BRepGProp import BRepGProp
from OCP.GProp import GProp_GProps
from OCP.TopAbs import TopAbs_SOLID
from OCP.TopExp import TopExp
from OCP.TopTools import TopTools_IndexedMapOfShape

from midsurf_lib.compose import compose
from midsurf_lib.dataset import SPLITS, ModelMeta, dataset_stats, format_stats_table, write_sample, write_split
from midsurf_lib.errors import MidSurfError
from midsurf_lib.synth.common import KINDS, MULTI_WALL_RATIO, VARIABLE_RATIO, params_dict
from midsurf_lib.synth.labels import LabelResult, RayConfig, WallBook, label_part
from midsurf_lib.synth.meshrays import MeshRays
from midsurf_lib.synth.registry import FAMILIES, FAMILY_KINDS, FAMILY_WEIGHTS, GENERATOR_VERSION, GENERATORS, KIND_PROBS, GeneratorSpec
from midsurf_lib.synth.wall_extent import apply_extent_rule

__all__ = [
    "FAMILIES",
    "FAMILY_KINDS",
    "FAMILY_WEIGHTS",
    "KIND_PROBS",
    "GENERATOR_VERSION",
    "GENERATORS",
    "GeneratorSpec",
    "GenerateConfig",
    "config_for",
    "label_construction",
    "GeneratedModel",
    "build_model",
    "classify",
    "dedup_key",
    "stratified_split",
    "generate",
    "make_samples",
    "model_name",
]

#: Salt of the split RNG (so the split does not reuse a model's stream).
SPLIT_SALT = 7919
#: Relative bin width of the near-duplicate key (volume and area).
DEDUP_REL_BIN = 0.01
#: Salt of the per-index kind/family stream (``kind_per_index``).
KIND_SALT = 104729
#: Digits kept for floats written to the metadata.
META_DIGITS = 6


@dataclass(frozen=True)
class GenerateConfig:
    """Settings of a generation run.

    Attributes
    ----------
    n : int
        Number of models.
    seed : int
        Master seed; model ``i`` depends on ``(seed, i)`` only.
    small : bool
        Draw small parts (few features) and cap faces at ``small_max_faces``.
    cover : bool
        Cycle through every family (and every kind it supports) instead of drawing
        them, so a handful of models covers all families and kinds.
    kind_per_index : bool
        Draw kind and family once per index (from ``default_rng([seed, index,
        KIND_SALT])``) and only the parameters per attempt (the default), so the kinds
        and families follow :data:`KIND_PROBS` and :data:`FAMILY_WEIGHTS`. With ``False``
        (generator ``synth-1``'s behaviour) every attempt redraws the kind too, so kinds
        whose attempts are rejected more often (variable, multi-wall) end up below
        :data:`KIND_PROBS`.
    min_faces, max_faces, small_max_faces : int
        Face-count bounds (rejected and redrawn outside).
    max_relations : int
        Largest number of relations per model (the paper's maximum is 91).
    max_attempts : int
        Attempts per index before giving up (an error).
    fractions : tuple of float
        Train / val / test fractions of the stratified split.
    ray : RayConfig
        Ray-test settings of the labels.
    generator : str
        Key of :data:`GENERATORS` (``synth-2`` or ``synth-4``); build configs for
        ``synth-4`` with :func:`config_for`, which applies its face and relation bounds.
    """

    n: int = 1575
    seed: int = 0
    small: bool = False
    cover: bool = False
    kind_per_index: bool = True
    min_faces: int = 3
    max_faces: int = 250
    small_max_faces: int = 60
    max_relations: int = 91
    max_attempts: int = 40
    fractions: tuple = (0.70, 0.15, 0.15)
    ray: RayConfig = field(default_factory=RayConfig)
    generator: str = "synth-2"

    @property
    def face_cap(self) -> int:
        return self.small_max_faces if self.small else self.max_faces

    @property
    def spec(self) -> GeneratorSpec:
        try:
            return GENERATORS[self.generator]
        except KeyError:
            raise MidSurfError(f"unknown generator {self.generator!r}; known: {', '.join(GENERATORS)}") from None


def config_for(generator: str = "synth-2", **kw) -> GenerateConfig:
    """A :class:`GenerateConfig` for ``generator`` with its default bounds, overridden by ``kw``."""
    if generator not in GENERATORS:
        raise MidSurfError(f"unknown generator {generator!r}; known: {', '.join(GENERATORS)}")
    return GenerateConfig(**{**GENERATORS[generator].defaults, **kw, "generator": generator})


@dataclass(frozen=True)
class GeneratedModel:
    """One accepted model, ready to be written."""

    index: int
    attempt: int
    shape: object
    relations: np.ndarray
    meta: ModelMeta
    key: tuple


def model_name(index: int) -> str:
    """File stem of model ``index``."""
    return f"synth_{index:05d}"


def classify(book: WallBook, walls) -> tuple[str, list[float]]:
    """Kind of a part from the walls its relations use, and their nominal thicknesses.

    ``multi-wall`` when two nominal thicknesses differ by :data:`MULTI_WALL_RATIO`,
    ``variable`` when a wall is tapered or two nominals differ by more than
    :data:`VARIABLE_RATIO`, ``constant`` otherwise.
    """
    used = sorted(set(int(w) for w in walls))
    if not used:
        return "constant", []
    noms = [book[w].nominal for w in used]
    ratio = max(noms) / min(noms)
    thick = sorted({round(t, 4) for t in noms})
    if ratio >= MULTI_WALL_RATIO:
        return "multi-wall", thick
    if ratio > VARIABLE_RATIO or any(book[w].tapered for w in used):
        return "variable", thick
    return "constant", thick


def _n_solids(shape) -> int:
    m = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_SOLID, m)
    return m.Extent()


def _mass(shape) -> tuple[float, float]:
    vp, sp = GProp_GProps(), GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, vp)
    BRepGProp.SurfaceProperties_s(shape, sp)
    return abs(float(vp.Mass())), float(sp.Mass())


def dedup_key(n_faces: int, volume: float, area: float) -> tuple[int, int, int]:
    """Near-duplicate key: face count and log-binned volume and area.

    Two models are near-duplicates when their face counts are equal and their volume
    and area bins differ by at most one (see :func:`_neighbours`).
    """
    step = math.log1p(DEDUP_REL_BIN)
    return (int(n_faces), int(math.floor(math.log(max(volume, 1e-12)) / step)), int(math.floor(math.log(max(area, 1e-12)) / step)))


def _neighbours(key: tuple) -> Iterator[tuple]:
    n, v, a = key
    for dv in (-1, 0, 1):
        for da in (-1, 0, 1):
            yield (n, v + dv, a + da)


def _draw_kind_family(rng: np.random.Generator, index: int, cfg: GenerateConfig) -> tuple[str, str]:
    spec = cfg.spec
    names = list(spec.families)
    if cfg.cover:
        fam = names[index % len(names)]
        kinds = spec.family_kinds[fam]
        kind = KINDS[(index // len(names)) % len(KINDS)] if spec.family_kind_probs else KINDS[index % len(KINDS)]
        if kind not in kinds:
            kind = kinds[index % len(kinds)]
        return kind, fam
    if spec.family_kind_probs:
        w = np.array([spec.family_weights[f] for f in names])
        fam = names[int(rng.choice(len(names), p=w / w.sum()))]
        probs = spec.family_kind_probs[fam]
        kind = KINDS[int(rng.choice(len(KINDS), p=[probs[k] for k in KINDS]))]
        return kind, fam
    kind = KINDS[int(rng.choice(len(KINDS), p=[KIND_PROBS[k] for k in KINDS]))]
    fams = [f for f in names if kind in spec.family_kinds[f]]
    w = np.array([spec.family_weights[f] for f in fams])
    fam = fams[int(rng.choice(len(fams), p=w / w.sum()))]
    return kind, fam


def _round(x):
    return round(float(x), META_DIGITS)


def label_construction(part, spec: GeneratorSpec, ray: RayConfig = RayConfig()) -> tuple[LabelResult, list]:
    """The labels of a built part as ``spec`` makes them: ray test, then (``synth-4``) rule R1.

    Returns the labels and the relations R1 dropped (empty without ``extent_rule``).
    """
    ts = part.shape
    cast = MeshRays(ts, ray, min(w.t_lo for w in part.book.walls)) if spec.mesh_rays and len(part.book) else None
    res = label_part(ts, part.book, ray, cast=cast)
    if not spec.extent_rule:
        return res, []
    return apply_extent_rule(ts, part.book, res)


def try_build(seed: int, index: int, attempt: int, cfg: GenerateConfig) -> GeneratedModel | None:
    """Attempt ``attempt`` of model ``index``; ``None`` when rejected (see module docstring)."""
    rng = np.random.default_rng([seed, index, attempt])
    if cfg.kind_per_index:
        kind, fam = _draw_kind_family(np.random.default_rng([seed, index, KIND_SALT]), index, cfg)
    else:
        kind, fam = _draw_kind_family(rng, index, cfg)
    spec = cfg.spec
    module = spec.families[fam]
    try:
        params = module.sample(rng, kind, cfg.small)
        part = module.build(params)
    except Exception:  # OCCT raises Standard_Failure subclasses; a failed build is a rejection
        return None
    ts = part.shape
    n_faces = ts.n_faces
    if not (cfg.min_faces <= n_faces <= cfg.face_cap):
        return None
    if _n_solids(ts.shape) != 1:  # a cut can sever a piece (notch across a tab, vents across a lip)
        return None
    if not BRepCheck_Analyzer(ts.shape).IsValid():
        return None
    res, dropped = label_construction(part, spec, cfg.ray)
    n_rel = len(res.relations)
    if not (1 <= n_rel <= cfg.max_relations):
        return None
    if not compose(res.relations).is_valid:
        return None
    got, thick = classify(part.book, res.walls)
    if got != kind:
        return None
    volume, area = _mass(ts.shape)
    key = dedup_key(n_faces, volume, area)
    meta = ModelMeta(
        category="constant" if kind == "constant" else "variable",
        multi_wall=kind == "multi-wall",
        generator=fam,
        parameters=params_dict(params),
        thicknesses=tuple(thick),
        n_faces=n_faces,
        extra=_extra(seed, index, attempt, kind, res, part.book, volume, area, key, spec, fam, dropped),
    )
    return GeneratedModel(index, attempt, ts.shape, res.relations, meta, key)


def _extra(seed, index, attempt, kind, res: LabelResult, book: WallBook, volume, area, key,
           spec: GeneratorSpec = GENERATORS["synth-2"], family: str = "", dropped: list = ()) -> dict:
    out = {
        "kind": kind,
        "seed": int(seed),
        "index": int(index),
        "attempt": int(attempt),
        "generator_version": spec.version,
        "label_rule": spec.label_rule,
        "volume": _round(volume),
        "area": _round(area),
        "dedup_key": list(key),
        "lateral_faces": [int(i) for i in res.lateral],
        "face_tags": res.face_tags,
        "relation_walls": [int(w) for w in res.walls],
        "relation_thickness": [[_round(a), _round(b)] for a, b in res.thickness],
        "relation_max_angle_deg": [_round(math.degrees(a)) for a in res.max_angle],
        "relation_scores": [[_round(a), _round(b)] for a, b in res.scores],
        "n_candidates": int(res.n_candidates),
        "walls": [
            {"t_lo": _round(w.t_lo), "t_hi": _round(w.t_hi), "max_angle_deg": _round(math.degrees(w.max_angle)), "kind": w.kind}
            for w in book.walls
        ],
    }
    if spec.extent_rule:  # synth-4 only: synth-2's metadata stays byte-identical
        out["family"] = family
        out["extent_dropped"] = list(dropped)
    return out


def build_model(seed: int, index: int, cfg: GenerateConfig = GenerateConfig(), first_attempt: int = 0) -> GeneratedModel:
    """The first accepted attempt of model ``index`` from ``first_attempt`` on.

    Raises
    ------
    MidSurfError
        No attempt was accepted within ``cfg.max_attempts``.
    """
    for attempt in range(first_attempt, first_attempt + cfg.max_attempts):
        m = try_build(seed, index, attempt, cfg)
        if m is not None:
            return m
    raise MidSurfError(f"model {index} (seed {seed}): no valid part in {cfg.max_attempts} attempts")


def _write(root: Path, m: GeneratedModel) -> None:
    name = model_name(m.index)
    js = root / f"{name}.json"
    if js.exists():  # replacing a model: drop its completeness marker first
        js.unlink()
    write_sample(root, name, m.shape, m.relations, m.meta)


def _worker(args) -> tuple[int, int, tuple]:
    root, seed, index, cfg = args
    m = build_model(seed, index, cfg)
    _write(Path(root), m)
    return index, m.attempt, m.key


def _existing(root: Path, index: int):
    js = root / f"{model_name(index)}.json"
    if not js.exists() or not js.with_suffix(".step").exists() or not js.with_suffix(".txt").exists():
        return None
    try:
        d = json.loads(js.read_text())
        return int(d["attempt"]), tuple(d["dedup_key"]), d["kind"]
    except (json.JSONDecodeError, KeyError, TypeError, ValueError):
        return None


def _clean_partial(root: Path, n: int) -> None:
    """Remove temporary files of a killed run and models whose JSON is missing."""
    for p in root.glob("synth_*.tmp"):
        p.unlink()
    for p in list(root.glob("synth_*.step")) + list(root.glob("synth_*.txt")):
        if not p.with_suffix(".json").exists():
            p.unlink()


def stratified_split(kinds: dict[str, str], fractions=(0.70, 0.15, 0.15), seed: int = 0) -> dict[str, list[str]]:
    """Split model names stratified by kind.

    Totals are ``n_val = ceil(f_val * N)``, ``n_test = floor(f_test * N)`` and the rest
    train (1,102 / 237 / 236 for N = 1,575); each kind gets its proportional share,
    the remainders going to the kinds with the largest fractional parts.
    """
    names = sorted(kinds)
    N = len(names)
    f_train, f_val, f_test = fractions
    totals = {"val": math.ceil(f_val * N - 1e-9), "test": math.floor(f_test * N + 1e-9)}
    by_kind = {k: [n for n in names if kinds[n] == k] for k in KINDS}
    quota = {k: {} for k in KINDS}
    for split, total in totals.items():
        exact = {k: len(by_kind[k]) * total / N if N else 0 for k in KINDS}
        base = {k: math.floor(v) for k, v in exact.items()}
        left = total - sum(base.values())
        order = sorted(KINDS, key=lambda k: (-(exact[k] - base[k]), KINDS.index(k)))
        for k in order[:left]:
            base[k] += 1
        for k in KINDS:
            quota[k][split] = base[k]
    rng = np.random.default_rng([seed, SPLIT_SALT])
    out = {s: [] for s in SPLITS}
    for k in KINDS:
        lst = list(by_kind[k])
        perm = rng.permutation(len(lst))
        lst = [lst[i] for i in perm]
        nt, nv = quota[k]["test"], quota[k]["val"]
        out["test"] += lst[:nt]
        out["val"] += lst[nt:nt + nv]
        out["train"] += lst[nt + nv:]
    return {s: sorted(v) for s, v in out.items()}


def generate(out: str | os.PathLike, cfg: GenerateConfig = GenerateConfig(), jobs: int = 1, progress: bool = True) -> dict:
    """Generate (or finish generating) a dataset folder and write ``split.json``.

    Parameters
    ----------
    out
        Destination folder (created; an interrupted run there is resumed).
    cfg
        What to generate.
    jobs
        Worker processes.
    progress
        Show a tqdm progress bar.

    Returns
    -------
    dict
        ``stats`` (:func:`midsurf_lib.dataset.dataset_stats`), ``table`` (Markdown),
        ``seconds``, ``built`` (models built in this run) and ``regenerated``
        (duplicates replaced).
    """
    from midsurf_lib.io import check_output_dir

    root = Path(out)
    if cfg.n < 1:  # checked before the folder is created, so nothing is left behind
        raise MidSurfError(f"{root}: the number of models must be at least 1, got {cfg.n} (nothing generated)")
    check_output_dir(root)
    root.mkdir(parents=True, exist_ok=True)
    _clean_partial(root, cfg.n)
    t0 = time.perf_counter()
    done = {i: e for i in range(cfg.n) if (e := _existing(root, i)) is not None}
    todo = [i for i in range(cfg.n) if i not in done]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=cfg.n, initial=len(done), desc="generate", unit="model", smoothing=0.05)
    results = dict(done)
    built = 0
    if todo:
        args = [(str(root), cfg.seed, i, cfg) for i in todo]
        if jobs > 1:
            ctx = mp.get_context("fork")
            with ctx.Pool(jobs, maxtasksperchild=50) as pool:
                for index, attempt, key in pool.imap_unordered(_worker, args, chunksize=1):
                    results[index] = (attempt, key, None)
                    built += 1
                    if bar:
                        bar.update(1)
        else:
            for a in args:
                index, attempt, key = _worker(a)
                results[index] = (attempt, key, None)
                built += 1
                if bar:
                    bar.update(1)
    if bar:
        bar.close()
    # dedup in index order: the earlier model keeps its place
    seen: set = set()
    regenerated = 0
    for i in range(cfg.n):
        attempt, key, _ = results[i]
        key = tuple(key)
        while any(k in seen for k in _neighbours(key)):
            m = build_model(cfg.seed, i, cfg, first_attempt=attempt + 1)
            _write(root, m)
            attempt, key = m.attempt, m.key
            regenerated += 1
        seen.add(key)
    kinds = {}
    for i in range(cfg.n):
        d = json.loads((root / f"{model_name(i)}.json").read_text())
        kinds[model_name(i)] = d["kind"]
    write_split(root, stratified_split(kinds, cfg.fractions, cfg.seed))
    seconds = time.perf_counter() - t0
    stats = dataset_stats(root)
    return {"stats": stats, "table": format_stats_table(stats), "seconds": seconds, "built": built, "regenerated": regenerated}


#: The committed sample set: ``midsurf data generate --out data/samples --n 12 --seed 7 --small --cover --split 0.5,0.25,0.25``.
SAMPLES_CONFIG = GenerateConfig(n=12, seed=7, small=True, cover=True, fractions=(0.5, 0.25, 0.25))


def make_samples(out: str | os.PathLike = "data/samples", jobs: int = 1, progress: bool = False) -> dict:
    """Generate the small committed sample set (every family and kind, 6/3/3 split)."""
    return generate(out, SAMPLES_CONFIG, jobs=jobs, progress=progress)
