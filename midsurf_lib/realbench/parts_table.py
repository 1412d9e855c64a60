"""Per-part table of the shared real parts, scored against their benchmark labels.

For every STEP file of a folder (by default ``../shared/realdata``, the 20 sheet-metal
parts and covers), each scorer and the MidSurfer- and Woo-style rule pipelines pair the
part; a cell gives ``groups / pair F1 / exact`` against the labels of the same part in
the real benchmark (``data/realbench``: same file content, so the same face ids), and
the seconds of load + features + method. A part without labels, or whose labelled file
differs from this one, shows its groups only. The table replaces the unlabelled
"qualitative" real-part table of the experiment suite; both build their rows with
:func:`midsurf_lib.experiments.real_parts.part_rows`.

Usage::

    python -m midsurf_lib.realbench.parts_table [--realdata DIR] [--scorer LABEL=CHECKPOINT ...]
        [--out figures/tables/realdata_qualitative]

With no ``--scorer``, the shipped default and the real-part variant are scored.
"""

from __future__ import annotations

import argparse
import dataclasses
import shlex
import sys
from pathlib import Path

from midsurf_lib.experiments.real_parts import caption, part_rows

__all__ = ["main", "part_rows"]


def main(argv=None) -> int:
    from midsurf_lib.dataset import Dataset
    from midsurf_lib.experiments.tables import write_rows
    from midsurf_lib.paths import REALDATA_DIR, REPO
    from midsurf_lib.pipeline import DEFAULT_CHECKPOINT, REAL_CHECKPOINT, load_scorer

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--realdata", default=str(REALDATA_DIR))
    ap.add_argument("--bench", default=str(REPO / "data" / "realbench"))
    ap.add_argument("--scorer", action="append", default=[], metavar="LABEL=CHECKPOINT")
    ap.add_argument("--out", default=str(REPO / "figures" / "tables" / "realdata_qualitative"))
    a = ap.parse_args(argv)
    if not Path(a.realdata).is_dir():
        print(f"{a.realdata}: no such folder of real parts", file=sys.stderr)
        return 1
    specs = a.scorer or [f"MidSurfNet shipped={DEFAULT_CHECKPOINT}", f"midsurfnet_real={REAL_CHECKPOINT}"]
    scorers = []
    for spec in specs:
        label, _, path = spec.partition("=")
        scorers.append(dataclasses.replace(load_scorer(path or None), name=label))
    bench = Dataset(a.bench) if Path(a.bench, "split.json").exists() else None
    rows = part_rows(a.realdata, scorers, bench)
    args = " ".join(shlex.quote(x) for x in (argv if argv is not None else sys.argv[1:]))
    command = f"python -m midsurf_lib.realbench.parts_table {args}".rstrip()
    write_rows(Path(a.out), rows, caption(command))
    print(f"wrote {a.out}.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
