"""The real-part results table: every method of Tables 2 and 3 on one real split.

Methods
    * the three rule-based pipelines (default configs, no training);
    * MidSurfNet checkpoints given with ``--scorer LABEL=PATH`` (each at its own theta);
    * with ``--learned SPEC ...``: the XGBoost and MLP baselines (``--baselines``) trained
      on that training mixture (``DIR[:limit=N][:repeat=K]``, as ``midsurf train --data``), each
      with its validation threshold.

Each method's per-model records are saved under ``--records`` (``METHOD.json``), and a
later call with ``--reuse`` loads them instead of recomputing (so the table of several
calls can be assembled). Output: a Markdown table with P / R / F1 / macro AP and
completion per kind, plus a CSV beside it.

Usage::

    python -m midsurf_lib.realbench.table --split test \
        --scorer "MidSurfNet (shipped)=midsurf_lib/weights/midsurfnet.pt" \
        --out figures/tables/real_test
"""

from __future__ import annotations

import argparse
import csv
import io
import shlex
import sys
import time
from pathlib import Path

from midsurf_lib.dataset import Dataset
from midsurf_lib.io import write_text

__all__ = ["main", "method_records"]

COLS = ["method", "precision", "recall", "f1", "macro_ap", "completion_constant", "completion_variable",
        "completion_multi_wall", "completion_all"]  # fmt: skip


MODEL_COLS = ["method", "name", "kind", "n_faces", "relations", "tp", "fp", "fn", "f1", "groups_matched",
              "groups_ref", "groups_pred", "completed"]  # fmt: skip


def _model_row(label: str, r) -> dict:
    return {"method": label, "name": r.name, "kind": r.kind, "n_faces": r.n_faces, "relations": r.n_gt,
            "tp": r.prf.tp, "fp": r.prf.fp, "fn": r.prf.fn, "f1": round(r.prf.f1, 4), "groups_matched": r.matched,
            "groups_ref": r.n_ref_groups, "groups_pred": r.n_pred_groups, "completed": int(bool(r.completed))}  # fmt: skip


def method_records(args, items, ds):
    """Yield ``(label, records, info)`` of every method asked for."""
    from midsurf_lib.baselines.rules import ClassicalConfig, MidSurferConfig, WooConfig
    from midsurf_lib.evaluation import evaluate_scores
    from midsurf_lib.experiments import rule_records

    models = {}

    def load_model(name):
        if name not in models:
            models[name] = ds.sample(name).load_model()
        return models[name]

    if not args.no_rules:
        for cfg, label in ((WooConfig(), "Woo-style divide and conquer"), (MidSurferConfig(), "MidSurfer-style"),
                           (ClassicalConfig(), "Classical criteria + greedy merge")):  # fmt: skip
            t0 = time.perf_counter()
            recs, info = rule_records(items, load_model, cfg, label)
            yield label, recs, {**info, "wall_s": round(time.perf_counter() - t0, 1)}
    from midsurf_lib.pipeline import load_scorer

    for spec in args.scorer:
        label, _, path = spec.partition("=")
        sc = load_scorer(path or None)
        t0 = time.perf_counter()
        recs = evaluate_scores(items, sc.score, sc.theta)
        yield label, recs, {"method": label, "checkpoint": path, "theta": sc.theta,
                            "wall_s": round(time.perf_counter() - t0, 1)}  # fmt: skip
    if args.learned:
        from midsurf_lib.baselines.learned import LearnedConfig, MLPBaseline, XGBoostBaseline, XGBoostConfig
        from midsurf_lib.training_data import mixture_items

        mix = {s: mixture_items(args.learned, s, args.cache)[0] for s in ("train", "val")}
        train, val = ([(it.features, it.relations) for _, it in mix[s]] for s in ("train", "val"))
        for key, label, make in (
            ("xgboost", "XGBoost on [c, x, eta]", lambda: XGBoostBaseline(XGBoostConfig())),
            ("mlp", "MLP on [c, x, eta]", lambda: MLPBaseline(LearnedConfig(epochs=args.baseline_epochs))),
        ):
            if key not in args.baselines:
                continue
            t0 = time.perf_counter()
            label += args.learned_tag
            b = make().fit(train, val)
            recs = evaluate_scores(items, b.score, b.theta)
            yield label, recs, {"method": label, "theta": b.theta, "trained_on": list(args.learned),
                                "wall_s": round(time.perf_counter() - t0, 1)}  # fmt: skip
        if "uvnet" in args.baselines:
            yield _uvnet_records(args, items, ds, mix, train, val)


def _uvnet_records(args, items, ds, mix, train, val):
    """The UV-Net-style baseline trained on ``--learned`` and scored on ``items``."""
    from midsurf_lib.baselines.learned import LearnedConfig, UVNetPairBaseline, cached_uv_grids
    from midsurf_lib.evaluation import evaluate_scores

    t0 = time.perf_counter()
    roots = {}

    def grids(root, name):
        if root not in roots:
            roots[root] = ds if Path(root) == Path(args.data) else Dataset(root)
        return cached_uv_grids(roots[root].sample(name).step_path, args.cache)

    uv = {s: {(r, it.name): grids(r, it.name) for r, it in mix[s]} for s in ("train", "val")}
    label = "UV-Net-style encoder + pair head" + args.learned_tag
    b = UVNetPairBaseline(LearnedConfig(epochs=args.uvnet_epochs))
    b.fit(train, val, *([uv[s][(r, it.name)] for r, it in mix[s]] for s in ("train", "val")))
    test = {it.name: grids(args.data, it.name) for it in items}
    recs = evaluate_scores(items, lambda f: b.score(f, test[f.name]), b.theta)
    return label, recs, {"method": label, "theta": b.theta, "trained_on": list(args.learned),
                         "epochs": args.uvnet_epochs, "wall_s": round(time.perf_counter() - t0, 1)}  # fmt: skip


def main(argv=None) -> int:
    from midsurf_lib.evaluation import load_items, summary_row
    from midsurf_lib.experiments import label_slug, load_stage, save_stage
    from midsurf_lib.paths import DEFAULT_CACHE
    from midsurf_lib.metrics import markdown_table

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default="data/realbench")
    ap.add_argument("--split", default="test", choices=("train", "val", "test"))
    ap.add_argument("--cache", default=DEFAULT_CACHE)
    ap.add_argument("--scorer", action="append", default=[], metavar="LABEL=PATH")
    ap.add_argument("--learned", nargs="+", default=None, metavar="SPEC")
    ap.add_argument("--baseline-epochs", type=int, default=12)
    ap.add_argument("--uvnet-epochs", type=int, default=6, help="epochs of the UV-Net-style baseline (6, as in Table 3 here)")
    ap.add_argument("--learned-tag", default="", metavar="TEXT",
                    help="appended to the learned baselines' row labels (say what --learned holds)")
    ap.add_argument("--baselines", default="xgboost,mlp", type=lambda v: v.split(","),
                    help="which learned baselines --learned trains (comma list of xgboost, mlp, uvnet)")
    ap.add_argument("--no-rules", action="store_true")
    ap.add_argument("--records", default="runs/realbench")
    ap.add_argument("--reuse", action="store_true", help="load saved records of methods not recomputed in this call")
    ap.add_argument("--out", required=True, help="output stem (writes STEM.md and STEM.csv)")
    a = ap.parse_args(argv)

    ds = Dataset(a.data)
    items, skipped = load_items(a.data, a.split, a.cache, skip_errors=True)
    for name, why in skipped:
        print(f"left out {name}: {why}", file=sys.stderr)
    rec_dir = Path(a.records) / a.split
    rows, done, per_model = [], set(), []
    for label, recs, info in method_records(a, items, ds):
        save_stage(rec_dir / label_slug(label), recs, info)
        rows.append(summary_row(label, recs))
        per_model += [_model_row(label, r) for r in recs]
        done.add(label_slug(label))
        print(f"{label}: F1 {rows[-1]['f1']:.4f}, completion {rows[-1]['completion_all']:.3f}", flush=True)
    if a.reuse and rec_dir.is_dir():
        for path in sorted(p for p in rec_dir.iterdir() if p.is_dir() and p.name not in done):
            got = load_stage(path)
            if got is not None:
                rows.append(summary_row(got[1].get("method", path.name), got[0]))
                per_model += [_model_row(got[1].get("method", path.name), r) for r in got[0]]
    from midsurf_lib.features.labeller import LABELLER_VERSION

    n = len(items)
    kinds = {k: sum(it.kind == k for it in items) for k in ("constant", "variable", "multi-wall")}
    caption = (
        f"Real-part benchmark `{a.data}`, split `{a.split}`: {n} models "
        f"({kinds['constant']} constant, {kinds['variable'] + kinds['multi-wall']} variable of which {kinds['multi-wall']} "
        f"multi-wall) from source "
        f"repositories not used for training or threshold selection. Labels: gauge-aware ray labeller "
        f"({LABELLER_VERSION}) + audit "
        f"(docs/real_benchmark.md). Command of this call (rows loaded with `--reuse` come from earlier calls, "
        f"named in benchmarks/RESULTS.md): `python -m midsurf_lib.realbench.table "
        + " ".join(shlex.quote(x) for x in (argv if argv is not None else sys.argv[1:]))
        + "`."
    )
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_text(out.with_suffix(".md"), caption + "\n\n" + markdown_table(rows, COLS) + "\n")
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    write_text(out.with_suffix(".csv"), buf.getvalue())
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=MODEL_COLS, lineterminator="\n")
    w.writeheader()
    w.writerows(per_model)
    write_text(out.parent / f"{out.name}_models.csv", buf.getvalue())
    print(f"wrote {out.with_suffix('.md')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
