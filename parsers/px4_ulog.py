"""PX4 ULog (.ulg) logs, read with pyulog: attitude, rates, sticks, surfaces, saturation, events.

Topics and fields used (PX4 uORB names; all times are the topic's ``timestamp`` [us]):

=======================  ===========================================  ==============================
canonical                source                                       notes
=======================  ===========================================  ==============================
pitch, roll              vehicle_attitude.q[0..3]                     quaternion (w, x, y, z), FRD
                                                                      body to NED, Euler ZYX
pitch_rate, roll_rate    vehicle_angular_velocity.xyz[1], xyz[0]      else vehicle_attitude
                                                                      .pitchspeed / rollspeed (old)
stick_pitch              -manual_control_setpoint.pitch, else -x      positive = stick back (nose up)
stick_roll               manual_control_setpoint.roll, else y         positive = stick right
elevator_cmd             actuator_servos.control[i], weighted by      positive = nose-up torque
                         CA_SV_CS<i>_TRQ_P (see below)
aileron_cmd              the same with CA_SV_CS<i>_TRQ_R              positive = right-roll torque
raw streams              input_rc.values[i] [us], actuator_outputs    ``raw:<topic>.<field>``; the
                         .output[i], actuator_servos.control[i],      instance is written
                         control_allocator_status.actuator_saturation ``topic[k]`` when k > 0
                         [i] / torque_setpoint_achieved / unallocated
                         _torque[i], vehicle_rates_setpoint.roll /
                         pitch, actuator_controls_0.control[0..1]
events                   logged messages (text), vehicle_status       nav_state and arming_state
                         .nav_state (mode), .arming_state (arm)       changes
parameters               initial parameters, then changed ones        the last value wins
=======================  ===========================================  ==============================

Sticks: PX4 logs ``pitch`` (``x`` before v1.14) positive for the stick pushed forward (nose down);
the canonical ``stick_pitch`` is positive for the stick pulled back, as ArduPilot's RC channel 2 and
the pitch attitude are, so the reader negates it. Roll is positive to the right in both.

Surfaces: PX4's control allocation gives each servo ``i`` an effectiveness on pitch and roll torque
(``CA_SV_CS<i>_TRQ_P`` / ``_TRQ_R``). ``elevator_cmd = sum(TRQ_P_i * u_i) / sum(|TRQ_P_i|)`` over the
servos with a pitch effectiveness: the servo itself for a plain elevator, the mean of the two for
elevons, and in [-1, 1] like the servos. Logs without these parameters (PX4 before v1.13) have no
surface signal; ``--map`` can name one (``source = "actuator_outputs.output[1]"`` with ``pwm``).

Traps
-----
- One topic can carry a timestamp from another clock (``sample_log_small.ulg`` has a ``mission``
  message at 1194 s in a 6.5 s log): timestamps far from the bulk of the log (a gap over
  :data:`OUTLIER_GAP_S` separating under :data:`OUTLIER_FRACTION` of the messages) are excluded.
  A topic stamped wholly apart is the vehicle's own stamp (a note); samples far from the rest of
  their own topic are what the file got wrong (damage): the rule of docs/readers.md.
- Samples whose time steps back within a topic are dropped; quaternions are checked for unit norm
  (normalised if slightly off, dropped if far off); rates and sticks outside
  :data:`PLAUSIBLE` are dropped. ULog has no checksum: these checks are the only guard.
- pyulog prints to standard output and can loop on a damaged file: it reads through a guarded
  file object with a read budget, its output is captured and counted, and everything it raises is
  converted to a :class:`LogError` naming the file and the byte offset.
- A file cut in the middle keeps everything pyulog read before the cut; the cut is reported.
"""

from __future__ import annotations

import contextlib
import io
import math
import re
import struct
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from pyulog import ULog
from pyulog.exceptions import ULogException
from scipy.spatial.transform import Rotation

from .errors import CorruptLogError, EmptyLogError, LogNotFoundError, MappingError
from .mapping import normalise_pwm, unit_factor
from .record import (
    CANONICAL_SIGNALS,
    MAX_MOTORS,
    Diagnostic,
    Event,
    FloatArray,
    LogRecord,
    Segment,
    Signal,
)

if TYPE_CHECKING:
    from . import ReadOptions

__all__ = [
    "NAV_STATES",
    "OUTLIER_FRACTION",
    "OUTLIER_GAP_S",
    "PLAUSIBLE",
    "quaternion_to_pitch_roll",
    "read_ulog",
]

#: A gap in the sorted timestamps of all topics wider than this may separate outliers. [s]
OUTLIER_GAP_S = 60.0
#: Messages on the far side of such a gap are outliers when they are fewer than this share.
OUTLIER_FRACTION = 0.01
#: Tolerance on a quaternion's norm before it counts as not unit, and beyond which it is dropped.
QUAT_TOLERANCE = 1e-3
QUAT_DROP = 0.1
#: Physical bounds: samples outside are corrupt (rad/s for rates, normalised for sticks).
PLAUSIBLE: dict[str, float] = {"rate_rad_s": 100.0, "stick": 1.5}

#: vehicle_status.nav_state values (PX4 ``NAVIGATION_STATE_*``).
NAV_STATES: dict[int, str] = {
    0: "MANUAL",
    1: "ALTCTL",
    2: "POSCTL",
    3: "AUTO_MISSION",
    4: "AUTO_LOITER",
    5: "AUTO_RTL",
    10: "ACRO",
    12: "DESCEND",
    13: "TERMINATION",
    14: "OFFBOARD",
    15: "STAB",
    17: "AUTO_TAKEOFF",
    18: "AUTO_LAND",
    19: "AUTO_FOLLOW_TARGET",
    20: "AUTO_PRECLAND",
    21: "ORBIT",
    22: "AUTO_VTOL_TAKEOFF",
}
_ARMED_STATE = 2  # vehicle_status.arming_state: ARMED
_HEADER_BYTES = 16
_US = 1e-6
_LIST_CAP = 20
_SOURCE_RE = re.compile(r"^(?P<topic>[A-Za-z0-9_]+)(?:\[(?P<multi>\d+)\])?\.(?P<field>.+)$")

BoolArray = npt.NDArray[np.bool_]
Int64Array = npt.NDArray[np.int64]


#: Step signals (states) that do not decide where t = 0 is: the state at t = 0 is their last
#: sample at or before it.
_STATE_SIGNALS = ("armed", "landed")


def _from_zero(sig: Signal) -> Signal:
    """A step signal without samples before t = 0 (the one in force then is moved to t = 0)."""
    before = np.flatnonzero(sig.time_s <= 0.0)
    if before.size == 0:
        return sig
    k = int(before[-1])
    t = np.concatenate(([0.0], sig.time_s[k + 1 :]))
    v = np.concatenate((sig.values[k : k + 1], sig.values[k + 1 :]))
    return Signal(sig.name, t, v, sig.unit, sig.source)


#: vehicle_status.arming_state of an armed vehicle.
_ARMING_STATE_ARMED = 2
#: MAV_TYPE of PX4 multicopters -> motors on the main outputs (quad 2, hexa 13, octo 14, tri 15).
_MULTICOPTER_TYPES = {2: 4, 13: 6, 14: 8, 15: 3}


def quaternion_to_pitch_roll(q: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Pitch and roll of body-to-NED quaternions (w, x, y, z), Euler ZYX, via scipy. [rad]

    Parameters
    ----------
    q
        Array of shape (n, 4), scalar first, each of non-zero norm (normalised here).
    """
    if q.shape[0] == 0:
        empty = np.zeros(0)
        return empty, empty
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # gimbal lock at +-90 deg pitch
        ypr = Rotation.from_quat(q, scalar_first=True).as_euler("ZYX")
    return np.ascontiguousarray(ypr[:, 1]), np.ascontiguousarray(ypr[:, 2])


class _BudgetError(Exception):
    """pyulog read more than a file of this size can need: it is looping."""


class _BadSeekError(Exception):
    """pyulog tried to seek before the start of the file."""


class _GuardedFile:
    """The file object pyulog reads through: counts reads, refuses negative seeks.

    pyulog loops forever on some damaged files (it catches the error of a negative seek and tries
    again); a budget of read calls proportional to the file size stops it.
    """

    def __init__(self, fh: io.BufferedReader, size: int) -> None:
        self._fh = fh
        self._budget = 8 * size + 10_000
        self.reads = 0

    def read(self, n: int = -1) -> bytes:
        self.reads += 1
        if self.reads > self._budget:
            raise _BudgetError
        return self._fh.read(n)

    def seek(self, offset: int, whence: int = 0) -> int:
        target = offset if whence == 0 else self._fh.tell() + offset if whence == 1 else -1
        if whence in (0, 1) and target < 0:
            raise _BadSeekError
        return self._fh.seek(offset, whence)

    def tell(self) -> int:
        return self._fh.tell()

    def close(self) -> None:
        """pyulog closes the file; the reader's ``with`` block does that."""


@dataclass(frozen=True)
class _Topic:
    """One topic instance's kept samples."""

    name: str
    multi_id: int
    t_us: Int64Array
    fields: dict[str, npt.NDArray[Any]]

    @property
    def label(self) -> str:
        return self.name if self.multi_id == 0 else f"{self.name}[{self.multi_id}]"

    def has(self, field: str) -> bool:
        return field in self.fields

    def values(self, field: str) -> FloatArray:
        return np.asarray(self.fields[field], dtype=np.float64)


def read_ulog(path: str | Path, options: ReadOptions) -> LogRecord:
    """Read a PX4 ULog file.

    Parameters
    ----------
    path
        The .ulg file.
    options
        Reader options; ``options.mapping`` sources are ``topic.field`` or ``topic[k].field``.

    Raises
    ------
    LogNotFoundError
        The file cannot be opened.
    EmptyLogError
        The file holds no data message.
    CorruptLogError
        The header is not a ULog header, or pyulog failed (the message names the byte offset).
    MappingError
        ``options.mapping`` names a topic or field the log does not have.
    """
    p = Path(path)
    ulog, chatter, size = _parse(p, options)
    diags: list[Diagnostic] = []
    if chatter:
        diags.append(
            Diagnostic(
                "library-chatter",
                f"pyulog printed {chatter} line(s); they were captured.",
                count=chatter,
                damage=False,
            )
        )
    if ulog.file_corruption:
        diags.append(
            Diagnostic(
                "bad-frames",
                "pyulog found corrupt messages and resynchronised; the messages in between were "
                "skipped (ULog has no checksum, so their number is unknown).",
            )
        )
    else:
        diags.extend(_truncation(p, size))
    if not ulog.data_list:
        raise EmptyLogError(p, "the ULog file holds no data message (only its header and definitions).")
    topics, window = _kept_topics(p, ulog.data_list, diags)
    b = _Builder(p, topics, _parameters(ulog), diags, options)
    b.attitude()
    b.rates()
    b.sticks()
    b.surfaces()
    b.raw_streams()
    b.autopilot_loop()
    b.user_mapping()
    if not b.signals:
        diags.append(
            Diagnostic(
                "no-signal",
                "No attitude, rate, stick or surface topic was found; name one with --map "
                "(source = 'topic.field').",
                damage=False,
            )
        )
    hi_us = window[1]
    all_t = [s.time_s for n, s in b.signals.items() if s.samples and n not in _STATE_SIGNALS]
    if all_t:
        t0 = min(float(t[0]) for t in all_t)
        t1 = max(float(t[-1]) for t in all_t)
    else:
        t0, t1 = 0.0, (hi_us - b.t_origin_us) * _US
    # Signals were built on seconds from lo_us; shift them to start at their first sample.
    signals = {
        name: Signal(name, s.time_s - t0, s.values, s.unit, s.source) for name, s in b.signals.items()
    }
    for name in _STATE_SIGNALS:
        if name in signals:
            signals[name] = _from_zero(signals[name])
    t0_us = b.t_origin_us + round(t0 / _US)
    events = _events(ulog, topics, t0_us, window, diags)
    dropouts = ulog.dropouts
    if dropouts:
        total_ms = sum(int(d.duration) for d in dropouts)
        diags.append(
            Diagnostic(
                "note",
                f"PX4's logger recorded {_plural(len(dropouts), 'dropout')} ({total_ms} ms in all): it lost "
                "data while flying; the file itself is intact there.",
                count=len(dropouts),
                damage=False,
            )
        )
    if options.progress is not None:
        options.progress(size, size)
    counts: dict[str, int] = {}
    for t in topics:
        counts[t.label] = counts.get(t.label, 0) + int(t.t_us.size)
    return LogRecord(
        file=str(path),
        format="ulog",
        signals=signals,
        events=tuple(events),
        parameters=b.parameters,
        diagnostics=tuple(diags),
        duration_s=t1 - t0,
        start_time_unix_s=_unix_start(topics, t0_us),
        segments=(Segment(0.0, t1 - t0, "start"),),
        vehicle=_vehicle(ulog, b.parameters),
        message_counts=dict(sorted(counts.items())),
        time_origin_s=t0_us * _US,
        time_origin_clock="boot clock (ULog timestamp)",
    )


def _parse(p: Path, options: ReadOptions) -> tuple[ULog, int, int]:
    """pyulog's parse of the whole file: the ULog object, lines it printed, and the file size."""
    if not p.exists():
        raise LogNotFoundError(p, "no such file; check the path.")
    if not p.is_file():
        raise LogNotFoundError(p, "is not a regular file; give the path of a .ulg file.")
    chatter = io.StringIO()
    try:
        with p.open("rb") as raw:
            size = p.stat().st_size
            if size == 0:
                raise EmptyLogError(p, "the file is empty (0 bytes).")
            if options.progress is not None:
                options.progress(0, size)
            guarded = _GuardedFile(raw, size)
            try:
                with contextlib.redirect_stdout(chatter):
                    ulog = ULog(guarded, disable_str_exceptions=True)
            except _BudgetError as exc:
                raise CorruptLogError(
                    p,
                    "pyulog kept re-reading the damaged data without making progress; stopped. "
                    "The file is too damaged to read.",
                    offset=raw.tell(),
                ) from exc
            except _BadSeekError as exc:
                raise CorruptLogError(
                    p,
                    "a message length points before the start of the file; the definitions "
                    "section is damaged beyond recovery.",
                    offset=raw.tell(),
                ) from exc
            except ULogException as exc:
                raise CorruptLogError(
                    p, f"this is not a readable ULog file ({exc}).", offset=raw.tell()
                ) from exc
            except (
                struct.error,
                ValueError,
                KeyError,
                IndexError,
                TypeError,
                OverflowError,
                AttributeError,
                UnicodeDecodeError,
                MemoryError,
                RecursionError,
            ) as exc:
                raise CorruptLogError(
                    p,
                    f"pyulog could not decode the data here ({type(exc).__name__}: {exc}); the file "
                    "is damaged.",
                    offset=raw.tell(),
                ) from exc
    except OSError as exc:
        raise LogNotFoundError(p, f"cannot be read ({exc.strerror or exc}).") from exc
    lines = chatter.getvalue().count("\n")
    return ulog, lines, size


def _truncation(p: Path, size: int) -> list[Diagnostic]:
    """Walk the message headers (a 2-byte size and a type each) to see whether the file ends cleanly."""
    if size <= _HEADER_BYTES:
        return []
    try:
        # Read, not mmap: a file changed by another process under a map kills the interpreter.
        data = p.read_bytes()
    except OSError:
        return []
    size = len(data)
    pos = _HEADER_BYTES
    while pos + 3 <= size:
        length = data[pos] | (data[pos + 1] << 8)
        if pos + 3 + length > size:
            break
        pos += 3 + length
    if pos == size:
        return []
    return [
        Diagnostic(
            "truncated",
            f"the file ends inside a message that starts at byte {pos} ({size - pos} of its bytes "
            "are there); everything before it was read.",
            count=size - pos,
            offset=pos,
        )
    ]


def _kept_topics(
    p: Path, data_list: list[Any], diags: list[Diagnostic]
) -> tuple[list[_Topic], tuple[int, int]]:
    """Every topic instance with its outlier and out-of-order samples removed, and the time window."""
    untimed = [d for d in data_list if "timestamp" not in d.data]
    if untimed:
        names = {str(d.name)[:40]: 1 for d in untimed}
        diags.append(
            Diagnostic(
                "bad-format-def",
                f"{len(untimed)} topics have no timestamp field (damaged format definitions): "
                f"{', '.join(sorted(names)[:_LIST_CAP])}; skipped.",
                count=len(untimed),
            )
        )
        data_list = [d for d in data_list if "timestamp" in d.data]
    if not data_list:
        raise EmptyLogError(p, "no topic has a timestamp field; the format definitions are damaged.")
    stamps = [np.asarray(d.data["timestamp"], dtype=np.int64) for d in data_list]
    lo, hi = _time_window(np.concatenate(stamps))
    outliers: dict[str, int] = {}
    apart: dict[str, int] = {}
    backward: dict[str, int] = {}
    topics: list[_Topic] = []
    for d, t in zip(data_list, stamps, strict=True):
        inside = (t >= lo) & (t <= hi)
        label = d.name if d.multi_id == 0 else f"{d.name}[{d.multi_id}]"
        if not inside.any():
            apart[label] = int(t.size)  # the whole topic on a time of its own: the vehicle's stamp
        elif not inside.all():
            outliers[label] = int((~inside).sum())  # against the topic's own neighbours: the file's
        # Within a topic, time never steps back: drop samples earlier than one already seen.
        ti = np.where(inside, t, np.iinfo(np.int64).min)
        ordered = inside & (t >= np.maximum.accumulate(ti))
        if (inside & ~ordered).any():
            backward[label] = int((inside & ~ordered).sum())
        if not ordered.any():
            continue
        fields = {k: np.asarray(v)[ordered] for k, v in d.data.items() if k != "timestamp"}
        topics.append(_Topic(d.name, int(d.multi_id), t[ordered], fields))
    if apart:
        n = sum(apart.values())
        diags.append(
            Diagnostic(
                "time-anomaly",
                f"{_plural(n, 'message')} of {_plural(len(apart), 'topic')} stamped wholly apart "
                f"from the rest of the log (vehicle clock {(lo * _US):.1f} to {(hi * _US):.1f} s): "
                f"{_listing(apart)}; excluded (a topic's own time, not damage).",
                count=n,
                damage=False,
            )
        )
    if outliers:
        n = sum(outliers.values())
        diags.append(
            Diagnostic(
                "time-anomaly",
                f"{_plural(n, 'message')} stamped far outside the rest of the log and of "
                f"their own topic (vehicle clock {(lo * _US):.1f} to {(hi * _US):.1f} s): "
                f"{_listing(outliers)}; excluded.",
                count=n,
            )
        )
    if backward:
        n = sum(backward.values())
        diags.append(
            Diagnostic(
                "time-anomaly",
                f"{_plural(n, 'message')} stamped earlier than their topic's previous message: "
                f"{_listing(backward)}; dropped.",
                count=n,
            )
        )
    if not topics:
        raise EmptyLogError(p, "no data message has a usable timestamp.")
    return topics, (lo, hi)


def _plural(n: int, noun: str) -> str:
    """``"1 message"``, ``"3 messages"``."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _time_window(t: Int64Array) -> tuple[int, int]:
    """The span of the bulk of the timestamps: clusters apart by a wide gap, small ones excluded."""
    s = np.sort(t)
    breaks = np.flatnonzero(np.diff(s) > OUTLIER_GAP_S / _US) + 1
    if breaks.size == 0:
        return int(s[0]), int(s[-1])
    bounds = np.concatenate([[0], breaks, [s.size]])
    sizes = np.diff(bounds)
    main = int(np.argmax(sizes))
    if s.size - sizes[main] > OUTLIER_FRACTION * s.size:
        return int(s[0]), int(s[-1])  # no clear bulk: keep everything
    return int(s[bounds[main]]), int(s[bounds[main + 1] - 1])


def _listing(counts: dict[str, int]) -> str:
    items = [f"{k} {v}" for k, v in sorted(counts.items())]
    more = f" and {len(items) - _LIST_CAP} more" if len(items) > _LIST_CAP else ""
    return ", ".join(items[:_LIST_CAP]) + more


def _parameters(ulog: ULog) -> dict[str, float]:
    params: dict[str, float] = {}
    for name, value in ulog.initial_parameters.items():
        with contextlib.suppress(TypeError, ValueError):
            params[str(name)] = float(value)
    for _, name, value in ulog.changed_parameters:
        with contextlib.suppress(TypeError, ValueError):
            params[str(name)] = float(value)
    return params


class _Builder:
    """Collects the canonical and raw signals (on seconds from the window's start)."""

    def __init__(
        self,
        p: Path,
        topics: list[_Topic],
        parameters: dict[str, float],
        diags: list[Diagnostic],
        options: ReadOptions,
    ) -> None:
        self.p = p
        self.topics = {(t.name, t.multi_id): t for t in topics}
        self.parameters = parameters
        self.diags = diags
        self.options = options
        self.signals: dict[str, Signal] = {}
        self.t_origin_us = min(int(t.t_us[0]) for t in topics)

    def topic(self, name: str, multi_id: int = 0) -> _Topic | None:
        return self.topics.get((name, multi_id))

    def instances(self, name: str) -> Iterator[_Topic]:
        for (n, _), t in sorted(self.topics.items()):
            if n == name:
                yield t

    def add(
        self,
        name: str,
        topic: _Topic,
        values: FloatArray,
        unit: str,
        source: str,
        *,
        keep: BoolArray | None = None,
    ) -> None:
        ok = np.isfinite(values)
        if keep is not None:
            ok &= keep
        if not ok.any():
            return
        t = ((topic.t_us[ok] - self.t_origin_us) * _US).astype(np.float64)
        v = np.ascontiguousarray(values[ok], dtype=np.float64)
        self.signals[name] = Signal(name, t, v, unit, source)

    def implausible(self, what: str, n: int) -> None:
        if n:
            self.diags.append(
                Diagnostic(
                    "bad-frames",
                    f"{n} {what} samples are outside physical bounds; dropped.",
                    count=n,
                )
            )

    def attitude(self) -> None:
        att = self.topic("vehicle_attitude")
        if att is None or not all(att.has(f"q[{i}]") for i in range(4)):
            self.diags.append(
                Diagnostic(
                    "no-signal", "No vehicle_attitude quaternion: no pitch or roll.", damage=False
                )
            )
            return
        q = np.column_stack([att.values(f"q[{i}]") for i in range(4)])
        with np.errstate(invalid="ignore", over="ignore"):
            norm = np.sqrt(np.sum(q * q, axis=1))
        dev = np.abs(norm - 1.0)
        drop = ~np.isfinite(norm) | (dev > QUAT_DROP)
        off = ~drop & (dev > QUAT_TOLERANCE)
        if drop.any():
            self.diags.append(
                Diagnostic(
                    "bad-frames",
                    f"{int(drop.sum())} vehicle_attitude quaternions are far from unit norm "
                    f"(more than {QUAT_DROP}) or not finite; dropped.",
                    count=int(drop.sum()),
                )
            )
        if off.any():
            self.diags.append(
                Diagnostic(
                    "bad-frames",
                    f"{int(off.sum())} vehicle_attitude quaternions are not of unit norm (norm "
                    f"{norm[off].min():.4f} to {norm[off].max():.4f}); normalised.",
                    count=int(off.sum()),
                )
            )
        pitch = np.full(q.shape[0], np.nan)
        roll = np.full(q.shape[0], np.nan)
        pitch[~drop], roll[~drop] = quaternion_to_pitch_roll(q[~drop])
        self.add("pitch", att, pitch, "rad", "vehicle_attitude.q")
        self.add("roll", att, roll, "rad", "vehicle_attitude.q")

    def rates(self) -> None:
        vav = self.topic("vehicle_angular_velocity")
        att = self.topic("vehicle_attitude")
        limit = PLAUSIBLE["rate_rad_s"]
        for name, axis, old in (("roll_rate", 0, "rollspeed"), ("pitch_rate", 1, "pitchspeed")):
            if vav is not None and vav.has(f"xyz[{axis}]"):
                topic, fld = vav, f"xyz[{axis}]"
            elif att is not None and att.has(old):
                topic, fld = att, old
            else:
                continue
            v = topic.values(fld)
            bad = np.abs(v) > limit
            self.implausible(f"{topic.name}.{fld}", int(bad.sum()))
            self.add(name, topic, v, "rad/s", f"{topic.name}.{fld}", keep=~bad)

    def sticks(self) -> None:
        mcs = self.topic("manual_control_setpoint")
        if mcs is None:
            self.diags.append(
                Diagnostic(
                    "no-signal",
                    "No manual_control_setpoint topic: no stick signals (input_rc, if logged, is "
                    "kept raw; --map can name a channel).",
                    damage=False,
                )
            )
            return
        limit = PLAUSIBLE["stick"]
        for name, new, old, sign in (
            ("stick_pitch", "pitch", "x", -1.0),
            ("stick_roll", "roll", "y", 1.0),
        ):
            fld = new if mcs.has(new) else old if mcs.has(old) else None
            if fld is None:
                continue
            v = sign * mcs.values(fld)
            bad = np.abs(v) > limit
            self.implausible(f"manual_control_setpoint.{fld}", int(bad.sum()))
            self.add(name, mcs, v, "1", f"manual_control_setpoint.{fld}", keep=~bad)

    def surfaces(self) -> None:
        servos = self.topic("actuator_servos")
        count = int(self.parameters.get("CA_SV_CS_COUNT", 0))
        if servos is None or count <= 0:
            return
        for name, key in (("elevator_cmd", "TRQ_P"), ("aileron_cmd", "TRQ_R")):
            weights = {
                i: self.parameters.get(f"CA_SV_CS{i}_{key}", 0.0)
                for i in range(min(count, 8))
                if servos.has(f"control[{i}]")
            }
            weights = {i: w for i, w in weights.items() if w != 0.0 and math.isfinite(w)}
            if not weights:
                continue
            total = sum(abs(w) for w in weights.values())
            v = sum(w * servos.values(f"control[{i}]") for i, w in weights.items()) / total
            used = ",".join(str(i) for i in weights)
            self.add(name, servos, np.asarray(v), "1", f"actuator_servos.control[{used}]*CA_SV_CS_{key}")

    def raw_streams(self) -> None:
        for rc in self.instances("input_rc"):
            n = int(np.max(rc.values("channel_count"))) if rc.has("channel_count") else 18
            for i in range(min(n, 18)):
                self._raw(rc, f"values[{i}]", "us")
        for out in self.instances("actuator_outputs"):
            n = int(np.max(out.values("noutputs"))) if out.has("noutputs") else 16
            for i in range(min(n, 16)):
                self._raw(out, f"output[{i}]", "us")
        for sv in self.instances("actuator_servos"):
            for i in range(8):
                self._raw(sv, f"control[{i}]", "1")
        for cas in self.instances("control_allocator_status"):
            for i in range(16):
                self._raw(cas, f"actuator_saturation[{i}]", "1")
            self._raw(cas, "torque_setpoint_achieved", "1")
            for i in range(3):
                self._raw(cas, f"unallocated_torque[{i}]", "1")
        for rsp in self.instances("vehicle_rates_setpoint"):
            self._raw(rsp, "roll", "rad/s")
            self._raw(rsp, "pitch", "rad/s")
        for ac in self.instances("actuator_controls_0"):
            self._raw(ac, "control[0]", "1")
            self._raw(ac, "control[1]", "1")

    def autopilot_loop(self) -> None:
        """Desired attitude, motor outputs, armed and landed state (flight events use them)."""
        sp = self.topic("vehicle_attitude_setpoint")
        if sp is not None and all(sp.has(f"q_d[{i}]") for i in range(4)):
            q = np.column_stack([sp.values(f"q_d[{i}]") for i in range(4)])
            with np.errstate(invalid="ignore", over="ignore"):
                norm = np.sqrt(np.sum(q * q, axis=1))
            ok = np.isfinite(norm) & (np.abs(norm - 1.0) <= QUAT_DROP)
            pitch = np.full(q.shape[0], np.nan)
            roll = np.full(q.shape[0], np.nan)
            pitch[ok], roll[ok] = quaternion_to_pitch_roll(q[ok])
            self.add("pitch_desired", sp, pitch, "rad", "vehicle_attitude_setpoint.q_d")
            self.add("roll_desired", sp, roll, "rad", "vehicle_attitude_setpoint.q_d")
        elif sp is not None and sp.has("pitch_body") and sp.has("roll_body"):
            self.add(
                "pitch_desired",
                sp,
                sp.values("pitch_body"),
                "rad",
                "vehicle_attitude_setpoint.pitch_body",
            )
            self.add(
                "roll_desired", sp, sp.values("roll_body"), "rad", "vehicle_attitude_setpoint.roll_body"
            )
        motors = self.topic("actuator_motors")
        if motors is not None:
            for i in range(MAX_MOTORS):
                if motors.has(f"control[{i}]"):
                    self.add(f"motor_{i + 1}", motors, motors.values(f"control[{i}]"), "1",
                             f"actuator_motors.control[{i}]")  # fmt: skip
        elif int(self.parameters.get("MAV_TYPE", 0)) in _MULTICOPTER_TYPES:
            out = self.topic("actuator_outputs")
            if out is not None:
                n = int(np.max(out.values("noutputs"))) if out.has("noutputs") else 0
                for i in range(min(n, MAX_MOTORS, _MULTICOPTER_TYPES[int(self.parameters["MAV_TYPE"])])):
                    if out.has(f"output[{i}]"):
                        self.add(f"motor_{i + 1}", out, out.values(f"output[{i}]"), "us",
                                 f"actuator_outputs.output[{i}]")  # fmt: skip
        status = self.topic("vehicle_status")
        if status is not None and status.has("arming_state"):
            armed = (status.values("arming_state") == _ARMING_STATE_ARMED).astype(np.float64)
            self.add("armed", status, armed, "1", "vehicle_status.arming_state")
        land = self.topic("vehicle_land_detected")
        if land is not None and land.has("landed"):
            self.add("landed", land, (land.values("landed") != 0).astype(np.float64), "1",
                     "vehicle_land_detected.landed")  # fmt: skip

    def _raw(self, topic: _Topic, fld: str, unit: str) -> None:
        if topic.has(fld):
            source = f"{topic.label}.{fld}"
            self.add(f"raw:{source}", topic, topic.values(fld), unit, source)

    def user_mapping(self) -> None:
        mapping = self.options.mapping
        if mapping is None:
            return
        for name, spec in mapping.signals.items():
            m = _SOURCE_RE.match(spec.source)
            if m is None:
                raise MappingError(
                    self.p,
                    f"the map's source {spec.source!r} for {name} is not 'topic.field' or "
                    "'topic[k].field' (e.g. 'input_rc.values[1]').",
                )
            topic = self.topic(m["topic"], int(m["multi"] or 0))
            if topic is None:
                names = sorted({t.label for t in self.topics.values()})
                raise MappingError(
                    self.p,
                    f"the map takes {name} from topic {m['topic']!r}"
                    f"{'[' + m['multi'] + ']' if m['multi'] else ''}, which the log does not have; "
                    f"topics are {', '.join(names[:_LIST_CAP])}"
                    f"{' ...' if len(names) > _LIST_CAP else ''}.",
                )
            if not topic.has(m["field"]):
                raise MappingError(
                    self.p,
                    f"the map takes {name} from {topic.label}.{m['field']}, but that topic's fields "
                    f"are {', '.join(sorted(topic.fields)[:_LIST_CAP])}.",
                )
            raw = topic.values(m["field"])
            if spec.pwm is not None:
                values, unit = normalise_pwm(raw, spec.pwm) * spec.scale, "1"
            else:
                factor, unit = unit_factor(spec.unit)
                values = raw * factor * spec.scale
            si = CANONICAL_SIGNALS[name]
            allowed = {"1", "rad"} if si == "1" else {si}  # sticks and surfaces may be angles
            if unit not in allowed:
                raise MappingError(
                    self.p,
                    f"the map gives {name} the unit {unit!r}; it takes {' or '.join(sorted(allowed))}.",
                )
            self.add(name, topic, values, unit, f"{topic.label}.{m['field']}")


def _events(
    ulog: ULog,
    topics: list[_Topic],
    t0_us: int,
    window: tuple[int, int],
    diags: list[Diagnostic],
) -> list[Event]:
    events: list[Event] = []
    lo, hi = window
    outside = 0

    def at(t_us: int) -> float:
        return (int(t_us) - t0_us) * _US

    messages = list(ulog.logged_messages)
    for tagged in ulog.logged_messages_tagged.values():
        messages.extend(tagged)
    for m in messages:
        if not lo <= int(m.timestamp) <= hi:
            outside += 1
            continue
        level = m.log_level_str() if hasattr(m, "log_level_str") else str(m.log_level)
        events.append(
            Event(at(m.timestamp), "text", f"{level}: {str(m.message).strip()}", "logged_messages")
        )
    status = next((t for t in topics if t.name == "vehicle_status" and t.multi_id == 0), None)
    if status is not None:
        for fld, kind in (("nav_state", "mode"), ("arming_state", "arm")):
            if not status.has(fld):
                continue
            v = status.values(fld).astype(np.int64)
            change = np.concatenate([[True], v[1:] != v[:-1]])
            for i in np.flatnonzero(change):
                code = int(v[i])
                if kind == "mode":
                    text = NAV_STATES.get(code, f"nav_state {code}")
                else:
                    text = "armed" if code == _ARMED_STATE else "disarmed"
                events.append(Event(at(status.t_us[i]), kind, text, f"vehicle_status.{fld}"))
    for t_us, name, value in ulog.changed_parameters:
        if lo <= int(t_us) <= hi:
            events.append(Event(at(t_us), "other", f"parameter {name} = {value}", "parameters"))
    if outside:
        diags.append(
            Diagnostic(
                "time-anomaly",
                f"{outside} logged messages have timestamps outside the log's span; left out.",
                count=outside,
            )
        )
    events.sort(key=lambda e: e.time_s)
    return events


def _unix_start(topics: list[_Topic], t0_us: int) -> float | None:
    """Absolute time of t = 0 from a GPS topic's UTC time, where one was logged."""
    for t in topics:
        if t.name in ("vehicle_gps_position", "sensor_gps") and t.has("time_utc_usec"):
            utc = t.values("time_utc_usec")
            ok = utc > 1e15  # after 2001
            if ok.any():
                i = int(np.flatnonzero(ok)[0])
                return float(utc[i] * _US - (int(t.t_us[i]) - t0_us) * _US)
    return None


def _vehicle(ulog: ULog, params: dict[str, float]) -> str:
    info = ulog.msg_info_dict
    parts = [str(info.get("sys_name", "PX4")), str(info.get("ver_hw", ""))]
    text = " ".join(x for x in parts if x)
    if "MAV_TYPE" in params:
        text += f" (MAV_TYPE {int(params['MAV_TYPE'])})"
    return text
