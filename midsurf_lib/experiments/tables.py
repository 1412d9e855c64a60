"""The suite's tables and figures: Tables 2-4 (Markdown + CSV), quantitative panels, grouping stability, real parts."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

from midsurf_lib.evaluation import summary_row
from midsurf_lib.experiments.suite import _Suite, ablation_rows, slug
from midsurf_lib.io import write_text
from midsurf_lib.metrics import breakdown, markdown_table

__all__ = ["write_grouping_stability", "write_panels", "write_realdata", "write_rows", "write_tables"]


def write_rows(stem, rows: list[dict], caption: str, columns: list[str] | None = None) -> None:
    """``STEM.md`` (caption, then the table) and ``STEM.csv``, each written atomically.

    ``columns`` defaults to the first row's keys.
    """
    stem = Path(stem)
    columns = list(columns) if columns is not None else (list(rows[0].keys()) if rows else [])
    write_text(stem.parent / f"{stem.name}.md", f"{caption}\n\n{markdown_table(rows, columns)}\n")
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6f}" if isinstance(v, float) else v) for k, v in r.items()})
    write_text(stem.parent / f"{stem.name}.csv", buf.getvalue())


def _write_table(figdir: Path, stem: str, rows: list[dict], columns: list[str], caption: str) -> None:
    write_rows(Path(figdir) / "tables" / stem, rows, caption, columns)


PAIR_COLS = ["method", "precision", "recall", "f1", "macro_ap"]
COMPLETION_COLS = ["completion_constant", "completion_variable", "completion_multi_wall", "completion_all"]


def _epochs_trained(info: dict):
    """Epochs a stage's model was trained for (fewer than ``epochs`` when partial)."""
    return info.get("epochs_trained", info.get("epochs"))


def _budget(res: dict, stages) -> str:
    """The training budget each stage recorded (epochs or boosting rounds)."""
    parts = []
    for s in stages:
        info = res[s][1]
        if info.get("partial"):
            parts.append(f"{info['method']}: {info['epochs_trained']} of {info['epochs']} epochs (training not finished)")
        elif "epochs" in info:
            parts.append(f"{info['method']}: {info['epochs']} epochs")
        elif "rounds" in info:
            parts.append(f"{info['method']}: {info['rounds']} rounds")
    return "; ".join(parts) + ". " if parts else ""


def write_tables(suite: _Suite, wall_s: float) -> None:
    cfg, res = suite.cfg, suite.results
    fig = Path(cfg.figures)
    left_out = suite.skipped.get("test", [])
    n_test = len(res["midsurfnet"][0]) if "midsurfnet" in res else len(next(iter(res.values()))[0])
    data = (f"data `{cfg.data}` (test split, {n_test} models"
            + (f"; left out as unreadable: {', '.join(left_out)}" if left_out else "") + ")")  # fmt: skip

    from midsurf_lib.fea.case_study import commands_phrase

    def prov(stages) -> str:
        """The commands that produced these stages' records and their wall time."""
        cmds = list(dict.fromkeys(res[s][1].get("command") or suite.command for s in stages))
        # a stage whose training resumed across calls spent more than its last call's wall time
        wall = sum(max(res[s][1].get("wall_s", 0.0), res[s][1].get("train_s", 0.0)) for s in stages) or wall_s
        return commands_phrase(cmds) + f"; {data}; wall time of these stages {wall / 60:.1f} min on 2 CPU cores."

    def row(stage):
        recs, info = res[stage]
        r = summary_row(info["method"], recs)
        if info.get("failed_models"):
            r["method"] += f" ({info['failed_models']} failed)"
        return r

    rule_stages = [s for s in ("rules/woo", "rules/midsurfer", "rules/classical", "midsurfnet") if s in res]
    if rule_stages:
        _write_table(fig, "table2_rule_based", [row(s) for s in rule_stages], PAIR_COLS + COMPLETION_COLS,
                     "Table 2 (measured here): rule-based pipelines vs MidSurfNet. Pair metrics before composition; "
                     "completion from each method's own grouping (MidSurfNet: Algorithm 1). Multi-wall is a subset of "
                     "variable. The MidSurfer-style and Woo-style pipelines assume one thickness; they were run on every "
                     f"category anyway. {_budget(res, rule_stages)}" + prov(rule_stages))  # fmt: skip
    learned = [s for s in ("xgboost", "mlp", "uvnet", "midsurfnet") if s in res]
    if learned:
        _write_table(fig, "table3_learned_baselines", [row(s) for s in learned], PAIR_COLS + COMPLETION_COLS,
                     "Table 3 (measured here): learned baselines replacing only the scorer; same split, pair domain, "
                     f"class weighting and validation threshold rule. {_budget(res, learned)}" + prov(learned))  # fmt: skip
    order = {f"ablation/{slug(r)}": k for k, r in enumerate(ablation_rows())}  # the paper's row order
    abl = sorted((s for s in res if s.startswith("ablation/")), key=lambda s: (order.get(s, len(order)), s))
    if abl:
        budgets = sorted({res[s][1]["epochs"] for s in abl if "epochs" in res[s][1]})
        ref = _epochs_trained(res["midsurfnet"][1]) if "midsurfnet" in res else None
        note = ""
        if budgets and ref is not None and ref not in budgets:
            paper = "" if ref == 100 else " or the paper's 100"
            note = (f"The ablation rows were trained for {'/'.join(map(str, budgets))} epochs each, not the {ref} of "
                    f"the MidSurfNet row (the shipped model){paper}, to fit the CPU budget: compare them "
                    "with the Full Model row, trained at the same budget. ")  # fmt: skip
        abl += ["midsurfnet"] if "midsurfnet" in res else []
        rows4 = [{**row(s), "epochs": _epochs_trained(res[s][1]) or ""} for s in abl]
        _write_table(fig, "table4_ablations", rows4, PAIR_COLS + ["completion_all", "epochs"],
                     "Table 4 (measured here): ablations of the scorer, each with its own validation threshold. "
                     f"{note}" + prov(abl))  # fmt: skip


def write_panels(suite: _Suite) -> None:
    from midsurf_lib.viz.figures import completion_by_kind, metrics_by_density_bins, metrics_by_face_bins, save_figure

    if "midsurfnet" not in suite.results:
        return
    fig = Path(suite.cfg.figures)
    methods = {s: suite.results[s] for s in ("midsurfnet", "rules/midsurfer", "rules/woo") if s in suite.results}
    from midsurf_lib.metrics import completion_rates

    rates = {info["method"]: {k: v[2] for k, v in completion_rates(recs).items()} for recs, info in methods.values()}
    save_figure(completion_by_kind(rates, title="Completion rate per model type (test split)"), fig / "quant_completion_by_kind.png")
    recs = suite.results["midsurfnet"][0]
    fb = breakdown(recs, "faces")
    save_figure(metrics_by_face_bins([r["bin"] for r in fb], [r["f1"] for r in fb], [r["fp_gt"] for r in fb],
                                     counts=[r["models"] for r in fb], title="MidSurfNet: F1 and FP/GT by face count"),
                fig / "quant_by_face_count.png")  # fmt: skip
    db = breakdown(recs, "density")
    save_figure(metrics_by_density_bins([r["bin"] for r in db], {k: [r[k] for r in db] for k in ("precision", "recall", "f1")},
                                        counts=[r["models"] for r in db], title="MidSurfNet: metrics by pair density"),
                fig / "quant_by_pair_density.png")  # fmt: skip
    cmd = suite.results["midsurfnet"][1].get("command") or suite.command
    for by, rows, what, png in (("faces", fb, "face-count", "quant_by_face_count.png"),
                                ("density", db, "pair-density", "quant_by_pair_density.png")):
        _write_table(fig, f"breakdown_{by}", rows, ["bin", "models", "precision", "recall", "f1", "fp_gt", "completion"],
                     f"MidSurfNet on the test split, pooled pair metrics and completion per {what} bin "
                     f"(the data of `{png}`). Command: `{cmd}`.")  # fmt: skip


def write_grouping_stability(suite: _Suite) -> None:
    """The set of rule-based groupings of one test part beside MidSurfNet's single composition."""
    from midsurf_lib.baselines.rules import grouping_outcomes, threshold_grid
    from midsurf_lib.compose import Composition
    from midsurf_lib.viz.figures import grouping_panel, save_figure
    from midsurf_lib.viz.scene import render_image

    if "midsurfnet" not in suite.results:
        return
    ck = suite.out / "midsurfnet" / "train" / "best.pt"
    from midsurf_lib.checkpoint import load_checkpoint
    from midsurf_lib.scorer import predict

    net = load_checkpoint(ck)
    grid = threshold_grid(t_wall=(1.5, 2.5, 4.0), tau_o=(0.3, 0.6))
    best = None
    for it in suite.items("test")[:40]:
        outs = grouping_outcomes(suite.model(it.name), it.features, threshold_grid=grid)
        distinct = [o for o in outs if not o.failed]
        if len(distinct) >= 3 and (best is None or len(distinct) > len(best[1])):
            best = (it, distinct)
        if best and len(best[1]) >= 4:
            break
    if best is None:
        suite.log("grouping stability: no test part among the first 40 gave >= 3 rule-based groupings")
        return
    it, outs = best
    model = suite.model(it.name)
    from midsurf_lib.compose import compose

    edges = predict(net.model, it.features, net.theta)[1]
    images = {"MidSurfNet (Algorithm 1)": render_image(model, compose(edges))}
    for k, o in enumerate(outs[:4]):
        images[f"rule-based result {k + 1} ({o.count} runs)"] = render_image(model, Composition(o.groups, ()))
    f = grouping_panel(images, ncols=min(5, len(images)),
                       title=f"{it.name}: {len(outs)} distinct rule-based groupings over orders x thresholds vs one composition")
    save_figure(f, Path(suite.cfg.figures) / "grouping_stability.png")
    info = {"model": it.name, "distinct_groupings": len(outs), "runs": sum(o.count for o in outs)}
    write_text(Path(suite.cfg.figures) / "grouping_stability.json", json.dumps(info, indent=1) + "\n")


def write_realdata(suite: _Suite) -> None:
    """The labelled real-part table (:mod:`midsurf_lib.experiments.real_parts`) with the suite's scorer and the rules."""
    from midsurf_lib.checkpoint import load_checkpoint
    from midsurf_lib.dataset import Dataset
    from midsurf_lib.paths import REPO
    from midsurf_lib.pipeline import Scorer
    from midsurf_lib.experiments.real_parts import caption, part_rows
    from midsurf_lib.scorer import predict

    folder = Path(suite.cfg.realdata) if suite.cfg.realdata else None
    if folder is None or not folder.is_dir():
        suite.log("real parts: folder absent, skipped")
        return
    ck = load_checkpoint(suite.out / "midsurfnet" / "train" / "best.pt")
    scorer = Scorer("MidSurfNet", lambda f: predict(ck.model, f, ck.theta)[0], ck.theta)
    bench_dir = REPO / "data" / "realbench"
    bench = Dataset(bench_dir) if (bench_dir / "split.json").exists() else None
    rows = part_rows(folder, [scorer], bench, log=suite.log)
    write_rows(Path(suite.cfg.figures) / "tables" / "realdata_qualitative", rows, caption(suite.command))
