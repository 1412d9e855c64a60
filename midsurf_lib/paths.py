"""Where things live: the repository root and the default folders the commands use.

The root is computed once, here, from this file's location (``midsurf_lib/`` sits in the
repository root of a source checkout, and in ``site-packages`` when installed, where
the folders below may be absent: callers check). Relative defaults such as
:data:`DEFAULT_CACHE` are resolved against the working directory, as the commands always
did.

>>> from midsurf_lib.paths import REPO, SAMPLES_DIR
>>> SAMPLES_DIR == REPO / "data" / "samples"
True
"""

from __future__ import annotations

from pathlib import Path

__all__ = [
    "DEFAULT_CACHE",
    "FIGURES_DIR",
    "PACKAGE_DIR",
    "REALDATA_DIR",
    "REPO",
    "SAMPLES_DIR",
    "WEIGHTS_DIR",
]

#: The ``midsurf_lib`` package folder.
PACKAGE_DIR = Path(__file__).resolve().parent
#: The repository root of a source checkout (the folder holding ``midsurf_lib/``).
REPO = PACKAGE_DIR.parent
#: Shipped checkpoints (installed with the package).
WEIGHTS_DIR = PACKAGE_DIR / "weights"
#: The committed sample dataset of a source checkout.
SAMPLES_DIR = REPO / "data" / "samples"
#: Generated figures and tables (``midsurf figures`` writes them).
FIGURES_DIR = REPO / "figures"
#: Real parts shipped beside the project on the development machines (may be absent).
REALDATA_DIR = REPO.parent / "shared" / "realdata"
#: Default pair-feature cache folder, relative to the working directory.
DEFAULT_CACHE = "data/cache/features"
