"""Accuracy on simulated sessions (pio_inspect.sim) with known pilot, vehicle and actuator.

The issue's targets: Kp within 10%, tau within 20 ms, pilot and vehicle frequency responses within
1 dB and 10 deg over 0.5-5 rad/s, the rate limit within 10%, the saturated share within a few
percent of the simulator's own count. These cases (vehicles, pilots, seeds) are not the held-out
ones of benchmarks/eval_identification.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pio_inspect.analysis import AnalyseOptions, analyse_record
from pio_inspect.identify import PilotParams, pilot_response
from pio_inspect.identify.lti import freqresp
from pio_inspect.identify.synthetic import SyntheticCase, simulate_case

pytestmark = pytest.mark.slow  # about 40 s: five simulated 120-s sessions analysed

PAPER = ((29.1, 126.585), (1.0, 7.3, 25.6), 0.17, 0.076)
AGILE = ((10.0, 25.0), (1.0, 4.0, 16.0), 0.06, 0.04)
SLOW = ((3.0, 2.4), (1.0, 2.2, 2.0), 0.10, 0.10)
BAND = np.geomspace(0.5, 5.0, 30)


def _case(name: str, v: tuple, p: tuple[float, float, float, float], **kw: object) -> SyntheticCase:
    num, den, vd, ta = v
    return SyntheticCase(name, num, den, vd, ta, *p, **kw)  # type: ignore[arg-type]


CASES = [
    _case("paper-sines-50", PAPER, (0.25, 0.49, 0.6, 0.18), rate_hz=50, seed=1),
    _case("agile-sines-20", AGILE, (0.8, 0.4, 0.3, 0.2), rate_hz=20, seed=2),
    _case("slow-sines-400", SLOW, (0.8, 0.4, 0.2, 0.22), rate_hz=400, seed=3, duration_s=90.0),
    _case("paper-steps-100", PAPER, (0.2, 0.3, 0.15, 0.22), rate_hz=100, target="steps", seed=4),
    _case("paper-sines-rl-50", PAPER, (0.25, 0.49, 0.6, 0.18), rate_hz=50, rate_limit_share=0.6, seed=5),
]


def _errors(fit_h: np.ndarray, true_h: np.ndarray) -> tuple[float, float]:
    ratio = fit_h / true_h
    return float(np.max(np.abs(20 * np.log10(np.abs(ratio))))), float(
        np.max(np.abs(np.angle(ratio, deg=True)))
    )


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_pilot_vehicle_and_saturation_against_the_simulator(case: SyntheticCase) -> None:
    session = simulate_case(case)
    result = analyse_record(session.record, AnalyseOptions(sliding_window_s=0, whatif=False))
    p = result.pilot_model
    assert p is not None
    expected = "frequency-domain" if case.target == "sines" else "time-domain"
    assert p.method == expected
    # the reported one-sigma uncertainty covers the error
    assert abs(p.params.kp - case.kp) < 2.5 * p.std.kp + 0.02 * case.kp
    assert abs(p.params.tau_s - case.tau_s) < 2.5 * p.std.tau_s + 0.005
    # the targets
    assert p.params.kp == pytest.approx(case.kp, rel=0.10)
    assert abs(p.params.tau_s - case.tau_s) < 0.020
    db, deg = _errors(
        pilot_response(p.params, BAND),
        pilot_response(PilotParams(case.kp, case.tl_s, case.ti_s, case.tau_s), BAND),
    )
    assert db < 1.0
    assert deg < 10.0
    assert p.crossover_rad_s is not None
    assert p.phase_margin_deg is not None

    v = result.vehicle_model
    assert v is not None
    true_v = freqresp(
        case.num, np.polymul(case.den, [case.actuator_tc_s, 1.0]), case.vehicle_delay_s, BAND
    )
    db, deg = _errors(v.response(BAND), true_v)
    assert db < 1.0
    assert deg < 10.0
    assert v.actuator is not None
    assert v.actuator.time_constant_s == pytest.approx(case.actuator_tc_s, rel=0.1)

    s = result.rate_saturation
    assert s is not None
    if session.rate_limit_rad_s is None:
        assert s.rate_limit_per_s is None
        assert s.saturated_fraction == 0.0
    else:
        assert session.saturated_fraction > 0.02
        assert s.rate_limit_per_s is not None
        assert s.rate_limit_per_s == pytest.approx(session.rate_limit_rad_s, rel=0.10)
        assert abs(s.saturated_fraction - session.saturated_fraction) < 0.03
        assert s.intervals_s


def test_pilot_loop_margins_match_the_truth() -> None:
    """The crossover and phase margin of the fitted loop are those of the true loop."""
    from pio_inspect.identify import loop_margins
    from pio_inspect.loop import Vehicle

    case = CASES[0]
    session = simulate_case(case)
    result = analyse_record(session.record, AnalyseOptions(sliding_window_s=0, whatif=False))
    assert result.pilot_model is not None
    true_v = Vehicle(
        case.num, tuple(np.polymul(case.den, [case.actuator_tc_s, 1.0])), case.vehicle_delay_s
    )
    wc, pm = loop_margins(PilotParams(case.kp, case.tl_s, case.ti_s, case.tau_s), true_v)
    assert wc is not None
    assert pm is not None
    assert result.pilot_model.crossover_rad_s == pytest.approx(wc, rel=0.1)
    assert result.pilot_model.phase_margin_deg == pytest.approx(pm, abs=8.0)
    assert math.isfinite(result.pilot_model.vaf)
