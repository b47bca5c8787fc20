"""From per-topic columns to a :class:`LogRecord`: clocks, segments, profiles, ``--map``.

Clocks
------
Every message has the container's *log time* (MCAP ``log_time``, the bag's receive time) and, for
stamped types, a *header stamp*. Both are kept: the signal's time axis uses the header stamp where a
topic's stamps are all non-zero and within :data:`STAMP_AGREE_S` of its log times (same clock),
else the log time, with a diagnostic saying why; the other clock is kept as ``raw:<topic>.log_time``
or ``raw:<topic>.header.stamp`` (absolute seconds).

Segments
--------
Messages are taken in file order. Wherever the log time goes back by more than
:data:`STEP_BACK_S`, a new ``"clock-step"`` segment starts (nothing is re-sorted); segment ``k`` is
laid on the record's axis right after segment ``k - 1`` ends. Within a topic, samples whose time goes
back (after segmentation) are dropped and counted.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from .errors import MappingError
from .mapping import SignalMap, normalise_pwm, unit_factor
from .record import (
    CANONICAL_SIGNALS,
    Diagnostic,
    DiagnosticKind,
    FloatArray,
    LogFormat,
    LogRecord,
    Segment,
    Signal,
)
from .ros_profiles import Derived, profile_for

__all__ = ["STAMP_AGREE_S", "STEP_BACK_S", "TopicStream", "assemble"]

#: A backward step of the log time larger than this starts a new segment. [s]
STEP_BACK_S = 1.0
#: Header stamps further than this from the log times (median) are on another clock. [s]
STAMP_AGREE_S = 10.0
_PLAUSIBLE_UNIX_NS = 946_684_800 * 10**9  # 2000-01-01
_KINDS: set[str] = {"bad-frames", "note", "time-anomaly"}


@dataclass
class TopicStream:
    """Columns read from the messages of one topic (appended chunk by chunk)."""

    topic: str
    type_name: str
    columns: tuple[str, ...]
    seq: list[npt.NDArray[np.int64]] = field(default_factory=list)
    log_ns: list[npt.NDArray[np.int64]] = field(default_factory=list)
    stamp_ns: list[npt.NDArray[np.int64]] = field(default_factory=list)
    values: dict[str, list[FloatArray]] = field(default_factory=dict)

    def add(
        self,
        seq: npt.NDArray[np.int64],
        log_ns: npt.NDArray[np.int64],
        stamp_ns: npt.NDArray[np.int64],
        cols: dict[str, FloatArray],
    ) -> None:
        self.seq.append(seq)
        self.log_ns.append(log_ns)
        self.stamp_ns.append(stamp_ns)
        for c in self.columns:
            self.values.setdefault(c, []).append(cols[c])

    def column(self, name: str) -> FloatArray:
        """The column over all chunks (joined once, in place, so that it is never held twice)."""
        parts = self.values.get(name, [])
        if len(parts) != 1:
            parts[:] = [np.concatenate(parts) if parts else np.zeros(0)]
            self.values[name] = parts
        return parts[0]

    def joined(self, which: str) -> npt.NDArray[np.int64]:
        """``"seq"``, ``"log_ns"`` or ``"stamp_ns"`` over all chunks (joined once, in place)."""
        parts: list[npt.NDArray[np.int64]] = getattr(self, which)
        if len(parts) != 1:
            parts[:] = [_cat(parts)]
        return parts[0]

    @property
    def size(self) -> int:
        return int(sum(a.size for a in self.seq))


def _cat(parts: list[npt.NDArray[np.int64]]) -> npt.NDArray[np.int64]:
    return np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)


@dataclass
class _Clock:
    seg_of_seq: npt.NDArray[np.int64]  # sorted seq boundaries of segments
    seg_t0_ns: list[int]
    seg_offset_s: list[float]
    segments: list[Segment]
    steps: int


def _clock(streams: list[TopicStream]) -> _Clock:
    seq = _cat([s.joined("seq") for s in streams])
    log = _cat([s.joined("log_ns") for s in streams])
    order = np.argsort(seq, kind="stable")
    seq, log = seq[order], log[order]
    if seq.size == 0:
        return _Clock(np.zeros(1, dtype=np.int64), [0], [0.0], [Segment(0.0, 0.0)], 0)
    found: list[int] = []
    start = 0
    while start < seq.size - 1:  # each pass finds the next step back against its segment's maximum
        run_max = np.maximum.accumulate(log[start:])
        back = np.flatnonzero(log[start + 1 :] < run_max[:-1] - int(STEP_BACK_S * 1e9))
        if back.size == 0:
            break
        start += int(back[0]) + 1
        found.append(start)
    step = np.asarray(found, dtype=np.int64)
    bounds = np.concatenate([[0], step, [seq.size]])
    starts, t0s, offsets, segments = [], [], [], []
    t_end = 0.0
    for k in range(bounds.size - 1):
        a, b = int(bounds[k]), int(bounds[k + 1])
        t0 = int(log[a:b].min())
        span = (int(log[a:b].max()) - t0) * 1e-9
        offset = 0.0 if k == 0 else t_end
        starts.append(int(seq[a]))
        t0s.append(t0)
        offsets.append(offset)
        segments.append(Segment(offset, offset + span, "start" if k == 0 else "clock-step"))
        t_end = offset + span
    return _Clock(np.asarray(starts, dtype=np.int64), t0s, offsets, segments, int(step.size))


def _to_axis(clock: _Clock, seq: npt.NDArray[np.int64], t_ns: npt.NDArray[np.int64]) -> FloatArray:
    k = np.searchsorted(clock.seg_of_seq, seq, side="right") - 1
    t0 = np.asarray(clock.seg_t0_ns, dtype=np.int64)[k]
    off = np.asarray(clock.seg_offset_s, dtype=np.float64)[k]
    return np.asarray(off + (t_ns - t0).astype(np.float64) * 1e-9, dtype=np.float64)


class _Builder:
    def __init__(self, file: str) -> None:
        self.file = file
        self.signals: dict[str, Signal] = {}
        self.diagnostics: list[Diagnostic] = []

    def note(self, kind: str, message: str, count: int = 1, *, damage: bool = False) -> None:
        k: DiagnosticKind = kind if kind in _KINDS else "note"  # type: ignore[assignment]
        self.diagnostics.append(Diagnostic(k, message, count=count, damage=damage))

    def add(self, name: str, t: FloatArray, v: FloatArray, unit: str, source: str) -> None:
        keep = np.isfinite(v)
        if not bool(keep.all()):  # signals of one topic share one time array where they can
            t, v = t[keep], v[keep]
        if t.size == 0:
            return
        if name in self.signals:
            if name in CANONICAL_SIGNALS:
                name = f"raw:{source.lstrip('-')}"
            if name in self.signals:
                return
        self.signals[name] = Signal(name, t, np.asarray(v, dtype=np.float64), unit, source)


def _stream_time(
    b: _Builder, s: TopicStream, clock: _Clock, seq: npt.NDArray[np.int64]
) -> tuple[FloatArray, str]:
    log = s.joined("log_ns")
    stamp = s.joined("stamp_ns")
    t_log = _to_axis(clock, seq, log)
    prof = profile_for(s.type_name)
    stamped = stamp.size > 0 and bool((stamp >= 0).any())
    if not stamped:
        if prof is not None and prof.stamped:
            b.note("note", f"{s.topic}: no header stamps; the container's log time is used.")
        return t_log, "log_time"
    if bool((stamp <= 0).any()):
        n = int((stamp <= 0).sum())
        b.note(
            "time-anomaly",
            f"{s.topic}: {n} of {stamp.size} header stamps are zero or absent; the container's log "
            "time is used for the whole topic.",
            n,
        )
        return t_log, "log_time"
    lag = np.median(np.abs(stamp - log)) * 1e-9
    if lag > STAMP_AGREE_S:
        b.note(
            "time-anomaly",
            f"{s.topic}: header stamps differ from the log time by {lag:.3g} s (median), another "
            "clock; the container's log time is used.",
        )
        return t_log, "log_time"
    return _to_axis(clock, seq, stamp), "header.stamp"


def _monotonic(b: _Builder, topic: str, t: FloatArray) -> npt.NDArray[np.bool_]:
    keep = np.ones(t.size, dtype=bool)
    if t.size > 1:
        run = np.maximum.accumulate(t)
        keep[1:] = t[1:] >= run[:-1]
    dropped = int((~keep).sum())
    if dropped:
        b.note(
            "time-anomaly",
            f"{topic}: {dropped} samples whose time goes back were dropped (file order kept).",
            dropped,
            damage=True,
        )
    return keep


def _mapped(sm: SignalMap, raw: FloatArray) -> tuple[FloatArray, str]:
    if sm.pwm is not None:
        return normalise_pwm(raw, sm.pwm) * sm.scale, "1"
    factor, unit = unit_factor(sm.unit)
    return raw * factor * sm.scale, unit


def assemble(
    file: str,
    fmt: LogFormat,
    streams: list[TopicStream],
    *,
    counts: dict[str, int],
    types: dict[str, str],
    diagnostics: list[Diagnostic],
    mapping: dict[str, SignalMap],
    mapping_path: str,
) -> LogRecord:
    """Build the record from the topics' columns; raise :class:`MappingError` for a bad ``--map``."""
    b = _Builder(file)
    clock = _clock(streams)
    by_topic = {s.topic: s for s in streams}
    times: dict[str, FloatArray] = {}
    order = sorted(streams, key=lambda s: (_rank(s.type_name), -s.size))
    for s in order:
        seq = s.joined("seq")
        t, _which = _stream_time(b, s, clock, seq)
        times[s.topic] = t
    # Shift so that the earliest sample is t = 0.
    t_min = min((float(t.min()) for t in times.values() if t.size), default=0.0)
    for topic in times:
        times[topic] = times[topic] - t_min
    for canonical, sm in mapping.items():
        try:
            from .ros_profiles import split_source

            topic, path = split_source(sm.source)
        except ValueError as exc:
            raise MappingError(mapping_path or file, f"[signals.{canonical}]: {exc}.") from exc
        if topic not in by_topic and topic in counts:
            raise MappingError(
                mapping_path or file,
                f"[signals.{canonical}] names {sm.source}; this log has topic {topic} "
                f"[{types.get(topic, '?')}], but its messages cannot be decoded (see info's notes).",
            )
        if topic not in by_topic:
            known = ", ".join(sorted(counts)[:12])
            raise MappingError(
                mapping_path or file,
                f"[signals.{canonical}] names {sm.source}, but this log has no topic {topic} "
                f"(topics: {known}).",
            )
        s = by_topic[topic]
        t = times[topic]
        keep = _monotonic(b, topic, t)
        values, unit = _mapped(sm, s.column(path))
        if not np.isfinite(values).any():
            raise MappingError(
                mapping_path or file,
                f"[signals.{canonical}] names {sm.source}, but no message on {topic} has a numeric "
                f"field {path}.",
            )
        b.add(canonical, t[keep], values[keep], unit, sm.source)
    for s in order:
        prof = profile_for(s.type_name)
        t = times[s.topic]
        keep = _monotonic(b, s.topic, t) if prof is not None else np.ones(t.size, dtype=bool)
        all_kept = bool(keep.all())
        tk = t if all_kept else t[keep]
        if prof is not None:
            cols = {c: s.column(c) for c in prof.columns}
            derived, notes = prof.build(cols)
            for kind, message, count in notes:
                b.note(kind, f"{s.topic}: {message}.", count, damage=kind == "bad-frames")
            for d in derived:
                _add_derived(b, s.topic, d, tk, None if all_kept else keep)
        log_abs = s.joined("log_ns").astype(np.float64) * 1e-9
        b.add(f"raw:{s.topic}.log_time", tk, _sel(log_abs, keep, all_kept), "s", f"{s.topic}.log_time")
        stamp = s.joined("stamp_ns")
        if stamp.size and (stamp > 0).any():
            st = np.where(stamp > 0, stamp.astype(np.float64) * 1e-9, np.nan)
            b.add(
                f"raw:{s.topic}.header.stamp",
                tk,
                _sel(st, keep, all_kept),
                "s",
                f"{s.topic}.header.stamp",
            )
    if clock.steps:
        b.note(
            "time-anomaly",
            f"the log time steps back {clock.steps} time(s) in file order; the log is split into "
            f"{len(clock.segments)} segments instead of being re-sorted.",
            clock.steps,
            damage=False,  # a step the recorder's clock made (docs/readers.md), not the file's error
        )
    listing = "; ".join(
        f"{topic} [{types.get(topic, '?')}] {n}"
        + (f" -> {', '.join(_mapped_names(b, topic))}" if _mapped_names(b, topic) else "")
        for topic, n in sorted(counts.items())
    )
    b.note("note", f"topics found: {listing}.", len(counts))
    for name in ("pitch", "stick_pitch"):
        if name not in b.signals:
            b.diagnostics.append(
                Diagnostic(
                    "no-signal",
                    f"no {name} signal: no topic of a known type gives it; name one with --map "
                    "(e.g. source = '/joy.axes[1]').",
                    damage=False,
                )
            )
    duration = max((float(s.time_s[-1]) for s in b.signals.values() if s.samples), default=0.0)
    t0_ns = clock.seg_t0_ns[0] + int(t_min * 1e9)
    start_unix = t0_ns * 1e-9 if t0_ns > _PLAUSIBLE_UNIX_NS else None
    segments = tuple(
        Segment(g.start_s - t_min if k else 0.0, g.end_s - t_min, g.reason)
        for k, g in enumerate(clock.segments)
    )
    ordered = {n: b.signals[n] for n in CANONICAL_SIGNALS if n in b.signals}
    ordered.update({n: sig for n, sig in b.signals.items() if n not in ordered})
    return LogRecord(
        file=file,
        format=fmt,
        signals=ordered,
        diagnostics=tuple(diagnostics) + tuple(b.diagnostics),
        duration_s=duration,
        start_time_unix_s=start_unix,
        segments=segments,
        message_counts=dict(counts),
        time_origin_s=t0_ns * 1e-9,
        time_origin_clock="log time (the recorder's clock)",
    )


def _rank(type_name: str) -> int:
    prof = profile_for(type_name)
    return prof.rank if prof is not None else 0


def _mapped_names(b: _Builder, topic: str) -> list[str]:
    return [
        n
        for n, s in b.signals.items()
        if not n.startswith("raw:") and s.source.lstrip("-").startswith(topic + ".")
    ]


def _sel(v: FloatArray, keep: npt.NDArray[np.bool_], all_kept: bool) -> FloatArray:
    return v if all_kept else v[keep]


def _add_derived(
    b: _Builder, topic: str, d: Derived, t: FloatArray, keep: npt.NDArray[np.bool_] | None
) -> None:
    name = d.name if not d.name.startswith("raw:") else f"raw:{topic}.{d.field}"
    src_field = d.field.lstrip("-")
    sign = "-" if d.field.startswith("-") else ""
    values = d.values if keep is None else d.values[keep]
    b.add(name, t, values, d.unit, f"{sign}{topic}.{src_field}")
