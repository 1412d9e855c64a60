"""Wall thicknesses of a part from the histogram of opposing-face distances (``midsurf info``)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["ThicknessSummary", "wall_thickness", "print_thickness"]


@dataclass(frozen=True)
class ThicknessSummary:
    """Wall thicknesses of a part, from the histogram of opposing-face distances.

    Attributes
    ----------
    modes : tuple of (thickness [mm], weight)
        Dominant thicknesses, strongest first; weight = fraction of the opposing area.
    bin_edges, histogram : float arrays
        Area-weighted histogram of candidate pair distances (log-spaced bins).
    """

    modes: tuple
    bin_edges: np.ndarray
    histogram: np.ndarray

    @property
    def dominant(self) -> float | None:
        return self.modes[0][0] if self.modes else None

    @property
    def thinnest(self) -> float | None:
        return min(t for t, _ in self.modes) if self.modes else None

    def text_histogram(self, width: int = 40, max_rows: int = 16) -> str:
        """A terminal histogram: one line per non-empty bin (merged to ``max_rows``)."""
        h, e = np.asarray(self.histogram, float), np.asarray(self.bin_edges, float)
        if h.size == 0 or h.sum() <= 0:
            return "  (no opposing face pairs: no wall thickness found)"
        nz = np.flatnonzero(h > 0)
        lo, hi = nz[0], nz[-1] + 1
        h, e = h[lo:hi], e[lo : hi + 1]
        if len(h) > max_rows:
            k = math.ceil(len(h) / max_rows)
            n = math.ceil(len(h) / k)
            h = np.array([h[i * k : (i + 1) * k].sum() for i in range(n)])
            e = np.array([e[min(i * k, len(e) - 1)] for i in range(n)] + [e[-1]])
        frac = h / h.sum()
        top = frac.max()
        lines = []
        for a, b, f in zip(e[:-1], e[1:], frac):
            bar = "#" * int(round(width * f / top)) if f > 0 else ""
            lines.append(f"  {a:8.3f} - {b:8.3f} mm | {bar:<{width}s} {100 * f:5.1f} %")
        return "\n".join(lines)


def wall_thickness(model, features=None) -> ThicknessSummary:
    """Dominant wall thickness(es) of a model (the rule baselines' thickness detection).

    Candidate pairs are opposing, non-adjacent faces that overlap in projection; their
    distances are binned on a log scale weighted by the overlapping area, and the modes
    of the histogram are the wall thicknesses
    (:func:`midsurf_lib.baselines.rules.detect_thickness`).
    """
    from midsurf_lib.baselines.rules import detect_thickness

    if features is None:
        from midsurf_lib.features import FeatureConfig, compute_features

        features = compute_features(model, FeatureConfig())
    tm = detect_thickness(model, features)
    modes = tuple((float(v), float(w)) for v, w in zip(tm.values, tm.weights))
    return ThicknessSummary(modes, np.asarray(tm.bin_edges, float), np.asarray(tm.histogram, float))


def print_thickness(model, file=None) -> ThicknessSummary:
    """Print the dominant wall thickness(es) and the thickness histogram (``midsurf info``)."""
    import sys

    file = file or sys.stdout
    ts = wall_thickness(model)
    if ts.modes:
        modes = ", ".join(f"{t:.4g} mm ({100 * w:.0f} % of the opposing area)" for t, w in ts.modes)
        print(f"  wall thickness: dominant {ts.dominant:.4g} mm; modes {modes}", file=file)
    else:
        print("  wall thickness: none found (no opposing, overlapping face pairs)", file=file)
    print("  thickness histogram (area-weighted distances of opposing face pairs):", file=file)
    print(ts.text_histogram(), file=file)
    return ts
