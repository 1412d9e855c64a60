"""Visualisation: viewer logic without a screen, off-screen scenes, widgets, figures."""

from __future__ import annotations

import colorsys

import numpy as np
import pytest
import pyvista

pyvista.OFF_SCREEN = True

from midsurf_lib.compose import compose
from midsurf_lib.dataset import read_relations
from midsurf_lib.errors import MidSurfError
from midsurf_lib.viz import backend
from midsurf_lib.viz.state import PairViewerState, relations_matrix, retained_edges, scores_from_pairs


@pytest.fixture(scope="module")
def example():
    from midsurf_lib.teaching.examples import shelled_box

    return shelled_box()


def random_scores(n, seed=0):
    rng = np.random.default_rng(seed)
    P = rng.random((n, n))
    P = (P + P.T) / 2
    np.fill_diagonal(P, 0)
    return P


# ------------------------------------------------------------------------ state


def test_theta_rethresholds_and_recomposes():
    P = random_scores(12)
    s = PairViewerState(P, theta=0.2)
    seen = []
    s.observe(lambda st, what: seen.append(what))
    sizes = []
    for t in np.linspace(0, 1, 11):
        s.set_theta(t)
        i, j = s.edges.T
        assert np.all(i < j) and np.all(P[i, j] >= t)
        assert len(s.edges) == int((P[np.triu_indices(12, 1)] >= t).sum())
        assert s.composition == compose(s.edges)
        sizes.append(len(s.edges))
    assert sizes == sorted(sizes, reverse=True)
    assert seen == ["theta"] * 11
    assert s.summary()["edges"] == sizes[-1]


def test_select_face_lists_partners_by_score():
    P = random_scores(8, seed=1)
    s = PairViewerState(P, theta=0.5, annotations=[(3, 1)])
    partners = s.select_face(3)
    assert s.selected == 3
    assert [p.face for p in partners] == sorted(set(range(8)) - {3}, key=lambda j: -P[3, j])
    assert all(p.retained == (P[3, p.face] >= 0.5) for p in partners)
    assert [p.face for p in partners if p.annotated] == [1]
    assert len(s.select_face(3, top=2)) == 2
    assert s.select_face(None) == [] and s.selected is None
    with pytest.raises(MidSurfError, match="out of range"):
        s.select_face(8)


def test_toggle_and_save_annotations_round_trip(tmp_path):
    s = PairViewerState(random_scores(6), theta=0.5, annotations=[(0, 1)])
    assert s.toggle_relation(4, 2) is True
    assert s.annotations == {(0, 1), (2, 4)} and s.dirty
    assert s.toggle_relation(1, 0) is False
    assert s.annotations == {(2, 4)}
    with pytest.raises(MidSurfError):
        s.toggle_relation(3, 3)
    s.toggle_relation(0, 5)
    path = s.save_annotations(tmp_path / "m.txt")
    assert not s.dirty
    assert read_relations(path, n_faces=6).tolist() == [[0, 5], [2, 4]]
    assert not list(tmp_path.glob("*.tmp"))  # atomic: no leftovers
    s2 = PairViewerState(n_faces=6).load_annotations(path)
    assert s2.annotations == s.annotations
    assert s2.mode == "annotate" and s2.composition.groups == (((0,), (5,)), ((2,), (4,)))


def test_annotate_mode_composes_the_annotation_set():
    P = random_scores(7, seed=2)
    s = PairViewerState(P, theta=0.9)
    s.set_mode("annotate")
    assert len(s.edges) == 0
    for a, b in [(0, 1), (1, 2), (2, 0)]:
        s.toggle_relation(a, b)
    assert s.composition.non_bipartite == ((0, 1, 2),)
    s.set_mode("scores")
    assert s.edges.tolist() == retained_edges(P, 0.9).tolist()
    s.set_theta(0.3).adopt_edges()
    assert s.annotations == {tuple(e) for e in retained_edges(P, 0.3).tolist()}


def test_state_rejects_bad_inputs():
    with pytest.raises(MidSurfError, match="symmetric"):
        PairViewerState(np.triu(np.ones((3, 3)), 1))
    with pytest.raises(MidSurfError, match="NaN"):
        PairViewerState(np.full((2, 2), np.nan))
    with pytest.raises(MidSurfError):
        PairViewerState()


def test_pair_matrix_helpers():
    n = 5
    vals = np.arange(10.0)
    M = scores_from_pairs(vals, n)
    assert np.allclose(M, M.T) and np.all(np.diag(M) == 0)
    i, j = np.triu_indices(n, 1)
    assert M[i, j].tolist() == vals.tolist()
    with pytest.raises(MidSurfError):
        scores_from_pairs(vals[:3], n)
    R = relations_matrix([(0, 3), (4, 1)], n)
    assert R.sum() == 4 and R[3, 0] == 1 and R[1, 4] == 1


# ------------------------------------------------------------------------ colours and scenes


def test_face_colours_follow_the_scheme():
    from midsurf_lib.viz.scene import LATERAL_RGB, NON_BIPARTITE_RGB, face_colors

    comp = compose([(0, 1), (0, 2), (3, 4), (5, 6), (6, 7), (7, 5)])
    rgb = face_colors(comp, 10)
    hsv = np.array([colorsys.rgb_to_hsv(*c) for c in rgb])
    # sides of one group: same hue, side 0 lighter than side 1
    assert np.isclose(hsv[0, 0], hsv[1, 0]) and np.isclose(hsv[1], hsv[2]).all()
    assert hsv[0, 2] > hsv[1, 2] and hsv[0, 1] < hsv[1, 1]
    assert not np.isclose(hsv[0, 0], hsv[3, 0])  # another group, another hue
    assert rgb[5:8].tolist() == [list(NON_BIPARTITE_RGB)] * 3
    assert rgb[8].tolist() == list(LATERAL_RGB) and rgb[9].tolist() == list(LATERAL_RGB)
    # group hues stay away from the failure red
    from midsurf_lib.viz.scene import group_hue

    hues = np.array([group_hue(k) for k in range(200)])
    assert np.all((hues > 0.05) & (hues < 0.93))


def test_render_png_is_not_blank_and_shows_the_groups(example, tmp_path):
    from PIL import Image

    from midsurf_lib.viz.scene import nonblank_fraction, render_png

    ref = example.reference
    path = render_png(example.model, ref, tmp_path / "ref.png", window_size=(320, 240))
    img = np.asarray(Image.open(path))[..., :3]
    assert img.shape == (240, 320, 3)
    assert 0.1 < nonblank_fraction(img) < 0.95
    lateral = render_png(example.model, compose([]), tmp_path / "lat.png", window_size=(320, 240))
    assert (np.asarray(Image.open(lateral))[..., :3] != img).any(axis=2).mean() > 0.05
    assert not list(tmp_path.glob("*.tmp"))


def test_scene_updates_in_place_and_layers(example):
    from midsurf_lib.viz.scene import PairScene, score_per_face

    m = example.model
    P = relations_matrix(example.relations, m.n_faces) * 0.9
    scene = PairScene(m, example.reference, scores=P, window_size=(240, 180),
                      midsurface=(m.tri_vertices * 0.5, m.tri_faces))
    try:
        base = scene.image()
        scene.update(compose([(0, 1), (1, 2), (2, 0)]))
        assert (scene.image() != base).any(axis=2).mean() > 0.01
        assert scene.plotter.renderer.actors["outline_nonbipartite"] is not None
        scene.set_layer("heatmap", True)
        assert scene._actors["heatmap"].GetVisibility() and not scene._actors["solid"].GetVisibility()
        scene.set_layer("midsurface", True)
        assert scene._actors["midsurface"].GetVisibility()
        with pytest.raises(ValueError):
            scene.set_layer("nope", True)
        tri = int(np.flatnonzero(m.tri_face_id == 4)[0])
        assert scene.pick_face(tri) == 4 and scene.pick_face(-1) is None
    finally:
        scene.close()
    s = score_per_face(P, selected=0)
    assert s[0] == 1.0 and s[8] == pytest.approx(0.9)
    assert score_per_face(P).max() == pytest.approx(0.9)


# ------------------------------------------------------------------------ widget


def test_static_viewer_slider_face_and_save(example, tmp_path):
    from midsurf_lib.viz.widgets import PairViewer

    m = example.model
    P = random_scores(m.n_faces, seed=3)
    v = PairViewer(m, P, theta=0.3, annotations=example.relations, backend="static", window_size=(240, 180))
    png0, text0 = bytes(v._view.value), v.summary.value
    v.theta.value = 0.85
    assert v.state.theta == 0.85 and v.summary.value != text0
    assert bytes(v._view.value) != png0  # the static image was re-rendered
    v.face.value = 2
    assert v.state.selected == 2 and "face 2" in v.partners_box.value
    v.other.value = 5
    assert v.toggle_relation() is True and (2, 5) in v.state.annotations
    v.layer_boxes["heatmap"].value = True
    v.mode.value = "annotate"
    assert v.state.composition == compose(sorted(v.state.annotations))
    out = v.save(tmp_path / "edited.txt")
    assert len(read_relations(out)) == len(example.relations) + 1
    v.scene.close()


# ------------------------------------------------------------------------ backend


def test_backend_resolution(monkeypatch):
    monkeypatch.delenv("MIDSURF_3D_BACKEND", raising=False)
    monkeypatch.setenv("MIDSURF_FAST", "1")
    assert backend.fast_mode() and backend.resolve() == "static"
    monkeypatch.setenv("MIDSURF_3D_BACKEND", "static")
    monkeypatch.delenv("MIDSURF_FAST")
    assert backend.resolve() == "static"
    assert backend.resolve("static") == "static"
    with pytest.raises(ValueError):
        backend.resolve("vr")
    if backend.trame_available():
        monkeypatch.delenv("MIDSURF_3D_BACKEND")
        monkeypatch.setenv("PYVISTA_OFF_SCREEN", "false")
        assert backend.resolve() == "trame"
    assert backend.configure("static") == "static" and pyvista.OFF_SCREEN


# ------------------------------------------------------------------------ figures


def test_every_figure_function_returns_a_figure(tmp_path):
    from matplotlib.figure import Figure

    from midsurf_lib.viz import figures as F

    rng = np.random.default_rng(0)
    th = np.linspace(0, 1, 21)
    log_csv = "epoch,train_loss,val_loss,val_ap,val_f1,lr\n" + "".join(
        f"{e},{1 / (e + 1):.4f},{1.2 / (e + 1):.4f},{0.5 + e / 40:.3f},{0.4 + e / 40:.3f},0.0003\n" for e in range(10)
    )
    imgs = {f"seed {k}": rng.integers(0, 255, (20, 30, 3), dtype=np.uint8) for k in range(3)}
    figs = {
        "heatmap": F.score_heatmap(random_scores(9), labels=np.array([[0, 1], [2, 3]]), theta=0.5, order=range(8, -1, -1)),
        "sweep": F.threshold_sweep(th, 1 - th / 2, th[::-1], selected=0.4),
        "completion": F.completion_by_kind({"MidSurfNet": {"constant": 0.9, "variable": 0.7, "multi-wall": 0.6, "all": 0.8},
                                            "rules": {"constant": 0.5, "variable": 0.3, "multi-wall": 0.2, "all": 0.4}}),
        "completion1": F.completion_by_kind({"constant": 1.0, "all": 0.5}),
        "faces": F.metrics_by_face_bins(F.FACE_BINS, rng.random(6), rng.random(6), counts=[1, 2, 3, 4, 5, 6]),
        "faces2": F.metrics_by_face_bins(["a", "b"], {"m1": [0.9, 0.8], "m2": [0.5, 0.4]}, {"m1": [0.1, 0.2], "m2": [0.3, 0.9]}),
        "density": F.metrics_by_density_bins([0, 1, 2, 5], {"precision": [0.9, 0.8, 0.7], "F1": [0.8, 0.7, 0.6]}, counts=[3, 2, 1]),
        "thickness": F.thickness_histogram(np.r_[rng.normal(1.5, 0.02, 50), rng.normal(3, 0.03, 30)], nominal=[1.5, 3.0]),
        "learning": F.learning_curves(log_csv),
        "panel": F.grouping_panel(imgs),
        "scatter": F.criteria_scatter(rng.random(40), rng.random(40), rng.random(40) > 0.8, x_threshold=0.3),
    }
    for name, fig in figs.items():
        assert isinstance(fig, Figure), name
    p = F.save_figure(figs["sweep"], tmp_path / "out" / "sweep.png")
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    s = F.save_figure(figs["heatmap"], tmp_path / "heat.svg")
    assert b"<svg" in s.read_bytes()[:400]
    assert not list(tmp_path.rglob("*.tmp"))
    log = F.read_log_csv(log_csv)
    assert log["epoch"].tolist() == list(range(10)) and np.isnan(F.read_log_csv("a,b\n1,\n")["b"][0])


# ------------------------------------------------------------------------ helpers for the notebooks


def test_fixed_threshold_rule_and_report():
    from midsurf_lib.viz.widgets import fixed_threshold_rule, rule_report, threshold_explorer

    crit = np.array([[0.01, -1.0, 0.9, 1.0], [0.01, -1.0, 0.1, 0.2], [0.5, -1.0, 0.9, 0.9], [0.01, 0.2, 0.9, 0.9]])
    keep = fixed_threshold_rule(crit, 100.0, d_max=2.0, n_max=-0.9, o_min=0.5)
    assert keep.tolist() == [True, False, False, False]
    rows = rule_report({"a": {"criteria": crit, "diag": 100.0, "positive": np.array([1, 1, 0, 0], bool)},
                        "b": {"criteria": crit, "diag": 100.0, "positive": None}}, 2.0, -0.9, 0.5)
    assert rows[0]["precision"] == 1.0 and rows[0]["recall"] == 0.5 and "f1" not in rows[1]
    box = threshold_explorer({"a": {"criteria": crit, "diag": 100.0, "positive": np.array([1, 1, 0, 0], bool)}})
    box.children[0].children[2].value = 0.05  # overlap slider
    assert box.report[0]["recall"] == 1.0


def test_support_graph_figure_and_png():
    from matplotlib.figure import Figure

    from midsurf_lib.viz.figures import figure_png, support_graph

    fig = support_graph([(0, 2), (1, 2), (3, 4), (4, 5), (5, 3)], n_faces=8)
    assert isinstance(fig, Figure) and "1 non-bipartite" in fig.axes[0].get_title()
    assert figure_png(fig)[:4] == b"\x89PNG"


def test_midsurface_layer_accepts_shell_like_objects(example):
    from types import SimpleNamespace

    from midsurf_lib.viz.scene import midsurface_mesh

    m = example.model
    shell = SimpleNamespace(nodes=m.tri_vertices, triangles=m.tri_faces, thickness=np.full(len(m.tri_faces), 2.0))
    mesh = midsurface_mesh(shell)
    assert mesh.n_cells == len(m.tri_faces) and "thickness" in mesh.cell_data
    assert midsurface_mesh({"vertices": m.tri_vertices, "triangles": m.tri_faces}).n_cells == len(m.tri_faces)
    with pytest.raises(TypeError):
        midsurface_mesh(SimpleNamespace())


def test_export_html_and_empty_bins(example, tmp_path):
    from midsurf_lib.viz import figures as F
    from midsurf_lib.viz.scene import export_html

    if not backend.trame_available():
        pytest.skip("trame-pyvista not installed")
    out = export_html(example.model, example.reference, tmp_path / "scene.html", window_size=(200, 150))
    assert out.stat().st_size > 1000 and b"<html" in out.read_bytes()[:2000].lower()
    assert not list(tmp_path.glob("*.html.*"))
    # breakdowns may hold empty bins (None)
    F.metrics_by_face_bins(["a", "b"], [0.5, None], [None, 0.1])
    F.metrics_by_density_bins(["a", "b"], {"F1": [None, 0.3]})
    F.completion_by_kind({"m": {"constant": None, "all": 0.5}})


def test_learning_curves_read_the_training_log_layout():
    from midsurf_lib.viz.figures import learning_curves

    cols = ["epoch", "loss", "loss_s", "lr", "val_ap", "val_f1", "theta", "is_best", "time_s"]
    rows = [",".join(cols)] + [f"{e},{1 / (e + 1)},{0.5 / (e + 1)},3e-4,{0.5 + e / 20},{0.4 + e / 20},0.5,{int(e == 3)},{e}"
                               for e in range(6)]
    fig = learning_curves("\n".join(rows) + "\n")
    left, right = ([line.get_label() for line in ax.lines] for ax in fig.axes[:2])
    assert left[:2] == ["loss", "loss_s"]
    assert right[:2] == ["val_ap", "val_f1"] and "theta" not in right and right[-1] == "selected (epoch 3)"


@pytest.fixture
def no_network(monkeypatch):
    """Every attempt to reach another host (DNS or connect) is recorded and refused."""
    import socket

    attempts = []

    def refuse(*args, **kwargs):
        attempts.append(args[1:] if args and isinstance(args[0], socket.socket) else args)
        raise OSError("network blocked by the test")

    real_connect = socket.socket.connect

    def connect(sock, address):
        if sock.family == getattr(socket, "AF_UNIX", None) or (isinstance(address, tuple) and address[0] in ("127.0.0.1", "::1", "localhost")):
            return real_connect(sock, address)
        return refuse(sock, address)

    monkeypatch.setattr(socket.socket, "connect", connect)
    monkeypatch.setattr(socket, "create_connection", refuse)
    monkeypatch.setattr(socket, "getaddrinfo", refuse)
    return attempts


def test_html_pages_fetch_nothing_and_try_no_network(example, tmp_path, no_network, capsys):
    import re

    from midsurf_lib.viz.backend import offline_html
    from midsurf_lib.viz.scene import export_html

    out = export_html(example.model, example.reference, tmp_path / "scene.html", window_size=(200, 150))
    text = out.read_text(errors="replace")
    assert no_network == [], f"network attempts while exporting: {no_network}"
    assert "kitware.github.io/vtk-js/icon" not in text and '<link rel="icon" href="data:,">' in text
    assert not re.search(r"<(script|link|img)[^>]+(src|href)=[\"']https?://", text)
    assert "Traceback" not in capsys.readouterr().err
    # the favicon template vtk.js writes at run time is what the page would fetch
    assert offline_html('<head></head>"https://kitware.github.io/vtk-js/icon/favicon-${t}x${t}.png"').count("https") == 0
