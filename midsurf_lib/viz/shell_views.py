"""Pictures of a part's face groups and its mid-surface shell, readable without the code.

:func:`render_shell_png` draws a 2 x 3 grid off-screen: the solid coloured by group
(top row, group numbers ``gK`` in the first view) and the shell coloured by wall
thickness with a colour bar (bottom row), each seen from three angles (isometric, top,
front). The groups panel has a legend (group
colours, side A light and side B dark, lateral faces grey, non-bipartite red); open
junctions of the shell are marked with red dots and named in the legend. Face ids can
be drawn at the face centroids.

:func:`export_shell_html` writes one interactive page (vtk.js, self-contained: no
script, style or font is fetched from the network) with the translucent solid and the
shell coloured by thickness. Both write through :mod:`midsurf_lib.io` (file mode from
the umask).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from midsurf_lib.viz.scene import LATERAL_RGB, NON_BIPARTITE_RGB, face_colors, group_hue, _shade

__all__ = ["VIEWS", "render_shell_png", "export_shell_html", "legend_entries", "legend_html", "group_label_points"]

#: Camera views of the PNG grid (name, pyvista view call).
VIEWS = (("isometric", "view_isometric"), ("top (+z)", "view_xy"), ("front (-y)", "view_xz"))
#: At most this many groups are named in the legend (the rest: "... more groups").
MAX_LEGEND_GROUPS = 8


def legend_entries(comp, n_faces: int, area=None) -> list:
    """``[(label, rgb), ...]`` for the groups panel's legend (the largest groups by area first)."""
    out = []
    areas = np.asarray(area, float) if area is not None else None
    order = list(range(len(comp.groups)))
    if areas is not None:
        order.sort(key=lambda k: -float(areas[list(comp.groups[k][0] + comp.groups[k][1])].sum()))
    for k in order[:MAX_LEGEND_GROUPS]:
        a, b = comp.groups[k]
        h = group_hue(a[0])
        out.append((f"group {k} side A ({len(a)} faces)", _shade(h, 0)))
        out.append((f"group {k} side B ({len(b)} faces)", _shade(h, 1)))
    if len(comp.groups) > MAX_LEGEND_GROUPS:
        out.append((f"... {len(comp.groups) - MAX_LEGEND_GROUPS} smaller groups", (1.0, 1.0, 1.0)))
    if comp.lateral_faces(n_faces):
        out.append((f"lateral faces ({len(comp.lateral_faces(n_faces))})", LATERAL_RGB))
    if comp.non_bipartite:
        out.append((f"non-bipartite ({len(comp.non_bipartite)} components)", NON_BIPARTITE_RGB))
    return out


def _open_points(shell, report) -> np.ndarray:
    if report is None:
        return np.zeros((0, 3))
    return np.array([j["location_mm"] for j in report.get("open_junctions", [])], dtype=float).reshape(-1, 3)


def _add_groups(p, model, comp, face_ids: bool = False, opacity: float = 1.0) -> None:
    """The solid's faces coloured by group (see :func:`~midsurf_lib.viz.scene.face_colors`)."""
    from midsurf_lib.viz.scene import model_mesh

    mesh = model_mesh(model)
    rgb = face_colors(comp, model.n_faces)[mesh.cell_data["face_id"]]
    mesh.cell_data["rgb"] = np.round(rgb * 255).astype(np.uint8)
    p.add_mesh(mesh, scalars="rgb", rgb=True, preference="cell", show_scalar_bar=False, ambient=0.35, diffuse=0.7,
               opacity=opacity)  # fmt: skip
    if face_ids:
        pts = np.asarray(model.centroid, dtype=float)
        p.add_point_labels(pts, [str(i) for i in range(len(pts))], font_size=9, point_size=1, shape_opacity=0.4,
                           always_visible=True)  # fmt: skip


def group_label_points(model, comp) -> tuple[np.ndarray, list]:
    """Where to write each group's number: the centroid of side A's face nearest to the
    side's area-weighted centroid (a point on the part, not in the air of a bent group)."""
    pts, labels = [], []
    cen, area = np.asarray(model.centroid, float), np.asarray(model.area, float)
    for k, (a, _) in enumerate(comp.groups):
        a = list(a)
        c = np.average(cen[a], axis=0, weights=np.maximum(area[a], 1e-30))
        pts.append(cen[a][int(np.argmin(np.linalg.norm(cen[a] - c, axis=1)))])
        labels.append(f"g{k}")
    return np.asarray(pts, float).reshape(-1, 3), labels


def _add_group_numbers(p, model, comp) -> None:
    pts, labels = group_label_points(model, comp)
    if len(pts):
        p.add_point_labels(pts, labels, font_size=11, point_size=1, shape_opacity=0.6, always_visible=True,
                           text_color="black", bold=True)  # fmt: skip


def _add_shell(p, model, shell, report, bar: bool) -> None:
    import pyvista as pv

    from midsurf_lib.viz.scene import model_mesh

    p.add_mesh(model_mesh(model), color="#d9d9d9", opacity=0.12, show_scalar_bar=False)
    mesh = shell.to_pyvista()
    t = mesh.cell_data["thickness"]
    lo, hi = float(t.min()), float(t.max())
    if hi - lo < 1e-6 * max(hi, 1.0):
        lo, hi = lo * 0.95, hi * 1.05 + 1e-9
    # near-uniform thickness: two labels (five gave repeated ticks such as 1.99 1.99 2 2 2.01);
    # no bar title (it overlapped the tick labels): the panel's caption names the colour
    args = {"title": "", "vertical": False, "position_x": 0.2, "position_y": 0.02, "width": 0.6, "height": 0.08,
            "fmt": "%.3g", "color": "black", "label_font_size": 10, "n_labels": 2 if hi - lo < 0.2 * hi else 5}  # fmt: skip
    p.add_mesh(mesh, scalars="thickness", cmap="plasma", clim=[lo, hi], show_edges=mesh.n_cells < 4000,
               edge_color="#4d4d4d", line_width=0.3, show_scalar_bar=bar, scalar_bar_args=args)  # fmt: skip
    pts = _open_points(shell, report)
    if len(pts):
        p.add_mesh(pv.PolyData(pts), color="red", point_size=14, render_points_as_spheres=True)


def render_shell_png(model, comp, shell, path: str | os.PathLike, *, report=None, face_ids: bool = False,
                     views=VIEWS, panel_size=(520, 420)) -> Path:
    """Groups (top row) and shell thickness (bottom row) from several angles, as one PNG.

    With ``shell=None`` only the groups row is drawn (``midsurf pair --png``). A legend
    panel is added on the right.
    """
    import pyvista as pv
    from PIL import Image

    from midsurf_lib import io
    from midsurf_lib.viz.backend import headless_vtk

    headless_vtk()
    if report is None and shell is not None:
        from midsurf_lib.shellcheck import shell_report

        report = shell_report(model, shell, comp)
    n = len(views)
    rows = 1 if shell is None else 2
    p = pv.Plotter(shape=(rows, n), off_screen=True, window_size=[panel_size[0] * n, panel_size[1] * rows], border=False)
    p.set_background("white")
    for c, (name, view) in enumerate(views):
        p.subplot(0, c)
        _add_groups(p, model, comp, face_ids and c == 0)
        if c == 0 and not face_ids:
            _add_group_numbers(p, model, comp)
        p.add_text(f"{model.name}: {len(comp.groups)} groups - {name}" if c == 0 else name, font_size=9, color="black",
                   position="upper_left")  # fmt: skip
        getattr(p, view)()
        p.reset_camera()
        if shell is None:
            continue
        p.subplot(1, c)
        _add_shell(p, model, shell, report, bar=c == 0)
        p.add_text(f"mid-surface coloured by wall thickness [mm]: {shell.n_triangles} triangles, "
                   f"{report['n_components']} component(s) - {name}"
                   if c == 0 else name, font_size=9, color="black", position="upper_left")  # fmt: skip
        getattr(p, view)()
        p.reset_camera()
    try:
        img = np.asarray(p.screenshot(None, return_img=True))[..., :3]
    finally:
        p.close()
    entries = legend_entries(comp, model.n_faces, model.area)
    n_open = len(_open_points(shell, report)) if shell is not None else 0
    if n_open:
        entries.append((f"open junction ({n_open}), red dot", (1.0, 0.0, 0.0)))
    img = np.concatenate([img, _legend_image(entries, img.shape[0])], axis=1)
    return io.write_with(path, lambda tmp: Image.fromarray(img).save(tmp, format="PNG"), suffix=".png")


def _legend_image(entries, height: int, width: int = 300) -> np.ndarray:
    """The legend as an RGB image ``[height, width, 3]`` (matplotlib, black text on white)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    dpi = 100
    fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
    FigureCanvasAgg(fig)
    handles = [Patch(facecolor=rgb, edgecolor="0.3", label=lab) for lab, rgb in entries]
    fig.legend(handles=handles, loc="upper left", fontsize=8, frameon=False, title="face groups", title_fontsize=9)
    fig.canvas.draw()
    buf = np.asarray(fig.canvas.buffer_rgba())[..., :3]
    return np.ascontiguousarray(buf[:height, :width])


def export_shell_html(model, comp, shell, path: str | os.PathLike, *, report=None) -> Path:
    """One self-contained interactive HTML page: translucent groups + shell by thickness."""
    import pyvista as pv

    from midsurf_lib import io
    from midsurf_lib.viz.backend import export_offline_html, headless_vtk

    headless_vtk()
    if report is None:
        from midsurf_lib.shellcheck import shell_report

        report = shell_report(model, shell, comp)
    p = pv.Plotter(off_screen=True, window_size=[900, 700])
    p.set_background("white")
    _add_groups(p, model, comp, opacity=0.25)
    _add_shell_only(p, shell, report)
    p.view_isometric()

    t = np.asarray(shell.thickness, float)
    entries = legend_entries(comp, model.n_faces, model.area)
    n_open = len(_open_points(shell, report))
    if n_open:
        entries.append((f"open junction ({n_open}), red dot", (1.0, 0.0, 0.0)))
    title = (f"{model.name}: {len(comp.groups)} groups (translucent solid); mid-surface coloured by wall thickness "
             f"{t.min():.3g}-{t.max():.3g} mm, {shell.n_triangles} triangles, {report['n_components']} component(s)")  # fmt: skip

    def put(tmp):
        export_offline_html(p, tmp)
        text = Path(tmp).read_text(encoding="utf-8", errors="surrogateescape")
        overlay = legend_html(title, entries)
        text = text.replace("</body>", overlay + "</body>", 1) if "</body>" in text else text + overlay
        Path(tmp).write_text(text, encoding="utf-8", errors="surrogateescape")

    try:
        return io.write_with(path, put, suffix=".html")
    finally:
        p.close()


def legend_html(title: str, entries) -> str:
    """A fixed overlay ``<div>`` with the title and one colour swatch per legend entry (no network)."""
    import html

    rows = "".join(
        f'<div><span style="display:inline-block;width:12px;height:12px;margin-right:6px;border:1px solid #555;'
        f'background:rgb({int(255 * r)},{int(255 * g)},{int(255 * b)})"></span>{html.escape(label)}</div>'
        for label, (r, g, b) in entries
    )
    return ('<div id="midsurf-legend" style="position:fixed;top:8px;left:8px;z-index:10;background:rgba(255,255,255,0.85);'
            'font:12px sans-serif;color:#000;padding:6px 8px;border:1px solid #999;max-width:40%">'
            f'<div style="font-weight:bold;margin-bottom:4px">{html.escape(title)}</div>{rows}</div>')  # fmt: skip


def _add_shell_only(p, shell, report) -> None:
    import pyvista as pv

    mesh = shell.to_pyvista()
    p.add_mesh(mesh, scalars="thickness", cmap="plasma", show_scalar_bar=True,
               scalar_bar_args={"title": "wall thickness [mm]"})  # fmt: skip
    pts = _open_points(shell, report)
    if len(pts):
        p.add_mesh(pv.PolyData(pts), color="red", point_size=14, render_points_as_spheres=True)
