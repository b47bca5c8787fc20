"""Put a log's signals on one uniform time grid, over the longest stretch where all are valid.

Logs sample each stream at its own rate, drop samples, repeat timestamps and carry NaN runs. The
fits need uniformly sampled, gap-free arrays: this module cleans each stream (drops non-finite
values and samples whose time does not increase), finds the longest stretch in which every
requested stream has no gap longer than ``max_gap_s``, and interpolates linearly onto a grid at the
slowest stream's rate (capped at ``max_rate_hz``). Every repair is counted in the returned notes.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from parsers import Signal, TimedText, TimeMark, timed
from parsers.record import FloatArray

__all__ = ["Grid", "GridError", "common_grid", "common_stretches", "stream_gaps"]


class GridError(ValueError):
    """The signals have no common stretch long enough to analyse (the message says why).

    ``timed`` is the message with its times as data, where it names times (the message is then
    its text on t = 0).
    """

    def __init__(self, message: str | TimedText) -> None:
        super().__init__(str(message))
        self.timed = message if isinstance(message, TimedText) else None


@dataclass(frozen=True)
class Grid:
    """Signals resampled onto one uniform grid.

    Attributes
    ----------
    time_s
        Uniform sample times. [s]
    values
        Signal name -> values on ``time_s`` (in the signal's unit).
    rate_hz
        Grid rate: the slowest requested stream's median rate, capped. [Hz]
    source_rate_hz
        Signal name -> its own median sample rate in the stretch. [Hz]
    dropped_samples
        Signal name -> samples dropped (non-finite value or time not increasing).
    """

    time_s: FloatArray
    values: dict[str, FloatArray]
    rate_hz: float
    source_rate_hz: dict[str, float]
    dropped_samples: dict[str, int]

    @property
    def dt_s(self) -> float:
        """Grid step. [s]"""
        return 1.0 / self.rate_hz

    @property
    def window_s(self) -> tuple[float, float]:
        """First and last grid time. [s]"""
        return float(self.time_s[0]), float(self.time_s[-1])


def _clean(sig: Signal, start_s: float, end_s: float) -> tuple[FloatArray, FloatArray, int]:
    t = np.asarray(sig.time_s, dtype=float)
    v = np.asarray(sig.values, dtype=float)
    keep = np.isfinite(t) & np.isfinite(v) & (t >= start_s) & (t <= end_s)
    t, v = t[keep], v[keep]
    dropped = int(np.count_nonzero(~keep & (sig.time_s >= start_s) & (sig.time_s <= end_s)))
    if t.size:
        # keep only samples whose time is later than every earlier sample's (file order kept)
        running = np.maximum.accumulate(t)
        increasing = np.ones(t.size, dtype=bool)
        increasing[1:] = t[1:] > running[:-1]
        dropped += int(np.count_nonzero(~increasing))
        t, v = t[increasing], v[increasing]
    return t, v, dropped


def stream_gaps(time_s: FloatArray, max_gap_s: float) -> list[tuple[float, float]]:
    """Gap-free stretches of one stream: ``(start, end)`` pairs split where a step exceeds ``max_gap_s``."""
    if time_s.size == 0:
        return []
    cut = np.flatnonzero(np.diff(time_s) > max_gap_s)
    starts = np.concatenate(([0], cut + 1))
    ends = np.concatenate((cut, [time_s.size - 1]))
    return [(float(time_s[a]), float(time_s[b])) for a, b in zip(starts, ends, strict=True)]


def _intersect(a: list[tuple[float, float]], b: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Overlaps of two sorted lists of disjoint stretches (one linear sweep)."""
    out = []
    i = j = 0
    while i < len(a) and j < len(b):
        s, e = max(a[i][0], b[j][0]), min(a[i][1], b[j][1])
        if e > s:
            out.append((s, e))
        if a[i][1] < b[j][1]:
            i += 1
        else:
            j += 1
    return out


def common_stretches(
    times_s: Iterable[FloatArray], max_gap_s: Iterable[float]
) -> list[tuple[float, float]]:
    """Stretches where no stream steps by more than its own ``max_gap_s``: ``(start, end)`` pairs.

    Parameters
    ----------
    times_s
        Each stream's sample times, increasing. [s]
    max_gap_s
        Each stream's longest step inside a stretch. [s]
    """
    stretches: list[tuple[float, float]] | None = None
    for t, gap in zip(times_s, max_gap_s, strict=True):
        pieces = stream_gaps(t, gap)
        stretches = pieces if stretches is None else _intersect(stretches, pieces)
    return stretches or []


def common_grid(
    signals: dict[str, Signal],
    *,
    start_s: float = -np.inf,
    end_s: float = np.inf,
    max_rate_hz: float = 200.0,
    min_duration_s: float = 5.0,
) -> Grid:
    """Resample ``signals`` onto one grid over their longest common gap-free stretch.

    Parameters
    ----------
    signals
        Name -> signal; all must be present.
    start_s, end_s
        Analysis window on the record's time axis. [s]
    max_rate_hz
        Cap on the grid rate (faster streams are interpolated down). [Hz]
    min_duration_s
        Shortest acceptable stretch. [s]

    Raises
    ------
    GridError
        No common stretch of at least ``min_duration_s`` (too short, or gaps everywhere).
    """
    cleaned: dict[str, tuple[FloatArray, FloatArray]] = {}
    dropped: dict[str, int] = {}
    for name, sig in signals.items():
        t, v, n_drop = _clean(sig, start_s, end_s)
        if t.size < 4:
            raise GridError(f"signal {name!r} has fewer than 4 valid samples in the window")
        cleaned[name] = (t, v)
        dropped[name] = n_drop
    times = [t for t, _ in cleaned.values()]
    stretches = common_stretches(times, [max(5.0 * float(np.median(np.diff(t))), 0.25) for t in times])
    if not stretches:
        raise GridError("the signals have no common time stretch without gaps")
    s, e = max(stretches, key=lambda p: p[1] - p[0])
    if e - s < min_duration_s:
        raise GridError(
            timed(
                f"the longest common stretch without gaps is {e - s:.1f} s (",
                TimeMark(s, e),
                f"); at least {min_duration_s:.0f} s are needed",
            )
        )
    rates: dict[str, float] = {}
    for name, (t, _) in cleaned.items():
        inside = t[(t >= s) & (t <= e)]
        rates[name] = float(1.0 / np.median(np.diff(inside))) if inside.size > 2 else 0.0
    rate = min(min(rates.values()), max_rate_hz)
    if rate <= 0:
        raise GridError("a signal has no usable samples in the common stretch")
    n = int(np.floor((e - s) * rate)) + 1
    time = s + np.arange(n) / rate
    values = {name: np.interp(time, t, v) for name, (t, v) in cleaned.items()}
    return Grid(time_s=time, values=values, rate_hz=rate, source_rate_hz=rates, dropped_samples=dropped)
