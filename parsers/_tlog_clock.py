"""The time axis of a tlog record: vehicle clock, reboots, receive clock.

Clocks
------
- The *vehicle clock* is ``time_boot_ms`` (ATTITUDE, RC_CHANNELS, RC_CHANNELS_RAW) and ``time_usec``
  of SERVO_OUTPUT_RAW, a 32-bit microsecond counter that wraps every 71.6 minutes (unwrapped here).
- The *receive clock* is the tlog's own 8-byte timestamp of each entry (the ground station's time).
  It is outside the frame's CRC, so corrupted bytes go undetected by the CRC: a receive time more
  than :data:`RX_OUTLIER_US` away from the median of its :data:`RX_WINDOW` neighbours in the same
  message stream is an outlier and is replaced by that median.

Segments
--------
The *master* stream is ATTITUDE (else the first of RC_CHANNELS, RC_CHANNELS_RAW, SERVO_OUTPUT_RAW
the vehicle sends). Wherever its vehicle clock goes back by more than :data:`STEP_BACK_MS`, a new
segment starts: a ``"reboot"`` when the clock restarts below :data:`REBOOT_BELOW_MS`, otherwise a
``"clock-step"``. Every frame belongs to the segment its file offset falls in.

Laying segments on the record's time axis: within a segment, time follows the vehicle clock, counted
from the segment's earliest vehicle-clock sample. Segment 0 starts at t = 0. Segment k starts at the
receive-clock time of its earliest sample (relative to segment 0's), but never before segment k-1
ends, so record time is monotonic. Messages without a vehicle timestamp (HEARTBEAT, STATUSTEXT,
PARAM_VALUE, MANUAL_CONTROL) are placed by interpolating their receive time between the master
stream's samples (clamped to its first and last sample). Within each stream, samples that go back
in time (late deliveries) are dropped and counted. Without any vehicle-clock stream the
receive clock is used throughout.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ._tlog_scan import MessageTable
from .record import FloatArray, Segment

__all__ = [
    "CLOCK_STREAMS",
    "REBOOT_BELOW_MS",
    "RX_OUTLIER_US",
    "RX_WINDOW",
    "STEP_BACK_MS",
    "Timeline",
    "boot_ms",
    "build_timeline",
    "repair_receive_clock",
]

#: Vehicle-clock streams in order of preference for the master: (message, field, to-ms factor).
CLOCK_STREAMS: tuple[tuple[str, str, float], ...] = (
    ("ATTITUDE", "time_boot_ms", 1.0),
    ("RC_CHANNELS", "time_boot_ms", 1.0),
    ("RC_CHANNELS_RAW", "time_boot_ms", 1.0),
    ("SERVO_OUTPUT_RAW", "time_usec", 1.0e-3),
)
#: A backward step of the master's vehicle clock larger than this starts a new segment. [ms]
STEP_BACK_MS = 1000.0
#: A new segment whose clock starts below this is a reboot, else a clock step. [ms]
REBOOT_BELOW_MS = 60_000.0
#: Receive times further than this from their neighbours' median are outliers. [us]
RX_OUTLIER_US = 2_000_000.0
#: Neighbourhood for the receive-clock median (frames, odd).
RX_WINDOW = 9
_WRAP_US = 2**32
#: Rows per block of the running median (bounds its temporary window matrix to ~20 MB).
_MEDIAN_BLOCK = 262_144


def running_median(x: FloatArray, size: int) -> FloatArray:
    """Median of each sample's ``size`` neighbours (odd; edges repeat the end values). [x's unit]

    The same values as ``scipy.ndimage.median_filter(x, size, mode="nearest")`` (the middle of the
    sorted window, exactly), computed with numpy in blocks, so that reading a tlog does not import
    scipy.ndimage (a fifth of a second of start-up) and memory stays bounded by the block.
    """
    half = size // 2
    padded = np.pad(x, half, mode="edge")
    windows = np.lib.stride_tricks.sliding_window_view(padded, size)
    out = np.empty_like(x)
    for a in range(0, x.size, _MEDIAN_BLOCK):
        block = np.array(windows[a : a + _MEDIAN_BLOCK])
        block.partition(half, axis=1)
        out[a : a + _MEDIAN_BLOCK] = block[:, half]
    return out


def boot_ms(
    table: MessageTable,
    field: str,
    factor: float,
    master_off: npt.NDArray[np.int64] | None = None,
    master_ms: FloatArray | None = None,
) -> FloatArray:
    """Vehicle clock of each row in milliseconds. [ms]

    A 32-bit ``time_usec`` is unwrapped against the master stream's clock at the same place in the
    file when one is given (the wrap count that brings it closest), else by counting backward jumps
    of more than half the range (which is only right without reboots).
    """
    raw = table.fields[field].astype(np.int64)
    if field == "time_usec" and raw.size:
        if master_off is not None and master_ms is not None and master_ms.size:
            near_us = np.interp(table.offset, master_off, master_ms) * 1000.0
            wraps = np.maximum(np.rint((near_us - raw) / _WRAP_US), 0.0).astype(np.int64)
        else:
            wraps = np.concatenate(([0], np.cumsum(np.diff(raw) < -(_WRAP_US // 2))))
        raw = raw + wraps * _WRAP_US
    out: FloatArray = raw.astype(np.float64) * factor
    return out


def repair_receive_clock(
    tables: dict[str, MessageTable],
) -> tuple[dict[str, FloatArray], int, int | None]:
    """Receive times per table with outliers replaced (see module docstring). [us]

    Each message stream is checked against its own neighbours (so against its own rate). Returns
    the repaired times, the number of outliers and the byte offset of the first one.
    """
    out: dict[str, FloatArray] = {}
    count = 0
    first: int | None = None
    for name, table in tables.items():
        rx = table.rx_us.astype(np.float64)
        if rx.size >= 3:
            base = rx[0]
            med = running_median(rx - base, RX_WINDOW) + base
            bad = np.abs(rx - med) > RX_OUTLIER_US
            if bad.any():
                idx = np.flatnonzero(bad)
                rx[idx] = med[idx]
                count += int(idx.size)
                off = int(table.offset[idx[0]])
                first = off if first is None else min(first, off)
        out[name] = rx
    return out, count, first


@dataclass(frozen=True)
class Timeline:
    """Maps a tlog's clocks onto the record's time axis (see module docstring).

    Attributes
    ----------
    master
        The master stream's name, or "" when only the receive clock is available.
    bounds
        File offsets where segments 1, 2, ... start.
    ref_ms
        Each segment's earliest vehicle-clock sample. [ms]
    place_s
        Where each segment starts on the record's axis. [s]
    segments
        The segments, for the record.
    rx0_us
        Receive time of t = 0. [us since 1970]
    master_rx_us, master_t_s
        The master stream's (repaired, non-decreasing) receive times and record times.
    master_off, master_ms
        The master stream's byte offsets and vehicle clock (all rows). [ms]
    """

    master: str
    bounds: npt.NDArray[np.int64]
    ref_ms: FloatArray
    place_s: FloatArray
    segments: tuple[Segment, ...]
    rx0_us: float
    master_rx_us: FloatArray
    master_t_s: FloatArray
    master_off: npt.NDArray[np.int64]
    master_ms: FloatArray

    def boot(self, table: MessageTable, field: str, factor: float) -> FloatArray:
        """Vehicle clock of a table's rows, ``time_usec`` unwrapped against the master. [ms]"""
        return boot_ms(table, field, factor, self.master_off, self.master_ms)

    def segment_of(self, offset: npt.NDArray[np.int64]) -> npt.NDArray[np.intp]:
        """Segment index of each byte offset."""
        return np.searchsorted(self.bounds, offset, side="right")

    def from_boot(self, offset: npt.NDArray[np.int64], ms: FloatArray) -> FloatArray:
        """Record time of vehicle-clock samples. [s]"""
        seg = self.segment_of(offset)
        out: FloatArray = self.place_s[seg] + (ms - self.ref_ms[seg]) * 1.0e-3
        return out

    def from_receive(self, rx_us: FloatArray) -> FloatArray:
        """Record time of receive-clock samples. [s]"""
        if self.master_rx_us.size == 0:
            out: FloatArray = (rx_us - self.rx0_us) * 1.0e-6
            return np.maximum(out, 0.0)
        res: FloatArray = np.interp(rx_us, self.master_rx_us, self.master_t_s)
        return res

    def monotonic(self, offset: npt.NDArray[np.int64], t: FloatArray) -> npt.NDArray[np.bool_]:
        """Mask of samples kept: those not earlier than any sample before them in the stream.

        Segments are laid end to end, so for vehicle-clock streams this is the same as asking it
        within each segment.
        """
        if t.size < 2:
            return np.ones(t.size, dtype=bool)
        keep: npt.NDArray[np.bool_] = t >= np.maximum.accumulate(t)
        return keep


def build_timeline(tables: dict[str, MessageTable], rx: dict[str, FloatArray]) -> Timeline:
    """Work out segments and their placement from the vehicle's tables (see module docstring)."""
    streams = [
        (name, field, f) for name, field, f in CLOCK_STREAMS if name in tables and tables[name].size > 0
    ]
    empty_i = np.zeros(0, dtype=np.int64)
    empty_f = np.zeros(0, dtype=np.float64)
    if not streams:
        all_rx = [v for v in rx.values() if v.size]
        all_off = [tables[n].offset for n, v in rx.items() if v.size]
        rx0 = 0.0
        if all_rx:
            first = int(np.argmin(np.concatenate(all_off)))
            rx0 = float(np.concatenate(all_rx)[first])
        return Timeline(
            "", empty_i, np.zeros(1), np.zeros(1), (), rx0, empty_f, empty_f, empty_i, empty_f
        )
    master, mfield, mfactor = streams[0]
    mtab = tables[master]
    mboot = boot_ms(mtab, mfield, mfactor)
    steps = np.flatnonzero(mboot[1:] < mboot[:-1] - STEP_BACK_MS) + 1
    bounds = mtab.offset[steps].astype(np.int64)
    reasons = ["start"] + [
        "reboot" if mboot[i] < REBOOT_BELOW_MS else "clock-step" for i in steps.tolist()
    ]
    nseg = len(reasons)
    ref = np.full(nseg, np.inf)
    hi = np.full(nseg, -np.inf)
    ref_rx = np.zeros(nseg)
    moff = mtab.offset.astype(np.int64)
    for name, field, factor in streams:
        table = tables[name]
        ms = boot_ms(table, field, factor, moff, mboot)
        seg = np.searchsorted(bounds, table.offset, side="right")  # non-decreasing: file order
        starts = np.flatnonzero(np.concatenate(([True], seg[1:] != seg[:-1])))
        present = seg[starts]
        lows = np.minimum.reduceat(ms, starts)
        highs = np.maximum.reduceat(ms, starts)
        run = np.cumsum(np.concatenate(([0], (seg[1:] != seg[:-1]).astype(np.int64))))
        at_low = np.flatnonzero(ms == lows[run])
        _, first_at = np.unique(run[at_low], return_index=True)
        low_rows = at_low[first_at]
        better = lows < ref[present]
        ref[present[better]] = lows[better]
        ref_rx[present[better]] = rx[name][low_rows[better]]
        hi[present] = np.maximum(hi[present], highs)
    place = np.zeros(nseg)
    segments: list[Segment] = []
    for k in range(nseg):
        if k > 0:
            end_prev = segments[-1].end_s
            place[k] = max(end_prev, (ref_rx[k] - ref_rx[0]) * 1.0e-6)
        segments.append(
            Segment(float(place[k]), float(place[k] + (hi[k] - ref[k]) * 1.0e-3), reasons[k])
        )
    timeline = Timeline(
        master, bounds, ref, place, tuple(segments), float(ref_rx[0]), empty_f, empty_f, moff, mboot
    )
    mt = timeline.from_boot(mtab.offset, mboot)
    keep = timeline.monotonic(mtab.offset, mt)
    mrx = np.maximum.accumulate(rx[master][keep])
    return Timeline(
        master, bounds, ref, place, tuple(segments), float(ref_rx[0]), mrx, mt[keep], moff, mboot
    )
