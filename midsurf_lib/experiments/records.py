"""Stage records on disk: ``records.json`` per stage, model records to and from JSON."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import numpy as np

from midsurf_lib.io import write_text
from midsurf_lib.metrics import PRF, ModelRecord

__all__ = ["label_slug", "load_stage", "record_from_json", "record_to_json", "save_stage"]


def record_to_json(r: ModelRecord) -> dict:
    d = dataclasses.asdict(r)
    d["prf"] = {"tp": r.prf.tp, "fp": r.prf.fp, "fn": r.prf.fn}
    return d


def record_from_json(d: dict) -> ModelRecord:
    d = dict(d)
    d["prf"] = PRF(**d["prf"])
    d["ap"] = float("nan") if d["ap"] is None else d["ap"]
    return ModelRecord(**d)


def save_stage(path: Path, records, info: dict) -> None:
    data = {"info": info, "records": [record_to_json(r) for r in records]}
    write_text(path / "records.json", json.dumps(data, indent=1, default=_nan_none) + "\n")


def _nan_none(x):
    if isinstance(x, (np.floating, float)):
        return None if np.isnan(x) else float(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    raise TypeError(type(x).__name__)


def load_stage(path: Path):
    f = path / "records.json"
    if not f.exists():
        return None
    data = json.loads(f.read_text())
    return [record_from_json(d) for d in data["records"]], data["info"]


def label_slug(label: str) -> str:
    """A folder name for a method label: lower case, each run of other characters one ``_``.

    This is the naming of :mod:`midsurf_lib.realbench.table`'s record folders; stage
    folders of the suite use :func:`~midsurf_lib.experiments.suite.slug` (one ``_`` per character).

    >>> label_slug("MidSurfNet (ft2, epoch 3)")
    'midsurfnet_ft2_epoch_3'
    """
    return re.sub(r"[^a-z0-9]+", "_", label.lower()).strip("_")
