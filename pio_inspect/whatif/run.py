"""The what-if of a model configuration (``whatif CONFIG``): the loop without and with correctors."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from parsers.record import FloatArray

from ..config import ModelConfig
from ..loop.compensator import Compensator
from ..sim.simulate import simulate
from ..sim.tasks import GainSchedule, Remnant
from ..sim.verdict import VerdictOptions
from .correctors import Corrector
from .result import CompensatorRun, WhatIfResult, choose_best, suppression_ratio, tracking_error_ratio

__all__ = ["whatif"]


def whatif(
    config: ModelConfig,
    *,
    compensators: Sequence[Compensator | Corrector] | None = None,
    notes: Sequence[str] = (),
    dt_s: float = 0.001,
    duration_s: float | None = None,
    target_rad: FloatArray | None = None,
    remnant: Remnant | None = None,
    gain_schedule: GainSchedule | None = None,
    verdict_options: VerdictOptions | None = None,
) -> WhatIfResult:
    """Simulate ``config`` without a corrector and with each of ``compensators``, on the same inputs.

    ``compensators`` None: the configuration's PCD where it has one (else none); a
    :class:`~pio_inspect.whatif.correctors.Corrector` brings its what-if name and note. Amplitudes and
    frequencies are the simulator verdict's (final window); the tracking error ratio is over the
    whole run. The other options are those of :func:`pio_inspect.sim.simulate`.
    """
    comps = list(compensators) if compensators is not None else ([config.pcd] if config.pcd else [])
    common: dict[str, Any] = {
        "dt_s": dt_s,
        "duration_s": duration_s,
        "target_rad": target_rad,
        "remnant": remnant,
        "gain_schedule": gain_schedule,
        "verdict_options": verdict_options,
    }
    without = simulate(config, use_pcd=False, **common)
    a0 = without.verdict.amplitude_deg
    runs = []
    for item in comps:
        c = item.compensator if isinstance(item, Corrector) else item
        r = simulate(config, compensator=c, **common)
        a1 = r.verdict.amplitude_deg
        runs.append(
            CompensatorRun(
                compensator=c,
                run=r,
                amplitude_deg=a1,
                frequency_rad_s=r.verdict.frequency_rad_s,
                suppression_ratio=suppression_ratio(a0, a1),
                tracking_error_ratio=tracking_error_ratio(without, r, None),
                note=item.note if isinstance(item, Corrector) else "",
                entry=item.name if isinstance(item, Corrector) else "",
            )
        )
    best, why = choose_best(tuple(runs), bool(without.verdict.pio))
    return WhatIfResult(
        without_pcd=without,
        runs=tuple(runs),
        baseline_amplitude_deg=a0,
        baseline_frequency_rad_s=without.verdict.frequency_rad_s,
        best=best,
        best_reason=why,
        notes=tuple(notes),
    )
