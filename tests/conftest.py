"""Shared fixtures: small cadquery parts and the optional real-data folder."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")
os.environ.setdefault("MPLBACKEND", "Agg")

REPO = Path(__file__).resolve().parent.parent
REALDATA = REPO.parent / "shared" / "realdata"
SAMPLES = REPO / "data" / "samples"


def real_step_files():
    return sorted(REALDATA.glob("*.step")) if REALDATA.is_dir() else []


@pytest.fixture(scope="session")
def cq():
    import cadquery

    return cadquery


def make_parts(cq):
    """A few thin-walled parts of different kinds, built in two lines each."""
    return {
        "plate": cq.Workplane().box(100, 60, 2),
        "shelled_box": cq.Workplane().box(80, 60, 40).faces(">Z").shell(-2),
        "filleted_housing": cq.Workplane().box(80, 60, 30).edges("|Z").fillet(8).faces(">Z").shell(-2),
        "plate_with_holes": cq.Workplane().box(100, 60, 3).faces(">Z").workplane().rarray(30, 20, 3, 2).hole(6),
        "tube": cq.Workplane().circle(20).circle(18).extrude(30),
        "l_bracket": cq.Workplane("XZ").polyline([(0, 0), (50, 0), (50, 2), (2, 2), (2, 40), (0, 40)]).close().extrude(30),
    }


@pytest.fixture(scope="session")
def parts(cq):
    return make_parts(cq)
