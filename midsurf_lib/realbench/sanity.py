"""Canonical sanity parts: small thin-walled solids whose correct groups are obvious.

Each :class:`SanityPart` is built with cadquery in a couple of lines and states its
reference groups by *probe points*: a point in the interior of every face of every group
side (``(side_a_points, side_b_points)`` per group). :func:`reference_groups` maps the
probes to canonical face ids of the loaded model, so the expectation does not depend on
OCCT's face order. A scorer passes a part when its composed groups equal these exactly
(group-exact, no non-bipartite component).

The set covers what real parts have and the synthetic generator ``synth-2`` lacked or had
rarely: a plain plate with no feature at all (whose topology cannot tell its thin axis
from its long ones), drilled, countersunk and counterbored holes and slots, sharp and
radiused L / U / Z / hat profiles, a shelled open box, a tube, a ribbed panel and a
chamfered edge. They are the first 21 cases of the convention gallery
(:mod:`midsurf_lib.synth.gallery`, ``docs/convention.md``), which adds edge rounds, slats,
split skins, pads, steps, stubs, bosses and rounded corners; :func:`check_gallery` pairs
any set of cases with any pairing method.

>>> [p.name for p in sanity_parts()][:3]
['plain_plate', 'plain_plate_t1', 'plain_plate_t3']
"""

from __future__ import annotations

from midsurf_lib.synth.gallery import SANITY_NAMES, GalleryCase, gallery_case, gallery_cases, reference_groups, write_case_step
from midsurf_lib.synth.probes import bend_probes, leg_probes, open_profile, probe_faces

__all__ = [
    "SanityPart",
    "bend_probes",
    "check_gallery",
    "check_scorer",
    "leg_probes",
    "open_profile",
    "probe_faces",
    "reference_groups",
    "sanity_parts",
    "write_sanity_step",
]

#: A sanity part is a case of the convention gallery (:mod:`midsurf_lib.synth.gallery`).
SanityPart = GalleryCase
#: Build a case and write its STEP file.
write_sanity_step = write_case_step


def sanity_parts() -> list[GalleryCase]:
    """The 21 canonical sanity parts, in a fixed order (a subset of the gallery)."""
    return [gallery_case(n) for n in SANITY_NAMES]


def check_gallery(pair, cases=None, verbose: bool = True) -> dict:
    """Pair every case with ``pair(model) -> composition``; ``{name: passed}`` (group-exact).

    ``cases`` defaults to the whole convention gallery.
    """
    import tempfile
    from pathlib import Path

    from midsurf_lib.brep import load_step

    out = {}
    cases = gallery_cases() if cases is None else cases
    with tempfile.TemporaryDirectory() as tmp:
        for case in cases:
            path = Path(tmp) / f"{case.name}.step"
            write_case_step(case, path)
            model = load_step(path)
            ref = reference_groups(case, model)
            comp = pair(model)
            out[case.name] = comp.is_valid and comp.groups == ref
            if verbose:
                print(f"{case.name:24s} {'pass' if out[case.name] else 'FAIL'}  groups {len(comp.groups)} of {len(ref)}")
    if verbose:
        print(f"{sum(out.values())} of {len(out)} cases paired exactly")
    return out


def check_scorer(checkpoint=None, verbose: bool = True, cases=None) -> dict:
    """Pair every sanity part (or ``cases``) with a checkpoint; ``{name: passed}`` (group-exact)."""
    from midsurf_lib.pipeline import load_scorer, pair_model

    scorer = load_scorer(checkpoint)
    return check_gallery(lambda model: pair_model(model, scorer).composition, sanity_parts() if cases is None else cases, verbose)


if __name__ == "__main__":  # python -m midsurf_lib.realbench.sanity [CHECKPOINT]
    import argparse
    import sys

    ap = argparse.ArgumentParser(description="Pair every canonical sanity part with a scorer checkpoint; exit 1 unless all pair exactly.")
    ap.add_argument("checkpoint", nargs="?", default=None, help="scorer checkpoint (default: the shipped one)")
    ap.add_argument("--gallery", action="store_true", help="every case of the convention gallery, not only the 21 sanity parts")
    args = ap.parse_args()
    result = check_scorer(args.checkpoint, cases=gallery_cases() if args.gallery else None)
    sys.exit(0 if all(result.values()) else 1)
