"""``SuiteConfig``: what one run of the comparison suite uses (every field is a command-line option)."""

from __future__ import annotations

from dataclasses import dataclass

from midsurf_lib.errors import MidSurfError
from midsurf_lib.paths import DEFAULT_CACHE, REALDATA_DIR

__all__ = ["SuiteConfig"]


@dataclass(frozen=True)
class SuiteConfig:
    """What one suite run uses (every field is on the command line)."""

    data: str = "data/generated/midsurf_synth"
    cache: str = DEFAULT_CACHE
    out: str = "runs/experiments"
    figures: str = "figures"
    epochs: int = 100
    ablation_epochs: int | None = None
    baseline_epochs: int | None = None
    xgb_rounds: int = 300
    threads: int | None = None
    max_models: int | None = None
    realdata: str | None = str(REALDATA_DIR)
    stages: tuple = ("midsurfnet", "rules", "learned", "ablations", "realdata", "fea")
    #: Table 4 rows to train in this call (names or slugs, e.g. ``global_fusion``); None: all.
    #: Two calls with disjoint rows can share the work on two cores.
    ablation_rows: tuple | None = None
    #: Train at most this many more MidSurfNet epochs in this call (0: only evaluate what
    #: is trained). The stage is then recorded as partial, and a later call continues its
    #: training from ``midsurfnet/train/resume.pt``. None: train to ``epochs``.
    max_epochs: int | None = None

    def __post_init__(self):
        if self.max_epochs is not None and self.max_epochs < 0:
            raise MidSurfError(f"SuiteConfig: max_epochs must be >= 0, got {self.max_epochs}")

    @property
    def ablation_epochs_(self) -> int:
        return self.ablation_epochs or self.epochs

    @property
    def baseline_epochs_(self) -> int:
        return self.baseline_epochs or self.epochs
