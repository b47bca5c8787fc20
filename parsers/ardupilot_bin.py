"""ArduPilot DataFlash (.bin) logs: attitude, rates, sticks, servo outputs, modes, texts, parameters.

Messages and fields used (names as ArduPilot logs them; units from the log's own UNIT/MULT/FMTU
records, else the table :data:`DEFAULT_UNITS`, which is what firmware without FMTU logged):

==============  ======================================  =====================================
canonical       source                                  notes
==============  ======================================  =====================================
pitch, roll     ATT.Pitch, ATT.Roll                     deg (format ``c``: centidegrees)
pitch_rate      RATE.P, else IMU.GyrY                   RATE in deg/s; centideg/s before
roll_rate       RATE.R, else IMU.GyrX                   about 2016 (checked against IMU)
stick_pitch     RCIN.C<RCMAP_PITCH>                     PWM normalised with RCn_MIN/TRIM/MAX
stick_roll      RCIN.C<RCMAP_ROLL>
elevator_cmd    RCOU.C<n> with SERVOn_FUNCTION = 19     ``RCn_FUNCTION`` and ``Ch<n>`` on old
aileron_cmd     RCOU.C<n> with SERVOn_FUNCTION = 4      firmware
pitch_desired   ATT.DesPitch, ATT.DesRoll               the autopilot's desired attitude
roll_desired
pitch_rate_out  RATE.POut, RATE.ROut                    rate controller output, normalised to
roll_rate_out                                           its limit (Copter 3.x logs +-5000)
motor_<n>       RCOU.C<n> with SERVOn_FUNCTION = 32+n   PWM [us]; without SERVOn_FUNCTION a
                                                        Copter's outputs 1..N of its frame
armed           EV ARMED (10) / DISARMED (11)           step signal, 1 armed
landed          EV LAND_COMPLETE (18) / NOT_LANDED (28) step signal, 1 landed
raw streams     ATT.DesPitch/DesRoll, RATE.PDes/RDes,   ``raw:<MSG.field>``; PIDP/PIDR Flags and
                AETR.Elev/Ail, PIDP/PIDR.*              Dmod are saturation evidence
events          MODE (mode changes), MSG (texts),       EV and ERR as ``arm`` / ``other``
                EV (arming, landing), ERR (failsafes)
parameters      PARM (ANGLE_MAX, MOT_PWM_MIN/MAX, ...)
==============  ======================================  =====================================

``time_origin_s`` is the boot clock (TimeUS or TimeMS) at ``t = 0``.

Traps (DataFlash has no checksum, so damage shows only as implausible content):

- A FMT record with a length that does not fit its format (0 makes pymavlink hang) or an unknown
  format character: that message type is dropped, nothing else.
- Bytes between records (garbage runs, zeroed regions) are skipped by resynchronising on ``A3 95``
  and counted; a file cut in the middle of a record keeps everything before the cut.
- Values outside physical ranges (:data:`PLAUSIBLE`), byte-identical repeated records, and
  timestamps out of order within one message type are dropped and counted.
- Old logs (``TimeMS``) log PARM and MSG without a time: they take the time of the record before.

Two decoders give identical values: ``engine="numpy"`` (default, ``_dataflash_fast``) and
``engine="dfreader"`` (pymavlink's ``DFReader_binary`` in a watched child process, the reference).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np

from ._dataflash_decoded import DecodedLog, Int64Array, MessageData
from ._dataflash_dfreader import decode_dfreader
from ._dataflash_fast import decode_fast
from .errors import CorruptLogError, EmptyLogError, LogNotFoundError, MappingError
from .mapping import (
    ArduPilotChannels,
    ardupilot_channels,
    motor_channels,
    normalise_pwm,
    unit_factor,
)
from .record import Diagnostic, Event, FloatArray, LogRecord, Segment, Signal

if TYPE_CHECKING:
    from . import ReadOptions

__all__ = ["DEFAULT_UNITS", "PLAUSIBLE", "Engine", "read_dataflash"]

Engine = Literal["numpy", "dfreader"]

#: Units of fields the reader uses, for logs without FMTU records (after the format multiplier).
DEFAULT_UNITS: dict[tuple[str, str], str] = {
    **{("ATT", c): "deg" for c in ("Roll", "Pitch", "DesRoll", "DesPitch")},
    **{("RATE", c): "deg/s" for c in ("R", "P", "RDes", "PDes")},
    **{("IMU", c): "rad/s" for c in ("GyrX", "GyrY")},
}

#: Physical bounds: |attitude| <= pi rad (plus 5 %: real logs show -181 deg rolls while tumbling),
#: |rate| <= 50 rad/s, PWM 800-2200 us (0 means no signal).
PLAUSIBLE = {"rad": 1.05 * math.pi, "rad/s": 50.0, "pwm_min_us": 800.0, "pwm_max_us": 2200.0}

_DATA_TYPES = ("ATT", "RATE", "RCIN", "RCOU", "IMU", "AETR", "PIDP", "PIDR")
_WANTED = (*_DATA_TYPES, "MODE", "MSG", "EV", "ERR", "ARM", "PARM", "GPS", "FMTU", "UNIT", "MULT")
#: The largest |RATE.POut| of firmware that logs the output normalised to +-1; Copter 3.x logs it
#: in control units with its limit at +-5000.
_RATE_OUT_LEGACY_LIMIT = 5000.0
#: EV ids (ArduPilot's Log_Event): arming and landing.
_EV_ARMED, _EV_DISARMED, _EV_LANDED, _EV_NOT_LANDED = 10, 11, 18, 28
_EV_NAMES = {
    7: "AP_STATE", 8: "SYSTEM_TIME_SET", 9: "INIT_SIMPLE_BEARING", 10: "ARMED", 11: "DISARMED",
    15: "AUTO_ARMED", 16: "TAKEOFF", 17: "LAND_COMPLETE_MAYBE", 18: "LAND_COMPLETE",
    19: "LOST_GPS", 21: "FLIP_START", 22: "FLIP_END", 25: "SET_HOME", 26: "SET_SIMPLE_ON",
    27: "SET_SIMPLE_OFF", 28: "NOT_LANDED", 29: "SET_SUPERSIMPLE_ON",
}  # fmt: skip
_ERR_SUBSYSTEMS = {
    1: "MAIN", 2: "RADIO", 3: "COMPASS", 4: "OPTFLOW", 5: "FAILSAFE_RADIO", 6: "FAILSAFE_BATT",
    7: "FAILSAFE_GPS", 8: "FAILSAFE_GCS", 9: "FAILSAFE_FENCE", 10: "FLIGHT_MODE", 11: "GPS",
    12: "CRASH_CHECK", 13: "FLIP", 14: "AUTOTUNE", 15: "PARACHUTE", 16: "EKFCHECK",
    17: "FAILSAFE_EKFINAV", 18: "BARO", 19: "CPU", 20: "FAILSAFE_ADSB", 21: "TERRAIN",
    22: "NAVIGATION", 23: "FAILSAFE_TERRAIN", 24: "EKF_PRIMARY", 25: "THRUST_LOSS_CHECK",
}  # fmt: skip
_PID_FIELDS = ("Tar", "Act", "Err", "Des", "P", "I", "D", "FF", "AFF", "DFF", "Dmod", "SRate", "Flags")
_SI = {"deg": (math.pi / 180.0, "rad"), "deg/s": (math.pi / 180.0, "rad/s"), "rad": (1.0, "rad")}
_SI["rad/s"] = (1.0, "rad/s")

_COPTER_MODES = {
    0: "STABILIZE", 1: "ACRO", 2: "ALT_HOLD", 3: "AUTO", 4: "GUIDED", 5: "LOITER", 6: "RTL",
    7: "CIRCLE", 9: "LAND", 11: "DRIFT", 13: "SPORT", 14: "FLIP", 15: "AUTOTUNE", 16: "POSHOLD",
    17: "BRAKE", 18: "THROW", 19: "AVOID_ADSB", 20: "GUIDED_NOGPS", 21: "SMART_RTL",
    22: "FLOWHOLD", 23: "FOLLOW", 24: "ZIGZAG", 25: "SYSTEMID", 26: "AUTOROTATE", 27: "AUTO_RTL",
}  # fmt: skip
_PLANE_MODES = {
    0: "MANUAL", 1: "CIRCLE", 2: "STABILIZE", 3: "TRAINING", 4: "ACRO", 5: "FLY_BY_WIRE_A",
    6: "FLY_BY_WIRE_B", 7: "CRUISE", 8: "AUTOTUNE", 10: "AUTO", 11: "RTL", 12: "LOITER",
    13: "TAKEOFF", 14: "AVOID_ADSB", 15: "GUIDED", 17: "QSTABILIZE", 18: "QHOVER",
    19: "QLOITER", 20: "QLAND", 21: "QRTL", 22: "QAUTOTUNE", 23: "QACRO", 24: "THERMAL",
    25: "LOITER_ALT_QLAND",
}  # fmt: skip
_ROVER_MODES = {
    0: "MANUAL", 1: "ACRO", 3: "STEERING", 4: "HOLD", 5: "LOITER", 6: "FOLLOW", 7: "SIMPLE",
    10: "AUTO", 11: "RTL", 12: "SMART_RTL", 15: "GUIDED",
}  # fmt: skip

# GPS epoch (1980-01-06) in Unix seconds, and GPS-UTC leap seconds by the Unix time they began.
_GPS_EPOCH_UNIX = 315_964_800.0
_LEAPS = ((1_483_228_800.0, 18.0), (1_435_708_800.0, 17.0), (1_341_100_800.0, 16.0))


def read_dataflash(path: str | Path, options: ReadOptions, *, engine: Engine = "numpy") -> LogRecord:
    """Read an ArduPilot DataFlash log.

    Parameters
    ----------
    path
        The ``.bin`` file (any name: ``read_log`` recognises it by its ``A3 95`` start).
    options
        Reader options (``mapping`` overrides the default fields; ``progress`` is called per chunk).
    engine
        ``"numpy"`` (fast, default) or ``"dfreader"`` (pymavlink's reader, the reference).

    Raises
    ------
    LogNotFoundError
        Missing, a directory, or unreadable.
    EmptyLogError
        No records at all.
    CorruptLogError
        No valid format definition or no record could be found, or the reference decoder failed.
    MappingError
        A ``--map`` source names a message or field the log lacks.
    """
    p = Path(path)
    if p.is_dir():
        raise LogNotFoundError(p, "is a directory, not a log file; give the path of a .bin file.")
    if not p.is_file():
        raise LogNotFoundError(p, "no such file; check the path.")
    wanted = set(_WANTED)
    if options.mapping is not None:
        wanted |= {sm.source.split(".", 1)[0] for sm in options.mapping.signals.values()}
    try:
        if os.stat(p).st_size == 0:
            raise EmptyLogError(p, "the file is empty (0 bytes).")
        if engine == "dfreader":
            decoded = decode_dfreader(p, wanted)
        else:
            decoded = decode_fast(p, wanted, progress=options.progress)
    except MemoryError as exc:
        raise CorruptLogError(p, "decoding ran out of memory; the file may be damaged.") from exc
    except OSError as exc:
        raise LogNotFoundError(p, f"cannot be read ({exc.strerror or exc}).") from exc
    return _Builder(p, decoded, options).build()


@dataclass
class _Kept:
    """One message type after cleaning: the records kept and their time in seconds from t=0."""

    msg: MessageData
    keep: np.ndarray  # indices into the message's records
    t_raw: Int64Array  # vehicle clock of the kept records (integer ticks)
    tick_s: float


class _Builder:
    def __init__(self, path: Path, decoded: DecodedLog, options: ReadOptions) -> None:
        self.path = path
        self.d = decoded
        self.options = options
        self.diags: list[Diagnostic] = []
        self.signals: dict[str, Signal] = {}
        self.kept: dict[str, _Kept] = {}
        self.units = _UnitTable(decoded)
        self.t0_raw = 0
        self._rate_unit_cache: tuple[tuple[float, str] | None] | None = None

    # -- the ledger of the walk ------------------------------------------------------------
    def _walk_diagnostics(self) -> None:
        d = self.d
        if d.rejected_total:
            listed = "; ".join(
                f"{r.name!r} (id {r.type_id}) at byte {r.offset}: {r.reason}" for r in d.rejected[:3]
            )
            more = f"; and {d.rejected_total - 3} more" if d.rejected_total > 3 else ""
            self.diags.append(
                Diagnostic(
                    "bad-format-def",
                    f"{d.rejected_total} FMT record(s) rejected, their message types dropped: {listed}{more}.",
                    count=d.rejected_total,
                    offset=d.rejected[0].offset if d.rejected else None,
                )
            )
        if d.skipped_bytes:
            padding = self._trailing_padding()
            if padding and d.skipped_runs == 1:
                self.diags.append(
                    Diagnostic(
                        "note",
                        f"{d.skipped_bytes} bytes of padding after the last record (block-based logging).",
                        count=d.skipped_bytes,
                        offset=d.end_offset,
                        damage=False,
                    )
                )
            else:
                self.diags.append(
                    Diagnostic(
                        "skipped-bytes",
                        f"{d.skipped_bytes} bytes in {d.skipped_runs} run(s) belong to no record "
                        f"(garbage, zeroed regions or dropped message types; longest run {d.largest_skip} "
                        "bytes); reading resynchronised on the next A3 95 header.",
                        count=d.skipped_bytes,
                        offset=d.first_skip_offset,
                    )
                )
        if d.truncated_offset is not None:
            self.diags.append(
                Diagnostic(
                    "truncated",
                    f"the file ends inside a record of type {d.truncated_name} that starts at byte "
                    f"{d.truncated_offset} (file size {d.file_size}); everything before it was kept.",
                    offset=d.truncated_offset,
                )
            )
        if d.chatter_lines:
            self.diags.append(
                Diagnostic(
                    "library-chatter",
                    f"pymavlink printed {d.chatter_lines} line(s) while reading; captured, not shown.",
                    count=d.chatter_lines,
                    damage=False,
                )
            )

    def _trailing_padding(self) -> bool:
        d = self.d
        tail = d.file_size - d.end_offset
        if (
            d.truncated_offset is not None
            or tail <= 0
            or tail > 4096
            or d.first_skip_offset != d.end_offset
        ):
            return False
        with self.path.open("rb") as fh:
            fh.seek(d.end_offset)
            data = fh.read(tail)
        return len(set(data)) == 1 and data[0] in (0x00, 0xFF)

    # -- per message type: duplicates and time ---------------------------------------------
    def _clean(self, name: str) -> None:
        msg = self.d.messages.get(name)
        if msg is None:
            return
        t = msg.time_raw()
        if t is None:
            return
        tick = 1e-6 if msg.fmt.time_column == "TimeUS" else 1e-3
        n = msg.count
        keep = np.ones(n, dtype=bool)
        if name in _DATA_TYPES and n > 1:
            same = t[1:] == t[:-1]
            for col in msg.fmt.columns:
                if not same.any():
                    break
                if msg.fmt.is_string(col) or msg.fmt.format[msg.fmt.columns.index(col)] == "a":
                    continue
                v = msg.column(col)
                same &= (v[1:] == v[:-1]) | (np.isnan(v[1:]) & np.isnan(v[:-1]))
            dup = np.flatnonzero(same) + 1
            if dup.size:
                keep[dup] = False
                self.diags.append(
                    Diagnostic(
                        "duplicates",
                        f"{dup.size} {name} record(s) repeat the record before them byte for byte; removed.",
                        count=int(dup.size),
                        offset=int(msg.offsets[dup[0]]),
                    )
                )
        idx = np.flatnonzero(keep)
        good = _monotonic(t[idx], round(1.0 / tick))
        bad = idx[~good]
        if bad.size:
            self.diags.append(
                Diagnostic(
                    "time-anomaly",
                    f"{bad.size} {name} record(s) have a {msg.fmt.time_column} out of order with their "
                    "neighbours (DataFlash has no checksum: likely damage); dropped.",
                    count=int(bad.size),
                    offset=int(msg.offsets[bad[0]]),
                )
            )
        idx = idx[good]
        self.kept[name] = _Kept(msg, idx, t[idx], tick)

    # -- building ------------------------------------------------------------------------
    def build(self) -> LogRecord:
        d = self.d
        data_records = sum(c for k, c in d.counts.items() if k != "FMT")
        if not d.counts or (data_records == 0 and len(d.formats) <= 1):
            raise CorruptLogError(
                self.path,
                "holds no readable DataFlash record (no valid FMT definition was found); it is not "
                "an ArduPilot .bin log or is damaged beyond recovery.",
                offset=d.first_skip_offset or 0,
            )
        self._walk_diagnostics()
        params = self._parameters()
        for name in (*_DATA_TYPES, "MODE", "MSG"):
            self._clean(name)
        self.kept = {k: v for k, v in self.kept.items() if v.t_raw.size}
        if not self.kept:
            raise EmptyLogError(
                self.path,
                f"holds {data_records} record(s) but no timed message (ATT, RATE, RCIN, RCOU, IMU, MODE, "
                "MSG); nothing to analyse.",
            )
        t0 = min(int(k.t_raw[0]) for k in self.kept.values())
        tick = next(iter(self.kept.values())).tick_s
        self.t0_raw = t0
        chans = ardupilot_channels(params)
        self._attitude()
        self._rates()
        self._sticks(chans)
        self._outputs(chans)
        self._raw_streams()
        events, vehicle = self._events()
        frame = next((e.text[6:].strip() for e in events if e.text.startswith("Frame:")), "")
        self._autopilot_loop(params, vehicle, frame)
        self._states()
        self._user_mapping()
        for note in chans.notes:
            self.diags.append(Diagnostic("note", note, damage=False))
        for want, what in (("pitch", "attitude (ATT)"), ("stick_pitch", "pitch stick (RCIN)")):
            if want not in self.signals:
                self.diags.append(
                    Diagnostic("no-signal", f"the log has no {what}; '{want}' is absent.", damage=False)
                )
        times = [s.time_s for s in self.signals.values() if s.samples]
        duration = float(max(t[-1] for t in times) - min(t[0] for t in times)) if times else 0.0
        clock = "TimeUS" if tick == 1e-6 else "TimeMS"
        self.diags.append(
            Diagnostic(
                "note",
                f"t = 0 is {t0 * tick:.6f} s on the vehicle's boot clock ({clock}).",
                damage=False,
            )
        )
        return LogRecord(
            file=str(self.path),
            format="ardupilot-bin",
            signals=self.signals,
            events=tuple(sorted(events, key=lambda e: e.time_s)),
            parameters=params,
            diagnostics=tuple(self.diags),
            duration_s=duration,
            start_time_unix_s=self._start_time(t0, tick),
            segments=(Segment(0.0, duration, "start"),),
            vehicle=vehicle,
            message_counts=dict(sorted(d.counts.items())),
            time_origin_s=t0 * tick,
            time_origin_clock=f"boot clock ({clock})",
        )

    def _seconds(self, k: _Kept) -> FloatArray:
        return (k.t_raw - self.t0_raw).astype(np.float64) * k.tick_s

    def _parameters(self) -> dict[str, float]:
        msg = self.d.messages.get("PARM")
        if msg is None or not (msg.has_text("Name") and msg.has("Value")):
            return {}
        names, bad = msg.text("Name")
        self._count_bad_text("PARM.Name", bad)
        values = msg.column("Value").tolist()
        return {n: float(v) for n, v in zip(names, values, strict=True) if n}

    def _count_bad_text(self, source: str, bad: int) -> None:
        if bad:
            self.diags.append(
                Diagnostic(
                    "bad-frames",
                    f"{bad} {source} string(s) were not valid UTF-8 (shown with replacement characters).",
                    count=bad,
                )
            )

    def _add(
        self,
        name: str,
        msg_name: str,
        col: str,
        *,
        unit_override: tuple[float, str] | None = None,
        pwm: object = None,
        select: np.ndarray | None = None,
    ) -> bool:
        """Add a signal from ``msg_name.col``; implausible samples are dropped and counted."""
        k = self.kept.get(msg_name)
        if k is None or not k.msg.has(col) or k.keep.size == 0:
            return False
        idx = k.keep if select is None else k.keep[select]
        t = (k.t_raw if select is None else k.t_raw[select]) - self.t0_raw
        t_s = t.astype(np.float64) * k.tick_s
        raw = k.msg.column(col)[idx]
        if pwm is not None:
            ok = (raw == 0) | ((raw >= PLAUSIBLE["pwm_min_us"]) & (raw <= PLAUSIBLE["pwm_max_us"]))
            values = normalise_pwm(raw, pwm)  # type: ignore[arg-type]
            unit = "1"
        else:
            factor, unit = unit_override or self.units.si(k.msg, col)
            values = raw * factor
            bound = PLAUSIBLE.get(unit)
            ok = np.isfinite(values)
            if bound is not None:
                ok &= np.abs(values) <= bound
        if not ok.all():
            bad = np.flatnonzero(~ok)
            self.diags.append(
                Diagnostic(
                    "bad-frames",
                    f"{bad.size} {msg_name}.{col} value(s) outside the physical range for {name} "
                    "(DataFlash has no checksum: likely damage); dropped.",
                    count=int(bad.size),
                    offset=int(k.msg.offsets[idx[bad[0]]]),
                )
            )
            t_s, values = t_s[ok], values[ok]
        self.signals[name] = Signal(name, t_s, values.astype(np.float64), unit, f"{msg_name}.{col}")
        return True

    def _attitude(self) -> None:
        self._add("pitch", "ATT", "Pitch")
        self._add("roll", "ATT", "Roll")

    def _rates(self) -> None:
        rate_unit = self._rate_unit()
        imu = self.kept.get("IMU")
        imu_sel = None
        if imu is not None and imu.msg.has("I"):
            imu_sel = np.flatnonzero(imu.msg.column("I")[imu.keep] == 0)
        for name, col, gyr in (("pitch_rate", "P", "GyrY"), ("roll_rate", "R", "GyrX")):
            if not self._add(name, "RATE", col, unit_override=rate_unit):
                self._add(name, "IMU", gyr, select=imu_sel)

    def _rate_unit(self) -> tuple[float, str] | None:
        """RATE's unit when the log does not say: deg/s, or centideg/s (Copter 3.3), checked on IMU."""
        if self._rate_unit_cache is None:
            self._rate_unit_cache = (self._detect_rate_unit(),)
        return self._rate_unit_cache[0]

    def _detect_rate_unit(self) -> tuple[float, str] | None:
        rate = self.kept.get("RATE")
        if rate is None or self.units.has_units(rate.msg) or not rate.msg.has("R"):
            return None
        imu = self.kept.get("IMU")
        deg = (math.pi / 180.0, "rad/s")
        if imu is None or not imu.msg.has("GyrX"):
            return deg
        r = rate.msg.column("R")[rate.keep]
        g = imu.msg.column("GyrX")[imu.keep]
        sr = float(np.nanstd(r[np.isfinite(r)])) if r.size else 0.0
        sg = float(np.nanstd(g[np.isfinite(g)])) if g.size else 0.0
        if sr <= 0 or sg <= 0:
            return deg
        ratio = sr * math.pi / 180.0 / sg
        if abs(math.log10(ratio) - 2.0) < abs(math.log10(ratio)):
            self.diags.append(
                Diagnostic(
                    "note",
                    "RATE has no unit record; its rates match the IMU gyro as centidegrees/s "
                    "(older firmware) and were read so.",
                    damage=False,
                )
            )
            return (math.pi / 18000.0, "rad/s")
        return deg

    def _sticks(self, chans: ArduPilotChannels) -> None:
        for name, ch in (("stick_pitch", chans.pitch_rc), ("stick_roll", chans.roll_rc)):
            self._add(name, "RCIN", f"C{ch}", pwm=chans.rc_range(ch))

    def _outputs(self, chans: ArduPilotChannels) -> None:
        k = self.kept.get("RCOU")
        if k is None:
            return
        for name, ch in (("elevator_cmd", chans.elevator_servo), ("aileron_cmd", chans.aileron_servo)):
            if ch is None:
                continue
            col = f"C{ch}" if k.msg.has(f"C{ch}") else f"Ch{ch}"
            self._add(name, "RCOU", col, pwm=chans.servo_range(ch))

    def _raw_streams(self) -> None:
        fields = [
            ("ATT", ("DesPitch", "DesRoll")),
            ("RATE", ("PDes", "RDes")),
            ("AETR", ("Elev", "Ail")),
            ("PIDP", _PID_FIELDS),
            ("PIDR", _PID_FIELDS),
        ]
        for msg_name, cols in fields:
            k = self.kept.get(msg_name)
            if k is None:
                continue
            override = self._rate_unit() if msg_name == "RATE" else None
            for col in cols:
                if k.msg.has(col):
                    self._add(f"raw:{msg_name}.{col}", msg_name, col, unit_override=override)

    def _autopilot_loop(self, params: dict[str, float], vehicle: str, frame: str) -> None:
        """Desired attitude, rate controller output and motor outputs (flight events use them)."""
        self._add("pitch_desired", "ATT", "DesPitch")
        self._add("roll_desired", "ATT", "DesRoll")
        rate = self.kept.get("RATE")
        if rate is not None:
            for name, col in (("pitch_rate_out", "POut"), ("roll_rate_out", "ROut")):
                if not rate.msg.has(col):
                    continue
                raw = rate.msg.column(col)[rate.keep]
                finite = raw[np.isfinite(raw)]
                legacy = finite.size > 0 and float(np.max(np.abs(finite))) > 1.5
                scale = 1.0 / _RATE_OUT_LEGACY_LIMIT if legacy else 1.0
                if self._add(name, "RATE", col, unit_override=(scale, "1")) and legacy:
                    self.diags.append(
                        Diagnostic(
                            "note",
                            f"RATE.{col} is logged in control units (older firmware): read as a "
                            f"fraction of its +-{_RATE_OUT_LEGACY_LIMIT:g} limit.",
                            damage=False,
                        )
                    )
        k = self.kept.get("RCOU")
        if k is None:
            return
        motors = motor_channels(params, frame if "Copter" in vehicle else "")
        for n, ch in motors.items():
            col = f"C{ch}" if k.msg.has(f"C{ch}") else f"Ch{ch}"
            self._add(f"motor_{n}", "RCOU", col, unit_override=(1.0, "us"))
        if not motors and ("Copter" in vehicle or "Heli" in vehicle):
            self.diags.append(
                Diagnostic(
                    "no-signal",
                    "no SERVOn_FUNCTION motor parameter and no 'Frame:' message: the motor outputs "
                    "are unknown, so motor clipping is not examined.",
                    damage=False,
                )
            )

    def _states(self) -> None:
        """``armed`` (ARM.ArmState, else EV) and ``landed`` (EV) as step signals."""
        tick = next(iter(self.kept.values())).tick_s
        arm = self.d.messages.get("ARM")
        arm_t = arm.time_raw() if arm is not None and arm.has("ArmState") else None
        if arm is not None and arm_t is not None and arm_t.size:
            t = (arm_t - self.t0_raw).astype(np.float64) * tick
            v = (arm.column("ArmState") > 0).astype(np.float64)
            keep = t >= 0.0
            if keep.any():
                t, v = t[keep], v[keep]
                if t[0] > 0.0:  # the opposite state held before the first change, as for EV
                    t, v = np.concatenate(([0.0], t)), np.concatenate(([1.0 - v[0]], v))
                self.signals["armed"] = Signal("armed", t, v, "1", "ARM.ArmState")
        msg = self.d.messages.get("EV")
        if msg is None or not msg.has("Id") or msg.count == 0:
            return
        ids = msg.column("Id").astype(np.int64)
        t_raw = np.asarray(self._event_times(msg), dtype=np.int64)
        t_s = (t_raw - self.t0_raw).astype(np.float64) * tick
        for name, on, off in (
            ("armed", _EV_ARMED, _EV_DISARMED),
            ("landed", _EV_LANDED, _EV_NOT_LANDED),
        ):
            sel = (ids == on) | (ids == off)
            if name in self.signals or not sel.any():
                continue
            t, v = t_s[sel], (ids[sel] == on).astype(np.float64)
            if t[0] > 0.0:  # the opposite state held before the first change
                t, v = np.concatenate(([0.0], t)), np.concatenate(([1.0 - v[0]], v))
            self.signals[name] = Signal(name, t, v, "1", f"EV.Id ({on}/{off})")

    def _user_mapping(self) -> None:
        mapping = self.options.mapping
        if mapping is None:
            return
        for name, sm in mapping.signals.items():
            msg_name, _, col = sm.source.partition(".")
            msg = self.d.messages.get(msg_name)
            if not col or msg is None or not msg.has(col):  # absent, or not a number
                have = ", ".join(sorted(self.d.messages)) or "none"
                raise MappingError(
                    self.path,
                    f"the --map source {sm.source!r} for {name!r} is not in this log "
                    f"(give MESSAGE.field; messages decoded: {have}).",
                )
            if msg_name not in self.kept:
                self._clean(msg_name)
            if msg_name not in self.kept:
                raise MappingError(self.path, f"the --map source {sm.source!r} has no time field.")
            factor, si = unit_factor(sm.unit)
            if sm.pwm is not None:
                ok = self._add(name, msg_name, col, pwm=sm.pwm)
            else:
                ok = self._add(name, msg_name, col, unit_override=(factor, si))
            if ok and sm.scale != 1.0:
                s = self.signals[name]
                self.signals[name] = Signal(name, s.time_s, s.values * sm.scale, s.unit, s.source)

    def _events(self) -> tuple[list[Event], str]:
        events: list[Event] = []
        vehicle = ""
        texts: list[tuple[int, str]] = []
        msg = self.d.messages.get("MSG")
        if msg is not None and msg.has_text("Message"):
            strings, bad = msg.text("Message")
            self._count_bad_text("MSG.Message", bad)
            times = self._event_times(msg)
            for off_t, s in zip(times, strings, strict=True):
                texts.append((off_t, s))
                if not vehicle and (s.startswith(("Ardu", "APM:")) or (" V" in s[:20] and "Ardu" in s)):
                    vehicle = s
        modes = _PLANE_MODES
        if "Copter" in vehicle or "Heli" in vehicle:
            modes = _COPTER_MODES
        elif "Rover" in vehicle:
            modes = _ROVER_MODES
        tick = 1e-6
        for k in self.kept.values():
            tick = k.tick_s
            break
        for t_raw, s in texts:
            events.append(Event((t_raw - self.t0_raw) * tick, "text", s, "MSG.Message"))
        ev = self.d.messages.get("EV")
        if ev is not None and ev.has("Id"):
            for t_raw, i in zip(self._event_times(ev), ev.column("Id").tolist(), strict=True):
                n = int(i)
                kind = "arm" if n in (_EV_ARMED, _EV_DISARMED) else "other"
                text = f"{_EV_NAMES.get(n, 'event')} ({n})"
                events.append(Event((t_raw - self.t0_raw) * tick, kind, text, "EV.Id"))
        err = self.d.messages.get("ERR")
        if err is not None and err.has("Subsys") and err.has("ECode"):
            codes = zip(err.column("Subsys").tolist(), err.column("ECode").tolist(), strict=True)
            for t_raw, (sub, code) in zip(self._event_times(err), codes, strict=True):
                name = _ERR_SUBSYSTEMS.get(int(sub), f"subsystem {int(sub)}")
                what = "cleared" if int(code) == 0 else f"code {int(code)}"
                events.append(
                    Event((t_raw - self.t0_raw) * tick, "other", f"ERR {name} {what}", "ERR.Subsys")
                )
        mode = self.kept.get("MODE")
        if mode is not None and (mode.msg.has("ModeNum") or mode.msg.has("Mode")):
            col = "ModeNum" if mode.msg.has("ModeNum") else "Mode"
            nums = mode.msg.column(col)[mode.keep]
            for t, num in zip(self._seconds(mode).tolist(), nums.tolist(), strict=True):
                n = int(num)
                events.append(Event(t, "mode", f"{modes.get(n, 'mode')} ({n})", f"MODE.{col}"))
        return events, vehicle

    def _event_times(self, msg: MessageData) -> list[int]:
        """Vehicle-clock time of each record; untimed ones take the time of the record before."""
        t = msg.time_raw()
        if t is not None:
            return [int(v) for v in t.tolist()]
        offs: list[Int64Array] = []
        clocks: list[Int64Array] = []
        for k in self.kept.values():
            offs.append(k.msg.offsets[k.keep])
            clocks.append(k.t_raw)
        all_off = np.concatenate(offs)
        all_t = np.concatenate(clocks)
        order = np.argsort(all_off, kind="stable")
        all_off, all_t = all_off[order], all_t[order]
        at = np.searchsorted(all_off, msg.offsets, side="left") - 1
        out: list[int] = []
        for i in at.tolist():
            out.append(int(all_t[i]) if i >= 0 else int(self.t0_raw))
        return out

    def _start_time(self, t0: int, tick: float) -> float | None:
        msg = self.d.messages.get("GPS")
        if msg is None or msg.count == 0:
            return None
        if msg.has("GWk") and msg.has("GMS") and msg.has("TimeUS"):
            week, ms, boot = msg.column("GWk"), msg.column("GMS"), msg.column("TimeUS") * 1e-6
        elif msg.has("Week") and msg.has("TimeMS") and msg.has("T"):
            week, ms, boot = msg.column("Week"), msg.column("TimeMS"), msg.column("T") * 1e-3
        else:
            return None
        status = msg.column("Status") if msg.has("Status") else np.full(week.size, 3.0)
        good = np.flatnonzero((week > 0) & (status >= 3))
        if good.size == 0:
            return None
        i = int(good[0])
        gps = _GPS_EPOCH_UNIX + float(week[i]) * 604_800.0 + float(ms[i]) * 1e-3
        leap = next((s for start, s in _LEAPS if gps >= start), 15.0)
        start = gps - leap - (float(boot[i]) - t0 * tick)
        return start if _GPS_EPOCH_UNIX <= start < 4_102_444_800.0 else None


def _monotonic(t: Int64Array, one_second: int) -> np.ndarray:
    """Mask of the samples that keep a message type's clock in order.

    Isolated spikes (a flipped bit in one timestamp, up or down) are dropped first, then any
    sample earlier than one kept before it.
    """
    n = t.size
    good = np.ones(n, dtype=bool)
    if n < 3:
        if n == 2 and t[1] < t[0]:
            good[1] = False
        return good
    prev, cur, nxt = t[:-2], t[1:-1], t[2:]
    spike = ((cur > nxt) & (nxt >= prev)) | ((cur < prev) & (nxt >= prev))
    good[1:-1] &= ~spike
    # the ends in Python integers: a damaged 64-bit timestamp must not overflow (nor warn)
    a0, a1, a2 = (int(x) for x in t[:3])
    z3, z2, z1 = (int(x) for x in t[-3:])
    if a1 - a0 > 100 * max(a2 - a1, 1) + one_second or (a0 > a1 and a2 >= a1):
        good[0] = False
    if z1 - z2 > 100 * max(z2 - z3, 1) + one_second:
        good[-1] = False
    idx = np.flatnonzero(good)
    kept = t[idx]
    running = np.maximum.accumulate(kept)
    late = kept < running
    good[idx[late]] = False
    return good


class _UnitTable:
    """Field units from the log's UNIT, MULT and FMTU records."""

    def __init__(self, d: DecodedLog) -> None:
        self.labels: dict[str, str] = {}
        self.mults: dict[str, float] = {}
        self.fmtu: dict[int, tuple[str, str]] = {}
        unit = d.messages.get("UNIT")
        if unit is not None and unit.has("Id") and unit.has_text("Label"):
            labels, _ = unit.text("Label")
            for i, lab in zip(unit.column("Id").tolist(), labels, strict=True):
                self.labels[chr(int(i) & 0xFF)] = lab
        mult = d.messages.get("MULT")
        if mult is not None and mult.has("Id") and mult.has("Mult"):
            for i, m in zip(mult.column("Id").tolist(), mult.column("Mult").tolist(), strict=True):
                self.mults[chr(int(i) & 0xFF)] = float(f"{m:.7g}")
        fmtu = d.messages.get("FMTU")
        if fmtu is not None and fmtu.has("FmtType") and fmtu.has_text("UnitIds"):
            uids, _ = fmtu.text("UnitIds")
            mids = fmtu.text("MultIds")[0] if fmtu.has_text("MultIds") else [""] * len(uids)
            for ft, u, m in zip(fmtu.column("FmtType").tolist(), uids, mids, strict=True):
                self.fmtu[int(ft)] = (u, m)

    def has_units(self, msg: MessageData) -> bool:
        return msg.fmt.type_id in self.fmtu

    def si(self, msg: MessageData, col: str) -> tuple[float, str]:
        """Factor from the decoded value to SI, and the SI unit's name ("" when unknown)."""
        i = msg.fmt.columns.index(col)
        entry = self.fmtu.get(msg.fmt.type_id)
        label = ""
        mult = 1.0
        if entry is not None:
            uids, mids = entry
            label = self.labels.get(uids[i], "") if i < len(uids) else ""
            if i < len(mids) and msg.fmt.multiplier(col) is None:
                m = self.mults.get(mids[i])
                if m is not None and m not in (0.0,):
                    mult = m
        if not label:
            label = DEFAULT_UNITS.get((msg.fmt.name, col), "")
        if label in _SI:
            factor, si = _SI[label]
            return factor * mult, si
        return mult, label
