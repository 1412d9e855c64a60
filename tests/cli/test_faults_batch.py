"""Fault injection, batches (issue 32): one bad part (a malformed groups file, a render
failure, an unexpected exception, a bad STEP file) fails alone; the others are done, the
summary lists every part, each failure is one line on stderr, and the exit status is 1.
"""

from __future__ import annotations

import json
import shutil

import pytest

from fault_helpers import fake_picture, l_bracket, needs_samples, run_cli, tree  # noqa: F401

pytestmark = needs_samples

NAMES = ("a_groups", "b_good", "c_render", "d_crash")


def _error_lines(err: str) -> list[str]:
    return [ln.strip() for ln in err.replace("\r", "\n").splitlines() if ": error: " in ln]


def test_midsurface_batch_survives_one_bad_part_of_each_kind(l_bracket, tmp_path, capfd, monkeypatch):
    import midsurf_lib.cli.shell as cli_shell
    from midsurf_lib.viz import shell_views

    step, labels = l_bracket
    parts, groups, out = tmp_path / "parts", tmp_path / "groups", tmp_path / "out"
    for d in (parts, groups, out):
        d.mkdir()
    for name in NAMES:
        shutil.copy(step, parts / f"{name}.step")
        shutil.copy(labels, groups / f"{name}.txt")
        (out / f"{name}.vtu").write_text(f"old mesh of {name}")
        (out / f"{name}.json").write_text(f"old report of {name}")
    (groups / "a_groups.txt").write_text("0 2\n3 x\n")  # line 2 is not two face ids

    def render(model, comp, shell, path, **kw):
        if "c_render" in str(path):
            raise RuntimeError("could not open an OpenGL context")
        return fake_picture(model, comp, shell, path)

    real = cli_shell._prepare

    def prepare(step, args, groups_file):
        if step.stem == "d_crash":
            raise ValueError("a bug in the kit")
        return real(step, args, groups_file)

    monkeypatch.setattr(shell_views, "render_shell_png", render)
    monkeypatch.setattr(cli_shell, "_prepare", prepare)
    before = tree(out)
    # --jobs 1: the faults are monkeypatched into this process, which worker processes would not see
    rc, text, err = run_cli(["midsurface", parts, "--groups", groups, "--out", out, "--png", tmp_path / "png", "--quiet",
                             "--jobs", "1"], capfd)  # fmt: skip
    assert rc == 1
    assert _error_lines(err) == [
        f"{parts / 'a_groups.step'}: error: {groups / 'a_groups.txt'}:2: expected two face ids, got '3 x'",
        f"{parts / 'c_render.step'}: error: {tmp_path / 'png' / 'c_render.png'}: could not be rendered "
        "(RuntimeError: could not open an OpenGL context)",
        f"{parts / 'd_crash.step'}: error: unexpected ValueError: a bug in the kit",
    ]
    assert "Traceback" not in err
    assert "4 part(s): 1 with one component per wall set, 3 failed" in text
    for name in NAMES:
        assert f"| {name} |" in text
    # the good part is written (mesh and report together), the failed parts keep their old files
    assert json.loads((out / "b_good.json").read_text())["mesh_file"] == str(out / "b_good.vtu")
    assert (out / "b_good.vtu").read_bytes() != before["b_good.vtu"]
    for name in ("a_groups", "c_render", "d_crash"):
        assert (out / f"{name}.vtu").read_bytes() == before[f"{name}.vtu"]
        assert (out / f"{name}.json").read_bytes() == before[f"{name}.json"]
    assert sorted(p.name for p in (tmp_path / "png").iterdir()) == ["b_good.png"]


def test_pair_batch_reports_a_bad_part_on_stderr_and_goes_on(l_bracket, tmp_path, capfd):
    from midsurf_lib.pipeline import DEFAULT_CHECKPOINT

    if not DEFAULT_CHECKPOINT.exists():
        pytest.skip("no shipped checkpoint")
    parts = tmp_path / "parts"
    parts.mkdir()
    (parts / "a.step").write_bytes(b"")
    shutil.copy(l_bracket[0], parts / "b.step")
    rc, text, err = run_cli(["pair", parts, "--json", tmp_path / "js"], capfd)
    assert rc == 1
    assert _error_lines(err) == [f"{parts / 'a.step'}: error: {parts / 'a.step'}: file is empty"]
    assert "| a | error: " in text and "| b | 8 |" in text and "2 part(s), 1 failed" in text
    assert sorted(p.name for p in (tmp_path / "js").iterdir()) == ["b.json"]
