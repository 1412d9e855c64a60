"""Fault injection, destinations: special files, directories, paths under a regular file,
read-only folders, symbolic links, permission bits, outputs that would replace an input or
each other, and runs that fail half-way (nothing written before is lost or replaced).
"""

from __future__ import annotations

import os
import shutil
import stat
from pathlib import Path

import pytest

from midsurf_lib import io as mio
from midsurf_lib.errors import MidSurfError

from conftest import SAMPLES
from fault_helpers import IS_ROOT, SAMPLE, assert_one_line_error, make_fifo, needs_samples, run_cli

pytestmark = needs_samples

# ---------------------------------------------------------------------- destinations


def test_safe_write_refuses_special_files_and_directories(tmp_path):
    fifo = make_fifo(tmp_path)
    with pytest.raises(MidSurfError, match="FIFO.*refusing to replace"):
        mio.write_text(fifo, "x")
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    with pytest.raises(MidSurfError, match="is a directory"):
        mio.write_text(tmp_path, "x")
    with pytest.raises(MidSurfError, match="character device"):
        mio.check_output_file("/dev/null")  # checked only: never written
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    assert not list(tmp_path.glob(".*tmp"))


@pytest.mark.skipif(not IS_ROOT, reason="creating a character device needs root")
def test_pair_json_onto_a_character_device_keeps_it(tmp_path, capfd):
    node = tmp_path / "node"
    os.mknod(node, 0o644 | stat.S_IFCHR, os.makedev(1, 3))
    rc, out, err = run_cli(["pair", SAMPLE, "--json", node], capfd)
    assert_one_line_error(rc, err, node, "character device")
    assert stat.S_ISCHR(os.lstat(node).st_mode)


def test_safe_write_under_a_regular_file_and_missing_folders(tmp_path):
    f = tmp_path / "file"
    f.write_text("keep")
    with pytest.raises(MidSurfError, match="is not a folder"):
        mio.write_text(f / "sub" / "x.json", "x")
    assert f.read_text() == "keep"
    assert mio.write_text(tmp_path / "a" / "b" / "x.json", "ok").read_text() == "ok"


def test_safe_write_follows_symlinks(tmp_path):
    target = tmp_path / "real.json"
    target.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(target)
    mio.write_text(link, "new")
    assert link.is_symlink() and target.read_text() == "new"


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_new_files_get_the_umask_mode(umask, mode, tmp_path):
    from PIL import Image

    old = os.umask(umask)
    try:
        j = mio.write_json(tmp_path / "a.json", {"x": 1})
        png = mio.write_with(tmp_path / "a.png", lambda t: Image.new("RGB", (4, 4)).save(t, format="PNG"))
        html = mio.write_with(tmp_path / "a.html", lambda t: Path(t).write_text("<html/>"), suffix=".html")
    finally:
        os.umask(old)
    for p in (j, png, html):
        assert stat.S_IMODE(os.stat(p).st_mode) == mode, p


def test_replaced_file_keeps_its_mode(tmp_path):
    p = tmp_path / "x.json"
    p.write_text("old")
    os.chmod(p, 0o640)
    mio.write_text(p, "new")
    assert stat.S_IMODE(os.stat(p).st_mode) == 0o640 and p.read_text() == "new"


def test_failed_write_keeps_the_old_file(tmp_path):
    p = tmp_path / "x.json"
    p.write_text("old")

    def broken(tmp):
        Path(tmp).write_text("half")
        raise RuntimeError("writer crashed")

    with pytest.raises(RuntimeError):
        mio.write_with(p, broken)
    assert p.read_text() == "old" and sorted(x.name for x in tmp_path.iterdir()) == ["x.json"]


def test_unwritable_folder_is_one_line_error(tmp_path, monkeypatch, capfd):
    import tempfile

    def denied(*a, **kw):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "mkstemp", denied)  # what a read-only folder does, also for root
    with pytest.raises(MidSurfError, match="x.json: cannot be written .Permission denied"):
        mio.write_text(tmp_path / "x.json", "x")


@pytest.mark.skipif(IS_ROOT, reason="root may write into read-only folders")
def test_read_only_folder_is_refused_before_any_work(tmp_path, capfd):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        rc, out, err = run_cli(["pair", SAMPLE, "--json", ro / "x.json"], capfd)
        assert_one_line_error(rc, err, ro / "x.json", "not writable")
        rc, out, err = run_cli(["evaluate", "--data", SAMPLES, "--out", ro / "sub"], capfd)
        assert_one_line_error(rc, err, ro / "sub", "not writable")
    finally:
        ro.chmod(0o755)


@pytest.mark.parametrize("bad", ["dir", "under_file", "fifo"])
@pytest.mark.parametrize("option", ["--json", "--png", "--html"])
def test_pair_output_paths_are_checked_before_any_output(option, bad, tmp_path, capfd):
    f = tmp_path / "file"
    f.write_text("x")
    dest = {"dir": tmp_path, "under_file": f / "out", "fifo": make_fifo(tmp_path)}[bad]
    good = tmp_path / "previous.json"
    good.write_text("previous result")
    argv = ["pair", SAMPLE, option, dest] + (["--json", good] if option != "--json" else ["--png", tmp_path / "g.png"])
    rc, out, err = run_cli(argv, capfd)
    assert_one_line_error(rc, err, dest)
    assert good.read_text() == "previous result"  # nothing written before the error
    assert not (tmp_path / "g.png").exists()


def test_pair_outputs_never_overwrite_the_input_or_each_other(tmp_path, capfd):
    step = tmp_path / "part.step"
    shutil.copy(SAMPLE, step)
    rc, out, err = run_cli(["pair", step, "--json", step], capfd)
    assert_one_line_error(rc, err, step, "--json would overwrite the input STEP file")
    assert step.read_bytes() == SAMPLE.read_bytes()
    rc, out, err = run_cli(["pair", step, "--json", tmp_path / "a", "--png", tmp_path / "a"], capfd)
    assert_one_line_error(rc, err, "--png would overwrite --json")


def test_render_failure_is_one_line_error(tmp_path, monkeypatch, capfd):
    from midsurf_lib.viz import scene

    def no_gl(*a, **kw):
        raise RuntimeError("could not open an OpenGL context\nmore details")

    monkeypatch.setattr(scene, "render_png", no_gl)
    rc, out, err = run_cli(["pair", SAMPLE, "--json", tmp_path / "r.json", "--png", tmp_path / "r.png"], capfd)
    assert_one_line_error(rc, err, tmp_path / "r.png", "could not be rendered", "OpenGL context")
    assert not (tmp_path / "r.png").exists()


def test_evaluate_out_naming_a_file_fails_before_evaluating(tmp_path, capfd):
    f = tmp_path / "file"
    f.write_text("keep")
    rc, out, err = run_cli(["evaluate", "--data", SAMPLES, "--cache", tmp_path / "c", "--out", f], capfd)
    assert_one_line_error(rc, err, f, "expected a folder")
    assert out == "" and f.read_text() == "keep" and not (tmp_path / "c").exists()


def test_generate_out_naming_a_file(tmp_path, capfd):
    f = tmp_path / "file"
    f.write_text("keep")
    rc, out, err = run_cli(["data", "generate", "--out", f, "--n", "2", "--quiet"], capfd)
    assert_one_line_error(rc, err, f, "expected a folder")
    assert f.read_text() == "keep"
