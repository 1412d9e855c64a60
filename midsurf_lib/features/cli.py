"""Old home of ``midsurf features build`` (now :mod:`midsurf_lib.cli.features`).

Only :data:`DEFAULT_CACHE` stays here, for code that still imports it from this path;
new code imports it from :mod:`midsurf_lib.paths`.
"""

from midsurf_lib.paths import DEFAULT_CACHE

__all__ = ["DEFAULT_CACHE"]
