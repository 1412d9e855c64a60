"""What the scorer and the ``pair`` path import (issue 35): only what they use.

Each probe runs in a fresh interpreter and lists which of the heavy modules got imported.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
SAMPLE = REPO / "data" / "samples" / "synth_00000.step"
WATCH = ("torch", "torch_geometric", "torch._dynamo", "OCP", "cadquery", "numba", "pandas")


def _imported(code: str) -> set[str]:
    probe = f"import sys\n{code}\nprint(' '.join(m for m in {WATCH!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", probe], cwd=REPO, capture_output=True, text=True, check=True)
    return set(out.stdout.splitlines()[-1].split())


def test_loading_the_scorer_needs_torch_only():
    mods = _imported("from midsurf_lib.pipeline import load_scorer\n"
                     "import midsurf_lib.brep, midsurf_lib.features, midsurf_lib.checkpoint\n"
                     "load_scorer()")  # fmt: skip
    # pipeline imports brep lazily too: OCP waits for the first STEP file
    assert mods == {"torch"}


def test_pairing_a_step_file_imports_torch_and_ocp_only():
    mods = _imported(f"from midsurf_lib.pipeline import pair_step\nres = pair_step({str(SAMPLE)!r})\nassert res.model.n_faces > 0")
    assert mods == {"torch", "OCP"}


def test_the_pair_command_leaves_torch_to_its_scorer_process(tmp_path):
    out = tmp_path / "x.json"
    mods = _imported(f"from midsurf_lib.cli import main\nassert main(['pair', {str(SAMPLE)!r}, '--json', {str(out)!r}]) == 0")
    assert out.is_file()
    assert mods == {"OCP"}  # torch loaded in the ScorerProcess worker, at the same time


def test_openmp_threads_wait_passively_unless_told_otherwise():
    code = "import os, midsurf_lib, torch; print(os.environ['OMP_WAIT_POLICY'])"
    env = {k: v for k, v in __import__("os").environ.items() if k != "OMP_WAIT_POLICY"}
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True, env=env)
    assert out.stdout.strip() == "PASSIVE"
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True,
                         env={**env, "OMP_WAIT_POLICY": "ACTIVE"})  # fmt: skip
    assert out.stdout.strip() == "ACTIVE"
