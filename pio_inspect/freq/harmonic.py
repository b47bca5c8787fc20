"""Limit cycles by harmonic balance with the rate-limited actuator, and Duda's OLOP point.

Harmonic balance: with the rate-limited actuator replaced by its describing function
``N_act(A, w)`` (:func:`pio_inspect.freq.describing.actuator_df`, ``A`` the amplitude of the
actuator command) and the rest of the loop ``G_r(jw)`` (pilot, vehicle delay, vehicle,
integration), a limit cycle is a solution of ``N_act(A, w) G_r(jw) = -1``. With the paper's PCD
in the loop the PCD and the actuator are one element, driven by the stick (``A`` is then the
stick amplitude): the actuator sees the PCD's real output, jumps included, rather than its first
harmonic; two describing functions in series miss the cycle by up to a quarter in amplitude.
(The ``"envelope"`` PCD variant keeps separate describing functions.)
Candidates are the cells of an ``(A, w)`` grid where both the real and the imaginary parts of
``N_act G_r + 1`` change sign; all are polished together by Newton steps on the describing
function computed afresh (vectorised). A cycle is called *stable* when a slightly larger amplitude makes the
loop decay (the loop gain at the phase crossover drops below 1) and a slightly smaller one makes it
grow.

OLOP (Duda 1997; the procedure as recalled in docs/sources.md): inject a stick input at the pilot's
output with the loop closed (linear actuator); the onset frequency is the lowest where the actuator
output rate it causes reaches the rate limit for a given stick amplitude; the OLOP point is the open
loop ``L`` (the loop broken at the rate limiter is the same single-loop ``L``) at that frequency on a
Nichols chart. No boundary is applied here (none could be verified).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from ..config import ModelConfig
from .describing import PCDVariant, actuator_df, lead_lag_phase_rad, pcd_df
from .loop import (
    FrequencyFunction,
    open_loop_function,
    vehicle_attitude_function,
)

#: A describing function of amplitude [rad] and frequency [rad/s] (broadcasting).
DescribingFunction = Callable[..., NDArray[np.complex128]]

__all__ = [
    "DescribingFunction",
    "LimitCycle",
    "OlopPoint",
    "loop_without_actuator",
    "olop_point",
    "predict_limit_cycles",
]


@dataclass(frozen=True)
class LimitCycle:
    """A limit cycle predicted by harmonic balance.

    Attributes
    ----------
    frequency_rad_s
        Oscillation frequency. [rad/s]
    actuator_amplitude_rad
        Amplitude of the actuator command (the describing function's input). [rad]
    surface_amplitude_rad
        First-harmonic amplitude of the surface (actuator output). [rad]
    pitch_amplitude_rad
        First-harmonic amplitude of the pitch attitude (and of the error). [rad]
    stick_amplitude_rad
        First-harmonic amplitude of the pilot's output. [rad]
    describing_function
        ``N_act`` at the solution. [-]
    stable
        Whether neighbouring amplitudes return to this cycle.
    use_pcd
        Whether the PCD is in the loop.
    """

    frequency_rad_s: float
    actuator_amplitude_rad: float
    surface_amplitude_rad: float
    pitch_amplitude_rad: float
    stick_amplitude_rad: float
    describing_function: complex
    stable: bool
    use_pcd: bool

    def to_dict(self) -> dict[str, object]:
        return {
            "frequency_rad_s": self.frequency_rad_s,
            "actuator_amplitude_deg": math.degrees(self.actuator_amplitude_rad),
            "surface_amplitude_deg": math.degrees(self.surface_amplitude_rad),
            "pitch_amplitude_deg": math.degrees(self.pitch_amplitude_rad),
            "stick_amplitude_deg": math.degrees(self.stick_amplitude_rad),
            "stable": self.stable,
            "use_pcd": self.use_pcd,
        }


def loop_without_actuator(
    config: ModelConfig, *, use_pcd: bool | None = None, pcd_variant: PCDVariant = "abs"
) -> FrequencyFunction:
    """``G_r(jw)``: the open loop with the actuator taken out (to be closed by its DF)."""
    return open_loop_function(
        config,
        use_pcd=use_pcd,
        pcd_variant=pcd_variant,
        actuator_gain=lambda w: np.ones_like(w, dtype=complex),
    )


def predict_limit_cycles(
    config: ModelConfig,
    *,
    use_pcd: bool | None = None,
    pcd_variant: PCDVariant = "abs",
    omega_range_rad_s: tuple[float, float] = (0.5, 30.0),
    max_actuator_amplitude_rad: float = 0.5,
    grid: tuple[int, int] = (32, 28),
) -> tuple[LimitCycle, ...]:
    """All limit cycles harmonic balance finds in a configuration (none without a rate limit).

    Parameters
    ----------
    config
        The model; its actuator's ``rate_limit_rad_s`` is the limiter.
    use_pcd
        As in :func:`pio_inspect.freq.loop.open_loop_function`.
    pcd_variant
        The PCD's amplitude channel.
    omega_range_rad_s
        Frequencies searched. [rad/s]
    max_actuator_amplitude_rad
        Largest actuator-command amplitude searched. Deep in saturation the rate limiter's lag
        tends to 90 deg and, with the attitude integrator, nearly balances at every low frequency:
        a family of huge, slow "cycles" that no surface could fly. [rad]
    grid
        Frequency and amplitude points of the search grid.
    """
    rate = config.actuator.rate_limit_rad_s
    if rate is None:
        return ()
    T = config.actuator.time_constant_s
    with_pcd = (config.pcd is not None) if use_pcd is None else use_pcd
    pcd = config.pcd if with_pcd else None
    combined = pcd is not None and pcd_variant == "abs"
    if combined and pcd is not None:
        # the PCD and the actuator as one element, driven by the PCD's input (the stick)
        g_r = loop_without_actuator(config, use_pcd=False)
        t1, t2, kk = pcd.t1_s, pcd.t2_s, pcd.k

        def df(a: ArrayLike, om: ArrayLike, steps: int = 512) -> NDArray[np.complex128]:
            return actuator_df(
                a,
                om,
                T,
                rate,
                steps_per_period=steps,
                pcd_phase_rad=lead_lag_phase_rad(om, t1, t2),
                pcd_gain=kk,
            )

        def command_gain(om: float) -> float:
            return float(abs(pcd_df(om, t1, t2, kk)[()]))

    else:
        g_r = loop_without_actuator(config, use_pcd=with_pcd, pcd_variant=pcd_variant)

        def df(a: ArrayLike, om: ArrayLike, steps: int = 512) -> NDArray[np.complex128]:
            return actuator_df(a, om, T, rate, steps_per_period=steps)

        def command_gain(om: float) -> float:
            return 1.0

    w = np.logspace(math.log10(omega_range_rad_s[0]), math.log10(omega_range_rad_s[1]), grid[0])
    r = np.logspace(math.log10(0.9), math.log10(300.0), grid[1])  # A w / R
    W, Rr = np.meshgrid(w, r, indexing="ij")
    A = Rr * rate / W
    F = df(A, W, 256) * g_r(w)[:, None] + 1.0

    def changes(x: NDArray[np.float64]) -> NDArray[np.bool_]:
        s = np.sign(x)
        c = (s[:-1, :-1], s[1:, :-1], s[:-1, 1:], s[1:, 1:])
        return np.asarray((np.minimum.reduce(c) < 0) & (np.maximum.reduce(c) > 0))

    cells = np.argwhere(changes(F.real) & changes(F.imag))
    cells = cells[A[cells[:, 0], cells[:, 1]] <= max_actuator_amplitude_rad]
    if cells.size == 0:
        return ()
    v = np.stack(
        [
            0.5 * np.log(A[cells[:, 0], cells[:, 1]] * A[cells[:, 0] + 1, cells[:, 1] + 1]),
            0.5 * np.log(W[cells[:, 0], cells[:, 1]] * W[cells[:, 0] + 1, cells[:, 1] + 1]),
        ]
    )
    v, ok = _newton(v, df, g_r)
    found: list[tuple[float, float]] = []
    for i in np.nonzero(ok)[0]:
        a, om = float(math.exp(v[0, i])), float(math.exp(v[1, i]))
        if not omega_range_rad_s[0] <= om <= omega_range_rad_s[1]:
            continue
        if a * command_gain(om) > max_actuator_amplitude_rad:
            continue
        if all(abs(a / b - 1) > 1e-3 or abs(om / c - 1) > 1e-3 for b, c in found):
            found.append((a, om))
    out = []
    veh = vehicle_attitude_function(config.vehicle, None, include_actuator=False)
    for a, om in sorted(found, key=lambda t: t[0]):
        n = complex(df(a, om)[()])
        wa = np.array([om])
        surface = a * abs(n)
        if combined:
            stick, command = a, a * command_gain(om)
        else:
            pcd_gain = 1.0
            if pcd is not None:
                pcd_gain = float(abs(pcd_df(wa, pcd.t1_s, pcd.t2_s, pcd.k, pcd_variant)[0]))
            stick, command = a / pcd_gain, a
        out.append(
            LimitCycle(
                frequency_rad_s=om,
                actuator_amplitude_rad=command,
                surface_amplitude_rad=surface,
                pitch_amplitude_rad=surface * float(abs(veh(wa)[0])),
                stick_amplitude_rad=stick,
                describing_function=n,
                stable=_is_stable(a, om, df, g_r),
                use_pcd=with_pcd,
            )
        )
    return tuple(out)


def _newton(
    v: NDArray[np.float64], df: DescribingFunction, g_r: FrequencyFunction, iterations: int = 12
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Newton on ``N(A, w) G_r(jw) + 1 = 0`` in ``(log A, log w)``, all candidates at once.

    The Jacobian is by forward differences; every iteration is one vectorised describing-function
    evaluation of three points per candidate.
    """
    h = 1e-6
    ok = np.zeros(v.shape[1], dtype=bool)
    for _ in range(iterations):
        la = np.concatenate([v[0], v[0] + h, v[0]])
        lw = np.concatenate([v[1], v[1], v[1] + h])
        z = df(np.exp(la), np.exp(lw)) * g_r(np.exp(lw)) + 1.0
        m = v.shape[1]
        f0, fa, fw = z[:m], z[m : 2 * m], z[2 * m :]
        ja, jw = (fa - f0) / h, (fw - f0) / h
        det = ja.real * jw.imag - jw.real * ja.imag
        det = np.where(np.abs(det) > 1e-300, det, 1e-300)
        da = -(f0.real * jw.imag - jw.real * f0.imag) / det
        dw = -(ja.real * f0.imag - f0.real * ja.imag) / det
        step = np.maximum(np.abs(da), np.abs(dw))
        scale = np.where(step > 0.3, 0.3 / np.maximum(step, 1e-300), 1.0)
        ok = np.abs(f0) < 1e-7
        v = v + np.where(ok, 0.0, 1.0) * scale * np.stack([da, dw])
        if bool(np.all(ok)):
            break
    return v, ok


def _gains_at_phase_crossover(
    amplitudes: NDArray[np.float64], om: float, df: DescribingFunction, g_r: FrequencyFunction
) -> list[float | None]:
    """``|N G_r|`` where ``arg(N G_r)`` crosses -180 deg near ``om``, for each amplitude."""
    w = om * np.exp(np.linspace(-0.2, 0.2, 41))
    Am, Wm = np.meshgrid(amplitudes, w, indexing="ij")
    z = df(Am, Wm) * g_r(w)[None, :]
    out: list[float | None] = []
    for row in z:
        ph = np.angle(-row)
        idx = np.nonzero((ph[:-1] * ph[1:] <= 0) & (np.abs(ph[:-1] - ph[1:]) < 1.0))[0]
        if idx.size == 0:
            out.append(None)
            continue
        i = int(idx[np.argmin(np.abs(w[idx] - om))])
        t = ph[i] / (ph[i] - ph[i + 1]) if ph[i] != ph[i + 1] else 0.0
        out.append(float(abs(row[i]) * (abs(row[i + 1]) / abs(row[i])) ** t))
    return out


def _is_stable(a: float, om: float, df: DescribingFunction, g_r: FrequencyFunction) -> bool:
    up, down = _gains_at_phase_crossover(np.array([a * 1.05, a / 1.05]), om, df, g_r)
    return up is not None and down is not None and up < 1.0 < down


@dataclass(frozen=True)
class OlopPoint:
    """Duda's open-loop onset point.

    Attributes
    ----------
    stick_amplitude_rad
        The stick amplitude it was computed for. [rad]
    onset_frequency_rad_s
        Lowest frequency where the actuator output rate reaches the limit. [rad/s]
    phase_deg
        Phase of the open loop there, in (-360, 0]. [deg]
    gain_db
        Gain of the open loop there. [dB]
    """

    stick_amplitude_rad: float
    onset_frequency_rad_s: float
    phase_deg: float
    gain_db: float

    def to_dict(self) -> dict[str, object]:
        return {
            "stick_amplitude_deg": math.degrees(self.stick_amplitude_rad),
            "onset_frequency_rad_s": self.onset_frequency_rad_s,
            "phase_deg": self.phase_deg,
            "gain_db": self.gain_db,
        }


def olop_point(
    config: ModelConfig,
    stick_amplitude_rad: float,
    *,
    use_pcd: bool | None = None,
    omega_range_rad_s: tuple[float, float] = (0.05, 50.0),
) -> OlopPoint | None:
    """The OLOP point for a stick amplitude, or None (no rate limit, or the limit is never reached).

    Parameters
    ----------
    config
        The model; the actuator's rate limit is the limiter.
    stick_amplitude_rad
        Amplitude of the stick input injected at the pilot's output. [rad]
    use_pcd
        As in :func:`pio_inspect.freq.loop.open_loop_function`.
    """
    rate = config.actuator.rate_limit_rad_s
    if rate is None:
        return None
    if not stick_amplitude_rad > 0:
        raise ValueError(f"stick_amplitude_rad must be greater than zero, got {stick_amplitude_rad}")
    with_pcd = (config.pcd is not None) if use_pcd is None else use_pcd
    loop = open_loop_function(config, use_pcd=with_pcd)
    T = config.actuator.time_constant_s
    tau_v = config.vehicle.delay_s

    def rate_gain(w: NDArray[np.float64]) -> NDArray[np.float64]:
        # stick -> actuator output rate, loop closed: jw N_pcd e^{-jw tau_v} / ((1 + jw T)(1 + L))
        g = 1j * w * np.exp(-1j * w * tau_v) / ((1.0 + 1j * w * T) * (1.0 + loop(w)))
        if with_pcd and config.pcd is not None:
            c = config.pcd
            g = g * pcd_df(w, c.t1_s, c.t2_s, c.k)
        return np.asarray(np.abs(g) * stick_amplitude_rad, dtype=float)

    w = np.logspace(math.log10(omega_range_rad_s[0]), math.log10(omega_range_rad_s[1]), 2000)
    excess = np.log(rate_gain(w) / rate)
    idx = np.nonzero((excess[:-1] < 0) & (excess[1:] >= 0))[0]
    if excess[0] >= 0:
        w_on = float(w[0])
    elif idx.size == 0:
        return None
    else:
        i = int(idx[0])
        w_on = float(
            math.exp(
                brentq(
                    lambda x: float(np.log(rate_gain(np.array([math.exp(x)]))[0] / rate)),
                    math.log(w[i]),
                    math.log(w[i + 1]),
                )
            )
        )
    z = complex(loop(np.array([w_on]))[0])
    phase = math.degrees(math.atan2(z.imag, z.real))
    if phase > 0:
        phase -= 360.0
    return OlopPoint(
        stick_amplitude_rad=float(stick_amplitude_rad),
        onset_frequency_rad_s=w_on,
        phase_deg=phase,
        gain_db=20.0 * math.log10(abs(z)),
    )
