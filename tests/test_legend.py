"""Colour keys and colour bars (midsurf_lib.viz.legend): the key says what the picture shows."""

from __future__ import annotations

import doctest

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
import pyvista

pyvista.OFF_SCREEN = True

from matplotlib.colors import to_rgb

from midsurf_lib.compose import compose
from midsurf_lib.viz import legend
from midsurf_lib.viz.legend import GROUP_KEY, VIEWER_KEY, add_colour_bar, colour_key_html, group_shades, with_colour_key
from midsurf_lib.viz.scene import LATERAL_RGB, NON_BIPARTITE_RGB, PARTNER_RGB, SELECTED_RGB, face_colors


@pytest.fixture(scope="module")
def example():
    from midsurf_lib.teaching.examples import shelled_box

    return shelled_box()


def test_keys_use_the_colours_the_pictures_use():
    light, dark = group_shades()
    rgb = face_colors(compose([(0, 1)]), 2)
    assert np.allclose(light, rgb[0]) and np.allclose(dark, rgb[1]) and not np.allclose(light, dark)
    assert list(GROUP_KEY.values()) == [light, dark, LATERAL_RGB, NON_BIPARTITE_RGB]
    assert list(VIEWER_KEY)[:4] == list(GROUP_KEY)
    assert VIEWER_KEY["selected face (outline)"] == SELECTED_RGB
    assert VIEWER_KEY["its retained partners (outline)"] == PARTNER_RGB
    # a lateral face in a composition is drawn in the key's lateral colour
    assert np.allclose(face_colors(compose([(0, 1)]), 3)[2], GROUP_KEY["lateral face"])


@pytest.mark.parametrize("n_panels, ncol", [(1, 2), (4, 4)])
def test_figure_legend_lists_the_key_in_order(n_panels, ncol):
    import matplotlib.pyplot as plt

    fig, _ = plt.subplots(1, n_panels, squeeze=False, figsize=(3.0 * n_panels + 3, 3))
    try:
        assert with_colour_key(fig) is fig
        (leg,) = fig.legends
        assert [t.get_text() for t in leg.get_texts()] == list(GROUP_KEY)
        assert np.allclose([to_rgb(h.get_facecolor()) for h in leg.legend_handles], list(GROUP_KEY.values()))
        assert leg._ncols == ncol
        assert all(not ax.patches for ax in fig.axes)  # the key draws nothing into the panels
    finally:
        plt.close(fig)


def test_figure_legend_fits_a_narrow_figure():
    from midsurf_lib.viz.figures import grouping_panel

    fig = with_colour_key(grouping_panel({"one view": np.zeros((24, 32, 3), np.uint8)}, title="narrow"))
    (leg,) = fig.legends
    assert leg._ncols < 2 and leg.get_window_extent().width <= fig.bbox.width
    assert [t.get_text() for t in leg.get_texts()] == list(GROUP_KEY)


def test_figure_legend_takes_a_custom_key():
    import matplotlib.pyplot as plt

    fig, _ = plt.subplots()
    try:
        key = {"route faces": NON_BIPARTITE_RGB, "other faces": LATERAL_RGB}
        (leg,) = with_colour_key(fig, key).legends
        assert [t.get_text() for t in leg.get_texts()] == ["route faces", "other faces"]
    finally:
        plt.close(fig)


def test_html_key_has_a_swatch_per_entry():
    text = colour_key_html()
    assert text.startswith("<div class='midsurf-key'>") and text.count("<span") == len(VIEWER_KEY)
    for label in VIEWER_KEY:
        assert label in text
    assert "rgb(184,184,184)" in text and "rgb(219,20,20)" in text  # lateral grey, non-bipartite red
    assert "a &lt;b&gt;" in colour_key_html({"a <b>": LATERAL_RGB})  # labels are escaped
    assert legend.colour_key().data == text


def test_colour_bar_on_the_scene_and_the_viewer(example):
    from midsurf_lib.viz.scene import PairScene
    from midsurf_lib.viz.widgets import PairViewer

    m = example.model
    P = np.full((m.n_faces, m.n_faces), 0.5)
    np.fill_diagonal(P, 0)
    scene = PairScene(m, example.reference, scores=P, window_size=(240, 180))
    try:
        add_colour_bar(scene, "heatmap", "pair score")
        assert "pair score" in scene.plotter.scalar_bars
        assert scene.plotter.scalar_bars["pair score"].GetLookupTable().GetRange() == pytest.approx((0.0, 1.0))
        with pytest.raises(ValueError, match="no 'midsurface' layer"):
            add_colour_bar(scene, "midsurface", "thickness [mm]")
        with pytest.raises(ValueError, match="layer must be"):
            add_colour_bar(scene, "solid", "groups")
    finally:
        scene.close()

    v = PairViewer(m, P, theta=0.3, midsurface=(m.tri_vertices * 0.5, m.tri_faces), backend="static",
                   window_size=(240, 180))
    try:
        before = bytes(v._view.value)
        add_colour_bar(v, "heatmap", "pair score")
        assert "pair score" in v.scene.plotter.scalar_bars
        assert bytes(v._view.value) != before  # the static view was redrawn with the bar
    finally:
        v.scene.close()


def test_doctests():
    assert doctest.testmod(legend).failed == 0
