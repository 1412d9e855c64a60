"""Build the labelled real-part benchmark (MidSurf format) from the shared real parts.

Inputs
    * the parts: ``SOURCES.tsv`` of each source folder (``../shared/realdata``,
      ``../shared/realdata_more``, ``../shared/realdata_sheet``), which names each file's repository, commit, path and
      licence;
    * the audit file ``AUDIT`` (``data/realbench/audit/audit.json``): per model, the audit
      status, the corrections (relations added or removed by hand, in canonical ids) and
      a note. It is written by people (notebook 01's annotation mode prints the lines to
      paste), never by this module.

Output (one MidSurf folder, ``data/realbench``)
    ``NAME.txt`` (relations = labeller proposal - removed + added), ``NAME.json``
    (category / multi-wall from the labelled thicknesses, plus the provenance: source,
    licence, labeller version and settings, proposal statistics and the audit record),
    ``NAME.step`` as a *relative symbolic link* into the shared folder (the STEP files
    are not copied: several licences are share-alike, and the folder stays small), a
    ``split.json`` by source repository and ``manifest.tsv``. Without the shared folder
    the links dangle, :class:`~midsurf_lib.dataset.Dataset` sees no complete model, and
    the tests that need the parts skip.

Split
    By source repository group (:data:`SPLIT_BY_REPO`, decided before any scorer was
    run on the real parts): a repository never spans two splits. GitHub organisations
    with several repositories of one product line (FrameworkComputer, ploopyco) count
    as one source.
"""

from __future__ import annotations

import csv
import json
import os
import time
from pathlib import Path

import numpy as np

from midsurf_lib.features.labeller import LABELLER_VERSION, LabellerConfig, propose_relations

__all__ = ["SPLIT_BY_REPO", "SOURCE_DIRS", "read_sources", "build_benchmark", "source_group"]

#: Source folders, relative to the repository root.
SOURCE_DIRS = ("../shared/realdata", "../shared/realdata_more", "../shared/realdata_sheet")

#: Source group -> split. Test holds the sheet-metal repository the failures were first
#: seen on (OpenAMR) and enclosure / moulded-shell sources; val the laptop / card
#: sheet metal (Framework) and three small sources; train the five largest printed-part
#: repositories.
SPLIT_BY_REPO = {
    "openAMRobot": "test",
    "mntmn": "test",
    "brickbots": "test",
    "GEIGEIGEIST": "test",
    "tinymovr": "test",
    "ploopyco": "test",
    "aav31": "test",
    "jdbrinton": "test",
    "FrameworkComputer": "val",
    "NVIDIA-AI-IOT": "val",
    "Witty-Wizard": "val",
    "pollen-robotics": "val",
    "stack-chan": "train",
    "sadekbaroudi": "train",
    "isl-org": "train",
    "chirpy2605": "train",
    "TheRobotStudio": "train",
    # ../shared/realdata_sheet (bent sheet metal, plates, enclosures; added 2026-12-21, all train)
    "system76": "train",
    "railcore": "train",
    "open-dynamic-robot-initiative": "train",
    "Shrike-Lab": "train",
    "kiibohd": "train",
    "Toyota": "train",
    "Telecominfraproject": "train",
    "IRNAS": "train",
    "mattdibi": "train",
    "hazels-garage": "train",
    "Bossiskeyboard": "train",
    "efogtech": "train",
    "betrusted-io": "train",
    "tanaes": "train",
    "hrvach": "train",
    "opencomputeproject": "train",
    "foostan": "train",
    "FutureProofHomes": "train",
    "PCrnjak": "train",
}


def source_group(repo: str) -> str:
    """The split unit of a repository: its GitHub owner."""
    return repo.split("/")[0]


def read_sources(root: Path) -> list[dict]:
    """Rows of every ``SOURCES.tsv`` under the source folders, with ``step`` paths."""
    rows = []
    for rel in SOURCE_DIRS:
        folder = (root / rel).resolve()
        tsv = folder / "SOURCES.tsv"
        if not tsv.exists():
            continue
        with tsv.open(newline="") as fh:
            for row in csv.DictReader(fh, delimiter="\t"):
                row = {k: (v or "") for k, v in row.items()}
                row["step"] = folder / row["file"]
                row["folder"] = rel
                rows.append(row)
    return rows


def _audit(out: Path) -> dict:
    """The audit records of the benchmark folder ``out`` (``out/audit/audit.json``)."""
    path = out / "audit" / "audit.json"
    return json.loads(path.read_text()) if path.exists() else {}


def _pairs(lst) -> list[tuple[int, int]]:
    return [tuple(sorted((int(a), int(b)))) for a, b in lst]


def build_benchmark(root, out=None, config: LabellerConfig = LabellerConfig(), names=None, progress=True) -> dict:
    """Label every shared real part and write the benchmark folder (see module docstring).

    Returns a summary ``{name: {...}}`` of what was written.
    """
    from midsurf_lib.brep import load_step
    from midsurf_lib.compose import compose
    from midsurf_lib.dataset import write_relations, write_split
    from midsurf_lib.io import write_text
    from midsurf_lib.errors import MidSurfError

    root = Path(root)
    out = Path(out) if out else root / "data" / "realbench"
    out.mkdir(parents=True, exist_ok=True)
    audit = _audit(out)
    rows = read_sources(root)
    if not rows:
        raise MidSurfError(f"no SOURCES.tsv under {[str(root / d) for d in SOURCE_DIRS]}")
    summary, split, skipped = {}, {"train": [], "val": [], "test": []}, {}
    manifest = ["name\tsplit\tsource_repo\tlicense\tn_faces\trelations\tgroups\tcategory\tgauges_mm\taudit\tstep"]
    for row in rows:
        name = Path(row["file"]).stem
        group = source_group(row["source_repo"])
        if group not in SPLIT_BY_REPO:
            raise MidSurfError(f"{row['source_repo']}: source not assigned to a split (SPLIT_BY_REPO)")
        which = SPLIT_BY_REPO[group]
        split[which].append(name)
        if names is not None and name not in names:
            continue
        t0 = time.perf_counter()
        try:
            model = load_step(row["step"], name=name)
        except MidSurfError as exc:  # recorded in the manifest, not labelled
            skipped[name] = str(exc)
            split[which].remove(name)
            manifest.append("\t".join([name, "skipped", row["source_repo"], row.get("license", ""), "", "", "", "", "", f"not loaded: {exc}", ""]))
            if progress:
                print(f"skip  {name}: {exc}", flush=True)
            continue
        prop = propose_relations(model, config)
        a = _current(audit.get(name, {}))
        removed, added = set(_pairs(a.get("removed", []))), set(_pairs(a.get("added", [])))
        rel = sorted((set(map(tuple, prop.relations.tolist())) - removed) | added)
        for i, j in rel:
            model.check_face_id(i)
            model.check_face_id(j)
        comp = compose(rel)
        if not comp.is_valid:
            raise MidSurfError(f"{name}: labelled relations are not bipartite: {comp.non_bipartite[:3]}")
        tmap = {tuple(e): float(t) for e, t in zip(prop.relations.tolist(), prop.thickness)}
        category, multi = prop.category()
        link = out / f"{name}.step"
        target = os.path.relpath(row["step"], out)
        if link.is_symlink() or link.exists():
            link.unlink()
        link.symlink_to(target)
        write_relations(out / f"{name}.txt", rel)
        meta = {
            "category": category,
            "multi_wall": bool(multi),
            "generator": "real",
            "parameters": {},
            "thicknesses": [round(g, 4) for g in prop.gauges],
            "n_faces": model.n_faces,
            "source": {
                "folder": row["folder"],
                "file": row["file"],
                "repo": row["source_repo"],
                "commit": row.get("source_commit", ""),
                "path": row.get("source_path", ""),
                "license": row.get("license", ""),
                "extraction": row.get("extraction", "byte copy"),
                "kind": row.get("kind", ""),
                "content_hash": model.content_hash,
            },
            "labels": {
                "procedure": "proposed by midsurf_lib.features.labeller, then audited (docs/real_benchmark.md)",
                "labeller": LABELLER_VERSION,
                "labeller_config": config.to_json(),
                "proposed": len(prop.relations),
                "rejected_thick": prop.rejected_thick,
                "dropped_for_bipartite": [list(e) for e in prop.dropped],
                "off_gauge": [list(e) for e in prop.off_gauge],
                "relation_thickness": [round(tmap[tuple(e)], 4) if tuple(e) in tmap else None for e in rel],
            },
            "audit": {
                "status": a.get("status", "unaudited"),
                "labeller": a.get("labeller", ""),
                "by": a.get("by", ""),
                "date": a.get("date", ""),
                "render": a.get("render", ""),
                "added": [list(e) for e in sorted(added)],
                "removed": [list(e) for e in sorted(removed)],
                "note": a.get("note", ""),
            },
        }
        write_text(out / f"{name}.json", json.dumps(meta, indent=1) + "\n")
        summary[name] = {
            "split": which,
            "n_faces": model.n_faces,
            "relations": len(rel),
            "groups": len(comp.groups),
            "gauges": prop.gauges,
            "category": "multi-wall" if multi else category,
            "seconds": time.perf_counter() - t0,
        }
        manifest.append(
            "\t".join(
                [
                    name,
                    which,
                    row["source_repo"],
                    row.get("license", ""),
                    str(model.n_faces),
                    str(len(rel)),
                    str(len(comp.groups)),
                    summary[name]["category"],
                    ",".join(f"{g:.3g}" for g in prop.gauges),
                    meta["audit"]["status"],
                    target,
                ]
            )
        )
        if progress:
            s = summary[name]
            print(
                f"{which:5s} {name:60s} N={s['n_faces']:4d} R={s['relations']:4d} G={s['groups']:3d} "
                f"{s['category']:10s} gauges={[round(g, 2) for g in prop.gauges]} {s['seconds']:.1f}s",
                flush=True,
            )
    if names is None:
        write_split(out, {k: sorted(v) for k, v in split.items()})
        write_text(out / "manifest.tsv", "\n".join(manifest) + "\n")
    return summary


def _current(a: dict) -> dict:
    """An audit entry as it stands for the current labeller: stale if it saw another version."""
    seen = a.get("labeller", "ray-gauge-1")  # audits older than the field looked at ray-gauge-1
    if a and seen != LABELLER_VERSION:
        # An audit looked at another labeller's proposal: it no longer vouches for these labels.
        return {**a, "status": f"stale (audited at {seen})"}
    return a


def apply_audit(root, out=None) -> list[str]:
    """Bring the label files in line with ``audit.json`` without relabelling everything.

    Models whose audit adds or removes relations are labelled again (the labeller is
    deterministic, so this equals a full build for them); for the others only the
    ``audit`` record of ``NAME.json`` and the manifest's audit column are rewritten.
    Returns the names touched.
    """
    from midsurf_lib.io import write_text

    root = Path(root)
    out = Path(out) if out else root / "data" / "realbench"
    audit = _audit(out)
    relabel = sorted(n for n, a in audit.items() if a.get("added") or a.get("removed"))
    if relabel:
        build_benchmark(root, out, names=set(relabel), progress=False)
    audit = {name: _current(a) for name, a in audit.items()}
    for name, a in audit.items():
        path = out / f"{name}.json"
        meta = json.loads(path.read_text())
        meta["audit"].update({k: a.get(k, "") for k in ("status", "labeller", "by", "date", "render", "note")})
        meta["audit"]["added"] = [list(e) for e in sorted(set(_pairs(a.get("added", []))))]
        meta["audit"]["removed"] = [list(e) for e in sorted(set(_pairs(a.get("removed", []))))]
        write_text(path, json.dumps(meta, indent=1) + "\n")
    man = out / "manifest.tsv"
    lines = man.read_text().splitlines()
    head = lines[0].split("\t")
    col = head.index("audit")
    for k in range(1, len(lines)):
        cells = lines[k].split("\t")
        if cells[0] in audit and cells[1] != "skipped":
            cells[col] = audit[cells[0]].get("status", "unaudited")
            if cells[0] in relabel:
                rel = [r for r in (out / f"{cells[0]}.txt").read_text().splitlines() if r.strip()]
                cells[head.index("relations")] = str(len(rel))
            lines[k] = "\t".join(cells)
    write_text(man, "\n".join(lines) + "\n")
    return sorted(audit)


def main(argv=None) -> int:  # pragma: no cover - thin wrapper used by `midsurf data label-real`
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", default=".")
    ap.add_argument("--out", default=None)
    ap.add_argument("--only", nargs="*", default=None)
    ap.add_argument("--apply-audit", action="store_true", help="only apply data/realbench/audit/audit.json")
    a = ap.parse_args(argv)
    if a.apply_audit:
        print(f"audit applied to {len(apply_audit(a.root, a.out))} model(s)")
        return 0
    build_benchmark(a.root, a.out, names=set(a.only) if a.only else None)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
