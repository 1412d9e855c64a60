"""Fault injection: damaged inputs, bad destinations and kills.

Every probe either gives a one-line error naming the file and the problem with a
non-zero exit status (and no traceback), or recovers (a damaged cache entry is rebuilt),
and nothing previously written is lost or replaced. Grouped by fault class:

- inputs: corrupt / truncated / empty / random STEP files, feature-cache entries,
  checkpoints, label and split files;
- destinations: special files, directories, paths under a regular file, read-only
  folders, symbolic links, permission bits;
- arguments: probabilities (``--theta``), counts (``--n 0``);
- kills: SIGKILL / SIGTERM of feature builds (workers must die too), generation and
  training (the rerun resumes to byte-identical results);
- real parts whose faces fail the first tessellation (``../shared/realdata_more``,
  skipped when absent).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import stat
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from midsurf_lib import io as mio
from midsurf_lib.cli import main
from midsurf_lib.errors import MidSurfError, MidSurfWarning, check_probability

from conftest import REPO, SAMPLES

pytestmark = pytest.mark.skipif(not (SAMPLES / "split.json").exists(), reason="data/samples absent")

REALDATA_MORE = REPO.parent / "shared" / "realdata_more"
SAMPLE = SAMPLES / "synth_00000.step"
IS_ROOT = hasattr(os, "geteuid") and os.geteuid() == 0


# --------------------------------------------------------------------------- helpers


def run_cli(argv, capfd):
    """``midsurf ARGV`` in this process: ``(status, stdout, stderr)`` at the descriptor level."""
    capfd.readouterr()
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse usage errors
        rc = exc.code
    out, err = capfd.readouterr()
    return rc, out, err


def assert_one_line_error(rc, err, *needles):
    """Non-zero status, exactly one line on stderr, no traceback, every needle in it."""
    assert rc not in (0, None), err
    assert "Traceback" not in err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("midsurf"), lines[0]
    for n in needles:
        assert str(n) in lines[0], (n, lines[0])
    return lines[0]


def descendants(pid: int) -> set[int]:
    """Child processes of ``pid``, recursively (Linux /proc)."""
    out, todo = set(), [pid]
    while todo:
        p = todo.pop()
        for task in Path(f"/proc/{p}/task").glob("*"):
            try:
                kids = [int(x) for x in (task / "children").read_text().split()]
            except OSError:
                continue
            for k in kids:
                if k not in out:
                    out.add(k)
                    todo.append(k)
    return out


def alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"  # a zombie is dead
    except OSError:
        return False


def cli_process(*argv, **kw):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, "-m", "midsurf_lib.cli", *map(str, argv)], cwd=REPO, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, **kw)  # fmt: skip


def wait_for(cond, timeout: float, step: float = 0.05) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(step)
    return False


@pytest.fixture(scope="module")
def sample_cache(tmp_path_factory):
    """Feature cache of the sample set, built once (one local job)."""
    from midsurf_lib.features.cache import build_cache

    cache = tmp_path_factory.mktemp("faults") / "cache"
    res = build_cache(sorted(SAMPLES.glob("*.step")), cache, jobs=1, progress=False)
    assert not [r for r in res if r.error]
    return cache


# ------------------------------------------------------------------------ STEP inputs


def _bad_steps(tmp_path):
    good = SAMPLE.read_bytes()
    rng = np.random.default_rng(0)
    files = {
        "empty": b"",
        "random": rng.integers(0, 256, 4096, dtype=np.uint8).tobytes(),
        "truncated": good[: len(good) // 3],
        "header_only": good[: good.index(b"DATA;")],
        "not_step": b"solid cube\nendsolid cube\n",
    }
    out = {}
    for name, data in files.items():
        p = tmp_path / f"{name}.step"
        p.write_bytes(data)
        out[name] = p
    return out


@pytest.mark.parametrize("kind", ["empty", "random", "truncated", "header_only", "not_step"])
def test_bad_step_file_is_one_line_error(kind, tmp_path, capfd):
    path = _bad_steps(tmp_path)[kind]
    rc, out, err = run_cli(["info", path], capfd)
    assert_one_line_error(rc, err, path)
    assert out == ""  # OCCT's own (ANSI-coloured) parser messages do not reach stdout


def test_truncated_step_error_quotes_the_parser(tmp_path, capfd):
    path = _bad_steps(tmp_path)["truncated"]
    rc, out, err = run_cli(["info", path], capfd)
    line = assert_one_line_error(rc, err, path, "corrupt STEP file")
    assert "\x1b[" not in line and "unexpected end of file" in line


def test_missing_and_directory_step(tmp_path, capfd):
    rc, _, err = run_cli(["info", tmp_path / "nope.step"], capfd)
    assert_one_line_error(rc, err, "nope.step", "not found")
    rc, _, err = run_cli(["info", tmp_path], capfd)
    assert_one_line_error(rc, err, tmp_path, "directory")


def test_multi_solid_error_names_the_cli_option(cq, tmp_path, capfd):
    from midsurf_lib.brep import save_step

    a = cq.Workplane().box(10, 10, 2)
    b = cq.Workplane().box(10, 10, 2).translate((30, 0, 0))
    p = save_step(cq.Compound.makeCompound([a.val(), b.val()]).wrapped, tmp_path / "two.step")
    rc, _, err = run_cli(["info", p], capfd)
    line = assert_one_line_error(rc, err, p, "2 solids", "--solid")
    assert "iter_step_solids" not in line
    rc, out, err = run_cli(["info", p, "--solid", "1"], capfd)
    assert rc == 0 and "6 faces" in out
    rc, _, err = run_cli(["info", p, "--solid", "5"], capfd)
    assert_one_line_error(rc, err, "out of range")


# ------------------------------------------------------------------- feature cache


def _damage(kind: str, data: bytes) -> bytes:
    rng = np.random.default_rng(1)
    if kind == "truncated":
        return data[: len(data) // 2]
    if kind == "bitflip":  # bytes spread over the file, so compressed array data is hit, not only headers
        b = bytearray(data)
        for k in range(1, 12):
            b[len(b) * k // 12] ^= 0x5A
        return bytes(b)
    if kind == "empty":
        return b""
    if kind == "random":
        return rng.integers(0, 256, len(data), dtype=np.uint8).tobytes()
    if kind == "tail_cut":
        return data[:-20]  # the zip directory is damaged, the arrays are not
    raise AssertionError(kind)


@pytest.mark.parametrize("kind", ["truncated", "bitflip", "empty", "random", "tail_cut"])
def test_damaged_cache_entry_is_rebuilt(kind, sample_cache, tmp_path):
    from midsurf_lib.brep import file_hash
    from midsurf_lib.features import FeatureConfig, load_or_compute
    from midsurf_lib.features.bundle import PairFeatures
    from midsurf_lib.features.cache import cache_path, config_key

    cache = tmp_path / "cache"
    shutil.copytree(sample_cache, cache)
    entry = cache_path(cache, file_hash(SAMPLE), config_key(FeatureConfig()))
    clean = entry.read_bytes()
    entry.write_bytes(_damage(kind, clean))
    with pytest.raises(MidSurfError, match=entry.name):
        PairFeatures.load(entry)
    with pytest.warns(MidSurfWarning, match="rebuilding the cache entry"):
        feats = load_or_compute(SAMPLE, cache)
    assert entry.read_bytes() == clean  # rebuilt, byte-identical
    assert feats.n_faces == PairFeatures.load(entry).n_faces


def test_features_build_and_evaluate_recover_from_damaged_entries(sample_cache, tmp_path, capfd):
    from midsurf_lib.dataset import Dataset
    from midsurf_lib.features.bundle import PairFeatures

    cache = tmp_path / "cache"
    shutil.copytree(sample_cache, cache)
    entries = sorted(cache.glob("*.npz"))
    clean = {p: p.read_bytes() for p in entries}
    for k, p in enumerate(entries):
        p.write_bytes(_damage(("truncated", "bitflip", "empty")[k % 3], clean[p]))
    test_names = Dataset(SAMPLES).split()["test"]
    # evaluate rebuilds the test split's entries (with and without --skip-broken)
    rc, out, err = run_cli(["evaluate", "--data", SAMPLES, "--cache", cache, "--out", tmp_path / "ev"], capfd)
    assert rc == 0 and "Traceback" not in err
    assert err.count("rebuilding the cache entry") == len(test_names)
    metrics = (tmp_path / "ev" / "metrics.json").read_text()
    json.loads(metrics, parse_constant=lambda c: pytest.fail(f"non-standard JSON token {c}"))
    # features build rebuilds every remaining entry
    rc, out, err = run_cli(["features", "build", SAMPLES, "--cache", cache, "--jobs", "1", "--quiet"], capfd)
    assert rc == 0 and "FAILED" not in out
    for p in entries:
        assert p.read_bytes() == clean[p]
        PairFeatures.load(p)


def test_stale_temporary_files_of_dead_writers_are_removed(tmp_path):
    dead = tmp_path / ".x.npz.999999999.abcd1234.tmp"  # no such process
    mine = tmp_path / f".y.npz.{os.getpid()}.abcd1234.tmp"
    other = tmp_path / "keep.tmp"
    for p in (dead, mine, other):
        p.write_bytes(b"partial")
    assert mio.remove_stale_temporaries(tmp_path) == [dead]
    assert not dead.exists() and mine.exists() and other.exists()


# ---------------------------------------------------------------------- checkpoints


def _bad_checkpoint(tmp_path, kind):
    import pickle

    import torch

    from midsurf_lib.pipeline import DEFAULT_CHECKPOINT

    p = tmp_path / f"{kind}.pt"
    good = DEFAULT_CHECKPOINT.read_bytes()
    if kind == "empty":
        p.write_bytes(b"")
    elif kind == "random":
        p.write_bytes(np.random.default_rng(2).integers(0, 256, 4096, dtype=np.uint8).tobytes())
    elif kind == "truncated":
        p.write_bytes(good[:2000])
    elif kind == "malicious":

        class Boom:
            def __reduce__(self):
                return (os.system, (f"touch {tmp_path / 'pwned'}",))

        p.write_bytes(pickle.dumps(Boom()))
    elif kind in ("theta_nan", "theta_2"):
        obj = torch.load(DEFAULT_CHECKPOINT, map_location="cpu", weights_only=True)
        meta = json.loads(obj["meta"])
        meta["theta"] = float("nan") if kind == "theta_nan" else 2.0
        obj["meta"] = json.dumps(meta)
        torch.save(obj, p)
    else:
        raise AssertionError(kind)
    return p


@pytest.mark.parametrize("kind", ["empty", "random", "truncated", "malicious", "theta_nan", "theta_2"])
def test_bad_checkpoint_is_one_line_error(kind, tmp_path, capfd):
    from midsurf_lib.checkpoint import load_checkpoint
    from midsurf_lib.pipeline import DEFAULT_CHECKPOINT

    if not DEFAULT_CHECKPOINT.exists():
        pytest.skip("no shipped checkpoint")
    p = _bad_checkpoint(tmp_path, kind)
    with pytest.raises(MidSurfError, match=p.name):
        load_checkpoint(p)
    rc, out, err = run_cli(["pair", SAMPLE, "--checkpoint", p], capfd)
    line = assert_one_line_error(rc, err, p)
    assert "weights_only" not in line and "arbitrary code" not in line  # no advice to load unsafely
    if kind.startswith("theta"):
        assert "probability" in line
    assert not (tmp_path / "pwned").exists()


# --------------------------------------------------------------- labels and splits


def _dataset_copy(tmp_path) -> Path:
    root = tmp_path / "ds"
    shutil.copytree(SAMPLES, root)
    return root


def test_data_stats_reports_a_missing_relation_file(tmp_path, capfd):
    root = _dataset_copy(tmp_path)
    (root / "synth_00003.txt").unlink()
    rc, out, err = run_cli(["data", "stats", root], capfd)
    assert_one_line_error(rc, err, root / "synth_00003.txt", "not found")


def test_data_stats_reports_a_split_naming_a_missing_model(tmp_path, capfd):
    root = _dataset_copy(tmp_path)
    name = json.loads((root / "split.json").read_text())["train"][0]
    for p in root.glob(f"{name}.*"):
        p.unlink()
    rc, out, err = run_cli(["data", "stats", root], capfd)
    assert_one_line_error(rc, err, root / "split.json", name)
    assert "(no split.json)" not in out


@pytest.mark.parametrize(
    "text, needle",
    [("0 1\n1 x\n", ":2: expected two face ids"), ("0 1\n0 999\n", ":2: face id 999 out of range"),
     ("0 1\n1 0\n", ":2: duplicate relation"), ("3 3\n", ":1: self pair")],
)  # fmt: skip
def test_bad_label_file_is_one_line_error(text, needle, tmp_path, capfd):
    root = _dataset_copy(tmp_path)
    (root / "synth_00000.txt").write_text(text)
    rc, out, err = run_cli(["data", "stats", root], capfd)
    assert_one_line_error(rc, err, "synth_00000.txt" + needle)


@pytest.mark.parametrize("content", [b"", b"{not json", b"\xff\xfe\x00garbage"])
def test_bad_split_file_is_one_line_error(content, tmp_path, capfd):
    root = _dataset_copy(tmp_path)
    (root / "split.json").write_bytes(content)
    rc, out, err = run_cli(["data", "stats", root], capfd)
    assert_one_line_error(rc, err, root / "split.json")


# ---------------------------------------------------------------------- destinations


def _special(tmp_path) -> Path:
    """A FIFO (any user) standing in for a device file."""
    p = tmp_path / "fifo"
    os.mkfifo(p)
    return p


def test_safe_write_refuses_special_files_and_directories(tmp_path):
    fifo = _special(tmp_path)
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
    dest = {"dir": tmp_path, "under_file": f / "out", "fifo": _special(tmp_path)}[bad]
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


# ------------------------------------------------------------------------ arguments


@pytest.mark.parametrize("value", ["-1", "2", "nan", "inf", "-inf", "abc", "1.0001"])
@pytest.mark.parametrize("command", ["pair", "evaluate"])
def test_theta_must_be_a_probability(command, value, capfd):
    argv = ["pair", SAMPLE] if command == "pair" else ["evaluate", "--data", SAMPLES]
    rc, out, err = run_cli(argv + [f"--theta={value}"], capfd)  # "=": argparse takes "-1" for an option
    assert rc == 2
    assert_one_line_error(rc, err, "--theta", "probability in [0, 1]")


@pytest.mark.parametrize("value, ok", [(0, True), (1, True), ("0.5", True), (-1e-9, False), (math.nan, False),
                                       (math.inf, False), (None, False), ("x", False)])  # fmt: skip
def test_probability_validator(value, ok):
    if ok:
        assert 0.0 <= check_probability(value) <= 1.0
    else:
        with pytest.raises(MidSurfError, match="theta must be a probability"):
            check_probability(value)


def test_decide_and_evaluate_refuse_bad_theta():
    from midsurf_lib.evaluation import evaluate_scores
    from midsurf_lib.pipeline import decide

    P = np.array([[0, 0.9], [0.9, 0]])
    for bad in (-1, 2, math.nan):
        with pytest.raises(MidSurfError, match="probability"):
            decide(P, bad)
        with pytest.raises(MidSurfError, match="probability"):
            evaluate_scores([], lambda f: P, bad)


@pytest.mark.parametrize(
    "argv, option",
    [(["features", "build", SAMPLES, "--jobs=0"], "--jobs"), (["features", "build", SAMPLES, "--rays-per-face=-5"], "--rays-per-face"),
     (["train", "--data", SAMPLES, "--out", "x", "--epochs=0"], "--epochs"),
     (["train", "--data", SAMPLES, "--out", "x", "--max-epochs=0"], "--max-epochs"),
     (["train", "--data", SAMPLES, "--out", "x", "--threads=two"], "--threads")],
)  # fmt: skip
def test_counts_must_be_positive(argv, option, capfd):
    rc, out, err = run_cli(argv, capfd)
    assert rc == 2
    assert_one_line_error(rc, err, option, "whole number >= 1")


def test_generate_zero_models_leaves_nothing(tmp_path, capfd):
    out = tmp_path / "gen"
    rc, _, err = run_cli(["data", "generate", "--out", out, "--n", "0", "--quiet"], capfd)
    assert_one_line_error(rc, err, out, "at least 1")
    assert not out.exists()


def test_usage_errors_are_one_line(capfd):
    rc, out, err = run_cli(["pair"], capfd)
    assert_one_line_error(rc, err, "midsurf pair", "required")
    rc, out, err = run_cli(["evaluate", "--data", SAMPLES, "--split", "nope"], capfd)
    assert_one_line_error(rc, err, "--split")


def test_strict_json():
    text = mio.dumps_json({"a": math.nan, "b": [np.float32(1.5), np.inf], "c": np.arange(2), "d": (np.int64(3),)})
    assert json.loads(text) == {"a": None, "b": [1.5, None], "c": [0, 1], "d": [3]}
    assert "NaN" not in text and "Infinity" not in text


# ---------------------------------------------------------- real parts, tessellation


TESSELLATION_PARTS = ["chirpyvoron_a_z_cover", "chirpyvoron_boop_front_s2", "chirpyvoron_runoutunklicky_s6"]


@pytest.mark.realdata
@pytest.mark.parametrize("name", TESSELLATION_PARTS)
def test_real_parts_with_hard_faces_load(name):
    from midsurf_lib.brep import load_step

    path = REALDATA_MORE / f"{name}.step"
    if not path.exists():
        pytest.skip(f"{path} absent")
    m = load_step(path)  # a face failed the first tessellation: it is meshed again, coarser
    assert set(np.unique(m.tri_face_id)) == set(range(m.n_faces))
    assert m.unmeshed_faces == ()
    assert np.isfinite(m.sample_points).all()


def test_face_that_never_tessellates_is_kept_lateral(monkeypatch):
    from OCP.TopoDS import TopoDS

    from midsurf_lib import brep
    from midsurf_lib.brep import build  # where model_from_shape looks the triangulation reader up
    from midsurf_lib.pipeline import Scorer, pair_model

    shape = brep.select_solid(brep.read_step_shape(SAMPLE), str(SAMPLE), None)
    target = TopoDS.Face_s(brep.face_map(shape).FindKey(4))  # face id 3
    real = build._read_triangulation
    monkeypatch.setattr(build, "_read_triangulation", lambda f: None if f.IsSame(target) else real(f))
    with pytest.warns(MidSurfWarning, match="face 3 could not be tessellated"):
        m = brep.model_from_shape(shape, name="x", source=str(SAMPLE))
    monkeypatch.setattr(build, "_read_triangulation", real)
    assert m.unmeshed_faces == (3,) and (m.tri_face_id == 3).sum() > 0
    assert "not tessellated" in m.describe()
    # even a scorer that pairs everything leaves face 3 lateral
    everything = Scorer("all", lambda f: np.ones((f.n_faces, f.n_faces)) - np.eye(f.n_faces), 0.5)
    res = pair_model(m, everything)
    assert 3 not in {int(v) for e in res.edges for v in e}
    assert 3 in res.lateral_faces


# ----------------------------------------------------------------------------- kills


def _cache_entries(cache: Path) -> set[str]:
    return {p.name for p in cache.glob("*.npz")}


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_killed_feature_build_takes_its_workers_along(sig, tmp_path):
    cache = tmp_path / "cache"
    # many rays per face: each model takes a while, so the workers are busy at the kill
    proc = cli_process("features", "build", SAMPLES, "--cache", cache, "--jobs", "2", "--quiet",
                       "--rays-per-face", "20000")  # fmt: skip
    try:
        assert wait_for(lambda: len(_cache_entries(cache)) >= 1, 120), proc.stdout.read().decode()
        workers = descendants(proc.pid)
        assert len(workers) >= 2
        proc.send_signal(sig)
        proc.wait(30)
        assert wait_for(lambda: not any(alive(w) for w in workers), 10), "workers outlived the build"
        written = _cache_entries(cache)
        time.sleep(2.0)
        assert _cache_entries(cache) == written  # nobody writes the cache after the kill
        assert len(written) < 12
    finally:
        if proc.poll() is None:
            proc.kill()
        for w in descendants(proc.pid):
            os.kill(w, signal.SIGKILL)
    # what was written is complete, and a rerun finishes the rest
    from midsurf_lib.features.bundle import PairFeatures

    for p in cache.glob("*.npz"):
        PairFeatures.load(p)


@pytest.mark.slow
def test_killed_generation_resumes_byte_identical(tmp_path):
    from midsurf_lib.synth.generate import GenerateConfig, generate

    argv = ["--n", "4", "--seed", "3", "--small", "--split", "0.5,0.25,0.25", "--quiet"]
    ref = tmp_path / "ref"
    cfg = GenerateConfig(n=4, seed=3, small=True, fractions=(0.5, 0.25, 0.25))
    generate(ref, cfg, progress=False)
    run = tmp_path / "run"
    proc = cli_process("data", "generate", "--out", run, *argv)
    try:
        assert wait_for(lambda: len(list(run.glob("synth_*.json"))) >= 1, 120)
        proc.kill()
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert not (run / "split.json").exists() or len(list(run.glob("synth_*.json"))) == 4
    assert main(["data", "generate", "--out", str(run), *argv]) == 0
    names = sorted(p.name for p in ref.iterdir())
    assert sorted(p.name for p in run.iterdir()) == names
    for n in names:
        assert (run / n).read_bytes() == (ref / n).read_bytes(), n


@pytest.mark.slow
def test_killed_training_resumes_to_the_same_weights(sample_cache, tmp_path):
    import torch

    common = ["--data", SAMPLES, "--cache", sample_cache, "--epochs", "12", "--threads", "1"]
    assert main(["train", *map(str, common), "--out", str(tmp_path / "ref")]) == 0
    run = tmp_path / "run"
    proc = cli_process("train", *common, "--out", run)
    try:
        assert wait_for(lambda: (run / "resume.pt").exists(), 180)
        proc.kill()
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
    done = torch.load(run / "resume.pt", weights_only=True)["epoch"]
    assert done < 12, "the run finished before the kill; nothing was resumed"
    assert main(["train", *map(str, common), "--out", str(run)]) == 0
    a = torch.load(tmp_path / "ref" / "best.pt", weights_only=True)["state_dict"]
    b = torch.load(run / "best.pt", weights_only=True)["state_dict"]
    assert a.keys() == b.keys()
    for k in a:
        assert torch.equal(a[k], b[k]), k

    def strip(path):  # the log without the wall-clock column
        rows = [ln.split(",") for ln in path.read_text().splitlines()]
        return [r[:-1] for r in rows]

    assert strip(run / "log.csv") == strip(tmp_path / "ref" / "log.csv")


def test_warnings_are_one_line_in_the_cli(capfd):
    rc = None
    with warnings.catch_warnings():
        from midsurf_lib.errors import one_line_warnings

        one_line_warnings()
        warnings.warn("probe: something recovered", MidSurfWarning)
        rc = 0
    err = capfd.readouterr().err
    assert rc == 0 and err.strip() == "midsurf: warning: probe: something recovered"
