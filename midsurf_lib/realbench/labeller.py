"""The real-part labeller moved to :mod:`midsurf_lib.features.labeller` (its measurements are
scorer inputs since feature version 5); this name stays until the benchmark scripts of
other sessions have moved (issue 33 removes it)."""

from midsurf_lib.features.labeller import *  # noqa: F401,F403
from midsurf_lib.features.labeller import __all__  # noqa: F401
