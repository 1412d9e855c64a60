"""The suite's tables and figures: Tables 2-4 (Markdown + CSV), quantitative panels, grouping stability, real parts."""

from __future__ import annotations

import csv
import io
import json
import time
from pathlib import Path

from midsurf_lib.evaluation import summary_row
from midsurf_lib.experiments.suite import _Suite, ablation_rows, slug
from midsurf_lib.io import write_text
from midsurf_lib.metrics import breakdown, markdown_table

__all__ = ["write_grouping_stability", "write_panels", "write_realdata", "write_tables"]


def _write_table(figdir: Path, stem: str, rows: list[dict], columns: list[str], caption: str) -> None:
    tables = figdir / "tables"
    md = f"{caption}\n\n{markdown_table(rows, columns)}\n"
    write_text(tables / f"{stem}.md", md)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6f}" if isinstance(v, float) else v) for k, v in r.items()})
    write_text(tables / f"{stem}.csv", buf.getvalue())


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
    """Qualitative table on the unlabelled real parts: groups, lateral faces, bad components, time."""
    from midsurf_lib.baselines.rules import MidSurferConfig, WooConfig, run
    from midsurf_lib.brep import load_step
    from midsurf_lib.features import compute_features
    from midsurf_lib.pipeline import Scorer, pair_model
    from midsurf_lib.checkpoint import load_checkpoint
    from midsurf_lib.scorer import predict

    folder = Path(suite.cfg.realdata) if suite.cfg.realdata else None
    if folder is None or not folder.is_dir():
        suite.log("real parts: folder absent, skipped")
        return
    ck = load_checkpoint(suite.out / "midsurfnet" / "train" / "best.pt")
    scorer = Scorer("MidSurfNet", lambda f: predict(ck.model, f, ck.theta)[0], ck.theta)
    rows = []
    for path in sorted(folder.glob("*.step")):
        t0 = time.perf_counter()
        model = load_step(path)
        feats = compute_features(model)
        t_feat = time.perf_counter() - t0
        res = pair_model(model, scorer, features=feats)
        row = {"part": path.stem, "faces": model.n_faces,
               "MidSurfNet groups / lateral / bad": f"{len(res.composition.groups)} / {len(res.lateral_faces)} / {len(res.composition.non_bipartite)}",
               "MidSurfNet s": round(t_feat + sum(res.timings.values()), 2)}  # fmt: skip
        for name, cfg in (("MidSurfer-style", MidSurferConfig()), ("Woo-style", WooConfig())):
            r = run(model, feats, cfg)
            comp = r.composition()
            row[f"{name} groups / lateral"] = "failed" if r.failed else f"{len(comp.groups)} / {len(comp.lateral_faces(model.n_faces))}"
            row[f"{name} s"] = round(t_feat + r.seconds, 2)
        rows.append(row)
        suite.log(f"real part {path.stem}: done")
    cols = list(rows[0].keys())
    _write_table(Path(suite.cfg.figures), "realdata_qualitative", rows, cols,
                 "Real parts (no labels): groups / lateral faces / non-bipartite components per method, and time "
                 "(load + features + method). " f"Command: `{suite.command}`.")  # fmt: skip
