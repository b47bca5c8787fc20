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
ratio to the baseline, the episodes found, and the resident memory: after the imports, after the
baseline, at every tenth of the stream and the process's peak. The stream is written in a child
process (writing it holds the whole hour in memory, about 300 MB, which would otherwise be this
process's peak and say nothing about the watcher).
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import resource  # noqa: E402
import subprocess  # noqa: E402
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
from pio_inspect.detect import features as detect_features  # noqa: E402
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


def resident_mb() -> tuple[float, float]:
    """The process's resident memory now and at its peak (Linux; else the peak twice). [MB]"""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    now = peak
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith(("VmRSS:", "VmHWM:")):
                    mb = int(line.split()[1]) / 1024
                    now, peak = (mb, peak) if line.startswith("VmRSS") else (now, mb)
    except OSError:
        pass
    return now, peak


def baseline(path: Path) -> tuple[float, int]:
    mav = dialect().MAVLink(None)
    mav.robust_parsing = True
    frames = 0
    t0 = time.process_time()
    for _, frame in tlog_entries(path):
        msgs = mav.parse_buffer(frame)
        frames += len(msgs) if msgs else 0
    return time.process_time() - t0, frames


def watch(path: Path, hours: float) -> tuple[float, float, WatchEvent, list[float]]:
    """The watcher's CPU and wall time [s], its summary, and the resident memory [MB] at every
    tenth of the stream."""
    link = ReplayLink(path, speed=0)
    rss: list[float] = []
    every_s = hours * 360.0

    def sample() -> None:  # a view's refresh hook: the memory at every tenth of the stream
        if session.stream.last_time_s >= (len(rss) + 1) * every_s:
            rss.append(resident_mb()[0])

    session = WatchSession(
        link, flight_events=flight_event_hook("pitch"), on_tick=sample
    )  # as the command runs it
    w0, c0 = time.perf_counter(), time.process_time()
    summary = session.run()
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    link.close()
    return cpu, wall, summary, rss


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--generate-only", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.generate_only:
        generate(args.hours)
        return 0
    # written by a child process: see the module docstring
    cmd = [sys.executable, __file__, "--hours", str(args.hours), "--generate-only"]
    subprocess.run(cmd, check=True)
    path = generate(args.hours)
    size_mb = path.stat().st_size / 1e6
    print(f"stream: {path.name}, {size_mb:.0f} MB")
    imports_mb = resident_mb()[0]
    base_cpu, frames = baseline(path)
    base_mb = resident_mb()[0]
    print(f"pymavlink parse_buffer only:     {base_cpu:7.1f} s CPU  ({frames} frames)")
    cpu, wall, summary, rss = watch(path, args.hours)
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
    print(
        f"resident memory: {imports_mb:.0f} MB after the imports, {base_mb:.0f} MB after the baseline; "
        "the watcher at each tenth of the stream: " + ", ".join(f"{m:.0f}" for m in rss) + " MB"
    )
    print(f"peak resident memory of this process: {resident_mb()[1]:.0f} MB")
    fast = detect_features._sosfilt_core is not None
    print(
        "band-pass core: "
        + ("scipy's compiled sosfilt (fast path)" if fast else "public scipy sosfilt (fallback, slower)")
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
