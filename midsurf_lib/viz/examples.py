"""Old import path of :mod:`midsurf_lib.teaching.examples` (not visualisation; kept so notebooks keep importing).

New code imports ``midsurf_lib.teaching.examples``.
"""

from midsurf_lib.teaching.examples import *  # noqa: F401,F403
from midsurf_lib.teaching.examples import __all__  # noqa: F401
