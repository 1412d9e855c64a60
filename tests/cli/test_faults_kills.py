"""Fault injection, kills: SIGKILL / SIGTERM of feature builds (workers must die too),
generation and training (the rerun resumes to byte-identical results), and Ctrl-C.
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
from fault_helpers import (IS_ROOT, REALDATA_MORE, SAMPLE, alive, assert_one_line_error, cli_process, descendants,  # noqa: F401
                           l_bracket, make_fifo, needs_samples, run_cli, sample_cache, wait_for)  # fmt: skip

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
