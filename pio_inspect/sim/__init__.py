"""Closed-loop simulation of pilot, PCD, rate-limited actuator and vehicle (docs/how-it-works.md section 2).

The loop, in order: target minus pitch; pilot ``Kp g(t) (TL s + 1)/(TI s + 1) exp(-tau s)`` (with
an optional remnant and a Kp multiplier schedule ``g``); PCD ``k |x| sign(W x)``,
``W = (T1 s + 1)/(T2 s + 1)``; the vehicle delay; a first-order actuator whose output rate (and
optionally position) is limited; the vehicle transfer function to pitch rate; integration to pitch.

Entry points: :func:`simulate` (one run), :func:`simulate_batch` (many parameter sets, parallel).
The what-if (without and with correctors) is :mod:`pio_inspect.whatif`; ``whatif``,
``WhatIfResult`` and ``suppression_ratio`` are still reachable from here. See docs/simulation.md
for the verdict's definition.
"""

from __future__ import annotations

from typing import Any

from .kernel import rate_limited_actuator
from .simulate import BatchResult, SimulationResult, simulate, simulate_batch
from .tasks import GainSchedule, Remnant, gain_series, remnant_series, target_series
from .verdict import PIOVerdict, VerdictOptions, verdict_reference

_WHATIF = ("WhatIfResult", "suppression_ratio", "whatif")


def __getattr__(name: str) -> Any:
    """``whatif``, ``WhatIfResult``, ``suppression_ratio`` from :mod:`pio_inspect.whatif` (which
    imports this package: loaded on first use)."""
    if name in _WHATIF:
        from .. import whatif as _w

        return getattr(_w, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "BatchResult",
    "GainSchedule",
    "PIOVerdict",
    "Remnant",
    "SimulationResult",
    "VerdictOptions",
    "gain_series",
    "rate_limited_actuator",
    "remnant_series",
    "simulate",
    "simulate_batch",
    "target_series",
    "verdict_reference",
]
