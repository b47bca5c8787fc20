"""The live watcher's hold on a grid of slow PIOs with a faster onset: live episodes against the
offline analysis of the same frames.

Each session: a 3 deg PIO at 1.8 rad/s from 40 s (the stick leading the attitude by 120 deg)
slows to ``SLOW`` rad/s over 44-60 s, dips to ``DIP`` deg (60-90 s), grows to 4 deg over 90-96 s
and goes on to 130 s; calm to 170 s. The offline analysis calls it one episode (a deep dip: two);
live, the hold must keep the faster onset's episode open while the oscillation slows, so that
the live list equals the offline one. A row is ``OK`` when the counts are equal and every live
episode starts no earlier than its offline one (to a sample of the data kept); an episode still
open when the stream ends is measured on the 120 s kept, so at 0.55 rad/s its start can lie
before the offline one (``early start``).

Usage: ``python3 benchmarks/sweep_watch_hold.py`` (about 5 minutes of CPU; nothing is tuned on it).
"""

from __future__ import annotations

import argparse
import itertools
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from test_watch_live import _shaped_history  # noqa: E402

from parsers import read_log  # noqa: E402
from parsers.writers.tlog import write_tlog  # noqa: E402
from pio_inspect.detect import detect_in_record  # noqa: E402
from pio_inspect.watch import ReplayLink, WatchEvent, WatchOptions, WatchSession  # noqa: E402

DIPS_DEG = (1.2, 1.4, 1.6, 1.8, 2.0, 2.4)
SLOW_RAD_S = (0.55, 0.6, 0.7, 0.8)


def _row(dip_deg: float, slow_rad_s: float, path: Path) -> str:
    history = _shaped_history(
        freq_rad_s=((44.0, 1.8), (48.0, 1.6), (52.0, 1.25), (56.0, 0.9), (60.0, slow_rad_s)),
        amplitude_deg=(
            (40.0, 0.0),
            (48.0, 3.0),
            (56.0, 3.0),
            (60.0, dip_deg),
            (90.0, dip_deg),
            (96.0, 4.0),
            (130.0, 4.0),
            (130.02, 0.0),
        ),
        end_s=170.0,
    )
    write_tlog(path, history, rc_every=1)
    offline = detect_in_record(read_log(path)).episodes
    link = ReplayLink(path, speed=0)
    events: list[WatchEvent] = []
    WatchSession(link, WatchOptions(), on_event=events.append).run()
    link.close()
    live = events[-1].data["episodes"]
    assert isinstance(live, list)
    retracted = events[-1].data["retracted_warnings"]
    assert isinstance(retracted, list)
    verdict = "OK"
    if len(live) != len(offline):
        verdict = "count differs"
    elif any(ep["start_s"] < off.start_s - 0.03 for ep, off in zip(live, offline, strict=True)):
        verdict = "early start"
    return (
        f"| {dip_deg:.1f} | {slow_rad_s:.2f} | {len(offline)} | {len(live)} | {len(retracted)} "
        f"| {verdict} |"
    )


def main(argv: list[str] | None = None) -> int:
    argparse.ArgumentParser(description=__doc__.split("\n\n")[0]).parse_args(argv)
    rows = ["| dip [deg] | slow [rad/s] | offline | live | retracted | verdict |", "| --- " * 6 + "|"]
    with tempfile.TemporaryDirectory() as tmp:
        for dip, slow in itertools.product(DIPS_DEG, SLOW_RAD_S):
            rows.append(_row(dip, slow, Path(tmp) / "s.tlog"))
            print(rows[-1], flush=True)
    counts = sum("count differs" in r for r in rows)
    print(f"\n{len(rows) - 2} sessions, {counts} with a live count other than offline")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
