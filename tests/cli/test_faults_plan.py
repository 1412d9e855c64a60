"""Fault injection, the output plan (issue 32): every destination of ``midsurface``,
``modal`` and ``pair`` is checked before any work (no output equal to an input or to
another output, no folder or special file where a file goes, no two batch parts with
one name), and the files of one run are committed together, so a run that fails
half-way leaves every old output as it was. The input STEP file is never written.
"""

from __future__ import annotations

import json
import os
import shutil

import pytest

from midsurf_lib import io as mio
from midsurf_lib.errors import MidSurfError

from fault_helpers import assert_one_line_error, l_bracket, make_fifo, needs_samples, run_cli, tree  # noqa: F401

pytestmark = needs_samples


@pytest.fixture
def part(l_bracket, tmp_path, monkeypatch):
    """``part.step`` (the L-bracket) and ``part.txt`` (its groups) in the current folder, a tmp folder."""
    step, labels = l_bracket
    shutil.copy(step, tmp_path / "part.step")
    shutil.copy(labels, tmp_path / "part.txt")
    monkeypatch.chdir(tmp_path)
    return tmp_path


# ------------------------------------------------------------ outputs against inputs and each other


@pytest.mark.parametrize(
    "argv, needle",
    [(["--out", "b.vtu", "--json", "part.step"], "part.step: --json would overwrite the input STEP file"),
     (["--out", "part.step", "--format", "inp"], "part.step: --format inp does not match the suffix '.step'"),
     (["--out", "a.vtu", "--json", "a.vtu"], "a.vtu: --json would overwrite --out"),
     (["--out", "c.vtu", "--png", "c.json"], "c.json: --png would overwrite the report beside --out"),
     (["--out", "d.vtu", "--html", "d.vtu"], "d.vtu: --html would overwrite --out"),
     (["--out", "x.inp", "--format", "vtu"], "x.inp: --format vtu does not match the suffix '.inp'"),
     (["--out", "e.vtu", "--json", "link.json"], "link.json: --json would overwrite the input STEP file"),
     (["--out", "f.vtu", "--json", "part.txt"], "part.txt: --json would overwrite the groups file")],
)  # fmt: skip
def test_midsurface_outputs_never_overwrite_the_input_or_each_other(argv, needle, part, capfd):
    os.symlink("part.step", part / "link.json")
    before = tree(part)
    rc, out, err = run_cli(["midsurface", "part.step", "--groups", "part.txt", *argv], capfd)
    assert_one_line_error(rc, err, needle)
    assert tree(part) == before  # nothing written, nothing replaced, no temporaries


@pytest.mark.parametrize("command", ["midsurface", "pair"])
def test_two_batch_parts_with_one_name_are_refused(command, part, capfd):
    for d in ("in", "dup"):
        (part / d).mkdir()
        shutil.copy(part / "part.step", part / d / "a.step")
    argv = ["--out", "D", "--pairing", "midsurfer"] if command == "midsurface" else ["--json", "D"]
    rc, out, err = run_cli([command, "in/a.step", "dup/a.step", *argv], capfd)
    assert_one_line_error(rc, err, "the mesh of dup/a.step" if command == "midsurface" else "dup/a.step",
                          "would overwrite", "in/a.step", "rename one")  # fmt: skip
    assert not (part / "D").exists()


def test_json_names_a_folder_when_out_is_one(part, capfd):
    (part / "meshes").mkdir()
    rc, out, err = run_cli(["midsurface", "part.step", "--groups", "part.txt", "--out", "meshes", "--json", "reports"], capfd)
    assert rc == 0, err
    assert (part / "meshes" / "part.vtu").is_file() and not (part / "meshes" / "part.json").exists()
    assert json.loads((part / "reports" / "part.json").read_text())["mesh_file"] == "meshes/part.vtu"


# ------------------------------------------------------------ special files, checked before any work


def test_modal_outputs_are_checked_before_any_work(part, capfd):
    out = part / "M"
    (out / "modal.png").mkdir(parents=True)
    (out / "modal.json").write_text("solid-reference results")
    (out / "modal.md").write_text("solid-reference table")
    before = tree(part)
    rc, _, err = run_cli(["modal", "part.step", "--groups", "part.txt", "--out", out], capfd)
    assert_one_line_error(rc, err, out / "modal.png", "is a directory")  # the progress line never came: no work
    os.rmdir(out / "modal.png")
    os.unlink(out / "modal.md")
    make_fifo(out, "modal.md")
    rc, _, err = run_cli(["modal", "part.step", "--groups", "part.txt", "--out", out], capfd)
    assert_one_line_error(rc, err, out / "modal.md", "is a FIFO")
    assert (out / "modal.json").read_text() == before["M/modal.json"].decode()


def test_batch_destination_that_is_a_fifo_stops_the_run_before_any_part(part, capfd):
    (part / "parts").mkdir()
    for name in ("a", "b"):
        shutil.copy(part / "part.step", part / "parts" / f"{name}.step")
    out = part / "out"
    out.mkdir()
    (out / "a.vtu").write_text("old mesh of a")
    make_fifo(out, "b.json")
    before = tree(part)
    rc, _, err = run_cli(["midsurface", "parts", "--pairing", "midsurfer", "--out", out, "--quiet"], capfd)
    assert_one_line_error(rc, err, out / "b.json", "FIFO")
    assert tree(part) == before


@pytest.mark.parametrize("where", ["fifo", "/dev/null"])
def test_special_file_as_an_output_folder_says_what_it_is(where, part, capfd):
    dest = make_fifo(part) if where == "fifo" else where
    rc, _, err = run_cli(["midsurface", "part.step", "part.step", "--out", dest, "--format", "vtu"], capfd)
    assert_one_line_error(rc, err, dest, "is a FIFO, expected a folder" if where == "fifo" else
                          "is a character device, expected a folder")  # fmt: skip


# ------------------------------------------------------------ a run failing half-way keeps the old outputs


def test_midsurface_render_failure_keeps_the_old_mesh_and_report(part, capfd, monkeypatch):
    from midsurf_lib.viz import shell_views

    def no_gl(*a, **kw):
        raise RuntimeError("could not open an OpenGL context")

    monkeypatch.setattr(shell_views, "render_shell_png", no_gl)
    (part / "p.vtu").write_text("old mesh")
    (part / "p.json").write_text("old report")
    before = tree(part)
    rc, _, err = run_cli(["midsurface", "part.step", "--groups", "part.txt", "--out", "p.vtu", "--png", "p.png"], capfd)
    assert_one_line_error(rc, err, "p.png: could not be rendered (RuntimeError: could not open an OpenGL context)")
    assert tree(part) == before  # the new mesh was written to a temporary, then dropped


def test_pair_render_failure_keeps_the_old_json(part, capfd, monkeypatch):
    from midsurf_lib.pipeline import DEFAULT_CHECKPOINT
    from midsurf_lib.viz import scene

    if not DEFAULT_CHECKPOINT.exists():
        pytest.skip("no shipped checkpoint")

    def no_gl(*a, **kw):
        raise RuntimeError("could not open an OpenGL context")

    monkeypatch.setattr(scene, "render_png", no_gl)
    (part / "p.json").write_text("previous result")
    before = tree(part)
    rc, _, err = run_cli(["pair", "part.step", "--json", "p.json", "--png", "p.png"], capfd)
    assert_one_line_error(rc, err, "p.png: could not be rendered")
    assert tree(part) == before


def test_modal_disk_full_while_writing_keeps_the_old_results(part, capfd, monkeypatch):
    import errno

    import midsurf_lib.shellcheck as sc

    class Full:
        def savefig(self, *a, **kw):
            raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(sc, "modal_figure", lambda res: Full())
    out = part / "M"
    out.mkdir()
    for name in ("modal.json", "modal.md", "modal.png"):
        (out / name).write_text(f"old {name}")
    before = tree(part)
    rc, _, err = run_cli(["modal", "part.step", "--groups", "part.txt", "--out", out, "--shell-only", "--mesh-size", "6",
                          "--quiet"], capfd)  # fmt: skip
    assert_one_line_error(rc, err, out / "modal.png", "No space left on device")
    assert tree(part) == before


def test_modal_refusing_a_loose_shell_writes_its_answer_and_drops_stale_pictures(part, capfd, monkeypatch):
    import midsurf_lib.cli.shell as cli_shell

    real = cli_shell._prepare

    def loose(*a, **kw):
        model, comp, shell, rep, thick = real(*a, **kw)
        rep["verdict"] = {"solvable": False, "status": "NOT ONE PIECE (a probe)", "warnings": []}
        return model, comp, shell, rep, thick

    monkeypatch.setattr(cli_shell, "_prepare", loose)
    out = part / "M"
    out.mkdir()
    for name in ("modal.json", "modal.md", "modal.png", "lumps.png"):
        (out / name).write_text(f"old {name}")
    rc, _, err = run_cli(["modal", "part.step", "--groups", "part.txt", "--out", out, "--quiet"], capfd)
    assert rc == cli_shell.EXIT_NOT_CONNECTED and "NOT ONE PIECE (a probe)" in err
    assert "NOT ONE PIECE" in json.loads((out / "modal.json").read_text())["error"]
    assert "Not solved" in (out / "modal.md").read_text()
    assert sorted(p.name for p in out.iterdir()) == ["modal.json", "modal.md"]  # no pictures of an earlier solve


# ------------------------------------------------------------ io.StagedFiles


def test_staged_files_are_committed_together_or_not_at_all(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.md"
    a.write_text("old a")
    b.write_text("old b")
    with pytest.raises(RuntimeError):
        with mio.StagedFiles() as staged:
            staged.write_json(a, {"new": 1})
            staged.write_text(b, "new b")
            assert a.read_text() == "old a"  # nothing renamed before the end
            raise RuntimeError("the run failed after writing")
    assert a.read_text() == "old a" and b.read_text() == "old b"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "b.md"]  # temporaries removed
    # a destination that became a folder before the commit fails the whole commit
    staged = mio.StagedFiles()
    staged.write_text(a, "new a")
    staged.write_text(b, "new b")
    b.unlink()
    b.mkdir()
    with pytest.raises(MidSurfError, match="b.md: is a directory"):
        staged.commit()
    assert a.read_text() == "old a" and sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "b.md"]
    os.rmdir(b)
    with mio.StagedFiles() as staged:
        staged.write_text(a, "new a")
        staged.remove_at_commit(tmp_path / "stale.png")  # absent: nothing to do
    assert a.read_text() == "new a"
