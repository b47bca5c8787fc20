"""The one discretisation of the loop's first-order blocks (first-order hold), and a sampled delay.

Every first-order block of the loop (the pilot's lead-lag, the actuator's lag, the PCD's filter W)
is discretised assuming its input varies linearly between samples (first-order hold, as
:func:`control.forced_response` assumes), exact for a piecewise-linear input and second-order
accurate in the step:

- a first-order low-pass ``1/(b s + 1)``: ``s[k] = phi s[k-1] + g0 x[k-1] + g1 x[k]``
  (:func:`low_pass`);
- a lead-lag ``(a s + 1)/(b s + 1) = r + (1 - r)/(b s + 1)`` with ``r = a/b`` (:func:`lead_lag`).

The compiled loop (:mod:`pio_inspect.sim.kernel`) runs these recursions sample by sample inside
the loop; :func:`lead_lag_filter` runs the same recursion over a whole sampled signal (the pilot's
time simulation in the identification, the what-if's remnant and the report's pilot-fit chart).
A pure delay of a sampled signal is :func:`fractional_delay` (linear interpolation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import signal

__all__ = ["LeadLag", "fractional_delay", "lead_lag", "lead_lag_filter", "low_pass"]


@dataclass(frozen=True)
class LeadLag:
    """A discretised ``(a s + 1)/(b s + 1)``: output ``r x[k] + (1 - r) s[k]``.

    Attributes
    ----------
    r
        Direct feed-through ``a/b`` (1 for a pure gain). [-]
    phi, g0, g1
        First-order-hold coefficients of the low-pass state ``s``. [-]
    """

    r: float
    phi: float
    g0: float
    g1: float


def low_pass(b_s: float, dt_s: float) -> tuple[float, float, float]:
    """FOH coefficients ``(phi, g0, g1)`` of ``1/(b s + 1)`` for step ``dt_s``.

    With ``x`` linear over the step, ``s(t+h) = phi s(t) + g0 x(t) + g1 x(t+h)`` exactly, where
    ``phi = exp(-h/b)``, ``g1 = 1 - (b/h)(1 - phi)`` and ``g0 = (1 - phi) - g1``.
    """
    if b_s <= 0:
        return 0.0, 0.0, 1.0  # no lag: s follows x
    phi = math.exp(-dt_s / b_s)
    one_minus = -math.expm1(-dt_s / b_s)
    g1 = 1.0 - (b_s / dt_s) * one_minus
    g0 = one_minus - g1
    return phi, g0, g1


def lead_lag(a_s: float, b_s: float, dt_s: float) -> LeadLag:
    """Discretise ``(a s + 1)/(b s + 1)``.

    Raises
    ------
    ValueError
        If ``b_s == 0 < a_s`` (a pure lead is improper and cannot be simulated).
    """
    if b_s == 0.0:
        if a_s != 0.0:
            raise ValueError(
                f"the lead-lag ({a_s} s + 1)/({b_s} s + 1) is improper: the lag must be > 0 "
                "when the lead is"
            )
        return LeadLag(r=1.0, phi=0.0, g0=0.0, g1=1.0)
    phi, g0, g1 = low_pass(b_s, dt_s)
    return LeadLag(r=a_s / b_s, phi=phi, g0=g0, g1=g1)


def lead_lag_filter(x: NDArray[np.float64], a_s: float, b_s: float, dt_s: float) -> NDArray[np.float64]:
    """``(a s + 1)/(b s + 1)`` of the sampled ``x``, from the steady state at ``x[0]``. [unit of x]

    The recursion of :func:`lead_lag` (the compiled loop's), over the whole signal: the low-pass
    state ``s`` by :func:`scipy.signal.lfilter`, the output ``r x + (1 - r) s``.
    """
    ll = lead_lag(a_s, b_s, dt_s)
    xs = np.asarray(x, dtype=float)
    if ll.r == 1.0 or xs.size == 0:
        return xs.copy()
    # s[k] = phi s[k-1] + g1 x[k] + g0 x[k-1]; at rest on x[0] the state is x[0] (unit DC gain)
    s, _ = signal.lfilter([ll.g1, ll.g0], [1.0, -ll.phi], xs, zi=[(1.0 - ll.g1) * xs[0]])
    return np.asarray(ll.r * xs + (1.0 - ll.r) * s, dtype=float)


def fractional_delay(x: NDArray[np.float64], dt_s: float, delay_s: float) -> NDArray[np.float64]:
    """``x`` delayed by ``delay_s`` (fractional, linear interpolation; the first value is held).
    [same unit]"""
    if delay_s <= 0.0:
        return x
    n = np.arange(x.size, dtype=float) - delay_s / dt_s
    return np.asarray(np.interp(n, np.arange(x.size, dtype=float), x), dtype=float)
