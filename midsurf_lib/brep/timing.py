"""The OCCT-only reference time the kit's speed targets are stated against (``benchmarks/``)."""

from __future__ import annotations

import math
import os

from OCP.Bnd import Bnd_Box
from OCP.BRepBndLib import BRepBndLib

from midsurf_lib.brep.build import _tessellate
from midsurf_lib.brep.model import SampleConfig
from midsurf_lib.brep.step import read_step_shape, select_solid

__all__ = ["occt_baseline_seconds"]


def occt_baseline_seconds(path: str | os.PathLike, config: SampleConfig = SampleConfig()) -> float:
    """Seconds OCCT alone needs to read a STEP solid and tessellate it as :func:`load_step` does.

    This is the reference the kit's speed targets are stated against (benchmarks/).
    """
    from time import perf_counter

    t0 = perf_counter()
    solid = select_solid(read_step_shape(path), str(path), None)
    box = Bnd_Box()
    BRepBndLib.Add_s(solid, box, True)
    x0, y0, z0, x1, y1, z1 = box.Get()
    _tessellate(solid, math.dist((x0, y0, z0), (x1, y1, z1)), config)
    return perf_counter() - t0
