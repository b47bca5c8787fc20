"""Crossover and phase margin of an open loop given as a frequency function (numpy and scipy only).

The one place where a loop's crossover (the lowest frequency where ``|L|`` falls through 1) and its
phase margin (``180 deg + arg L`` there, the phase unwrapped continuously from low frequency) are
computed: :mod:`pio_inspect.freq.loop` (the model commands) and :mod:`pio_inspect.identify.loop`
(the identified loop of ``analyse``) both call it.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

__all__ = ["crossover_and_margin", "crossover_frequency", "phase_at", "unwrapped_phase"]

#: A frequency response: frequencies [rad/s] in, complex values out.
FrequencyFunction = Callable[[NDArray[np.float64]], NDArray[np.complex128]]


def crossover_frequency(
    omega: NDArray[np.float64], loop: NDArray[np.complex128], fn: FrequencyFunction | None = None
) -> float | None:
    """Lowest frequency where ``|L|`` falls through 1 (refined with ``fn`` when given). [rad/s]"""
    mag = np.log(np.abs(loop))
    idx = np.nonzero((mag[:-1] >= 0.0) & (mag[1:] < 0.0))[0]
    if idx.size == 0:
        return None
    i = int(idx[0])
    lw = np.log(omega[i : i + 2])
    if fn is None:
        t = mag[i] / (mag[i] - mag[i + 1])
        return float(np.exp(lw[0] + t * (lw[1] - lw[0])))
    return float(
        math.exp(brentq(lambda x: float(np.log(np.abs(fn(np.array([math.exp(x)]))[0]))), lw[0], lw[1]))
    )


def unwrapped_phase(loop: NDArray[np.complex128]) -> NDArray[np.float64]:
    return np.asarray(np.unwrap(np.angle(loop)), dtype=float)


def phase_at(
    omega: NDArray[np.float64], phase: NDArray[np.float64], w: float, fn: FrequencyFunction
) -> float:
    """Unwrapped phase at ``w``, continued from the grid point just below it. [rad]"""
    i = max(int(np.searchsorted(omega, w)) - 1, 0)
    z = fn(np.array([w]))[0]
    return float(phase[i] + np.angle(z * np.exp(-1j * phase[i])))


def crossover_and_margin(
    fn: FrequencyFunction, omega: NDArray[np.float64], branch_integrators: int | None = None
) -> tuple[float | None, float | None]:
    """Crossover [rad/s] and phase margin [deg] of ``fn`` on the grid ``omega`` (refined between
    grid points); (None, None) without a crossover on the grid.

    ``branch_integrators`` puts the unwrapped phase's lowest-frequency value near
    ``-90 deg`` per integrator (None: the principal value there).
    """
    w = np.asarray(omega, dtype=float)
    loop = fn(w)
    wc = crossover_frequency(w, loop, fn)
    if wc is None:
        return None, None
    phase = unwrapped_phase(loop)
    if branch_integrators is not None:
        expected = -0.5 * math.pi * branch_integrators
        phase = phase + 2.0 * math.pi * round((expected - phase[0]) / (2.0 * math.pi))
    return wc, math.degrees(phase_at(w, phase, wc, fn)) + 180.0
