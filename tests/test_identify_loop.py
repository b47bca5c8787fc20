"""Crossover and phase margin of the identified loop against python-control (delays by Pade)."""

from __future__ import annotations

import control
import numpy as np
import pytest

from pio_inspect.identify import PilotParams, loop_margins
from pio_inspect.loop import Vehicle


def _vehicle(num: tuple[float, ...], den: tuple[float, ...], delay_s: float) -> Vehicle:
    return Vehicle(num, den, delay_s)


@pytest.mark.parametrize(
    ("pilot", "num", "den", "delay"),
    [
        (PilotParams(0.25, 0.49, 0.6, 0.18), (29.1, 126.585), (1.0, 7.3, 25.6), 0.17),
        (PilotParams(0.6, 0.3, 0.3, 0.3), (10.0, 25.0), (1.0, 4.0, 16.0), 0.06),
        (PilotParams(1.0, 0.5, 0.2, 0.2), (3.0, 2.4), (1.0, 2.2, 2.0), 0.1),
    ],
)
def test_margins_match_python_control(
    pilot: PilotParams, num: tuple[float, ...], den: tuple[float, ...], delay: float
) -> None:
    wc, pm = loop_margins(pilot, _vehicle(num, den, delay))
    pn, pd = control.pade(pilot.tau_s + delay, 10)
    loop = (
        control.tf([pilot.kp * pilot.tl_s, pilot.kp], [pilot.ti_s, 1.0])
        * control.tf(list(num), list(den))
        * control.tf([1.0], [1.0, 0.0])
        * control.tf(pn, pd)
    )
    _, pm_ref, _, _, wc_ref, _ = control.stability_margins(loop, returnall=True)
    wcs = np.atleast_1d(wc_ref)
    i = int(np.argmin(wcs))
    assert wc == pytest.approx(float(wcs[i]), rel=1e-3)
    assert pm is not None
    assert pm == pytest.approx(float(np.atleast_1d(pm_ref)[i]), abs=0.2)


def test_paper_loop_sits_on_the_stability_boundary() -> None:
    """method.md section 5: with Kp = 0.6 the crossover is about 2.83 rad/s, the margin about -1 deg."""
    wc, pm = loop_margins(
        PilotParams(0.6, 0.49, 0.6, 0.18),
        _vehicle((29.1, 126.585), tuple(np.polymul([1.0, 7.3, 25.6], [0.076, 1.0])), 0.17),
    )
    assert wc == pytest.approx(2.83, abs=0.05)
    assert pm == pytest.approx(-1.0, abs=1.5)


def test_no_crossover_gives_none() -> None:
    wc, pm = loop_margins(
        PilotParams(1e-6, 0.0, 0.0, 0.1), _vehicle((1.0,), (1.0, 1.0), 0.0), band_rad_s=(1.0, 10.0)
    )
    assert wc is None
    assert pm is None
