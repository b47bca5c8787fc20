"""Flight events on the other real logs: none where the flight has none, and the readers' new signals.

SOURCES.md (beside the logs) describes each one: bench and ground tests (test.BIN, fs-batt.log), a
boat/rover autotest (the DynamicNotches tlog), PX4 hops and a fixed-wing bench log, a QuadPlane
SITL flight (vtol.tlog). docs/events.md lists what each gave and why.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from parsers import read_log
from pio_inspect.events import find_flight_events

REAL = Path(__file__).resolve().parents[2] / "shared" / "real_logs"


def _need(rel: str) -> Path:
    p = REAL / rel
    if not p.exists():
        pytest.skip(f"{rel} is not available")
    return p


#: Every real log a reader opens (the MCAP conformance files are JSON descriptions, not logs).
EVERY_LOG = (
    "ardupilot-bin/log171.bin",
    "ardupilot-bin/test.BIN",
    "mavlink-tlog/ArduCopter-DynamicNotches-autotest-1746714528149261.tlog",
    "mavlink-tlog/capture.mav2.battery_status.tlog",
    "mavlink-tlog/fs-batt.log",
    "mavlink-tlog/vtol.tlog",
    "px4-ulog/sample.ulg",
    "px4-ulog/sample_log_small.ulg",
    "px4-ulog/test_ulog.ulg",
    "px4-ulog/sample_appended_multiple.ulg",
    "ros1-bag/tilt_laser.bag",
    "ros1-bag/example.bag",
    "ros2-db3/joy_recording",
    "ros2-db3/imu_recording",
    "mcap/cdr_test/cdr_test_0.mcap",
    "mcap/derived/joy_recording_mcap/joy_recording_mcap.mcap",
    "mcap/derived/tilt_laser_mcap/tilt_laser_mcap.mcap",
    "mcap/multiple_files/multiple_files_0.mcap",
    "mcap/multiple_files/multiple_files_1.mcap",
    "mcap/multiple_files/multiple_files_2.mcap",
    "mcap/talker/talker.mcap",
    "mcap/wrong_rmw_test/wrong_rmw_test_0.mcap",
)
#: The events each log has (docs/events.md says why); every other log has none.
HAS_EVENTS = {
    "ardupilot-bin/log171.bin": {
        "loss_of_control",
        "control_saturation",
        "attitude_tracking",
        "log_ends_in_flight",
    },
    "mavlink-tlog/vtol.tlog": {"control_saturation"},
}


def test_every_real_log_is_listed() -> None:
    """A log added to the shared set must be added here (and to docs/events.md)."""
    if not REAL.is_dir():
        pytest.skip("the shared real logs are not available")
    found = {
        str(p.relative_to(REAL))
        for p in REAL.rglob("*")
        if p.is_file()
        and (p.suffix.lower() in (".bin", ".tlog", ".ulg", ".bag", ".mcap") or p.name == "fs-batt.log")
    }
    listed = set(EVERY_LOG)
    assert found <= listed | {p for p in found if p.startswith("ros2-db3/")}
    assert all((REAL / p).exists() for p in listed)


@pytest.mark.parametrize("rel", EVERY_LOG)
def test_no_false_event_on_any_real_log(rel: str) -> None:
    """Every trigger on, the PIO detector's episodes on both axes given: no event where the
    flight has none, and the loss of control only on log171 (at 239.08 s of its boot clock)."""
    from pio_inspect.detect.record import detect_in_record

    rec = read_log(_need(rel))
    kinds: set[str] = set()
    for axis in ("pitch", "roll"):
        d = detect_in_record(rec, axis=axis)
        fe = find_flight_events(rec, episodes=d.episodes if d.supported else (), axis=axis)
        assert not any("no PIO detection was given" in n for n in fe.notes)
        kinds |= {e.kind for e in fe.events}
        if rel.endswith("log171.bin"):
            loc = fe.loss_of_control
            assert loc is not None
            assert rec.time_origin_s is not None
            assert loc.start_s + rec.time_origin_s == pytest.approx(239.079, abs=0.001)
            assert len(fe.of_kind("loss_of_control")) == 1
    assert kinds == HAS_EVENTS.get(rel, set()), rel


def test_a_bench_log_without_arming_is_not_a_flight() -> None:
    """test.BIN (ArduPlane on the bench, cut at 64 KiB) has ATT.DesPitch but no arming record."""
    rec = read_log(_need("ardupilot-bin/test.BIN"))
    assert "pitch_desired" in rec.signals
    assert "armed" not in rec.signals
    fe = find_flight_events(rec)
    assert any("no armed state" in n for n in fe.notes)
    assert any("default 30 deg" in n for n in fe.notes)  # the log has no ANGLE_MAX


def test_px4_signals_for_the_events() -> None:
    rec = read_log(_need("px4-ulog/sample.ulg"))
    s = rec.signals
    assert s["pitch_desired"].source == "vehicle_attitude_setpoint.q_d"
    assert s["pitch_desired"].samples == 3272  # SOURCES: vehicle_attitude_setpoint 3,272
    assert s["armed"].source == "vehicle_status.arming_state"
    assert [s[f"motor_{n}"].source for n in range(1, 5)] == [
        f"actuator_outputs.output[{i}]" for i in range(4)
    ]  # a quadrotor (MAV_TYPE 2): motors on the main outputs
    # SOURCES: data spans 112.6-181.5 s of the boot clock
    assert rec.time_origin_s == pytest.approx(112.6, abs=0.05)
    small = read_log(_need("px4-ulog/sample_log_small.ulg"))
    # SOURCES: "Takeoff detected" at 22.7 s, "Landing detected" at 23.8 s (boot clock)
    landed = small.signals["landed"]
    assert small.time_origin_s is not None
    airborne = landed.time_s[landed.values == 0.0] + small.time_origin_s
    assert float(airborne.min()) == pytest.approx(22.7, abs=0.1)
    assert float(landed.time_s[-1] + small.time_origin_s) > 23.7


def test_tlog_signals_for_the_events() -> None:
    rec = read_log(_need("mavlink-tlog/vtol.tlog"))
    assert rec.signals["armed"].source == "HEARTBEAT.base_mode"
    # SERVOn_FUNCTION 33, 34, 36: motors 1, 2, 4 on outputs 5, 6, 7
    assert [rec.signals[f"motor_{n}"].source for n in (1, 2, 4)] == [
        "SERVO_OUTPUT_RAW.servo5_raw",
        "SERVO_OUTPUT_RAW.servo6_raw",
        "SERVO_OUTPUT_RAW.servo7_raw",
    ]
    assert rec.time_origin_clock == "boot clock (ATTITUDE.time_boot_ms)"
    fe = find_flight_events(rec)
    # only motors at the QuadPlane's idle floor (Q_M_SPIN_MIN 0.15) while another runs, in QLAND
    qland = next(e.time_s for e in rec.events if e.kind == "mode" and e.text == "QLAND")
    assert fe.events
    assert all(
        e.kind == "control_saturation" and e.severity == "warn" and e.start_s > qland for e in fe.events
    )
    assert all(e.evidence["low_limit_us"] == pytest.approx(1150.0) for e in fe.events)


def test_logs_without_the_signals_say_so() -> None:
    fe = find_flight_events(read_log(_need("mavlink-tlog/fs-batt.log")))
    assert any("no desired attitude" in n for n in fe.notes)
    assert any("no motor outputs" in n for n in fe.notes)
