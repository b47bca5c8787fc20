"""Where the analysis may lay a uniform grid: never across a clock step, never wider than the data.

Every stage resamples the log onto a uniform grid, whose size is the time span times the grid's
rate. A clock that jumps forward and stays there (a GPS time fix, a reset recorder, a damaged
timestamp that the reader cannot tell from a real one) or timestamps scattered at random would make
that span, not the samples, set the memory: a 2-minute log jumped by 1e6 s asks for 50 M points.

:func:`continuous_window` narrows the analysis window to the longest stretch in which none of the
axis's signals (stick, attitude, rate, target, surface) steps by more than :data:`CLOCK_STEP_S` (a note says so, with
the step and the stretch), and :func:`check_grid_span` refuses, with one line, a stretch whose grid
would hold more than :data:`GRID_POINTS_PER_SAMPLE` points per logged sample (above a floor of
:data:`GRID_FLOOR_POINTS`): memory stays bounded by the samples. Pure functions: nothing here
reads files or prints.
"""

from __future__ import annotations

import numpy as np

from parsers import Diagnostic, LogRecord, TimeMark, timed
from parsers.record import FloatArray

from .errors import AnalysisError
from .identify.grid import common_stretches

__all__ = [
    "CLOCK_STEP_S",
    "GRID_FLOOR_POINTS",
    "GRID_POINTS_PER_SAMPLE",
    "check_grid_span",
    "continuous_window",
]

#: A step between two samples of the stick or the attitude longer than this is a clock step (or a
#: recording gap): no stage resamples across it. Link dropouts in real logs last seconds. [s]
CLOCK_STEP_S = 60.0
#: A grid may hold this many points per logged sample (a 0.25 Hz telemetry stream on a 50 Hz grid
#: needs 200) ...
GRID_POINTS_PER_SAMPLE = 200
#: ... or this many whatever the samples (5.5 hours at 50 Hz).
GRID_FLOOR_POINTS = 1_000_000


def _times(record: LogRecord, names: tuple[str, ...], window_s: tuple[float, float]) -> list[FloatArray]:
    out = []
    for name in names:
        sig = record.signals.get(name)
        if sig is None:
            continue
        t = np.asarray(sig.time_s, dtype=float)
        keep = np.isfinite(t) & np.isfinite(sig.values) & (t >= window_s[0]) & (t <= window_s[1])
        out.append(np.sort(t[keep]))
    return out


def continuous_window(
    record: LogRecord, names: tuple[str, ...], window_s: tuple[float, float]
) -> tuple[tuple[float, float], Diagnostic | None]:
    """The longest stretch of ``window_s`` free of clock steps in the named signals.

    Parameters
    ----------
    record
        The log.
    names
        The signals whose steps count (the axis's signals); absent ones are ignored.
    window_s
        The requested analysis window. [s]

    Returns
    -------
    (window, note)
        ``window_s`` itself and None where no named signal steps by more than
        :data:`CLOCK_STEP_S` inside it; else the longest stretch where none does (an empty window
        ``(a, a)`` when no two samples are that close) and a note naming the largest step, how
        many there are and the stretch kept.
    """
    present = [n for n in names if n in record.signals]
    times = _times(record, tuple(present), window_s)
    steps = [np.diff(t) for t in times]
    counts = [int(np.count_nonzero(d > CLOCK_STEP_S)) for d in steps]
    if not any(counts):
        return window_s, None
    k = max(range(len(steps)), key=lambda j: float(np.max(steps[j])) if steps[j].size else 0.0)
    i = int(np.argmax(steps[k]))
    largest, at = float(steps[k][i]), float(times[k][i])
    times = [t for t in times if t.size]
    pieces = common_stretches(times, [CLOCK_STEP_S] * len(times))
    if pieces:
        start, end = max(pieces, key=lambda p: p[1] - p[0])
        kept = timed("the analysis covers the longest continuous stretch, ", TimeMark(start, end))
    else:
        start = end = window_s[0]
        kept = timed("no stretch is continuous, so nothing is analysed")
    count = max(counts)
    more = f", {count} steps over {CLOCK_STEP_S:.0f} s" if count > 1 else ""
    note = Diagnostic(
        kind="time-anomaly",
        timed=timed(
            f"the log's clock jumps by {largest:.6g} s at ",
            TimeMark(at),
            f" ({present[k]}{more}): no stage resamples across a step over {CLOCK_STEP_S:.0f} s; ",
            kept,
            " (--start/--end picks another).",
        ),
        count=count,
        damage=False,
    )
    return (start, end), note


def check_grid_span(
    record: LogRecord, names: tuple[str, ...], window_s: tuple[float, float], rate_hz: float
) -> None:
    """Refuse a window whose uniform grid the samples cannot justify.

    Parameters
    ----------
    record
        The log.
    names
        The signals the grid carries (the axis's stick and attitude); absent or empty ones are
        ignored.
    window_s
        The analysis window (after :func:`continuous_window`). [s]
    rate_hz
        The fastest grid a stage lays over the window. [Hz]

    Raises
    ------
    AnalysisError
        When the grid would hold more than ``GRID_POINTS_PER_SAMPLE`` points per sample of the
        sparsest named signal and more than ``GRID_FLOOR_POINTS`` in all.
    """
    times = [t for t in _times(record, names, window_s) if t.size]
    if not times:
        return
    samples = min(t.size for t in times)
    points = max(window_s[1] - window_s[0], 0.0) * rate_hz
    if points <= max(GRID_POINTS_PER_SAMPLE * samples, GRID_FLOOR_POINTS):
        return
    raise AnalysisError(
        timed(
            f"{record.file}: {samples} samples spread over {window_s[1] - window_s[0]:.6g} s (",
            TimeMark(*window_s),
            f") would need a grid of {points:.3g} points at {rate_hz:g} Hz, more than "
            f"{GRID_POINTS_PER_SAMPLE} per sample: the log's clock looks damaged; pick a stretch "
            "with --start/--end. Nothing was analysed.",
        )
    )
