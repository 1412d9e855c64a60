"""Label-free ranking of candidate shells (``--pairing best`` and ``best-rule``).

Every candidate pairing source gives groups (:func:`~midsurf_lib.shellcheck.sources.groups_for`),
a shell (:func:`~midsurf_lib.shellcheck.build.build_shell`) and its report
(:func:`~midsurf_lib.shellcheck.report.shell_report`); :func:`shell_quality_key` orders
the reports using only the solid, never labels, and :func:`best_shell` keeps the first
best.
"""

from __future__ import annotations

import math
import time

from midsurf_lib.errors import MidSurfError
from midsurf_lib.shellcheck.build import build_shell
from midsurf_lib.shellcheck.report import shell_report
from midsurf_lib.shellcheck.sources import groups_for

__all__ = ["BEST_RULE_CANDIDATES", "BEST_CANDIDATES", "BEST_CHOICES", "shell_quality_key", "best_shell", "best_rule_shell"]

#: Rule pipelines ``--pairing best-rule`` tries; the shell that checks out best is kept.
BEST_RULE_CANDIDATES = ("midsurfer", "classical", "woo")
#: Sources ``--pairing best`` tries: the shipped model first, then every rule pipeline.
#: (The real-part variant, ``model-real``, is not among them: on the five parts of
#: ``../shared/realdata`` whose frequencies miss 5 % it fixed none and won on the camera
#: body with a shell 13 % off (8.7 % after the junction fixes) instead of 3.8 %;
#: benchmarks/RESULTS.md, issue 17.)
BEST_CANDIDATES = ("model",) + BEST_RULE_CANDIDATES
#: ``--pairing`` choices that build several shells and keep the best (:func:`best_shell`).
BEST_CHOICES = {"best": BEST_CANDIDATES, "best-rule": BEST_RULE_CANDIDATES}


def shell_quality_key(rep: dict) -> tuple:
    """Sort key of a :func:`shell_report`, best first (uses no labels, only the solid).

    In order: one connected component per wall set; ``t * A`` of the shell close to the
    solid volume (``|1 - ratio|`` in steps of 0.05, so walls left out weigh more than a
    small difference); no group held by only one or two nodes (a mechanism, see
    ``weak_groups``); fewer open junctions; then the exact volume deviation.
    """
    vr = rep.get("volume_ratio")
    dev = abs(1.0 - vr) if vr is not None else math.inf
    return (not rep["connected_as_walls"], round(dev / 0.05) if math.isfinite(dev) else math.inf,
            len(rep.get("weak_groups", [])) > 0, len(rep["open_junctions"]), dev)  # fmt: skip


def best_shell(model, features, candidates=BEST_CANDIDATES, checkpoint=None, theta=None, complete: bool = False,
               **build_kw):
    """Groups from every candidate source, a shell for each, the best by :func:`shell_quality_key`.

    The candidates are pairing sources (:data:`PAIRING_SOURCES`); all are judged by the
    same label-free checks of their shells, so the model's grouping competes with the
    rule pipelines on equal terms (``checkpoint`` and ``theta`` are for ``"model"`` only,
    ``"model-real"`` keeps the real-part variant and its threshold;
    ``complete`` as in :func:`groups_for`, for every candidate). Ties keep the earlier
    candidate.

    Returns
    -------
    (Composition, ShellModel, dict report)
        The report's ``pairing`` names the winner and lists every candidate
        (connected, open junctions, weak groups, volume ratio, or the error).
    """
    tried, best = [], None
    t0 = time.perf_counter()
    for name in candidates:
        label = name if name.startswith("model") else f"rules:{name}"
        try:
            own = name == "model"  # checkpoint and theta are the user's, for the "model" candidate only
            comp, info = groups_for(model, name, checkpoint=checkpoint if own else None, theta=theta if own else None,
                                    features=features, complete=complete)  # fmt: skip
            shell = build_shell(model, comp, **build_kw)
        except MidSurfError as exc:
            tried.append({"source": label, "error": str(exc)[:200]})
            continue
        rep = shell_report(model, shell, comp, info)
        tried.append({"source": label, "n_groups": rep["n_groups"], "connected_as_walls": rep["connected_as_walls"],
                      "open_junctions": len(rep["open_junctions"]), "weak_groups": len(rep["weak_groups"]),
                      "volume_ratio": rep["volume_ratio"], "completed_faces": len(info.get("completed_faces", []))})  # fmt: skip
        if best is None or shell_quality_key(rep) < shell_quality_key(best[2]):
            best = (comp, shell, rep)
    if best is None:
        raise MidSurfError(f"{model.name}: no pairing source gave a shell (" + "; ".join(t["error"] for t in tried) + ")")
    comp, shell, rep = best
    rep["pairing"] = {**rep["pairing"], "source": rep["pairing"]["source"] + " (best of " + ", ".join(candidates) + ")",
                      "candidates": tried, "seconds": time.perf_counter() - t0}  # fmt: skip
    return comp, shell, rep


def best_rule_shell(model, features, candidates=BEST_RULE_CANDIDATES, **build_kw):
    """:func:`best_shell` over the rule pipelines only (``--pairing best-rule``)."""
    return best_shell(model, features, candidates, **build_kw)
