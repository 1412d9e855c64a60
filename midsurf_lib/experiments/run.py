"""Run the whole suite, or regenerate its tables and figures from stored artifacts."""

from __future__ import annotations

import json
import time
from pathlib import Path

from midsurf_lib.errors import MidSurfError
from midsurf_lib.evaluation import summary_row
from midsurf_lib.experiments.config import SuiteConfig
from midsurf_lib.experiments.fea_parts import write_fea_case
from midsurf_lib.experiments.records import load_stage
from midsurf_lib.experiments.suite import _Suite
from midsurf_lib.experiments.tables import write_grouping_stability, write_panels, write_realdata, write_tables

__all__ = ["regenerate_figures", "run_suite", "wall_so_far"]


def run_suite(cfg: SuiteConfig, command: str = "") -> dict:
    t0 = time.perf_counter()
    suite = _Suite(cfg, command)
    if "midsurfnet" in cfg.stages:
        suite.run_midsurfnet()
    if "rules" in cfg.stages:
        suite.run_rules()
    if "learned" in cfg.stages:
        suite.run_learned()
    if "ablations" in cfg.stages:
        suite.run_ablations()
    ran = {k: summary_row(info["method"], recs) for k, (recs, info) in suite.results.items()}
    wall = _total_wall(suite, time.perf_counter() - t0)
    _load_stored(suite)  # the tables show every stage on record, not only this call's
    write_tables(suite, wall)
    write_panels(suite)
    write_grouping_stability(suite)
    if "realdata" in cfg.stages:
        write_realdata(suite)
    if "fea" in cfg.stages:
        write_fea_case(suite)
    return ran


def _load_stored(suite: _Suite) -> list[str]:
    """Add every stage recorded under the suite's output folder that this call has not
    loaded yet to ``suite.results``; returns all recorded stages."""
    found = []
    for rec in sorted(Path(suite.cfg.out).glob("**/records.json")):
        stage = str(rec.parent.relative_to(suite.cfg.out))
        if stage not in suite.results:
            suite.results[stage] = load_stage(rec.parent)
        found.append(stage)
    return found


def wall_so_far(out: Path, this_call: float) -> float:
    """Wall time of every stage recorded under ``out`` (resumed calls included)."""
    stages = sum(json.loads(p.read_text())["info"].get("wall_s", 0.0) for p in out.glob("**/records.json"))
    return max(stages, this_call)


def _total_wall(suite: _Suite, this_call: float) -> float:
    """Wall time of all stages, including those run by earlier (resumed) calls."""
    stages = sum(info.get("wall_s", 0.0) for _, info in suite.results.values())
    return max(stages, this_call)


def regenerate_figures(cfg: SuiteConfig, command: str = "midsurf figures") -> list[str]:
    """Rewrite every table and figure from the artifacts of earlier suite runs (no training).

    Stages without ``records.json`` are left out; returns the stages found.
    """
    suite = _Suite(cfg, command)
    found = _load_stored(suite)
    if not found:
        raise MidSurfError(f"{cfg.out}: no experiment artifacts (run `midsurf experiments run --suite paper` first)")
    # the recorded provenance is that of the run that produced the records
    info = json.loads((Path(cfg.out) / "suite.json").read_text()) if (Path(cfg.out) / "suite.json").exists() else {}
    suite.command = info.get("command", command)
    write_tables(suite, info.get("wall_s", _total_wall(suite, 0.0)))
    write_panels(suite)
    write_grouping_stability(suite)
    if "realdata" in cfg.stages:
        write_realdata(suite)
    return found


# Old private names, still imported by midsurf_lib.realbench.table.
