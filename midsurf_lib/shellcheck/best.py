"""Label-free ranking of candidate shells (``--pairing best`` and ``best-rule``).

Every candidate pairing source gives groups (:func:`~midsurf_lib.shellcheck.sources.groups_for`),
ranked first by checks that need no shell (:func:`cheap_key`); the few still in the
running get a shell (:func:`~midsurf_lib.shellcheck.build.build_shell`) and its report
(:func:`~midsurf_lib.shellcheck.report.shell_report`); :func:`shell_quality_key` orders
the reports using only the solid, never labels, and :func:`best_shell` keeps the first
best and says why.
"""

from __future__ import annotations

import math
import time

from midsurf_lib.errors import MidSurfError
from midsurf_lib.shellcheck.build import build_shell
from midsurf_lib.shellcheck.report import shell_report
from midsurf_lib.shellcheck.sources import groups_for

__all__ = ["BEST_RULE_CANDIDATES", "BEST_CANDIDATES", "BEST_CHOICES", "CHEAP_MARGIN", "DEFERRED", "shell_quality_key",
           "cheap_key", "best_shell", "best_rule_shell"]

#: Rule pipelines ``--pairing best-rule`` tries; the shell that checks out best is kept.
BEST_RULE_CANDIDATES = ("midsurfer", "classical", "woo")
#: Sources ``--pairing best`` tries: the shipped model first, then every rule pipeline.
#: (The real-part variant, ``model-real``, is not among them: on the five parts of
#: ``../shared/realdata`` whose frequencies miss 5 % it fixed none and won on the camera
#: body with a shell 13 % off (8.7 % after the junction fixes) instead of 3.8 %;
#: benchmarks/RESULTS.md, issue 17.)
BEST_CANDIDATES = ("model",) + BEST_RULE_CANDIDATES
#: Candidates paired only when no other candidate gives a shell: woo's Open CASCADE cell
#: split takes minutes on curved parts (over 4 min on framework_expansion_card_shell, over
#: 10 min on amazinghand_..._distal_shell, on this shared machine) where the others take
#: a second; on the 20 parts of ``../shared/realdata`` it was never ``best``'s choice
#: (benchmarks/RESULTS.md).
DEFERRED = ("woo",)
#: ``--pairing`` choices that build several shells and keep the best (:func:`best_shell`).
BEST_CHOICES = {"best": BEST_CANDIDATES, "best-rule": BEST_RULE_CANDIDATES}


def shell_quality_key(rep: dict) -> tuple:
    """Sort key of a :func:`shell_report`, best first (uses no labels, only the solid).

    In order: one connected component per wall set; one piece (``midsurf modal`` solves
    nothing else); ``t * A`` of the shell close to the solid volume (``|1 - ratio|`` in
    steps of 0.05, so walls left out weigh more than a small difference); no group held
    by only one or two nodes (a mechanism, see ``weak_groups``); fewer open junctions; no
    crack inside a wall; then the exact volume deviation.
    """
    vr = rep.get("volume_ratio")
    dev = abs(1.0 - vr) if vr is not None else math.inf
    return (not rep["connected_as_walls"], rep.get("n_components", 1) > 1,
            round(dev / 0.05) if math.isfinite(dev) else math.inf, len(rep.get("weak_groups", [])) > 0,
            len(rep["open_junctions"]), len(rep.get("cracks", [])) > 0, dev)  # fmt: skip


def cheap_key(chk: dict) -> tuple:
    """Sort key of :func:`~midsurf_lib.shellcheck.quality.cheap_checks`, best first: the
    groups' face graph in one wall set, the estimated ``t * A / V`` close to 1 (steps of
    0.05), fewer wall sets, fewer thickness classes."""
    vr = chk.get("volume_ratio_est")
    dev = abs(1.0 - vr) if vr is not None else math.inf
    return (chk["n_wall_sets"] != 1, round(dev / 0.05) if math.isfinite(dev) else math.inf, chk["n_wall_sets"],
            chk["n_thickness_classes"], dev)  # fmt: skip


#: Once a good shell is built, another candidate is built only when its estimated
#: ``|1 - t*A/V|`` is better than the good one's by more than this (it may cover more of
#: the solid); ``best`` without ``exhaustive``.
CHEAP_MARGIN = 0.01


def _good(rep: dict) -> bool:
    """A shell that a candidate estimated to cover no more of the solid cannot beat by the
    key: one piece, t*A/V in the band, no weak group, no open junction."""
    from midsurf_lib.shellcheck.quality import VOLUME_BAND

    vr = rep.get("volume_ratio")
    return bool(rep["n_components"] == 1 and vr is not None and VOLUME_BAND[0] <= vr <= VOLUME_BAND[1]
                and not rep.get("weak_groups") and not rep["open_junctions"])  # fmt: skip


def _why(win: dict, others: list) -> str:
    """Why the winner was chosen over the runner-up among the built candidates (and a
    warning when another candidate covers clearly more of the solid)."""
    name = win["source"]
    built = [c for c in others if c.get("status") == "built"]
    if not built:
        text = f"{name}: the only shell built"
        rest = [c for c in others if c.get("status") not in ("failed", "not paired")]
        if rest:
            text += " (the other candidates rank below it by the cheap checks: t*A estimate and wall sets)"
    else:
        run = min(built, key=lambda c: c["key"])
        kw, kr = win["key"], run["key"]
        i = next((k for k, (a, b) in enumerate(zip(kw, kr)) if a != b), None)
        r = run["source"]
        reasons = {
            0: f"one component per wall set ({r}: not)",
            1: f"one piece ({r}: {run['n_components']} pieces)",
            2: f"t*A/V {win['volume_ratio']:.3f} against {run['volume_ratio']:.3f} ({r})",
            3: f"no group held by one or two nodes ({r}: {run.get('weak_groups')})",
            4: f"{win.get('open_junctions')} open junction(s) against {run.get('open_junctions')} ({r})",
            5: f"no crack inside a wall ({r}: {run.get('cracks')})",
            6: f"t*A/V {win['volume_ratio']:.4f} against {run['volume_ratio']:.4f} ({r})",
        }
        text = f"{name}: " + (reasons[i] if i in reasons else f"ties with {r} on every check; the earlier candidate kept")
    vw = win.get("volume_ratio") or 0.0
    more = [(c.get("volume_ratio") or c.get("volume_ratio_est") or 0.0, c["source"]) for c in others
            if c.get("status") not in ("failed", "same", "not paired")]  # fmt: skip
    more = [(v, s) for v, s in more if v <= 1.15 and v > vw + 0.1]
    if more:
        v, s = max(more)
        text += f"; WARNING: {s} covers more of the solid (t*A/V {v:.3f} against {vw:.3f}) but checks out worse"
    return text


def _isolated(model):
    """``model`` with a copy of its Open CASCADE shape: the woo pipeline's cell splitter
    changes the shape it is given, and a shell built after it from the same model then
    fails to match gmsh's surfaces to the face ids (framework_expansion_card_plate)."""
    import dataclasses

    from OCP.BRepBuilderAPI import BRepBuilderAPI_Copy

    return dataclasses.replace(model, shape=BRepBuilderAPI_Copy(model.shape).Shape())


def _rank_and_build(model, features, names, order, tried, ranked, state, checkpoint, theta, complete, exhaustive,
                    build_kw) -> None:
    """Pair ``names``, rank every grouping so far by :func:`cheap_key`, build the shells
    still in the running (see :func:`best_shell`); updates ``tried``, ``ranked``, ``state``."""
    from midsurf_lib.shellcheck.quality import cheap_checks

    new = []
    for name in names:
        idx = order[name]
        label = name if name.startswith("model") else f"rules:{name}"
        try:
            own = name == "model"  # checkpoint and theta are the user's, for the "model" candidate only
            comp, info = groups_for(_isolated(model) if name == "woo" else model, name, checkpoint=checkpoint if own else None,
                                    theta=theta if own else None, features=features, complete=complete)  # fmt: skip
            if not comp.groups:
                raise MidSurfError(f"no face groups ({len(comp.non_bipartite)} non-bipartite component(s))")
        except MidSurfError as exc:
            tried.append({"source": label, "status": "failed", "error": str(exc)[:200]})
            continue
        same = next((r for r in ranked if r[2].groups == comp.groups), None)
        if same is not None:  # the same groups as an earlier candidate: one shell for both
            tried.append({"source": label, "status": "same", "same_as": same[4]["source"], **same[4]["checks"]})
            continue
        t1 = time.perf_counter()
        entry = {"source": label, "status": "ranked", **cheap_checks(model, comp), "pairing_s": round(info["seconds"], 3)}
        entry["checks_s"] = round(time.perf_counter() - t1, 3)
        entry["checks"] = {k: entry[k] for k in ("n_groups", "volume_ratio_est", "n_wall_sets", "n_thickness_classes")}
        tried.append(entry)
        row = (cheap_key(entry), idx, comp, info, entry)
        ranked.append(row)
        new.append(row)
    new.sort(key=lambda r: (r[0], r[1]))
    for ck, idx, comp, info, entry in new:
        best = state["best"]
        if not exhaustive and best is not None and _good(best[2]):
            lead = best[4]
            if ck[-1] > lead["cheap_dev"] - CHEAP_MARGIN or ck[0] > lead["cheap_key"][0]:
                entry["reason"] = f"estimated to cover no more of the solid than {lead['source']}, whose shell checks out"
                continue
        entry["cheap_dev"], entry["cheap_key"] = ck[-1], ck
        t1 = time.perf_counter()
        try:
            shell = build_shell(model, comp, **build_kw)
        except MidSurfError as exc:
            entry.update(status="failed", error=str(exc)[:200])
            continue
        rep = shell_report(model, shell, comp, info)
        entry["shell_s"] = round(time.perf_counter() - t1, 3)
        state["built"].append(entry["source"])
        entry.update(status="built", n_components=rep["n_components"], connected_as_walls=rep["connected_as_walls"],
                     open_junctions=len(rep["open_junctions"]), weak_groups=len(rep["weak_groups"]),
                     cracks=len(rep["cracks"]), volume_ratio=rep["volume_ratio"], n_triangles=rep["n_triangles"],
                     completed_faces=len(info.get("completed_faces", [])), key=shell_quality_key(rep) + (idx,))  # fmt: skip
        if best is None or entry["key"] < best[4]["key"]:
            state["best"] = (comp, shell, rep, idx, entry)


def best_shell(model, features, candidates=BEST_CANDIDATES, checkpoint=None, theta=None, complete: bool = False,
               exhaustive: bool = False, **build_kw):
    """Groups from every candidate source, ranked by cheap checks, shells for the few in
    the running, the best by :func:`shell_quality_key`.

    The candidates are pairing sources (:data:`PAIRING_SOURCES`); all are judged by the
    same label-free checks, so the model's grouping competes with the rule pipelines on
    equal terms (``checkpoint`` and ``theta`` are for ``"model"`` only, ``"model-real"``
    keeps the real-part variant and its threshold; ``complete`` as in
    :func:`groups_for`, for every candidate). Every grouping is first ranked by
    :func:`cheap_key` (:func:`~midsurf_lib.shellcheck.quality.cheap_checks`: no shell
    needed); shells are built in that order until one is good (one piece, t*A/V within
    :data:`~midsurf_lib.shellcheck.quality.VOLUME_BAND`, no weak group, no open
    junction); after it only candidates whose estimated ``|1 - t*A/V|`` is better than
    the good one's by more than :data:`CHEAP_MARGIN` are built. The :data:`DEFERRED`
    candidates are paired only when no other candidate gives a shell. ``exhaustive`` pairs
    and builds every candidate (the behaviour before the cheap
    ranking). Ties of the full key keep the earlier candidate.

    Returns
    -------
    (Composition, ShellModel, dict report)
        The report's ``pairing`` names the winner, says ``why`` it was chosen, lists
        every candidate (its cheap checks; built or not; the full checks of the built
        ones, or the error) and ``built`` (the candidates whose shell was built).
    """
    t0 = time.perf_counter()
    tried, ranked = [], []
    state = {"best": None, "built": []}
    first = [c for c in candidates if c not in DEFERRED or exhaustive]
    later = [c for c in candidates if c in DEFERRED and not exhaustive]
    order = {name: i for i, name in enumerate(candidates)}
    _rank_and_build(model, features, first, order, tried, ranked, state, checkpoint, theta, complete, exhaustive, build_kw)
    if later and state["best"] is None:
        _rank_and_build(model, features, later, order, tried, ranked, state, checkpoint, theta, complete, exhaustive,
                        build_kw)  # fmt: skip
    else:
        for name in later:
            tried.append({"source": f"rules:{name}", "status": "not paired",
                          "reason": f"its cell split can take over ten minutes on curved parts; it is paired only when "
                                    f"no other candidate gives a shell (`--pairing {name}` tries it alone)"})  # fmt: skip
    tried.sort(key=lambda t: order.get(t["source"].replace("rules:", ""), len(order)))
    best, built = state["best"], state["built"]
    if best is None:
        raise MidSurfError(f"{model.name}: no pairing source gave a shell ("
                           + "; ".join(f"{t['source']}: {t['error']}" for t in tried if "error" in t) + ")")  # fmt: skip
    comp, shell, rep, _, win = best
    why = _why(win, [t for t in tried if t is not win])
    for t in tried:
        for k in ("key", "cheap_key", "cheap_dev", "checks"):
            t.pop(k, None)
    rep["pairing"] = {**rep["pairing"], "source": rep["pairing"]["source"] + " (best of " + ", ".join(candidates) + ")",
                      "candidates": tried, "built": built, "why": why, "seconds": time.perf_counter() - t0}  # fmt: skip
    from midsurf_lib.shellcheck.quality import shell_verdict

    rep["verdict"] = shell_verdict(rep)
    return comp, shell, rep


def best_rule_shell(model, features, candidates=BEST_RULE_CANDIDATES, **build_kw):
    """:func:`best_shell` over the rule pipelines only (``--pairing best-rule``)."""
    return best_shell(model, features, candidates, **build_kw)
