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
from pathlib import Path

import numpy as np
import pytest

from parsers import LogRecord, Signal, read_log
from pio_inspect.clock import Clock
from pio_inspect.config import ActuatorConfig, InputConfig, ModelConfig, PilotConfig, VehicleConfig
from pio_inspect.detect import Episode
from pio_inspect.events import find_flight_events
from pio_inspect.events.headline import headline
from pio_inspect.sim import GainSchedule, SimulationResult, simulate

ROOT = Path(__file__).resolve().parents[1]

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


# --- a departure the PIO detector can no longer follow ----------------------------------------


def _untargeted(r: SimulationResult) -> LogRecord:
    """The run as a simulator's log without its tracking target: stick, attitude and pitch rate.

    With no command to compare with, the attitude criteria cannot examine the loop; only the
    detector's episodes can say where the oscillation turned into a departure.
    """
    rec = _record(r, multirotor=False)
    t = rec.signals["pitch"].time_s
    k = slice(None, 4 * t.size, 4)
    sigs = {
        "pitch": rec.signals["pitch"],
        "stick_pitch": Signal("stick_pitch", t, r.pilot_out_rad[k][: t.size], "rad", "sim.stick"),
        "pitch_rate": Signal("pitch_rate", t, r.pitch_rate_rad_s[k][: t.size], "rad/s", "sim.q"),
    }
    return LogRecord("sim.csv", "csv", sigs, duration_s=rec.duration_s)


def _episodes(rec: LogRecord) -> tuple[Episode, ...]:
    from pio_inspect.detect.record import detect_in_record

    d = detect_in_record(rec)
    assert d.supported, d.reason
    return d.episodes


def test_a_diverging_pio_the_detector_loses_is_a_loss_of_control(
    diverging: SimulationResult,
) -> None:
    rec = _untargeted(diverging)
    episodes = _episodes(rec)
    assert len(episodes) == 1
    ep = episodes[0]
    t = rec.signals["pitch"].time_s
    # the detector tracked the PIO, then lost it: the log goes on after its episode ends
    assert ep.start_s > GAIN_UP_S
    assert ep.end_s < float(t[-1]) - 2.0
    # without the episodes nothing can tell this log's departure from a manoeuvre
    blind = find_flight_events(rec)
    assert blind.loss_of_control is None
    assert any("no PIO detection was given" in n for n in blind.notes)
    fe = find_flight_events(rec, episodes=episodes)
    loc = fe.loss_of_control
    assert loc is not None
    assert loc.evidence["triggers"] == ["divergence"]
    assert loc.evidence["recovered"] is False
    assert loc.end_s == pytest.approx(float(t[-1]))
    # it starts where the pitch last left the oscillation the detector tracked (its peak
    # amplitude about the episode's centre) before first swinging 20 deg beyond it
    p = rec.signals["pitch"].values
    inside = (t >= ep.start_s) & (t <= ep.end_s)
    dev = np.abs(p - float(np.median(p[inside])))
    amp = ep.amplitude_deg * DEG
    first_far = int(np.flatnonzero(dev > amp + 20 * DEG)[0])
    i = int(np.searchsorted(t, loc.start_s))
    assert i <= first_far
    assert np.all(dev[i : first_far + 1] > amp)
    assert dev[i - 1] <= amp
    # after the growth the detector tracked (its largest cycle), before the pitch passes 80 deg
    peak_s = max(ep.track, key=lambda c: c[1])[0]
    assert peak_s < loc.start_s < float(t[-1])
    assert float(loc.evidence["max_departure_deg"]) > ep.amplitude_deg + 20.0  # type: ignore[arg-type]
    assert loc.evidence["departure_from"] == "episode median"


@pytest.mark.parametrize("kp_factor", [1.0, 2.0])
def test_a_bounded_pio_or_none_is_no_departure(kp_factor: float) -> None:
    """Kp x2 oscillates at about 5 deg and stays bounded (three episodes); Kp x1 is the stable loop."""
    r = _run(kp_factor)
    assert float(np.max(np.abs(r.pitch_rad))) < 10 * DEG
    rec = _untargeted(r)
    episodes = _episodes(rec)
    assert (len(episodes) > 0) == (kp_factor > 1.0)
    fe = find_flight_events(rec, episodes=episodes)
    assert fe.loss_of_control is None
    assert fe.events == ()


def test_with_a_target_the_triggers_make_one_event(diverging: SimulationResult) -> None:
    """The attitude criterion and the divergence fire on the same departure: one event, the
    earlier start (the error's rise) kept, both triggers named."""
    rec = _record(diverging, multirotor=False)
    t = rec.signals["pitch"].time_s
    k = slice(None, 4 * t.size, 4)
    rec.signals["stick_pitch"] = Signal(
        "stick_pitch", t, diverging.pilot_out_rad[k][: t.size], "rad", "sim.stick"
    )
    alone = find_flight_events(rec).loss_of_control
    assert alone is not None
    fe = find_flight_events(rec, episodes=_episodes(rec))
    assert len(fe.of_kind("loss_of_control")) == 1
    loc = fe.loss_of_control
    assert loc is not None
    assert loc.start_s == alone.start_s
    assert loc.evidence["triggers"] == ["attitude", "divergence"]
    assert "diverged from the PIO the detector tracked" in loc.text


# --- rates beyond the vehicle's envelope: a spin-like rotation -------------------------------

SPIN_T0_S, SPIN_P0, SPIN_TAU_S, SPIN_CAP = 10.0, 20.0 * DEG, 0.8, 720.0 * DEG
PX4_RATES = {
    "MC_ROLLRATE_MAX": 220.0,
    "MC_PITCHRATE_MAX": 220.0,
    "MC_ACRO_R_MAX": 360.0,
    "MC_ACRO_P_MAX": 360.0,
    "PWM_MAIN_MIN": 1000.0,
    "PWM_MAIN_MAX": 2000.0,
}


def _rotation(
    rate_rad_s: np.ndarray,
    t: np.ndarray,
    *,
    params: dict[str, float],
    armed: float | None = 1.0,
    fmt: str = "ulog",
) -> LogRecord:
    """A PX4-like log of a vehicle rolling at ``rate_rad_s``: the roll angle is its integral, the
    motors run at hover, no desired attitude (nothing to compare the attitude with)."""
    dt = float(t[1] - t[0])
    roll = (np.cumsum(rate_rad_s) * dt + np.pi) % (2 * np.pi) - np.pi
    sigs = {
        "pitch": Signal("pitch", t, 0.02 * np.sin(t), "rad", "vehicle_attitude.q"),
        "roll": Signal("roll", t, roll, "rad", "vehicle_attitude.q"),
        "pitch_rate": Signal(
            "pitch_rate", t, 0.02 * np.cos(t), "rad/s", "vehicle_angular_velocity.xyz[1]"
        ),
        "roll_rate": Signal("roll_rate", t, rate_rad_s, "rad/s", "vehicle_angular_velocity.xyz[0]"),
        "armed": Signal(
            "armed", np.asarray([0.0]), np.asarray([armed]), "1", "vehicle_status.arming_state"
        ),
    }
    for n in range(1, 5):
        sigs[f"motor_{n}"] = Signal(
            f"motor_{n}", t, np.full(t.size, 1500.0), "us", f"actuator_outputs.output[{n - 1}]"
        )
    if armed is None:
        del sigs["armed"]
    return LogRecord("spin", fmt, sigs, parameters=params, duration_s=float(t[-1]))  # type: ignore[arg-type]


def _spin(t: np.ndarray, stop_s: float | None = None) -> np.ndarray:
    """Roll rate growing as p0 (exp((t - t0) / tau) - 1) from t0 to a steady 720 deg/s (the
    autorotation of a spin), back to zero from ``stop_s``."""
    p = np.where(t > SPIN_T0_S, SPIN_P0 * np.expm1((t - SPIN_T0_S) / SPIN_TAU_S), 0.0)
    p = np.minimum(p, SPIN_CAP)
    if stop_s is not None:
        p[t >= stop_s] = 0.0
    return p


T_SPIN = np.arange(0.0, 20.0, 0.02)
#: Where the rate passes the 360 deg/s envelope (MC_ACRO_R_MAX), in closed form. [s]
SPIN_ENVELOPE_S = SPIN_T0_S + SPIN_TAU_S * math.log1p(360.0 * DEG / SPIN_P0)


def test_a_spin_like_rate_excursion_is_a_loss_of_control() -> None:
    fe = find_flight_events(_rotation(_spin(T_SPIN), T_SPIN, params=PX4_RATES))
    loc = fe.loss_of_control
    assert loc is not None
    assert loc.evidence["triggers"] == ["rates"]
    # it starts where the rate passes the envelope (one 50 Hz sample), not where the 1.5x
    # threshold fires (0.31 s later) nor where the log ends
    assert loc.start_s == pytest.approx(SPIN_ENVELOPE_S, abs=0.021)
    assert loc.evidence["rate_envelope_roll_deg_s"] == 360.0
    assert loc.evidence["rate_envelope_source"] == (
        "MC_PITCHRATE_MAX 220 deg/s, MC_ACRO_P_MAX 360 deg/s, MC_ROLLRATE_MAX 220 deg/s, "
        "MC_ACRO_R_MAX 360 deg/s"
    )
    assert loc.evidence["max_roll_rate_deg_s"] == pytest.approx(720.0)
    assert loc.evidence["recovered"] is False
    assert loc.end_s == pytest.approx(float(T_SPIN[-1]))


def test_a_spin_that_stops_is_recovered_and_the_default_envelope_is_named() -> None:
    pwm = {"PWM_MAIN_MIN": 1000.0, "PWM_MAIN_MAX": 2000.0}  # no rate parameter
    fe = find_flight_events(_rotation(_spin(T_SPIN, stop_s=15.0), T_SPIN, params=pwm))
    loc = fe.loss_of_control
    assert loc is not None
    assert loc.start_s == pytest.approx(SPIN_ENVELOPE_S, abs=0.021)  # the default is also 360
    assert loc.evidence["recovered"] is True
    assert loc.end_s == pytest.approx(15.0, abs=0.021)
    assert loc.evidence["rate_envelope_source"] == (
        "default 360 deg/s (the log has no rate limit parameter)"
    )
    assert any("rate envelope: default 360 deg/s" in n for n in fe.notes)


def _pulse(a: float, b: float, rate_deg_s: float) -> np.ndarray:
    t = T_SPIN
    return np.where((t >= a) & (t < b), rate_deg_s * DEG, 0.0)


@pytest.mark.parametrize(
    ("what", "rate", "armed"),
    [
        ("a commanded roll at 300 deg/s, a full turn", _pulse(5.0, 6.2, 300.0), 1.0),
        ("a flip overshooting the 360 deg/s command by 30 %", _pulse(5.0, 5.8, 468.0), 1.0),
        ("a landing's impact spike of 0.1 s", _pulse(5.0, 5.1, 2000.0), 1.0),
        ("a spin while disarmed (carried by hand)", _spin(T_SPIN), 0.0),
    ],
)
def test_what_rates_beyond_the_envelope_are_not(what: str, rate: np.ndarray, armed: float) -> None:
    fe = find_flight_events(_rotation(rate, T_SPIN, params=PX4_RATES, armed=armed))
    assert fe.loss_of_control is None, what


def test_a_ros_sensor_recording_without_an_armed_state_is_not_examined_for_rates() -> None:
    """An IMU waved by hand in a ROS bag is not a vehicle: with no armed topic the rate trigger
    says it did not look; with one (mavros State, px4_msgs VehicleStatus) it does."""
    spin = _spin(T_SPIN)
    fe = find_flight_events(_rotation(spin, T_SPIN, params=PX4_RATES, armed=None, fmt="mcap"))
    assert fe.loss_of_control is None
    assert any("the ROS log has no armed state" in n for n in fe.notes)
    fe = find_flight_events(_rotation(spin, T_SPIN, params=PX4_RATES, fmt="mcap"))
    assert fe.loss_of_control is not None
    # a simulator's CSV, taken as armed throughout, is examined
    fe = find_flight_events(_rotation(spin, T_SPIN, params=PX4_RATES, armed=None, fmt="csv"))
    assert fe.loss_of_control is not None


def test_the_analysis_gives_the_detector_its_episodes(diverging: SimulationResult) -> None:
    """Through ``analyse_record``: the untargeted diverging session gets the loss of control from
    its own detection, and the verdict names the PIO before it."""
    from pio_inspect.analysis import AnalyseOptions, analyse_record

    res = analyse_record(_untargeted(diverging), AnalyseOptions(whatif=False))
    assert res.flight_events is not None
    loc = res.flight_events.loss_of_control
    assert loc is not None
    assert loc.evidence["triggers"] == ["divergence"]
    (ep,) = res.episodes
    assert loc.evidence["episode_start_s"] == pytest.approx(ep.start_s, abs=1e-3)
    h = headline(res.episodes, res.flight_events, Clock())
    assert h.text.startswith(
        f"PIO at {ep.frequency_rad_s:.2f} rad/s from {ep.start_s:.1f} s; control lost at "
    )


def test_a_log_without_a_stick_is_not_judged_never_no_pio(tmp_path: Path) -> None:
    """Where the detection could not run (a log with an attitude but no stick), the verdict says
    the PIO was not judged, at the warning level, never "no PIO"; with the stick, the same
    calm flight is "no PIO"."""
    from pio_inspect.analysis import AnalyseOptions, analyse_record
    from pio_inspect.commands._events_summary import verdict_lines

    t = np.arange(0.0, 60.0, 0.02)
    path = tmp_path / "no_stick.csv"
    rows = "\n".join(f"{a:.2f},{2.0 * np.sin(0.5 * a):.4f}" for a in t)
    path.write_text("time_s,pitch_deg\n" + rows + "\n", encoding="utf-8")
    res = analyse_record(read_log(path), AnalyseOptions(whatif=False))
    assert res.judged_episodes is None
    h = headline(res.judged_episodes, res.flight_events, Clock())
    assert h.level == "warn"
    assert h.text.startswith("PIO not judged")
    assert "no PIO" not in h.text
    assert verdict_lines(res, Clock())[0].startswith("verdict   PIO not judged")
    calm = analyse_record(
        read_log(ROOT / "sample_logs" / "calm_flight.csv"), AnalyseOptions(whatif=False)
    )
    assert calm.judged_episodes == ()
    assert headline(calm.judged_episodes, calm.flight_events, Clock()).text.startswith("no PIO")
