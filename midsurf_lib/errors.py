"""The kit's single exception type.

Every problem the kit detects in its input (a missing or corrupt STEP file, a shell
instead of a solid, a face id out of range, NaN features, a file that is not a
checkpoint, ...) is raised as :class:`MidSurfError`, with a message that names the
file (or object) and the problem, so callers can catch one type.
"""

from __future__ import annotations


class MidSurfError(Exception):
    """An input the kit cannot process, with a message naming what and why."""
