"""`midsurf midsurface`, `midsurf modal`, `midsurf info` thickness, lazy start-up (midsurf_lib.cli.shell)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from tests.conftest import REPO, SAMPLES, real_step_files

T = 2.0


def _opposing_relations(model, t: float, min_area: float = 50.0):
    """Planar face pairs with antiparallel normals exactly ``t`` apart (a test-side labeller)."""
    n = model.sample_normals.mean(axis=1)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    out = []
    for i in range(model.n_faces):
        for j in range(i + 1, model.n_faces):
            if model.area[i] < min_area or model.area[j] < min_area or n[i] @ n[j] > -0.999:
                continue
            if abs(abs((model.centroid[j] - model.centroid[i]) @ n[i]) - t) < 1e-6:
                out.append((i, j))
    return out


@pytest.fixture(scope="module")
def l_bracket(cq, tmp_path_factory):
    """An L-bracket STEP file (flanges 50 x 30 and 40 x 30, t = 2) and its label file."""
    from midsurf_lib.brep import load_step, save_step

    d = tmp_path_factory.mktemp("lb")
    prof = [(0, 0), (50, 0), (50, T), (T, T), (T, 40), (0, 40)]
    step = save_step(cq.Workplane("XZ").polyline(prof).close().extrude(30).solids().val(), d / "l_bracket.step")
    model = load_step(step)
    rel = _opposing_relations(model, T)
    assert len(rel) == 2
    labels = d / "l_bracket.txt"
    labels.write_text("".join(f"{i} {j}\n" for i, j in rel))
    return step, labels, model


def _run(capsys, *argv):
    from midsurf_lib.cli import main

    rc = main([str(a) for a in argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


# ------------------------------------------------------------------- library pieces


def test_doctests():
    import doctest
    import importlib
    import pkgutil

    import midsurf_lib.shellcheck as sc

    mods = [sc] + [importlib.import_module(f"{sc.__name__}.{m.name}") for m in pkgutil.iter_modules(sc.__path__)]
    results = [doctest.testmod(m) for m in mods]
    assert sum(r.failed for r in results) == 0 and sum(r.attempted for r in results) >= 4


def test_read_groups_file_txt_and_json_agree(l_bracket, tmp_path):
    from midsurf_lib.shellcheck import read_groups_file

    _, labels, model = l_bracket
    comp = read_groups_file(labels, model.n_faces)
    assert len(comp.groups) == 2 and not comp.non_bipartite
    js = tmp_path / "pair.json"
    js.write_text(json.dumps(comp.to_json()))
    assert read_groups_file(js, model.n_faces).groups == comp.groups
    js.write_text(json.dumps({"support_relations": [[a, b, 0.9] for a, b in _opposing_relations(model, T)]}))
    assert read_groups_file(js, model.n_faces).groups == comp.groups
    bad = tmp_path / "bad.txt"
    bad.write_text(f"0 {model.n_faces + 3}\n")
    from midsurf_lib.errors import MidSurfError

    with pytest.raises(MidSurfError, match="out of range"):
        read_groups_file(bad, model.n_faces)


def test_report_of_an_open_l_bracket_names_the_junction(l_bracket):
    from midsurf_lib.midsurface import build_midsurface
    from midsurf_lib.shellcheck import format_report, read_groups_file, shell_report

    _, labels, model = l_bracket
    comp = read_groups_file(labels, model.n_faces)
    joined = shell_report(model, build_midsurface(model, comp), comp)
    assert joined["n_components"] == 1 and joined["n_wall_sets"] == 1 and joined["connected_as_walls"]
    assert joined["open_junctions"] == []
    assert joined["volume_ratio"] == pytest.approx(1.0, abs=0.03)
    assert joined["thickness_classes"][0][0] == pytest.approx(T)
    rep = shell_report(model, build_midsurface(model, comp, join=False), comp)
    assert rep["n_components"] == 2 and rep["n_wall_sets"] == 1 and not rep["connected_as_walls"]
    (j,) = rep["open_junctions"]
    assert sorted(j["groups"]) == [0, 1]
    # each flange ends t/2 short of the other mid-plane: the boundaries are t/sqrt(2) apart, at the corner
    assert j["size_mm"] == pytest.approx(T / math.sqrt(2), rel=1e-3)
    x, _, z = j["location_mm"]
    assert x == pytest.approx(T, abs=0.6) and z == pytest.approx(T, abs=0.6)
    assert "OPEN JUNCTIONS: 1" in format_report(rep)


def test_report_does_not_call_a_joined_junction_open(l_bracket):
    """A builder gap between two pieces of groups that share nodes elsewhere is not an open
    junction (it used to be listed at 0 mm); between groups that share no node it is."""
    import dataclasses

    from midsurf_lib.midsurface import build_midsurface
    from midsurf_lib.midsurface.result import Gap
    from midsurf_lib.shellcheck import read_groups_file, shell_report

    _, labels, model = l_bracket
    comp = read_groups_file(labels, model.n_faces)
    far = (Gap(0, 1, 7.5, T, False),)
    joined = build_midsurface(model, comp)
    assert shell_report(model, dataclasses.replace(joined, gaps=far), comp)["open_junctions"] == []
    loose = build_midsurface(model, comp, join=False)
    (j,) = shell_report(model, dataclasses.replace(loose, gaps=far), comp)["open_junctions"]
    assert sorted(j["groups"]) == [0, 1] and j["size_mm"] > 0


def test_default_element_size_is_bounded_by_the_thickness():
    from midsurf_lib.shellcheck import default_element_size

    assert default_element_size(2.0, 50.0) == 2.0  # small part: one thickness
    assert default_element_size(0.8, 800.0) == pytest.approx(3.2)  # large thin panel: 4 t
    assert default_element_size(2.0, 400.0) == pytest.approx(5.0)  # diagonal / 80 in between


def test_thickness_histogram_finds_the_wall(l_bracket):
    from midsurf_lib.shellcheck import wall_thickness

    ts = wall_thickness(l_bracket[2])
    assert ts.dominant == pytest.approx(T, rel=0.02)
    text = ts.text_histogram()
    assert "#" in text and "mm |" in text


# ---------------------------------------------------------------------------- CLI


def test_midsurface_command_writes_mesh_and_report(l_bracket, tmp_path, capsys):
    import meshio

    step, labels, _ = l_bracket
    out = tmp_path / "lb.inp"
    rc, text, _ = _run(capsys, "midsurface", step, "--groups", labels, "--out", out)
    assert rc == 0
    assert "components: 1 (wall sets: 1) -> connected" in text and "open junctions: none" in text
    rep = json.loads(out.with_suffix(".json").read_text())
    assert rep["n_components"] == 1 and rep["pairing"]["source"].startswith("file")
    assert rep["element_size_mm"] == pytest.approx(T, rel=0.05)
    deck = out.read_text()
    assert "*SHELL SECTION" in deck and deck.count("*ELEMENT, TYPE=S3") == 1
    rc, _, _ = _run(capsys, "midsurface", step, "--groups", labels, "--out", tmp_path / "lb.vtu", "--mesh-size", "4")
    mesh = meshio.read(tmp_path / "lb.vtu")
    assert rc == 0 and np.allclose(mesh.cell_data["thickness"][0], T, rtol=1e-3)
    assert len(mesh.cells[0].data) < rep["n_triangles"]  # a coarser size gives fewer triangles


def test_midsurface_batch_over_a_folder(tmp_path, capsys):
    parts = tmp_path / "parts"
    labels = tmp_path / "labels"
    parts.mkdir()
    labels.mkdir()
    for name in ("synth_00009", "synth_00000"):
        (parts / f"{name}.step").write_bytes((SAMPLES / f"{name}.step").read_bytes())
        (labels / f"{name}.txt").write_bytes((SAMPLES / f"{name}.txt").read_bytes())
    out = tmp_path / "shells"
    rc, text, _ = _run(capsys, "midsurface", parts, "--groups", labels, "--out", out, "--format", "bdf", "--quiet")
    assert rc == 0
    for name in ("synth_00009", "synth_00000"):
        assert (out / f"{name}.bdf").read_text().startswith("$ MidSurf Kit")
        assert json.loads((out / f"{name}.json").read_text())["model"] == name
    assert "| part | faces | groups |" in text and "2 part(s)" in text


def test_modal_refuses_a_loose_shell_and_names_the_junction(l_bracket, tmp_path, capsys, monkeypatch):
    import midsurf_lib.shellcheck as sc
    from midsurf_lib.cli.shell import EXIT_NOT_CONNECTED

    real = sc.build_shell

    def unjoined(model, comp, **kw):
        from midsurf_lib.midsurface import build_midsurface

        return build_midsurface(model, comp, join=False, config=kw.get("config"))

    monkeypatch.setattr(sc, "build_shell", unjoined)
    step, labels, _ = l_bracket
    rc, _, err = _run(capsys, "modal", step, "--groups", labels, "--out", tmp_path / "m", "--shell-only")
    assert rc == EXIT_NOT_CONNECTED
    assert "open junction(s): groups 0-1 (1.41 mm" in err and "--allow-open" in err
    assert "error" in json.loads((tmp_path / "m" / "modal.json").read_text())
    assert "NOT ONE PIECE" in err or "NOT CONNECTED" in err  # the verdict midsurface prints, word for word
    # --allow-open: each piece solved on its own, six rigid-body modes each, no comparison
    rc, text, _ = _run(capsys, "modal", step, "--groups", labels, "--out", tmp_path / "m2", "--allow-open", "--quiet")
    res = json.loads((tmp_path / "m2" / "modal.json").read_text())
    assert rc == 0 and [p["n_rigid"] for p in res["shell"]["pieces"]] == [6, 6]
    assert "comparison" not in res and "the shell is in 2 pieces" in res["solid"]["skipped"]
    monkeypatch.setattr(sc, "build_shell", real)


def test_modal_shell_and_solid_of_an_l_bracket(l_bracket, tmp_path, capsys):
    step, labels, _ = l_bracket
    rc, text, _ = _run(capsys, "modal", step, "--groups", labels, "--out", tmp_path / "m", "--modes", "4",
                       "--mesh-size", "3")  # fmt: skip
    assert rc == 0
    res = json.loads((tmp_path / "m" / "modal.json").read_text())
    assert res["shell"]["n_rigid"] == 6 and res["solid"]["n_rigid"] == 6
    cmp = res["comparison"]
    assert len(cmp["modes"]) == 4 and cmp["matching"] == "mac"
    assert cmp["freq_rel"] < 0.03, cmp  # the shell of an L-bracket is within a few % of the solid
    md = (tmp_path / "m" / "modal.md").read_text()
    assert "| mode | shell mode | shell [Hz] | solid [Hz]" in md and "matched by MAC" in md
    assert (tmp_path / "m" / "modal.png").stat().st_size > 5000
    assert "rigid-body modes: shell 6, solid 6" in text


def test_modal_skips_a_solid_over_the_budget(l_bracket, tmp_path, capsys):
    step, labels, _ = l_bracket
    rc, text, _ = _run(capsys, "modal", step, "--groups", labels, "--out", tmp_path / "m", "--max-solid-dof", "100")
    assert rc == 0 and "solid: skipped (estimated" in text
    res = json.loads((tmp_path / "m" / "modal.json").read_text())
    assert "comparison" not in res and len(res["shell"]["frequencies_hz"]) >= 6


def test_info_prints_the_wall_thickness(capsys):
    rc, text, _ = _run(capsys, "info", SAMPLES / "synth_00009.step")
    assert rc == 0
    assert "wall thickness: dominant" in text and "thickness histogram" in text


def test_help_imports_no_heavy_library():
    code = ("import sys; from midsurf_lib.cli import build_parser; build_parser(['--help']); "
            "print(sorted(m for m in ('OCP', 'torch', 'cadquery', 'pyvista', 'gmsh') if m in sys.modules))")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_pictures_have_legend_views_and_work_offline(l_bracket, tmp_path):
    import re

    from PIL import Image

    from midsurf_lib.midsurface import build_midsurface
    from midsurf_lib.shellcheck import read_groups_file
    from midsurf_lib.viz.scene import nonblank_fraction
    from midsurf_lib.viz.shell_views import VIEWS, export_shell_html, legend_entries, render_shell_png

    _, labels, model = l_bracket
    comp = read_groups_file(labels, model.n_faces)
    shell = build_midsurface(model, comp)
    png = render_shell_png(model, comp, shell, tmp_path / "v.png", face_ids=True, panel_size=(200, 160))
    img = np.asarray(Image.open(png))
    assert img.shape[:2] == (2 * 160, len(VIEWS) * 200 + 300) and nonblank_fraction(img) > 0.05
    labels_ = [lab for lab, _ in legend_entries(comp, model.n_faces)]
    assert "group 0 side A (1 faces)" in labels_ and any(lab.startswith("lateral faces") for lab in labels_)
    html = export_shell_html(model, comp, shell, tmp_path / "v.html").read_text(errors="replace")
    assert not re.search(r"<(script|link|img)[^>]+(src|href)=[\"']https?://", html)
    assert "kitware.github.io/vtk-js/icon" not in html  # the favicon vtk.js would fetch when the page opens
    assert 'id="midsurf-legend"' in html and "group 0 side A (1 faces)" in html and "wall thickness 2-2 mm" in html


@pytest.mark.skipif(not real_step_files(), reason="../shared/realdata not present")
def test_real_part_chain_with_rule_groups(tmp_path, capsys):
    step = next((p for p in real_step_files() if p.stem == "openamr_motor_bracket"), None)
    if step is None:
        pytest.skip("openamr_motor_bracket.step not in ../shared/realdata")
    rc, text, _ = _run(capsys, "midsurface", step, "--pairing", "midsurfer", "--out", tmp_path / "mb.bdf")
    rep = json.loads((tmp_path / "mb.json").read_text())
    assert rc == 0 and rep["n_components"] == 1 and rep["n_triangles"] < 30_000
    assert rep["volume_ratio"] == pytest.approx(1.0, abs=0.02)


def test_pair_accepts_a_folder_and_writes_one_json_per_part(tmp_path, capsys):
    from midsurf_lib.pipeline import DEFAULT_CHECKPOINT

    if not DEFAULT_CHECKPOINT.exists():
        pytest.skip("no shipped checkpoint")
    parts = tmp_path / "parts"
    parts.mkdir()
    for name in ("synth_00000", "synth_00001"):
        (parts / f"{name}.step").write_bytes((SAMPLES / f"{name}.step").read_bytes())
    rc, text, _ = _run(capsys, "pair", parts, "--json", tmp_path / "js")
    assert rc == 0 and "| synth_00001 | 40 |" in text and "2 part(s), 0 failed" in text
    for name in ("synth_00000", "synth_00001"):
        assert json.loads((tmp_path / "js" / f"{name}.json").read_text())["model"] == name


def test_solid_bbox_check_tolerates_a_mesh_slightly_inside_the_step_box():
    from midsurf_lib.errors import MidSurfError
    from midsurf_lib.fea.solid import check_bbox

    step = np.array([[0.0, 0.0, 0.0], [100.0, 60.0, 20.0]])
    inner = step + np.array([[0.0, 0.21, 0.0], [0.0, 0.0, -0.21]])  # the expansion card's 0.21 mm
    check_bbox(inner, step, h=0.75)  # within one element inside: accepted
    with pytest.raises(MidSurfError, match="inside"):
        check_bbox(step + np.array([[0.0, 2.0, 0.0], [0.0, 0.0, 0.0]]), step, h=0.75)  # a lost wall
    with pytest.raises(MidSurfError, match="outside"):
        check_bbox(step + np.array([[0.0, -0.21, 0.0], [0.0, 0.0, 0.0]]), step, h=0.75)  # mesh beyond the part


def test_shell_quality_key_prefers_connected_then_volume_then_fewer_gaps():
    from midsurf_lib.shellcheck import shell_quality_key

    def rep(connected, ratio, n_open, pieces=1):
        return {"connected_as_walls": connected, "volume_ratio": ratio, "open_junctions": [{}] * n_open,
                "n_components": pieces}  # fmt: skip

    ranked = sorted([rep(False, 1.0, 0), rep(True, 0.47, 0), rep(True, 0.83, 0), rep(True, 1.002, 1), rep(True, 1.001, 0),
                     rep(True, 1.0, 0, pieces=3)], key=shell_quality_key)  # fmt: skip
    assert [(r["volume_ratio"], len(r["open_junctions"]), r["n_components"]) for r in ranked] == [
        (1.001, 0, 1), (1.002, 1, 1), (0.83, 0, 1), (0.47, 0, 1), (1.0, 0, 3), (1.0, 0, 1)]  # one piece before coverage


def test_best_rule_pairing_tries_every_rule_pipeline(l_bracket, tmp_path, capsys):
    step, _, _ = l_bracket
    rc, text, _ = _run(capsys, "midsurface", step, "--pairing", "best-rule", "--out", tmp_path / "b.vtu")
    rep = json.loads((tmp_path / "b.json").read_text())
    assert rc == 0 and "(best of midsurfer, classical, woo)" in text
    assert [c["source"] for c in rep["pairing"]["candidates"]] == ["rules:midsurfer", "rules:classical", "rules:woo"]
    assert rep["connected_as_walls"] and rep["volume_ratio"] == pytest.approx(1.0, abs=0.03)


@pytest.mark.parametrize("good", ["model", "classical"])
def test_best_pairing_ranks_the_model_with_the_rules(l_bracket, tmp_path, capsys, monkeypatch, good):
    """``--pairing best`` pairs with the model and every rule pipeline, builds the shell of
    the grouping that the cheap checks rank first (it accounts for both flanges) and keeps
    it, whichever source gave it; the rest are not built."""
    import midsurf_lib.shellcheck as sc
    from midsurf_lib.compose import Composition

    step, labels, model = l_bracket
    full = sc.read_groups_file(labels, model.n_faces)
    assert len(full.groups) == 2
    one_flange = Composition(full.groups[:1], ())
    calls = []

    def fake(model, source, *a, **k):
        calls.append(source)
        return (full if source == good else one_flange), {"source": f"fake:{source}", "seconds": 0.0}

    monkeypatch.setattr(sc.best, "groups_for", fake)  # where best_shell looks it up
    pairing = ["--pairing", "best"] if good == "model" else []  # best is the default
    rc, text, _ = _run(capsys, "midsurface", step, *pairing, "--out", tmp_path / "b.vtu")
    rep = json.loads((tmp_path / "b.json").read_text())
    assert rc == 0 and calls == ["model", "midsurfer", "classical"]  # woo (slow) only when no other gives a shell
    assert rep["pairing"]["source"] == f"fake:{good} (best of model, midsurfer, classical, woo)"
    cands = {c["source"]: c for c in rep["pairing"]["candidates"]}
    label = "model" if good == "model" else f"rules:{good}"
    assert cands[label]["volume_ratio"] == pytest.approx(1.0, abs=0.03) and rep["pairing"]["built"] == [label]
    assert all(c["volume_ratio_est"] < 0.7 for s, c in cands.items() if s != label and c["status"] != "not paired")
    assert "not built" in text and "chosen: " in text and cands["rules:woo"]["status"] == "not paired"


def test_model_real_source_loads_the_real_part_variant(l_bracket, tmp_path, capsys):
    """``--pairing model-real`` pairs with ``midsurfnet_real.pt`` (its own threshold), and
    ``--checkpoint`` does not redirect it."""
    from midsurf_lib.pipeline import DEFAULT_CHECKPOINT, REAL_CHECKPOINT

    step, _, _ = l_bracket
    rc, _, _ = _run(capsys, "midsurface", step, "--pairing", "model-real", "--checkpoint", DEFAULT_CHECKPOINT,
                    "--out", tmp_path / "r.vtu")  # fmt: skip
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rc == 0 and rep["pairing"]["source"] == f"MidSurfNet ({REAL_CHECKPOINT})"
    assert rep["n_groups"] == 2 and rep["connected_as_walls"]


def test_no_groups_says_which_source_and_what_to_try(l_bracket, tmp_path, capsys, monkeypatch):
    import midsurf_lib.shellcheck as sc
    from midsurf_lib.compose import Composition

    monkeypatch.setattr(sc, "groups_for", lambda *a, **k: (Composition((), ()), {"source": "MidSurfNet (test)", "seconds": 0.0}))
    rc, _, err = _run(capsys, "midsurface", l_bracket[0], "--pairing", "model", "--out", tmp_path / "x.vtu")
    assert rc == 2 and "MidSurfNet (test) found no face groups" in err and "--pairing best" in err
    assert not (tmp_path / "x.vtu").exists()


def test_groups_only_picture(l_bracket, tmp_path):
    from PIL import Image

    from midsurf_lib.shellcheck import read_groups_file
    from midsurf_lib.viz.shell_views import VIEWS, render_shell_png

    _, labels, model = l_bracket
    comp = read_groups_file(labels, model.n_faces)
    img = np.asarray(Image.open(render_shell_png(model, comp, None, tmp_path / "g.png", panel_size=(200, 160))))
    assert img.shape[:2] == (160, len(VIEWS) * 200 + 300)


def test_modal_refuses_two_wall_sets_and_says_walls_are_missing(l_bracket, tmp_path, capsys, monkeypatch):
    import midsurf_lib.shellcheck as sc
    from midsurf_lib.cli.shell import EXIT_NOT_CONNECTED

    real = sc.shell_report

    def two_sets(*a, **k):  # as if the two flanges were linked only through an ungrouped wall
        rep = real(*a, **k)
        rep.update(n_components=2, n_wall_sets=2, wall_sets=[[0], [1]], connected_as_walls=True, open_junctions=[])
        rep["verdict"] = sc.shell_verdict(rep)
        return rep

    monkeypatch.setattr(sc, "shell_report", two_sets)
    step, labels, _ = l_bracket
    rc, _, err = _run(capsys, "modal", step, "--groups", labels, "--out", tmp_path / "m", "--shell-only")
    assert rc == EXIT_NOT_CONNECTED
    assert "2 wall sets that no grouped wall links ([0]; [1])" in err and "open junction(s): none" in err


def test_modal_markdown_warns_about_extra_rigid_modes():
    from midsurf_lib.shellcheck import modal_markdown

    res = {"model": "x", "n_modes": 2, "solid": {"skipped": "--shell-only"},
           "shell": {"n_dof": 60, "seconds": 1.0, "n_rigid": 8, "n_components": 1, "frequencies_hz": [10.0, 20.0]}}  # fmt: skip
    assert "WARNING: 8 rigid-body modes for 1 component(s), expected 6" in modal_markdown(res)
    res["shell"]["n_rigid"] = 6
    assert "WARNING" not in modal_markdown(res)


def test_report_flags_a_group_held_by_one_node(l_bracket):
    import dataclasses

    from scipy.spatial import cKDTree

    from midsurf_lib.midsurface import build_midsurface
    from midsurf_lib.shellcheck import format_report, read_groups_file, shell_report, shell_quality_key

    _, labels, model = l_bracket
    comp = read_groups_file(labels, model.n_faces)
    opened = build_midsurface(model, comp, join=False)
    tris, gid = np.array(opened.triangles), np.asarray(opened.group_id)
    n0, n1 = np.unique(tris[gid == 0]), np.unique(tris[gid == 1])
    d, j = cKDTree(opened.nodes[n0]).query(opened.nodes[n1])
    k = int(np.argmin(d))
    tris[tris == n1[k]] = n0[j[k]]  # the two flanges now share exactly one node: a point hinge
    pinned = dataclasses.replace(opened, triangles=tris)
    rep = shell_report(model, pinned, comp)
    assert rep["n_components"] == 1 and rep["connected_as_walls"]
    assert sorted(w["group"] for w in rep["weak_groups"]) == [0, 1] and rep["weak_groups"][0]["shared_nodes"] == 1
    assert "WEAKLY ATTACHED: group 0 shares only 1 node(s)" in format_report(rep)
    good = shell_report(model, build_midsurface(model, comp), comp)
    assert good["weak_groups"] == [] and shell_quality_key(good) < shell_quality_key(rep)


def test_shell_quality_key_ranks_a_weak_group_below_a_small_volume_difference():
    from midsurf_lib.shellcheck import shell_quality_key

    weak = {"connected_as_walls": True, "volume_ratio": 1.002, "open_junctions": [], "weak_groups": [{"group": 3}]}
    sound = {"connected_as_walls": True, "volume_ratio": 1.02, "open_junctions": [{}], "weak_groups": []}
    missing = {"connected_as_walls": True, "volume_ratio": 0.4, "open_junctions": [], "weak_groups": []}
    assert sorted([missing, weak, sound], key=shell_quality_key) == [sound, weak, missing]


def test_midsurface_on_a_folder_of_one_part_writes_into_the_out_folder(tmp_path, capsys):
    parts = tmp_path / "parts"
    parts.mkdir()
    (parts / "synth_00009.step").write_bytes((SAMPLES / "synth_00009.step").read_bytes())
    rc, _, _ = _run(capsys, "midsurface", parts, "--groups", SAMPLES, "--out", tmp_path / "shells", "--quiet")
    assert rc == 0 and (tmp_path / "shells" / "synth_00009.vtu").is_file()
    assert json.loads((tmp_path / "shells" / "synth_00009.json").read_text())["n_components"] >= 1


def test_outputs_follow_the_umask(l_bracket, tmp_path, capsys):
    import os
    import stat

    step, labels, _ = l_bracket
    old = os.umask(0o027)
    try:
        rc, _, _ = _run(capsys, "midsurface", step, "--groups", labels, "--out", tmp_path / "u.bdf")
    finally:
        os.umask(old)
    assert rc == 0
    for name in ("u.bdf", "u.json"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o640, name


@pytest.mark.parametrize("argv", [["modal", "x.step", "--modes", "0"], ["midsurface", "x.step", "--out", "a.vtu", "--mesh-size", "-1"],
                                  ["midsurface", "x.step", "--out", "a.vtu", "--max-elements", "3"],
                                  ["midsurface", "x.step", "--out", "a.vtu", "--mesh-size", "nan"],
                                  ["modal", "x.step", "--lumps", "--narrow-width", "-1"]])  # fmt: skip
def test_bad_numbers_are_usage_errors(argv, capsys):
    from midsurf_lib.cli import main

    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2 and "must be" in capsys.readouterr().err


@pytest.mark.parametrize("levels", ["-1", "5", "two"])
def test_tie_refine_takes_zero_to_four_splits(levels, capsys):
    from midsurf_lib.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["modal", "x.step", "--lumps", "--tie-refine", levels])
    assert exc.value.code == 2 and "--tie-refine" in capsys.readouterr().err


def test_modal_with_lumps_solves_the_shell_with_its_corner_material(l_bracket, tmp_path, capsys):
    step, labels, _ = l_bracket
    rc, text, _ = _run(capsys, "modal", step, "--groups", labels, "--out", tmp_path / "m", "--modes", "4",
                       "--mesh-size", "3", "--lumps")  # fmt: skip
    assert rc == 0
    res = json.loads((tmp_path / "m" / "modal.json").read_text())
    mixed, cmp = res["mixed"], res["comparison_mixed"]
    assert mixed["n_rigid"] == 6 and mixed["n_components"] == 1
    assert 0 < mixed["n_lump_tets"] < mixed["n_tets"] and mixed["n_dof"] < res["solid"]["n_dof"]
    assert len(cmp["modes"]) == 4 and cmp["freq_rel"] < 0.03, cmp
    assert "Shell with lumps against the solid" in (tmp_path / "m" / "modal.md").read_text()
    assert (tmp_path / "m" / "lumps.png").stat().st_size > 5000  # where the lumps are, three views
    assert "shell with lumps:" in text
    # the L-bracket's flanges are plates (many thicknesses across): nothing is narrow, unless the bar is raised
    assert mixed["n_narrow_triangles"] == 0 and mixed["narrow_width"] == 3.0
    # the triangles the corner lumps are tied to are split twice by default
    assert mixed["tie_refine"] == 2 and mixed["n_shell_triangles"] > res["shell_report"]["n_triangles"]
    assert "shell triangles after splitting the tied ones 2 time(s)" in text
    rc, _, _ = _run(capsys, "modal", step, "--groups", labels, "--out", tmp_path / "w", "--modes", "4",
                    "--mesh-size", "3", "--lumps", "--narrow-width", "1000", "--tie-refine", "0")  # fmt: skip
    wide = json.loads((tmp_path / "w" / "modal.json").read_text())["mixed"]
    assert rc == 0 and wide["narrow_width"] == 1000.0
    assert wide["tie_refine"] == 0 and wide["n_shell_triangles"] == res["shell_report"]["n_triangles"]
    assert wide["n_narrow_triangles"] == 0  # every patch narrow: the shell is kept (nothing to tie lumps to)


def test_modal_with_lumps_and_no_mesh_in_the_budget_says_so(l_bracket, tmp_path, capsys):
    step, labels, _ = l_bracket
    rc, text, _ = _run(capsys, "modal", step, "--groups", labels, "--out", tmp_path / "m", "--max-solid-dof", "100",
                       "--lumps")  # fmt: skip
    assert rc == 0 and "shell with lumps: skipped (no tetrahedral mesh within the budget)" in text
    assert "comparison_mixed" not in json.loads((tmp_path / "m" / "modal.json").read_text())


# ------------------------------------------------------------------- shell quality (issue 34)


def test_cracks_inside_a_wall_are_found_and_free_edges_are_not(l_bracket):
    import dataclasses

    from midsurf_lib.midsurface import build_midsurface
    from midsurf_lib.shellcheck import cheap_checks, read_groups_file, shell_report, wall_cracks

    _, labels, model = l_bracket
    comp = read_groups_file(labels, model.n_faces)
    shell = build_midsurface(model, comp)
    assert wall_cracks(model, shell) == []  # the free edges and the joined corner are edges of the part
    # a slit across the middle of the 50 mm flange, 20 mm long, well inside its faces
    cen = shell.nodes[shell.triangles].mean(axis=1)
    g = int(np.argmax(np.ptp(shell.nodes, axis=0)))  # the long direction
    flange = shell.group_id == shell.group_id[np.argmax(cen[:, g])]
    other = [a for a in range(3) if a != g and np.ptp(cen[flange, a]) > 5][0]
    mid = np.median(cen[flange, other])
    slit = flange & (np.abs(cen[:, g] - 25.0) < 1.2) & (np.abs(cen[:, other] - mid) < 10.0)
    cut = dataclasses.replace(shell, triangles=shell.triangles[~slit], thickness=shell.thickness[~slit],
                              group_id=shell.group_id[~slit])  # fmt: skip
    cracks = wall_cracks(model, cut)
    assert len(cracks) == 1 and cracks[0]["length_mm"] > 30, cracks  # both lips of the slit, about 2 x 20 mm
    rep = shell_report(model, cut, comp)
    assert any("crack" in w for w in rep["verdict"]["warnings"])
    chk = cheap_checks(model, comp)
    assert chk["n_wall_sets"] == 1 and chk["n_thickness_classes"] == 1
    assert chk["volume_ratio_est"] == pytest.approx(shell_report(model, shell, comp)["volume_ratio"], abs=0.06)


def test_one_verdict_for_midsurface_and_modal():
    from midsurf_lib.shellcheck import shell_verdict
    from midsurf_lib.shellcheck.quality import volume_warning

    base = {"n_components": 1, "n_wall_sets": 1, "connected_as_walls": True, "volume_ratio": 0.98}
    assert shell_verdict(base) == {"solvable": True, "status": "connected", "warnings": []}
    split = shell_verdict({**base, "n_components": 5, "n_wall_sets": 5})
    assert not split["solvable"] and split["status"].startswith("NOT ONE PIECE") and "modal` refuses" in split["status"]
    low = shell_verdict({**base, "volume_ratio": 0.625})
    assert low["solvable"] and low["warnings"] == [volume_warning(0.625)] and "missing" in low["warnings"][0]


def test_best_says_why_and_every_failure(l_bracket):
    from midsurf_lib.shellcheck.best import _why
    from midsurf_lib.shellcheck.report import format_candidate

    win = {"source": "rules:midsurfer", "status": "built", "key": (False, False, 0, False, 0, False, 0.001, 1),
           "volume_ratio": 0.999, "n_components": 1}
    run = {"source": "model", "status": "built", "key": (False, True, 3, False, 0, False, 0.2, 0), "volume_ratio": 0.8,
           "n_components": 3}
    assert _why(win, [run]) == "rules:midsurfer: one piece (model: 3 pieces)"
    worse = {**run, "n_components": 1, "volume_ratio": 1.0, "key": (False, False, 0, True, 0, False, 0.0, 0), "weak_groups": 1}
    cover = _why({**win, "volume_ratio": 0.7}, [worse])
    assert "no group held by one or two nodes" in cover and "WARNING: model covers more of the solid" in cover
    assert format_candidate({"source": "rules:woo", "status": "failed", "error": "no groups"}) == "rules:woo: failed (no groups)"
    assert "not built" in format_candidate({"source": "model", "status": "ranked", "volume_ratio_est": 0.5, "n_wall_sets": 2})


def test_modal_reuses_the_midsurface_result(l_bracket, tmp_path, capsys):
    step, labels, _ = l_bracket
    for suffix in (".vtu", ".inp"):
        mesh = tmp_path / f"lb{suffix}"
        rc, _, _ = _run(capsys, "midsurface", step, "--groups", labels, "--out", mesh, "--json", tmp_path / f"lb{suffix}.json")
        assert rc == 0
        rc, _, err = _run(capsys, "modal", step, "--from-json", tmp_path / f"lb{suffix}.json", "--shell-only", "--out",
                          tmp_path / f"re{suffix}")  # fmt: skip
        assert rc == 0 and "reading the shell of" in err and "pairing and building" not in err
    rc, _, err = _run(capsys, "modal", step, "--groups", labels, "--shell-only", "--out", tmp_path / "fresh")
    assert rc == 0 and "pairing and building the shell" in err and "solving the shell" in err  # progress on stderr
    fresh = json.loads((tmp_path / "fresh" / "modal.json").read_text())["shell"]["frequencies_hz"]
    for suffix in (".vtu", ".inp"):
        again = json.loads((tmp_path / f"re{suffix}" / "modal.json").read_text())["shell"]["frequencies_hz"]
        np.testing.assert_allclose(again, fresh, rtol=1e-6)
    other = SAMPLES / "synth_00009.step"
    rc, _, err = _run(capsys, "modal", other, "--from-json", tmp_path / "lb.vtu.json", "--shell-only", "--out", tmp_path / "x")
    assert rc == 2 and "report of l_bracket" in err and "not of synth_00009" in err
    (tmp_path / "lb.vtu").unlink()
    rc, _, err = _run(capsys, "modal", step, "--from-json", tmp_path / "lb.vtu.json", "--shell-only", "--out", tmp_path / "y")
    assert rc == 2 and "mesh file" in err and "missing" in err


def test_modal_writes_beside_the_step_file_by_default(l_bracket, tmp_path, capsys, monkeypatch):
    import shutil

    step, labels, _ = l_bracket
    part = tmp_path / "in" / step.name
    part.parent.mkdir()
    shutil.copy(step, part)
    monkeypatch.chdir(tmp_path)
    rc, _, _ = _run(capsys, "modal", part, "--groups", labels, "--shell-only", "--quiet")
    assert rc == 0 and (part.parent / "l_bracket_modal" / "modal.json").is_file() and not (tmp_path / "l_bracket_modal").exists()
