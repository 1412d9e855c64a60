"""Render every case of the convention gallery with its expected groups, for ``docs/convention.md``.

Writes ``docs/img/convention/NAME.png`` (two opposite octant views, expected groups in
colour, lateral faces grey) and rewrites the gallery table of ``docs/convention.md``
between its ``<!-- gallery -->`` markers. The groups come from each case's probe points
(construction), so the pictures show the convention, not any pairing method.

Usage::

    python benchmarks/render_gallery.py [--out docs/img/convention] [--doc docs/convention.md] [NAME ...]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

START, END = "<!-- gallery -->", "<!-- /gallery -->"


def _table(cases, img_dir: Path, doc: Path) -> str:
    import os

    rel = Path(os.path.relpath(img_dir, doc.parent))
    lines = ["| case | rules | what it shows | expected groups |", "|---|---|---|---|"]
    for c in cases:
        lines.append(f"| `{c.name}` | {', '.join(c.rules)} | {c.note or '-'} | ![{c.name}]({(rel / (c.name + '.png')).as_posix()}) |")
    return "\n".join(lines)


def main(argv=None) -> int:
    import numpy as np

    from midsurf_lib.brep import load_step
    from midsurf_lib.compose import compose
    from midsurf_lib.io import write_text
    from midsurf_lib.realbench.audit import audit_image
    from midsurf_lib.synth.gallery import gallery_cases, reference_groups, write_case_step
    from midsurf_lib.viz.figures import save_figure

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/img/convention")
    ap.add_argument("--doc", default="docs/convention.md")
    ap.add_argument("names", nargs="*")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    cases = [c for c in gallery_cases() if not a.names or c.name in a.names]
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        for c in cases:
            path = Path(tmp) / f"{c.name}.step"
            write_case_step(c, path)
            model = load_step(path)
            rel = [(x, y) for ga, gb in reference_groups(c, model) for x in ga for y in gb]
            comp = compose(np.array(rel, dtype=np.int64).reshape(-1, 2))
            fig = audit_image(model, comp, title=f"{c.name} ({', '.join(c.rules)}): {c.note}")
            print(save_figure(fig, out / f"{c.name}.png", dpi=60), flush=True)
    if not a.names:
        doc = Path(a.doc)
        text = doc.read_text()
        table = f"{START}\n{_table(cases, out, doc)}\n{END}"
        if START in text and END in text:
            text = text[: text.index(START)] + table + text[text.index(END) + len(END) :]
        else:
            text = text.replace("GALLERY_TABLE", table)
        write_text(doc, text)
        print(f"wrote the gallery table of {doc}")
    print(f"{len(cases)} cases in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
