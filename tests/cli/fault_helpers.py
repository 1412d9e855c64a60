"""Helpers of the fault-injection tests (``tests/cli/test_faults_*.py``): run the CLI in
this process or in a child, check one-line errors, follow child processes."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from midsurf_lib.cli import main

from conftest import REPO, SAMPLES

REALDATA_MORE = REPO.parent / "shared" / "realdata_more"
SAMPLE = SAMPLES / "synth_00000.step"
IS_ROOT = hasattr(os, "geteuid") and os.geteuid() == 0
#: Every fault module skips without the bundled samples.
needs_samples = pytest.mark.skipif(not (SAMPLES / "split.json").exists(), reason="data/samples absent")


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


def make_fifo(tmp_path, name: str = "fifo") -> Path:
    """A FIFO (any user can make one) standing in for a device or socket."""
    p = tmp_path / name
    os.mkfifo(p)
    return p


@pytest.fixture(scope="module")
def sample_cache(tmp_path_factory):
    """Feature cache of the sample set, built once per module (one local job)."""
    from midsurf_lib.features.cache import build_cache

    cache = tmp_path_factory.mktemp("faults") / "cache"
    res = build_cache(sorted(SAMPLES.glob("*.step")), cache, jobs=1, progress=False)
    assert not [r for r in res if r.error]
    return cache


T = 2.0
L_PROFILE = [(0, 0), (50, 0), (50, T), (T, T), (T, 40), (0, 40)]


@pytest.fixture(scope="module")
def l_bracket(cq, tmp_path_factory):
    """A small L-bracket STEP file (8 faces, t = 2) and its label file (its two walls)."""
    from midsurf_lib.brep import save_step

    d = tmp_path_factory.mktemp("lb")
    step = save_step(cq.Workplane("XZ").polyline(L_PROFILE).close().extrude(30).solids().val(), d / "lb.step")
    labels = d / "lb.txt"
    labels.write_text("0 2\n3 5\n")
    return step, labels


def tree(root: Path) -> dict:
    """Everything under ``root``: file bytes, ``"-> target"`` for links, ``"<dir>"`` and
    ``"<fifo>"``; two equal trees mean nothing was written, replaced or left behind."""
    import stat

    out = {}
    for p in sorted(root.rglob("*")):
        st = os.lstat(p)
        key = str(p.relative_to(root))
        if stat.S_ISLNK(st.st_mode):
            out[key] = "-> " + os.readlink(p)
        elif stat.S_ISDIR(st.st_mode):
            out[key] = "<dir>"
        elif stat.S_ISFIFO(st.st_mode):
            out[key] = "<fifo>"
        else:
            out[key] = p.read_bytes()
    return out


def fake_picture(model, comp, shell, path, **kw):
    """Stands in for the renderers where the picture itself is not the point (fast, no OpenGL)."""
    Path(path).write_bytes(b"\x89PNG fake")
    return Path(path)
