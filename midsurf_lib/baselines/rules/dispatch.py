"""``run``: one entry point for every rule pipeline, chosen by the type of its config."""

from __future__ import annotations

from midsurf_lib.baselines.rules.classical import run_classical
from midsurf_lib.baselines.rules.config import ClassicalConfig, MidSurferConfig, WooConfig
from midsurf_lib.baselines.rules.midsurfer import run_midsurfer
from midsurf_lib.baselines.rules.result import RuleResult
from midsurf_lib.baselines.rules.woo import run_woo
from midsurf_lib.errors import MidSurfError
from midsurf_lib.features.bundle import PairFeatures

__all__ = ["run"]


_RUNNERS = {
    ClassicalConfig: run_classical,
    MidSurferConfig: run_midsurfer,
    WooConfig: run_woo,
}


def run(model, features: PairFeatures, config=None) -> RuleResult:
    """Run the rule-based pipeline that ``config``'s type names (default: classical).

    ``run(model, features, MidSurferConfig(tol=0.1))`` runs the MidSurfer-style
    pipeline; ``ClassicalConfig`` and ``WooConfig`` select the other two.
    """
    config = ClassicalConfig() if config is None else config
    runner = _RUNNERS.get(type(config))
    if runner is None:
        raise MidSurfError(
            f"run: unknown pipeline config {type(config).__name__} (use one of {[c.__name__ for c in _RUNNERS]})"
        )
    return runner(model, features, config)
