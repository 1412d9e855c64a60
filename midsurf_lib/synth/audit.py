"""Audit of a MidSurf-format dataset: label invariants on every model, and renders.

Checks per model (read back from the files, independent of the generator's in-memory
shapes):

* the STEP file holds one solid whose face count equals the metadata's ``n_faces``, and
  every relation id is in range (no self pairs, no duplicates);
* the reference groups (composition of the relations) are bipartite;
* faces the generator tagged lateral (``lateral_faces`` in the metadata) are unpaired;
* every relation passes the ray test on the reloaded solid: from one face of the pair,
  rays along the inward normal first hit the other face with antiparallel normals (within
  the designed angle) at the designed thickness (``relation_thickness``). Datasets without
  that metadata (the real MidSurf set) get the antiparallel check with any distance.

:func:`render_model` draws a model with every reference group in its own colour (side A
saturated, side B lighter), lateral faces grey and non-bipartite faces red, from two
opposite viewpoints.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from midsurf_lib.brep import select_solid, face_map, read_step_shape
from midsurf_lib.compose import compose
from midsurf_lib.dataset import Dataset
from midsurf_lib.errors import MidSurfError
from midsurf_lib.synth.labels import RayConfig, Wall, _Caster, cast_face_rays, pair_score

__all__ = ["AuditConfig", "ModelAudit", "audit_model", "audit_dataset", "render_model", "format_audit"]

#: Thickness range used for relations without designed thickness (real data).
UNKNOWN_THICKNESS = (1e-3, 1e6)
#: Normal mismatch allowed for relations without designed angle (degrees).
UNKNOWN_ANGLE_DEG = 10.0


@dataclass(frozen=True)
class AuditConfig:
    """Audit settings.

    Attributes
    ----------
    ray : RayConfig
        Ray-test settings (the generator's by default).
    min_score : float
        A relation passes when ``max(s_ij, s_ji)`` reaches this (any supporting sample
        by default: the generator already applied its own threshold).
    """

    ray: RayConfig = field(default_factory=RayConfig)
    min_score: float = 1e-9


@dataclass(frozen=True)
class ModelAudit:
    """Result of :func:`audit_model`."""

    name: str
    n_faces: int
    n_relations: int
    n_groups: int
    problems: tuple

    @property
    def ok(self) -> bool:
        return not self.problems


def audit_model(ds: Dataset, name: str, cfg: AuditConfig = AuditConfig()) -> ModelAudit:
    """Check the invariants of one model (see the module docstring)."""
    problems: list[str] = []
    try:
        sample = ds.sample(name)
    except MidSurfError as exc:
        return ModelAudit(name, 0, 0, 0, (str(exc),))
    meta = sample.meta
    rel = sample.relations
    try:
        solid = select_solid(read_step_shape(sample.step_path), str(sample.step_path), None)
    except MidSurfError as exc:
        return ModelAudit(name, 0, len(rel), 0, (str(exc),))
    fmap = face_map(solid)
    n = fmap.Extent()
    if meta.n_faces is not None and meta.n_faces != n:
        problems.append(f"n_faces in metadata {meta.n_faces} != {n} faces in the STEP file")
    if len(rel) and (rel.min() < 0 or rel.max() >= n):
        problems.append(f"relation ids out of range 0..{n - 1}")
        return ModelAudit(name, n, len(rel), 0, tuple(problems))
    comp = compose(rel)
    if not comp.is_valid:
        problems.append(f"reference groups not bipartite: {len(comp.non_bipartite)} bad component(s)")
    lateral = set(meta.extra.get("lateral_faces", ()))
    paired = set(int(f) for f in rel.ravel())
    if lateral & paired:
        problems.append(f"lateral faces paired: {sorted(lateral & paired)[:8]}")
    thick = meta.extra.get("relation_thickness")
    angles = meta.extra.get("relation_max_angle_deg")
    caster = _Caster(solid, fmap)
    rays = {}
    for k, (a, b) in enumerate(rel):
        a, b = int(a), int(b)
        if thick is not None and k < len(thick):
            wall = Wall(float(thick[k][0]), float(thick[k][1]), math.radians(float(angles[k]) if angles else 0.0))
        else:
            wall = Wall(*UNKNOWN_THICKNESS, max_angle=math.radians(UNKNOWN_ANGLE_DEG))
        for f in (a, b):
            if f not in rays:
                rays[f] = cast_face_rays(caster, f, cfg.ray)
        s = max(pair_score(rays[a], b, wall, cfg.ray), pair_score(rays[b], a, wall, cfg.ray))
        if s < cfg.min_score:
            problems.append(f"relation ({a}, {b}): no antiparallel hit at the designed thickness")
    return ModelAudit(name, n, len(rel), len(comp.groups), tuple(problems))


def _audit_one(args):
    root, name, cfg = args
    return audit_model(Dataset(root), name, cfg)


def audit_dataset(root, cfg: AuditConfig = AuditConfig(), jobs: int = 1, progress: bool = True,
                  render: int = 0, png_dir=None, seed: int = 0) -> dict:
    """Audit every model of a folder; optionally render ``render`` models to ``png_dir``.

    Returns
    -------
    dict
        ``models`` (list of :class:`ModelAudit`), ``failed`` (names), ``split_ok``
        (bool, with ``split_problem``), ``renders`` (PNG paths).
    """
    ds = Dataset(root)
    names = ds.names()
    if not names:
        raise MidSurfError(f"{ds.root}: no complete models to audit")
    args = [(str(ds.root), n, cfg) for n in names]
    it = None
    if jobs > 1:
        import multiprocessing as mp

        pool = mp.get_context("fork").Pool(jobs)
        it = pool.imap(_audit_one, args, chunksize=4)
    else:
        pool = None
        it = map(_audit_one, args)
    if progress:
        from tqdm import tqdm

        it = tqdm(it, total=len(args), desc="audit", unit="model")
    results = list(it)
    if pool is not None:
        pool.close()
        pool.join()
    split_ok, split_problem = True, ""
    try:
        ds.split()
    except MidSurfError as exc:
        split_ok, split_problem = False, str(exc)
    renders = []
    if render and png_dir is not None:
        rng = np.random.default_rng(seed)
        pick = sorted(rng.choice(len(names), size=min(render, len(names)), replace=False).tolist())
        for k in pick:
            renders.append(render_model(ds, names[k], Path(png_dir) / f"{names[k]}.png"))
    return {
        "models": results,
        "failed": [r.name for r in results if not r.ok],
        "split_ok": split_ok,
        "split_problem": split_problem,
        "renders": renders,
    }


def format_audit(report: dict, max_lines: int = 20) -> str:
    """Human-readable summary of :func:`audit_dataset`."""
    models = report["models"]
    n_rel = sum(m.n_relations for m in models)
    lines = [
        f"audited {len(models)} models, {sum(m.n_faces for m in models)} faces, {n_rel} relations, "
        f"{sum(m.n_groups for m in models)} reference groups",
        f"failed: {len(report['failed'])}",
    ]
    shown = 0
    for m in models:
        for p in m.problems:
            if shown < max_lines:
                lines.append(f"  {m.name}: {p}")
            shown += 1
    if shown > max_lines:
        lines.append(f"  ... {shown - max_lines} more problem(s)")
    lines.append("split.json: ok" if report["split_ok"] else f"split.json: {report['split_problem']}")
    for r in report["renders"]:
        lines.append(f"render: {r}")
    return "\n".join(lines)


#: Colour of lateral faces and of non-bipartite faces.
LATERAL_RGB = (0.78, 0.78, 0.78)
BAD_RGB = (0.9, 0.1, 0.1)
#: How far side B's colour is blended towards white.
SIDE_B_LIGHTEN = 0.5


def face_colours(n_faces: int, relations) -> np.ndarray:
    """RGB per face: one hue per reference group (side B lighter), lateral grey."""
    import matplotlib

    comp = compose(relations)
    cmap = matplotlib.colormaps["tab20"]
    out = np.tile(np.array(LATERAL_RGB), (n_faces, 1))
    for k, (a, b) in enumerate(comp.groups):
        c = np.array(cmap((2 * k) % 20)[:3])
        out[list(a)] = c
        out[list(b)] = c + SIDE_B_LIGHTEN * (1 - c)
    for bad in comp.non_bipartite:
        out[list(bad)] = BAD_RGB
    return out


def render_model(ds: Dataset, name: str, png, window=(1200, 560)) -> Path:
    """Render one model with its reference groups coloured, from two opposite views."""
    import pyvista as pv

    from midsurf_lib.brep import load_step

    sample = ds.sample(name)
    model = load_step(sample.step_path, name=name)
    colours = face_colours(model.n_faces, sample.relations)
    faces = np.hstack([np.full((len(model.tri_faces), 1), 3), model.tri_faces]).ravel()
    mesh = pv.PolyData(np.asarray(model.tri_vertices), faces)
    mesh.cell_data["rgb"] = (colours[model.tri_face_id] * 255).astype(np.uint8)
    png = Path(png)
    png.parent.mkdir(parents=True, exist_ok=True)
    pl = pv.Plotter(off_screen=True, shape=(1, 2), window_size=window)
    title = f"{name}: {sample.meta.generator}, {sample.meta.kind}, {model.n_faces} faces, {len(sample.relations)} relations"
    for col, view in enumerate(((1, 1, 1), (-1, -1, -1))):
        pl.subplot(0, col)
        pl.add_mesh(mesh, scalars="rgb", rgb=True, show_edges=False, lighting=True, ambient=0.35, diffuse=0.75)
        pl.add_mesh(mesh.extract_feature_edges(30), color="black", line_width=1)
        pl.view_vector(view)
        pl.camera.zoom(1.2)
        if col == 0:
            pl.add_text(title, font_size=9)
    pl.set_background("white")
    pl.screenshot(str(png))
    pl.close()
    return png
