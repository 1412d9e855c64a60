"""Synthetic thin-walled parts with construction labels (the kit's MidSurf benchmark).

One module per part family (:mod:`housing`, :mod:`sheet_metal`, :mod:`ribbed_panel`,
:mod:`stepped_plate`, :mod:`tapered`, :mod:`profiles`, :mod:`revolved`, :mod:`blocks`),
:mod:`labels` (face tags, OCCT-history propagation, ray test), :mod:`generate` (dataset
generation, dedup, stratified split), :mod:`audit` (invariants and renders) and
:mod:`cli` (``midsurf data generate`` / ``midsurf data audit``).
"""

from midsurf_lib.synth.generate import FAMILIES, GenerateConfig, build_model, make_samples
from midsurf_lib.synth.generate import generate as generate_dataset
from midsurf_lib.synth.ribbed_panel import make_large_part

# ``midsurf_lib.synth.generate`` stays the module; the function is ``generate_dataset``.
__all__ = ["FAMILIES", "GenerateConfig", "build_model", "generate_dataset", "make_samples", "make_large_part"]
