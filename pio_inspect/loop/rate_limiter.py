"""A phase-compensated rate limiter in the command path (the Gripen scheme and its relatives).

A plain rate limiter lags because its output turns only when it meets its input again, a good
while after the input has turned; in a rate-saturated PIO this lag (up to 90 deg) is what closes the
loop. The phase-compensated rate limiter of the JAS 39 Gripen's flight-control software
(Rundqwist and Hillgren, "Phase compensation of rate limiters in JAS 39 Gripen", AIAA-96-3368,
1996; Saab's patent EP 0 772 803) makes its output turn when the *input* turns. What is
implemented here is the switching form of that idea as later written down with a bias guard
(US patent 7,627,403, "bias correcting phase compensating rate limiter"), and as compared with
other rate-limit compensation schemes by Gatley, Turner, Postlethwaite and Kumar (Aerospace
Science and Technology 10, 2006); Hanke's and Duda's describing-function analyses of rate limiters
(Duda, "Prediction of pilot-in-the-loop oscillations due to rate saturation", J. Guidance 20, 1997)
are the frame of the derivation below. Each step ``k`` (input ``x``, output ``y``, limit ``R``):

- if the step to the input is within ``R dt``, the output is the input (no limiting);
- otherwise the output moves by ``R dt`` towards the input, *unless* the input is moving away
  from the output (``dx`` opposite to ``x - y``) and moving the output with the input brings it
  towards neutral (``dx`` opposite to ``y``): then it moves by ``R dt`` in the input's direction.

The guard towards neutral keeps the output from drifting off (a pure "follow the input's
direction" rule has no restoring force on its mean).

Where it sits: software, ahead of the physical actuator, whose own rate limit stays in the loop.
Its limit is :data:`LIMIT_SHARE` (99.9%) of the actuator's: at most the actuator's so that the
actuator, fed a command whose rate is already within its limit, never reaches its own lagging
limiter (a first-order lag of a rate-bounded signal keeps the bound), and no lower so that no
surface rate the airframe has is given away; the 0.1% keeps the rounding of the discrete lag from
touching the physical limit.

Describing function (input ``A sin(w t)``, ``r = A w / R``; derived in docs/correctors.md):

- ``r <= 1``: 1 (no limiting);
- ``1 < r < r*`` with ``r* = sqrt(1 + pi^2/4)``: the output catches its input before the input's
  peak, so the reversal never fires and the element is the plain rate limiter, whose describing
  function in this mixed regime is computed from its piecewise steady state
  (:func:`plain_rate_limiter_df`);
- ``r >= r*``: the output is a triangle of slope ``R`` turning at the input's peaks, in phase with
  the input: ``N = 4/(pi r)``, **no phase lag**; the plain limiter's is ``4/(pi r)`` with a lag of
  ``arccos(pi/(2 r))``.

(This is the steady state reached by a slowly growing oscillation; started abruptly above
``r = pi/2`` the element can also settle on the in-phase triangle.)
"""

from __future__ import annotations

import math
from collections.abc import Mapping, MutableSequence, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .compensator import CompensatorError, StepFunction
from .registry import LoopSetting, corrector, from_dataclass

if TYPE_CHECKING:
    from ..config import ModelConfig

__all__ = [
    "COMPENSATION_ONSET",
    "LIMIT_SHARE",
    "TRIANGLE_ONSET",
    "PCRLCycle",
    "PhaseCompensatedRateLimiter",
    "compensated_onset",
    "pcrl_df",
    "pcrl_kernel_step",
    "pcrl_limit_cycle",
    "pcrl_series",
    "pcrl_step",
    "plain_rate_limiter_df",
]

#: The software limit as a share of the physical actuator's (module docstring). [-]
LIMIT_SHARE = 0.999
#: ``A w / R`` above which the plain limiter's output is a full triangle. [-]
TRIANGLE_ONSET = math.sqrt(1.0 + math.pi**2 / 4.0)


def pcrl_kernel_step(
    c: Sequence[float], s: MutableSequence[float], x: float, x_prev: float, k: int
) -> float:
    """The limiter's step (module docstring): ``c[0] = R dt``, ``s[0]`` its output at the last step.

    The one implementation, for the compiled loop, ``fly`` and :func:`pcrl_step`.
    """
    rate_step = c[0]
    y = s[0]
    d = x - y
    if -rate_step <= d <= rate_step:
        s[0] = x
        return x
    dx = x - x_prev
    up = d > 0.0
    if dx != 0.0 and (dx > 0.0) != up and (dx > 0.0) != (y > 0.0):
        up = dx > 0.0
    y = y + rate_step if up else y - rate_step
    s[0] = y
    return y


def pcrl_step(y: float, x: float, x_prev: float, rate_step: float) -> float:
    """One step of the phase-compensated rate limiter (:func:`pcrl_kernel_step`).

    Parameters
    ----------
    y
        Output at the previous step.
    x, x_prev
        Input at this and the previous step.
    rate_step
        ``R dt``: the largest step of the output.

    Returns
    -------
    float
        The output at this step.
    """
    return pcrl_kernel_step([rate_step], [y], x, x_prev, 1)


def pcrl_series(x: ArrayLike, dt_s: float, rate_limit: float) -> NDArray[np.float64]:
    """The limiter's output for an input series from rest (:func:`pcrl_step` at each sample)."""
    xs = np.asarray(x, dtype=float)
    out = np.zeros_like(xs)
    c = [rate_limit * dt_s]
    state = [0.0]
    prev = 0.0
    for i, v in enumerate(xs.tolist()):
        out[i] = pcrl_kernel_step(c, state, v, prev, i)
        prev = v
    return out


def _plain_meet(r: float) -> tuple[float, float]:
    """The plain limiter's mixed regime (A = 1): where tracking is lost and where it is regained.

    Tracking is lost on the rising side where the input's slope reaches the limit,
    ``theta_0 = -arccos(1/r)``; the output then ramps at slope ``1/r`` (per radian) until it meets
    the input again at ``theta_1`` (before ``theta_0 + pi`` in the mixed regime). [rad]
    """
    from scipy.optimize import brentq

    c = 1.0 / r
    start = -math.acos(c)
    s0 = math.sin(start)

    def gap(th: float) -> float:
        return s0 + c * (th - start) - math.sin(th)

    return start, float(brentq(gap, start + 1e-6, start + math.pi))


def _mixed_harmonic(r: float, points: int = 4096) -> complex:
    """First harmonic over amplitude of the plain limiter's mixed-regime steady state."""
    start, meet = _plain_meet(r)
    c = 1.0 / r
    # one half period from ``start``: the ramp to ``meet``, then the input itself; the other
    # half is its negative (half-wave antisymmetry)
    th = start + np.arange(points) * (math.pi / points)
    y = np.where(th < meet, math.sin(start) + c * (th - start), np.sin(th))
    b1 = 2.0 / points * float(np.sum(y * np.sin(th)))
    a1 = 2.0 / points * float(np.sum(y * np.cos(th)))
    return complex(b1, a1)


def compensated_onset() -> float:
    """``r`` above which the plain limiter's output meets its input only after the input's peak
    (the root of the meeting point minus ``pi/2``)."""
    from scipy.optimize import brentq

    return float(brentq(lambda r: _plain_meet(r)[1] - math.pi / 2, 1.0 + 1e-6, TRIANGLE_ONSET - 1e-9))


#: ``A w / R`` above which the compensation fires (the output has not met the input by its peak):
#: :func:`compensated_onset`, computed once (tests check the two agree).
COMPENSATION_ONSET = 1.380050139689301


def _simulated_harmonic(r: float, periods: int = 40, steps: int = 4000) -> complex:
    """First harmonic over amplitude of :func:`pcrl_step`'s steady state (A = 1, w = 1, R = 1/r),
    the amplitude grown over the first half of the run."""
    dt = 2 * math.pi / steps
    th = np.arange(periods * steps) * dt
    grow = np.clip(th / (0.5 * periods * 2 * math.pi), 0.0, 1.0)
    y = pcrl_series(grow * np.sin(th), dt, 1.0 / r)
    seg, ph = y[-steps:], th[-steps:]
    return complex(
        2.0 / steps * float(np.sum(seg * np.sin(ph))), 2.0 / steps * float(np.sum(seg * np.cos(ph)))
    )


def plain_rate_limiter_df(
    amplitude: ArrayLike, omega_rad_s: ArrayLike, rate_limit: float
) -> NDArray[np.complex128]:
    """Describing function of the plain (pure) rate limiter: 1, its mixed regime, its triangle."""
    r = np.asarray(amplitude, dtype=float) * np.asarray(omega_rad_s, dtype=float) / float(rate_limit)
    out = np.ones(r.shape, dtype=complex)
    for idx, v in np.ndenumerate(r):
        if v >= TRIANGLE_ONSET:
            lag = math.acos(math.pi / (2 * v))
            out[idx] = 4.0 / (math.pi * v) * complex(math.cos(lag), -math.sin(lag))
        elif v > 1.0:
            out[idx] = _mixed_harmonic(float(v))
    return out


def pcrl_df(amplitude: ArrayLike, omega_rad_s: ArrayLike, rate_limit: float) -> NDArray[np.complex128]:
    """Describing function of the phase-compensated rate limiter (module docstring).

    Up to :data:`COMPENSATION_ONSET` the plain limiter's; from ``r = pi/2`` the in-phase triangle
    ``4/(pi r)``; in between (where the output turns at the input's peak but the triangle would
    overshoot the input) the simulated steady state of :func:`pcrl_step`.
    """
    r = np.asarray(amplitude, dtype=float) * np.asarray(omega_rad_s, dtype=float) / float(rate_limit)
    out = np.ones(r.shape, dtype=complex)
    for idx, v in np.ndenumerate(r):
        if v >= math.pi / 2:
            out[idx] = complex(4.0 / (math.pi * v), 0.0)
        elif v > COMPENSATION_ONSET:
            out[idx] = _simulated_harmonic(float(v))
        elif v > 1.0:
            out[idx] = _mixed_harmonic(float(v))
    return out


@dataclass(frozen=True)
class PCRLCycle:
    """The limit cycle of a loop with the phase-compensated rate limiter (:func:`pcrl_limit_cycle`).

    Attributes
    ----------
    frequency_rad_s
        The linear loop's phase crossover. [rad/s]
    input_amplitude
        Amplitude of the limiter's input (the pilot's output), in the loop's command units.
    pitch_amplitude_rad
        Amplitude of the attitude error (the attitude's oscillation). [rad]
    """

    frequency_rad_s: float
    input_amplitude: float
    pitch_amplitude_rad: float


def pcrl_limit_cycle(config: ModelConfig, limiter: PhaseCompensatedRateLimiter) -> PCRLCycle | None:
    """Harmonic balance of ``config``'s loop (without its PCD, linear actuator) with ``limiter``.

    The limiter's describing function is real and at most 1 (in its triangle regime
    ``4/(pi r)``), so a cycle needs the linear open loop ``L`` to cross the negative real axis
    outside -1: at the phase crossover ``w180`` with ``|L(j w180)| > 1`` (a loop that is linearly
    unstable there). The limiter's input amplitude then solves ``N = 1/|L(j w180)|``:
    ``r = 4 |L| / pi``, ``A = r R / w180``; the attitude error's amplitude is ``A / |Wp(j w180)|``.
    None where there is no such crossover or no limit. (The rate limiter keeps the physical
    actuator off its own limit, so the actuator stays linear.)
    """
    from scipy.optimize import brentq

    from ..freq.loop import open_loop_function, pilot_response

    rate = limiter.rate_limit_per_s
    if rate is None:
        return None
    fn = open_loop_function(config, use_pcd=False)
    w = np.geomspace(0.1, 50.0, 6000)
    ph = np.unwrap(np.angle(fn(w)))
    ph = ph - 2 * math.pi * round((ph[0] + 0.5 * math.pi) / (2 * math.pi))  # the integrator's -90
    idx = np.nonzero((ph[:-1] >= -math.pi) & (ph[1:] < -math.pi))[0]
    if idx.size == 0:
        return None
    i = int(idx[0])
    w180 = float(
        brentq(lambda x: float(np.interp(x, w[i : i + 2], ph[i : i + 2])) + math.pi, w[i], w[i + 1])
    )
    gain = float(abs(fn(np.array([w180]))[0]))
    if gain <= 1.0:
        return None
    r = 4.0 * gain / math.pi
    amp = r * rate / w180
    wp = float(abs(pilot_response(config.pilot, np.array([w180]))[0]))
    return PCRLCycle(w180, amp, amp / wp)


@dataclass(frozen=True)
class PhaseCompensatedRateLimiter:
    """The phase-compensated rate limiter (module docstring) with output rate limit ``R``.

    Attributes
    ----------
    rate_limit_per_s
        ``R`` in the loop's command units per second (rad/s, or normalised stick per s); None for
        no limit (the element passes its input through). [rad/s]

    Raises
    ------
    CompensatorError
        For a limit that is not finite and above zero.
    """

    rate_limit_per_s: float | None

    def __post_init__(self) -> None:
        r = self.rate_limit_per_s
        if r is not None and (
            isinstance(r, bool) or not isinstance(r, int | float) or not math.isfinite(r) or r <= 0
        ):
            raise CompensatorError(
                "phase_compensated_rate_limiter",
                "rate_limit_per_s",
                f"must be a finite number above zero (or none), got {r!r}.",
            )

    @classmethod
    def for_actuator(cls, actuator_rate_limit: float | None) -> PhaseCompensatedRateLimiter:
        """The limiter at :data:`LIMIT_SHARE` of the physical actuator's limit."""
        return cls(None if actuator_rate_limit is None else LIMIT_SHARE * actuator_rate_limit)

    @property
    def name(self) -> str:
        return "phase_compensated_rate_limiter"

    @property
    def label(self) -> str:
        if self.rate_limit_per_s is None:
            return "phase-compensated rate limiter (no rate limit to compensate)"
        return f"phase-compensated rate limiter at {self.rate_limit_per_s:.3g} /s"

    @property
    def kernel_step(self) -> StepFunction:
        return pcrl_kernel_step

    def params(self) -> dict[str, float | None]:
        return {"rate_limit_per_s": self.rate_limit_per_s, "limit_share": LIMIT_SHARE}

    def kernel_params(self, dt_s: float) -> tuple[float, ...]:
        r = math.inf if self.rate_limit_per_s is None else self.rate_limit_per_s
        return (r * dt_s,)

    def describing_function(
        self, omega_rad_s: ArrayLike, amplitude_rad: ArrayLike | None = None
    ) -> NDArray[np.complex128]:
        w = np.asarray(omega_rad_s, dtype=float)
        if self.rate_limit_per_s is None or amplitude_rad is None:
            shape = np.broadcast(w, np.asarray(0.0 if amplitude_rad is None else amplitude_rad)).shape
            return np.ones(shape, dtype=complex)
        return pcrl_df(amplitude_rad, w, self.rate_limit_per_s)


def _build(params: Mapping[str, float], setting: LoopSetting) -> PhaseCompensatedRateLimiter:
    if not params:
        return PhaseCompensatedRateLimiter.for_actuator(setting.rate_limit_rad_s)
    return from_dataclass(PhaseCompensatedRateLimiter, "phase_compensated_rate_limiter", params)


@corrector(
    "phase_compensated_rate_limiter",
    summary="the Gripen-style rate limiter ahead of the actuator, at 99.9% of its rate limit",
    build=_build,
    order=30,
    default=True,
)
def _setup(setting: LoopSetting) -> tuple[PhaseCompensatedRateLimiter, str]:
    rate = setting.rate_limit_rad_s
    where = (
        "no rate limit in the loop: it passes the command through"
        if rate is None
        else f"ahead of the actuator, at {100 * LIMIT_SHARE:g}% of its rate limit"
    )
    return PhaseCompensatedRateLimiter.for_actuator(rate), where
