"""The paper's comparison suite on one protocol: ``midsurf experiments run --suite paper``.

Stages (each resumable: a stage whose ``records.json`` exists is loaded, not rerun;
training stages also resume mid-run through :func:`midsurf_lib.train.fit`):

1. ``midsurfnet``: the full model with the paper's protocol (``--epochs``), test records.
2. ``rules/<classical|midsurfer|woo>``: rule-based pipelines with their own grouping.
3. ``xgboost``, ``mlp``, ``uvnet``: learned baselines that replace only the scorer.
4. ``ablation/<row>``: every row of the paper's Table 4 (``--ablation-epochs``).
5. Tables (``figures/tables/table2_rule_based``, ``table3_learned_baselines``,
   ``table4_ablations``; Markdown + CSV), quantitative panels (``figures/quant_*.png``),
   the grouping-stability figure (``figures/grouping_stability.png``) and, when
   ``../shared/realdata`` exists, a qualitative table on real parts.

Every table is written with the command, epochs and wall time that produced it, and
holds every stage recorded under ``--out``, so a call that runs a few stages keeps the
rows of the others.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from midsurf_lib.dataset import Dataset
from midsurf_lib.errors import MidSurfError
from midsurf_lib.evaluation import SplitItem, evaluate_scores, load_items, summary_row
from midsurf_lib.io import write_text
from midsurf_lib.metrics import PRF, ModelRecord, average_precision, breakdown, group_metrics, markdown_table, pair_labels
from midsurf_lib.paths import DEFAULT_CACHE, REALDATA_DIR

__all__ = [
    "COMPLETION_COLS",
    "PAIR_COLS",
    "SuiteConfig",
    "load_stage",
    "record_from_json",
    "record_to_json",
    "regenerate_figures",
    "run_suite",
    "save_stage",
    "slug",
    "wall_so_far",
]

@dataclass(frozen=True)
class SuiteConfig:
    """What one suite run uses (every field is on the command line)."""

    data: str = "data/generated/midsurf_synth"
    cache: str = DEFAULT_CACHE
    out: str = "runs/experiments"
    figures: str = "figures"
    epochs: int = 100
    ablation_epochs: int | None = None
    baseline_epochs: int | None = None
    xgb_rounds: int = 300
    threads: int | None = None
    max_models: int | None = None
    realdata: str | None = str(REALDATA_DIR)
    stages: tuple = ("midsurfnet", "rules", "learned", "ablations", "realdata", "fea")
    #: Table 4 rows to train in this call (names or slugs, e.g. ``global_fusion``); None: all.
    #: Two calls with disjoint rows can share the work on two cores.
    ablation_rows: tuple | None = None
    #: Train at most this many more MidSurfNet epochs in this call (0: only evaluate what
    #: is trained). The stage is then recorded as partial, and a later call continues its
    #: training from ``midsurfnet/train/resume.pt``. None: train to ``epochs``.
    max_epochs: int | None = None

    def __post_init__(self):
        if self.max_epochs is not None and self.max_epochs < 0:
            raise MidSurfError(f"SuiteConfig: max_epochs must be >= 0, got {self.max_epochs}")

    @property
    def ablation_epochs_(self) -> int:
        return self.ablation_epochs or self.epochs

    @property
    def baseline_epochs_(self) -> int:
        return self.baseline_epochs or self.epochs


# ------------------------------------------------------------------ record storage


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


# --------------------------------------------------------------------------- stages


class _Suite:
    def __init__(self, cfg: SuiteConfig, command: str):
        self.cfg = cfg
        self.command = command
        self.out = Path(cfg.out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.ds = Dataset(cfg.data)
        self._items: dict[str, list[SplitItem]] = {}
        self._models: dict[str, object] = {}
        self.results: dict[str, tuple] = {}
        self.skipped: dict[str, list] = {}

    def log(self, msg: str) -> None:
        print(f"[experiments {time.strftime('%H:%M:%S')}] {msg}", flush=True)

    def items(self, split: str) -> list[SplitItem]:
        if split not in self._items:
            t0 = time.perf_counter()
            its, skipped = load_items(self.cfg.data, split, self.cfg.cache, skip_errors=True)
            for name, why in skipped:
                self.log(f"{split}: left out {name} ({why})")
            self.skipped[split] = [name for name, _ in skipped]
            if self.cfg.max_models:
                its = its[: self.cfg.max_models]
            self._items[split] = its
            self.log(f"{split}: {len(its)} models with features ({time.perf_counter() - t0:.1f} s)")
        return self._items[split]

    def model(self, name: str):
        if name not in self._models:
            self._models[name] = self.ds.sample(name).load_model()
        return self._models[name]

    def stage(self, name: str, fn):
        path = self.out / name
        got = load_stage(path)
        if got is not None and got[1].get("partial"):
            self.log(f"{name}: recorded earlier after {got[1].get('epochs_trained')} of {got[1].get('epochs')} "
                     "epochs; continuing")  # fmt: skip
            got = None
        if got is not None:
            self.log(f"{name}: done earlier ({len(got[0])} models), loaded")
        else:
            self.log(f"{name}: running")
            t0 = time.perf_counter()
            records, info = fn(path)
            info = {**info, "wall_s": round(time.perf_counter() - t0, 1), "command": self.command}
            save_stage(path, records, info)
            got = (records, info)
            self.log(f"{name}: done in {info['wall_s']} s")
        self.results[name] = got
        return got

    # -- MidSurfNet and its ablations ------------------------------------------------
    def _train_scorer(self, path: Path, scorer_config, epochs: int, label: str, max_epochs: int | None = None):
        from midsurf_lib.scorer import predict
        from midsurf_lib.train import TrainConfig, fit

        train = [(it.features, it.relations) for it in self.items("train")]
        val = [(it.features, it.relations) for it in self.items("val")]
        cfg = TrainConfig(epochs=epochs, num_threads=self.cfg.threads)
        res = fit(train, val, scorer_config, cfg, out_dir=path / "train", max_epochs=max_epochs, command=self.command)
        if not res.history:
            raise MidSurfError(f"{path}: no trained epoch to evaluate (max_epochs={max_epochs} and nothing to resume)")
        records = evaluate_scores(self.items("test"), lambda f: predict(res.model, f, res.theta)[0], res.theta)
        info = {"method": label, "epochs": epochs, "theta": res.theta, "val": res.best,
                "train_s": round(sum(h["time_s"] for h in res.history), 1)}  # fmt: skip
        if len(res.history) < epochs:  # stopped by max_epochs: a later call continues it
            info.update(partial=True, epochs_trained=len(res.history))
        return records, info

    def run_midsurfnet(self):
        from midsurf_lib.scorer import ScorerConfig

        n_attr = self.items("train")[0].features.node_attr.shape[1]
        return self.stage(
            "midsurfnet",
            lambda p: self._train_scorer(
                p, ScorerConfig(node_attr_dim=int(n_attr)), self.cfg.epochs, "MidSurfNet", self.cfg.max_epochs
            ),
        )

    def run_ablations(self):
        from midsurf_lib.scorer import ABLATIONS

        rows = ablation_rows(self.cfg.ablation_rows)
        n_attr = int(self.items("train")[0].features.node_attr.shape[1])
        for row in rows:
            scfg = dataclasses.replace(ABLATIONS[row], node_attr_dim=n_attr)
            slug = slug(row)
            self.stage(f"ablation/{slug}", lambda p, s=scfg, r=row: self._train_scorer(p, s, self.cfg.ablation_epochs_, r))

    # -- rule-based pipelines -------------------------------------------------------------
    def run_rules(self):
        from midsurf_lib.baselines.rules import ClassicalConfig, MidSurferConfig, WooConfig

        for name, cfg, label in (
            ("classical", ClassicalConfig(), "Classical criteria + greedy merge"),
            ("midsurfer", MidSurferConfig(), "MidSurfer-style"),
            ("woo", WooConfig(), "Woo-style divide and conquer"),
        ):
            self.stage(f"rules/{name}", lambda p, c=cfg, lab=label: self._rules(c, lab))

    def _rules(self, cfg, label: str):
        return rule_records(self.items("test"), self.model, cfg, label)

    # -- learned baselines ------------------------------------------------------------------
    def run_learned(self):
        from midsurf_lib.baselines.learned import LearnedConfig, MLPBaseline, XGBoostBaseline, XGBoostConfig

        pairs = lambda split: [(it.features, it.relations) for it in self.items(split)]  # noqa: E731
        def xgb(_):
            b = XGBoostBaseline(XGBoostConfig(n_estimators=self.cfg.xgb_rounds)).fit(pairs("train"), pairs("val"))
            return evaluate_scores(self.items("test"), b.score, b.theta), {"method": b.name, "theta": b.theta,
                                                                          "val": b.val_metrics, "rounds": self.cfg.xgb_rounds}  # fmt: skip

        def mlp(_):
            b = MLPBaseline(LearnedConfig(epochs=self.cfg.baseline_epochs_)).fit(pairs("train"), pairs("val"))
            return evaluate_scores(self.items("test"), b.score, b.theta), {"method": b.name, "theta": b.theta,
                                                                          "val": b.val_metrics, "epochs": self.cfg.baseline_epochs_}  # fmt: skip

        def uvnet(_):
            from midsurf_lib.baselines.learned import UVNetPairBaseline

            grids = {s: [self.uv_grids(it) for it in self.items(s)] for s in ("train", "val", "test")}
            b = UVNetPairBaseline(LearnedConfig(epochs=self.cfg.baseline_epochs_))
            b.fit(pairs("train"), pairs("val"), grids["train"], grids["val"])
            score = {it.name: g for it, g in zip(self.items("test"), grids["test"])}
            recs = evaluate_scores(self.items("test"), lambda f: b.score(f, score[f.name]), b.theta)
            return recs, {"method": b.name, "theta": b.theta, "val": b.val_metrics, "epochs": self.cfg.baseline_epochs_}

        self.stage("xgboost", xgb)
        self.stage("mlp", mlp)
        self.stage("uvnet", uvnet)

    def uv_grids(self, it: SplitItem) -> np.ndarray:
        """Per-face UV grids, cached beside the features (keyed by the STEP content hash)."""
        from midsurf_lib.baselines.learned import uv_face_grids
        from midsurf_lib.brep import file_hash
        from midsurf_lib.io import write_bytes

        step = self.ds.sample(it.name).step_path
        path = Path(self.cfg.cache) / "uv" / f"{file_hash(step)[:16]}.npy"
        if path.exists():
            return np.load(path, allow_pickle=False)
        grids = uv_face_grids(self.model(it.name))
        buf = io.BytesIO()
        np.save(buf, grids, allow_pickle=False)
        write_bytes(path, buf.getvalue())
        self._models.pop(it.name, None)  # keep memory bounded
        return grids


def rule_records(items, load_model, cfg, label: str) -> tuple[list, dict]:
    """Records of one rule-based pipeline on evaluation items (edges and groups its own).

    ``load_model(name)`` returns the :class:`~midsurf_lib.brep.Model` of an item.
    """
    from midsurf_lib.baselines.rules import run
    from midsurf_lib.compose import compose
    from midsurf_lib.features.bundle import pair_position

    records, failed, seconds = [], 0, 0.0
    for it in items:
        res = run(load_model(it.name), it.features, cfg)
        failed += bool(res.failed)
        seconds += res.seconds
        n = it.features.n_faces
        labels = pair_labels(it.relations, n)
        pred = np.zeros_like(labels)
        if len(res.edges):
            pred[pair_position(res.edges[:, 0], res.edges[:, 1], n)] = True
        prf = PRF(int((pred & labels).sum()), int((pred & ~labels).sum()), int((~pred & labels).sum()))
        ap = float("nan")
        if res.scores is not None:
            ap = average_precision(res.scores[np.triu_indices(n, 1)], labels)
        g = group_metrics(res.composition(), compose(it.relations))
        records.append(ModelRecord(it.name, it.kind, n, int(labels.sum()), prf, ap, g["completed"], g["matched"],
                                   g["n_pred"], g["n_ref"]))  # fmt: skip
    return records, {"method": label, "failed_models": failed, "pipeline_s": round(seconds, 1)}


def ablation_rows(wanted=None) -> list[str]:
    """Table 4 row names for ``wanted`` (names or slugs, in :data:`ABLATIONS` order); all if None.

    >>> ablation_rows(["global_fusion", "W/O Shape"])
    ['W/O Shape', 'Global Fusion']
    """
    from midsurf_lib.scorer import ABLATIONS

    if wanted is None:
        return list(ABLATIONS)
    known = {slug(r): r for r in ABLATIONS}
    keys = [slug(w) for w in wanted]
    bad = [w for w, k in zip(wanted, keys) if k not in known]
    if bad:
        raise MidSurfError(f"unknown ablation row(s) {', '.join(map(repr, bad))}; known: {', '.join(known)}")
    return [r for r in ABLATIONS if slug(r) in keys]


def slug(row: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in row.lower()).strip("_")


# --------------------------------------------------------------------------- output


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
_load_stage, _save_stage, _slug, _wall_so_far = load_stage, save_stage, slug, wall_so_far
