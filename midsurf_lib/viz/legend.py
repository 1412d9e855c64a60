"""Colour keys and colour bars: what the colours of the kit's pictures mean.

Group pictures (:func:`~midsurf_lib.viz.scene.render_image`,
:func:`~midsurf_lib.viz.figures.grouping_panel`) and the 3D views of
:class:`~midsurf_lib.viz.scene.PairScene` colour a face by its group: each group gets a
hue, its two sides a light and a dark shade of it (:func:`~midsurf_lib.viz.scene.face_colors`);
lateral faces are grey and faces of a non-bipartite component red. This module says so
next to the picture:

- :data:`GROUP_KEY` / :data:`VIEWER_KEY`: label -> RGB in ``[0, 1]`` for the group
  pictures, and for the face-pair viewer (plus the selection outlines);
- :func:`with_colour_key`: the key as a legend along the bottom of a matplotlib figure;
- :func:`colour_key_html` / :func:`colour_key`: the key as one line of HTML swatches
  (for a 3D view in a notebook);
- :func:`add_colour_bar`: a colour bar inside a 3D view for its scalar layer (the pair
  score of the ``heatmap`` layer, the thickness of the ``midsurface`` layer).

A key is a plain ``dict``; a notebook with its own picture (say, a pair and its route
faces) builds one from :func:`group_shades` and the scene's colours.

>>> from midsurf_lib.viz.scene import LATERAL_RGB
>>> GROUP_KEY["lateral face"] == LATERAL_RGB
True
>>> 'rgb(184,184,184)' in colour_key_html({"lateral face": LATERAL_RGB})
True
"""

from __future__ import annotations

import html
from typing import Any

from midsurf_lib.compose import compose
from midsurf_lib.viz.scene import LATERAL_RGB, NON_BIPARTITE_RGB, PARTNER_RGB, SELECTED_RGB, face_colors

RGB = tuple[float, float, float]

__all__ = [
    "GROUP_KEY",
    "VIEWER_KEY",
    "add_colour_bar",
    "colour_key",
    "colour_key_html",
    "group_shades",
    "with_colour_key",
]


def group_shades() -> tuple[RGB, RGB]:
    """The light and the dark shade of one group's hue (sides A and B of group 0)."""
    light, dark = face_colors(compose([(0, 1)]), 2)
    return tuple(float(c) for c in light), tuple(float(c) for c in dark)


_LIGHT, _DARK = group_shades()

#: Colour key of the group pictures.
GROUP_KEY: dict[str, RGB] = {
    "one side of a wall (a hue per wall)": _LIGHT,
    "its other side": _DARK,
    "lateral face": LATERAL_RGB,
    "non-bipartite component": NON_BIPARTITE_RGB,
}

#: Colour key of the face-pair viewer: the group colours and the selection outlines.
VIEWER_KEY: dict[str, RGB] = {
    **GROUP_KEY,
    "selected face (outline)": SELECTED_RGB,
    "its retained partners (outline)": PARTNER_RGB,
}


def with_colour_key(fig, key: dict[str, RGB] | None = None, *, fontsize: float = 8):
    """Add ``key`` (default :data:`GROUP_KEY`) as a legend along the bottom of ``fig``.

    One swatch per entry, in the key's order: on one row when the figure has more than
    two panels, else two per row, and fewer per row where the row would be wider than
    the figure. The legend sits below the panels (``"outside lower center"``: the
    constrained layout of the kit's figures makes room for it). Returns ``fig``, so it
    wraps a figure function::

        figure_png(with_colour_key(grouping_panel(views)))
    """
    from matplotlib.patches import Patch

    key = GROUP_KEY if key is None else key
    handles = [Patch(color=rgb, label=label) for label, rgb in key.items()]
    ncol = len(key) if len(fig.axes) > 2 else min(2, len(key))
    while True:
        legend = fig.legend(handles=handles, loc="outside lower center", ncol=ncol, fontsize=fontsize, frameon=False)
        if ncol <= 1 or legend.get_window_extent().width <= fig.bbox.width:
            return fig
        legend.remove()
        ncol -= 1


_SWATCH = ("<span style='display:inline-block;width:1em;height:1em;background:rgb({});"
           "border:1px solid #555;margin:0 4px 0 12px'></span>{}")


def colour_key_html(key: dict[str, RGB] | None = None) -> str:
    """``key`` (default :data:`VIEWER_KEY`) as one ``<div class='midsurf-key'>`` of swatches."""
    key = VIEWER_KEY if key is None else key
    swatches = "".join(
        _SWATCH.format(",".join(str(round(255 * c)) for c in rgb), html.escape(label)) for label, rgb in key.items()
    )
    return f"<div class='midsurf-key'>{swatches}</div>"


def colour_key(key: dict[str, RGB] | None = None):
    """:func:`colour_key_html` as an ``IPython.display.HTML`` object, to ``display`` under a view."""
    from IPython.display import HTML

    return HTML(colour_key_html(key))


def add_colour_bar(view: Any, layer: str, title: str, *, n_labels: int = 5, fmt: str = "%.2f"):
    """Add a vertical colour bar for a scalar layer to a 3D view, on its right.

    Parameters
    ----------
    view : PairScene or PairViewer
        The scene, or a viewer (its scene gets the bar and the view is redrawn).
    layer : {"heatmap", "midsurface"}
        The layer whose colour map the bar shows: the pair score with the selected face,
        or the mid-surface thickness (the ``midsurface`` layer exists only when the scene
        was given a mid-surface).
    title : str
        Shown above the bar, with its unit (``"thickness [mm]"``).

    Returns
    -------
    vtkScalarBarActor
        The bar (pyvista keeps it in ``plotter.scalar_bars`` under ``title``).
    """
    scene = getattr(view, "scene", view)
    if layer not in ("heatmap", "midsurface"):
        raise ValueError(f"layer must be 'heatmap' or 'midsurface', got {layer!r}")
    plotter = scene.plotter
    if layer not in plotter.actors:
        raise ValueError(f"this view has no {layer!r} layer (a mid-surface must be given to show one)")
    bar = plotter.add_scalar_bar(
        title, mapper=plotter.actors[layer].mapper, color="black", vertical=True, n_labels=n_labels,
        position_x=0.86, position_y=0.2, height=0.6, width=0.06, fmt=fmt,
    )
    if view is not scene:
        view.redraw()
    else:
        plotter.render()
    return bar
