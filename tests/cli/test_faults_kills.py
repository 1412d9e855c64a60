"""Fault injection, kills: SIGKILL / SIGTERM of feature builds (workers must die too),
generation and training (the rerun resumes to byte-identical results), and Ctrl-C.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from midsurf_lib.cli import main

from conftest import REPO, SAMPLES
from fault_helpers import alive, cli_process, descendants, l_bracket, needs_samples, sample_cache, wait_for  # noqa: F401

pytestmark = needs_samples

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


# --------------------------------------------------- Ctrl-C after gmsh ran (issue 32)

#: Runs ``midsurf ARGV`` in a child whose second part waits (after the first part's shell
#: was meshed by gmsh), saying READY on stderr; with ``solid`` a solid mesh (fea.solid's
#: gmsh session) is made first.
_SLOW_SECOND_PART = """
import sys, time
import midsurf_lib.cli.shell as cli_shell
from midsurf_lib.cli import main
real = cli_shell._prepare
def prepare(step, args, groups):
    if step.stem == "b":
        print("READY", file=sys.stderr, flush=True)
        time.sleep(120)
    return real(step, args, groups)
cli_shell._prepare = prepare
if sys.argv[1] == "solid":
    from midsurf_lib.fea import mesh_step
    mesh_step(sys.argv[2], 4.0)
sys.exit(main(sys.argv[3:]))
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="POSIX signals")
@pytest.mark.parametrize("first", ["shell", "solid"])
def test_ctrl_c_after_gmsh_ran_says_interrupted(first, l_bracket, tmp_path):
    step, labels = l_bracket
    parts, groups = tmp_path / "parts", tmp_path / "groups"
    for d in (parts, groups):
        d.mkdir()
    for name in ("a", "b"):
        shutil.copy(step, parts / f"{name}.step")
        shutil.copy(labels, groups / f"{name}.txt")
    # --jobs 1: the parts run in this process, where gmsh ran and the slow second part is patched in
    argv = ["midsurface", parts, "--groups", groups, "--out", tmp_path / "out", "--quiet", "--jobs", "1"]
    proc = subprocess.Popen([sys.executable, "-c", _SLOW_SECOND_PART, first, step, *map(str, argv)], cwd=REPO,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        lines = []
        for line in proc.stderr:
            lines.append(line)
            if line.strip() == "READY":
                break
        assert lines and lines[-1].strip() == "READY", "".join(lines)
        assert (tmp_path / "out" / "a.vtu").is_file()  # part a's shell was meshed (gmsh ran and finished)
        proc.send_signal(signal.SIGINT)
        rest = proc.communicate(timeout=60)[1]
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, (proc.returncode, rest)  # not -2: the raw signal would kill without a word
    assert rest.strip().splitlines()[-1] == "midsurf: interrupted"
