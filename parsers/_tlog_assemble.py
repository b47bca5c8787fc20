"""Turn a tlog scan into a :class:`LogRecord`: the vehicle, its signals, events, parameters, ledger."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from ._mavlink_dialect import enum_name, mode_name, spec_by_name
from ._tlog_clock import CLOCK_STREAMS, Timeline, build_timeline, repair_receive_clock
from ._tlog_scan import MessageTable, TlogScan
from .errors import CorruptLogError, MappingError
from .mapping import (
    ArduPilotChannels,
    PwmRange,
    SignalMap,
    ardupilot_channels,
    motor_channels,
    normalise_pwm,
    unit_factor,
)
from .record import CANONICAL_SIGNALS, Diagnostic, Event, FloatArray, LogRecord, Segment, Signal

__all__ = ["DEFAULT_MESSAGES", "assemble", "wanted_messages"]

#: Message types always decoded.
DEFAULT_MESSAGES: tuple[str, ...] = (
    "ATTITUDE",
    "RC_CHANNELS",
    "RC_CHANNELS_RAW",
    "MANUAL_CONTROL",
    "SERVO_OUTPUT_RAW",
    "HEARTBEAT",
    "PARAM_VALUE",
    "STATUSTEXT",
    "ATTITUDE_TARGET",
    "EXTENDED_SYS_STATE",
    "VFR_HUD",
)
#: MAV_LANDED_STATE_ON_GROUND; 0 is UNDEFINED (no information).
_LANDED_ON_GROUND = 1
#: ATTITUDE field -> canonical signal (rad, rad/s).
ATTITUDE_SIGNALS: dict[str, tuple[str, str]] = {
    "pitch": ("pitch", "rad"),
    "roll": ("roll", "rad"),
    "pitch_rate": ("pitchspeed", "rad/s"),
    "roll_rate": ("rollspeed", "rad/s"),
}
_MANUAL_SCALE = 1000.0  # MANUAL_CONTROL axes are normalised to [-1000, 1000]
_MANUAL_INVALID = 32767  # INT16_MAX marks an unused MANUAL_CONTROL axis
_RC_UNUSED = 65535  # UINT16_MAX marks an unused RC channel
_GCS_TYPE = 6  # MAV_TYPE_GCS
_AUTOPILOT_INVALID = 8  # MAV_AUTOPILOT_INVALID: a component that is not a flight controller
_ARMED_FLAG = 128  # MAV_MODE_FLAG_SAFETY_ARMED
_CHANNEL_FIELD = re.compile(r"^(chan|servo)(\d+)_raw$")


def _source_parts(source: str, where: str) -> tuple[str, str]:
    msg, _, fld = source.partition(".")
    spec = spec_by_name(msg)
    if spec is None or not fld:
        raise MappingError(
            where,
            f"source {source!r} is not MESSAGE.field of a MAVLink message (e.g. 'RC_CHANNELS.chan2_raw').",
        )
    if fld not in spec.fields or spec.dtype[fld].kind == "S":
        raise MappingError(
            where, f"message {msg} has no numeric field {fld!r}; its fields are {list(spec.fields)}."
        )
    return msg, fld


def wanted_messages(mapping: dict[str, SignalMap], where: str) -> tuple[str, ...]:
    """The message types to decode: the defaults plus those a ``--map`` file names."""
    extra = [_source_parts(sm.source, where)[0] for sm in mapping.values()]
    return tuple(dict.fromkeys([*DEFAULT_MESSAGES, *extra]))


def _pick_system(scan: TlogScan, wanted: int | None, path: str) -> tuple[int, str]:
    per_sys: dict[int, int] = {}
    for (_, sysid), c in scan.type_counts.items():
        per_sys[sysid] = per_sys.get(sysid, 0) + c
    if wanted is not None:
        if per_sys.get(wanted, 0) == 0:
            raise MappingError(
                path,
                f"system id {wanted} sends no frame in this log; systems present: {sorted(per_sys)}.",
            )
        return wanted, "chosen with --system-id"
    att = {s: c for (n, s), c in scan.type_counts.items() if n == "ATTITUDE" and c > 0}
    if att:
        return max(att, key=lambda s: (att[s], -s)), "the one sending ATTITUDE"
    hb = scan.tables.get("HEARTBEAT")
    if hb is not None and hb.size:
        vehicle = (hb.fields["type"] != _GCS_TYPE) & (hb.fields["autopilot"] != _AUTOPILOT_INVALID)
        ids, cnt = np.unique(hb.sysid[vehicle], return_counts=True)
        if ids.size:
            return int(ids[int(np.argmax(cnt))]), "the one sending a vehicle HEARTBEAT"
    candidates = {s: c for s, c in per_sys.items() if s != 255} or per_sys
    return max(candidates, key=lambda s: (candidates[s], -s)), "the one sending most frames"


def _autopilot(hb: MessageTable | None) -> int | None:
    """The vehicle's MAV_AUTOPILOT, the most common in its own HEARTBEATs (None without one)."""
    if hb is None or not hb.size:
        return None
    own = (hb.fields["type"] != _GCS_TYPE) & (hb.fields["autopilot"] != _AUTOPILOT_INVALID)
    if not own.any():
        return None
    return int(np.bincount(hb.fields["autopilot"][own]).argmax())


def _parameters(table: MessageTable | None) -> dict[str, float]:
    params: dict[str, float] = {}
    if table is None:
        return params
    for name, value in zip(
        table.fields["param_id"].tolist(), table.fields["param_value"].tolist(), strict=True
    ):
        key = bytes(name).split(b"\x00", 1)[0].decode("ascii", errors="replace")
        if key:
            params[key] = float(value)
    return params


@dataclass
class _Builder:
    """Collects the record's parts while the tables are read."""

    path: str
    tables: dict[str, MessageTable]
    rx: dict[str, FloatArray]
    timeline: Timeline
    channels: ArduPilotChannels
    signals: dict[str, Signal]
    diagnostics: list[Diagnostic]
    late: dict[str, int] = field(default_factory=dict)  # samples dropped per message stream
    cache: dict[str, FloatArray] = field(default_factory=dict)

    def times(self, name: str) -> FloatArray:
        """Record time of every row of a table (computed once per table). [s]"""
        if name not in self.cache:
            self.cache[name] = self._times(name)
        return self.cache[name]

    def _times(self, name: str) -> FloatArray:
        tab = self.tables[name]
        rx = self.rx[name]
        for stream, fld, factor in CLOCK_STREAMS:
            if stream == name and self.timeline.master:
                return self.timeline.from_boot(tab.offset, self.timeline.boot(tab, fld, factor))
        if "time_boot_ms" in tab.fields and self.timeline.master:
            return self.timeline.from_boot(tab.offset, self.timeline.boot(tab, "time_boot_ms", 1.0))
        return self.timeline.from_receive(rx)

    def add(
        self,
        canonical: str,
        name: str,
        rows: npt.NDArray[np.bool_],
        values: FloatArray,
        unit: str,
        source: str,
    ) -> None:
        table = self.tables[name]
        if bool(rows.all()):
            t, v, off = self.times(name), values, table.offset
        else:
            t, v, off = self.times(name)[rows], values[rows], table.offset[rows]
        keep = self.timeline.monotonic(off, t)
        self.late[name] = max(self.late.get(name, 0), int(np.count_nonzero(~keep)))
        if not bool(keep.all()):
            t, v = t[keep], v[keep]
        self.signals[canonical] = Signal(canonical, t.copy(), v.astype(np.float64), unit, source)

    def has(self, name: str) -> bool:
        return name in self.tables and self.tables[name].size > 0


def _pwm(raw: npt.NDArray[np.generic], cal: PwmRange) -> FloatArray:
    pwm = raw.astype(np.float64)
    pwm[raw == _RC_UNUSED] = 0.0
    return normalise_pwm(pwm, cal)


def _default_signals(b: _Builder) -> None:
    if b.has("ATTITUDE"):
        att = b.tables["ATTITUDE"]
        every = np.ones(att.size, dtype=bool)
        # a sender that does not report its body rates sends exact zeros (Betaflight): no rates
        sent = bool(np.any(att.fields["pitchspeed"] != 0) or np.any(att.fields["rollspeed"] != 0))
        for canonical, (fld, unit) in ATTITUDE_SIGNALS.items():
            if unit == "rad/s" and not sent:
                continue
            b.add(
                canonical, "ATTITUDE", every, att.fields[fld].astype(np.float64), unit, f"ATTITUDE.{fld}"
            )
        if att.size and not sent:
            b.diagnostics.append(
                Diagnostic(
                    "no-signal",
                    "ATTITUDE's pitchspeed and rollspeed are 0 in every frame (the sender does not "
                    "report its body rates): no pitch_rate or roll_rate.",
                    damage=False,
                )
            )
    if b.has("VFR_HUD") and "airspeed" in b.tables["VFR_HUD"].fields:
        # the autopilot's airspeed (true or indicated per its sensor), m/s
        hud = b.tables["VFR_HUD"]
        b.add(
            "airspeed",
            "VFR_HUD",
            np.ones(hud.size, dtype=bool),
            hud.fields["airspeed"].astype(np.float64),
            "m/s",
            "VFR_HUD.airspeed",
        )
    ch = b.channels
    for canonical, channel in (("stick_pitch", ch.pitch_rc), ("stick_roll", ch.roll_rc)):
        fld = f"chan{channel}_raw"
        if b.has("RC_CHANNELS") and fld in b.tables["RC_CHANNELS"].fields:
            tab = b.tables["RC_CHANNELS"]
            rows = np.ones(tab.size, dtype=bool)
            b.add(
                canonical,
                "RC_CHANNELS",
                rows,
                _pwm(tab.fields[fld], ch.rc_range(channel)),
                "1",
                f"RC_CHANNELS.{fld}",
            )
        elif b.has("RC_CHANNELS_RAW") and fld in b.tables["RC_CHANNELS_RAW"].fields:
            tab = b.tables["RC_CHANNELS_RAW"]
            rows = tab.fields["port"] == 0
            b.add(
                canonical,
                "RC_CHANNELS_RAW",
                rows,
                _pwm(tab.fields[fld], ch.rc_range(channel)),
                "1",
                f"RC_CHANNELS_RAW.{fld}",
            )
        elif b.has("MANUAL_CONTROL"):
            tab = b.tables["MANUAL_CONTROL"]
            axis = "x" if canonical == "stick_pitch" else "y"
            raw = tab.fields[axis].astype(np.float64)
            # MAVLink's x is positive for the stick pushed forward (nose down); our stick_pitch is
            # positive nose up (stick pulled back), as RC channel 2 and PX4's reader have it.
            sign = -1.0 if axis == "x" else 1.0
            values = np.where(tab.fields[axis] == _MANUAL_INVALID, np.nan, sign * raw / _MANUAL_SCALE)
            b.add(
                canonical,
                "MANUAL_CONTROL",
                np.ones(tab.size, dtype=bool),
                values,
                "1",
                f"MANUAL_CONTROL.{axis}",
            )
    for canonical, servo, function in (
        ("elevator_cmd", ch.elevator_servo, 19),
        ("aileron_cmd", ch.aileron_servo, 4),
    ):
        if not b.has("SERVO_OUTPUT_RAW"):
            continue
        if servo is None:
            b.diagnostics.append(
                Diagnostic(
                    "no-signal",
                    f"no SERVOn_FUNCTION = {function} parameter in the log, so the {canonical} output "
                    "is unknown; name it with --map (e.g. source = 'SERVO_OUTPUT_RAW.servo2_raw').",
                    damage=False,
                )
            )
            continue
        tab = b.tables["SERVO_OUTPUT_RAW"]
        fld = f"servo{servo}_raw"
        rows = tab.fields["port"] == 0
        b.add(
            canonical,
            "SERVO_OUTPUT_RAW",
            rows,
            _pwm(tab.fields[fld], ch.servo_range(servo)),
            "1",
            f"SERVO_OUTPUT_RAW.{fld}",
        )


def _autopilot_signals(b: _Builder, motors: dict[int, int]) -> None:
    """Desired attitude (ATTITUDE_TARGET), motor outputs (SERVO_OUTPUT_RAW), landed state."""
    if b.has("ATTITUDE_TARGET") and "q" in b.tables["ATTITUDE_TARGET"].fields:
        from .px4_ulog import quaternion_to_pitch_roll

        tab = b.tables["ATTITUDE_TARGET"]
        q = tab.fields["q"].astype(np.float64).reshape(tab.size, 4)
        norm = np.linalg.norm(q, axis=1)
        ok = np.isfinite(norm) & (np.abs(norm - 1.0) < 0.1)
        if ok.any():
            pitch = np.full(tab.size, np.nan)
            roll = np.full(tab.size, np.nan)
            pitch[ok], roll[ok] = quaternion_to_pitch_roll(q[ok])
            b.add("pitch_desired", "ATTITUDE_TARGET", ok, pitch, "rad", "ATTITUDE_TARGET.q")
            b.add("roll_desired", "ATTITUDE_TARGET", ok, roll, "rad", "ATTITUDE_TARGET.q")
        if not ok.all():
            b.diagnostics.append(
                Diagnostic(
                    "note",
                    f"{int(np.count_nonzero(~ok))} ATTITUDE_TARGET quaternion(s) are not of unit norm "
                    "(the attitude part of the target unused); left out of the desired attitude.",
                    int(np.count_nonzero(~ok)),
                    damage=False,
                )
            )
    if b.has("SERVO_OUTPUT_RAW"):
        tab = b.tables["SERVO_OUTPUT_RAW"]
        rows = tab.fields["port"] == 0
        for n, ch in motors.items():
            fld = f"servo{ch}_raw"
            if fld not in tab.fields:
                continue
            raw = tab.fields[fld].astype(np.float64)
            raw[(tab.fields[fld] == _RC_UNUSED) | (tab.fields[fld] == 0)] = np.nan  # no output
            b.add(f"motor_{n}", "SERVO_OUTPUT_RAW", rows, raw, "us", f"SERVO_OUTPUT_RAW.{fld}")
    if b.has("EXTENDED_SYS_STATE"):
        tab = b.tables["EXTENDED_SYS_STATE"]
        state = tab.fields["landed_state"]
        known = state != 0
        if known.any():
            landed = (state == _LANDED_ON_GROUND).astype(np.float64)
            b.add("landed", "EXTENDED_SYS_STATE", known, landed, "1", "EXTENDED_SYS_STATE.landed_state")


def _armed_signal(b: _Builder, events: list[Event]) -> None:
    """``armed`` as a step signal from the HEARTBEAT's armed flag (its ``arm`` events)."""
    arms = [e for e in events if e.kind == "arm" and e.source == "HEARTBEAT.base_mode"]
    if not b.has("HEARTBEAT"):
        return
    t0 = float(b.times("HEARTBEAT")[0]) if b.tables["HEARTBEAT"].size else 0.0
    t = [t0] + [e.time_s for e in arms]
    v = [0.0] + [1.0 if e.text == "armed" else 0.0 for e in arms]
    if arms and arms[0].time_s <= t0:
        t, v = t[1:], v[1:]
    b.signals["armed"] = Signal(
        "armed", np.asarray(t, dtype=np.float64), np.asarray(v), "1", "HEARTBEAT.base_mode"
    )


def _mapped_signals(b: _Builder, mapping: dict[str, SignalMap], where: str, vehicle: int) -> None:
    for canonical, sm in mapping.items():
        msg, fld = _source_parts(sm.source, where)
        if not b.has(msg):
            raise MappingError(
                where,
                f"[signals.{canonical}] names {sm.source}, but this log has no {msg} from system {vehicle}.",
            )
        tab = b.tables[msg]
        raw = tab.fields[fld]
        match = _CHANNEL_FIELD.match(fld)
        if sm.pwm is not None:
            values, unit = _pwm(raw, sm.pwm), "1"
        elif match and sm.unit == "1":
            n = int(match.group(2))
            cal = b.channels.rc_range(n) if match.group(1) == "chan" else b.channels.servo_range(n)
            values, unit = _pwm(raw, cal), "1"
        else:
            factor, unit = unit_factor(sm.unit)
            values = raw.astype(np.float64) * factor
        b.add(canonical, msg, np.ones(tab.size, dtype=bool), values * sm.scale, unit, sm.source)


def _heartbeat_events(b: _Builder, vehicle: int) -> tuple[list[Event], str]:
    if not b.has("HEARTBEAT"):
        return [], f"system {vehicle}"
    hb = b.tables["HEARTBEAT"]
    own = np.flatnonzero(
        (hb.fields["autopilot"] != _AUTOPILOT_INVALID) & (hb.fields["type"] != _GCS_TYPE)
    )
    if own.size == 0:
        return [], f"system {vehicle}"
    t = b.times("HEARTBEAT")
    events: list[Event] = []
    last_mode: tuple[int, int] | None = None
    armed = False
    f = hb.fields
    for i in own.tolist():
        mav_type, autopilot = int(f["type"][i]), int(f["autopilot"][i])
        base, custom = int(f["base_mode"][i]), int(f["custom_mode"][i])
        mode = (custom, base & 1)
        if mode != last_mode:
            events.append(
                Event(
                    float(t[i]),
                    "mode",
                    mode_name(mav_type, autopilot, base, custom),
                    "HEARTBEAT.custom_mode",
                )
            )
            last_mode = mode
        now_armed = bool(base & _ARMED_FLAG)
        if now_armed != armed:
            events.append(
                Event(float(t[i]), "arm", "armed" if now_armed else "disarmed", "HEARTBEAT.base_mode")
            )
            armed = now_armed
    types, counts = np.unique(f["type"][own], return_counts=True)
    order = np.argsort(-counts, kind="stable")
    kinds = " / ".join(
        enum_name("MAV_TYPE", int(types[j])).removeprefix("MAV_TYPE_").replace("_", " ").lower()
        for j in order.tolist()
    )
    ap = int(np.bincount(f["autopilot"][own]).argmax())
    ap_name = {3: "ArduPilot", 12: "PX4"}.get(ap, enum_name("MAV_AUTOPILOT", ap))
    return events, f"{ap_name} {kinds}, system {vehicle}"


def _text_events(b: _Builder) -> list[Event]:
    if not b.has("STATUSTEXT"):
        return []
    st = b.tables["STATUSTEXT"]
    t = b.times("STATUSTEXT")
    events: list[Event] = []
    invalid = 0
    first_invalid: int | None = None
    # Long texts come in chunks sharing a non-zero id: join consecutive ones.
    groups: list[tuple[int, int, int]] = []  # (first row, last row, id)
    for i in range(st.size):
        msg_id = int(st.fields["id"][i])
        if groups and msg_id != 0 and groups[-1][2] == msg_id:
            groups[-1] = (groups[-1][0], i, msg_id)
        else:
            groups.append((i, i, msg_id))
    for first, last, _ in groups:
        data = b"".join(bytes(st.fields["text"][i]).split(b"\x00", 1)[0] for i in range(first, last + 1))
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError:
            text = data.decode("utf-8", errors="replace")
            invalid += 1
            first_invalid = int(st.offset[first]) if first_invalid is None else first_invalid
        sev = enum_name("MAV_SEVERITY", int(st.fields["severity"][first])).removeprefix("MAV_SEVERITY_")
        events.append(Event(float(t[first]), "text", f"{sev}: {text}", "STATUSTEXT.text"))
    if invalid:
        b.diagnostics.append(
            Diagnostic(
                "note",
                f"{invalid} STATUSTEXT message(s) were not valid UTF-8; shown with U+FFFD replacement characters.",
                count=invalid,
                offset=first_invalid,
                damage=False,
            )
        )
    return events


def _ledger(scan: TlogScan, rx_outliers: int, first_rx: int | None) -> list[Diagnostic]:
    out: list[Diagnostic] = []
    if scan.bad_frames:
        out.append(
            Diagnostic(
                "bad-frames",
                f"{scan.bad_frames} frame(s) failed their checksum and were skipped.",
                scan.bad_frames,
                scan.first_bad_offset,
            )
        )
    if scan.skipped_bytes:
        out.append(
            Diagnostic(
                "skipped-bytes",
                f"{scan.skipped_bytes} byte(s) between frames were not MAVLink (garbage, zeroed or foreign data) and were skipped.",
                scan.skipped_bytes,
                scan.first_skip_offset,
            )
        )
    if scan.truncated_offset is not None:
        cut = scan.size - scan.truncated_offset
        out.append(
            Diagnostic(
                "truncated",
                f"the file ends inside a frame at byte {scan.truncated_offset}; everything before it was read ({cut} byte{'' if cut == 1 else 's'} after it dropped).",
                cut,
                scan.truncated_offset,
            )
        )
    if scan.duplicates:
        out.append(
            Diagnostic(
                "duplicates",
                f"{scan.duplicates} duplicated frame(s) were removed.",
                scan.duplicates,
                scan.first_duplicate_offset,
            )
        )
    if rx_outliers:
        out.append(
            Diagnostic(
                "time-anomaly",
                f"{rx_outliers} tlog receive timestamp(s) were outliers against their neighbours (corrupted bytes) and were replaced.",
                rx_outliers,
                first_rx,
            )
        )
    if scan.unknown_counts:
        total = sum(scan.unknown_counts.values())
        ids = ", ".join(str(k) for k in sorted(scan.unknown_counts)[:10])
        out.append(
            Diagnostic(
                "unknown-messages",
                f"{total} frame(s) with message id(s) the ardupilotmega dialect does not know ({ids}) were counted, not decoded.",
                total,
                scan.first_unknown_offset,
                damage=False,
            )
        )
    if scan.chatter_lines:
        out.append(
            Diagnostic(
                "library-chatter",
                f"pymavlink printed {scan.chatter_lines} line(s); they were captured.",
                scan.chatter_lines,
                damage=False,
            )
        )
    return out


def assemble(
    path: str | Path,
    scan: TlogScan,
    mapping: dict[str, SignalMap],
    mapping_path: str,
    system_id: int | None,
) -> LogRecord:
    """Build the record of a scanned tlog (see :mod:`parsers.mavlink_tlog`)."""
    where = str(path)
    if scan.valid_frames == 0:
        phantom = sum(scan.unknown_counts.values())
        extra = (
            f" ({phantom} frame(s) of unknown type, which cannot be checked, were ignored)"
            if phantom
            else ""
        )
        raise CorruptLogError(
            where,
            f"no MAVLink frame with a valid checksum in its {scan.size} bytes{extra}; it is not a "
            "telemetry log, or it is damaged beyond use.",
            offset=0,
        )
    vehicle, why = _pick_system(scan, system_id, where)
    tables: dict[str, MessageTable] = {}
    for name, table in scan.tables.items():
        mine = table.sysid == vehicle
        if name == "MANUAL_CONTROL":
            mine |= table.fields["target"] == vehicle  # the ground station's stick, sent to the vehicle
        tables[name] = table if bool(mine.all()) else table.take(mine)
    rx, rx_outliers, first_rx = repair_receive_clock(tables)
    timeline = build_timeline(tables, rx)
    params = _parameters(tables.get("PARAM_VALUE"))
    channels = ardupilot_channels(params, _autopilot(tables.get("HEARTBEAT")))
    diagnostics = _ledger(scan, rx_outliers, first_rx)
    b = _Builder(where, tables, rx, timeline, channels, {}, diagnostics)
    _default_signals(b)
    _autopilot_signals(b, motor_channels(params))
    events, vehicle_text = _heartbeat_events(b, vehicle)
    _armed_signal(b, events)
    _mapped_signals(b, mapping, mapping_path or where, vehicle)
    events += _text_events(b)
    for k, seg in enumerate(timeline.segments[1:], start=1):
        ref = timeline.ref_ms[k] * 1.0e-3
        text = (
            "vehicle clock restarted (reboot)"
            if seg.reason == "reboot"
            else f"vehicle clock stepped back to {ref:.3f} s"
        )
        events.append(
            Event(
                seg.start_s,
                "reboot" if seg.reason == "reboot" else "other",
                text,
                f"{timeline.master}.time",
            )
        )
    events.sort(key=lambda e: e.time_s)
    steps = max(len(timeline.segments) - 1, 0)
    if steps:
        reboots = sum(1 for s in timeline.segments if s.reason == "reboot")
        diagnostics.append(
            Diagnostic(
                "time-anomaly",
                f"the vehicle clock went back {steps} time(s) ({reboots} reboot(s)); the log is split into {steps + 1} segments laid end to end.",
                steps,
                int(timeline.bounds[0]),
                damage=False,
            )
        )
    dropped_late = sum(b.late.values())
    if dropped_late:
        diagnostics.append(
            Diagnostic(
                "time-anomaly",
                f"{dropped_late} sample(s) arrived out of order (earlier than a sample before them) and were dropped.",
                dropped_late,
                damage=False,
            )
        )
    if not b.has("ATTITUDE") and not all(k in b.signals for k in ATTITUDE_SIGNALS):
        diagnostics.append(
            Diagnostic(
                "no-signal",
                f"no ATTITUDE from system {vehicle}: there is no pitch, roll or body rate.",
                damage=False,
            )
        )
    if "stick_pitch" not in b.signals:
        diagnostics.append(
            Diagnostic(
                "no-signal",
                f"no RC_CHANNELS, RC_CHANNELS_RAW or MANUAL_CONTROL for system {vehicle}: there is no stick input.",
                damage=False,
            )
        )
    for sig in b.signals.values():
        if sig.samples and not np.isfinite(sig.values).any():
            diagnostics.append(
                Diagnostic(
                    "no-signal",
                    f"{sig.name} ({sig.source}) has no valid sample (PWM 0 or unused channel throughout).",
                    sig.samples,
                    damage=False,
                )
            )
    for note in channels.notes:
        diagnostics.append(Diagnostic("note", note, damage=False))
    per_sys: dict[int, int] = {}
    counts: dict[str, int] = {}
    for (name, sysid), c in scan.type_counts.items():
        per_sys[sysid] = per_sys.get(sysid, 0) + c
        counts[name] = counts.get(name, 0) + c
    systems = ", ".join(
        f"{s} ({c} frame{'' if c == 1 else 's'})"
        for s, c in sorted(per_sys.items(), key=lambda kv: -kv[1])
    )
    diagnostics.append(
        Diagnostic(
            "note",
            f"systems in the log: {systems}; read system {vehicle}, {why}.",
            len(per_sys),
            damage=False,
        )
    )
    ends = [float(s.time_s[-1]) for s in b.signals.values() if s.samples]
    ends += [e.time_s for e in events]
    duration = max(ends, default=0.0)
    segments = timeline.segments or (Segment(0.0, duration, "start"),)
    origin: float | None = None
    origin_clock = ""
    if timeline.master and timeline.ref_ms.size:
        origin = float(timeline.ref_ms[0]) * 1.0e-3 - float(timeline.place_s[0])
        origin_clock = f"boot clock ({timeline.master}.time_boot_ms)"
    elif timeline.rx0_us:
        origin, origin_clock = timeline.rx0_us * 1.0e-6, "receive clock (Unix time)"
    return LogRecord(
        file=where,
        format="mavlink-tlog",
        signals={k: b.signals[k] for k in [*CANONICAL_SIGNALS, *b.signals] if k in b.signals},
        events=tuple(events),
        parameters=params,
        diagnostics=tuple(diagnostics),
        duration_s=duration,
        start_time_unix_s=timeline.rx0_us * 1.0e-6 if timeline.rx0_us else None,
        segments=segments,
        vehicle=vehicle_text,
        message_counts=dict(sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))),
        time_origin_s=origin,
        time_origin_clock=origin_clock,
    )
