"""Fault injection, inputs: corrupt / truncated / empty / random STEP files, feature-cache
entries, checkpoints, label and split files, groups files, special files given as inputs,
surface models (closed shells load as solids, open ones are refused), and real parts whose
faces fail the first tessellation (``../shared/realdata_more``, skipped when absent).

Every probe gives a one-line error naming the file and the problem with a non-zero exit
status (and no traceback), or recovers (a damaged cache entry is rebuilt).
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from midsurf_lib import io as mio
from midsurf_lib.errors import MidSurfError, MidSurfWarning

from conftest import SAMPLES
from fault_helpers import (REALDATA_MORE, SAMPLE, assert_one_line_error, l_bracket, make_fifo, needs_samples,  # noqa: F401
                           run_cli, sample_cache)  # fmt: skip

pytestmark = needs_samples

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


# ------------------------------------------------------------- groups files (issue 32)


@pytest.mark.parametrize(
    "name, content, needle",
    [("g.txt", b"\xff\xfe0 2\n", "g.txt:1: not UTF-8 text (byte 0xff)"),
     ("g.json", b'\xff{"groups": []}', "g.json:1: not UTF-8 text"),
     ("g.json", b'{"groups": [[[], [2]]]}', "g.json:1: groups[0] side A is empty"),
     ("g.json", b'{"support_relations": [["a", "b"]]}', 'g.json:1: support_relations[0]: face id "a" is not an integer'),
     ("g.json", b'{"support_relations": [[1]]}', "g.json:1: support_relations[0] is [1], expected [i, j]"),
     ("g.json", b'{"groups": 5}', "g.json:1: 'groups' is an integer, expected a list"),
     ("g.json", b'{"groups": [[[0], [2]]],\n "non_bipartite": 7}', "g.json:2: 'non_bipartite' is an integer"),
     ("g.json", b'{"groups": [[[0.7], [2]]]}', "g.json:1: groups[0] side A: face id 0.7 is not an integer"),
     ("g.json", b'{"groups": [[[0], [2]], [[2], [3]]]}', "face 2 is in groups[0] and groups[1]"),
     ("g.json", b"[[0, 2]]", "g.json: JSON top level is a list"),
     ("g.json", b'{"groups": [[[0], [2]]', "g.json:1: not valid JSON"),
     ("g.json", b'{"groups": [[[0], [99]]]}', "g.json:1: groups[0] side B: face id 99 out of range (model has 8 faces)"),
     ("g.txt", b"0 2\n\n3 99\n", "g.txt:3: face id 99 out of range (model has 8 faces)")],
)  # fmt: skip
def test_bad_groups_file_is_one_line_error(name, content, needle, l_bracket, tmp_path, capfd):
    g = tmp_path / name
    g.write_bytes(content)
    rc, out, err = run_cli(["midsurface", l_bracket[0], "--groups", g, "--out", tmp_path / "x.vtu"], capfd)
    assert_one_line_error(rc, err, needle)
    assert not (tmp_path / "x.vtu").exists() and not (tmp_path / "x.json").exists()


def test_groups_file_that_is_a_folder_or_fifo(l_bracket, tmp_path, capfd):
    from midsurf_lib.shellcheck import read_groups_file

    fifo = make_fifo(tmp_path, "g.json")
    with pytest.raises(MidSurfError, match="is a FIFO, expected a groups file"):
        read_groups_file(fifo, 8)
    rc, _, err = run_cli(["midsurface", l_bracket[0], "--groups", tmp_path / "none.txt", "--out", tmp_path / "x.vtu"], capfd)
    assert_one_line_error(rc, err, "none.txt: groups file not found")


# ---------------------------------------------------- special files as inputs (issue 32)


def test_fifo_given_as_a_step_file_says_so(tmp_path, capfd):
    fifo = make_fifo(tmp_path, "part.step")
    rc, _, err = run_cli(["info", fifo], capfd)  # reading it would wait for a writer forever
    assert_one_line_error(rc, err, fifo, "is a FIFO, expected a STEP file")
    rc, _, err = run_cli(["midsurface", fifo, "--out", tmp_path / "x.vtu"], capfd)
    assert_one_line_error(rc, err, fifo, "is a FIFO, expected a STEP file or a folder")


@pytest.mark.parametrize("command", ["pair", "midsurface"])
def test_checkpoint_that_is_a_folder_is_a_usage_error(command, tmp_path, capfd):
    argv = [command, SAMPLE, "--checkpoint", tmp_path] + (["--out", tmp_path / "x.vtu"] if command == "midsurface" else [])
    rc, _, err = run_cli(argv, capfd)
    assert rc == 2
    assert_one_line_error(rc, err, "--checkpoint", f"{tmp_path}: is a directory, expected a checkpoint file")


# ------------------------------------------------------- surface models (issue 32)


def test_closed_shell_step_loads_as_a_solid_and_pairs_into_its_walls(cq, tmp_path, capfd):
    from midsurf_lib.brep import load_step, save_step
    from midsurf_lib.pipeline import DEFAULT_CHECKPOINT

    box = cq.Workplane().box(80, 60, 30).faces(">Z").shell(-2)
    shell_step = tmp_path / "open_box.step"
    cq.exporters.export(box, str(shell_step))  # a CLOSED_SHELL inside a SHELL_BASED_SURFACE_MODEL
    assert b"SHELL_BASED_SURFACE_MODEL" in shell_step.read_bytes() and b"MANIFOLD_SOLID_BREP" not in shell_step.read_bytes()
    with pytest.warns(MidSurfWarning, match="only 1 closed shell"):
        m = load_step(shell_step)
    ref = load_step(save_step(box.val().wrapped, tmp_path / "solid.step"))
    assert m.n_faces == ref.n_faces == 11 and m.volume == pytest.approx(80 * 60 * 30 - 76 * 56 * 28)
    assert np.allclose(m.centroid, ref.centroid)  # the same face ids as the solid's
    if not DEFAULT_CHECKPOINT.exists():
        pytest.skip("no shipped checkpoint")
    rc, out, err = run_cli(["pair", shell_step, "--json", tmp_path / "p.json"], capfd)
    assert rc == 0
    assert [ln for ln in err.splitlines() if ln.strip()] == [
        f"midsurf: warning: {shell_step}: no solid in the file, only 1 closed shell(s) (a surface model); "
        "using the solid each one bounds"]  # fmt: skip
    assert len(json.loads((tmp_path / "p.json").read_text())["groups"]) == 5  # four sides and the bottom


def test_open_shell_step_is_still_refused(cq, tmp_path, capfd):
    box = cq.Workplane().box(80, 60, 30).faces(">Z").shell(-2)
    p = tmp_path / "open_shell.step"
    cq.exporters.export(cq.Shell.makeShell(box.faces("not <Z").vals()), str(p))  # the bottom left out
    rc, _, err = run_cli(["info", p], capfd)
    assert_one_line_error(rc, err, p, "no solid in the model, only 1 shell(s), not all closed")
