"""The generators' tables: families, kinds and weights of ``synth-2`` and ``synth-4``.

:mod:`midsurf_lib.synth.generate` draws from these (and re-exports them). ``synth-2``'s
tables are those of its published sets and must not change (same seed, same bytes);
``synth-4`` draws the family first and then a kind from the family's own shares.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from midsurf_lib.synth import bent_sheet, blocks, housing, moulded, profiles, revolved, ribbed_panel, sheet_metal, sheet_tray, stepped_plate, tapered
from midsurf_lib.synth.common import KINDS

__all__ = ["FAMILIES", "FAMILY_KINDS", "FAMILY_WEIGHTS", "KIND_PROBS", "GENERATOR_VERSION", "GeneratorSpec", "GENERATORS"]

#: Family name -> module (each has ``sample(rng, kind, small)`` and ``build(params)``).
FAMILIES = {
    "housing": housing,
    "sheet_metal": sheet_metal,
    "ribbed_panel": ribbed_panel,
    "stepped_plate": stepped_plate,
    "tapered": tapered,
    "profiles": profiles,
    "revolved": revolved,
    "blocks": blocks,
}
#: Kinds each family can produce.
FAMILY_KINDS = {
    "housing": KINDS,
    "sheet_metal": KINDS,
    "ribbed_panel": KINDS,
    "stepped_plate": KINDS,
    "tapered": ("variable", "multi-wall"),
    "profiles": KINDS,
    "revolved": KINDS,
    "blocks": KINDS,
}
#: Relative frequency of each family (the large families carry the face-count mean).
FAMILY_WEIGHTS = {
    "housing": 8.0,
    "sheet_metal": 1.2,
    "ribbed_panel": 4.5,
    "stepped_plate": 0.5,
    "tapered": 0.6,
    "profiles": 0.4,
    "revolved": 0.4,
    "blocks": 3.0,
}
#: Kind probabilities (the paper's Table 1: 26.3% constant, 9.0% multi-wall, rest variable).
KIND_PROBS = {"constant": 0.263, "variable": 0.647, "multi-wall": 0.090}
#: Version of the generator recorded in every model's metadata.
GENERATOR_VERSION = "synth-2"


@dataclass(frozen=True)
class GeneratorSpec:
    """What a generator draws: its families, their kinds and weights, and its bounds.

    Attributes
    ----------
    version : str
        Recorded as ``generator_version`` in every model's metadata.
    families : dict
        Family name -> module with ``sample(rng, kind, small)`` and ``build(params)``.
    family_kinds : dict
        Kinds each family can produce.
    family_weights : dict
        Relative frequency of each family.
    family_kind_probs : dict or None
        ``None``: draw the kind first (:data:`KIND_PROBS`), then a family that makes it
        (``synth-2``). Otherwise family first, then a kind from the family's own shares.
    extent_rule : bool
        Filter the labels with the convention's thinness and backing rules.
    mesh_rays : bool
        Cast the ray test on a tessellation refined exactly
        (:class:`~midsurf_lib.synth.meshrays.MeshRays`; same samples, same answers, fast
        on B-spline-heavy parts) instead of OCCT's shape intersector.
    defaults : dict
        :class:`GenerateConfig` fields this generator sets by default (face and relation
        bounds).
    label_rule : str
        Written to every model's metadata.
    """

    version: str
    families: dict
    family_kinds: dict
    family_weights: dict
    family_kind_probs: dict | None = None
    extent_rule: bool = False
    mesh_rays: bool = False
    defaults: dict = field(default_factory=dict)
    label_rule: str = "construction tags + ray test (midsurf_lib.synth.labels)"


#: The generators: ``synth-2`` (byte-identical to its published sets) and ``synth-4``.
GENERATORS = {
    "synth-2": GeneratorSpec(GENERATOR_VERSION, FAMILIES, FAMILY_KINDS, FAMILY_WEIGHTS),
    "synth-4": GeneratorSpec(
        "synth-4",
        {"moulded_shell": moulded, "bent_sheet": bent_sheet, "sheet_tray": sheet_tray},
        {"moulded_shell": KINDS, "bent_sheet": KINDS, "sheet_tray": KINDS},
        {"moulded_shell": 0.5, "bent_sheet": 0.3, "sheet_tray": 0.2},
        family_kind_probs={
            "moulded_shell": {"constant": 0.25, "variable": 0.25, "multi-wall": 0.5},
            "bent_sheet": {"constant": 0.7, "variable": 0.1, "multi-wall": 0.2},
            "sheet_tray": {"constant": 0.7, "variable": 0.1, "multi-wall": 0.2},
        },
        extent_rule=True,
        mesh_rays=True,
        defaults={"min_faces": 20, "max_faces": 300, "small_max_faces": 120, "max_relations": 300},
        label_rule="construction tags + ray test (midsurf_lib.synth.labels) + convention R1 thinness and backing "
                   "(midsurf_lib.synth.wall_extent)",
    ),
}

