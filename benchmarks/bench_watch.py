"""Benchmark: ``pio-inspect watch`` on a 1-hour 50 Hz ATTITUDE + RC_CHANNELS stream, as fast as it goes.

    python benchmarks/bench_watch.py [--hours 1]

Generates (once, cached under benchmarks/out/) a tlog of ``--hours`` of flight written with
pymavlink's encoders by :func:`parsers.writers.tlog.write_tlog`: ATTITUDE and RC_CHANNELS at 50 Hz
(``rc_every=1``), SERVO_OUTPUT_RAW alongside, HEARTBEAT at 1 Hz and a ground station's. The flight
is the shipped sample PIO session (120 s: calm, a rate-limited PIO at 2.7 rad/s from about 50 to
90 s, calm again) repeated end to end, so the watcher spends a third of the hour inside a PIO, the
expensive case (every window is analysed and every episode ends in a final measurement).

Then, in one process and on one core (BLAS limited to one thread), it times on the CPU clock

1. the baseline: pymavlink's own parser (``MAVLink.parse_buffer``) over the same frames, doing
   nothing else,
2. the watcher: a :class:`pio_inspect.watch.WatchSession` on a replay at speed 0 (framing,
   checksums, decoding, the stream clock, the detector on its sliding window, the decisions, the
   flight-event finder once a second, as ``pio-inspect watch`` runs it),

and prints the stream time over the watcher's CPU time (the real-time factor; target >= 50x), the
ratio to the baseline, the episodes found, and the peak resident memory.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import resource  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from parsers import read_log  # noqa: E402
from parsers._mavlink_dialect import dialect  # noqa: E402
from parsers.writers import FlightHistory  # noqa: E402
from parsers.writers.tlog import write_tlog  # noqa: E402
from pio_inspect.watch import ReplayLink, WatchEvent, WatchSession, tlog_entries  # noqa: E402
from pio_inspect.watch.flight_events import flight_event_hook  # noqa: E402

OUT = ROOT / "benchmarks" / "out"
SAMPLE = ROOT / "sample_logs" / "pio_flight.csv"


def generate(hours: float) -> Path:
    path = OUT / f"watch_{hours:g}h.tlog"
    if path.is_file():
        return path
    OUT.mkdir(parents=True, exist_ok=True)
    rec = read_log(SAMPLE)
    t = rec.signals["pitch"].time_s
    one = {
        n: np.interp(t, rec.signals[n].time_s, rec.signals[n].values)
        for n in ("pitch", "pitch_rate", "stick_pitch", "elevator_cmd")
        if n in rec.signals
    }
    period = float(t[-1] - t[0]) + 0.02
    copies = max(1, round(hours * 3600.0 / period))
    base = t - t[0]
    grid = np.concatenate([base + k * period for k in range(copies)])
    sig = {n: np.tile(v, copies) for n, v in one.items()}
    tmp = path.with_suffix(".part")
    write_tlog(tmp, FlightHistory(grid, sig), rc_every=1)
    tmp.rename(path)
    return path


def baseline(path: Path) -> tuple[float, int]:
    mav = dialect().MAVLink(None)
    mav.robust_parsing = True
    frames = 0
    t0 = time.process_time()
    for _, frame in tlog_entries(path):
        msgs = mav.parse_buffer(frame)
        frames += len(msgs) if msgs else 0
    return time.process_time() - t0, frames


def watch(path: Path) -> tuple[float, float, WatchEvent]:
    link = ReplayLink(path, speed=0)
    session = WatchSession(link, flight_events=flight_event_hook("pitch"))  # as the command runs it
    w0, c0 = time.perf_counter(), time.process_time()
    summary = session.run()
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    link.close()
    return cpu, wall, summary


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=1.0)
    args = ap.parse_args()
    path = generate(args.hours)
    size_mb = path.stat().st_size / 1e6
    print(f"stream: {path.name}, {size_mb:.0f} MB")
    base_cpu, frames = baseline(path)
    print(f"pymavlink parse_buffer only:     {base_cpu:7.1f} s CPU  ({frames} frames)")
    cpu, wall, summary = watch(path)
    d = summary.to_dict()
    stream_s = float(d["duration_s"])  # type: ignore[arg-type]
    print(f"pio-inspect watch (everything):  {cpu:7.1f} s CPU  ({wall:.1f} s wall)")
    print(
        f"stream time {stream_s:.0f} s, {d['analyses']} window analyses, {len(d['episodes'])} episodes"
    )  # type: ignore[arg-type]
    print(
        f"real-time factor: {stream_s / cpu:.0f}x on the CPU clock ({stream_s / wall:.0f}x wall); target >= 50x"
    )
    print(f"watcher / pymavlink-parse-only CPU: {cpu / base_cpu:.2f}")
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak resident memory: {rss_mb:.0f} MB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
