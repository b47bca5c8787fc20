"""Plot data derived from identified models, for reports whose analysis did not supply it.

Pure functions: the pilot (a :class:`~pio_inspect.loop.pilot.Pilot` or its fit), the vehicle (a
:class:`~pio_inspect.loop.vehicle.Vehicle` or its fit, whose fitted actuator joins it) and the PCD's
parameters in, frequency responses out, computed by the loop's one implementation
(:mod:`pio_inspect.loop.response`; delays applied exactly as ``exp(-j omega tau)``, not by Pade).
Describing functions come from :mod:`pio_inspect.freq.describing`: the PCD's closed form (amplitude
independent) and the rate-limited first-order actuator's (amplitude and frequency dependent).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from parsers import LogRecord

from ..freq.describing import actuator_df, pcd_df
from ..freq.plots import lagging_phase_deg
from ..hq.bandwidth import bandwidth_criterion
from ..hq.identified import NO_LOG_AIRSPEED, vehicle_criteria
from ..hq.prediction import PioCriteria
from ..identify.pilot import PilotModelFit, regulation_error
from ..identify.vehicle import VehicleModelFit
from ..loop.pilot import Pilot
from ..loop.vehicle import Vehicle
from .model import BandwidthChart, Curve, FrequencyCurve, PilotFit

__all__ = [
    "NO_LOG_AIRSPEED",
    "bandwidth_chart",
    "bode_curves",
    "default_omega",
    "nyquist_curves",
    "pilot_fit",
    "pilot_response",
    "pio_criteria",
    "vehicle_attitude_response",
]

ComplexArray = npt.NDArray[np.complex128]
FloatArray = npt.NDArray[np.float64]
#: A pilot: the loop's type, or a fit of it (its parameters are used).
PilotLike = Pilot | PilotModelFit
#: A vehicle: the loop's type, or a fit of it (its fitted actuator, where there is one, joins it).
VehicleLike = Vehicle | VehicleModelFit


def _pilot(p: PilotLike) -> Pilot:
    return p.params if isinstance(p, PilotModelFit) else p


def _vehicle(v: VehicleLike) -> tuple[Vehicle, float | None]:
    """The vehicle and its actuator's time constant [s] (None: none fitted)."""
    if isinstance(v, VehicleModelFit):
        return v.vehicle, v.actuator_time_constant_s
    return v, None


def default_omega() -> FloatArray:
    """The frequency grid of the report's Bode and Nyquist plots, 0.1 to 30 rad/s. [rad/s]"""
    return np.logspace(-1, np.log10(30.0), 600)


def pilot_response(pilot: PilotLike, omega: FloatArray) -> ComplexArray:
    """``Kp (TL s + 1) / (TI s + 1) exp(-tau s)`` at ``s = j omega`` (:meth:`Pilot.response`)."""
    return _pilot(pilot).response(omega)


def vehicle_attitude_response(
    vehicle: VehicleLike, omega: FloatArray, *, include_actuator: bool = True
) -> ComplexArray:
    """Stick to attitude: the rate model (with its fitted actuator and delay) integrated, at
    ``j omega`` (:meth:`Vehicle.attitude_response`)."""
    v, tau_a = _vehicle(vehicle)
    return v.attitude_response(omega, tau_a if include_actuator else None)


def bode_curves(
    pilot: PilotLike | None, vehicle: VehicleLike | None, omega: FloatArray
) -> tuple[FrequencyCurve, ...]:
    """Pilot, vehicle (stick to attitude) and open loop, whichever the models allow.

    The vehicle's and the open loop's phases are on the bandwidth criterion's branch
    (:func:`~pio_inspect.freq.plots.lagging_phase_deg`: in (-360, 0] deg at 0.01 rad/s); the
    pilot's is unwrapped from the lowest frequency (a lead may put it above 0).
    """
    curves: list[FrequencyCurve] = []
    wp = pilot_response(pilot, omega) if pilot is not None else None
    wv = vehicle_attitude_response(vehicle, omega) if vehicle is not None else None
    if wp is not None:
        curves.append(FrequencyCurve("pilot Wp", omega, wp))
    if vehicle is not None and wv is not None:
        v = vehicle

        def fv(w: FloatArray) -> ComplexArray:
            return vehicle_attitude_response(v, w)

        phase = lagging_phase_deg(fv, omega)
        curves.append(FrequencyCurve("vehicle (stick to attitude)", omega, wv, phase))
        if pilot is not None and wp is not None:
            pp = pilot

            def fl(w: FloatArray) -> ComplexArray:
                return pilot_response(pp, w) * vehicle_attitude_response(v, w)

            curves.append(FrequencyCurve("open loop L", omega, wp * wv, lagging_phase_deg(fl, omega)))
    return tuple(curves)


def nyquist_curves(
    pilot: PilotLike,
    vehicle: VehicleLike,
    omega: FloatArray,
    pcd: tuple[float, float, float] | None = None,
    rate_limit_rad_s: float | None = None,
    amplitude_ratios: tuple[float, ...] = (2.0, 5.0),
    *,
    rate_unit: str = "rad",
    omega_rate_limited: FloatArray | None = None,
) -> tuple[tuple[Curve, ...], str]:
    """Nyquist loci of the open loop, with the PCD's and the rate limiter's describing functions.

    Parameters
    ----------
    pilot, vehicle
        The identified models.
    omega
        Frequencies. [rad/s]
    pcd
        (T1 [s], T2 [s], k): add the locus with the PCD's describing function.
    rate_limit_rad_s
        The actuator's rate limit: add loci with the rate-limited actuator's describing function
        (needs the identified actuator time constant) for command amplitudes at which
        ``A omega / R`` equals each of ``amplitude_ratios`` at the loop's -180 deg frequency.
        [rad/s, or normalised travel per s when ``rate_unit`` is ``"1"``]
    rate_unit
        ``"rad"``, or ``"1"`` when the loop runs in normalised stick units (the surface logged as a
        servo value and the stick-to-surface gain taken as 1, as in the what-if replay).
    omega_rate_limited
        The (coarser) frequency grid of the rate-limited loci, whose describing function is
        integrated numerically; ``omega`` when None. [rad/s]

    Returns
    -------
    (curves, note)
        The loci, and a sentence on what could not be drawn ("" when all was).
    """
    wp = pilot_response(pilot, omega)
    loop = wp * vehicle_attitude_response(vehicle, omega)
    curves = [Curve("open loop L", loop.real, loop.imag)]
    if pcd is not None:
        with_pcd = loop * pcd_df(omega, pcd[0], pcd[1], pcd[2])
        curves.append(Curve("L with the PCD", with_pcd.real, with_pcd.imag))
    note = ""
    tau_a = _vehicle(vehicle)[1]
    if rate_limit_rad_s is None or not np.isfinite(rate_limit_rad_s) or rate_limit_rad_s <= 0:
        note = "The rate limiter's describing function is not drawn: no rate limit is known."
    elif tau_a is None:
        note = "The rate limiter's describing function needs the identified actuator time constant."
    else:
        phase = np.unwrap(np.angle(loop))
        below = np.flatnonzero(phase <= -np.pi)
        w180 = float(omega[below[0]]) if below.size else float(omega[-1])
        om = omega if omega_rate_limited is None else omega_rate_limited
        bare = pilot_response(pilot, om) * vehicle_attitude_response(vehicle, om, include_actuator=False)
        for r in amplitude_ratios:
            amp = r * rate_limit_rad_s / w180
            n = actuator_df(np.full(om.shape, amp), om, tau_a, rate_limit_rad_s)
            locus = bare * n
            size = f"±{np.degrees(amp):.1f}°" if rate_unit == "rad" else f"±{amp:.2f} (normalised)"
            curves.append(Curve(f"L, rate-limited, command {size}", locus.real, locus.imag))
    return tuple(curves), note


_AXIS = {
    "pitch": ("stick_pitch", "pitch", "pitch_target"),
    "roll": ("stick_roll", "roll", "roll_target"),
}


def pilot_fit(
    record: LogRecord,
    pilot: PilotLike,
    vehicle: VehicleLike | None,
    axis: str = "pitch",
    *,
    rate_hz: float = 50.0,
    window_s: tuple[float, float] | None = None,
) -> tuple[PilotFit | None, str]:
    """The pilot model's stick for the logged error, beside the logged stick, on the fit window.

    The error is target minus attitude where the log has a moving target, else the same
    regulation error the identification uses (attitude low-passed at 0.6 rad/s, minus the
    attitude). The model's stick is the identification's own time simulation of the pilot
    (:meth:`Pilot.simulate`). When the vehicle's static gain is negative the stick is reversed, as
    in the fit. The window is ``window_s``, else a fit's own, else the whole record. [s]

    Returns
    -------
    (PilotFit or None, reason)
        The time histories, or None and why they cannot be drawn.
    """
    stick_n, att_n, target_n = _AXIS.get(axis, _AXIS["pitch"])
    stick, att = record.signal(stick_n), record.signal(att_n)
    if stick is None or att is None or stick.samples < 4 or att.samples < 4:
        return None, f"needs the {stick_n} and {att_n} signals"
    span = window_s or (pilot.window_s if isinstance(pilot, PilotModelFit) else None)
    if span is None or not all(math.isfinite(x) for x in span):
        span = (0.0, record.duration_s)
    a, b = span
    a = max(a, float(stick.time_s[0]), float(att.time_s[0]))
    b = min(b, float(stick.time_s[-1]), float(att.time_s[-1]))
    if b - a < 2.0:
        return None, "the fit window is shorter than 2 s"
    t = np.arange(a, b, 1.0 / rate_hz)

    def on_grid(sig_t: FloatArray, sig_v: FloatArray) -> FloatArray:
        ok = np.isfinite(sig_v)
        return np.interp(t, sig_t[ok], sig_v[ok]) if ok.sum() >= 2 else np.full(t.size, np.nan)

    u = on_grid(stick.time_s, stick.values)
    theta = on_grid(att.time_s, att.values)
    target = record.signal(target_n)
    tg = on_grid(target.time_s, target.values) if target is not None and target.samples >= 4 else None
    if not (np.isfinite(u).all() and np.isfinite(theta).all()):
        return None, "the stick or attitude has no finite samples in the fit window"
    if tg is not None and np.isfinite(tg).all() and np.std(tg) > 1e-4:
        error = tg - theta
    else:
        error = regulation_error(theta, 1.0 / rate_hz)
    model = _pilot(pilot).simulate(error, 1.0 / rate_hz)
    if vehicle is not None:
        v = _vehicle(vehicle)[0]
        if v.den[-1] != 0 and v.num[-1] / v.den[-1] < 0:
            model = -model
    return PilotFit(time_s=t, measured=u, model=model, unit=stick.unit), ""


def bandwidth_chart(vehicle: VehicleLike, category: str = "A") -> BandwidthChart:
    """The bandwidth criterion (:mod:`pio_inspect.hq.bandwidth`) of the identified vehicle.

    The response is stick to attitude with the vehicle's delay and actuator; omega_BW and tau_p
    depend on its phase and on gain ratios only, so a normalised stick does not change them.
    """

    def fn(w: FloatArray) -> ComplexArray:
        return vehicle_attitude_response(vehicle, np.asarray(w, dtype=float))

    res = bandwidth_criterion(fn, category="C" if category == "C" else "A")
    lv = res.boundaries
    bounds = []
    for name, poly in (("Level 1 boundary", lv.level1), ("Level 2 boundary", lv.level2)):
        if poly:
            xs = np.asarray([p[0] for p in poly] + [poly[0][0]], dtype=float)
            ys = np.asarray([p[1] for p in poly] + [poly[0][1]], dtype=float)
            bounds.append(Curve(name, xs, ys))
    source = f"Level boundaries (Category {lv.category}): {lv.source}" + (
        "" if lv.verified else " (not yet checked against the published figure)"
    )
    if not res.applicable or res.w_bw_rad_s is None or res.tau_p_s is None:
        return BandwidthChart(applicable=False, reason=res.reason or "the criterion does not apply")
    return BandwidthChart(
        applicable=True,
        w_bw_rad_s=res.w_bw_rad_s,
        tau_p_s=res.tau_p_s,
        level="" if res.level is None else str(res.level),
        boundaries=tuple(bounds),
        reason=source,
    )


def pio_criteria(vehicle: VehicleLike, airspeed_m_s: float | None = None) -> PioCriteria:
    """Neal-Smith, Smith-Geddes and CAP of the identified vehicle
    (:func:`pio_inspect.hq.identified.vehicle_criteria`, its one implementation; a fit's
    caveat comes with :func:`~pio_inspect.hq.identified.identified_criteria`)."""
    v, tau_a = _vehicle(vehicle)
    return vehicle_criteria(v, tau_a, airspeed_m_s)
