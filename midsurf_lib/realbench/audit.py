"""Audit renders of labelled real parts: what a person looks at before accepting labels.

One PNG per model with two views (from the +x+y+z and the -x-y-z octant, so both skins
of a wall are seen), faces coloured by the labelled groups (two shades of one hue per
group side, lateral faces grey), and a title with the model's counts and thickness
classes. Optionally a second row shows a scorer's groups on the same views, for failure
review.

Usage::

    python -m midsurf_lib.realbench.audit --data data/realbench --out runs/audit [NAME ...]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

__all__ = ["audit_image", "pair_image", "write_audit_png"]


def _views(model, composition, size=(520, 420)):
    from midsurf_lib.viz.scene import PairScene

    imgs = []
    for sign in (1.0, -1.0):
        scene = PairScene(model, composition, off_screen=True, window_size=size)
        try:
            pl = scene.plotter
            c = model.bounds.mean(0)
            d = float(model.diag)
            pl.camera_position = [tuple(c + sign * d * np.array([1.0, 0.8, 0.9])), tuple(c), (0, 0, 1)]
            pl.reset_camera()
            imgs.append(scene.image())
        finally:
            scene.close()
    return imgs


def audit_image(model, reference, predicted=None, title: str = ""):
    """A matplotlib figure: reference groups (row 1) and optional predicted groups (row 2)."""
    from midsurf_lib.viz.figures import _fig

    rows = [("labels", reference)] + ([("predicted", predicted)] if predicted is not None else [])
    fig = _fig(8.0, 3.4 * len(rows))
    for r, (what, comp) in enumerate(rows):
        for k, img in enumerate(_views(model, comp)):
            ax = fig.add_subplot(len(rows), 2, 2 * r + k + 1)
            ax.imshow(img)
            ax.set_axis_off()
            ax.set_title(f"{what}: {len(comp.groups)} groups" + (" (view from -x-y-z)" if k else ""), fontsize=8)
    fig.suptitle(title, fontsize=8)
    return fig


def _face_normal(model, f: int) -> np.ndarray:
    """Area-weighted mean outward normal of face ``f`` (from its triangles)."""
    from midsurf_lib.features.raycast import triangle_normals

    sel = model.tri_face_id == f
    n, area = triangle_normals(model.tri_vertices, model.tri_faces[sel])
    m = (n * area[:, None]).sum(0)
    return m / max(float(np.linalg.norm(m)), 1e-12)


def pair_image(model, i: int, j: int, title: str = "", size=(420, 360)):
    """Faces ``i`` (red) and ``j`` (blue) alone on the grey part, seen from outside each.

    The camera looks at the two faces' centre from the side of each face's outward normal
    (left: onto ``i``, right: onto ``j``), close enough that a small face fills a good part
    of the view; this is what an audit of one disputed pair looks at.
    """
    import pyvista as pv

    from midsurf_lib.viz.backend import headless_vtk
    from midsurf_lib.viz.figures import _fig
    from midsurf_lib.viz.scene import LATERAL_RGB, model_mesh

    headless_vtk()
    mesh = model_mesh(model)
    fid = np.asarray(model.tri_face_id)
    rgb = np.tile(np.array(LATERAL_RGB), (len(fid), 1))
    rgb[fid == i] = (0.85, 0.1, 0.1)
    rgb[fid == j] = (0.1, 0.3, 0.9)
    mesh.cell_data["rgb"] = (rgb * 255).astype(np.uint8)
    sel = np.isin(fid, [i, j])
    pts = model.tri_vertices[np.unique(model.tri_faces[sel])]
    centre = pts.mean(0)
    reach = max(float(np.linalg.norm(pts.max(0) - pts.min(0))), 0.05 * float(model.diag))
    fig = _fig(8.0, 3.6)
    for k, f in enumerate((i, j)):
        pl = pv.Plotter(off_screen=True, window_size=size)
        try:
            pl.set_background("white")
            pl.add_mesh(mesh, scalars="rgb", rgb=True, show_edges=False, lighting=True)
            n = _face_normal(model, f)
            side = np.cross(n, [0.0, 0.0, 1.0])
            side = side if np.linalg.norm(side) > 1e-6 else np.cross(n, [0.0, 1.0, 0.0])
            eye = centre + reach * 1.6 * (n + 0.35 * side / np.linalg.norm(side))
            up = np.cross(side, n)
            pl.camera_position = [tuple(eye), tuple(centre), tuple(up / max(np.linalg.norm(up), 1e-12))]
            img = pl.screenshot(return_img=True)
        finally:
            pl.close()
        ax = fig.add_subplot(1, 2, k + 1)
        ax.imshow(img)
        ax.set_axis_off()
        ax.set_title(f"onto face {f} ({'red' if k == 0 else 'blue'})", fontsize=8)
    fig.suptitle(title, fontsize=8)
    return fig


def write_audit_png(dataset_root, name: str, out_dir, scorer=None) -> Path:
    """Render one model's audit PNG to ``out_dir/NAME.png``; return the path."""
    from midsurf_lib.dataset import Dataset
    from midsurf_lib.viz.figures import save_figure

    ds = Dataset(dataset_root)
    s = ds.sample(name)
    model = s.load_model()
    ref = s.reference()
    pred = None
    if scorer is not None:
        from midsurf_lib.pipeline import pair_model

        pred = pair_model(model, scorer).composition
    th = ", ".join(f"{t:.2f}" for t in s.meta.thicknesses)
    title = f"{name}: {model.n_faces} faces, {len(s.relations)} relations, {s.meta.kind}, thickness classes [{th}] mm"
    fig = audit_image(model, ref, pred, title)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return save_figure(fig, out / f"{name}.png", dpi=110)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default="data/realbench")
    ap.add_argument("--out", default="runs/audit")
    ap.add_argument("--checkpoint", default=None, help="also draw this scorer's groups (second row)")
    ap.add_argument("--with-scorer", action="store_true", help="draw the shipped scorer's groups (second row)")
    ap.add_argument("names", nargs="*")
    a = ap.parse_args(argv)
    from midsurf_lib.dataset import Dataset

    scorer = None
    if a.checkpoint or a.with_scorer:
        from midsurf_lib.pipeline import load_scorer

        scorer = load_scorer(a.checkpoint)
    for name in a.names or Dataset(a.data).names():
        print(write_audit_png(a.data, name, a.out, scorer), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
