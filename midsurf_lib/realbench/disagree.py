"""The disagreement audit: every pair on which four pairing methods do not all agree.

The real benchmark's labels are the labeller's proposal, which can only be checked
against something the labeller did not make. This module finds the pairs worth a look:
on each part it runs the labeller (the current version), the shipped default, the
real-part variant ``midsurfnet_real.pt`` and the MidSurfer-style rules, and lists every
pair that some of them keep and others do not. Each such pair is rendered alone on the
part (:func:`~midsurf_lib.realbench.audit.pair_image`) with the measurements a person
needs to apply ``docs/convention.md`` (face types, areas and widths, the labeller's
coverages, thickness, thinness ratio and backing), and is decided by the convention; the
decisions are written into ``data/realbench/audit/audit.json`` (relations added to or
removed from the proposal, each with the rule that decided it), which the build applies.

Usage::

    python -m midsurf_lib.realbench.disagree --split val,test --out runs/audit4        # queue + renders
    python -m midsurf_lib.realbench.disagree --split val,test --out runs/audit4 --no-render
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

__all__ = ["METHODS", "disputed_pairs", "method_pairs", "pair_record", "pair_text", "render_sheets"]

#: The methods whose disagreement selects the pairs to audit.
METHODS = ("labeller", "default", "real", "midsurfer")


def _edges(rel) -> set:
    return {(int(min(a, b)), int(max(a, b))) for a, b in np.asarray(rel).reshape(-1, 2)}


def method_pairs(model, features, scorers: dict) -> dict:
    """``{method: set of pairs}`` of the four :data:`METHODS` on one part."""
    from midsurf_lib.baselines.rules import MidSurferConfig, run
    from midsurf_lib.pipeline import pair_model
    from midsurf_lib.features.labeller import propose_relations

    out = {"labeller": _edges(propose_relations(model).relations)}
    for key in ("default", "real"):
        out[key] = _edges(pair_model(model, scorers[key], features=features).edges)
    out["midsurfer"] = _edges(run(model, features, MidSurferConfig()).edges)
    return out


def disputed_pairs(pairs: dict) -> dict:
    """``{pair: sorted methods that keep it}`` for every pair not kept by all methods."""
    every = set().union(*pairs.values())
    agreed = set.intersection(*pairs.values())
    return {e: sorted(m for m, s in pairs.items() if e in s) for e in sorted(every - agreed)}


def pair_record(model, e, votes, cand: dict, face_w, patch_w) -> dict:
    """What an auditor reads beside the render of pair ``e``."""
    from midsurf_lib.brep import SURFACE_TYPES

    a, b = e
    c = cand.get(e)
    rec = {
        "pair": [a, b],
        "votes": votes,
        "faces": [
            {"id": f, "type": SURFACE_TYPES[int(model.surface_type[f])], "area": round(float(model.area[f]), 2),
             "width": round(float(face_w[f]), 3), "patch_width": round(float(patch_w[f]), 3)}
            for f in e
        ],
    }
    if c is not None:
        rec["labeller"] = {"f_ab": round(c[0], 3), "f_ba": round(c[1], 3), "thickness": round(c[2], 3),
                           "thin_ratio": round(c[3], 3), "backing": round(c[4], 3)}  # fmt: skip
    return rec


def pair_text(rec: dict, gauges) -> str:
    """The text block beside a pair's views on an audit sheet: measurements, not votes."""
    fa, fb = rec["faces"]
    lines = [f"pair {fa['id']}-{fb['id']}",
             f"red  {fa['id']:4d} {fa['type']:8s} {fa['area']:9.1f} mm2",
             f"     width {fa['width']:.2f}  patch {fa['patch_width']:.2f}",
             f"blue {fb['id']:4d} {fb['type']:8s} {fb['area']:9.1f} mm2",
             f"     width {fb['width']:.2f}  patch {fb['patch_width']:.2f}"]  # fmt: skip
    lab = rec.get("labeller")
    if lab:
        lines += [f"opposite-ray thickness t = {lab['thickness']:.2f} mm",
                  f"share of red facing blue  {lab['f_ab']:.2f}",
                  f"share of blue facing red  {lab['f_ba']:.2f}"]  # fmt: skip
    else:
        lines += ["no opposite rays between them", "(under 20 % of either face)"]
    lines.append("part gauges: " + ", ".join(f"{g:.2f}" for g in gauges) + " mm")
    return "\n".join(lines)


def render_sheets(queue_path, data: str, out, per_sheet: int = 4, names=None) -> dict:
    """Draw the queue's pairs on sheets of ``per_sheet`` pairs per part (votes hidden).

    Writes ``out/NAME__K.png`` and returns ``{sheet file: [pair ids]}`` with pair ids
    ``NAME:i-j``; the same map is written to ``out/sheets.json``.
    """
    from midsurf_lib.dataset import Dataset
    from midsurf_lib.io import write_json
    from midsurf_lib.realbench.audit import PairViewer, pair_sheet
    from midsurf_lib.viz.figures import save_figure

    queue = json.loads(Path(queue_path).read_text())
    ds = Dataset(data)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    index = json.loads((out / "sheets.json").read_text()) if (out / "sheets.json").exists() else {}
    for name, part in queue["parts"].items():
        if names and name not in names:
            continue
        recs = part["disputed"]
        if not recs:
            continue
        if all(f"{name}__{k // per_sheet:03d}.png" in index for k in range(0, len(recs), per_sheet)):
            continue  # drawn by an earlier call
        s = ds.sample(name)
        model = s.load_model()
        gauges = s.meta.thicknesses
        with PairViewer(model) as viewer:
            for k in range(0, len(recs), per_sheet):
                chunk = recs[k : k + per_sheet]
                rows = [(r["pair"][0], r["pair"][1], pair_text(r, gauges)) for r in chunk]
                sheet = f"{name}__{k // per_sheet:03d}.png"
                fig = pair_sheet(model, rows, f"{name} ({model.n_faces} faces), sheet {k // per_sheet + 1}", viewer=viewer)
                save_figure(fig, out / sheet, dpi=72)
                index[sheet] = [f"{name}:{r['pair'][0]}-{r['pair'][1]}" for r in chunk]
        write_json(out / "sheets.json", index)
        print(f"{name}: {len(recs)} pairs on {(len(recs) + per_sheet - 1) // per_sheet} sheets", flush=True)
    return index


def render_blind(queue_path, data: str, ids: list, out) -> dict:
    """Draw the pairs ``ids`` (``NAME:i-j``) one per sheet, in the given order, as
    ``out/B001.png ...`` for a re-audit blind to the first decisions; returns and writes
    (``out/sheets.json``) the map sheet -> pair id."""
    from midsurf_lib.dataset import Dataset
    from midsurf_lib.io import write_json
    from midsurf_lib.realbench.audit import pair_sheet
    from midsurf_lib.viz.figures import save_figure

    queue = json.loads(Path(queue_path).read_text())
    ds = Dataset(data)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    models, index = {}, {}
    for k, pid in enumerate(ids, 1):
        name, _, pair = pid.rpartition(":")
        i, j = map(int, pair.split("-"))
        rec = next(r for r in queue["parts"][name]["disputed"] if r["pair"] == [i, j])
        if name not in models:
            models[name] = (ds.sample(name).load_model(), ds.sample(name).meta.thicknesses)
        model, gauges = models[name]
        sheet = f"B{k:03d}.png"
        save_figure(pair_sheet(model, [(i, j, pair_text(rec, gauges))], f"{name} ({model.n_faces} faces)"), out / sheet, dpi=72)
        index[sheet] = [pid]
        write_json(out / "sheets.json", index)
    return index


def main(argv=None) -> int:
    from midsurf_lib.dataset import Dataset
    from midsurf_lib.features import compute_features
    from midsurf_lib.features.shape import face_widths, patch_widths
    from midsurf_lib.io import write_json
    from midsurf_lib.pipeline import REAL_CHECKPOINT, load_scorer
    from midsurf_lib.features.labeller import LABELLER_VERSION, candidate_pairs

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default="data/realbench")
    ap.add_argument("--split", default="val,test")
    ap.add_argument("--out", default="runs/audit4")
    ap.add_argument("--no-render", action="store_true")
    ap.add_argument("--sheets", default=None, metavar="DIR",
                    help="only draw the pairs of OUT/queue.json on audit sheets in DIR (votes hidden)")
    ap.add_argument("--blind", default=None, metavar="IDS_JSON",
                    help="with --sheets: draw the pair ids listed in this JSON file one per sheet, in that order")
    ap.add_argument("names", nargs="*")
    a = ap.parse_args(argv)
    if a.sheets and a.blind:
        render_blind(Path(a.out) / "queue.json", a.data, json.loads(Path(a.blind).read_text()), a.sheets)
        return 0
    if a.sheets:
        render_sheets(Path(a.out) / "queue.json", a.data, a.sheets, names=set(a.names) or None)
        return 0
    from midsurf_lib.realbench.audit import pair_image
    from midsurf_lib.viz.figures import save_figure

    ds = Dataset(a.data)
    split = ds.split()
    names = a.names or [n for s in a.split.split(",") for n in split.get(s, [])]
    scorers = {"default": load_scorer(None), "real": load_scorer(REAL_CHECKPOINT)}
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    queue = {"labeller": LABELLER_VERSION, "methods": list(METHODS), "parts": {}}
    t0 = time.perf_counter()
    for name in names:
        s = ds.sample(name)
        if not Path(s.step_path).exists():
            continue
        model = s.load_model()
        feats = compute_features(model)
        pairs = method_pairs(model, feats, scorers)
        disputed = disputed_pairs(pairs)
        _, cand = candidate_pairs(model)
        fw = face_widths(model)
        pw = patch_widths(model)
        recs = [pair_record(model, e, v, cand, fw, pw) for e, v in disputed.items()]
        queue["parts"][name] = {"split": next(k for k, v in split.items() if name in v),
                                "counts": {m: len(p) for m, p in pairs.items()}, "disputed": recs}  # fmt: skip
        print(f"{name}: {len(recs)} disputed of {len(set().union(*pairs.values()))} pairs "
              f"({', '.join(f'{m} {len(p)}' for m, p in pairs.items())})", flush=True)  # fmt: skip
        if not a.no_render:
            for r in recs:
                i, j = r["pair"]
                title = f"{name} ({i}, {j}): kept by {', '.join(r['votes'])}"
                save_figure(pair_image(model, i, j, title), out / name / f"{i}_{j}.png", dpi=80)
        write_json(out / "queue.json", queue)
    n = sum(len(p["disputed"]) for p in queue["parts"].values())
    print(f"{n} disputed pairs on {len(queue['parts'])} parts in {time.perf_counter() - t0:.0f} s -> {out / 'queue.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
