"""``midsurf features build DIR``: build the pair-feature cache of a dataset folder.

::

    midsurf features build DIR [--jobs N] [--cache CACHE] [--scheduler tcp://host:8786]

Every ``*.step`` / ``*.stp`` file directly in ``DIR`` is processed (a progress bar shows
the count) on ``--jobs`` local worker processes (default: every core this process may
use; :mod:`midsurf_lib.parallel`); with ``--scheduler`` the files are mapped over a Dask
cluster instead. Files that cannot be processed (an error, or a worker that crashed on
them) are listed at the end and make the exit status 1; Ctrl-C or SIGTERM stops the
workers, and the entries written so far stay.
"""

from __future__ import annotations

from pathlib import Path

from midsurf_lib.errors import MidSurfError, positive_int
from midsurf_lib.paths import DEFAULT_CACHE

__all__ = ["register", "cmd_build", "step_files"]


def step_files(folder) -> list[Path]:
    """STEP files directly in ``folder``, sorted by name."""
    folder = Path(folder)
    if not folder.is_dir():
        raise MidSurfError(f"{folder}: not a directory")
    return sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in (".step", ".stp"))


def cmd_build(args) -> int:
    from midsurf_lib.features import FeatureConfig
    from midsurf_lib.features.cache import build_cache, config_key

    files = step_files(args.dir)
    if not files:
        raise MidSurfError(f"{args.dir}: no STEP files found")
    config = FeatureConfig(rays_per_face=args.rays_per_face)
    cache = Path(args.cache)
    if args.jobs is None:
        from midsurf_lib.parallel import default_jobs

        args.jobs = default_jobs()
    where = f"Dask scheduler {args.scheduler}" if args.scheduler else f"{min(args.jobs, len(files))} local job(s)"
    print(f"building features of {len(files)} model(s) into {cache} (key {config_key(config)}) on {where}")
    results = build_cache(files, cache, config, jobs=args.jobs, scheduler=args.scheduler, progress=not args.quiet)
    failed = [r for r in results if r.error]
    done = [r for r in results if not r.error]
    total = sum(r.seconds for r in done)
    print(f"{len(done)} model(s) cached ({sum(r.n_faces for r in done)} faces, {total:.1f} s of work)")
    for r in failed:
        print(f"  FAILED {r.step}: {r.error}")
    return 1 if failed else 0


def register(subparsers) -> None:
    """Add the ``features`` command group to the top-level ``midsurf`` parser."""
    p = subparsers.add_parser("features", help="pair-feature cache")
    sub = p.add_subparsers(dest="features_cmd", required=True)
    b = sub.add_parser("build", help="compute and cache the features of every STEP file in DIR")
    b.add_argument("dir", help="dataset folder with STEP files")
    b.add_argument("--jobs", type=positive_int, default=None,
                   help="local worker processes (default: all cores; 1 runs in this process)")  # fmt: skip
    b.add_argument("--cache", default=DEFAULT_CACHE, help=f"cache folder (default {DEFAULT_CACHE})")
    b.add_argument("--scheduler", default=None, help="Dask scheduler address, e.g. tcp://host:8786")
    b.add_argument("--rays-per-face", type=positive_int, default=512, help="inward rays per face (default 512)")
    b.add_argument("--quiet", action="store_true", help="no progress bar")
    b.set_defaults(func=cmd_build)
