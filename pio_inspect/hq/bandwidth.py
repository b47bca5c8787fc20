"""The bandwidth criterion (Hoh; MIL-STD-1797A) and Gibson's phase rate, stick to pitch attitude.

Definitions (docs/sources.md), on the frequency response ``theta / stick`` with the actuator and the
vehicle's delay included:

* ``omega_180``: the lowest frequency where the unwrapped phase falls through -180 deg;
* ``omega_BW,phase``: where the phase falls through -135 deg (45 deg of phase margin);
* ``omega_BW,gain``: where the gain falls through its value at ``omega_180`` plus 6 dB;
* ``omega_BW``: the lesser of the two (the phase one where the gain one does not exist);
* phase delay ``tau_p = -(phase(2 omega_180) + 180 deg) / (2 omega_180)``, phase in rad;
* Gibson's phase rate ``(phase(omega_180) - phase(2 omega_180)) / f_180`` [deg/Hz],
  ``f_180 = omega_180 / (2 pi)``; with these definitions it equals ``720 tau_p`` deg/Hz per s.

Where the phase never reaches -180 deg (or is below it from the lowest frequency on) the criterion
does not apply and the result says why. A vehicle whose low-frequency gain is negative is judged as
its mirror image.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from ..config import ModelConfig
from ..freq.loop import FrequencyFunction, vehicle_attitude_function
from .levels import BandwidthLevels, Category, LevelsTable, bandwidth_levels

__all__ = ["BandwidthResult", "bandwidth_criterion", "low_frequency_sign", "vehicle_bandwidth"]


@dataclass(frozen=True)
class BandwidthResult:
    """The bandwidth criterion of one response.

    Attributes
    ----------
    applicable
        False where the phase never reaches -180 deg; ``reason`` says why.
    reason
        Why it does not apply ("" where it does).
    w180_rad_s, w_bw_phase_rad_s, w_bw_gain_rad_s, w_bw_rad_s
        See the module docstring. [rad/s]
    limited_by
        ``"phase"`` or ``"gain"``: which of the two sets ``omega_BW``.
    tau_p_s
        Phase delay. [s]
    phase_rate_deg_hz
        Gibson's phase rate. [deg/Hz]
    category
        Flight-phase category of ``level``.
    level
        Level 1, 2 or 3 against ``boundaries`` (None where not applicable).
    boundaries
        The Level boundaries used (with their source and verified flag).
    """

    applicable: bool
    reason: str
    w180_rad_s: float | None
    w_bw_phase_rad_s: float | None
    w_bw_gain_rad_s: float | None
    w_bw_rad_s: float | None
    limited_by: Literal["phase", "gain"] | None
    tau_p_s: float | None
    phase_rate_deg_hz: float | None
    category: Category
    level: int | None
    boundaries: BandwidthLevels

    def to_dict(self) -> dict[str, object]:
        """The ``hq --json`` ``bandwidth`` object."""
        return {
            "applicable": self.applicable,
            "reason": self.reason,
            "w_bw_rad_s": self.w_bw_rad_s,
            "w_bw_phase_rad_s": self.w_bw_phase_rad_s,
            "w_bw_gain_rad_s": self.w_bw_gain_rad_s,
            "limited_by": self.limited_by,
            "w180_rad_s": self.w180_rad_s,
            "tau_p_s": self.tau_p_s,
            "phase_rate_deg_hz": self.phase_rate_deg_hz,
            "category": self.category,
            "level": self.level,
            "level_boundaries": {
                "verified": self.boundaries.verified,
                "source": self.boundaries.source,
                "note": self.boundaries.note,
                "file": self.boundaries.file or None,
            },
        }


def _first_fall(values: NDArray[np.float64], level: float) -> int | None:
    idx = np.nonzero((values[:-1] >= level) & (values[1:] < level))[0]
    return int(idx[0]) if idx.size else None


def bandwidth_criterion(
    fn: FrequencyFunction,
    *,
    category: Category = "A",
    omega_range_rad_s: tuple[float, float] = (1e-2, 1e2),
    points: int = 4000,
    levels_table: LevelsTable | None = None,
) -> BandwidthResult:
    """The bandwidth criterion of a stick-to-pitch-attitude frequency response ``fn``.

    Parameters
    ----------
    fn
        The response: frequencies [rad/s] in, complex values out.
    category
        Flight-phase category for the Level.
    omega_range_rad_s
        Frequencies searched. [rad/s]
    points
        Grid size (crossings are then refined by root finding).
    levels_table
        Level boundaries (:func:`~pio_inspect.hq.levels.load_levels`); the packaged ones by default.
    """
    levels = bandwidth_levels(category, levels_table)
    lo, hi = omega_range_rad_s
    w = np.logspace(math.log10(lo), math.log10(hi), points)
    z = fn(w)
    phase = np.unwrap(np.angle(z))
    # the branch: the lowest frequency's phase in (-360, 0] deg (an attitude response lags)
    phase = phase - 2.0 * math.pi * math.ceil(phase[0] / (2.0 * math.pi))
    gain_db = 20.0 * np.log10(np.abs(z))

    def phase_at(x: float) -> float:
        i = max(int(np.searchsorted(w, x)) - 1, 0)
        v = fn(np.array([x]))[0]
        return float(phase[i] + np.angle(v * np.exp(-1j * phase[i])))

    def phase_root(i: int, target: float) -> float:
        def g(x: float) -> float:
            return phase_at(math.exp(x)) - target

        return float(math.exp(brentq(g, math.log(w[i]), math.log(w[i + 1]), xtol=1e-12)))

    def gain_root(i: int, target_db: float) -> float:
        def g(x: float) -> float:
            return 20.0 * math.log10(abs(fn(np.array([math.exp(x)]))[0])) - target_db

        return float(math.exp(brentq(g, math.log(w[i]), math.log(w[i + 1]), xtol=1e-12)))

    i180 = _first_fall(phase, -math.pi)
    if i180 is None or phase[0] < -math.pi:
        least = math.degrees(float(np.min(phase)))
        if phase[0] < -math.pi:
            why = (
                f"the phase of pitch attitude to stick is already {math.degrees(phase[0]):.1f} deg "
                f"at {lo:g} rad/s (more than one integration, or a reversed sign)"
            )
        else:
            why = (
                f"the phase of pitch attitude to stick never reaches -180 deg (its lowest value "
                f"is {least:.1f} deg, up to {hi:g} rad/s)"
            )
        return BandwidthResult(
            applicable=False,
            reason=f"not applicable: {why}, so omega_180, omega_BW and tau_p are undefined",
            w180_rad_s=None,
            w_bw_phase_rad_s=None,
            w_bw_gain_rad_s=None,
            w_bw_rad_s=None,
            limited_by=None,
            tau_p_s=None,
            phase_rate_deg_hz=None,
            category=category,
            level=None,
            boundaries=levels,
        )
    w180 = phase_root(i180, -math.pi)
    i135 = _first_fall(phase, -0.75 * math.pi)
    w_phase = phase_root(i135, -0.75 * math.pi) if i135 is not None else None
    g180 = 20.0 * math.log10(abs(fn(np.array([w180]))[0]))
    ig = _first_fall(gain_db, g180 + 6.0)
    w_gain = gain_root(ig, g180 + 6.0) if ig is not None and w[ig] < w180 else None
    if 2.0 * w180 > hi:
        # continue the unwrap on a local grid up to 2 w180
        ww = np.logspace(math.log10(hi), math.log10(2.0 * w180), 400)
        ph = np.unwrap(np.concatenate([[phase[-1]], np.angle(fn(ww))]))
        phase2 = float(ph[-1])
    else:
        phase2 = phase_at(2.0 * w180)
    tau_p = -(phase2 + math.pi) / (2.0 * w180)
    rate = math.degrees(-math.pi - phase2) / (w180 / (2.0 * math.pi))
    candidates = [(v, k) for v, k in ((w_phase, "phase"), (w_gain, "gain")) if v is not None]
    w_bw, limited = min(candidates) if candidates else (None, None)
    level = levels.level(w_bw, tau_p) if w_bw is not None else None
    return BandwidthResult(
        applicable=True,
        reason="",
        w180_rad_s=w180,
        w_bw_phase_rad_s=w_phase,
        w_bw_gain_rad_s=w_gain,
        w_bw_rad_s=w_bw,
        limited_by="phase" if limited == "phase" else ("gain" if limited == "gain" else None),
        tau_p_s=tau_p,
        phase_rate_deg_hz=rate,
        category=category,
        level=level,
        boundaries=levels,
    )


def vehicle_bandwidth(
    config: ModelConfig, *, category: Category = "A", levels_table: LevelsTable | None = None
) -> BandwidthResult:
    """The bandwidth criterion of a configuration's vehicle (actuator and delay included)."""
    raw = vehicle_attitude_function(config.vehicle, config.actuator)
    sign = low_frequency_sign(config.vehicle.num, config.vehicle.den)

    def fn(w: NDArray[np.float64]) -> NDArray[np.complex128]:
        return np.asarray(sign * raw(w), dtype=complex)

    return bandwidth_criterion(fn, category=category, levels_table=levels_table)


def low_frequency_sign(num: tuple[float, ...], den: tuple[float, ...]) -> float:
    """Sign of the vehicle's low-frequency gain (a vehicle answering a positive stick with a
    negative pitch rate is judged as its mirror image)."""
    n = [c for c in num if c != 0.0]
    d = [c for c in den if c != 0.0]
    return 1.0 if (n[-1] > 0) == (d[-1] > 0) else -1.0
