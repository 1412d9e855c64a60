"""The public entry points document themselves: numpydoc sections with an example, live doctests."""

from __future__ import annotations

import doctest
import importlib
import inspect

import pytest

#: Entry points a user meets first (README quick start, notebooks), by import path.
ENTRY_POINTS = (
    "midsurf_lib.pipeline:pair_step",
    "midsurf_lib.pipeline:pair_model",
    "midsurf_lib.pipeline:load_scorer",
    "midsurf_lib.brep:load_step",
    "midsurf_lib.compose:compose",
    "midsurf_lib.dataset:Dataset",
    "midsurf_lib.cli:main",
    "midsurf_lib.cli:build_parser",
    "midsurf_lib.decision:support_edges",
)

#: Modules whose examples run here (light ones: no STEP files, no training).
DOCTEST_MODULES = (
    "midsurf_lib.compose",
    "midsurf_lib.decision",
    "midsurf_lib.paths",
    "midsurf_lib.features.config",
    "midsurf_lib.experiments.records",
    "midsurf_lib.cli.main",
)


def _obj(spec: str):
    mod, _, name = spec.partition(":")
    return getattr(importlib.import_module(mod), name)


@pytest.mark.parametrize("spec", ENTRY_POINTS)
def test_entry_point_has_parameters_returns_and_an_example(spec):
    doc = inspect.getdoc(_obj(spec)) or ""
    lines = [line.strip() for line in doc.splitlines()]
    assert len(lines) > 5, f"{spec}: one-line docstring"
    assert "Parameters" in lines, spec
    assert "Examples" in lines or ">>>" in doc, spec
    assert any(line.startswith(">>>") for line in lines), spec


@pytest.mark.parametrize("module", DOCTEST_MODULES)
def test_module_examples_run(module):
    mod = importlib.import_module(module)
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0, f"{module}: no examples"
    assert result.failed == 0, f"{module}: {result.failed} failing example(s)"
