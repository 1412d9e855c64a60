"""pyvista scenes of a model, its face groups, its scores and its mid-surface.

Inputs are plain: a :class:`midsurf_lib.brep.Model` (only ``tri_vertices``,
``tri_faces``, ``tri_face_id`` and ``n_faces`` are read), a
:class:`~midsurf_lib.compose.Composition`, optionally a symmetric score matrix
``P [N, N]`` and a mid-surface triangle mesh.

Colours (:func:`face_colors`)
    a group gets one hue (golden-ratio steps over its smallest face id, so a group keeps
    its colour when other groups change; the red band skipped); side 0 is a
    light shade and side 1 a dark shade of it; lateral faces are grey; faces of a
    non-bipartite component are red and outlined in red.

Static fallback
    :func:`render_png` draws the scene off-screen and writes a PNG atomically; it is what
    tests, docs and the ``static`` notebook backend show.

>>> import numpy as np
>>> from midsurf_lib.compose import compose
>>> face_colors(compose([(0, 1), (1, 2), (2, 0)]), 4)[0].tolist() == list(NON_BIPARTITE_RGB)
True
"""

from __future__ import annotations

import colorsys
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from midsurf_lib.compose import Composition

if TYPE_CHECKING:
    import pyvista

__all__ = [
    "LATERAL_RGB",
    "NON_BIPARTITE_RGB",
    "SELECTED_RGB",
    "PairScene",
    "export_html",
    "face_colors",
    "group_hue",
    "midsurface_mesh",
    "model_mesh",
    "nonblank_fraction",
    "render_image",
    "render_png",
    "score_per_face",
]

LATERAL_RGB = (0.72, 0.72, 0.72)
NON_BIPARTITE_RGB = (0.86, 0.08, 0.08)
SELECTED_RGB = (1.0, 0.85, 0.0)
PARTNER_RGB = (0.0, 0.9, 0.9)
BACKGROUND = "white"

_GOLDEN = 0.618033988749895


def group_hue(k: int) -> float:
    """Hue in [0, 1) for key ``k``: golden-ratio steps, avoiding the red band of failures."""
    h = (0.10 + k * _GOLDEN) % 1.0
    # squeeze into [0.06, 0.92] so no group is mistaken for a non-bipartite (red) face
    return 0.06 + 0.86 * h


def _shade(h: float, side: int) -> tuple:
    s, v = (0.38, 0.97) if side == 0 else (0.85, 0.62)
    return colorsys.hsv_to_rgb(h, s, v)


def face_colors(composition: Composition, n_faces: int) -> np.ndarray:
    """RGB per face ``[N, 3]`` in ``[0, 1]`` (see the module docstring for the scheme)."""
    out = np.tile(np.array(LATERAL_RGB), (n_faces, 1))
    for sides in composition.groups:
        h = group_hue(sides[0][0])  # keyed by the group's smallest face: stable across edits
        for side, faces in enumerate(sides):
            out[list(faces)] = _shade(h, side)
    for comp in composition.non_bipartite:
        out[list(comp)] = NON_BIPARTITE_RGB
    return out


def score_per_face(P: np.ndarray, selected: int | None = None) -> np.ndarray:
    """Scalar per face for the score heatmap.

    With a selected face ``i``: ``p_ij`` of every face ``j`` (1 on ``i`` itself).
    Without: each face's best partner score ``max_j p_ij``.
    """
    P = np.asarray(P, dtype=float)
    if selected is None:
        Q = P.copy()
        np.fill_diagonal(Q, 0.0)
        return Q.max(axis=1) if len(Q) else np.zeros(0)
    row = P[int(selected)].copy()
    row[int(selected)] = 1.0
    return row


def model_mesh(model) -> pyvista.PolyData:
    """The model's tessellation as a ``pyvista.PolyData`` with cell data ``face_id``."""
    import pyvista as pv

    mesh = pv.PolyData.from_regular_faces(np.asarray(model.tri_vertices, dtype=float), np.asarray(model.tri_faces))
    mesh.cell_data["face_id"] = np.asarray(model.tri_face_id, dtype=np.int64)
    return mesh


def midsurface_mesh(mid: Any) -> pyvista.PolyData:
    """A mid-surface as ``pyvista.PolyData``.

    Accepts a ``PolyData``, a ``(vertices [V, 3], triangles [T, 3])`` tuple, a mapping
    with ``vertices``/``triangles`` (optionally ``thickness [T]``), or an object with
    such attributes (``nodes`` is accepted for ``vertices`` and ``faces`` for
    ``triangles``, so a :class:`midsurf_lib.midsurface.ShellModel` works as is). A
    per-triangle ``thickness`` becomes cell data.
    """
    import pyvista as pv

    if isinstance(mid, pv.PolyData):
        return mid
    get = (lambda k: mid.get(k)) if isinstance(mid, dict) else (lambda k: getattr(mid, k, None))
    if isinstance(mid, (tuple, list)):
        verts, tris, thick = mid[0], mid[1], (mid[2] if len(mid) > 2 else None)
    else:
        verts = get("vertices") if get("vertices") is not None else get("nodes")
        tris = get("triangles") if get("triangles") is not None else get("faces")
        thick = get("thickness")
    if verts is None or tris is None:
        raise TypeError("mid-surface needs vertices and triangles")
    mesh = pv.PolyData.from_regular_faces(np.asarray(verts, dtype=float), np.asarray(tris, dtype=np.int64))
    if thick is not None and np.size(thick) == mesh.n_cells:
        mesh.cell_data["thickness"] = np.asarray(thick, dtype=float)
    return mesh


def _face_outline(mesh, faces) -> pyvista.PolyData | None:
    """Boundary edges of the union of the given faces (``None`` when empty)."""
    faces = np.asarray(sorted({int(f) for f in faces}), dtype=np.int64)
    if faces.size == 0:
        return None
    cells = np.flatnonzero(np.isin(mesh.cell_data["face_id"], faces))
    if cells.size == 0:
        return None
    sub = mesh.extract_cells(cells).extract_surface(algorithm="dataset_surface")
    # boundary edges of each face separately, so adjacent faces of one set still show their seams
    edges = sub.extract_feature_edges(
        boundary_edges=True, feature_edges=False, manifold_edges=False, non_manifold_edges=False
    )
    return edges if edges.n_points else None


class PairScene:
    """A pyvista plotter showing a model coloured by its composition, with layers.

    Layers (``set_layer(name, visible)``):

    ``"solid"``
        the faces coloured by group (lateral grey, non-bipartite red and outlined);
    ``"heatmap"``
        the faces coloured by score (:func:`score_per_face`); shown *instead of* the
        group colours while on;
    ``"midsurface"``
        the mid-surface mesh (coloured by thickness when given); the solid becomes
        translucent so it can be seen.

    Parameters
    ----------
    model
        A :class:`midsurf_lib.brep.Model`.
    composition : Composition, optional
        Groups to colour by (default: none, all faces lateral).
    scores : float array [N, N], optional
        For the heatmap layer.
    midsurface : optional
        See :func:`midsurface_mesh`.
    plotter : pyvista.Plotter, optional
        Drawn into; a new one is made when omitted, off-screen unless ``notebook`` is
        True or a display is available (``off_screen`` overrides).
    """

    LAYERS = ("solid", "heatmap", "midsurface")

    def __init__(
        self,
        model,
        composition: Composition | None = None,
        *,
        scores: np.ndarray | None = None,
        midsurface: Any = None,
        selected: int | None = None,
        plotter=None,
        window_size=(800, 600),
        off_screen: bool | None = None,
        notebook: bool | None = None,
        cmap: str = "viridis",
    ):
        import pyvista as pv

        from midsurf_lib.viz.backend import headless_vtk

        headless_vtk()
        self.model = model
        self.n_faces = int(model.n_faces)
        self.composition = composition if composition is not None else Composition((), ())
        self.scores = None if scores is None else np.asarray(scores, dtype=float)
        self.selected = selected
        self.cmap = cmap
        if plotter is None:
            kw = {"window_size": list(window_size)}
            if notebook is not None:
                kw["notebook"] = notebook
            if off_screen is None:  # headless unless a notebook view or a display is there
                off_screen = bool(pv.OFF_SCREEN or (notebook is not True and not os.environ.get("DISPLAY")))
            kw["off_screen"] = off_screen
            plotter = pv.Plotter(**kw)
        self.plotter = plotter
        self.plotter.set_background(BACKGROUND)
        self.mesh = model_mesh(model)
        self._face_id = self.mesh.cell_data["face_id"]
        self.mesh.cell_data["rgb"] = np.zeros((self.mesh.n_cells, 3), dtype=np.uint8)
        self.heat = self.mesh.copy()
        self.heat.cell_data["score"] = np.zeros(self.mesh.n_cells)
        self.visible = {"solid": True, "heatmap": False, "midsurface": False}
        self.mid = None if midsurface is None else midsurface_mesh(midsurface)
        self._actors: dict[str, Any] = {}
        self._build()
        self.update(self.composition, scores=self.scores, selected=selected, render=False)
        self.plotter.view_isometric()
        self.plotter.reset_camera()

    # --------------------------------------------------------------------- building
    def _build(self) -> None:
        p = self.plotter
        self._actors["solid"] = p.add_mesh(
            self.mesh, scalars="rgb", rgb=True, preference="cell", smooth_shading=False,
            show_edges=False, name="solid", show_scalar_bar=False, ambient=0.35, diffuse=0.7,
        )
        self._actors["heatmap"] = p.add_mesh(
            self.heat, scalars="score", preference="cell", cmap=self.cmap, clim=[0.0, 1.0],
            name="heatmap", show_scalar_bar=False, ambient=0.35, diffuse=0.7,
        )
        self._actors["heatmap"].SetVisibility(False)
        if self.mid is not None:
            kw = {"scalars": "thickness", "cmap": "plasma"} if "thickness" in self.mid.cell_data else {"color": "#3060c0"}
            self._actors["midsurface"] = p.add_mesh(
                self.mid, name="midsurface", show_scalar_bar=False, show_edges=False, **kw,
            )
            self._actors["midsurface"].SetVisibility(False)

    def _outline(self, name: str, faces, color, width: float) -> None:
        self.plotter.remove_actor(name, render=False)
        edges = _face_outline(self.mesh, faces)
        if edges is not None:
            self._actors[name] = self.plotter.add_mesh(
                edges, color=color, line_width=width, name=name, render_lines_as_tubes=False,
                reset_camera=False,
            )
        else:
            self._actors.pop(name, None)

    # --------------------------------------------------------------------- updating
    def update(self, composition: Composition | None = None, *, scores=None, selected="keep",
               partners=None, render: bool = True) -> None:
        """Recolour for a new composition / scores / selection (in place, no new actors)."""
        if composition is not None:
            self.composition = composition
        if scores is not None:
            self.scores = np.asarray(scores, dtype=float)
        if selected != "keep":
            self.selected = selected
        rgb = face_colors(self.composition, self.n_faces)
        self.mesh.cell_data["rgb"][:] = np.round(rgb[self._face_id] * 255).astype(np.uint8)
        self.mesh.Modified()
        if self.scores is not None:
            self.heat.cell_data["score"][:] = score_per_face(self.scores, self.selected)[self._face_id]
            self.heat.Modified()
        bad = [f for comp in self.composition.non_bipartite for f in comp]
        self._outline("outline_nonbipartite", bad, NON_BIPARTITE_RGB, 4.0)
        self._outline("outline_selected", [] if self.selected is None else [self.selected], SELECTED_RGB, 5.0)
        self._outline("outline_partners", partners or [], PARTNER_RGB, 3.0)
        self._apply_visibility()
        if render:
            self.plotter.render()

    def set_layer(self, name: str, visible: bool, render: bool = True) -> None:
        """Show or hide one of :attr:`LAYERS`."""
        if name not in self.LAYERS:
            raise ValueError(f"layer must be one of {self.LAYERS}, got {name!r}")
        self.visible[name] = bool(visible)
        self._apply_visibility()
        if render:
            self.plotter.render()

    def _apply_visibility(self) -> None:
        heat_on = self.visible["heatmap"] and self.scores is not None
        self._actors["solid"].SetVisibility(self.visible["solid"] and not heat_on)
        self._actors["heatmap"].SetVisibility(heat_on)
        mid_on = self.visible["midsurface"] and "midsurface" in self._actors
        if "midsurface" in self._actors:
            self._actors["midsurface"].SetVisibility(mid_on)
        opacity = 0.2 if mid_on else 1.0
        for name in ("solid", "heatmap"):
            self._actors[name].GetProperty().SetOpacity(opacity)

    def pick_face(self, cell_id: int) -> int | None:
        """Face id of a picked triangle (``None`` for no pick)."""
        if cell_id is None or cell_id < 0 or cell_id >= len(self._face_id):
            return None
        return int(self._face_id[int(cell_id)])

    def image(self) -> np.ndarray:
        """The current frame as ``uint8 [H, W, 3]`` (off-screen)."""
        self.plotter.render()
        return np.asarray(self.plotter.screenshot(None, return_img=True))[..., :3]

    def png_bytes(self) -> bytes:
        """The current frame encoded as PNG."""
        import io

        from PIL import Image

        buf = io.BytesIO()
        Image.fromarray(self.image()).save(buf, format="PNG")
        return buf.getvalue()

    def close(self) -> None:
        self.plotter.close()


def render_image(model, composition: Composition | None = None, **kw) -> np.ndarray:
    """Off-screen frame ``uint8 [H, W, 3]`` of :class:`PairScene` (keywords forwarded)."""
    layers = kw.pop("layers", None) or {}
    scene = PairScene(model, composition, off_screen=True, **kw)
    try:
        for name, on in layers.items():
            scene.set_layer(name, on, render=False)
        return scene.image()
    finally:
        scene.close()


def render_png(model, composition: Composition | None, path: str | os.PathLike, **kw) -> Path:
    """Static fallback: draw the scene off-screen and write a PNG at ``path`` atomically.

    Keywords: ``scores``, ``midsurface``, ``selected``, ``window_size``, ``layers``
    (``{"midsurface": True, ...}``). Returns the path.
    """
    from PIL import Image

    from midsurf_lib.io import check_output_file, write_with

    check_output_file(path)  # before the (slow) render
    img = render_image(model, composition, **kw)
    return write_with(path, lambda tmp: Image.fromarray(img).save(tmp, format="PNG"))


def export_html(model, composition: Composition | None, path: str | os.PathLike, **kw) -> Path:
    """A self-contained interactive HTML page of the scene (vtk.js), written atomically.

    Needs ``trame-pyvista`` (``plotter.trame.export_html``; older pyvista: the
    deprecated ``Plotter.export_html``). Keywords as in :func:`render_png`.
    """
    from midsurf_lib.io import check_output_file, write_with

    layers = kw.pop("layers", None) or {}
    check_output_file(path)
    scene = PairScene(model, composition, off_screen=True, **kw)
    try:
        for name, on in layers.items():
            scene.set_layer(name, on, render=False)
        from midsurf_lib.viz.backend import export_offline_html

        return write_with(path, lambda tmp: export_offline_html(scene.plotter, tmp), suffix=".html")
    finally:
        scene.close()


def nonblank_fraction(img: np.ndarray) -> float:
    """Fraction of pixels that differ from the image's most common (background) colour."""
    img = np.asarray(img)[..., :3].reshape(-1, 3)
    if img.size == 0:
        return 0.0
    vals, counts = np.unique(img, axis=0, return_counts=True)
    bg = vals[np.argmax(counts)]
    return float(np.any(img != bg, axis=1).mean())
