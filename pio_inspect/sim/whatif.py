"""What-if: the same pilot and task with and without the PCD, and how much the PCD suppresses."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from parsers.record import FloatArray

from ..config import ModelConfig
from .simulate import SimulationResult, simulate
from .tasks import GainSchedule, Remnant
from .verdict import VerdictOptions

__all__ = ["WhatIfResult", "suppression_ratio", "whatif"]


@dataclass(frozen=True)
class WhatIfResult:
    """The two runs of a what-if.

    Attributes
    ----------
    without_pcd
        The loop without the PCD.
    with_pcd
        The loop with the configured PCD, or None when the configuration has none.
    suppression_ratio
        ``with_pcd.verdict.amplitude_deg / without_pcd.verdict.amplitude_deg`` (below 1: the PCD
        reduces the final oscillation), or None without a PCD or when the run without the PCD
        has no oscillation at all; see :func:`suppression_ratio` for diverged runs. [-]
    """

    without_pcd: SimulationResult
    with_pcd: SimulationResult | None
    suppression_ratio: float | None

    def to_dict(self) -> dict[str, Any]:
        """The ``whatif --json`` document (docs/json.md)."""
        return {
            "without_pcd": self.without_pcd.verdict.to_dict(),
            "with_pcd": None if self.with_pcd is None else self.with_pcd.verdict.to_dict(),
            "suppression_ratio": self.suppression_ratio,
        }


def suppression_ratio(without: SimulationResult, with_: SimulationResult | None) -> float | None:
    """Final-window amplitude with the PCD over that without it.

    None without a PCD run, when the run without the PCD has no oscillation, or when both runs
    diverged; 0 when only the run without the PCD diverged.
    """
    if with_ is None:
        return None
    a0 = without.verdict.amplitude_deg
    a1 = with_.verdict.amplitude_deg
    if a0 == 0.0:
        return None
    if not math.isfinite(a0):
        return 0.0 if math.isfinite(a1) else None
    return a1 / a0


def whatif(
    config: ModelConfig,
    *,
    dt_s: float = 0.001,
    duration_s: float | None = None,
    target_rad: FloatArray | None = None,
    remnant: Remnant | None = None,
    gain_schedule: GainSchedule | None = None,
    verdict_options: VerdictOptions | None = None,
) -> WhatIfResult:
    """Simulate ``config`` without and (when it has a PCD) with the PCD, on the same inputs.

    The options are those of :func:`simulate`.
    """
    common: dict[str, Any] = {
        "dt_s": dt_s,
        "duration_s": duration_s,
        "target_rad": target_rad,
        "remnant": remnant,
        "gain_schedule": gain_schedule,
        "verdict_options": verdict_options,
    }
    without = simulate(config, use_pcd=False, **common)
    with_ = simulate(config, use_pcd=True, **common) if config.pcd is not None else None
    return WhatIfResult(without, with_, suppression_ratio(without, with_))
