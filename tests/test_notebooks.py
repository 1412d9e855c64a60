"""The notebooks: executed top to bottom in fast mode, paired files in sync, house rules.

Each ``notebooks/NN_*.py`` (jupytext py:percent, the reviewed source) is converted in
memory and run by nbclient with a kernel of this interpreter and ``MIDSURF_FAST=1``
(small data, few epochs, static 3D backend). Every notebook ends with a cell that
``assert``-s its named results, so a notebook that runs is a notebook whose numbers
exist. A notebook whose first code cell says ``# needs: midsurf_lib.X.name`` (or
``# needs: samples`` / ``# needs: realdata``) is skipped, with the reason, until that
exists.
"""

from __future__ import annotations

import ast
import importlib
import json
import re
import sys
import time
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
jupytext = pytest.importorskip("jupytext")
nbclient = pytest.importorskip("nbclient")

REPO = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((REPO / "notebooks").glob("[0-9][0-9]_*.py"))
#: Fast-mode budget of one notebook (the whole set takes about 4-6 minutes on 2 cores).
FAST_LIMIT_S = 60
#: Top-level modules a notebook may import: the kit, plus numpy and IPython's display.
ALLOWED_IMPORTS = {"midsurf_lib", "numpy", "IPython"}
NEEDS = re.compile(r"^#\s*needs:\s*(.+)$", re.MULTILINE)


def _ids(paths):
    return [p.stem for p in paths]


def unmet_needs(nb) -> list[str]:
    """The ``# needs:`` entries of a notebook's code cells that are not available here."""
    missing = []
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        for entry in NEEDS.findall(cell.source):
            for need in (n.strip() for n in entry.split(",")):
                if not need:
                    continue
                if need in ("samples", "realdata"):
                    from midsurf_lib.teaching.examples import real_parts, samples_dir

                    ok = samples_dir() is not None if need == "samples" else bool(real_parts())
                else:
                    mod, _, attr = need.partition(":") if ":" in need else need.rpartition(".")
                    try:
                        ok = hasattr(importlib.import_module(mod), attr) if attr else True
                    except ImportError:
                        try:
                            importlib.import_module(need)
                            ok = True
                        except ImportError:
                            ok = False
                if not ok:
                    missing.append(need)
    return missing


KERNEL = "midsurf-test"


@pytest.fixture(scope="session")
def kernel_dir(tmp_path_factory):
    """A kernelspec that runs *this* interpreter (a user-level ``python3`` spec may not)."""
    root = tmp_path_factory.mktemp("jupyter")
    spec = root / "kernels" / KERNEL
    spec.mkdir(parents=True)
    argv = [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"]
    (spec / "kernel.json").write_text(json.dumps({"argv": argv, "display_name": "MidSurf tests", "language": "python"}))
    return root


def test_there_are_notebooks():
    assert {p.stem[:2] for p in NOTEBOOKS} >= {"00", "01", "02", "05"}


@pytest.mark.parametrize("path", NOTEBOOKS, ids=_ids(NOTEBOOKS))
def test_notebook_runs_in_fast_mode(path, tmp_path, monkeypatch, kernel_dir):
    nb = jupytext.read(path)
    missing = unmet_needs(nb)
    if missing:
        pytest.skip(f"{path.name} needs {', '.join(missing)} (not available yet)")
    monkeypatch.setenv("MIDSURF_FAST", "1")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.delenv("MIDSURF_3D_BACKEND", raising=False)
    monkeypatch.setenv("PYDEVD_DISABLE_FILE_VALIDATION", "1")
    monkeypatch.setenv("JUPYTER_PATH", str(kernel_dir))
    # the kernel runs in a scratch folder, so nothing a notebook writes lands in the repo
    client = nbclient.NotebookClient(
        nb,
        timeout=FAST_LIMIT_S * 3,
        kernel_name=KERNEL,
        resources={"metadata": {"path": str(tmp_path)}},
    )
    t0 = time.perf_counter()
    client.execute()
    elapsed = time.perf_counter() - t0
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert not errors
    # a traceback printed by a library (e.g. a failed background download) is no error output
    printed = [o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
               if o.get("output_type") == "stream"]
    assert not [t for t in printed if "Traceback (most recent call last)" in t], f"{path.name} printed a traceback"
    last = [c for c in nb.cells if c.cell_type == "code"][-1]
    assert "assert" in last.source, "the last code cell must assert the notebook's named results"
    print(f"{path.name}: {elapsed:.1f} s in fast mode")
    assert elapsed < FAST_LIMIT_S, f"{path.name} took {elapsed:.0f} s in fast mode (limit {FAST_LIMIT_S} s)"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=_ids(NOTEBOOKS))
def test_paired_ipynb_is_in_sync_and_has_no_outputs(path):
    ipynb = path.with_suffix(".ipynb")
    assert ipynb.exists(), f"run: jupytext --set-formats ipynb,py:percent {path.relative_to(REPO)}"
    py_cells = [(c.cell_type, c.source.strip()) for c in jupytext.read(path).cells]
    nb = nbformat.read(ipynb, as_version=4)
    nb_cells = [(c.cell_type, c.source.strip()) for c in nb.cells]
    assert py_cells == nb_cells, f"{ipynb.name} is out of sync: run `jupytext --sync {path.relative_to(REPO)}`"
    for c in nb.cells:
        if c.cell_type == "code":
            assert not c.get("outputs") and c.get("execution_count") is None, f"{ipynb.name} is committed with outputs"
    assert "py:percent" in str(nb.metadata.get("jupytext", {}).get("formats", ""))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=_ids(NOTEBOOKS))
def test_notebook_house_rules(path):
    nb = jupytext.read(path)
    md = [c.source for c in nb.cells if c.cell_type == "markdown"]
    code = [c.source for c in nb.cells if c.cell_type == "code"]
    assert re.search(r"what you will learn", md[0], re.IGNORECASE), "open with what the reader will learn"
    assert re.search(r"what to try next", md[-1], re.IGNORECASE), "end with what to try next"
    assert any("parameters" in c.metadata.get("tags", []) for c in nb.cells), "needs a 'parameters' cell"
    for src in code:
        tree = ast.parse("\n".join(line for line in src.splitlines() if not line.lstrip().startswith(("%", "!"))))
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
                for name in names:
                    assert name.split(".")[0] in ALLOWED_IMPORTS, f"{path.name} imports {name}: import from midsurf_lib"
            if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
                length = node.end_lineno - node.lineno + 1
                assert length <= 6, f"{path.name}: {node.name} is {length} lines; move it into midsurf_lib"
        assert "os.chdir" not in src and "sys.path" not in src
