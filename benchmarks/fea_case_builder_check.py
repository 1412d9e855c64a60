"""One FEA case-study part with its label groups: the shell from the current builder, from
the builder before junctions were kept inside the solid (2026-12-21), and with lumps.

The case study (``figures/tables/fea_case.md``) was solved before the builder change; this
script re-measures one part's labelled composition the way ``fea.case_study.run_case``
does (P2 solid at ``min(thicknesses)``, ``FEAConfig()``, freq-rel over five modes), so the
effect of the change and of ``--lumps`` can be read beside the stored row::

    .venv/bin/python benchmarks/fea_case_builder_check.py synth_00281      # about 3 minutes
    .venv/bin/python benchmarks/fea_case_builder_check.py --shells 40      # which shells changed

The "old" builder is the current one with the inside test switched off (every point
counts as inside), which is what the builder did before.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent


def _labelled(step: Path):
    from midsurf_lib.brep import load_step
    from midsurf_lib.features import FeatureConfig, compute_features
    from midsurf_lib.shellcheck import groups_for

    model = load_step(step)
    comp, _ = groups_for(model, "file", step.with_suffix(".txt"), None, None, features=compute_features(model, FeatureConfig()))
    return model, comp


def _both_shells(model, comp):
    """The shell from the current builder and from the builder with the inside test off."""
    import midsurf_lib.midsurface.patch as patch
    from midsurf_lib.midsurface import build_midsurface

    inside = patch._Rays.inside
    now = build_midsurface(model, comp)
    patch._Rays.inside = lambda self, pts, tol=0.0: np.ones(len(np.asarray(pts).reshape(-1, 3)), bool)
    try:
        before = build_midsurface(model, comp)
    finally:
        patch._Rays.inside = inside
    return now, before


def compare_shells(steps) -> int:
    changed = 0
    for step in steps:
        model, comp = _labelled(step)
        now, before = _both_shells(model, comp)
        same = np.array_equal(now.triangles, before.triangles) and np.allclose(now.nodes, before.nodes)
        changed += not same
        print(f"{step.stem}: " + ("same" if same else f"changed, area {before.area():.1f} -> {now.area():.1f} mm^2, "
                                                       f"components {before.n_components} -> {now.n_components}"))  # fmt: skip
    print(f"{changed} of {len(steps)} label shells changed")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("part", nargs="?", help="part name in --data (e.g. synth_00281)")
    ap.add_argument("--data", default=str(REPO / "data" / "generated" / "synth2_test"))
    ap.add_argument("--shells", type=int, default=0, help="only build the first N parts' label shells both ways")
    args = ap.parse_args(argv)
    if args.shells:
        return compare_shells(sorted(Path(args.data).glob("*.step"))[: args.shells])
    if not args.part:
        ap.error("give a part or --shells N")
    step = Path(args.data) / f"{args.part}.step"
    if not step.exists():
        print(f"{step}: not found (generate the synthetic test set first)")
        return 1

    from midsurf_lib.fea import FEAConfig, ShellMesh, compare_modes, mixed_modes, shell_modes, solid_modes

    meta = json.loads(step.with_suffix(".json").read_text())
    t = min(meta["thicknesses"])
    model, comp = _labelled(step)
    cfg = FEAConfig()
    solid = solid_modes(step, t, config=cfg)
    print(f"{args.part} ({meta.get('generator')}): {len(comp.groups)} labelled groups; solid {solid.n_dof} DOF (t {t} mm)")
    shells = dict(zip(("current builder", "builder before 2026-12-21"), _both_shells(model, comp)))
    for name, sh in shells.items():
        c = compare_modes(shell_modes(ShellMesh.from_midsurface(sh), config=cfg), solid, n=5)
        print(f"  {name}: area {sh.area():.1f} mm^2, freq-rel {100 * c.freq_rel:.2f} %, "
              f"worst mode {100 * c.rel_errors.max():.2f} %, matching {c.matching}")  # fmt: skip
    current = shells["current builder"]
    for label, walls in (("current builder + lumps", None), ("  and narrow patches lumped (as modal --lumps)", current.group_id)):
        mixed = mixed_modes(ShellMesh.from_midsurface(current), solid.model.mesh, config=cfg, walls=walls)
        c = compare_modes(mixed, solid, n=5)
        share = mixed.mesh_info["lateral_volume_mm3"] / float(model.volume)
        print(f"  {label}: freq-rel {100 * c.freq_rel:.2f} %, worst mode {100 * c.rel_errors.max():.2f} %, "
              f"matching {c.matching}, {mixed.n_dof} DOF, lumps {100 * share:.1f} % of the volume "
              f"({mixed.mesh_info['n_narrow_triangles']} narrow triangles), {mixed.n_rigid} rigid-body modes")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
