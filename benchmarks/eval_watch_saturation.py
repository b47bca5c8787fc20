"""Live against offline: how soon the watcher reports a control surface at its rate limit.

    python benchmarks/eval_watch_saturation.py [--sessions 20] [--seed 2026]

For the shipped ``sample_logs/pio_flight.tlog`` and the simulated sessions of the detection
benchmark that ``benchmarks/eval_watch.py`` writes (the held-out odd indices of seed 2026; each a
tlog with ATTITUDE, RC_CHANNELS and the surface as SERVO_OUTPUT_RAW, 1 us of PWM), the same file
is analysed twice:

- offline: :func:`pio_inspect.events.find_flight_events` on the whole log with the rate-saturation
  check of the whole log (:func:`pio_inspect.identify.saturation.saturation_report`), as
  ``analyse --json`` gives its ``flight_events``;
- live: a :class:`pio_inspect.watch.WatchSession` on a replay at full speed with the flight-event
  finder, as ``pio-inspect watch`` runs it.

For each offline ``control_saturation`` stretch of the surface (``evidence.source`` "surface rate
limit") it reports the first live report overlapping it and its latency (``detected_at_s`` minus
the offline start); the live reports that overlap no offline stretch; and the reports of a
stretch already reported (a stretch reported again).
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from eval_watch import HELD_OUT_SEED, session_tlog  # noqa: E402

from parsers import read_log  # noqa: E402
from pio_inspect.events import find_flight_events  # noqa: E402
from pio_inspect.identify.saturation import saturation_report  # noqa: E402
from pio_inspect.watch import ReplayLink, WatchEvent, WatchSession  # noqa: E402
from pio_inspect.watch.flight_events import flight_event_hook  # noqa: E402

SAMPLE = ROOT / "sample_logs" / "pio_flight.tlog"


def _surface(kind: object, evidence: object) -> bool:
    source = evidence.get("source") if isinstance(evidence, dict) else None
    return kind == "control_saturation" and source == "surface rate limit"


def offline_stretches(path: Path) -> list[tuple[float, float]]:
    """The surface's control-saturation stretches of the whole log. [s]"""
    rec = read_log(path)
    cmd = rec.signals.get("elevator_cmd")
    if cmd is None:
        return []
    found = find_flight_events(rec, surface=saturation_report(cmd)).events
    return [(e.start_s, e.end_s) for e in found if _surface(e.kind, e.evidence)]


def live_reports(path: Path) -> list[tuple[float, float, float]]:
    """(detected_at_s, start_s, end_s) of each live surface-saturation report. [s]"""
    link = ReplayLink(path, speed=0)
    events: list[WatchEvent] = []
    WatchSession(link, on_event=events.append, flight_events=flight_event_hook("pitch")).run()
    link.close()
    return [
        (e.detected_at_s, float(e.data["start_s"]), float(e.data["end_s"]))  # type: ignore[arg-type]
        for e in events
        if e.event == "flight_event" and _surface(e.data.get("kind"), e.data.get("evidence"))
    ]


def compare(name: str, path: Path) -> tuple[list[float], int, int, int]:
    """Latencies [s] of the offline stretches reported live, the stretches never reported, the
    live reports outside every offline stretch, and the reports of a stretch already reported."""
    offline = offline_stretches(path)
    live = live_reports(path)
    latencies: list[float] = []
    missed = 0
    for a, b in offline:
        hits = [d for d, s, e in live if s <= b and e >= a]
        if hits:
            latencies.append(min(hits) - a)
        else:
            missed += 1
    outside = sum(1 for _, s, e in live if not any(s <= b and e >= a for a, b in offline))
    again = sum(
        1 for k, (_, s, e) in enumerate(live) if any(s <= e0 and e >= s0 for _, s0, e0 in live[:k])
    )
    shown = ", ".join(f"{x:.2f}" for x in latencies)
    print(
        f"  {name}: {len(offline)} offline stretches, latencies [{shown}] s, missed {missed}, "
        f"outside {outside}, reported again {again}",
        file=sys.stderr,
    )
    return latencies, missed, outside, again


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sessions", type=int, default=20, help="held-out sessions (odd indices)")
    ap.add_argument("--seed", type=int, default=HELD_OUT_SEED)
    args = ap.parse_args(argv)
    rows = [compare("pio_flight.tlog", SAMPLE)]
    with tempfile.TemporaryDirectory(prefix="eval-watch-sat-") as tmp:
        for index in range(1, 2 * args.sessions, 2):
            rows.append(compare(f"session {index}", session_tlog(index, args.seed, Path(tmp))))
    lat = np.array([x for r in rows for x in r[0]])
    print(
        f"{len(rows)} inputs: {lat.size + sum(r[1] for r in rows)} offline surface-saturation "
        f"stretches, {lat.size} reported live, {sum(r[1] for r in rows)} missed, "
        f"{sum(r[2] for r in rows)} live reports outside every offline stretch, "
        f"{sum(r[3] for r in rows)} reported again"
    )
    if lat.size:
        q = np.quantile(lat, [0.0, 0.1, 0.5, 0.9, 1.0])
        print(
            "latency after the offline start [s]: "
            f"min {q[0]:.2f}, 10% {q[1]:.2f}, median {q[2]:.2f}, 90% {q[3]:.2f}, max {q[4]:.2f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
