"""Rate-limit estimation, saturated share and intervals, autopilot evidence."""

from __future__ import annotations

import math

import numpy as np
import pytest

from parsers import Signal
from pio_inspect.identify import autopilot_evidence, estimate_rate_limit, saturation_report


def _actuator(cmd: np.ndarray, dt: float, tc: float, limit: float) -> tuple[np.ndarray, np.ndarray]:
    """A plain first-order actuator with an output-rate limit; returns position and the limiter's flags."""
    x = np.zeros_like(cmd)
    flag = np.zeros(cmd.size, dtype=bool)
    a = 1 - math.exp(-dt / tc)
    for k in range(1, cmd.size):
        step = a * (cmd[k] - x[k - 1])
        if abs(step) > limit * dt:
            step = math.copysign(limit * dt, step)
            flag[k] = True
        x[k] = x[k - 1] + step
    return x, flag


def _sig(name: str, t: np.ndarray, v: np.ndarray, unit: str = "rad") -> Signal:
    return Signal(name, t, v, unit, f"test.{name}")


@pytest.mark.parametrize(("rate_hz", "limit_deg_s"), [(400.0, 6.0), (50.0, 20.0), (20.0, 40.0)])
def test_limit_and_share_from_a_rate_limited_actuator(rate_hz: float, limit_deg_s: float) -> None:
    dt = 0.001
    t = np.arange(0, 60, dt)
    rng = np.random.default_rng(int(rate_hz))
    # bursts of large fast command between quiet stretches
    envelope = np.where((t % 20) < 8, 1.0, 0.1)
    limit = math.radians(limit_deg_s)
    # in the bursts the command asks for 2.5 times the limit (amplitude [rad] x 2.5 rad/s)
    cmd = envelope * limit * np.sin(2.5 * t + rng.uniform(0, 6)) + 0.02 * limit * np.sin(0.3 * t)
    pos, flag = _actuator(cmd, dt, 0.05, limit)
    step = round(1 / (rate_hz * dt))
    ts = t[::step]
    rep = saturation_report(
        _sig("elevator", ts, pos[::step]), command=_sig("elevator_cmd", ts, cmd[::step])
    )
    assert rep.estimated
    assert rep.rate_limit_per_s is not None
    assert rep.rate_limit_per_s == pytest.approx(limit, rel=0.1)
    assert rep.to_dict()["rate_limit_deg_s"] == pytest.approx(limit_deg_s, rel=0.1)
    truth = float(flag.mean())
    assert truth > 0.05
    assert abs(rep.saturated_fraction - truth) < 0.04
    # the saturated intervals sit inside the bursts
    assert rep.intervals_s
    for a, b in rep.intervals_s:
        assert (a % 20) < 8.5
        assert b - a < 9.0
    assert rep.commanded_peak_rate_per_s is not None
    assert rep.commanded_peak_rate_per_s > limit
    assert rep.commanded_beyond_fraction is not None
    assert rep.commanded_beyond_fraction > 0


def test_no_limit_no_plateau() -> None:
    """A sinusoid's rate piles up near its peak (arcsine density) without being a plateau."""
    t = np.arange(0, 60, 0.01)
    for x in (
        np.sin(2.0 * t),
        np.sin(2.0 * t) + 0.3 * np.sin(5.3 * t),
        np.cumsum(np.random.default_rng(1).standard_normal(t.size)) * 0.01,
    ):
        rep = saturation_report(_sig("elevator", t, x))
        assert rep.rate_limit_per_s is None
        assert rep.saturated_fraction == 0.0
        assert rep.intervals_s == ()
        assert rep.notes


def test_given_limit_is_used_as_is() -> None:
    dt = 0.01
    t = np.arange(0, 30, dt)
    cmd = np.radians(10.0) * np.sin(3.0 * t)
    pos, flag = _actuator(cmd, dt, 0.03, math.radians(20.0))
    rep = saturation_report(_sig("elevator", t, pos), rate_limit_per_s=math.radians(20.0))
    assert not rep.estimated
    assert rep.rate_limit_per_s == math.radians(20.0)
    assert flag.mean() > 0.2
    assert abs(rep.saturated_fraction - flag.mean()) < 0.04
    # a given limit far above the motion saturates nothing
    rep2 = saturation_report(_sig("elevator", t, pos), rate_limit_per_s=math.radians(300.0))
    assert rep2.saturated_fraction == 0.0


def test_plateau_estimator_on_a_histogram_with_a_spike() -> None:
    rng = np.random.default_rng(5)
    body = np.abs(rng.normal(0, 1.0, 5000))
    body = body[body < 2.4]
    spike = np.full(400, 2.5) * (1 + rng.normal(0, 0.003, 400))
    assert estimate_rate_limit(np.concatenate((body, spike))) == pytest.approx(2.5, rel=0.01)
    assert estimate_rate_limit(body) is None
    assert estimate_rate_limit(np.zeros(10)) is None


def test_gaps_and_nans_are_skipped() -> None:
    dt = 0.02
    t = np.arange(0, 40, dt)
    cmd = np.radians(10.0) * np.sin(3.0 * t)
    pos, _ = _actuator(cmd, dt, 0.03, math.radians(20.0))
    pos = pos.copy()
    pos[100:130] = np.nan
    keep = (t < 15) | (t > 17)  # a 2-s gap: no difference across it
    rep = saturation_report(_sig("elevator", t[keep], pos[keep]))
    assert rep.rate_limit_per_s == pytest.approx(math.radians(20.0), rel=0.1)


def test_autopilot_flags_and_dmod() -> None:
    t = np.arange(0, 10, 0.1)
    flags = np.where(t < 2.5, 1.0, 0.0) + np.where((t > 5) & (t < 6), 2.0, 0.0)
    dmod = np.where(t > 8, 0.5, 1.0)
    sigs = {
        "raw:PIDP.Flags": _sig("raw:PIDP.Flags", t, flags, "1"),
        "raw:PIDP.Dmod": _sig("raw:PIDP.Dmod", t, dmod, "1"),
    }
    ev = autopilot_evidence(sigs, "PIDP")
    assert ev is not None
    assert ev.limit_fraction == pytest.approx(0.25)
    assert ev.pd_limit_fraction == pytest.approx(0.09, abs=0.011)
    assert ev.dmod_reduced_fraction == pytest.approx(0.19, abs=0.011)
    assert ev.min_dmod == 0.5
    assert autopilot_evidence(sigs, "PIDR") is None
    late = autopilot_evidence(sigs, "PIDP", start_s=3.0)
    assert late is not None
    assert late.limit_fraction == 0.0


def test_quantised_servo_output() -> None:
    """PWM steps of 1/400 at 25 Hz: rates come in steps of 0.0625 /s, about 10% of the limit."""
    dt = 0.001
    t = np.arange(0, 120, dt)
    envelope = np.where((t % 40) < 15, 1.0, 0.15)
    cmd = envelope * 0.6 * np.sin(2.5 * t)  # asks for 2.5 times the limit in the bursts
    pos, flag = _actuator(cmd, dt, 0.05, 0.6)
    step = 40
    ts = t[::step]
    quantised = np.round(pos[::step] * 400) / 400
    rep = saturation_report(_sig("elevator_cmd", ts, quantised, "1"))
    assert rep.rate_limit_per_s == pytest.approx(0.6, rel=0.1)
    assert abs(rep.saturated_fraction - flag.mean()) < 0.04
    # the same servo following a sinusoid within its limit: no plateau
    free = np.round(0.2 * np.sin(2.5 * ts) * 400) / 400
    assert saturation_report(_sig("elevator_cmd", ts, free, "1")).rate_limit_per_s is None


def test_a_barely_moving_servo_has_no_limit() -> None:
    """A PWM surface dithering by single 1 us steps (a 50 Hz servo output held near trim) piles its
    rates up at one step per sample: a "plateau" at the resolution, which used to be taken for a
    limit with every sample saturated. It is refused, with a note saying why."""
    rng = np.random.default_rng(4)
    ts = np.arange(0, 60, 0.02)
    drift = 0.004 * np.sin(0.3 * ts) + rng.normal(0, 0.0015, ts.size)
    quantised = np.round(drift * 400) / 400
    rep = saturation_report(_sig("elevator_cmd", ts, quantised, "1"))
    assert rep.rate_limit_per_s is None
    assert rep.saturated_fraction == 0.0
    assert rep.intervals_s == ()
    assert any("resolution" in n for n in rep.notes)
    # a real limit two steps per sample above it is still found: the refusal is of the resolution only
    t = np.arange(0, 120, 0.001)
    envelope = np.where((t % 40) < 15, 1.0, 0.15)
    limit = 2 * 50 / 400  # two 1/400 steps per 20 ms sample [1/s]
    pos, _flag = _actuator(envelope * 0.3 * np.sin(1.5 * t), 0.001, 0.05, limit)
    slow = np.round(pos[::20] * 400) / 400
    rep = saturation_report(_sig("elevator_cmd", t[::20], slow, "1"))
    assert rep.rate_limit_per_s == pytest.approx(limit, rel=0.1)
