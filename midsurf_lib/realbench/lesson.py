"""Helpers for the notebooks' real-part sections (stored tables, failure cases).

The tables are written by :mod:`midsurf_lib.realbench.table` under ``figures/tables``
(``real_test.csv`` and ``real_test_models.csv``); these functions only read them, so a
notebook shows the stored numbers without recomputing them, and names the command that
made them.
"""

from __future__ import annotations

import csv
from pathlib import Path

from midsurf_lib.paths import FIGURES_DIR, REPO

__all__ = ["TABLES", "stored_rows", "stored_model_rows", "regressions", "real_benchmark_dir"]

TABLES = FIGURES_DIR / "tables"


def real_benchmark_dir() -> Path:
    """``data/realbench`` of this checkout."""
    return REPO / "data" / "realbench"


def _read(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def stored_rows(stem: str = "real_test") -> list[dict]:
    """Summary rows (one per method) of a stored real-part table; [] when absent."""
    rows = _read(TABLES / f"{stem}.csv")
    for r in rows:
        for k, v in r.items():
            if k != "method":
                r[k] = float(v) if v not in ("", "nan") else float("nan")
    return rows


def stored_model_rows(stem: str = "real_test") -> list[dict]:
    """Per-model rows of a stored real-part table (method, name, kind, f1, completed, ...)."""
    rows = _read(TABLES / f"{stem}_models.csv")
    for r in rows:
        for k in ("n_faces", "relations", "tp", "fp", "fn", "groups_matched", "groups_ref", "groups_pred", "completed"):
            r[k] = int(r[k])
        r["f1"] = float(r["f1"])
    return rows


def regressions(rows: list[dict], before: str, after: str) -> list[tuple[dict, dict]]:
    """``(row_before, row_after)`` per model, worst ``before`` first (not completed, then F1)."""
    a = {r["name"]: r for r in rows if r["method"] == before}
    b = {r["name"]: r for r in rows if r["method"] == after}
    names = sorted(set(a) & set(b), key=lambda n: (a[n]["completed"], a[n]["f1"], n))
    return [(a[n], b[n]) for n in names]
