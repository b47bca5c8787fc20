"""The what-if's result: a baseline run and one run per compensator, and the one to recommend.

Every compensator's run carries its replayed amplitude and frequency (measured as the detector
measures episodes where an episode was re-flown, else the simulator verdict's final-window
figures), its ``suppression_ratio`` (amplitude with it over amplitude without it) and its
``tracking_error_ratio`` (root-mean-square tracking error with it over that without it, outside
the episode: the price of the cure).

``best`` (:func:`choose_best`): among the runs that did not diverge and whose tracking error ratio
is at most :data:`TRACKING_COST_LIMIT` (1.25: a quarter more tracking error at most), the one with
the lowest suppression ratio, provided it is below 1 (it reduces the oscillation at all); ties
(within 2%) go to the lower tracking cost. None where no corrector qualifies, or where the loop
without a corrector has no PIO, with the reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..loop.compensator import Compensator
from ..sim.simulate import SimulationResult

__all__ = [
    "TRACKING_COST_LIMIT",
    "CompensatorRun",
    "WhatIfResult",
    "choose_best",
    "rms_error",
    "suppression_ratio",
    "tracking_error_ratio",
]

#: Largest tracking error ratio a recommended corrector may cost. [-]
TRACKING_COST_LIMIT = 1.25
#: Suppression ratios within this share count as a tie (the cheaper one is recommended). [-]
_TIE = 0.02


def suppression_ratio(amplitude_without_deg: float, amplitude_with_deg: float) -> float | None:
    """Amplitude with the corrector over that without it.

    None when the run without it has no oscillation (0) or both diverged (both infinite) or a
    figure is missing (NaN); 0 when only the run without it diverged; infinite when only the run
    with it diverged.
    """
    a0, a1 = amplitude_without_deg, amplitude_with_deg
    if math.isnan(a0) or math.isnan(a1) or a0 == 0.0:
        return None
    if math.isinf(a0):
        return 0.0 if math.isfinite(a1) else None
    return a1 / a0


def rms_error(run: SimulationResult, span_s: tuple[float, float] | None) -> float:
    """Root-mean-square tracking error over ``span_s`` of the run (the whole run for None);
    infinite where the run diverged inside it. [rad]"""
    t = run.time_s
    sel = np.ones(t.size, dtype=bool) if span_s is None else (t >= span_s[0]) & (t < span_s[1])
    e = run.error_rad[sel]
    if e.size == 0:
        return math.nan
    if not np.all(np.isfinite(e)):
        return math.inf
    return float(np.sqrt(np.mean(e * e)))


def tracking_error_ratio(
    without: SimulationResult, with_: SimulationResult, span_s: tuple[float, float] | None
) -> float | None:
    """:func:`rms_error` with the corrector over that without it (None where undefined)."""
    a, b = rms_error(without, span_s), rms_error(with_, span_s)
    if not (math.isfinite(a) and a > 0) or math.isnan(b):
        return None
    return b / a


@dataclass(frozen=True)
class CompensatorRun:
    """One compensator's run of the what-if.

    Attributes
    ----------
    compensator
        The corrector replayed.
    run
        Its simulation (its verdict decides ``pio``).
    amplitude_deg, frequency_rad_s
        The replayed oscillation (infinite amplitude for a diverged run). [deg], [rad/s]
    suppression_ratio
        ``amplitude_deg`` over the baseline's (:func:`suppression_ratio`). [-]
    tracking_error_ratio
        Its tracking error over the baseline's, outside the episode. [-]
    note
        How it was set up (``"T1, T2 from eq. 5 for the identified loop"``, ...).
    entry
        The what-if's name for it (``"pcd_optimised"`` for a PCD found by eq. 5); "" for the
        compensator's own name.
    """

    compensator: Compensator
    run: SimulationResult
    amplitude_deg: float
    frequency_rad_s: float
    suppression_ratio: float | None
    tracking_error_ratio: float | None
    note: str = ""
    entry: str = ""

    @property
    def name(self) -> str:
        return self.entry or self.compensator.name

    @property
    def pio(self) -> bool:
        return bool(self.run.verdict.pio)

    @property
    def diverged(self) -> bool:
        return bool(self.run.verdict.diverged)

    def to_dict(self) -> dict[str, Any]:
        """One entry of the JSON's ``compensators``."""
        v = self.run.verdict
        return {
            "name": self.name,
            "label": self.compensator.label,
            "params": self.compensator.params(),
            "pio": self.pio,
            "amplitude_deg": self.amplitude_deg,
            "frequency_rad_s": self.frequency_rad_s,
            "suppression_ratio": self.suppression_ratio,
            "tracking_error_ratio": self.tracking_error_ratio,
            "diverged": self.diverged,
            "growth_ratio": v.growth_ratio,
            "rate_saturated_fraction": v.rate_saturated_fraction,
            "note": self.note,
        }


def choose_best(runs: tuple[CompensatorRun, ...], baseline_pio: bool = True) -> tuple[str | None, str]:
    """The corrector to recommend and why (module docstring); none where the loop without a
    corrector has no PIO (``baseline_pio`` False): there is nothing to correct."""
    if not runs:
        return None, "no corrector was replayed."
    if not baseline_pio:
        return None, "the loop without a corrector has no PIO: there is nothing to correct."
    ok = [
        r
        for r in runs
        if not r.diverged
        and r.suppression_ratio is not None
        and math.isfinite(r.suppression_ratio)
        and r.tracking_error_ratio is not None
        and r.tracking_error_ratio <= TRACKING_COST_LIMIT
    ]
    if not ok:
        return None, (
            f"none of them reduces the oscillation without diverging or raising the tracking "
            f"error by more than {100 * (TRACKING_COST_LIMIT - 1):.0f}%."
        )
    lowest = min(r.suppression_ratio for r in ok if r.suppression_ratio is not None)
    if lowest >= 1.0:
        return None, (
            "none of them reduces the replayed oscillation (every suppression ratio is 1 or more)."
        )
    tied = [
        r
        for r in ok
        if r.suppression_ratio is not None and r.suppression_ratio <= lowest * (1 + _TIE) + 1e-12
    ]
    best = min(tied, key=lambda r: r.tracking_error_ratio or 0.0)
    what = "prevents the PIO" if not best.pio else "reduces the oscillation most"
    return best.name, (
        f"{best.name} {what} (suppression ratio {best.suppression_ratio:.2f}) at a tracking "
        f"error ratio of {best.tracking_error_ratio:.2f}, within the {TRACKING_COST_LIMIT:g} "
        "allowed; the rule: the lowest suppression ratio among the correctors that do not diverge "
        f"and cost at most {TRACKING_COST_LIMIT:g} times the tracking error."
    )


@dataclass(frozen=True)
class WhatIfResult:
    """The what-if: the loop without a corrector and with each corrector, on the same inputs.

    Attributes
    ----------
    without_pcd
        The baseline run, without any corrector (the name is the JSON's).
    runs
        One run per corrector, in the order asked for.
    baseline_amplitude_deg, baseline_frequency_rad_s
        The baseline's oscillation, measured as the runs' are. [deg], [rad/s]
    best
        The corrector to recommend (:func:`choose_best`), or None.
    best_reason
        Why (or why none).
    """

    without_pcd: SimulationResult
    runs: tuple[CompensatorRun, ...] = ()
    baseline_amplitude_deg: float = math.nan
    baseline_frequency_rad_s: float = math.nan
    best: str | None = None
    best_reason: str = ""
    notes: tuple[str, ...] = field(default=())

    def run_of(self, name: str) -> CompensatorRun | None:
        """The run of the corrector called ``name``, or None."""
        return next((r for r in self.runs if r.name == name), None)

    @property
    def pcd_run(self) -> CompensatorRun | None:
        """The paper's PCD's run (the ``pcd`` entry), or None."""
        return self.run_of("pcd")

    @property
    def with_pcd(self) -> SimulationResult | None:
        """The run with the PCD (the ``pcd`` entry), or None."""
        r = self.pcd_run
        return None if r is None else r.run

    @property
    def suppression_ratio(self) -> float | None:
        """The ``pcd`` entry's suppression ratio, or None."""
        r = self.pcd_run
        return None if r is None else r.suppression_ratio

    def to_dict(self) -> dict[str, Any]:
        """``without_pcd``, ``with_pcd``, ``suppression_ratio`` (the ``pcd`` entry's numbers),
        ``compensators`` and ``best``."""
        w = self.with_pcd
        return {
            "run": True,
            "reason": None,
            "without_pcd": self.without_pcd.verdict.to_dict(),
            "with_pcd": None if w is None else w.verdict.to_dict(),
            "suppression_ratio": self.suppression_ratio,
            "baseline": {
                "amplitude_deg": self.baseline_amplitude_deg,
                "frequency_rad_s": self.baseline_frequency_rad_s,
                "pio": bool(self.without_pcd.verdict.pio),
            },
            "compensators": [r.to_dict() for r in self.runs],
            "best": self.best,
            "best_reason": self.best_reason,
        }
