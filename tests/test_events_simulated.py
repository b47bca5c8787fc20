"""Flight events on simulated sessions whose truth is known: a loss of control injected on purpose.

The simulator (pio_inspect.sim, the paper's loop) flies a sum-of-sines pitch task; at 30 s the pilot's
gain is ramped to 4 times its value by 40 s, which makes the rate-limited loop diverge (a Category
II PIO that grows past the attitude limit). Before 30 s the loop is the stable one of the control
run. The second vehicle is multirotor-like: its only limit is the mixer's (the actuator's position
limit standing for the motors' differential authority), and its four motor outputs are written from
the simulated surface, so the clipping the events find can be compared with the simulator's own
record of the mixer at its limit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from parsers import LogRecord, Signal
from pio_inspect.clock import Clock
from pio_inspect.config import ActuatorConfig, InputConfig, ModelConfig, PilotConfig, VehicleConfig
from pio_inspect.detect import Episode
from pio_inspect.events import find_flight_events
from pio_inspect.events.headline import headline
from pio_inspect.sim import GainSchedule, SimulationResult, simulate

DEG = math.pi / 180.0
GAIN_UP_S = 30.0
MIXER_LIMIT_RAD = 12.0 * DEG
HOVER_US, AUTHORITY_US = 1500.0, 400.0  # the mixer's +-12 deg is +-400 us about hover


def _run(kp_factor: float, *, position_limit_rad: float | None = None) -> SimulationResult:
    cfg = ModelConfig(
        VehicleConfig((29.1, 126.585), (1.0, 7.3, 25.6), 0.17),
        ActuatorConfig(0.076, 6.0 * DEG, position_limit_rad),
        PilotConfig(0.3, 0.49, 0.6, 0.18),
        input=InputConfig(
            kind="sines",
            amplitudes_rad=(2 * DEG, 1 * DEG, 0.5 * DEG),
            frequencies_rad_s=(0.5, 1.3, 3.1),
            duration_s=90.0,
        ),
    )
    schedule = GainSchedule((0.0, GAIN_UP_S, GAIN_UP_S + 10.0), (1.0, 1.0, kp_factor))
    return simulate(cfg, dt_s=0.005, gain_schedule=schedule)


def _record(r: SimulationResult, *, multirotor: bool) -> LogRecord:
    """The run as a log at 50 Hz: attitude and its command; for the multirotor, four motors.

    The linear model's pitch grows without bound; a real vehicle's log ends when it comes down,
    so the log stops where the pitch first passes 80 deg.
    """
    beyond = np.flatnonzero(np.abs(r.pitch_rad) > 80 * DEG)
    k = slice(None, int(beyond[0]) if beyond.size else None, 4)
    t = r.time_s[k]
    sigs = {"pitch": Signal("pitch", t, r.pitch_rad[k], "rad", "sim.pitch")}
    params: dict[str, float] = {}
    if multirotor:
        sigs["pitch_desired"] = Signal("pitch_desired", t, r.target_rad[k], "rad", "sim.target")
        u = r.surface_rad[k] / MIXER_LIMIT_RAD
        for n, sign in ((1, 1.0), (2, -1.0), (3, 1.0), (4, -1.0)):
            pwm = HOVER_US + sign * AUTHORITY_US * u
            sigs[f"motor_{n}"] = Signal(f"motor_{n}", t, pwm, "us", f"sim.motor{n}")
        params = {"MOT_PWM_MIN": 1100.0, "MOT_PWM_MAX": 1900.0, "ANGLE_MAX": 3000.0}
    else:
        sigs["pitch_target"] = Signal("pitch_target", t, r.target_rad[k], "rad", "sim.target")
    return LogRecord("sim.csv", "csv", sigs, parameters=params, duration_s=float(t[-1] - t[0]))


@pytest.fixture(scope="module")
def diverging() -> SimulationResult:
    return _run(4.0)


@pytest.fixture(scope="module")
def mixer() -> SimulationResult:
    return _run(4.0, position_limit_rad=MIXER_LIMIT_RAD)


def test_the_control_run_loses_no_control() -> None:
    r = _run(1.0)
    assert float(np.max(np.abs(r.pitch_rad))) < 5 * DEG  # the stable loop of the task
    fe = find_flight_events(_record(r, multirotor=False))
    assert fe.loss_of_control is None
    assert fe.events == ()


def test_a_diverging_pio_past_the_attitude_limit_is_a_loss_of_control(
    diverging: SimulationResult,
) -> None:
    fe = find_flight_events(_record(diverging, multirotor=False))
    loc = fe.loss_of_control
    assert loc is not None
    assert loc.severity == "fail"
    t, p = diverging.time_s, diverging.pitch_rad
    past_limit = float(t[np.argmax(np.abs(p) > 30 * DEG)])  # the default attitude limit
    # control is lost after the gain was raised and before the attitude passes the limit
    assert GAIN_UP_S < loc.start_s < past_limit
    assert loc.evidence["recovered"] is False
    assert loc.evidence["compared_with"] == "target"
    assert loc.evidence["angle_max_source"] == "default 30 deg (the log has no ANGLE_MAX)"
    assert any("default 30 deg" in n for n in fe.notes)
    # a pilot's tracking task is not an autopilot's: no attitude_tracking events on it
    assert fe.of_kind("attitude_tracking") == ()


def test_the_verdict_names_the_pio_before_the_loss_of_control(diverging: SimulationResult) -> None:
    fe = find_flight_events(_record(diverging, multirotor=False))
    loc = fe.loss_of_control
    assert loc is not None
    pio = Episode(31.0, 45.0, 2.4, 18.0, -170.0, 0.6, "II", "severe", ("rover",))
    h = headline((pio,), fe, Clock(100.0, "boot clock"))
    assert h.level == "danger"
    assert h.text.startswith("PIO at 2.40 rad/s from 31.0 s (log 131.0 s); control lost at ")
    assert f"{loc.start_s:.1f} s (log {loc.start_s + 100.0:.1f} s)" in h.text
    later = Episode(
        loc.start_s + 5.0, loc.start_s + 9.0, 2.4, 18.0, -170.0, 0.6, "II", "severe", ("rover",)
    )
    assert headline((later,), fe, Clock()).text.startswith("control lost at ")


def test_saturation_in_the_mixer_shows_as_motor_clipping(mixer: SimulationResult) -> None:
    rec = _record(mixer, multirotor=True)
    fe = find_flight_events(rec)
    clips = [e for e in fe.of_kind("control_saturation") if e.evidence.get("source") == "motors"]
    assert clips
    # the simulator's own record of the mixer at its limit (within the 1 % band of its range)
    t = rec.signals["pitch"].time_s
    pinned = np.abs(mixer.surface_rad[::4][: t.size]) >= MIXER_LIMIT_RAD * (1.0 - 2 * 0.01)
    covered = np.zeros(t.size, dtype=bool)
    for e in clips:
        covered |= (t >= e.start_s) & (t <= e.end_s)
        assert e.start_s > GAIN_UP_S
        # a pitch pair pinned: one motor at the floor, its opposite at the top
        assert e.severity == "fail"
        assert e.evidence["clipping_low"]
        assert e.evidence["clipping_high"]
        assert e.evidence["limits_from"] == "MOT_PWM_MIN 1100 us to MOT_PWM_MAX 1900 us"
    assert np.count_nonzero(pinned & covered) >= 0.9 * np.count_nonzero(pinned)
    assert np.count_nonzero(pinned[t < GAIN_UP_S]) == 0


def test_the_mixer_limited_vehicle_loses_control_past_angle_max(mixer: SimulationResult) -> None:
    fe = find_flight_events(_record(mixer, multirotor=True))
    loc = fe.loss_of_control
    assert loc is not None
    assert loc.evidence["angle_max_source"] == "ANGLE_MAX 3000 cdeg"
    past = float(mixer.time_s[np.argmax(np.abs(mixer.pitch_rad) > 30 * DEG)])
    assert GAIN_UP_S < loc.start_s < past
    assert float(loc.evidence["max_abs_pitch_deg"]) > 60.0  # type: ignore[arg-type]
    # the mixer is pinned inside the departure (the motors cannot bring the attitude back)
    clips = [e for e in fe.of_kind("control_saturation") if e.evidence.get("source") == "motors"]
    assert any(loc.start_s <= e.start_s <= loc.end_s for e in clips)
