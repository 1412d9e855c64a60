"""On-disk feature cache: one ``.npz`` bundle per (STEP content, configuration).

A bundle lives at ``CACHE/<sha256(step bytes)[:16]>-<config_key>.npz``, where
:func:`config_key` is a short hash of the :class:`~midsurf_lib.features.FeatureConfig`,
the :class:`~midsurf_lib.brep.SampleConfig` the model was sampled with and
:data:`FEATURE_VERSION` (bumped whenever the extraction changes its output). Renaming
or moving a STEP file keeps its cache entry; editing one byte of it or changing any
setting makes a new entry. Bundles are written atomically (temporary file + rename,
:meth:`~midsurf_lib.features.bundle.PairFeatures.save`), so concurrent builders and
interrupted runs never leave a half-written file; an entry that does not decode (truncated,
bit-flipped, foreign) is a miss: :func:`read_entry` warns and the entry is recomputed.

:func:`build_cache` runs :func:`load_or_compute` over many files on a local process
pool (:mod:`midsurf_lib.parallel`) or, given a scheduler address or a
``dask.distributed.Client``, on a Dask cluster (the same code path scales to a corpus too
big for one machine).
"""

from __future__ import annotations

import logging
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

from midsurf_lib.errors import MidSurfError, MidSurfWarning
from midsurf_lib.features.config import FEATURE_VERSION, config_key

__all__ = ["FEATURE_VERSION", "config_key", "cache_path", "read_entry", "load_or_compute", "build_cache", "BuildResult"]

log = logging.getLogger(__name__)


def cache_path(cache_dir, content_hash: str, key: str) -> Path:
    """``cache_dir / f"{content_hash[:16]}-{key}.npz"``."""
    return Path(cache_dir) / f"{content_hash[:16]}-{key}.npz"


def load_or_compute(step_path, cache_dir, config=None):
    """Features of one STEP file: read from the cache, or compute and store them.

    Parameters
    ----------
    step_path : path
        A single-solid STEP file.
    cache_dir : path
        Cache folder (created when missing).
    config : FeatureConfig, optional

    Returns
    -------
    PairFeatures
    """
    from midsurf_lib.brep import file_hash, load_step
    from midsurf_lib.features.compute import compute_features
    from midsurf_lib.features.config import FeatureConfig

    config = config if config is not None else FeatureConfig()
    step_path = Path(step_path)
    if not step_path.exists():
        raise MidSurfError(f"{step_path}: file not found")
    path = cache_path(cache_dir, file_hash(step_path), config_key(config))
    feats = read_entry(path)
    if feats is not None:
        log.debug("%s: features from the cache (%s)", step_path, path)
        return feats
    log.debug("%s: computing features into %s", step_path, path)
    model = load_step(step_path, config=config.sample)
    feats = compute_features(model, config)
    feats.save(path)
    return feats


def read_entry(path):
    """The bundle at ``path``, or ``None`` when it is missing or does not decode.

    Any decode failure (truncated or bit-flipped file, wrong keys, bad shapes; see
    :meth:`~midsurf_lib.features.bundle.PairFeatures.load`) is a cache miss: a warning
    names the entry, and the caller recomputes and overwrites it.
    """
    from midsurf_lib.features.bundle import PairFeatures

    path = Path(path)
    if not path.is_file():
        return None
    try:
        return PairFeatures.load(path)
    except MidSurfError as exc:
        warnings.warn(f"{exc}; rebuilding the cache entry", MidSurfWarning, stacklevel=2)
        return None


@dataclass(frozen=True)
class BuildResult:
    """Outcome of one file of :func:`build_cache` (``error`` empty on success)."""

    step: str
    cache: str
    n_faces: int
    seconds: float
    error: str = ""


def _build_one(step, cache_dir, config) -> BuildResult:
    from midsurf_lib.brep import file_hash

    t0 = time.perf_counter()
    try:
        f = load_or_compute(step, cache_dir, config)
        out = str(cache_path(cache_dir, file_hash(step), config_key(config)))
        return BuildResult(str(step), out, f.n_faces, time.perf_counter() - t0)
    except MidSurfError as exc:
        return BuildResult(str(step), "", 0, time.perf_counter() - t0, str(exc))


def build_cache(paths, cache_dir, config=None, jobs: int = 2, scheduler=None, progress: bool = True) -> list[BuildResult]:
    """Build cache entries for many STEP files.

    Parameters
    ----------
    paths : iterable of path
    cache_dir : path
    config : FeatureConfig, optional
    jobs : int
        Local worker processes (ignored with a scheduler); 1 runs in this process. The
        workers die with this process and are stopped on Ctrl-C or SIGTERM
        (:func:`midsurf_lib.parallel.map_items`).
    scheduler : str or dask.distributed.Client, optional
        Dask scheduler address (``tcp://host:8786``) or an existing client: the files
        are mapped over the cluster's workers, which must see ``paths`` and
        ``cache_dir`` (a shared file system).
    progress : bool
        Show a tqdm progress bar.

    Returns
    -------
    list of BuildResult, in the order of ``paths``. Files that fail (e.g. a surface
    model, several solids, or a worker that crashed on them) are reported, not raised.
    """
    from tqdm.auto import tqdm

    from midsurf_lib.features.config import FeatureConfig

    config = config if config is not None else FeatureConfig()
    from midsurf_lib.io import check_output_dir, remove_stale_temporaries

    paths = [str(Path(p)) for p in paths]
    cache_dir = str(Path(cache_dir))
    check_output_dir(cache_dir)
    Path(cache_dir).mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(cache_dir)  # left by builders that were killed mid-write
    bar = tqdm(total=len(paths), desc="features", unit="model", disable=not progress)
    results: dict[int, BuildResult] = {}
    try:
        if scheduler is not None:
            _run_dask(paths, cache_dir, config, scheduler, results, bar)
        else:  # a local process pool (midsurf_lib.parallel), or this process when jobs is 1
            from functools import partial

            from midsurf_lib.parallel import Failure, map_items

            out = map_items(partial(_build_one, cache_dir=cache_dir, config=config), paths, jobs=jobs,
                            on_result=lambda k, r: bar.update(1))  # fmt: skip
            for k, r in enumerate(out):  # an unexpected exception or a dead worker fails its file only
                results[k] = BuildResult(paths[k], "", 0, r.seconds, str(r)) if isinstance(r, Failure) else r
    finally:
        bar.close()
    return [results[k] for k in range(len(paths))]


def _run_dask(paths, cache_dir, config, scheduler, results, bar) -> None:
    from dask.distributed import Client, as_completed

    own = not isinstance(scheduler, Client)
    client = Client(scheduler) if own else scheduler
    try:
        futs = client.map(_build_one, paths, cache_dir=cache_dir, config=config, pure=False)
        index = {f.key: k for k, f in enumerate(futs)}
        for fut in as_completed(futs):
            results[index[fut.key]] = fut.result()
            bar.update(1)
    finally:
        if own:
            client.close()
