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

__all__ = ["PAIRING_SOURCES", "parse_groups_file", "read_groups_file", "groups_for"]

#: Where groups can come from: the shipped scorer (``model``), the real-part variant
#: (``model-real``, :data:`midsurf_lib.pipeline.REAL_CHECKPOINT`) or a rule-based pipeline.
PAIRING_SOURCES = ("model", "model-real", "midsurfer", "classical", "woo")


def _json_line(text: str, key: str) -> str:
    """``:LINE`` of the first line of ``text`` that holds ``"key"`` (``""`` if none)."""
    for lineno, line in enumerate(text.splitlines(), start=1):
        if f'"{key}"' in line:
            return f":{lineno}"
    return ""


def _kind(x) -> str:
    if isinstance(x, bool):
        return "true/false"
    return {dict: "an object", list: "a list", str: "a string", int: "an integer", float: "a number",
            type(None): "null"}.get(type(x), type(x).__name__)  # fmt: skip


def _face_ids(seq, where: str, what: str, n_faces: int | None) -> tuple[int, ...]:
    """A non-empty list of face ids as ints (JSON integers only: ``0.7``, ``"3"`` and
    ``true`` are refused), each in ``0..n_faces-1`` when ``n_faces`` is given."""
    if not isinstance(seq, list):
        raise MidSurfError(f"{where}: {what} is {_kind(seq)}, expected a list of face ids")
    if not seq:
        raise MidSurfError(f"{where}: {what} is empty, expected at least one face id")
    out = []
    for f in seq:
        if isinstance(f, bool) or not isinstance(f, int):
            raise MidSurfError(f"{where}: {what}: face id {_json_text(f)} is not an integer")
        if f < 0:
            raise MidSurfError(f"{where}: {what}: face id {f} is negative")
        if n_faces is not None and f >= n_faces:
            raise MidSurfError(f"{where}: {what}: face id {f} out of range (model has {n_faces} faces)")
        out.append(f)
    return tuple(out)


def _json_text(x) -> str:
    import json

    try:
        return json.dumps(x)
    except (TypeError, ValueError):
        return repr(x)


def parse_groups_file(path: str | Path, n_faces: int | None = None) -> dict:
    """Read and validate a groups file: the type and shape of every field, and with
    ``n_faces`` every face id (a file can be checked before its model is loaded).

    A ``.json`` file must be an object with a non-empty ``groups`` list (each ``[A, B]``,
    two non-empty lists of integer face ids, no face twice) or a non-empty
    ``support_relations`` list (each ``[i, j]`` or ``[i, j, score]``, ``i != j``);
    ``non_bipartite``, when present, is a list of face-id lists. Any other file is a
    MidSurf label file (one ``i j`` per line, :func:`midsurf_lib.dataset.parse_relations`).

    Returns
    -------
    dict
        ``{"groups": [(A, B), ...], "non_bipartite": [...]}`` or ``{"relations": [(i, j), ...]}``.

    Raises
    ------
    MidSurfError
        ``FILE[:LINE]: problem`` for a missing, special or non-UTF-8 file, invalid JSON
        or a field of the wrong type or shape.
    """
    import json

    from midsurf_lib.dataset import parse_relations
    from midsurf_lib.io import special_kind

    path = Path(path)
    try:
        st = path.stat()
    except FileNotFoundError:
        raise MidSurfError(f"{path}: groups file not found") from None
    except OSError as exc:
        raise MidSurfError(f"{path}: groups file cannot be read ({exc.strerror})") from None
    if path.is_dir():
        raise MidSurfError(f"{path}: is a directory, expected a groups file")
    if special_kind(st.st_mode):
        raise MidSurfError(f"{path}: is {special_kind(st.st_mode)}, expected a groups file")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise MidSurfError(f"{path}: groups file cannot be read ({exc.strerror})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise MidSurfError(f"{path}:{line}: not UTF-8 text (byte 0x{raw[exc.start]:02x})") from None
    if path.suffix.lower() != ".json":
        return {"relations": [tuple(int(v) for v in r) for r in parse_relations(text, str(path), n_faces=n_faces)]}
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise MidSurfError(f"{path}:{exc.lineno}: not valid JSON ({exc.msg})") from None
    if not isinstance(data, dict):
        raise MidSurfError(f"{path}: JSON top level is {_kind(data)}, expected an object with 'groups' or 'support_relations'")
    groups, rel = data.get("groups"), data.get("support_relations")
    for key, val in (("groups", groups), ("support_relations", rel), ("non_bipartite", data.get("non_bipartite"))):
        if val is not None and not isinstance(val, list):
            raise MidSurfError(f"{path}{_json_line(text, key)}: '{key}' is {_kind(val)}, expected a list")
    if groups:
        where = f"{path}{_json_line(text, 'groups')}"
        out, owner = [], {}
        for k, g in enumerate(groups):
            if not isinstance(g, list) or len(g) != 2:
                raise MidSurfError(f"{where}: groups[{k}] is {_json_text(g)[:60]}, expected [A, B] (two face-id lists)")
            a, b = (_face_ids(side, where, f"groups[{k}] side {'AB'[s]}", n_faces) for s, side in enumerate(g))
            for f in a + b:
                if f in owner:
                    raise MidSurfError(f"{where}: face {f} is in groups[{owner[f]}] and groups[{k}]"
                                       if owner[f] != k else f"{where}: face {f} is twice in groups[{k}]")  # fmt: skip
                owner[f] = k
            out.append((tuple(sorted(a)), tuple(sorted(b))))
        nb = data.get("non_bipartite") or []
        where_nb = f"{path}{_json_line(text, 'non_bipartite')}"
        comps = [tuple(sorted(_face_ids(c, where_nb, f"non_bipartite[{k}]", n_faces))) for k, c in enumerate(nb)]
        return {"groups": out, "non_bipartite": comps}
    if not rel:
        raise MidSurfError(f"{path}: JSON has neither 'groups' nor 'support_relations' (or both are empty)")
    where = f"{path}{_json_line(text, 'support_relations')}"
    edges = []
    for k, r in enumerate(rel):
        if not isinstance(r, list) or len(r) not in (2, 3):
            raise MidSurfError(f"{where}: support_relations[{k}] is {_json_text(r)[:60]}, expected [i, j] or [i, j, score]")
        i, j = _face_ids(r[:2], where, f"support_relations[{k}]", n_faces)
        if len(r) == 3 and r[2] is not None and (isinstance(r[2], bool) or not isinstance(r[2], (int, float))):
            raise MidSurfError(f"{where}: support_relations[{k}]: score {_json_text(r[2])} is not a number")
        if i == j:
            raise MidSurfError(f"{where}: support_relations[{k}]: self pair ({i}, {i})")
        edges.append((i, j))
    return {"relations": edges}


def read_groups_file(path: str | Path, n_faces: int):
    """Face groups from a file: a MidSurf label file (``.txt``) or a pairing JSON.

    A ``.txt`` file holds support relations, one ``i j`` per line (the MidSurf format);
    they are composed into groups (Algorithm 1). A ``.json`` file is what
    ``midsurf pair --json`` writes (its ``groups`` list, ``[[A, B], ...]``); a
    ``support_relations`` list is used when it has no ``groups``. Every field is
    checked (:func:`parse_groups_file`), then every face id against ``n_faces``.

    Returns
    -------
    Composition

    Raises
    ------
    MidSurfError
        ``FILE[:LINE]: problem``, see :func:`parse_groups_file`.
    """
    from midsurf_lib.compose import Composition, compose

    parsed = parse_groups_file(path, n_faces)
    if "relations" in parsed:
        return compose(np.array(parsed["relations"], dtype=np.int64).reshape(-1, 2))
    groups = sorted(((a, b) if a[0] < b[0] else (b, a) for a, b in parsed["groups"]), key=lambda g: g[0][0])
    return Composition(groups=tuple(groups), non_bipartite=tuple(parsed["non_bipartite"]))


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
