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

__all__ = ["PairViewer", "audit_image", "pair_image", "pair_sheet", "pair_views", "write_audit_png"]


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


class PairViewer:
    """One off-screen plotter of a part on which pairs of faces are shown in turn.

    ``views(i, j)`` returns three images with face ``i`` red and ``j`` blue on the grey part:
    seen from outside ``i`` (along its outward normal, slightly tilted) and from outside
    ``j``, each fitted to the two faces, and the whole part from the octant nearest to
    ``i``'s outside. One plotter and one mesh serve every pair of the part (only the
    colours and the camera change), which is what makes an audit of hundreds of pairs
    affordable. Use it as a context manager, or call :meth:`close`.
    """

    def __init__(self, model, size=(360, 300)):
        import pyvista as pv

        from midsurf_lib.viz.backend import headless_vtk
        from midsurf_lib.viz.scene import LATERAL_RGB, model_mesh

        headless_vtk()
        self.model = model
        self.fid = np.asarray(model.tri_face_id)
        self.grey = np.tile((np.array(LATERAL_RGB) * 255).astype(np.uint8), (len(self.fid), 1))
        self.mesh = model_mesh(model)
        self.mesh.cell_data["rgb"] = self.grey.copy()
        self.plotter = pv.Plotter(off_screen=True, window_size=size)
        self.plotter.set_background("white")
        self.plotter.add_mesh(self.mesh, scalars="rgb", rgb=True, show_edges=False, lighting=True)

    def views(self, i: int, j: int) -> list:
        model, pl = self.model, self.plotter
        rgb = self.grey.copy()
        rgb[self.fid == i] = (217, 26, 26)
        rgb[self.fid == j] = (26, 77, 230)
        self.mesh.cell_data["rgb"] = rgb
        sel = np.isin(self.fid, [i, j])
        pts = model.tri_vertices[np.unique(model.tri_faces[sel])]
        centre = pts.mean(0)
        reach = max(float(np.linalg.norm(pts.max(0) - pts.min(0))), 0.05 * float(model.diag))
        lo, hi = pts.min(0) - 0.15 * reach, pts.max(0) + 0.15 * reach
        imgs = []
        for f in (i, j):
            n = _face_normal(model, f)
            side = np.cross(n, [0.0, 0.0, 1.0])
            side = side if np.linalg.norm(side) > 1e-6 else np.cross(n, [0.0, 1.0, 0.0])
            side /= np.linalg.norm(side)
            up = np.cross(side, n)
            pl.camera_position = [tuple(centre + reach * 1.6 * (n + 0.35 * side)), tuple(centre), tuple(up / max(np.linalg.norm(up), 1e-12))]
            pl.reset_camera(bounds=(lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]))
            imgs.append(pl.screenshot(return_img=True))
        c = model.bounds.mean(0)
        octant = np.sign(_face_normal(model, i) + 1e-3) * np.array([1.0, 0.8, 0.9])
        pl.camera_position = [tuple(c + float(model.diag) * octant), tuple(c), (0.0, 0.0, 1.0)]
        pl.reset_camera()
        imgs.append(pl.screenshot(return_img=True))
        return imgs

    def close(self) -> None:
        self.plotter.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def pair_views(model, i: int, j: int, size=(420, 360)) -> list:
    """The three :class:`PairViewer` images of one pair."""
    with PairViewer(model, size) as viewer:
        return viewer.views(i, j)


def pair_image(model, i: int, j: int, title: str = "", size=(420, 360)):
    """A figure of :func:`pair_views`: onto ``i``, onto ``j``, the whole part."""
    from midsurf_lib.viz.figures import _fig

    fig = _fig(10.0, 3.4)
    for k, img in enumerate(pair_views(model, i, j, size)):
        ax = fig.add_subplot(1, 3, k + 1)
        ax.imshow(img)
        ax.set_axis_off()
        ax.set_title(("onto face %d (red)" % i, "onto face %d (blue)" % j, "whole part")[k], fontsize=8)
    fig.suptitle(title, fontsize=8)
    return fig


def pair_sheet(model, rows: list, title: str = "", size=(360, 300), viewer: PairViewer | None = None):
    """Several pairs of one part on one figure: per row the three :class:`PairViewer` views
    and a text block (``rows`` = ``[(i, j, text), ...]``). Pass a ``viewer`` of the part to
    reuse its plotter across sheets."""
    from midsurf_lib.viz.figures import _fig

    own = viewer is None
    viewer = PairViewer(model, size) if own else viewer
    try:
        fig = _fig(13.0, 3.0 * len(rows) + 0.4)
        for r, (i, j, text) in enumerate(rows):
            for k, img in enumerate(viewer.views(i, j)):
                ax = fig.add_subplot(len(rows), 4, 4 * r + k + 1)
                ax.imshow(img)
                ax.set_axis_off()
                ax.set_title(("onto %d (red)" % i, "onto %d (blue)" % j, "whole part")[k], fontsize=8)
            ax = fig.add_subplot(len(rows), 4, 4 * r + 4)
            ax.set_axis_off()
            ax.text(0.0, 1.0, text, va="top", ha="left", fontsize=7.5, family="monospace", transform=ax.transAxes)
        fig.suptitle(title, fontsize=9)
    finally:
        if own:
            viewer.close()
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
