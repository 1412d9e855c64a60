"""Where the face groups of a shell come from: a pairing source or a groups file.

:func:`groups_for` runs one pairing source (the shipped MidSurfNet checkpoint or one of
the rule-based pipelines of :mod:`midsurf_lib.baselines.rules`) or reads a file
(:func:`read_groups_file`: a MidSurf label file of support relations, composed with
Algorithm 1, or the JSON that ``midsurf pair --json`` writes).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from midsurf_lib.errors import MidSurfError

__all__ = ["PAIRING_SOURCES", "read_groups_file", "groups_for"]

#: Where groups can come from: the shipped scorer (``model``), the real-part variant
#: (``model-real``, :data:`midsurf_lib.pipeline.REAL_CHECKPOINT`) or a rule-based pipeline.
PAIRING_SOURCES = ("model", "model-real", "midsurfer", "classical", "woo")


def read_groups_file(path: str | Path, n_faces: int):
    """Face groups from a file: a MidSurf label file (``.txt``) or a pairing JSON.

    A ``.txt`` file holds support relations, one ``i j`` per line (the MidSurf format);
    they are composed into groups (Algorithm 1). A ``.json`` file is what
    ``midsurf pair --json`` writes (its ``groups`` list, ``[[A, B], ...]``); a
    ``support_relations`` list is used when it has no ``groups``.

    Returns
    -------
    Composition
    """
    import json

    from midsurf_lib.compose import Composition, compose
    from midsurf_lib.dataset import parse_relations

    path = Path(path)
    if not path.is_file():
        raise MidSurfError(f"{path}: groups file not found")
    text = path.read_text(encoding="utf-8")
    if path.suffix.lower() == ".json":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise MidSurfError(f"{path}: not valid JSON ({exc})") from None
        if isinstance(data, dict) and data.get("groups"):
            groups = []
            for k, g in enumerate(data["groups"]):
                try:
                    a, b = g
                    a, b = tuple(sorted(int(f) for f in a)), tuple(sorted(int(f) for f in b))
                except (TypeError, ValueError):
                    raise MidSurfError(f"{path}: group {k} is not a pair of face-id lists") from None
                bad = [f for f in a + b if not 0 <= f < n_faces]
                if bad:
                    raise MidSurfError(f"{path}: group {k}: face id {bad[0]} out of range (model has {n_faces} faces)")
                groups.append((a, b) if a[0] < b[0] else (b, a))
            groups.sort(key=lambda g: g[0][0])
            nb = tuple(tuple(int(f) for f in c) for c in data.get("non_bipartite", []))
            return Composition(groups=tuple(groups), non_bipartite=nb)
        rel = data.get("support_relations") if isinstance(data, dict) else None
        if not rel:
            raise MidSurfError(f"{path}: JSON has neither 'groups' nor 'support_relations'")
        edges = np.array([[int(r[0]), int(r[1])] for r in rel], dtype=np.int64)
        if edges.size and (edges.min() < 0 or edges.max() >= n_faces):
            raise MidSurfError(f"{path}: a face id is out of range (model has {n_faces} faces)")
        return compose(edges)
    return compose(parse_relations(text, str(path), n_faces=n_faces))


def groups_for(model, source: str = "model", groups_file=None, checkpoint=None, theta=None, features=None,
               complete: bool = False):
    """Face groups of a model and where they came from.

    Parameters
    ----------
    model : midsurf_lib.brep.Model
    source : str
        One of :data:`PAIRING_SOURCES`; ignored when ``groups_file`` is given.
    groups_file : path, optional
        See :func:`read_groups_file`.
    checkpoint, theta
        For ``source="model"``: the checkpoint (default: the shipped one) and an
        optional threshold. ``source="model-real"`` always loads the real-part variant
        (its own threshold unless ``theta`` is given).
    features : PairFeatures, optional
        Reused when given (the rule pipelines and the scorer need them).
    complete : bool
        Add to the source's groups the lateral faces that continue one of their sides
        at another thickness (:func:`midsurf_lib.midsurface.complete_groups`; a recess
        or pad the source left out would be a hole in the shell). Not applied to a
        groups file. The faces added are listed under ``completed_faces``.

    Returns
    -------
    (Composition, dict)
        The groups and a description: ``source``, seconds, and what the pipeline
        reported (the thickness it used, for the rules).
    """
    t0 = time.perf_counter()
    if groups_file is not None:
        comp = read_groups_file(groups_file, model.n_faces)
        return comp, {"source": f"file {groups_file}", "seconds": time.perf_counter() - t0}
    if source not in PAIRING_SOURCES:
        raise MidSurfError(f"unknown pairing source {source!r}; choose from {', '.join(PAIRING_SOURCES)} or give --groups FILE")
    if features is None:
        from midsurf_lib.features import FeatureConfig, compute_features

        features = compute_features(model, FeatureConfig())
    if source in ("model", "model-real"):
        from midsurf_lib.pipeline import REAL_CHECKPOINT, load_scorer, pair_model

        scorer = load_scorer(REAL_CHECKPOINT if source == "model-real" else checkpoint)
        res = pair_model(model, scorer, theta=theta, features=features)
        info = {"source": f"MidSurfNet ({scorer.info.get('checkpoint')})", "theta": res.theta}
        comp = res.composition
    else:
        from midsurf_lib.baselines import rules

        cfg = {"midsurfer": rules.MidSurferConfig, "classical": rules.ClassicalConfig, "woo": rules.WooConfig}[source]()
        res = rules.run(model, features, cfg)
        if res.failed:
            raise MidSurfError(f"{model.name}: the {source} pipeline found no groups ({res.reason})")
        comp = res.composition()
        info = {"source": f"rules:{source}"}
        if res.info.get("thickness") is not None:
            info["rule_thickness_mm"] = float(res.info["thickness"])
    if complete and comp.groups:
        from midsurf_lib.midsurface import complete_groups

        comp, added = complete_groups(model, comp)
        info["completed_faces"] = [{"face": f, "group": k, "side": "AB"[s], "thickness_mm": t, "coverage": c}
                                   for f, k, s, t, c in added]  # fmt: skip
    info["seconds"] = time.perf_counter() - t0
    return comp, info
