"""The stages of the suite: MidSurfNet, the rule pipelines, the learned baselines, the ablation rows.

Each stage is resumable: a stage whose ``records.json`` exists is loaded, not rerun.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from midsurf_lib.dataset import Dataset
from midsurf_lib.errors import MidSurfError
from midsurf_lib.evaluation import SplitItem, evaluate_scores, load_items
from midsurf_lib.experiments.config import SuiteConfig
from midsurf_lib.experiments.records import load_stage, save_stage
from midsurf_lib.metrics import ModelRecord, average_precision, group_metrics, pair_labels, pair_prf

__all__ = ["ablation_rows", "rule_records", "slug"]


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
        from midsurf_lib.baselines.learned import cached_uv_grids

        grids = cached_uv_grids(self.ds.sample(it.name).step_path, self.cfg.cache, lambda: self.model(it.name))
        self._models.pop(it.name, None)  # keep memory bounded
        return grids


def rule_records(items, load_model, cfg, label: str) -> tuple[list, dict]:
    """Records of one rule-based pipeline on evaluation items (edges and groups its own).

    ``load_model(name)`` returns the :class:`~midsurf_lib.brep.Model` of an item.
    """
    from midsurf_lib.baselines.rules import run
    from midsurf_lib.compose import compose

    records, failed, seconds = [], 0, 0.0
    for it in items:
        res = run(load_model(it.name), it.features, cfg)
        failed += bool(res.failed)
        seconds += res.seconds
        n = it.features.n_faces
        labels = pair_labels(it.relations, n)
        prf = pair_prf(pair_labels(res.edges, n), labels)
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
