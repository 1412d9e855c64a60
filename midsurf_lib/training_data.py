"""Where training data comes from: MidSurf folders, mixtures of them, random test models.

* :func:`load_split` and :func:`load_mixture` read the ``(PairFeatures, relations)``
  items of one split of one or several MidSurf folders (``DIR[:limit=N][:repeat=K]
  [:max_faces=F][:val=0]``, as ``midsurf train --data`` takes them; :func:`parse_data_spec`);
* :func:`synthetic_model` and :func:`synthetic_dataset` make random but learnable
  bundles without any geometry, for tests and benchmarks.

The training loop itself is :mod:`midsurf_lib.train`, which re-exports these names.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from midsurf_lib.errors import MidSurfError
from midsurf_lib.features.bundle import EDGE_ATTR_NAMES, PairFeatures, pair_position

__all__ = ["load_mixture", "mixture_items", "load_split", "parse_data_spec", "synthetic_dataset", "synthetic_model"]


def load_split(dataset_root, split: str, cache_dir, feature_config=None, one_based: bool = False) -> list[tuple]:
    """``(PairFeatures, relations)`` for every model of one split of a MidSurf folder.

    Features come from :func:`midsurf_lib.features.load_or_compute` (cached on disk by
    content hash and feature config); relation ids are checked against the face count
    (see :func:`midsurf_lib.evaluation.load_items`).
    """
    from midsurf_lib.evaluation import load_items  # lazy: heavy geometry imports

    items = load_items(dataset_root, split, cache_dir, feature_config, one_based=one_based)
    return [(it.features, it.relations) for it in items]


def parse_data_spec(spec: str) -> tuple[str, int | None, int, int | None, bool]:
    """``DIR[:limit=N][:repeat=K][:max_faces=F][:val=0]`` -> ``(DIR, N or None, K, F or None,
    in_val)`` (see :func:`load_mixture`)."""
    parts = str(spec).split(":")
    root, limit, repeat, max_faces, in_val = parts[0], None, 1, None, True
    for opt in parts[1:]:
        key, _, val = opt.partition("=")
        try:
            num = int(val)
        except ValueError:
            num = -1
        if key == "val" and num in (0, 1):
            in_val = bool(num)
            continue
        if key not in ("limit", "repeat", "max_faces") or num < 1:
            raise MidSurfError(
                f"--data {spec}: options are ':limit=N', ':repeat=K' and ':max_faces=F', each >= 1, "
                f"and ':val=0' (train only), got {opt!r}"
            )
        if key == "limit":
            limit = num
        elif key == "repeat":
            repeat = num
        else:
            max_faces = num
    return root, limit, repeat, max_faces, in_val


def mixture_items(specs: Sequence[str], split: str, cache_dir, skip_errors: bool = False) -> tuple[list, list]:
    """``(items, skipped)`` of one split over several MidSurf folders, as ``(DIR, SplitItem)``.

    The specs and their options are those of :func:`load_mixture`, which this backs; the
    folder comes with each item so that callers can reach its STEP file.
    """
    from midsurf_lib.evaluation import load_items  # lazy: heavy geometry imports

    items, skipped = [], []
    for spec in specs:
        root, limit, repeat, max_faces, in_val = parse_data_spec(spec)
        if split != "train" and not in_val:
            continue
        got = load_items(root, split, cache_dir, skip_errors=skip_errors, limit=limit)
        got, why = got if skip_errors else (got, [])
        skipped += [(f"{root}/{n}", w) for n, w in why]
        if max_faces and split == "train":
            got = [it for it in got if it.features.n_faces <= max_faces]
        items += [(root, it) for it in got] * (repeat if split == "train" else 1)
    return items, skipped


def load_mixture(specs: Sequence[str], split: str, cache_dir, skip_errors: bool = False) -> tuple[list, list]:
    """``(items, skipped)`` of one split over several MidSurf folders.

    Each spec is ``DIR``, optionally with ``:limit=N`` (the first ``N`` models of the
    split, in ``split.json`` order), ``:repeat=K`` (each training model listed ``K``
    times per epoch, to weight a small set; validation ignores it) and
    ``:max_faces=F`` (training models with more than ``F`` faces left out, to bound the
    cost of an epoch: a 500-face part costs about 50 times a 60-face one; validation
    keeps them) and ``:val=0`` (the folder's val split is left out of validation, so
    checkpoint and threshold selection run on the other folders, e.g. the real val split
    only). Items are ``(PairFeatures, relations)`` as :func:`fit` takes them.
    """
    items, skipped = mixture_items(specs, split, cache_dir, skip_errors)
    return [(it.features, it.relations) for _, it in items], skipped


# ------------------------------------------------------------------- synthetic models


def synthetic_model(n_faces: int, seed: int = 0, n_attr: int = 8, name: str | None = None) -> tuple:
    """A random but learnable ``(PairFeatures, relations)`` (for tests and benchmarks).

    The face-adjacency graph is a random tree plus about ``n_faces / 2`` extra edges
    (sometimes leaving a second component); about ``n_faces / 4`` disjoint face pairs are
    support relations, and their criteria look like opposing faces (small distance,
    antiparallel normals, high overlap) with noise, so a scorer can learn them.
    """
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import shortest_path

    rng = np.random.default_rng(seed)
    n = int(n_faces)
    p = n * (n - 1) // 2
    edges = set()
    for i in range(1, n):
        if rng.random() < 0.97:
            edges.add((int(rng.integers(0, i)), i))
    for _ in range(n // 2):
        a, b = (int(v) for v in rng.integers(0, n, 2))
        if a != b:
            edges.add((min(a, b), max(a, b)))
    e = np.array(sorted(edges), dtype=np.int64).reshape(-1, 2)
    ei = np.concatenate([e.T, e[:, ::-1].T], axis=1)
    ea = np.zeros((len(e), len(EDGE_ATTR_NAMES)), np.float32)
    ea[np.arange(len(e)), rng.integers(0, 3, len(e))] = 1.0
    ea[:, 3] = rng.random(len(e))
    ea = np.concatenate([ea, ea])
    if len(e):
        adj = csr_matrix((np.ones(ei.shape[1]), (ei[0], ei[1])), shape=(n, n))
        dist = shortest_path(adj, unweighted=True, directed=False)
    else:
        dist = np.where(np.eye(n, dtype=bool), 0.0, np.inf)
    dist[~np.isfinite(dist)] = n
    dist = dist.astype(np.int32)
    perm = rng.permutation(n)
    k = max(1, n // 4) if n >= 2 else 0
    rel = np.sort(perm[: 2 * k].reshape(-1, 2), axis=1) if k else np.zeros((0, 2), np.int64)
    lab = np.zeros(p, bool)
    if len(rel):
        lab[pair_position(rel[:, 0], rel[:, 1], n)] = True
    crit = rng.random((p, 4)).astype(np.float32)
    crit[:, 1] = rng.uniform(-1, 1, p)
    crit[lab, 0] = rng.uniform(0.0, 0.15, lab.sum())
    crit[lab, 1] = rng.uniform(-1.0, -0.6, lab.sum())
    crit[lab, 2] = rng.uniform(0.4, 1.0, lab.sum())
    crit[:, 2:] = np.sort(crit[:, 2:], axis=1)
    shape = np.concatenate([rng.random((p, 7)), (rng.random((p, 3)) < 0.7)], axis=1).astype(np.float32)
    shape[lab, 0] = np.clip(shape[lab, 0] * 0.3, 0, 1)
    eta = rng.random((p, 4)).astype(np.float32)
    node_attr = rng.normal(size=(n, n_attr)).astype(np.float32)
    feats = PairFeatures(
        name=name or f"synth_{n}_{seed}", n_faces=n, diag=1.0, criteria=crit, shape=shape, eta=eta,
        node_attr=node_attr, node_attr_names=tuple(f"attr{c}" for c in range(n_attr)), edge_index=ei,
        edge_attr=ea, dist=dist, overlap=np.zeros((n, n), np.float32), min_dist=np.zeros((n, n), np.float32),
        config_key="synthetic",
    )  # fmt: skip
    return feats, rel.astype(np.int64)


def synthetic_dataset(n_models: int, faces=(6, 20), seed: int = 0, n_attr: int = 8) -> list[tuple]:
    """``n_models`` :func:`synthetic_model` s with face counts drawn from ``faces`` (lo, hi)."""
    rng = np.random.default_rng(seed)
    sizes = rng.integers(faces[0], faces[1] + 1, n_models)
    return [synthetic_model(int(n), seed=seed * 100003 + k, n_attr=n_attr) for k, n in enumerate(sizes)]
