"""Visualisation: viewer logic, pyvista scenes, ipywidgets viewer, matplotlib figures.

``state``     :class:`PairViewerState`, the viewer's logic (pure Python, no display)
``scene``     pyvista scenes and the static PNG fallback (:func:`render_png`)
``widgets``   :class:`PairViewer`, the ipywidgets face-pair viewer
``figures``   one matplotlib function per figure, and :func:`save_figure`
``backend``   the one place that chooses the 3D backend (trame or static)
``legend``    colour keys (legends) and colour bars: what the colours of a picture mean
``examples``  old path of :mod:`midsurf_lib.teaching.examples` (``load_example`` is served from it)

Heavy modules (pyvista, ipywidgets, matplotlib) are imported on first use, so
``import midsurf_lib.viz`` is cheap.
"""

from __future__ import annotations

import importlib

from midsurf_lib.viz.backend import configure as configure_backend
from midsurf_lib.viz.backend import fast_mode
from midsurf_lib.viz.state import PairViewerState, Partner, relations_matrix, retained_edges, scores_from_pairs

_LAZY = {
    "PairScene": "scene",
    "face_colors": "scene",
    "render_png": "scene",
    "render_image": "scene",
    "export_html": "scene",
    "nonblank_fraction": "scene",
    "PairViewer": "widgets",
    "pair_viewer": "widgets",
    "save_figure": "figures",
    "figure_png": "figures",
    "load_example": "examples",
    "with_colour_key": "legend",
    "colour_key": "legend",
    "add_colour_bar": "legend",
}

__all__ = [  # noqa: RUF022 - eager names first, then the lazy ones (_LAZY)
    "configure_backend",
    "fast_mode",
    "PairViewerState",
    "Partner",
    "relations_matrix",
    "retained_edges",
    "scores_from_pairs",
    "PairScene",
    "face_colors",
    "render_png",
    "render_image",
    "export_html",
    "nonblank_fraction",
    "PairViewer",
    "pair_viewer",
    "save_figure",
    "figure_png",
    "load_example",
    "with_colour_key",
    "colour_key",
    "add_colour_bar",
]
assert set(__all__[7:]) == set(_LAZY)


def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module(f"midsurf_lib.viz.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'midsurf_lib.viz' has no attribute {name!r}")
