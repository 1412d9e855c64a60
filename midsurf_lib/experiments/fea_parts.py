"""Which test parts the FEA case study solves (within a solid-DOF budget), and the case-study stage."""

from __future__ import annotations

import dataclasses
import json

from midsurf_lib.experiments.suite import _Suite
from midsurf_lib.io import write_text

__all__ = ["composition_key", "estimated_solid_dof", "select_fea_parts", "write_fea_case"]


#: Solid P2 DOF per mm^3 of material at a tetrahedron size of 1 mm (measured on the
#: 80x20x20 open box of tests/test_fea.py: 305,106 DOF for 10,112 mm^3).
SOLID_DOF_PER_MM3 = 30.2


def estimated_solid_dof(volume_mm3: float, thickness_mm: float, through: int = 2) -> float:
    """Rough DOF count of the P2 solid reference (mesh size ``thickness / through``)."""
    return SOLID_DOF_PER_MM3 * volume_mm3 * (through / thickness_mm) ** 3


def select_fea_parts(suite: _Suite, n_models: int = 4, max_dof: float = 3.0e5) -> dict:
    """The case-study parts: ``name -> (item, meta, {label: Composition})``.

    Test parts in order of their estimated solid size (:func:`estimated_solid_dof`, at
    most ``max_dof``, so the solid references fit this machine), one per family, each
    with MidSurfNet's composition and the two most frequent distinct groupings of the
    rule-based outcome set that differ from it."""
    from midsurf_lib.baselines.rules import MidSurferConfig, WooConfig, grouping_outcomes, threshold_grid
    from midsurf_lib.checkpoint import load_checkpoint
    from midsurf_lib.compose import Composition, compose
    from midsurf_lib.scorer import predict

    net = load_checkpoint(suite.out / "midsurfnet" / "train" / "best.pt")
    # the rule-based outcome set: classical criteria over orders and thresholds, and the
    # MidSurfer-style and Woo-style pipelines at their defaults
    grid = threshold_grid(t_wall=(1.5, 2.5, 4.0), tau_o=(0.3, 0.6)) + [MidSurferConfig(), WooConfig()]
    chosen, families = {}, set()
    sized = []
    for it in suite.items("test"):
        meta = suite.ds.meta(it.name)
        volume = meta.extra.get("volume") or suite.model(it.name).volume
        sized.append((estimated_solid_dof(volume, min(meta.thicknesses)), it.name, it, meta))
    for dof, _, it, meta in sorted(sized, key=lambda s: s[:2]):
        if meta.generator in families or dof > max_dof:
            continue
        ours = compose(predict(net.model, it.features, net.theta)[1])
        alts = [Composition(o.groups, ()) for o in grouping_outcomes(suite.model(it.name), it.features, threshold_grid=grid)
                if not o.failed and o.groups and o.groups != ours.groups][:2]  # fmt: skip
        if len(alts) < 2:
            continue
        chosen[it.name] = (it, meta, {"MidSurfNet": ours, "rule-based A": alts[0], "rule-based B": alts[1]})
        families.add(meta.generator)
        if len(chosen) == n_models:
            break
    return chosen


def composition_key(comps: dict) -> dict:
    """JSON form of ``{label: Composition}`` (the groups), stored beside a solved part."""
    return {label: c.to_json()["groups"] for label, c in comps.items()}


def write_fea_case(suite: _Suite, n_models: int = 4, max_dof: float = 3.0e5) -> None:
    """Four test parts of different families (:func:`select_fea_parts`): MidSurfNet's
    composition and two rule-based ones of each, shell vs solid (``figures/fea_case.png``).

    Each solved part is saved with its compositions; a rerun loads it when they are the
    same and solves it again otherwise."""
    from midsurf_lib.fea.case_study import CaseRow, run_case, write_case

    rows, commands = {}, []
    parts = suite.out / "fea_case" / "parts"  # one file per solved part, so a killed run resumes
    for name, (it, meta, comps) in select_fea_parts(suite, n_models, max_dof).items():
        done = parts / f"{name}.json"
        key = composition_key(comps)
        saved = json.loads(done.read_text()) if done.exists() else None
        if isinstance(saved, dict) and saved.get("compositions") == key:
            suite.log(f"FEA case: {name} ({meta.generator}): done earlier with the same compositions, loaded")
            rows[name] = [CaseRow(**{"family": meta.generator, **r}) for r in saved["rows"]]
            commands.append(saved.get("command", suite.command))  # the call that solved it
            continue
        suite.log(f"FEA case: {name} ({meta.generator})" + (" (saved rows are for other compositions)" if saved else ""))
        rows[name] = run_case(suite.ds.sample(name).step_path, suite.model(name), comps, min(meta.thicknesses))
        for r in rows[name]:
            r.family = meta.generator
        commands.append(suite.command)
        write_text(done, json.dumps({"compositions": key, "command": suite.command,
                                            "rows": [dataclasses.asdict(r) for r in rows[name]]}, default=float) + "\n")  # fmt: skip
    write_case(suite.out / "fea_case", suite.cfg.figures, rows, command=list(dict.fromkeys(commands)) or suite.command)
