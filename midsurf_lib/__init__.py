"""MidSurf Kit: learned face pairing and mid-surface abstraction of thin-walled CAD models."""

import os as _os

from midsurf_lib.errors import MidSurfError

# Idle OpenMP threads (torch's, MKL's) sleep instead of spinning unless the environment says
# otherwise: where other jobs share the cores, a spinning thread waits for a descheduled
# partner, and scoring a 214-face part took 5-15x longer (benchmarks/RESULTS.md, issue 35).
# OpenMP reads it when torch loads, so it is set before any module of the kit imports torch.
_os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

__all__ = ["MidSurfError"]
__version__ = "0.1.0"
