"""The readers' event signals on logs built here with known values, and the events found on them.

No real log carries these paths: a tlog with ATTITUDE_TARGET and EXTENDED_SYS_STATE (built with
pymavlink's own MAVLink encoder), a DataFlash log with ARM records (the project's DataFlash writer
plus ARM records in ArduPilot's layout). The desired attitude's quaternions are made with scipy's
rotations, independently of the readers' closed form.
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from parsers import read_log
from parsers._dataflash_format import FMT_ID
from parsers._mavlink_dialect import dialect
from parsers.writers import FlightHistory
from parsers.writers.dataflash import _records, _Spec, _text, write_dataflash
from pio_inspect.events import find_flight_events

DEG = math.pi / 180.0
T0_US = 1_700_000_000 * 1_000_000
ARMED_FLAG = 128  # MAV_MODE_FLAG_SAFETY_ARMED
ON_GROUND, IN_AIR, TAKEOFF, LANDING = 1, 2, 3, 4  # MAV_LANDED_STATE


def _q(yaw_deg: float, pitch_deg: float, roll_deg: float) -> list[float]:
    """(w, x, y, z) of the ZYX Euler angles, by scipy."""
    w = Rotation.from_euler("ZYX", [yaw_deg, pitch_deg, roll_deg], degrees=True)
    return [float(c) for c in w.as_quat(scalar_first=True)]


def _entry(rx_us: int, msg: object) -> bytes:
    mav = dialect().MAVLink(None, srcSystem=1, srcComponent=1)
    return struct.pack(">Q", rx_us) + bytes(msg.pack(mav))  # type: ignore[attr-defined]


#: The tlog's flight: 20 s at 10 Hz; on the ground until 3 s, taking off, in the air 4-16 s,
#: landing, on the ground from 17 s. Armed from 1 s to 19 s.
LANDED_STATES = ((0.0, ON_GROUND), (3.0, TAKEOFF), (4.0, IN_AIR), (16.0, LANDING), (17.0, ON_GROUND))
#: The autopilot asks for 10 deg of pitch and -20 deg of roll (yaw 30 deg) throughout. The
#: vehicle flies it except where its pitch is 12 deg off: 8-9 s in the air (an attitude tracking
#: failure), and 1.5-2.5 s and 18-18.8 s on the ground (armed, but landed: not one).
OFF_PITCH = ((1.5, 2.5), (8.0, 9.0), (18.0, 18.8))


def _tlog(path: Path) -> Path:
    d = dialect()
    frames = []
    for k in range(200):
        t = 0.1 * k
        us = T0_US + k * 100_000
        boot = 5000 + 100 * k
        off = any(a <= t < b for a, b in OFF_PITCH)
        pitch = (22.0 if off else 10.0) * DEG
        frames.append(_entry(us, d.MAVLink_attitude_message(boot, -20 * DEG, pitch, 30 * DEG, 0, 0, 0)))
        frames.append(
            _entry(us + 10, d.MAVLink_attitude_target_message(boot, 0, _q(30, 10, -20), 0, 0, 0, 0.5))
        )
        if k % 10 == 0:
            armed = 1.0 <= t < 19.0
            hb = d.MAVLink_heartbeat_message(2, 3, 81 | (ARMED_FLAG if armed else 0), 0, 4, 3)
            frames.append(_entry(us + 20, hb))
            state = [s for a, s in LANDED_STATES if a <= t][-1]
            frames.append(_entry(us + 30, d.MAVLink_extended_sys_state_message(0, state)))
    path.write_bytes(b"".join(frames))
    return path


def test_tlog_attitude_target_and_extended_sys_state(tmp_path: Path) -> None:
    rec = read_log(_tlog(tmp_path / "f.tlog"))
    s = rec.signals
    assert s["pitch_desired"].source == "ATTITUDE_TARGET.q"
    assert s["pitch_desired"].samples == 200
    np.testing.assert_allclose(s["pitch_desired"].values, 10 * DEG, atol=1e-6)
    np.testing.assert_allclose(s["roll_desired"].values, -20 * DEG, atol=1e-6)
    landed = s["landed"]
    assert landed.source == "EXTENDED_SYS_STATE.landed_state"
    # only ON_GROUND is landed; TAKEOFF, IN_AIR and LANDING are not
    # EXTENDED_SYS_STATE has no boot time: it is placed by its receive time, 30 us after ATTITUDE
    np.testing.assert_allclose(landed.time_s, np.arange(0.0, 20.0, 1.0), atol=1e-4)
    expected = [1.0 if t < 3 or t >= 17 else 0.0 for t in range(20)]
    np.testing.assert_array_equal(landed.values, expected)
    fe = find_flight_events(rec)
    track = fe.of_kind("attitude_tracking")
    assert [(round(e.start_s, 2), round(e.end_s, 2), e.severity) for e in track] == [(8.0, 9.0, "fail")]
    assert track[0].evidence["max_error_deg"] == pytest.approx(12.0, abs=0.01)
    assert track[0].evidence["series"] == ["ATTITUDE.pitch", "ATTITUDE_TARGET.q", "ATTITUDE.roll"]
    assert fe.loss_of_control is None
    # disarmed at 19 s and on the ground: the log does not end in flight
    assert fe.of_kind("log_ends_in_flight") == ()


def test_tlog_attitude_target_without_attitude_is_left_out(tmp_path: Path) -> None:
    """ATTITUDE_TARGET with its attitude ignored (type_mask bit 7) sends a zero quaternion."""
    d = dialect()
    frames = b"".join(
        _entry(T0_US + k * 100_000, d.MAVLink_attitude_message(100 * k, 0, 0, 0, 0, 0, 0))
        + _entry(
            T0_US + k * 100_000 + 10,
            d.MAVLink_attitude_target_message(100 * k, 128, [0, 0, 0, 0], 0, 0, 0, 0),
        )
        for k in range(20)
    )
    path = tmp_path / "z.tlog"
    path.write_bytes(frames)
    rec = read_log(path)
    assert "pitch_desired" not in rec.signals
    assert any(
        "20 ATTITUDE_TARGET quaternion(s) are not of unit norm" in x.message for x in rec.diagnostics
    )
    assert any("no desired attitude" in n for n in find_flight_events(rec).notes)


def _with_arm(path: Path, times_us: list[int], states: list[int]) -> Path:
    """Append ARM records (ArduPilot's layout: TimeUS, ArmState, ArmChecks, Forced, Method)."""
    spec = _Spec(90, "ARM", "QBIBB", "TimeUS,ArmState,ArmChecks,Forced,Method", "s----", "F----")
    fmt = spec.fmt()
    fmt_fmt = _Spec(FMT_ID, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns").fmt()
    head = _records(
        fmt_fmt,
        1,
        {
            "Type": 90,
            "Length": fmt.length,
            "Name": _text("ARM", 4),
            "Format": _text(spec.format, 16),
            "Columns": _text(spec.columns, 64),
        },
    )
    arm = _records(fmt, len(times_us), {"TimeUS": times_us, "ArmState": states})
    path.write_bytes(path.read_bytes() + head.tobytes() + arm.tobytes())
    return path


def test_dataflash_arm_records(tmp_path: Path) -> None:
    """Armed from 1 s to 6 s (ARM.ArmState 1 then 0): a 12 deg pitch error before, during and after
    makes one tracking failure, the one while armed."""
    t = np.arange(0.0, 10.0, 0.02)
    desired = 10 * DEG * np.sin(0.5 * t)
    pitch = desired.copy()
    for a, b in ((0.3, 0.8), (3.0, 3.5), (7.0, 7.5)):
        pitch[(t >= a) & (t < b)] += 12 * DEG
    hist = FlightHistory(
        t, {"pitch": pitch, "pitch_target": desired, "roll": 0 * t, "roll_target": 0 * t}
    )
    path = tmp_path / "a.bin"
    write_dataflash(path, hist, layout="us")
    rec = read_log(_with_arm(path, [1_000_000, 6_000_000], [1, 0]))
    armed = rec.signals["armed"]
    assert armed.source == "ARM.ArmState"
    # disarmed before the first ARM record (it records a change), as for EV
    np.testing.assert_array_equal(armed.time_s, [0.0, 1.0, 6.0])
    np.testing.assert_array_equal(armed.values, [0.0, 1.0, 0.0])
    fe = find_flight_events(rec)
    track = fe.of_kind("attitude_tracking")
    assert [(round(e.start_s, 2), round(e.end_s, 2), e.severity) for e in track] == [(3.0, 3.5, "fail")]
    assert track[0].evidence["max_error_deg"] == pytest.approx(12.0, abs=0.01)
    assert not any("no armed state" in n for n in fe.notes)


def test_both_tlog_engines_decode_the_quaternion(tmp_path: Path) -> None:
    """The fast engine and pymavlink's parser give the same ATTITUDE_TARGET.q, bit for bit."""
    from parsers._mavlink_fast import scan_fast
    from parsers._mavlink_ref import scan_pymavlink
    from parsers._tlog_assemble import DEFAULT_MESSAGES

    path = _tlog(tmp_path / "f.tlog")
    fast, ref = scan_fast(path, DEFAULT_MESSAGES), scan_pymavlink(path, DEFAULT_MESSAGES)
    qa, qb = fast.tables["ATTITUDE_TARGET"].fields["q"], ref.tables["ATTITUDE_TARGET"].fields["q"]
    assert qa.shape == qb.shape == (200, 4)
    assert qa.dtype == qb.dtype == np.float32
    assert qa.tobytes() == qb.tobytes()
    np.testing.assert_allclose(qa[0], _q(30, 10, -20), atol=1e-7)
    # an empty table keeps the column's shape
    empty = scan_fast(_tlog_without_target(tmp_path / "n.tlog"), DEFAULT_MESSAGES)
    assert empty.tables["ATTITUDE_TARGET"].fields["q"].shape == (0, 4)


def _tlog_without_target(path: Path) -> Path:
    d = dialect()
    path.write_bytes(
        b"".join(
            _entry(T0_US + k * 100_000, d.MAVLink_attitude_message(100 * k, 0, 0, 0, 0, 0, 0))
            for k in range(5)
        )
    )
    return path
