"""Evaluate any pair scorer on a dataset split with the kit's metrics.

A scorer here is anything with ``score(features) -> P [N, N]`` and a ``theta`` (MidSurfNet
through :func:`midsurf_lib.pipeline.load_scorer`, or a learned baseline). Rule-based
pipelines, which produce edges and their own groups directly, pass ``pred_edges``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from midsurf_lib.metrics import (
    ModelRecord,
    breakdown,
    markdown_table,
    model_record,
    summarize,
)

__all__ = ["SplitItem", "load_items", "evaluate_scores", "report_markdown", "summary_row", "write_report"]


@dataclass(frozen=True, eq=False)
class SplitItem:
    """One evaluation model: its features, labelled relations and kind."""

    name: str
    features: object
    relations: np.ndarray
    kind: str


def load_items(dataset_root, split: str, cache_dir, feature_config=None, skip_errors: bool = False, one_based: bool = False,
               limit: int | None = None):  # fmt: skip
    """Features (cached), relations and kinds of every model of one split.

    ``limit`` keeps the first ``limit`` models of the split (``split.json`` order); the
    others are not loaded, so their features are never computed.

    Returns ``list[SplitItem]``; with ``skip_errors`` a model whose STEP or labels cannot
    be processed is left out instead of raising, and ``(items, skipped)`` is returned
    with ``skipped`` the ``(name, reason)`` of each model left out.
    """
    from midsurf_lib.dataset import Dataset
    from midsurf_lib.errors import MidSurfError
    from midsurf_lib.features import FeatureConfig, load_or_compute

    ds = Dataset(dataset_root, one_based=one_based)
    items, skipped = [], []
    for name in ds.split()[split][:limit]:
        try:
            s = ds.sample(name)
            f = load_or_compute(s.step_path, cache_dir, feature_config or FeatureConfig())
            if len(s.relations) and int(s.relations.max()) >= f.n_faces:
                raise MidSurfError(
                    f"{s.step_path.with_suffix('.txt')}: face id {int(s.relations.max())} out of range "
                    f"(model has {f.n_faces} faces)"
                )
        except MidSurfError as exc:
            if not skip_errors:
                raise
            skipped.append((name, str(exc)))
            continue
        items.append(SplitItem(name, f, s.relations, s.meta.kind))
    return (items, skipped) if skip_errors else items


def evaluate_scores(items: Sequence[SplitItem], score: Callable, theta: float) -> list[ModelRecord]:
    """Per-model records of a scorer (``score(features) -> P [N, N]``) at ``theta``."""
    from midsurf_lib.errors import check_probability

    theta = check_probability(theta)
    records = []
    for it in items:
        n = it.features.n_faces
        iu = np.triu_indices(n, 1)
        probs = np.asarray(score(it.features), dtype=np.float64)[iu]
        records.append(model_record(it.name, it.kind, n, probs, it.relations, theta))
    return records


def summary_row(method: str, records: Sequence[ModelRecord]) -> dict:
    """One table row: pair P/R/F1, macro AP, group P/R, completion per kind."""
    s = summarize(records)
    comp = s["completion"]
    return {
        "method": method,
        "precision": s["precision"],
        "recall": s["recall"],
        "f1": s["f1"],
        "macro_ap": s["macro_ap"],
        "group_precision": s["group_precision"],
        "group_recall": s["group_recall"],
        "completion_constant": comp["constant"][2],
        "completion_variable": comp["variable"][2],
        "completion_multi_wall": comp["multi-wall"][2],
        "completion_all": comp["all"][2],
    }


def report_markdown(method: str, records: Sequence[ModelRecord]) -> str:
    """Markdown report: the summary row, completion counts and both breakdowns."""
    s = summarize(records)
    comp = s["completion"]
    lines = [f"### {method} ({len(records)} models)", "", markdown_table([summary_row(method, records)]), ""]
    lines += ["| kind | completed | models | rate |", "|---|---:|---:|---:|"]
    lines += [f"| {k} | {c} | {n} | {r:.4f} |" for k, (c, n, r) in comp.items()]
    lines += ["", "By face count:", "", markdown_table(breakdown(records, "faces")), ""]
    lines += ["By pair density (100 |E*| / C(N,2), %):", "", markdown_table(breakdown(records, "density")), ""]
    return "\n".join(lines)


def write_report(out_dir, method: str, records: Sequence[ModelRecord], extra: dict | None = None) -> dict:
    """Write ``metrics.json`` (strict JSON: undefined values are ``null``) and ``metrics.md``
    safely into ``out_dir``; return the data."""
    from midsurf_lib.io import check_output_dir, write_json, write_text

    out = Path(out_dir)
    s = summarize(records)
    data = {
        "method": method,
        **(extra or {}),
        "summary": {k: v for k, v in s.items() if k != "completion"},
        "completion": {k: {"completed": c, "models": n, "rate": r} for k, (c, n, r) in s["completion"].items()},
        "by_faces": breakdown(records, "faces"),
        "by_density": breakdown(records, "density"),
        "models": [
            {"name": r.name, "kind": r.kind, "n_faces": r.n_faces, "n_gt": r.n_gt, "tp": r.prf.tp, "fp": r.prf.fp,
             "fn": r.prf.fn, "ap": r.ap, "completed": r.completed}  # fmt: skip
            for r in records
        ],
    }
    check_output_dir(out)
    write_json(out / "metrics.json", data)
    write_text(out / "metrics.md", report_markdown(method, records) + "\n")
    return data
