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


# --- ROS 2 (MCAP) with px4_msgs, ROS 1 (bag) with mavros -------------------------------------

#: The ROS flights: 20 s at 50 Hz. Armed 2-18 s, on the ground until 4 s and from 16 s. The
#: autopilot asks for 5 deg of pitch and -10 deg of roll; the vehicle flies it except for 12 deg
#: more pitch at 12-12.6 s (an attitude tracking failure) and at 1-1.5 s (disarmed: not one).
#: Motors 1 and 3 are at full output at 9-10 s (clipping high) while 2 and 4 run low.
ROS_T = np.arange(0.0, 20.0, 0.02)
ROS_T0_NS = 1_700_000_000 * 10**9
ARMED_S, LANDED_S = (2.0, 18.0), ((0.0, 4.0), (16.0, 20.0))
ROS_OFF = ((1.0, 1.5), (12.0, 12.6))
CLIP_S = (9.0, 10.0)


def _ros_pitch(t: float) -> float:
    return 5.0 + (12.0 if any(a <= t < b for a, b in ROS_OFF) else 0.0)


def _armed_at(t: float) -> bool:
    return ARMED_S[0] <= t < ARMED_S[1]


def _landed_at(t: float) -> bool:
    return any(a <= t < b for a, b in LANDED_S)


def _motor(n: int, t: float, hover: float, top: float, low: float, off: float) -> float:
    if not _armed_at(t):
        return off
    if CLIP_S[0] <= t < CLIP_S[1]:
        return top if n in (1, 3) else low
    return hover


_NED_Q = "float32[4] q"
PX4_DEFS = {
    "px4_msgs/msg/VehicleAttitude": "uint64 timestamp\nuint64 timestamp_sample\nfloat32[4] q\n"
    "float32[4] delta_q_reset\nuint8 quat_reset_counter\n",
    "px4_msgs/msg/VehicleAttitudeSetpoint": "uint64 timestamp\nfloat32 roll_body\nfloat32 pitch_body\n"
    "float32 yaw_body\nfloat32 yaw_sp_move_rate\nfloat32[4] q_d\nfloat32[3] thrust_body\n"
    "bool reset_integral\nbool fw_control_yaw_wheel\n",
    "px4_msgs/msg/ActuatorMotors": "uint64 timestamp\nuint64 timestamp_sample\nuint16 reversible_flags\n"
    "float32[12] control\n",
    "px4_msgs/msg/ActuatorOutputs": "uint64 timestamp\nuint32 noutputs\nfloat32[16] output\n",
    "px4_msgs/msg/VehicleStatus": "uint64 timestamp\nuint64 armed_time\nuint64 takeoff_time\n"
    "uint8 arming_state\nuint8 nav_state\n",
    "px4_msgs/msg/VehicleLandDetected": "uint64 timestamp\nbool freefall\nbool ground_contact\n"
    "bool maybe_landed\nbool landed\nbool in_ground_effect\n",
}


def _write_px4_mcap(path: Path, topics: tuple[str, ...]) -> Path:
    from mcap_ros2.writer import Writer

    with path.open("wb") as fh:
        w = Writer(fh)
        sch = {k: w.register_msgdef(k, v) for k, v in PX4_DEFS.items()}
        for k, t in enumerate(ROS_T.tolist()):
            ns = ROS_T0_NS + k * 20_000_000
            us = 3_000_000 + k * 20_000  # PX4's boot clock
            t = round(t, 3)

            def put(topic: str, kind: str, msg: dict[str, object], dt_ns: int = 0, ns: int = ns) -> None:
                if topic in topics:
                    w.write_message(topic, sch[f"px4_msgs/msg/{kind}"], msg, log_time=ns + dt_ns,
                                    publish_time=ns + dt_ns)  # fmt: skip

            put("/fmu/out/vehicle_attitude", "VehicleAttitude",
                {"timestamp": us, "timestamp_sample": us, "q": _q(40, _ros_pitch(t), -10),
                 "delta_q_reset": [1.0, 0, 0, 0], "quat_reset_counter": 0})  # fmt: skip
            put("/fmu/out/vehicle_attitude_setpoint", "VehicleAttitudeSetpoint",
                {"timestamp": us, "roll_body": 0.0, "pitch_body": 0.0, "yaw_body": 0.0,
                 "yaw_sp_move_rate": 0.0, "q_d": _q(40, 5, -10), "thrust_body": [0.0, 0.0, -0.5],
                 "reset_integral": False, "fw_control_yaw_wheel": False}, 1000)  # fmt: skip
            nan = float("nan")
            control = [_motor(n, t, 0.5, 1.0, 0.3, nan) for n in range(1, 5)] + [nan] * 8
            put("/fmu/out/actuator_motors", "ActuatorMotors",
                {"timestamp": us, "timestamp_sample": us, "reversible_flags": 0,
                 "control": control}, 2000)  # fmt: skip
            pwm = [_motor(n, t, 1500.0, 1950.0, 1300.0, 900.0) for n in range(1, 5)]
            put("/fmu/out/actuator_outputs", "ActuatorOutputs",
                {"timestamp": us, "noutputs": 4, "output": pwm + [0.0] * 12}, 3000)  # fmt: skip
            if k % 25 == 0:  # 2 Hz
                put("/fmu/out/vehicle_status", "VehicleStatus",
                    {"timestamp": us, "armed_time": 0, "takeoff_time": 0,
                     "arming_state": 2 if _armed_at(t) else 1, "nav_state": 2}, 4000)  # fmt: skip
                put("/fmu/out/vehicle_land_detected", "VehicleLandDetected",
                    {"timestamp": us, "freefall": False, "ground_contact": _landed_at(t),
                     "maybe_landed": _landed_at(t), "landed": _landed_at(t),
                     "in_ground_effect": False}, 5000)  # fmt: skip
        w.finish()  # type: ignore[no-untyped-call]
    return path


PX4_ALL = (
    "/fmu/out/vehicle_attitude",
    "/fmu/out/vehicle_attitude_setpoint",
    "/fmu/out/actuator_motors",
    "/fmu/out/actuator_outputs",
    "/fmu/out/vehicle_status",
    "/fmu/out/vehicle_land_detected",
)


def _events_of_the_ros_flight(rec: object, motor_source: str) -> None:
    """The events the ROS flights must give (the same flight in both formats)."""
    fe = find_flight_events(rec)  # type: ignore[arg-type]
    track = fe.of_kind("attitude_tracking")
    assert [(round(e.start_s, 2), round(e.end_s, 2), e.severity) for e in track] == [
        (12.0, 12.6, "fail")
    ]
    assert track[0].evidence["max_error_deg"] == pytest.approx(12.0, abs=0.01)
    sat = fe.of_kind("control_saturation")
    assert len(sat) == 1
    assert (round(sat[0].start_s, 2), round(sat[0].end_s, 2)) == CLIP_S
    assert sat[0].evidence["clipping_high"] == ["motor 1", "motor 3"]
    assert sat[0].evidence["clipping_low"] == []
    assert motor_source in str(sat[0].evidence["series"])
    assert fe.loss_of_control is None
    assert fe.of_kind("log_ends_in_flight") == ()  # disarmed and landed at the end
    assert not any("no armed state" in n or "no desired attitude" in n for n in fe.notes)


def test_mcap_px4_msgs_fill_the_event_signals(tmp_path: Path) -> None:
    rec = read_log(_write_px4_mcap(tmp_path / "px4.mcap", PX4_ALL))
    s = rec.signals
    assert s["pitch_desired"].source == "/fmu/out/vehicle_attitude_setpoint.q_d"
    np.testing.assert_allclose(s["pitch_desired"].values, 5 * DEG, atol=1e-6)
    np.testing.assert_allclose(s["roll_desired"].values, -10 * DEG, atol=1e-6)
    # ActuatorMotors gives the motors (normalised, NaN while disarmed is no sample); the
    # ActuatorOutputs topic stays raw
    assert [s[f"motor_{n}"].source for n in range(1, 5)] == [
        f"/fmu/out/actuator_motors.control[{i}]" for i in range(4)
    ]
    assert "motor_5" not in s
    assert s["motor_1"].unit == "1"
    assert s["motor_1"].time_s[0] == pytest.approx(ARMED_S[0], abs=0.03)
    assert "raw:/fmu/out/actuator_outputs.output[0]" in s
    armed, landed = s["armed"], s["landed"]
    assert armed.source == "/fmu/out/vehicle_status.arming_state"
    np.testing.assert_array_equal(armed.values, [1.0 if _armed_at(t) else 0.0 for t in armed.time_s])
    assert set(np.round(armed.time_s[np.flatnonzero(np.diff(armed.values)) + 1], 2)) == set(ARMED_S)
    assert landed.source == "/fmu/out/vehicle_land_detected.landed"
    np.testing.assert_array_equal(landed.values, [1.0 if _landed_at(t) else 0.0 for t in landed.time_s])
    _events_of_the_ros_flight(rec, "actuator_motors")


def test_mcap_actuator_outputs_give_the_motors_only_without_actuator_motors(tmp_path: Path) -> None:
    topics = tuple(t for t in PX4_ALL if t != "/fmu/out/actuator_motors")
    rec = read_log(_write_px4_mcap(tmp_path / "out.mcap", topics))
    assert [rec.signals[f"motor_{n}"].source for n in range(1, 5)] == [
        f"/fmu/out/actuator_outputs.output[{i}]" for i in range(4)
    ]
    assert "motor_5" not in rec.signals  # noutputs 4
    assert any("taken as motors 1-4" in d.message for d in rec.diagnostics)
    _events_of_the_ros_flight(rec, "actuator_outputs")


def test_a_ros_log_without_the_signals_says_so(tmp_path: Path) -> None:
    rec = read_log(_write_px4_mcap(tmp_path / "att.mcap", ("/fmu/out/vehicle_attitude",)))
    assert not {"pitch_desired", "armed", "landed", "motor_1"} & set(rec.signals)
    fe = find_flight_events(rec)
    assert fe.events == ()
    assert any("no desired attitude" in n for n in fe.notes)
    assert any("no armed state; every sample is taken as armed" in n for n in fe.notes)
    assert any("no motor outputs" in n for n in fe.notes)


MAVROS_DEFS = {
    "mavros_msgs/msg/State": "std_msgs/Header header\nbool connected\nbool armed\nbool guided\n"
    "bool manual_input\nstring mode\nuint8 system_status\n",
    "mavros_msgs/msg/ExtendedState": "std_msgs/Header header\nuint8 vtol_state\nuint8 landed_state\n",
    "mavros_msgs/msg/AttitudeTarget": "std_msgs/Header header\nuint8 type_mask\n"
    "geometry_msgs/Quaternion orientation\ngeometry_msgs/Vector3 body_rate\nfloat32 thrust\n",
    "mavros_msgs/msg/RCOut": "std_msgs/Header header\nuint16[] channels\n",
}


def _enu_flu(yaw_deg: float, pitch_deg: float, roll_deg: float) -> dict[str, float]:
    """mavros's orientation (body FLU in ENU, x y z w) of an aviation attitude, by scipy: the
    FRD-in-NED rotation conjugated by the NED->ENU and FRD->FLU axis swaps."""
    ned = Rotation.from_euler("ZYX", [yaw_deg, pitch_deg, roll_deg], degrees=True)
    swap = Rotation.from_matrix([[0, 1, 0], [1, 0, 0], [0, 0, -1]])  # NED <-> ENU
    flip = Rotation.from_matrix([[1, 0, 0], [0, -1, 0], [0, 0, -1]])  # FRD <-> FLU
    x, y, z, w = (swap * ned * flip).as_quat()
    return {"x": float(x), "y": float(y), "z": float(z), "w": float(w)}


def _write_mavros_bag(path: Path) -> Path:
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    for name, text in MAVROS_DEFS.items():
        store.register(get_types_from_msg(text, name))
    ty = store.types
    Header, Time = ty["std_msgs/msg/Header"], ty["builtin_interfaces/msg/Time"]
    Quat, Vec = ty["geometry_msgs/msg/Quaternion"], ty["geometry_msgs/msg/Vector3"]
    with Writer(path) as w:
        conns = {
            "/mavros/imu/data": w.add_connection(
                "/mavros/imu/data", "sensor_msgs/msg/Imu", typestore=store
            ),
            "/mavros/setpoint_raw/target_attitude": w.add_connection(
                "/mavros/setpoint_raw/target_attitude", "mavros_msgs/msg/AttitudeTarget", typestore=store
            ),
            "/mavros/rc/out": w.add_connection(
                "/mavros/rc/out", "mavros_msgs/msg/RCOut", typestore=store
            ),
            "/mavros/state": w.add_connection("/mavros/state", "mavros_msgs/msg/State", typestore=store),
            "/mavros/extended_state": w.add_connection(
                "/mavros/extended_state", "mavros_msgs/msg/ExtendedState", typestore=store
            ),
        }

        def put(topic: str, ns: int, msg: object) -> None:
            w.write(conns[topic], ns, store.serialize_ros1(msg, conns[topic].msgtype))

        for k, t in enumerate(ROS_T.tolist()):
            t = round(t, 3)
            ns = ROS_T0_NS + k * 20_000_000
            hdr = Header(seq=k, stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id="base_link")
            imu = ty["sensor_msgs/msg/Imu"](
                header=hdr, orientation=Quat(**_enu_flu(40, _ros_pitch(t), -10)),
                orientation_covariance=np.zeros(9), angular_velocity=Vec(x=0.0, y=0.0, z=0.0),
                angular_velocity_covariance=np.zeros(9), linear_acceleration=Vec(x=0.0, y=0.0, z=9.8),
                linear_acceleration_covariance=np.zeros(9),
            )  # fmt: skip
            put("/mavros/imu/data", ns, imu)
            # the first second's targets carry no attitude (type_mask IGNORE_ATTITUDE)
            ignore = t < 0.5
            q = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 0.0} if ignore else _enu_flu(40, 5, -10)
            target = ty["mavros_msgs/msg/AttitudeTarget"](
                header=hdr, type_mask=128 if ignore else 7, orientation=Quat(**q),
                body_rate=Vec(x=0.0, y=0.0, z=0.0), thrust=0.5,
            )  # fmt: skip
            put("/mavros/setpoint_raw/target_attitude", ns + 1000, target)
            pwm = [int(_motor(n, t, 1500, 1900, 1300, 1000)) for n in range(1, 5)] + [0] * 4
            rc = ty["mavros_msgs/msg/RCOut"](header=hdr, channels=np.asarray(pwm, dtype=np.uint16))
            put("/mavros/rc/out", ns + 2000, rc)
            if k % 50 == 0:  # 1 Hz
                state = ty["mavros_msgs/msg/State"](
                    header=hdr, connected=True, armed=_armed_at(t), guided=False, manual_input=True,
                    mode="STABILIZE", system_status=4,
                )  # fmt: skip
                put("/mavros/state", ns + 3000, state)
                landed = 1 if _landed_at(t) else (4 if t >= 15.0 else 2)
                ext = ty["mavros_msgs/msg/ExtendedState"](header=hdr, vtol_state=0, landed_state=landed)
                put("/mavros/extended_state", ns + 4000, ext)
    return path


def test_ros1_bag_mavros_fills_the_event_signals(tmp_path: Path) -> None:
    rec = read_log(_write_mavros_bag(tmp_path / "mavros.bag"))
    s = rec.signals
    assert s["pitch"].source == "/mavros/imu/data.orientation"
    np.testing.assert_allclose(s["pitch"].values[(ROS_T >= 3) & (ROS_T < 5)], 5 * DEG, atol=1e-6)
    pd = s["pitch_desired"]
    assert pd.source == "/mavros/setpoint_raw/target_attitude.orientation"
    assert pd.samples == ROS_T.size - 25  # the 25 targets without an attitude are left out
    np.testing.assert_allclose(pd.values, 5 * DEG, atol=1e-6)
    np.testing.assert_allclose(s["roll_desired"].values, -10 * DEG, atol=1e-6)
    assert any("25 AttitudeTarget message(s) carry no attitude" in d.message for d in rec.diagnostics)
    assert not any(d.damage for d in rec.diagnostics)
    assert [s[f"motor_{n}"].source for n in range(1, 5)] == [
        f"/mavros/rc/out.channels[{i}]" for i in range(4)
    ]
    assert "motor_5" not in s  # channels 5-8 carry no output
    assert any("taken as motors 1-4" in d.message for d in rec.diagnostics)
    assert s["armed"].source == "/mavros/state.armed"
    np.testing.assert_array_equal(
        s["armed"].values, [1.0 if _armed_at(t) else 0.0 for t in s["armed"].time_s]
    )
    landed = s["landed"]
    assert landed.source == "/mavros/extended_state.landed_state"
    # ON_GROUND only: IN_AIR and LANDING (15 s) are not landed
    np.testing.assert_array_equal(landed.values, [1.0 if _landed_at(t) else 0.0 for t in landed.time_s])
    _events_of_the_ros_flight(rec, "/mavros/rc/out")


def test_ros2_bag_with_its_definitions(tmp_path: Path) -> None:
    """A rosbag2 (rosbags' writer, version 8: it stores the definitions) with px4_msgs and mavros
    state topics: both give ``armed``; the larger topic's is canonical, the other kept raw."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    for name, text in {**MAVROS_DEFS, **PX4_DEFS}.items():
        store.register(get_types_from_msg(text, name))
    ty = store.types
    out = tmp_path / "bag2"
    with Writer(out, version=8) as w:
        st = w.add_connection("/mavros/state", "mavros_msgs/msg/State", typestore=store)
        vs = w.add_connection("/fmu/out/vehicle_status", "px4_msgs/msg/VehicleStatus", typestore=store)
        ld = w.add_connection(
            "/fmu/out/vehicle_land_detected", "px4_msgs/msg/VehicleLandDetected", typestore=store
        )
        sp = w.add_connection(
            "/fmu/out/vehicle_attitude_setpoint", "px4_msgs/msg/VehicleAttitudeSetpoint", typestore=store
        )
        for k in range(20):
            t = float(k)
            ns = ROS_T0_NS + k * 10**9
            stamp = ty["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=0)
            hdr = ty["std_msgs/msg/Header"](stamp=stamp, frame_id="base_link")
            m = ty["mavros_msgs/msg/State"](
                header=hdr, connected=True, armed=_armed_at(t), guided=False, manual_input=True,
                mode="MANUAL", system_status=4,
            )  # fmt: skip
            w.write(st, ns, store.serialize_cdr(m, st.msgtype))
            for half in (0, 500_000_000):  # 2 Hz: the larger topic
                v = ty["px4_msgs/msg/VehicleStatus"](
                    timestamp=k, armed_time=0, takeoff_time=0,
                    arming_state=2 if _armed_at(t) else 1, nav_state=2,
                )  # fmt: skip
                w.write(vs, ns + half + 1, store.serialize_cdr(v, vs.msgtype))
            land = ty["px4_msgs/msg/VehicleLandDetected"](
                timestamp=k, freefall=False, ground_contact=False, maybe_landed=False,
                landed=_landed_at(t), in_ground_effect=False,
            )  # fmt: skip
            w.write(ld, ns + 2, store.serialize_cdr(land, ld.msgtype))
            s = ty["px4_msgs/msg/VehicleAttitudeSetpoint"](
                timestamp=k, roll_body=0.0, pitch_body=0.0, yaw_body=0.0, yaw_sp_move_rate=0.0,
                q_d=np.asarray(_q(0, -7, 3), dtype=np.float32), thrust_body=np.zeros(3, np.float32),
                reset_integral=False, fw_control_yaw_wheel=False,
            )  # fmt: skip
            w.write(sp, ns + 3, store.serialize_cdr(s, sp.msgtype))
    rec = read_log(out)
    s = rec.signals
    assert s["armed"].source == "/fmu/out/vehicle_status.arming_state"
    assert s["raw:/mavros/state.armed"].samples == 20
    for sig in (s["armed"], s["raw:/mavros/state.armed"]):
        np.testing.assert_array_equal(
            sig.values, [float(_armed_at(math.floor(t + 1e-6))) for t in sig.time_s]
        )
    np.testing.assert_array_equal(s["landed"].values, [float(_landed_at(t)) for t in s["landed"].time_s])
    np.testing.assert_allclose(s["pitch_desired"].values, -7 * DEG, atol=1e-6)
    np.testing.assert_allclose(s["roll_desired"].values, 3 * DEG, atol=1e-6)


def test_a_bare_ros2_bag_uses_the_shipped_mavros_definitions(tmp_path: Path) -> None:
    """A Humble-style ``.db3`` carries no definitions (here: rosbags' version 8 bag with its
    message_definitions rows deleted). The mavros State, ExtendedState and AttitudeTarget types
    are shipped (parsers/msg_defs/mavros_msgs), so they decode; a px4_msgs VehicleStatus is not,
    and gets a note, not a damage count."""
    import sqlite3

    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    for name, text in {**MAVROS_DEFS, **PX4_DEFS}.items():
        store.register(get_types_from_msg(text, name))
    ty = store.types
    out = tmp_path / "bare"
    with Writer(out, version=8) as w:
        conns = {
            n: w.add_connection(f"/t/{n.split('/')[-1]}", n, typestore=store)
            for n in (
                "mavros_msgs/msg/State",
                "mavros_msgs/msg/ExtendedState",
                "mavros_msgs/msg/AttitudeTarget",
                "px4_msgs/msg/VehicleStatus",
            )
        }
        for k in range(20):
            t = float(k)
            ns = ROS_T0_NS + k * 10**9
            stamp = ty["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=0)
            hdr = ty["std_msgs/msg/Header"](stamp=stamp, frame_id="base_link")
            msgs = {
                "mavros_msgs/msg/State": ty["mavros_msgs/msg/State"](
                    header=hdr, connected=True, armed=_armed_at(t), guided=False,
                    manual_input=True, mode="STABILIZE", system_status=4,
                ),
                "mavros_msgs/msg/ExtendedState": ty["mavros_msgs/msg/ExtendedState"](
                    header=hdr, vtol_state=0, landed_state=1 if _landed_at(t) else 2
                ),
                "mavros_msgs/msg/AttitudeTarget": ty["mavros_msgs/msg/AttitudeTarget"](
                    header=hdr, type_mask=7,
                    orientation=ty["geometry_msgs/msg/Quaternion"](**_enu_flu(10, 4, -6)),
                    body_rate=ty["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0), thrust=0.5,
                ),
                "px4_msgs/msg/VehicleStatus": ty["px4_msgs/msg/VehicleStatus"](
                    timestamp=k, armed_time=0, takeoff_time=0, arming_state=2, nav_state=2
                ),
            }  # fmt: skip
            for n, m in msgs.items():
                w.write(conns[n], ns, store.serialize_cdr(m, n))
    with sqlite3.connect(out / "bare.db3") as db:
        db.execute("DELETE FROM message_definitions")
    rec = read_log(out)
    s = rec.signals
    np.testing.assert_array_equal(s["armed"].values, [float(_armed_at(t)) for t in s["armed"].time_s])
    np.testing.assert_array_equal(s["landed"].values, [float(_landed_at(t)) for t in s["landed"].time_s])
    np.testing.assert_allclose(s["pitch_desired"].values, 4 * DEG, atol=1e-6)
    np.testing.assert_allclose(s["roll_desired"].values, -6 * DEG, atol=1e-6)
    assert not any(d.damage for d in rec.diagnostics)
    (note,) = [d for d in rec.diagnostics if "no typestore" in d.message]
    assert note.message.startswith(
        "/t/VehicleStatus: type px4_msgs/msg/VehicleStatus is in no typestore"
    )
