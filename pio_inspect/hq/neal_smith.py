"""The Neal-Smith criterion: the pilot compensation and closed-loop resonance a pitch-tracking task needs.

Neal and Smith (1970) close the pitch-attitude loop with a pilot ``Yp(s) = Kp exp(-tau s) C(s)``,
``C(s) = (T1 s + 1)/(T2 s + 1)``, who adjusts ``Kp`` and ``C`` so that the closed loop
``theta/theta_c = L/(1 + L)`` reaches a required bandwidth: its phase is -90 deg at the bandwidth
frequency ``omega_BW``, with the gain below ``omega_BW`` drooping by no more than ``droop_db``; among
the compensations that meet this the pilot takes the one with the smallest resonance peak. The two
numbers judged are the compensation's phase at ``omega_BW`` (lead positive) and that resonance peak.

How the search is done here (one-dimensional, no secant iteration to converge):

* ``C`` is the lead-lag whose phase is largest at ``omega_BW``, ``T1 = a/omega_BW``,
  ``T2 = 1/(a omega_BW)``; its phase there is ``phi = atan(a) - atan(1/a)``, so each ``phi`` in
  (-90, 90) deg is one compensation;
* for a compensation, ``Kp`` follows in closed form: the closed loop's phase is -90 deg where
  ``Re(1/L) = -1``, so ``Kp = -cos(arg L1)/|L1|`` with ``L1`` the open loop at ``Kp = 1`` (it exists
  where ``arg L1`` lies in the third quadrant);
* the droop is the least closed-loop gain up to ``omega_BW``; the resonance peak the greatest gain
  from the droop's frequency on (so a loop that only rolls off has a negative "peak", as the chart's
  Level 1 line allows); a compensation whose closed loop is unstable (Nyquist, delays exact) is
  excluded;
* ``phi`` is scanned on a fine grid, the feasible one with the least peak is kept, and where that
  sits on the droop limit the limit crossing is solved to 1e-9 deg.

The boundaries, bandwidth frequency, pilot delay and droop come from the levels file
(:mod:`.pio_levels`); the packaged values are from a secondary source and unverified.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from ..freq.loop import FrequencyFunction, nyquist_unstable_count
from .levels import LevelsTable, neal_smith_levels
from .pio_levels import NealSmithLevels

__all__ = ["NealSmithResult", "neal_smith_criterion"]


@dataclass(frozen=True)
class NealSmithResult:
    """The Neal-Smith criterion of one stick-to-pitch-attitude response.

    Attributes
    ----------
    applicable
        False where no compensation reaches the bandwidth without exceeding the droop; ``reason``
        says why.
    reason
        Why not ("" where it applies).
    bandwidth_rad_s
        The closed-loop bandwidth frequency required. [rad/s]
    pilot_delay_s
        The criterion pilot's delay. [s]
    compensation_deg
        The pilot's compensation at ``bandwidth_rad_s`` (lead positive). [deg]
    resonance_peak_db
        The closed loop's resonance peak. [dB]
    droop_db
        The closed loop's least gain up to the bandwidth frequency. [dB]
    kp, t1_s, t2_s
        The criterion pilot: gain [1/rad of stick per rad of error], lead and lag time constants [s].
    level
        Level 1, 2 or 3 against ``boundaries`` (None where not applicable or off the chart).
    boundaries
        The boundaries used, with their provenance.
    """

    applicable: bool
    reason: str
    bandwidth_rad_s: float
    pilot_delay_s: float
    compensation_deg: float | None
    resonance_peak_db: float | None
    droop_db: float | None
    kp: float | None
    t1_s: float | None
    t2_s: float | None
    level: int | None
    boundaries: NealSmithLevels

    def to_dict(self) -> dict[str, object]:
        """The ``hq --json`` ``neal_smith`` object."""
        return {
            "applicable": self.applicable,
            "reason": self.reason,
            "bandwidth_rad_s": self.bandwidth_rad_s,
            "pilot_delay_s": self.pilot_delay_s,
            "compensation_deg": self.compensation_deg,
            "resonance_peak_db": self.resonance_peak_db,
            "droop_db": self.droop_db,
            "pilot": None
            if self.kp is None
            else {"kp": self.kp, "t1_s": self.t1_s, "t2_s": self.t2_s, "tau_s": self.pilot_delay_s},
            "level": self.level,
            "level_boundaries": self.boundaries.provenance.to_dict(),
        }


def _lead_lag(phi_rad: float, w_bw: float) -> tuple[float, float]:
    a = math.tan(math.pi / 4.0 + phi_rad / 2.0)
    return a / w_bw, 1.0 / (a * w_bw)


@dataclass(frozen=True)
class _Trial:
    kp: float
    t1_s: float
    t2_s: float
    droop_db: float
    peak_db: float


def _trial(
    fn: FrequencyFunction,
    w: NDArray[np.float64],
    g: NDArray[np.complex128],
    phi_rad: float,
    w_bw: float,
    tau: float,
) -> _Trial | None:
    t1, t2 = _lead_lag(phi_rad, w_bw)
    g_bw = fn(np.array([w_bw]))[0]
    l1 = g_bw * (1j * w_bw * t1 + 1.0) / (1j * w_bw * t2 + 1.0) * np.exp(-1j * w_bw * tau)
    ang = float(np.angle(l1))
    if not (math.cos(ang) < 0.0 and math.sin(ang) < 0.0):
        return None
    kp = -math.cos(ang) / abs(l1)
    jw = 1j * w
    loop = kp * g * (t1 * jw + 1.0) / (t2 * jw + 1.0) * np.exp(-jw * tau)
    gain_db = 20.0 * np.log10(np.abs(loop / (1.0 + loop)))
    below = w <= w_bw
    i_droop = int(np.argmin(np.where(below, gain_db, np.inf)))
    return _Trial(kp, t1, t2, float(gain_db[i_droop]), float(np.max(gain_db[i_droop:])))


def _stable(fn: FrequencyFunction, trial: _Trial, tau: float, integrators: int) -> bool:
    def loop(w: NDArray[np.float64]) -> NDArray[np.complex128]:
        jw = 1j * np.asarray(w, dtype=float)
        c = (trial.t1_s * jw + 1.0) / (trial.t2_s * jw + 1.0)
        return np.asarray(trial.kp * fn(w) * c * np.exp(-jw * tau), dtype=complex)

    return nyquist_unstable_count(loop, integrators=integrators) == 0


def neal_smith_criterion(
    fn: FrequencyFunction,
    *,
    integrators: int = 1,
    levels_table: LevelsTable | None = None,
    phi_points: int = 359,
) -> NealSmithResult:
    """The Neal-Smith criterion of a stick-to-pitch-attitude frequency response ``fn``.

    Parameters
    ----------
    fn
        Pitch attitude per stick, actuator and vehicle delay included, normalised so that its
        low-frequency gain is positive: frequencies [rad/s] in, complex values out.
    integrators
        Poles of ``fn`` at the origin (1 for a stick-to-rate vehicle times the attitude integral),
        for the Nyquist stability check.
    levels_table
        Boundaries and task (:func:`~pio_inspect.hq.levels.load_levels`); packaged ones by default.
    phi_points
        Compensation angles scanned in (-90, 90) deg.
    """
    levels = neal_smith_levels(levels_table)
    w_bw, tau, droop_max = levels.bandwidth_rad_s, levels.pilot_delay_s, levels.droop_db
    w = np.unique(np.concatenate([np.logspace(math.log10(w_bw) - 2.5, 2.0, 1500), [w_bw]]))
    g = fn(w)

    def not_applicable(why: str) -> NealSmithResult:
        return NealSmithResult(False, why, w_bw, tau, None, None, None, None, None, None, None, levels)

    phis = np.radians(np.linspace(-89.5, 89.5, phi_points))
    trials = [(p, _trial(fn, w, g, float(p), w_bw, tau)) for p in phis]
    feasible = [(p, t) for p, t in trials if t is not None and t.droop_db >= droop_max - 1e-9]
    feasible.sort(key=lambda pt: pt[1].peak_db)
    best = next(((p, t) for p, t in feasible if _stable(fn, t, tau, integrators)), None)
    if best is None:
        reached = [t for _, t in trials if t is not None]
        if not reached:
            return not_applicable(
                f"not applicable: no pilot compensation between -90 and 90 deg puts the closed "
                f"loop's phase at -90 deg at {w_bw:g} rad/s"
            )
        worst = max(t.droop_db for t in reached)
        return not_applicable(
            f"not applicable: every compensation that reaches {w_bw:g} rad/s droops by more than "
            f"{-droop_max:g} dB below it (the least droop is {worst:.1f} dB), or leaves the loop unstable"
        )
    phi, trial = best
    # on the droop limit, solve the limit crossing next to the grid point
    k = int(np.argmin(np.abs(phis - phi)))
    for j in (k - 1, k + 1):
        if not 0 <= j < phis.size:
            continue
        other = trials[j][1]
        if other is None or other.droop_db >= droop_max or other.peak_db >= trial.peak_db:
            continue

        def excess(x: float) -> float:
            t = _trial(fn, w, g, x, w_bw, tau)
            return (t.droop_db if t is not None else -1e3) - droop_max

        x = brentq(excess, float(min(phi, phis[j])), float(max(phi, phis[j])), xtol=1e-11)
        refined = _trial(fn, w, g, float(x), w_bw, tau)
        if refined is not None and _stable(fn, refined, tau, integrators):
            phi, trial = float(x), refined
        break
    comp = math.degrees(phi)
    return NealSmithResult(
        applicable=True,
        reason="",
        bandwidth_rad_s=w_bw,
        pilot_delay_s=tau,
        compensation_deg=comp,
        resonance_peak_db=trial.peak_db,
        droop_db=trial.droop_db,
        kp=trial.kp,
        t1_s=trial.t1_s,
        t2_s=trial.t2_s,
        level=levels.level(comp, trial.peak_db),
        boundaries=levels,
    )
