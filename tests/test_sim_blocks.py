"""The loop's blocks in isolation against analytic results and scipy references."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import scipy.signal

from pio_inspect.config import load_model_config
from pio_inspect.sim import (
    GainSchedule,
    Remnant,
    VerdictOptions,
    gain_series,
    rate_limited_actuator,
    remnant_series,
    simulate,
    suppression_ratio,
    verdict_reference,
)

PAPER = Path(__file__).resolve().parents[1] / "docs" / "examples" / "paper_uav.toml"


def test_sine_above_onset_becomes_the_analytic_triangle() -> None:
    # A pure rate limiter R driven by A sin(wt) with A w >= R sqrt(1 + pi^2/4) outputs a triangle
    # of amplitude R pi / (2 w); its peak lags the sine's peak by pi/2 - asin(a_t / A).
    dt, w, R = 1e-4, 2.0, math.radians(10.0)
    A = 3.0 * R / w
    t = np.arange(0.0, 5 * 2 * math.pi / w, dt)
    y = rate_limited_actuator(A * np.sin(w * t), dt, time_constant_s=1e-3, rate_limit_rad_s=R)
    last = t >= t[-1] - 2 * 2 * math.pi / w
    a_t = R * math.pi / (2 * w)
    assert np.max(y[last]) == pytest.approx(a_t, rel=0.01)
    assert np.min(y[last]) == pytest.approx(-a_t, rel=0.01)
    rate = np.diff(y) / dt
    at_limit = np.isclose(np.abs(rate[last[1:]]), R, rtol=1e-9)
    assert np.mean(at_limit) > 0.97
    # phase of the peak
    seg = last.copy()
    seg[t < t[-1] - 2 * math.pi / w] = False  # the last period
    t_peak = t[seg][np.argmax(y[seg])]
    lag = (w * t_peak - math.pi / 2) % (2 * math.pi)
    assert lag == pytest.approx(math.pi / 2 - math.asin(a_t / A), abs=0.02)


def test_below_onset_the_actuator_is_its_linear_first_order_lag() -> None:
    dt, w, T, R = 1e-3, 3.0, 0.076, math.radians(6.0)
    A = 0.5 * R / w
    t = np.arange(0.0, 10.0, dt)
    u = A * np.sin(w * t)
    y = rate_limited_actuator(u, dt, time_constant_s=T, rate_limit_rad_s=R)
    _, ref, _ = scipy.signal.lsim(([1.0], [T, 1.0]), u, t)
    np.testing.assert_allclose(y, ref, rtol=0, atol=1e-9 * A)


def test_position_limit_clips_the_output() -> None:
    dt = 1e-3
    t = np.arange(0.0, 3.0, dt)
    y = rate_limited_actuator(np.sin(t), dt, 0.05, None, position_limit_rad=0.3)
    assert np.max(y) == pytest.approx(0.3)
    assert np.max(y) <= 0.3


def test_closed_loop_actuator_is_the_isolated_actuator() -> None:
    c = load_model_config(PAPER)
    import dataclasses

    c = dataclasses.replace(c, input=dataclasses.replace(c.input, amplitude_rad=math.radians(5)))
    r = simulate(c, duration_s=20.0, use_pcd=False)
    assert r.rate_saturated.mean() > 0.3  # the comparison below exercises the limit
    # with a vehicle delay of >= 1 step the loop's actuator sees a first-order hold of its
    # command, as the isolated actuator does
    y = rate_limited_actuator(
        r.actuator_cmd_rad, r.dt_s, c.actuator.time_constant_s, c.actuator.rate_limit_rad_s
    )
    np.testing.assert_allclose(r.surface_rad, y, rtol=0, atol=1e-12)


def test_pcd_output_sign_follows_w_of_x_and_its_size_is_k_abs_x() -> None:
    c = load_model_config(PAPER)
    assert c.pcd is not None
    r = simulate(c, duration_s=15.0, remnant=Remnant(std_rad=0.003, bandwidth_rad_s=6.0, seed=1))
    x = r.pilot_out_rad
    _, wx, _ = scipy.signal.lsim(([c.pcd.t1_s, 1.0], [c.pcd.t2_s, 1.0]), x, r.time_s)
    np.testing.assert_allclose(np.abs(r.pcd_out_rad), c.pcd.k * np.abs(x), rtol=1e-12)
    clear = np.abs(wx) > 1e-3 * np.max(np.abs(wx))
    assert np.mean(clear) > 0.9
    assert np.array_equal(np.sign(r.pcd_out_rad[clear]), np.sign(wx[clear]))
    # and it is not simply the sign of x: W's phase lead flips some samples
    assert np.mean(np.sign(wx[clear]) != np.sign(x[clear])) > 0.01


def test_remnant_has_the_asked_std_and_correlation_and_is_seeded() -> None:
    rem = Remnant(std_rad=0.01, bandwidth_rad_s=4.0, seed=7)
    dt = 0.01
    z = remnant_series(rem, 400_000, dt)
    assert np.std(z) == pytest.approx(0.01, rel=0.03)
    for lag in (25, 50):  # the critically damped low-pass: (1 + b tau) exp(-b tau)
        rho = np.corrcoef(z[:-lag], z[lag:])[0, 1]
        b_tau = 4.0 * lag * dt
        assert rho == pytest.approx((1 + b_tau) * math.exp(-b_tau), abs=0.02)
    np.testing.assert_array_equal(z[:100], remnant_series(rem, 100, dt))
    other = remnant_series(Remnant(0.01, 4.0, seed=8), 100, dt)
    assert not np.allclose(z[:100], other)


def test_gain_schedule_is_piecewise_linear_and_held_at_the_ends() -> None:
    g = gain_series(GainSchedule((10.0, 20.0, 30.0), (1.0, 3.0, 2.0)), np.array([0, 10, 15, 25, 40.0]))
    np.testing.assert_allclose(g, [1.0, 1.0, 2.0, 2.5, 2.0])
    with pytest.raises(ValueError, match="increasing"):
        GainSchedule((1.0, 1.0), (1.0, 2.0))


def test_verdict_of_known_signals() -> None:
    dt = 0.01
    t = np.arange(0.0, 60.0, dt)
    no_sat = np.zeros(t.size, dtype=bool)
    steady = verdict_reference(np.radians(2.0) * np.sin(3.0 * t), no_sat, dt)
    assert steady.pio
    assert steady.amplitude_deg == pytest.approx(2.0, rel=0.02)
    assert steady.growth_ratio == pytest.approx(1.0, abs=0.02)
    assert steady.frequency_rad_s == pytest.approx(3.0, rel=0.01)
    # exp(sigma t): the ratio of RMS over consecutive 20 s windows is exp(20 sigma)
    sigma = -0.05
    decaying = verdict_reference(np.radians(2.0) * np.exp(sigma * t) * np.sin(3.0 * t), no_sat, dt)
    assert decaying.growth_ratio == pytest.approx(math.exp(20 * sigma), rel=0.03)
    assert not decaying.pio
    # outside the band (0.2 rad/s) the band-pass removes the oscillation
    slow = verdict_reference(np.radians(2.0) * np.sin(0.2 * t), no_sat, dt)
    assert slow.amplitude_deg < 0.1
    small = verdict_reference(np.radians(0.05) * np.sin(3.0 * t), no_sat, dt)
    assert not small.pio
    loose = VerdictOptions(amplitude_threshold_deg=0.01)
    assert verdict_reference(np.radians(0.05) * np.sin(3.0 * t), no_sat, dt, loose).pio
    sat = np.zeros(t.size, dtype=bool)
    sat[: t.size // 4] = True
    assert verdict_reference(np.zeros(t.size), sat, dt).rate_saturated_fraction == pytest.approx(
        0.25, abs=1e-3
    )


def test_kernel_verdict_matches_the_scipy_reference() -> None:
    c = load_model_config(PAPER)
    for use_pcd in (False, True):
        r = simulate(c, use_pcd=use_pcd, duration_s=40.0)
        ref = verdict_reference(r.error_rad, r.rate_saturated, r.dt_s)
        v = r.verdict
        assert v.pio == ref.pio
        for name in ("amplitude_deg", "growth_ratio", "frequency_rad_s", "rate_saturated_fraction"):
            assert getattr(v, name) == pytest.approx(getattr(ref, name), rel=1e-9), name


def test_notches_remove_the_tasks_own_frequencies_only() -> None:
    dt = 0.01
    t = np.arange(0.0, 60.0, dt)
    no_sat = np.zeros(t.size, dtype=bool)
    forced = np.radians(2.0) * np.sin(1.57 * t)
    notched = VerdictOptions(notch_rad_s=(1.57,))
    assert verdict_reference(forced, no_sat, dt).amplitude_deg > 1.5
    assert verdict_reference(forced, no_sat, dt, notched).amplitude_deg < 0.05
    # an oscillation at the loop's crossover passes the notch almost untouched
    # (a notch of Q = 2 at 1.57 rad/s has gain |w0^2 - w^2| / |w0^2 - w^2 + j w w0 / Q| at w)
    w, w0 = 2.8, 1.57
    gain = abs(w0**2 - w**2) / abs(complex(w0**2 - w**2, w * w0 / 2.0))
    pio = np.radians(2.0) * np.sin(w * t)
    ratio = (
        verdict_reference(pio, no_sat, dt, notched).amplitude_deg
        / verdict_reference(pio, no_sat, dt).amplitude_deg
    )
    assert ratio == pytest.approx(gain, rel=0.02)


def test_a_sines_task_gets_notches_and_a_calm_pilot_is_no_pio() -> None:
    import dataclasses

    c = load_model_config(PAPER)
    task = dataclasses.replace(
        c.input, kind="sines", amplitudes_rad=(math.radians(3.0),), frequencies_rad_s=(1.5,)
    )
    calm = dataclasses.replace(c, pilot=dataclasses.replace(c.pilot, kp=0.25), input=task)
    r = simulate(calm, use_pcd=False, duration_s=45.0)
    assert not r.verdict.pio
    # without the notch the forced tracking error alone would have been called a PIO
    plain = verdict_reference(r.error_rad, r.rate_saturated, r.dt_s)
    assert plain.pio
    notched = verdict_reference(
        r.error_rad, r.rate_saturated, r.dt_s, VerdictOptions(notch_rad_s=(1.5,))
    )
    assert notched.amplitude_deg == pytest.approx(r.verdict.amplitude_deg, rel=1e-9)


@pytest.mark.parametrize(
    ("without_deg", "with_deg", "expected"),
    [
        (2.0, 0.5, 0.25),
        (0.5, 2.0, 4.0),
        (0.0, 0.3, None),  # nothing to suppress
        (math.inf, 0.4, 0.0),  # the PCD turns a divergence into a bounded run
        (math.inf, math.inf, None),  # both diverged
    ],
)
def test_suppression_ratio_cases(without_deg: float, with_deg: float, expected: float | None) -> None:
    # the ratio of the two runs' amplitudes (pio_inspect.whatif.result.suppression_ratio)
    assert suppression_ratio(without_deg, with_deg) == expected
    assert suppression_ratio(without_deg, math.nan) is None  # a figure missing
