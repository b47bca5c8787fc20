"""The vehicle as the pilot sees it: stick (or surface command) to pitch rate, low order with a delay.

Model structures, tried in order of complexity (the simpler one is kept unless the richer one
removes at least ``min_residual_drop`` of the simpler one's residual):

- ``"first-order"``: ``b0 / (s + a) exp(-T s)``
- ``"second-order"``: ``(b1 s + b0) / (s^2 + 2 zeta wn s + wn^2) exp(-T s)`` (the paper's eq. 4 shape;
  an unlogged first-order actuator is absorbed into the delay and the poles)

The fit is output-error: for every candidate (poles, delay) the numerator and an output offset enter
linearly and are solved exactly; poles and delay are searched on a grid and refined with bounded
least squares from the best starts. Samples inside rate-saturated intervals (and a settling margin
after each) are left out of the residual, since the linear model cannot explain them.

Where both the surface command and the surface position are logged, :func:`fit_actuator` estimates
the actuator's time constant (and its delay) from them, on unsaturated samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
from scipy import optimize

from parsers.record import FloatArray

from ..loop.actuator import Actuator
from ..loop.vehicle import Vehicle
from .lti import delay, lsim_tf, lstsq

__all__ = [
    "INDICATIVE_VAF",
    "ActuatorFit",
    "SurfacePath",
    "VehicleModelFit",
    "fit_actuator",
    "fit_surface_path",
    "fit_vehicle",
    "saturation_mask",
]

VehicleOrder = Literal["first-order", "second-order"]
DELAY_BOUNDS_S = (0.0, 0.6)
#: Below this share of the rate's variance explained (VAF) a vehicle fit is indicative only: the
#: stick does not drive the rate directly (an autopilot mode, gusts, a nonlinear vehicle). [-]
INDICATIVE_VAF = 0.6


@dataclass(frozen=True)
class ActuatorFit:
    """A first-order actuator ``g exp(-T s) / (Ta s + 1)`` fitted from command to position: the
    loop's :class:`~pio_inspect.loop.actuator.Actuator` with what the fit measured beyond it and its
    quality figure.

    Attributes
    ----------
    actuator
        The fitted lag ``1/(Ta s + 1)`` (no limits: the rate limit comes from the saturation
        check); ``time_constant_s`` reads through to it. [s]
    delay_s
        T, the delay from the logged command to the position. [s]
    gain
        Steady-state gain g (1 when command and position share a scale). [-]
    vaf
        VAF of the position over the samples used. [-]
    """

    actuator: Actuator
    delay_s: float
    gain: float
    vaf: float

    @property
    def time_constant_s(self) -> float:
        """Ta, the fitted actuator's time constant. [s]"""
        return self.actuator.time_constant_s


@dataclass(frozen=True)
class VehicleModelFit:
    """A fitted vehicle model: the loop's :class:`~pio_inspect.loop.vehicle.Vehicle` with its
    quality figures.

    Attributes
    ----------
    vehicle
        The fitted transfer function from ``input_signal`` to pitch (or roll) rate, with its
        delay; ``num``, ``den`` and ``delay_s`` read through to it. [rad/s per input unit], [s]
    vaf
        VAF of the rate over the samples used. [-]
    order
        Which structure was kept.
    input_signal
        The canonical signal used as input (``stick_pitch``, ``elevator_cmd``, ...).
    window_s
        Data window. [s]
    used_fraction
        Share of the window's samples in the residual (the rest were rate-saturated). [-]
    sample_rate_hz
        Rate of the data the fit used. [Hz]
    actuator
        The actuator fit, where command and position are both logged.
    notes
        Caveats for the user.
    surface_path
        The same path split at the logged surface (stick to surface, surface to rate), where
        :func:`fit_surface_path` could fit both halves; the what-if replays it so that the rate
        limit sits where the surface shows it, after the actuator's lag.
    """

    vehicle: Vehicle
    vaf: float
    order: VehicleOrder
    input_signal: str
    window_s: tuple[float, float]
    used_fraction: float
    sample_rate_hz: float
    actuator: ActuatorFit | None = None
    notes: tuple[str, ...] = ()
    surface_path: SurfacePath | None = None

    @property
    def num(self) -> tuple[float, ...]:
        """Numerator, highest power first. [rad/s per input unit]"""
        return self.vehicle.num

    @property
    def den(self) -> tuple[float, ...]:
        """Denominator, highest power first."""
        return self.vehicle.den

    @property
    def delay_s(self) -> float:
        """Pure delay. [s]"""
        return self.vehicle.delay_s

    @property
    def indicative(self) -> bool:
        """True where the fit explains less than :data:`INDICATIVE_VAF` of the rate's variance:
        anything computed on it (the PIO criteria) is indicative only."""
        return not (math.isfinite(self.vaf) and self.vaf >= INDICATIVE_VAF)

    @property
    def right_half_plane_zeros(self) -> tuple[float, ...]:
        """Real parts of the numerator's zeros in the right half plane (a non-minimum-phase fit),
        largest first; empty where there are none. [rad/s]"""
        num = np.trim_zeros(np.asarray(self.num, dtype=float), "f")
        if num.size < 2 or not np.all(np.isfinite(num)):
            return ()
        return tuple(sorted((float(z.real) for z in np.roots(num) if z.real > 0), reverse=True))

    @property
    def actuator_time_constant_s(self) -> float | None:
        """The fitted actuator's time constant, where one was fitted (a positive finite one). [s]"""
        tau = None if self.actuator is None else self.actuator.time_constant_s
        return tau if tau is not None and math.isfinite(tau) and tau > 0 else None

    def response(self, omega_rad_s: FloatArray) -> np.ndarray:
        """Frequency response at ``omega_rad_s`` (:meth:`Vehicle.response`).
        [complex, rad/s per input unit]"""
        return self.vehicle.response(omega_rad_s)

    def with_vehicle(self, vehicle: Vehicle) -> VehicleModelFit:
        """A copy carrying ``vehicle`` (same quality figures)."""
        return replace(self, vehicle=vehicle)

    def with_actuator(self, actuator: ActuatorFit | None) -> VehicleModelFit:
        """A copy carrying ``actuator``."""
        return replace(self, actuator=actuator)

    def with_surface_path(self, path: SurfacePath | None) -> VehicleModelFit:
        """A copy carrying ``path``."""
        return replace(self, surface_path=path)

    def to_dict(self) -> dict[str, object]:
        """The ``vehicle_model`` object of ``analyse --json``."""
        act = self.actuator
        return {
            "num": list(self.num),
            "den": list(self.den),
            "delay_s": self.delay_s,
            "vaf": self.vaf,
            "order": self.order,
            "input": self.input_signal,
            "window_s": list(self.window_s),
            "used_fraction": self.used_fraction,
            "sample_rate_hz": self.sample_rate_hz,
            "actuator_time_constant_s": None if act is None else act.time_constant_s,
            "actuator": None
            if act is None
            else {
                "time_constant_s": act.time_constant_s,
                "delay_s": act.delay_s,
                "gain": act.gain,
                "vaf": act.vaf,
            },
            "surface_path": None if self.surface_path is None else self.surface_path.to_dict(),
            "notes": list(self.notes),
        }


@dataclass(frozen=True)
class SurfacePath:
    """The vehicle split at the logged surface: stick, actuator, surface, airframe, rate.

    Attributes
    ----------
    surface_signal
        The canonical surface signal (``elevator``, or ``elevator_cmd`` where the servo output is
        the only surface logged).
    actuator
        Stick to surface, ``g exp(-T s)/(Ta s + 1)`` (``gain`` in surface units per stick unit;
        the delay holds the link and processing delay ahead of the actuator).
    airframe
        Surface to body rate.
    """

    surface_signal: str
    actuator: ActuatorFit
    airframe: VehicleModelFit

    def to_dict(self) -> dict[str, object]:
        """JSON fields."""
        a = self.actuator
        return {
            "surface": self.surface_signal,
            "actuator": {
                "time_constant_s": a.time_constant_s,
                "delay_s": a.delay_s,
                "gain": a.gain,
                "vaf": a.vaf,
            },
            "airframe": {
                "num": list(self.airframe.num),
                "den": list(self.airframe.den),
                "delay_s": self.airframe.delay_s,
                "vaf": self.airframe.vaf,
                "order": self.airframe.order,
            },
        }


#: Smallest VAFs for which the split at the surface is kept (a stick-to-servo path through an
#: attitude controller is not a first-order actuator and fails the first). [-]
SURFACE_PATH_MIN_VAF = (0.95, 0.9)


def saturation_mask(
    time_s: FloatArray, intervals_s: tuple[tuple[float, float], ...], settle_s: float = 1.0
) -> np.ndarray:
    """True where a sample is outside every interval and its ``settle_s`` aftermath. [bool]"""
    keep = np.ones(time_s.size, dtype=bool)
    for a, b in intervals_s:
        keep &= ~((time_s >= a) & (time_s <= b + settle_s))
    return keep


def _den2(wn: float, zeta: float) -> list[float]:
    return [1.0, 2.0 * zeta * wn, wn * wn]


def _project(
    u: FloatArray, y: FloatArray, dt_s: float, den: list[float], tdelay: float, keep: np.ndarray
) -> tuple[FloatArray, FloatArray]:
    """Residual over ``keep`` and the linear coefficients (numerator, then offset)."""
    ud = delay(u, dt_s, tdelay)
    if len(den) == 3:
        # numerator b1 s + b0: columns s/den and 1/den
        cols = [lsim_tf([1.0, 0.0], den, ud, dt_s), lsim_tf([1.0], den, ud, dt_s)]
    else:
        cols = [lsim_tf([1.0], den, ud, dt_s)]
    a = np.column_stack((*cols, np.ones_like(u)))
    coef = lstsq(a[keep], y[keep])
    return (y - a @ coef)[keep], coef


def _fit_structure(
    u: FloatArray, y: FloatArray, dt_s: float, keep: np.ndarray, order: VehicleOrder
) -> tuple[float, list[float], list[float], float]:
    """Best (residual sum of squares, num, den, delay) for one structure."""
    delays = np.arange(DELAY_BOUNDS_S[0], DELAY_BOUNDS_S[1] + 1e-9, 0.04)
    cands: list[tuple[float, list[float]]] = []
    if order == "first-order":
        for a in np.geomspace(0.3, 40.0, 10):
            for td in delays:
                r, _ = _project(u, y, dt_s, [1.0, float(a)], float(td), keep)
                cands.append((float(r @ r), [math.log(a), float(td)]))
        lo, hi = [math.log(0.05), DELAY_BOUNDS_S[0]], [math.log(200.0), DELAY_BOUNDS_S[1]]

        def den_of(th: FloatArray) -> list[float]:
            return [1.0, math.exp(th[0])]
    else:
        for wn in np.geomspace(0.5, 30.0, 9):
            for zeta in (0.3, 0.6, 1.0, 1.6):
                for td in delays[::2]:
                    r, _ = _project(u, y, dt_s, _den2(float(wn), zeta), float(td), keep)
                    cands.append((float(r @ r), [math.log(wn), zeta, float(td)]))
        lo = [math.log(0.1), 0.05, DELAY_BOUNDS_S[0]]
        hi = [math.log(200.0), 5.0, DELAY_BOUNDS_S[1]]

        def den_of(th: FloatArray) -> list[float]:
            return _den2(math.exp(th[0]), float(th[1]))

    cands.sort(key=lambda c: c[0])

    def resid(th: FloatArray) -> FloatArray:
        return _project(u, y, dt_s, den_of(th), float(th[-1]), keep)[0]

    best: optimize.OptimizeResult | None = None
    for _, x0 in cands[:3]:
        x0c = np.clip(x0, lo, hi)
        res = optimize.least_squares(resid, x0c, bounds=(lo, hi), diff_step=1e-3, tr_solver="lsmr")
        if best is None or res.cost < best.cost:
            best = res
    assert best is not None
    den = den_of(best.x)
    r, coef = _project(u, y, dt_s, den, float(best.x[-1]), keep)
    num = [float(c) for c in coef[:-1]]
    return float(r @ r), num, [float(d) for d in den], float(best.x[-1])


def fit_vehicle(
    u: FloatArray,
    rate: FloatArray,
    dt_s: float,
    *,
    input_signal: str,
    t0_s: float = 0.0,
    saturated_s: tuple[tuple[float, float], ...] = (),
    min_residual_drop: float = 0.2,
) -> VehicleModelFit:
    """Fit the vehicle from input ``u`` to body rate ``rate`` on a uniform grid.

    Parameters
    ----------
    u
        Stick or surface command. [input unit]
    rate
        Pitch (or roll) rate. [rad/s]
    dt_s
        Grid step. [s]
    input_signal
        Canonical name of ``u``, recorded in the result.
    t0_s
        Time of the first sample. [s]
    saturated_s
        Rate-saturated intervals to leave out of the residual. [s]
    min_residual_drop
        Share of the first-order fit's residual the second-order structure must remove to be kept. [-]
    """
    time = t0_s + np.arange(u.size, dtype=np.float64) * dt_s
    keep = saturation_mask(time, saturated_s)
    notes: list[str] = []
    if keep.mean() < 0.3:
        notes.append(
            "most of the window is rate-saturated: the linear fit uses all of it and its "
            "gain and delay are biased."
        )
        keep = np.ones(u.size, dtype=bool)
    uc = u - float(np.mean(u))
    ssr1, num1, den1, td1 = _fit_structure(uc, rate, dt_s, keep, "first-order")
    ssr2, num2, den2, td2 = _fit_structure(uc, rate, dt_s, keep, "second-order")
    yk = rate[keep]
    sst = float(np.sum((yk - yk.mean()) ** 2))
    vaf1 = 1.0 - ssr1 / sst if sst > 0 else float("nan")
    vaf2 = 1.0 - ssr2 / sst if sst > 0 else float("nan")
    if ssr2 < (1.0 - min_residual_drop) * ssr1:
        num, den, td, fit_vaf, order = num2, den2, td2, vaf2, "second-order"
    else:
        num, den, td, fit_vaf, order = num1, den1, td1, vaf1, "first-order"
    if td >= DELAY_BOUNDS_S[1] - 1e-3:
        notes.append(f"the delay sits at its bound ({td:.2f} s): the data do not pin it down.")
    order_t: VehicleOrder = "second-order" if order == "second-order" else "first-order"
    return VehicleModelFit(
        vehicle=Vehicle(num=tuple(num), den=tuple(den), delay_s=td),
        vaf=fit_vaf,
        order=order_t,
        input_signal=input_signal,
        window_s=(t0_s, t0_s + (u.size - 1) * dt_s),
        used_fraction=float(keep.mean()),
        sample_rate_hz=1.0 / dt_s,
        notes=tuple(notes),
    )


def fit_actuator(
    command: FloatArray,
    position: FloatArray,
    dt_s: float,
    *,
    t0_s: float = 0.0,
    saturated_s: tuple[tuple[float, float], ...] = (),
) -> ActuatorFit:
    """Fit ``position = g exp(-T s)/(Ta s + 1) command + c`` on unsaturated samples.

    Parameters
    ----------
    command, position
        Surface command and position on a uniform grid (same unit). [rad or 1]
    dt_s
        Grid step. [s]
    t0_s
        Time of the first sample. [s]
    saturated_s
        Rate-saturated intervals to leave out. [s]
    """
    time = t0_s + np.arange(command.size, dtype=np.float64) * dt_s
    keep = saturation_mask(time, saturated_s, settle_s=0.5)
    if keep.mean() < 0.2:
        keep = np.ones(command.size, dtype=bool)
    cc = command - float(np.mean(command))

    def resid(th: FloatArray) -> FloatArray:
        return _project(cc, position, dt_s, [math.exp(th[0]), 1.0], float(th[1]), keep)[0]

    cands = []
    for ta in np.geomspace(0.005, 1.0, 9):
        for td in np.arange(0.0, 0.4 + 1e-9, 0.04):
            r = resid(np.array([math.log(ta), td]))
            cands.append((float(r @ r), [math.log(ta), float(td)]))
    cands.sort(key=lambda c: c[0])
    lo, hi = [math.log(1e-3), 0.0], [math.log(5.0), 0.5]
    best: optimize.OptimizeResult | None = None
    for _, x0 in cands[:3]:
        res = optimize.least_squares(resid, x0, bounds=(lo, hi), diff_step=1e-3, tr_solver="lsmr")
        if best is None or res.cost < best.cost:
            best = res
    assert best is not None
    ta, td = math.exp(best.x[0]), float(best.x[1])
    r, coef = _project(cc, position, dt_s, [ta, 1.0], td, keep)
    yk = position[keep]
    sst = float(np.sum((yk - yk.mean()) ** 2))
    return ActuatorFit(
        actuator=Actuator(time_constant_s=ta),
        delay_s=td,
        gain=float(coef[0]),
        vaf=1.0 - float(r @ r) / sst if sst > 0 else float("nan"),
    )


def fit_surface_path(
    stick: FloatArray,
    surface: FloatArray,
    rate: FloatArray,
    dt_s: float,
    *,
    surface_signal: str,
    t0_s: float = 0.0,
    saturated_s: tuple[tuple[float, float], ...] = (),
) -> SurfacePath | None:
    """Split the stick-to-rate path at the logged surface, or None where it does not split cleanly.

    The actuator (stick to surface) is fitted by :func:`fit_actuator` on unsaturated samples, the
    airframe (surface to rate) by :func:`fit_vehicle`; both must explain most of their output
    (:data:`SURFACE_PATH_MIN_VAF`). This is what lets a replay put a rate limit seen on the
    surface after the actuator's lag, as it acts, instead of ahead of a stick-to-rate model that
    has the lag absorbed.
    """
    act = fit_actuator(stick, surface, dt_s, t0_s=t0_s, saturated_s=saturated_s)
    if not (math.isfinite(act.vaf) and act.vaf >= SURFACE_PATH_MIN_VAF[0] and act.gain != 0):
        return None
    air = fit_vehicle(surface, rate, dt_s, input_signal=surface_signal, t0_s=t0_s)
    if not (math.isfinite(air.vaf) and air.vaf >= SURFACE_PATH_MIN_VAF[1]):
        return None
    return SurfacePath(surface_signal=surface_signal, actuator=act, airframe=air)
