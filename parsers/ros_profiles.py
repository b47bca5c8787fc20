"""Default mappings of ROS message types to canonical signals, shared by the MCAP and bag readers.

A profile is chosen by the message TYPE (``sensor_msgs/msg/Imu`` and ROS 1's ``sensor_msgs/Imu`` are
the same type here), never only by the topic name. ``--map`` overrides with sources written
``<topic>.<field path>``, e.g. ``"/joy.axes[1]"`` or ``"/imu.angular_velocity.y"``.

=================================  ==============================  ==================================
type                               canonical                       from (and convention)
=================================  ==============================  ==================================
sensor_msgs/Imu (also mavros       pitch, roll                     orientation (x, y, z, w), body FLU
``/mavros/imu/data``)                                              to world ENU (REP 103); Euler ZYX;
                                                                   pitch negated (REP 103 pitch is
                                                                   positive nose down)
                                   pitch_rate, roll_rate           -angular_velocity.y,
                                                                   angular_velocity.x
sensor_msgs/Joy                    stick_pitch, stick_roll         with 5 or more axes (Xbox layout of
                                                                   the ``joy`` driver: right stick
                                                                   axes[3] left/right, axes[4]
                                                                   up/down): -axes[4], -axes[3];
                                                                   with fewer: -axes[1], -axes[0].
                                                                   The driver gives +1 for stick
                                                                   pushed up (forward) or left;
                                                                   canonical is + for pulled back and
                                                                   for right, hence the signs.
mavros_msgs/RCIn                   stick_roll, stick_pitch         channels[0], channels[1] (PWM, AETR
                                                                   order, 1100/1500/1900 us)
mavros_msgs/RCOut                  motor_1 .. motor_8              channels[0..7] [us], every channel
                                                                   that carries a value; a note says
                                                                   they are taken as motors (a
                                                                   vehicle with surfaces on them
                                                                   needs ``--map``)
mavros_msgs/AttitudeTarget         pitch_desired, roll_desired     orientation (x, y, z, w), as Imu
                                                                   (mavros gives FLU in ENU); a
                                                                   message with type_mask
                                                                   IGNORE_ATTITUDE (128) or a zero
                                                                   quaternion has no attitude
mavros_msgs/State                  armed                           armed
mavros_msgs/ExtendedState          landed                          landed_state == 1 (ON_GROUND);
                                                                   0 (UNDEFINED) is no sample
px4_msgs/VehicleAttitude           pitch, roll                     q (w, x, y, z), FRD to NED
px4_msgs/VehicleAngularVelocity    pitch_rate, roll_rate           xyz[1], xyz[0] (FRD)
px4_msgs/ManualControlSetpoint     stick_pitch, stick_roll         -pitch, roll (else -x, y: before
                                                                   PX4 v1.14)
px4_msgs/VehicleAttitudeSetpoint   pitch_desired, roll_desired     q_d (w, x, y, z), FRD to NED
px4_msgs/ActuatorMotors            motor_1 .. motor_8              control[0..7] (normalised 0 to 1;
                                                                   NaN, a stopped motor, is no
                                                                   sample)
px4_msgs/ActuatorOutputs           motor_1 .. motor_8              output[i] for i < noutputs [us],
                                                                   only where no ActuatorMotors
                                                                   topic gives the motors (a note
                                                                   says they are taken as motors)
px4_msgs/VehicleStatus             armed                           arming_state == 2 (ARMED)
px4_msgs/VehicleLandDetected       landed                          landed
geometry_msgs/Twist(Stamped)       (raw only)                      linear.x, angular.x/y/z: a Twist is
                                                                   a command on one topic and a
                                                                   measured velocity on another, so
                                                                   name it with ``--map``
foxglove.PoseInFrame (protobuf)    pitch, roll                     pose.orientation (x, y, z, w), as
                                                                   Imu: Foxglove's frames are ROS's
                                                                   (x forward, y left, z up)
foxglove.FrameTransform            pitch, roll                     rotation (x, y, z, w) of the child
(protobuf)                                                         frame in the parent, as Imu; only
                                                                   for a topic naming one frame pair
foxglove.Odometry (protobuf)       pitch, roll                     pose.orientation, as Imu
                                   pitch_rate, roll_rate           -angular_velocity.y,
                                                                   angular_velocity.x (rad/s in
                                                                   child_frame_id, the body)
=================================  ==============================  ==================================

Protobuf messages have no ROS type: their profiles are keyed by the message's full name, with the
field names of Foxglove's published ``.proto`` schemas (foxglove/foxglove-sdk, ``schemas/proto``).

Every field a profile reads is also kept as ``raw:<topic>.<field>``.

Quaternions are checked for unit norm: within :data:`QUAT_TOLERANCE` they are used as they are,
within :data:`QUAT_DROP` normalised, beyond (including the all-zero "no orientation" quaternion of
REP 145) the sample is dropped and counted.
"""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .mapping import PwmRange, normalise_pwm
from .record import MAX_MOTORS, FloatArray

__all__ = [
    "PROFILES",
    "QUAT_DROP",
    "QUAT_TOLERANCE",
    "Derived",
    "Profile",
    "field_value",
    "normalise_type",
    "parse_field_path",
    "profile_for",
    "quaternion_to_pitch_roll",
    "quaternion_to_pitch_roll_scipy",
    "split_source",
]

QUAT_TOLERANCE = 1e-3
QUAT_DROP = 0.1
_JOY_AXES = 8
_RC_CHANNELS = 8

PathToken = str | int
_TOKEN_RE = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)")


@dataclass(frozen=True)
class Derived:
    """One signal a profile derives.

    Attributes
    ----------
    name
        Canonical name, or ``"raw:<field>"`` (the reader prefixes the topic).
    values
        Sample values (NaN where a sample is dropped). [unit]
    unit
        ``"rad"``, ``"rad/s"``, ``"1"``, or a raw unit such as ``"us"``.
    field
        The field (or fields) it comes from, for provenance.
    """

    name: str
    values: FloatArray
    unit: str
    field: str


@dataclass(frozen=True)
class Profile:
    """How messages of one type become signals.

    Attributes
    ----------
    type_name
        Normalised type (``package/Name``).
    columns
        Field paths read from each message (a missing field reads as NaN).
    build
        Columns (by path) to derived signals and notes (``(kind, message, count)``).
    stamped
        True when the type has a ``header.stamp``.
    rank
        Topics of a lower rank give their canonical signals first (a signal two topics give is
        kept canonical from the first, raw from the other): px4_msgs ActuatorOutputs (rank 1)
        gives the motors only where no ActuatorMotors topic does.
    """

    type_name: str
    columns: tuple[str, ...]
    build: Callable[[dict[str, FloatArray]], tuple[list[Derived], list[tuple[str, str, int]]]]
    stamped: bool = True
    rank: int = 0


def normalise_type(name: str) -> str:
    """``sensor_msgs/msg/Imu`` or ``sensor_msgs/Imu`` -> ``sensor_msgs/Imu``."""
    parts = [p for p in name.strip().split("/") if p]
    if len(parts) == 3 and parts[1] in ("msg", "srv", "action"):
        parts = [parts[0], parts[2]]
    return "/".join(parts)


def parse_field_path(path: str) -> tuple[PathToken, ...]:
    """``"axes[4]"`` -> ``("axes", 4)``; ``"orientation.x"`` -> ``("orientation", "x")``.

    Raises
    ------
    ValueError
        The path is not a dotted list of names with optional ``[index]`` suffixes.
    """
    tokens: list[PathToken] = []
    for part in path.split("."):
        m = _TOKEN_RE.fullmatch(part)
        if m is None:
            raise ValueError(f"{path!r} is not a field path such as 'axes[1]' or 'orientation.x'")
        tokens.append(m.group(1))
        tokens.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    return tuple(tokens)


def split_source(source: str) -> tuple[str, str]:
    """``"/joy.axes[1]"`` -> ``("/joy", "axes[1]")`` (ROS topic names never contain a dot).

    Raises
    ------
    ValueError
        The source has no field part.
    """
    topic, dot, path = source.partition(".")
    if not dot or not topic or not path:
        raise ValueError(f"{source!r} is not '<topic>.<field>' such as '/joy.axes[1]'")
    parse_field_path(path)
    return topic, path


def field_value(msg: object, tokens: Sequence[PathToken]) -> float:
    """The numeric field of a decoded message at ``tokens``, or NaN where it is absent."""
    cur: object = msg
    for tok in tokens:
        try:
            if isinstance(tok, int):
                cur = cur[tok]  # type: ignore[index]
            elif isinstance(cur, dict):
                cur = cur[tok]
            else:
                cur = getattr(cur, tok)
        except (AttributeError, IndexError, KeyError, TypeError):
            return math.nan
    try:
        return float(cur)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.nan


def quaternion_to_pitch_roll(q: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Pitch and roll (Euler ZYX) of quaternions (w, x, y, z), shape (n, 4), in closed form. [rad]

    ``pitch = atan2(2 (w y - z x), hypot(1 - 2 (y^2 + z^2), 2 (x y + w z)))``,
    ``roll = atan2(2 (w x + y z), 1 - 2 (x^2 + y^2))`` after normalising. The reference is :func:`quaternion_to_pitch_roll_scipy` (the tests compare the two);
    this form avoids importing scipy (about 0.35 s) for every ROS log with attitude.
    """
    if q.shape[0] == 0:
        return np.zeros(0), np.zeros(0)
    u = q / np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = u[:, 0], u[:, 1], u[:, 2], u[:, 3]
    # atan2 of sin and cos from the rotation matrix (asin loses digits near +-90 deg).
    cos_p = np.hypot(1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + w * z))
    pitch = np.arctan2(2.0 * (w * y - z * x), cos_p)
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    return pitch, roll


def quaternion_to_pitch_roll_scipy(q: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The library reference of :func:`quaternion_to_pitch_roll`: scipy's ``as_euler("ZYX")``. [rad]"""
    from scipy.spatial.transform import Rotation

    if q.shape[0] == 0:
        return np.zeros(0), np.zeros(0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # gimbal lock at +-90 deg pitch
        ypr = Rotation.from_quat(q, scalar_first=True).as_euler("ZYX")
    return np.ascontiguousarray(ypr[:, 1]), np.ascontiguousarray(ypr[:, 2])


def _quaternion_checked(q: FloatArray, field: str) -> tuple[FloatArray, list[tuple[str, str, int]]]:
    """Rows of ``q`` normalised where slightly off unit norm, NaN where far off; notes."""
    notes: list[tuple[str, str, int]] = []
    norm = np.linalg.norm(q, axis=1)
    err = np.abs(norm - 1.0)
    bad = ~(err <= QUAT_DROP)
    fix = (err > QUAT_TOLERANCE) & ~bad
    out = q.copy()
    out[fix] /= norm[fix, None]
    out[bad] = np.nan
    if fix.any():
        notes.append(
            (
                "note",
                f"{int(fix.sum())} {field} quaternions slightly off unit norm were normalised",
                int(fix.sum()),
            )
        )
    if bad.any():
        lo, hi = float(np.nanmin(norm[bad])), float(np.nanmax(norm[bad]))
        notes.append(
            (
                "bad-frames",
                f"{int(bad.sum())} {field} quaternions with norm {lo:.3g} to {hi:.3g} (not unit) "
                "were dropped; pitch and roll are not taken from them",
                int(bad.sum()),
            )
        )
    return out, notes


def _attitude(
    q_wxyz: FloatArray, field: str, flu: bool
) -> tuple[list[Derived], list[tuple[str, str, int]]]:
    q, notes = _quaternion_checked(q_wxyz, field)
    ok = np.all(np.isfinite(q), axis=1)
    pitch = np.full(q.shape[0], np.nan)
    roll = np.full(q.shape[0], np.nan)
    if ok.any():
        p, r = quaternion_to_pitch_roll(q[ok])
        pitch[ok] = -p if flu else p
        roll[ok] = r
    return [Derived("pitch", pitch, "rad", field), Derived("roll", roll, "rad", field)], notes


def _raw(cols: dict[str, FloatArray], names: Sequence[str], unit: str) -> list[Derived]:
    return [
        Derived(f"raw:{n}", cols[n], unit, n)
        for n in names
        if n in cols and bool(np.isfinite(cols[n]).any())
    ]


_IMU_Q = ("orientation.x", "orientation.y", "orientation.z", "orientation.w")
_IMU_W = ("angular_velocity.x", "angular_velocity.y", "angular_velocity.z")


def _imu(cols: dict[str, FloatArray]) -> tuple[list[Derived], list[tuple[str, str, int]]]:
    q = np.column_stack([cols[_IMU_Q[3]], cols[_IMU_Q[0]], cols[_IMU_Q[1]], cols[_IMU_Q[2]]])
    out, notes = _attitude(q, "orientation", flu=True)
    out.append(Derived("roll_rate", cols[_IMU_W[0]], "rad/s", _IMU_W[0]))
    out.append(Derived("pitch_rate", -cols[_IMU_W[1]], "rad/s", f"-{_IMU_W[1]}"))
    out += _raw(cols, _IMU_Q + _IMU_W, "")
    return out, notes


_JOY = tuple(f"axes[{i}]" for i in range(_JOY_AXES))


def _joy(cols: dict[str, FloatArray]) -> tuple[list[Derived], list[tuple[str, str, int]]]:
    has5 = bool(np.isfinite(cols["axes[4]"]).any())
    pitch_ax, roll_ax = ("axes[4]", "axes[3]") if has5 else ("axes[1]", "axes[0]")
    out = [
        Derived("stick_pitch", -cols[pitch_ax], "1", f"-{pitch_ax}"),
        Derived("stick_roll", -cols[roll_ax], "1", f"-{roll_ax}"),
    ]
    return out + _raw(cols, _JOY, "1"), []


_RC = tuple(f"channels[{i}]" for i in range(_RC_CHANNELS))


def _rcin(cols: dict[str, FloatArray]) -> tuple[list[Derived], list[tuple[str, str, int]]]:
    cal = PwmRange()
    out = [
        Derived("stick_roll", normalise_pwm(cols["channels[0]"], cal), "1", "channels[0]"),
        Derived("stick_pitch", normalise_pwm(cols["channels[1]"], cal), "1", "channels[1]"),
    ]
    return out + _raw(cols, _RC, "us"), []


def _motors(
    cols: dict[str, FloatArray], names: Sequence[str], unit: str, what: str
) -> tuple[list[Derived], list[tuple[str, str, int]]]:
    """``motor_<n>`` from the columns ``names`` that carry a value, with a note naming them."""
    out: list[Derived] = []
    for n, c in enumerate(names[:MAX_MOTORS], start=1):
        v = cols[c]
        if bool(np.isfinite(v).any()):
            out.append(Derived(f"motor_{n}", v, unit, c))
    if not out:
        return [], []
    note = (
        f"{what} {', '.join(d.field for d in out)} taken as motors 1-{len(out)} (a multicopter's "
        "outputs; a vehicle with control surfaces on them needs --map)"
    )
    return out, [("note", note, len(out))]


def _rcout(cols: dict[str, FloatArray]) -> tuple[list[Derived], list[tuple[str, str, int]]]:
    pwm = {c: np.where(cols[c] > 0, cols[c], np.nan) for c in _RC}  # 0: no output on the channel
    out, notes = _motors(pwm, _RC, "us", "the RCOut channels")
    return out + _raw(cols, _RC, "us"), notes


_MAVROS_Q = ("orientation.x", "orientation.y", "orientation.z", "orientation.w")
_IGNORE_ATTITUDE = 128  # mavros_msgs/AttitudeTarget type_mask bit


def _desired(
    q_wxyz: FloatArray, has: npt.NDArray[np.bool_], field: str, flu: bool, what: str
) -> tuple[list[Derived], list[tuple[str, str, int]]]:
    """``pitch_desired``/``roll_desired`` from the rows of ``q_wxyz`` that carry an attitude."""
    pitch = np.full(q_wxyz.shape[0], np.nan)
    roll = np.full(q_wxyz.shape[0], np.nan)
    notes: list[tuple[str, str, int]] = []
    if has.any():
        att, notes = _attitude(q_wxyz[has], field, flu)
        pitch[has], roll[has] = att[0].values, att[1].values
    n = int(np.count_nonzero(~has))
    if n:
        notes.append(("note", f"{n} {what} message(s) carry no attitude (left out)", n))
    return [
        Derived("pitch_desired", pitch, "rad", field),
        Derived("roll_desired", roll, "rad", field),
    ], notes


def _attitude_target(cols: dict[str, FloatArray]) -> tuple[list[Derived], list[tuple[str, str, int]]]:
    q = np.column_stack([cols[_MAVROS_Q[3]], cols[_MAVROS_Q[0]], cols[_MAVROS_Q[1]], cols[_MAVROS_Q[2]]])
    mask = np.nan_to_num(cols["type_mask"], nan=0.0).astype(np.int64)
    with np.errstate(invalid="ignore"):
        has = ((mask & _IGNORE_ATTITUDE) == 0) & (np.nan_to_num(np.linalg.norm(q, axis=1)) > 0)
    out, notes = _desired(q, has, "orientation", True, "AttitudeTarget")
    return out + _raw(cols, (*_MAVROS_Q, "type_mask"), ""), notes


def _state(cols: dict[str, FloatArray]) -> tuple[list[Derived], list[tuple[str, str, int]]]:
    return [Derived("armed", (np.nan_to_num(cols["armed"]) != 0).astype(np.float64), "1", "armed")], []


_LANDED_ON_GROUND = 1  # mavros_msgs/ExtendedState (and MAVLink) LANDED_STATE_ON_GROUND


def _extended_state(cols: dict[str, FloatArray]) -> tuple[list[Derived], list[tuple[str, str, int]]]:
    state = cols["landed_state"]
    landed = np.where(state > 0, (state == _LANDED_ON_GROUND).astype(np.float64), np.nan)
    return [Derived("landed", landed, "1", "landed_state")], []


_PX4_Q = ("q[0]", "q[1]", "q[2]", "q[3]")


def _px4_attitude(cols: dict[str, FloatArray]) -> tuple[list[Derived], list[tuple[str, str, int]]]:
    q = np.column_stack([cols[c] for c in _PX4_Q])
    out, notes = _attitude(q, "q", flu=False)
    return out + _raw(cols, _PX4_Q, ""), notes


_PX4_QD = ("q_d[0]", "q_d[1]", "q_d[2]", "q_d[3]")
_PX4_CONTROL = tuple(f"control[{i}]" for i in range(MAX_MOTORS))
_PX4_OUTPUT = tuple(f"output[{i}]" for i in range(MAX_MOTORS))
_ARMING_STATE_ARMED = 2  # px4_msgs/VehicleStatus ARMING_STATE_ARMED (v1.13 to main)


def _px4_setpoint(cols: dict[str, FloatArray]) -> tuple[list[Derived], list[tuple[str, str, int]]]:
    q = np.column_stack([cols[c] for c in _PX4_QD])
    has = np.all(np.isfinite(q), axis=1) & (np.nan_to_num(np.linalg.norm(q, axis=1)) > 0)
    out, notes = _desired(q, has, "q_d", False, "VehicleAttitudeSetpoint")
    return out + _raw(cols, _PX4_QD, ""), notes


def _px4_motors(cols: dict[str, FloatArray]) -> tuple[list[Derived], list[tuple[str, str, int]]]:
    out = [
        Derived(f"motor_{i + 1}", cols[c], "1", c)
        for i, c in enumerate(_PX4_CONTROL)
        if bool(np.isfinite(cols[c]).any())
    ]
    return out, []


def _px4_outputs(cols: dict[str, FloatArray]) -> tuple[list[Derived], list[tuple[str, str, int]]]:
    n = int(np.nanmax(cols["noutputs"])) if bool(np.isfinite(cols["noutputs"]).any()) else 0
    used = {c: np.where(cols[c] > 0, cols[c], np.nan) for c in _PX4_OUTPUT[:n]}
    out, notes = _motors(used, _PX4_OUTPUT[:n], "us", "the ActuatorOutputs outputs")
    return out + _raw(cols, _PX4_OUTPUT, "us"), notes


def _px4_status(cols: dict[str, FloatArray]) -> tuple[list[Derived], list[tuple[str, str, int]]]:
    state = cols["arming_state"]
    armed = np.where(np.isfinite(state), (state == _ARMING_STATE_ARMED).astype(np.float64), np.nan)
    return [Derived("armed", armed, "1", "arming_state")], []


def _px4_land(cols: dict[str, FloatArray]) -> tuple[list[Derived], list[tuple[str, str, int]]]:
    v = cols["landed"]
    return [
        Derived("landed", np.where(np.isfinite(v), (v != 0).astype(np.float64), np.nan), "1", "landed")
    ], []


def _px4_rates(cols: dict[str, FloatArray]) -> tuple[list[Derived], list[tuple[str, str, int]]]:
    return [
        Derived("roll_rate", cols["xyz[0]"], "rad/s", "xyz[0]"),
        Derived("pitch_rate", cols["xyz[1]"], "rad/s", "xyz[1]"),
    ], []


def _px4_manual(cols: dict[str, FloatArray]) -> tuple[list[Derived], list[tuple[str, str, int]]]:
    new = bool(np.isfinite(cols["pitch"]).any())
    p, r = ("pitch", "roll") if new else ("x", "y")
    return [
        Derived("stick_pitch", -cols[p], "1", f"-{p}"),
        Derived("stick_roll", cols[r], "1", r),
    ], []


def _twist(
    prefix: str,
) -> Callable[[dict[str, FloatArray]], tuple[list[Derived], list[tuple[str, str, int]]]]:
    names = tuple(f"{prefix}{f}" for f in ("linear.x", "angular.x", "angular.y", "angular.z"))

    def build(cols: dict[str, FloatArray]) -> tuple[list[Derived], list[tuple[str, str, int]]]:
        return _raw(cols, names, ""), []

    return build


_TWIST = tuple(f"{f}" for f in ("linear.x", "angular.x", "angular.y", "angular.z"))


def _foxglove_quaternion(
    prefix: str, rates: str | None = None
) -> Callable[[dict[str, FloatArray]], tuple[list[Derived], list[tuple[str, str, int]]]]:
    """Pitch and roll from the quaternion at ``prefix`` (FLU in ENU, as Imu), rates from ``rates``."""
    qn = tuple(f"{prefix}.{c}" for c in ("x", "y", "z", "w"))
    wn = tuple(f"{rates}.{c}" for c in ("x", "y", "z")) if rates else ()

    def build(cols: dict[str, FloatArray]) -> tuple[list[Derived], list[tuple[str, str, int]]]:
        q = np.column_stack([cols[qn[3]], cols[qn[0]], cols[qn[1]], cols[qn[2]]])
        out, notes = _attitude(q, prefix, flu=True)
        if wn:
            out.append(Derived("roll_rate", cols[wn[0]], "rad/s", wn[0]))
            out.append(Derived("pitch_rate", -cols[wn[1]], "rad/s", f"-{wn[1]}"))
        return out + _raw(cols, qn + wn, ""), notes

    return build


def _fox_columns(prefix: str, rates: str | None = None) -> tuple[str, ...]:
    q = tuple(f"{prefix}.{c}" for c in ("x", "y", "z", "w"))
    return q + (tuple(f"{rates}.{c}" for c in ("x", "y", "z")) if rates else ())


#: Profiles by normalised type name.
PROFILES: dict[str, Profile] = {
    p.type_name: p
    for p in (
        Profile("sensor_msgs/Imu", _IMU_Q + _IMU_W, _imu),
        Profile("sensor_msgs/Joy", _JOY, _joy),
        Profile("mavros_msgs/RCIn", _RC, _rcin),
        Profile("mavros_msgs/RCOut", _RC, _rcout),
        Profile("mavros_msgs/AttitudeTarget", (*_MAVROS_Q, "type_mask"), _attitude_target),
        Profile("mavros_msgs/State", ("armed",), _state),
        Profile("mavros_msgs/ExtendedState", ("landed_state",), _extended_state),
        Profile("px4_msgs/VehicleAttitudeSetpoint", _PX4_QD, _px4_setpoint, stamped=False),
        Profile("px4_msgs/ActuatorMotors", _PX4_CONTROL, _px4_motors, stamped=False),
        Profile(
            "px4_msgs/ActuatorOutputs", ("noutputs", *_PX4_OUTPUT), _px4_outputs, stamped=False, rank=1
        ),
        Profile("px4_msgs/VehicleStatus", ("arming_state",), _px4_status, stamped=False),
        Profile("px4_msgs/VehicleLandDetected", ("landed",), _px4_land, stamped=False),
        Profile("px4_msgs/VehicleAttitude", _PX4_Q, _px4_attitude, stamped=False),
        Profile("px4_msgs/VehicleAngularVelocity", ("xyz[0]", "xyz[1]"), _px4_rates, stamped=False),
        Profile(
            "px4_msgs/ManualControlSetpoint", ("pitch", "roll", "x", "y"), _px4_manual, stamped=False
        ),
        Profile("geometry_msgs/Twist", _TWIST, _twist(""), stamped=False),
        Profile("geometry_msgs/TwistStamped", tuple(f"twist.{f}" for f in _TWIST), _twist("twist.")),
        Profile(
            "foxglove.PoseInFrame",
            _fox_columns("pose.orientation"),
            _foxglove_quaternion("pose.orientation"),
        ),
        Profile("foxglove.FrameTransform", _fox_columns("rotation"), _foxglove_quaternion("rotation")),
        Profile(
            "foxglove.Odometry",
            _fox_columns("pose.orientation", "angular_velocity"),
            _foxglove_quaternion("pose.orientation", "angular_velocity"),
        ),
    )
}


def profile_for(type_name: str) -> Profile | None:
    """The profile of a message type (either ROS spelling), or None."""
    return PROFILES.get(normalise_type(type_name))
