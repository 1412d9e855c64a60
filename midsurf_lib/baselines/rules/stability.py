"""The grouping-stability study: how many distinct groupings a rule pipeline returns over orders and thresholds."""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields, replace

from midsurf_lib.baselines.rules.config import ClassicalConfig, WooConfig
from midsurf_lib.baselines.rules.dispatch import _RUNNERS, run
from midsurf_lib.baselines.rules.result import canonical_groups
from midsurf_lib.baselines.rules.woo import run_woo
from midsurf_lib.compose import Composition
from midsurf_lib.errors import MidSurfError
from midsurf_lib.features.bundle import PairFeatures

__all__ = ["GroupingOutcome", "grouping_outcomes", "threshold_grid"]


@dataclass(frozen=True)
class GroupingOutcome:
    """One distinct grouping found by :func:`grouping_outcomes`.

    Attributes
    ----------
    groups : tuple
        Canonical grouping (see :func:`canonical_groups`); empty for failed runs.
    count : int
        How many (setting, order) runs gave it.
    failed : bool
        The runs failed (Woo-style splitter); ``groups`` is then empty.
    runs : tuple of (str, str, dict)
        ``(pipeline, order, settings)`` of every run that gave it; ``settings`` holds the
        config fields that differ from the pipeline's defaults.
    """

    groups: tuple
    count: int
    failed: bool
    runs: tuple

    def composition(self) -> Composition:
        return Composition(groups=self.groups, non_bipartite=())


def _settings(cfg) -> dict:
    default = type(cfg)()
    return {
        f.name: getattr(cfg, f.name)
        for f in fields(cfg)
        if f.name not in ("order", "seed")
        and getattr(cfg, f.name) != getattr(default, f.name)
    }


def threshold_grid(**values) -> list[ClassicalConfig]:
    """Classical configs over the product of the given field values.

    >>> [ (c.t_wall, c.tau_o) for c in threshold_grid(t_wall=(2.5, 4.0), tau_o=(0.5,)) ]
    [(2.5, 0.5), (4.0, 0.5)]
    """
    names = sorted(values)
    known = {f.name for f in fields(ClassicalConfig)}
    for n in names:
        if n not in known:
            raise MidSurfError(f"threshold_grid: ClassicalConfig has no field {n!r}")
    return [
        ClassicalConfig(**dict(zip(names, combo)))
        for combo in itertools.product(*(tuple(values[n]) for n in names))
    ]


def grouping_outcomes(
    model,
    features: PairFeatures,
    orders: Sequence[str] = (
        "distance",
        "id",
        "reverse-id",
        "overlap",
        "random:0",
        "random:1",
        "random:2",
    ),
    threshold_grid: Sequence | None = None,
) -> list[GroupingOutcome]:
    """Distinct groupings a rule-based pipeline gives one part over orders and settings.

    Parameters
    ----------
    model : Model
    features : PairFeatures
    orders : sequence of str
        Processing orders (see :func:`pair_order`).
    threshold_grid : sequence of configs or dicts, optional
        Pipeline settings: :class:`ClassicalConfig`, :class:`MidSurferConfig` or
        :class:`WooConfig` instances, or dicts of :class:`ClassicalConfig` overrides.
        Default: ``[ClassicalConfig()]``.

    Returns
    -------
    list of GroupingOutcome
        Sorted by decreasing count, then by grouping (deterministic).
    """
    grid = [ClassicalConfig()] if threshold_grid is None else list(threshold_grid)
    if not grid or not orders:
        raise MidSurfError(
            "grouping_outcomes: needs at least one order and one setting"
        )
    tally: dict = {}
    woo_cache: dict = {}  # the split and cell pairing do not depend on the order
    for cfg in grid:
        if isinstance(cfg, Mapping):
            cfg = ClassicalConfig(**cfg)
        if type(cfg) not in _RUNNERS:
            raise MidSurfError(f"grouping_outcomes: unknown setting {cfg!r}")
        for order in orders:
            if isinstance(cfg, WooConfig):
                r = run_woo(
                    model, features, replace(cfg, order=order), _cache=woo_cache
                )
            else:
                r = run(model, features, replace(cfg, order=order))
            key = (r.failed, canonical_groups(r.groups))
            tally.setdefault(key, []).append((r.pipeline, order, _settings(cfg)))
    out = [
        GroupingOutcome(groups=g, count=len(runs), failed=f, runs=tuple(runs))
        for (f, g), runs in tally.items()
    ]
    out.sort(key=lambda o: (-o.count, o.failed, o.groups))
    return out
