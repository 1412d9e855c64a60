"""MidSurf Kit: learned face pairing and mid-surface abstraction of thin-walled CAD models."""

from midsurf_lib.errors import MidSurfError

__all__ = ["MidSurfError"]
__version__ = "0.1.0"
