"""The pilot's one time simulation (:meth:`Pilot.simulate`): the compiled loop's first-order hold.

Checked against scipy's own first-order-hold simulation (``scipy.signal.lsim``, a matrix
exponential: exact for an input linear between samples), against the compiled loop's recursion
written out plainly, and against the Tustin discretisation the identification used before (kept
here only as a reference: the two agree to well under a percent in the pilot's band).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from pio_inspect.identify.pilot import simulate_pilot
from pio_inspect.loop import Pilot
from pio_inspect.loop.discrete import lead_lag, lead_lag_filter

DT = 0.02
T = np.arange(0.0, 40.0, DT)


def _error(seed: int) -> np.ndarray:
    """Pilot-band content, starting at rest (zero) so that every simulation starts at rest."""
    rng = np.random.default_rng(seed)
    e = np.zeros(T.size)
    for w in (0.7, 1.9, 3.7, 6.1):
        e += rng.uniform(0.2, 1.0) * np.sin(w * T + rng.uniform(0, 2 * np.pi))
    return e * np.clip(T / 5.0, 0.0, 1.0) ** 2  # a smooth start from zero


@pytest.mark.parametrize(
    ("kp", "tl", "ti", "tau"),
    [(0.6, 0.49, 0.6, 0.18), (1.7, 0.43, 0.001, 0.2), (0.3, 0.0, 0.3, 0.1), (0.9, 1.2, 0.15, 0.0)],
)
def test_simulate_is_scipys_first_order_hold(kp: float, tl: float, ti: float, tau: float) -> None:
    e = _error(1)
    p = Pilot(kp, tl, ti, tau)
    ours = p.simulate(e, DT)
    # scipy's FOH of Kp (TL s + 1)/(TI s + 1) on the delayed error (tau a multiple of DT here)
    n = round(tau / DT)
    delayed = np.concatenate([np.zeros(n), e[: e.size - n]])
    num = [kp * tl, kp] if tl > 0 else [kp]
    _, ref, _ = signal.lsim((num, [ti, 1.0]), delayed, T, interp=True)
    np.testing.assert_allclose(ours, ref, atol=1e-9 * np.max(np.abs(ref)))
    assert np.array_equal(simulate_pilot(p, e, DT), ours)


def test_lead_lag_filter_is_the_compiled_loops_recursion() -> None:
    """The kernel's step 4 (s = phi s + g0 e[k-1] + g1 e[k]; r e + (1 - r) s), from steady state."""
    e = _error(2) + 0.3
    a, b = 0.45, 0.25
    ll = lead_lag(a, b, DT)
    s, prev = e[0], e[0]
    plain = np.empty(e.size)
    for k, x in enumerate(e):
        if k > 0:
            s = ll.phi * s + ll.g0 * prev + ll.g1 * x
        prev = x
        plain[k] = ll.r * x + (1.0 - ll.r) * s
    np.testing.assert_allclose(lead_lag_filter(e, a, b, DT), plain, rtol=0, atol=1e-12)
    assert lead_lag_filter(e, a, b, DT)[0] == pytest.approx(e[0])  # at rest on the first sample


def test_the_tustin_reference_differs_by_under_a_percent_in_the_pilot_band() -> None:
    """The bilinear rule the identification used before: the same pilot, a different discretisation."""
    e = _error(3)
    p = Pilot(0.6, 0.49, 0.6, 0.18)
    foh = p.simulate(e, DT)
    n = round(p.tau_s / DT)
    delayed = np.concatenate([np.zeros(n), e[: e.size - n]])
    num, den, _ = signal.cont2discrete(([p.kp * p.tl_s, p.kp], [p.ti_s, 1.0]), DT, method="bilinear")
    tustin = signal.lfilter(np.ravel(num), den, delayed)
    gap = np.max(np.abs(foh - tustin)) / np.max(np.abs(foh))
    assert 1e-6 < gap < 0.01
