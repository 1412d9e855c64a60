"""Batches on worker processes (``--jobs``) write what serial runs write; one ``pair`` prints its true wall time.

Every JSON of a pooled batch equals the serial one byte for byte once the entries that
hold seconds measured in the run (``timings_s``, and ``pairing.seconds`` in a
``midsurface`` report; different in every run, serial ones too) are left out; mesh files
are byte-identical as written.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

from midsurf_lib.cli import main
from midsurf_lib.io import dumps_json

from conftest import REPO, SAMPLES

pytestmark = pytest.mark.skipif(not (SAMPLES / "split.json").exists(), reason="data/samples absent")


def _parts(tmp_path, n=4, bad=False) -> Path:
    folder = tmp_path / "parts"
    folder.mkdir()
    for s in sorted(SAMPLES.glob("*.step"))[:n]:
        shutil.copy(s, folder / s.name)
    if bad:
        (folder / "broken.step").write_bytes(b"ISO-10303-21;\nHEADER;\nnot a step file at all\n")
    return folder


#: Entries that hold seconds measured in the run (different in every run).
TIMED = ("timings_s", "seconds")


def _untimed(data):
    if isinstance(data, dict):
        return {k: _untimed(v) for k, v in data.items() if k not in TIMED}
    return [_untimed(v) for v in data] if isinstance(data, list) else data


def _canonical(path: Path) -> str:
    return dumps_json(_untimed(json.loads(path.read_text())), indent=1)


def _table_rows(out: str) -> list[str]:
    """The summary rows without their seconds column."""
    return [re.sub(r"\| [\d.]+ \|$", "|", line) for line in out.splitlines() if line.startswith("| ")]


def test_pair_batch_on_workers_writes_what_serial_writes(tmp_path, capsys):
    folder = _parts(tmp_path, bad=True)
    outs, tables = {}, {}
    for jobs in (1, 2):
        out = tmp_path / f"json{jobs}"
        assert main(["pair", str(folder), "--json", str(out), "--jobs", str(jobs)]) == 1  # the broken part fails
        cap = capsys.readouterr()
        outs[jobs], tables[jobs] = out, _table_rows(cap.out)
        assert "broken.step: error:" in cap.err
    names = sorted(p.name for p in outs[1].glob("*.json"))
    assert len(names) == 4 and sorted(p.name for p in outs[2].glob("*.json")) == names
    for n in names:
        assert _canonical(outs[2] / n) == _canonical(outs[1] / n), n
    assert tables[2] == tables[1] and any("broken | error:" in row for row in tables[1])


def test_midsurface_batch_on_workers_writes_what_serial_writes(tmp_path, capsys):
    folder = _parts(tmp_path, n=2)
    outs = {}
    out = tmp_path / "shells"  # one folder for both runs: the reports name their mesh file
    for jobs in (1, 2):
        rc = main(["midsurface", str(folder), "--out", str(out), "--pairing", "classical", "--jobs", str(jobs), "--quiet"])
        capsys.readouterr()
        assert rc in (0, 1)
        outs[jobs] = out.rename(tmp_path / f"shells{jobs}")
    files = sorted(p.name for p in outs[1].iterdir())
    assert files and sorted(p.name for p in outs[2].iterdir()) == files
    for n in files:
        if n.endswith(".json"):
            assert _canonical(outs[2] / n) == _canonical(outs[1] / n), n
        else:
            assert (outs[2] / n).read_bytes() == (outs[1] / n).read_bytes(), n


def test_one_pair_prints_the_wall_time_of_the_command(tmp_path):
    from midsurf_lib.pipeline import DEFAULT_CHECKPOINT, load_scorer, pair_step

    if not DEFAULT_CHECKPOINT.exists():
        pytest.skip("no shipped model")
    step = sorted(SAMPLES.glob("*.step"))[0]
    out = tmp_path / "one.json"
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "midsurf_lib.cli", "pair", str(step), "--json", str(out)], cwd=REPO,
                          capture_output=True, text=True, check=True)  # fmt: skip
    wall = time.perf_counter() - t0
    printed = float(re.search(r"\(([\d.]+) s\)$", done.stdout, re.M).group(1))  # the summary line
    stages = sum(json.loads(out.read_text())["timings_s"].values())
    # start-up and imports included: more than the stages, less than the wall seen from outside
    assert stages < printed <= wall + 0.02
    assert printed > 0.5 * wall
    here = pair_step(step, load_scorer()).to_json()  # the worker-loaded scorer scores as this process does
    assert _canonical(out) == dumps_json(_untimed(here), indent=1)


@dataclass(frozen=True)
class _Job:
    step: Path


def _crash_on_b(job, args):
    from midsurf_lib.cli.batch import PartRecord

    if job.step.stem == "b":
        os._exit(11)  # a crash in native code, as far as the parent can tell
    return PartRecord(name=job.step.stem, step=str(job.step), report={}, text=f"done {job.step.stem}")


def test_a_part_whose_worker_dies_fails_alone(capsys):
    import argparse

    from midsurf_lib.cli.batch import run_batch

    jobs = [_Job(Path(f"/parts/{n}.step")) for n in "abc"]
    records = run_batch(_crash_on_b, jobs, argparse.Namespace(jobs=2), progress=False)
    assert [r.name for r in records] == ["a", "b", "c"]
    assert records[0].error is None and records[2].error is None
    assert records[1].error == "WorkerDied: the worker process died on this item (exit status 11)"
    cap = capsys.readouterr()
    assert "/parts/b.step: error: WorkerDied" in cap.err and "done a" in cap.out and "done c" in cap.out
