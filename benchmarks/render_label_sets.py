"""Render the groups of the same parts under two (or more) label folders side by side.

Used for the label-convention figures (generator labels against the ``ray-gauge-2``
labeller on synthetic parts). Each column is one MidSurf folder, each row one part; the
groups come from the folder's ``NAME.txt`` composed with Algorithm 1. With ``--diff`` and
two folders the columns are the relations both have, those only the second has and
those only the first has (grey: faces in no relation of that column).

Usage::

    python benchmarks/render_label_sets.py --dirs "generator=data/generated/synth2_test" \\
        "ray-gauge-2=data/generated/synth2_test_rg2" --names synth_00004 synth_00010 \\
        --out figures/label_convention/synth_parts.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def main(argv=None) -> int:
    from midsurf_lib.compose import compose
    from midsurf_lib.dataset import Dataset
    from midsurf_lib.io import check_output_file, write_with
    from midsurf_lib.viz.figures import grouping_panel
    from midsurf_lib.viz.scene import render_image

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dirs", nargs="+", required=True, metavar="LABEL=DIR")
    ap.add_argument("--names", nargs="+", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--diff", action="store_true", help="two folders: common / only second / only first")
    a = ap.parse_args(argv)
    check_output_file(a.out)
    dirs = [d.split("=", 1) for d in a.dirs]
    images, titles = [], []
    for name in a.names:
        samples = [(label, Dataset(root).sample(name)) for label, root in dirs]
        model = samples[0][1].load_model()
        rels = [(label, {tuple(sorted(map(int, r))) for r in s.relations}) for label, s in samples]
        if a.diff:
            (la, ra), (lb, rb) = rels[:2]
            rels = [("both", ra & rb), (f"{lb} only", rb - ra), (f"{la} only", ra - rb)]
        for label, rel in rels:
            comp = compose(np.array(sorted(rel), dtype=np.int64).reshape(-1, 2))
            images.append(render_image(model, comp, window_size=(640, 480)))
            titles.append(f"{name}\n{label}: {len(rel)} relations")
    fig = grouping_panel(images, titles=titles, ncols=3 if a.diff else len(dirs), title="same parts, two label conventions")
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    write_with(a.out, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
