"""The Smith-Geddes criterion: the phase of pitch attitude to stick at the pilot's crossover.

Smith and Geddes predict the frequency at which a pilot closes a pitch-tracking loop from the shape
of the vehicle's own response, ``omega_c = a + b S`` [rad/s], where ``S`` is the average slope of
``|theta/stick|`` in dB per octave over a fixed range (1 to 6 rad/s), fitted by least squares on a
logarithmic frequency axis. The judged figures are:

* the phase of ``theta/stick`` at ``omega_c`` (on the branch whose low-frequency phase lies in
  (-360, 0] deg): below a stated limit (-180 deg) an attitude PIO is predicted, and Level lines at
  higher phases grade the response;
* the phase parameter ``arg(nz/stick)(omega_c) - 14.3 omega_c`` [deg], with ``nz`` the normal
  acceleration; it chooses the branch of the Level lines and, below -180 deg, predicts a PIO of the
  normal-acceleration kind. It needs ``nz``: for a short-period vehicle with a stated airspeed it
  comes from :mod:`.short_period` (at the centre of gravity; the criterion wants the pilot's
  station, which differs by the pitch acceleration's lever arm), otherwise it is not given and the
  Level is stated only where both branches agree.

The stick here is the log's or model's stick command; the criterion's original input is stick force,
which differs by the feel system's gain and lag (none is modelled).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..freq.loop import FrequencyFunction
from .levels import LevelsTable, smith_geddes_levels
from .pio_levels import SmithGeddesLevels

__all__ = ["SmithGeddesResult", "smith_geddes_criterion"]


@dataclass(frozen=True)
class SmithGeddesResult:
    """The Smith-Geddes criterion of one response.

    Attributes
    ----------
    gain_slope_db_oct
        ``S``. [dB/octave]
    criterion_frequency_rad_s
        ``omega_c``. [rad/s]
    phase_deg
        Phase of ``theta/stick`` at ``omega_c``. [deg]
    phase_parameter_deg
        ``arg(nz/stick) - 14.3 omega_c`` at ``omega_c`` (None without ``nz``). [deg]
    phase_parameter_reason
        Why the phase parameter is not given ("" where it is).
    attitude_pio
        Whether an attitude PIO is predicted (phase below the limit).
    nz_pio
        Whether a normal-acceleration PIO is predicted (None without ``nz``).
    level
        Level 1, 2 or 3 (None where it depends on the missing phase parameter).
    boundaries
        The boundaries used, with their provenance.
    """

    gain_slope_db_oct: float
    criterion_frequency_rad_s: float
    phase_deg: float
    phase_parameter_deg: float | None
    phase_parameter_reason: str
    attitude_pio: bool
    nz_pio: bool | None
    level: int | None
    boundaries: SmithGeddesLevels

    def to_dict(self) -> dict[str, object]:
        """The ``hq --json`` ``smith_geddes`` object."""
        return {
            "applicable": True,
            "gain_slope_db_oct": self.gain_slope_db_oct,
            "criterion_frequency_rad_s": self.criterion_frequency_rad_s,
            "phase_deg": self.phase_deg,
            "phase_parameter_deg": self.phase_parameter_deg,
            "phase_parameter_reason": self.phase_parameter_reason,
            "attitude_pio": self.attitude_pio,
            "nz_pio": self.nz_pio,
            "level": self.level,
            "level_boundaries": self.boundaries.provenance.to_dict(),
        }


def _branch_phase(fn: FrequencyFunction, w_lo: float, w: float) -> float:
    """Unwrapped phase at ``w`` [rad], from ``w_lo`` up, low-frequency phase in (-2 pi, 0]."""
    grid = np.logspace(math.log10(w_lo), math.log10(w), 2000)
    ph = np.unwrap(np.angle(fn(grid)))
    ph = ph - 2.0 * math.pi * math.ceil(ph[0] / (2.0 * math.pi))
    return float(ph[-1])


def smith_geddes_criterion(
    fn: FrequencyFunction,
    *,
    nz_fn: FrequencyFunction | None = None,
    nz_reason: str = "no normal-acceleration response was given",
    levels_table: LevelsTable | None = None,
) -> SmithGeddesResult:
    """The Smith-Geddes criterion of a stick-to-pitch-attitude response ``fn``.

    Parameters
    ----------
    fn
        Pitch attitude per stick (actuator and delay included, low-frequency gain positive).
    nz_fn
        Normal acceleration per stick on the same input, where known.
    nz_reason
        Why ``nz_fn`` is absent (repeated in the result).
    levels_table
        Boundaries (:func:`~pio_inspect.hq.levels.load_levels`); the packaged ones by default.
    """
    lv = smith_geddes_levels(levels_table)
    lo, hi = lv.slope_range_rad_s
    grid = np.logspace(math.log10(lo), math.log10(hi), 200)
    gain_db = 20.0 * np.log10(np.abs(fn(grid)))
    slope = float(np.polyfit(np.log2(grid), gain_db, 1)[0])
    w_c = lv.frequency_offset_rad_s + lv.frequency_slope * slope
    w_lo = min(1e-2, 0.01 * w_c)
    phase = math.degrees(_branch_phase(fn, w_lo, w_c))
    param: float | None = None
    reason = nz_reason
    if nz_fn is not None and w_c > 0.0:
        param = math.degrees(_branch_phase(nz_fn, w_lo, w_c)) - 14.3 * w_c
        reason = ""
    return SmithGeddesResult(
        gain_slope_db_oct=slope,
        criterion_frequency_rad_s=w_c,
        phase_deg=phase,
        phase_parameter_deg=param,
        phase_parameter_reason=reason,
        attitude_pio=phase < lv.pio_phase_deg,
        nz_pio=None if param is None else param < lv.pio_phase_deg,
        level=lv.level(phase, param),
        boundaries=lv,
    )
