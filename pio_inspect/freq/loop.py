"""The pilot-vehicle loop in the frequency domain: open loop, crossover, margins, resonance, Nyquist.

The loop is the one of docs/how-it-works.md section 2 (target minus pitch, pilot with its delay, PCD, vehicle
delay, actuator, vehicle, integration to pitch). Its open loop, broken at the error, is::

    L(jw) = Wp(jw) * N_pcd(w) * exp(-jw tau_v) * A(jw) * G(jw) / (jw)

with ``Wp = Kp (TL s + 1)/(TI s + 1) exp(-tau_p s)``, ``N_pcd`` the PCD's describing function
(:func:`pio_inspect.freq.describing.pcd_df`; 1 without a PCD), ``A`` the actuator (its linear
``1/(T s + 1)``, or a describing function of the rate-limited actuator) and ``G`` the vehicle (stick
to pitch rate). Rational parts are python-control transfer functions; the delays are applied exactly
as ``exp(-jw tau)`` (no Pade approximation), and so is the Nyquist count of closed-loop poles in the
right half plane (:func:`nyquist_unstable_count`).

Definitions (all on the positive frequency axis):

* crossover ``omega_c``: the lowest frequency where ``|L|`` falls through 1;
* phase margin: ``180 deg + arg L(j omega_c)``, with the phase unwrapped from low frequency;
* phase crossover: the lowest frequency where the unwrapped phase falls through -180 deg, and the
  gain margin ``-20 log10 |L|`` there;
* resonance peak ``M = max |L / (1 + L)|``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq, minimize_scalar

from ..config import ActuatorConfig, ModelConfig, PCDConfig, PilotConfig, VehicleConfig
from ..loop.compensator import Compensator
from ..loop.margins import crossover_frequency
from ..loop.margins import phase_at as _phase_at
from ..loop.margins import unwrapped_phase as _unwrapped_phase
from ..loop.pilot import pilot_frequency_response
from .describing import PCDVariant, pcd_df

__all__ = [
    "FrequencyFunction",
    "LoopAnalysis",
    "analyse_loop",
    "crossover_frequency",
    "default_grid",
    "integrator_count",
    "loop_metrics",
    "nyquist_unstable_count",
    "open_loop_function",
    "open_loop_response",
    "pilot_response",
    "pilot_response_fast",
    "resonance_peak",
    "vehicle_attitude_function",
    "vehicle_attitude_tf",
    "vehicle_rate_tf",
]

#: A frequency response: frequencies [rad/s] in, complex values out.
FrequencyFunction = Callable[[NDArray[np.float64]], NDArray[np.complex128]]


def default_grid(
    lo_rad_s: float = 1e-2, hi_rad_s: float = 1e2, points: int = 2000
) -> NDArray[np.float64]:
    """A log-spaced frequency grid. [rad/s]"""
    return np.logspace(math.log10(lo_rad_s), math.log10(hi_rad_s), points)


def vehicle_rate_tf(vehicle: VehicleConfig, actuator: ActuatorConfig) -> control.TransferFunction:
    """Stick to pitch rate, actuator included, without the delay, as a python-control transfer
    function (of :meth:`pio_inspect.loop.vehicle.Vehicle.rate_tf`)."""
    return control.tf(*(list(c) for c in vehicle.rate_tf(actuator.time_constant_s)))


def vehicle_attitude_tf(vehicle: VehicleConfig, actuator: ActuatorConfig) -> control.TransferFunction:
    """Stick to pitch attitude, actuator included, without the delay (python-control)."""
    return vehicle_rate_tf(vehicle, actuator) * control.tf([1.0], [1.0, 0.0])


def vehicle_attitude_function(
    vehicle: VehicleConfig, actuator: ActuatorConfig | None, *, include_actuator: bool = True
) -> FrequencyFunction:
    """Frequency response stick to pitch attitude with the vehicle's delay
    (:meth:`pio_inspect.loop.vehicle.Vehicle.attitude_function`).

    With ``include_actuator=False`` (or no actuator) the actuator is left out, for loops where it is
    replaced by a describing function.
    """
    tau_a = actuator.time_constant_s if include_actuator and actuator is not None else None
    return vehicle.attitude_function(tau_a)


def pilot_response(pilot: PilotConfig, omega: ArrayLike) -> NDArray[np.complex128]:
    """The McRuer pilot ``Kp (TL s + 1)/(TI s + 1) exp(-tau s)`` on ``s = j omega``
    (:meth:`pio_inspect.loop.pilot.Pilot.response`)."""
    return pilot.response(omega)


def pilot_response_fast(
    kp: ArrayLike, tl_s: ArrayLike, ti_s: ArrayLike, tau_s: ArrayLike, omega: ArrayLike
) -> NDArray[np.complex128]:
    """The pilot's response, broadcasting parameters (shape ``(S, 1)``) against ``omega`` (``(n,)``).

    The optimiser's vectorised path: :func:`pio_inspect.loop.pilot.pilot_frequency_response`.
    """
    return pilot_frequency_response(kp, tl_s, ti_s, tau_s, omega)


def integrator_count(vehicle: VehicleConfig) -> int:
    """Poles at the origin of the open loop: the attitude integrator plus the vehicle's own."""
    den_zeros = len(vehicle.den) - len(np.trim_zeros(np.asarray(vehicle.den), "b"))
    num_zeros = len(vehicle.num) - len(np.trim_zeros(np.asarray(vehicle.num), "b"))
    return 1 + den_zeros - num_zeros


def _rhp_poles(vehicle: VehicleConfig) -> int:
    den = np.trim_zeros(np.asarray(vehicle.den, dtype=float), "b")
    roots = np.roots(den) if den.size > 1 else np.array([])
    return int(np.sum(roots.real > 1e-12))


def open_loop_function(
    config: ModelConfig,
    *,
    use_pcd: bool | None = None,
    pcd_variant: PCDVariant = "abs",
    pcd: PCDConfig | None = None,
    pilot: PilotConfig | None = None,
    actuator_gain: Callable[[NDArray[np.float64]], NDArray[np.complex128]] | None = None,
    compensator: Compensator | None = None,
) -> FrequencyFunction:
    """The open loop ``L(j omega)`` of a configuration, as a function of frequency.

    Parameters
    ----------
    config
        The model.
    use_pcd
        True/False to force the PCD in or out; None: in where ``config.pcd`` (or ``pcd``) is given.
    pcd_variant
        The PCD's amplitude channel (see :func:`pio_inspect.freq.describing.pcd_df`).
    pcd, pilot
        Override the configuration's PCD or pilot.
    actuator_gain
        Replace the linear actuator by this frequency function (a describing function at a fixed
        amplitude, for instance).
    compensator
        A compensator (:mod:`pio_inspect.loop`) in the command path, through its describing
        function (amplitude independent ones: the PCD, a command gain); in addition to the PCD
        where ``use_pcd`` asks for it.
    """
    p = pilot if pilot is not None else config.pilot
    c = pcd if pcd is not None else config.pcd
    with_pcd = (c is not None) if use_pcd is None else use_pcd
    if with_pcd and c is None:
        raise ValueError("use_pcd=True but the configuration has no [pcd] table")
    veh = vehicle_attitude_function(
        config.vehicle, config.actuator, include_actuator=actuator_gain is None
    )

    def fn(omega: NDArray[np.float64]) -> NDArray[np.complex128]:
        w = np.asarray(omega, dtype=float)
        out = pilot_response(p, w) * veh(w)
        if with_pcd and c is not None:
            out = out * pcd_df(w, c.t1_s, c.t2_s, c.k, pcd_variant)
        if actuator_gain is not None:
            out = out * actuator_gain(w)
        if compensator is not None:
            out = out * compensator.describing_function(w)
        return np.asarray(out, dtype=complex)

    return fn


def open_loop_response(
    config: ModelConfig, omega: ArrayLike, *, use_pcd: bool | None = None
) -> NDArray[np.complex128]:
    """``L(j omega)`` of a configuration on given frequencies (see :func:`open_loop_function`)."""
    return open_loop_function(config, use_pcd=use_pcd)(np.asarray(omega, dtype=float))


def resonance_peak(
    omega: NDArray[np.float64], loop: NDArray[np.complex128], fn: FrequencyFunction | None = None
) -> tuple[float, float]:
    """``(M, omega_M)``: the peak of ``|L/(1+L)|`` and its frequency (refined with ``fn``)."""
    t = np.abs(loop / (1.0 + loop))
    i = int(np.argmax(t))
    if fn is None or i == 0 or i == omega.size - 1:
        return float(t[i]), float(omega[i])

    def neg(x: float) -> float:
        z = fn(np.array([math.exp(x)]))[0]
        return -float(abs(z / (1.0 + z)))

    res = minimize_scalar(
        neg,
        bounds=(math.log(omega[i - 1]), math.log(omega[i + 1])),
        method="bounded",
        options={"xatol": 1e-7},
    )
    if -res.fun > t[i]:
        return float(-res.fun), float(math.exp(res.x))
    return float(t[i]), float(omega[i])


def nyquist_unstable_count(
    fn: FrequencyFunction,
    *,
    integrators: int = 1,
    open_loop_rhp_poles: int = 0,
    lo_rad_s: float = 1e-4,
    hi_rad_s: float = 1e3,
    points: int = 4000,
    max_step_rad: float = 0.3,
) -> int:
    """Closed-loop poles in the right half plane by the Nyquist criterion, delays exact.

    The contour runs up the imaginary axis with a small right-hand indentation around the
    ``integrators`` poles at the origin; ``L`` vanishes on the large arc (strictly proper, and
    ``|exp(-s tau)| <= 1`` there). The argument of ``1 + L`` is tracked on ``[lo, hi]`` (the negative
    half by symmetry), with points inserted wherever it turns by more than ``max_step_rad`` between
    neighbours; the indentation adds ``-integrators * pi``.

    Returns
    -------
    int
        ``Z = P + N_cw``: the number of closed-loop poles with positive real part.
    """
    w = np.logspace(math.log10(lo_rad_s), math.log10(hi_rad_s), points)
    f = 1.0 + fn(w)
    for _ in range(12):
        step = np.abs(np.angle(f[1:] / f[:-1]))
        bad = np.nonzero(step > max_step_rad)[0]
        if bad.size == 0:
            break
        mid = np.sqrt(w[bad] * w[bad + 1])
        w = np.insert(w, bad + 1, mid)
        f = np.insert(f, bad + 1, 1.0 + fn(mid))
    total = 2.0 * float(np.sum(np.angle(f[1:] / f[:-1]))) - integrators * math.pi
    n_ccw = round(total / (2.0 * math.pi))
    return open_loop_rhp_poles - n_ccw


@dataclass(frozen=True)
class LoopAnalysis:
    """Frequency-domain figures of a pilot-vehicle loop.

    Attributes
    ----------
    crossover_rad_s
        Gain crossover ``omega_c``, or None where ``|L|`` never falls through 1. [rad/s]
    phase_margin_deg
        Phase margin at ``omega_c``. [deg]
    phase_crossover_rad_s
        Where the unwrapped phase falls through -180 deg. [rad/s]
    gain_margin_db
        ``-20 log10 |L|`` at the phase crossover. [dB]
    resonance_peak
        ``M = max |L/(1+L)|``. [-]
    resonance_rad_s
        Frequency of M. [rad/s]
    stable
        All closed-loop poles in the left half plane (Nyquist, delays exact).
    unstable_poles
        Closed-loop poles in the right half plane.
    use_pcd
        Whether the PCD's describing function is in the loop.
    """

    crossover_rad_s: float | None
    phase_margin_deg: float | None
    phase_crossover_rad_s: float | None
    gain_margin_db: float | None
    resonance_peak: float
    resonance_rad_s: float
    stable: bool
    unstable_poles: int
    use_pcd: bool

    def to_dict(self) -> dict[str, object]:
        return {
            "crossover_rad_s": self.crossover_rad_s,
            "phase_margin_deg": self.phase_margin_deg,
            "phase_crossover_rad_s": self.phase_crossover_rad_s,
            "gain_margin_db": self.gain_margin_db,
            "resonance_peak": self.resonance_peak,
            "resonance_rad_s": self.resonance_rad_s,
            "stable": self.stable,
            "unstable_poles": self.unstable_poles,
            "use_pcd": self.use_pcd,
        }


def loop_metrics(
    fn: FrequencyFunction,
    *,
    integrators: int = 1,
    open_loop_rhp_poles: int = 0,
    use_pcd: bool = False,
    omega: NDArray[np.float64] | None = None,
) -> LoopAnalysis:
    """Crossover, margins, resonance peak and Nyquist stability of an open loop ``fn``."""
    w = default_grid() if omega is None else omega
    loop = fn(w)
    phase = _unwrapped_phase(loop)
    # the branch: near -90 deg per integrator at the lowest frequency
    expected = -0.5 * math.pi * integrators
    phase = phase + 2.0 * math.pi * round((expected - phase[0]) / (2.0 * math.pi))
    wc = crossover_frequency(w, loop, fn)
    pm = None
    if wc is not None:
        pm = math.degrees(_phase_at(w, phase, wc, fn)) + 180.0
    below = np.nonzero((phase[:-1] >= -math.pi) & (phase[1:] < -math.pi))[0]
    w180: float | None = None
    gm: float | None = None
    if below.size:
        i = int(below[0])

        def ph(x: float) -> float:
            return _phase_at(w, phase, math.exp(x), fn) + math.pi

        w180 = float(math.exp(brentq(ph, math.log(w[i]), math.log(w[i + 1]))))
        gm = -20.0 * math.log10(abs(fn(np.array([w180]))[0]))
    m, wm = resonance_peak(w, loop, fn)
    z = nyquist_unstable_count(fn, integrators=integrators, open_loop_rhp_poles=open_loop_rhp_poles)
    return LoopAnalysis(
        crossover_rad_s=wc,
        phase_margin_deg=pm,
        phase_crossover_rad_s=w180,
        gain_margin_db=gm,
        resonance_peak=m,
        resonance_rad_s=wm,
        stable=z == 0,
        unstable_poles=z,
        use_pcd=use_pcd,
    )


def analyse_loop(
    config: ModelConfig,
    *,
    use_pcd: bool | None = None,
    pcd_variant: PCDVariant = "abs",
    pilot: PilotConfig | None = None,
    pcd: PCDConfig | None = None,
) -> LoopAnalysis:
    """:func:`loop_metrics` of a configuration's quasi-linear loop (linear actuator, PCD as its DF)."""
    c = pcd if pcd is not None else config.pcd
    with_pcd = (c is not None) if use_pcd is None else use_pcd
    fn = open_loop_function(config, use_pcd=with_pcd, pcd_variant=pcd_variant, pcd=c, pilot=pilot)
    return loop_metrics(
        fn,
        integrators=integrator_count(config.vehicle),
        open_loop_rhp_poles=_rhp_poles(config.vehicle),
        use_pcd=with_pcd,
    )
