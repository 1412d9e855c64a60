"""Per-part rows of a folder of real parts, scored against their benchmark labels.

Each scorer and the MidSurfer- and Woo-style rule pipelines pair every STEP file of the
folder; a cell gives ``groups / pair F1 / exact`` against the labels of the same part in a
labelled benchmark (same file content, so the same face ids), and the seconds of load +
features + method. A part without labels, or whose labelled file differs, shows its
group count only. Used by the experiment suite's ``realdata`` stage and by
``python -m midsurf_lib.realbench.parts_table``.
"""

from __future__ import annotations

import time
from pathlib import Path

__all__ = ["RULES", "caption", "part_rows"]

RULES = ("MidSurfer-style", "Woo-style")


def _labels(bench, path: Path):
    """``(split, relations)`` of the part in the benchmark, or ``(None, None)``."""
    from midsurf_lib.brep import file_hash

    if bench is None or path.stem not in bench.names():
        return None, None
    sample = bench.sample(path.stem)
    if file_hash(sample.step_path) != file_hash(path):
        return None, None
    split = next((s for s, names in bench.split().items() if path.stem in names), None)
    return split, sample.relations


def _cell(comp, n_faces: int, edges, relations) -> str:
    """``groups / pair F1 / exact`` of one method on one part (``groups`` without labels)."""
    from midsurf_lib.compose import compose
    from midsurf_lib.metrics import group_metrics, pair_labels, pair_prf

    if relations is None:
        return f"{len(comp.groups)}"
    f1 = pair_prf(pair_labels(edges, n_faces), pair_labels(relations, n_faces)).f1
    done = group_metrics(comp, compose(relations))["completed"]
    return f"{len(comp.groups)} / {f1:.2f} / {'yes' if done else 'no'}"


def part_rows(folder, scorers, bench=None, log=print) -> list[dict]:
    """One row per STEP file of ``folder``.

    Parameters
    ----------
    folder : path of a folder of STEP files
    scorers : sequence of :class:`~midsurf_lib.pipeline.Scorer`
    bench : :class:`~midsurf_lib.dataset.Dataset` or None
        The labelled benchmark to look each part up in.
    """
    from midsurf_lib.baselines.rules import MidSurferConfig, WooConfig, run
    from midsurf_lib.brep import load_step
    from midsurf_lib.compose import compose
    from midsurf_lib.features import compute_features
    from midsurf_lib.pipeline import pair_model

    rows = []
    for path in sorted(Path(folder).glob("*.step")):
        t0 = time.perf_counter()
        model = load_step(path)
        feats = compute_features(model)
        t_feat = time.perf_counter() - t0
        split, rel = _labels(bench, path)
        n = model.n_faces
        row = {"part": path.stem, "split": split or "-", "faces": n,
               "labelled groups": "-" if rel is None else len(compose(rel).groups)}
        for sc in scorers:
            res = pair_model(model, sc, features=feats)
            row[f"{sc.name}: groups / F1 / exact"] = _cell(res.composition, n, res.edges, rel)
            row[f"{sc.name} s"] = round(t_feat + sum(res.timings.values()), 2)
        for label, cfg in zip(RULES, (MidSurferConfig(), WooConfig())):
            r = run(model, feats, cfg)
            row[f"{label}: groups / F1 / exact"] = "failed" if r.failed else _cell(r.composition(), n, r.edges, rel)
            row[f"{label} s"] = round(t_feat + r.seconds, 2)
        rows.append(row)
        log(f"real part {path.stem}: done")
    return rows


def caption(command: str) -> str:
    return ("Shared real parts scored against their real-benchmark labels (`data/realbench`, split named per part): "
            "each cell is groups / pair F1 / group-exact; seconds are load + features + method. "
            f"Command: `{command}`.")  # fmt: skip
