"""Old import path of :mod:`midsurf_lib.teaching.lessons` (not visualisation; kept so notebooks keep importing).

New code imports ``midsurf_lib.teaching.lessons``.
"""

from midsurf_lib.teaching.lessons import *  # noqa: F401,F403
from midsurf_lib.teaching.lessons import __all__  # noqa: F401
