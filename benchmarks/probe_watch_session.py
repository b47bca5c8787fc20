"""One JSBSim session, live against offline, decision by decision (a reproducer for docs/watch.md).

    python benchmarks/probe_watch_session.py --set held-out --aircraft c172p --seed 22 --kind slow
    python benchmarks/probe_watch_session.py --set tuning --aircraft J3Cub --seed 0 --kind slow --window 48
    python benchmarks/probe_watch_session.py --simulated 2025/17

``--simulated SEED/INDEX`` replays a session of our own simulator instead, written as
``eval_watch.py`` writes it (``eval_watch.session_tlog``).

Prints each ``pio_onset`` / ``pio_end`` of a replay of the session's tlog (written as
``eval_watch.py --jsbsim`` writes it, from ``eval_jsbsim.py``'s cache), the watcher's summary
episodes and the episodes of the offline analysis of the whole tlog. ``--window`` sets the live
window (``LiveConfig.window_s``, 30 s by default), to see what a longer one changes.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import eval_jsbsim  # noqa: E402
import watch_jsbsim as wj  # noqa: E402

from parsers import read_log  # noqa: E402
from pio_inspect.detect import detect_in_record  # noqa: E402
from pio_inspect.watch import LiveConfig, ReplayLink, WatchEvent, WatchOptions, WatchSession  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", choices=wj.SETS, default="held-out")
    ap.add_argument("--aircraft", default="")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--simulated",
        default="",
        metavar="SEED/INDEX",
        help="a session of our simulator (eval_watch.session_tlog) instead of a JSBSim one",
    )
    ap.add_argument("--kind", default="", help="'' (plain), 'slow' or 'large sine'")
    ap.add_argument("--calm", action="store_true", help="the calm session (default: the PIO one)")
    ap.add_argument("--window", type=float, default=LiveConfig().window_s, help="live window [s]")
    args = ap.parse_args(argv)
    live = LiveConfig(window_s=args.window)
    if args.simulated:
        import eval_watch

        seed, _, index = args.simulated.partition("/")
        print(f"simulated session {seed}/{index}")
        with tempfile.TemporaryDirectory() as tmp:
            tlog = eval_watch.session_tlog(int(index), int(seed), Path(tmp))
            return _probe(tlog, live)
    todo = [
        c
        for c in wj.cases(args.set)
        if c.aircraft == args.aircraft
        and c.seed == args.seed
        and c.kind == args.kind
        and c.pio != args.calm
    ]
    if not todo or wj.missing(todo[:1]):
        print("probe_watch_session: no such session in the cache", file=sys.stderr)
        return 2
    case = todo[0]  # the first pilot of the set where there are two
    csv = eval_jsbsim.CACHE / f"{case.key}.csv"
    print(wj.session_name(case))
    with tempfile.TemporaryDirectory() as tmp:
        return _probe(wj.jsbsim_tlog(csv, Path(tmp) / "session.tlog"), live)


def _probe(tlog: Path, live: LiveConfig) -> int:
    """Replay ``tlog`` and print the decisions, the live summary and the offline episodes."""
    events: list[WatchEvent] = []
    link = ReplayLink(tlog, speed=0)
    WatchSession(link, WatchOptions(live=live), on_event=events.append).run()
    link.close()
    offline = detect_in_record(read_log(tlog)).episodes
    for e in events:
        d = e.data
        if e.event in ("pio_onset", "pio_end"):
            end = d.get("end_s")
            print(
                f"{e.event:9} at {e.detected_at_s:6.1f} s: episode {d['episode']}, "
                f"{float(d['start_s']):.2f}-{'' if end is None else f'{float(end):.2f}'} s, "  # type: ignore[arg-type]
                f"{float(d['frequency_rad_s']):.2f} rad/s, {float(d['amplitude_deg']):.2f} deg, "  # type: ignore[arg-type]
                f"rule {d.get('rule')}, confirmed {d.get('confirmed')}"
            )
        elif e.event == "summary":
            eps = d["episodes"]
            print(
                "live summary:",
                [(x["start_s"], x["end_s"], round(x["frequency_rad_s"], 2)) for x in eps],  # type: ignore[attr-defined]
                f"retracted {d.get('retracted_warnings')}",
            )
    print(
        "offline (whole tlog):",
        [(e.start_s, round(e.end_s, 2), round(e.frequency_rad_s, 2)) for e in offline],
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
