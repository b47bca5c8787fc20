"""Screening of early-warning rules on the tuning set: one replay, every rule scored on its record.

    python benchmarks/screen_watch_early.py --sessions 80 --tune-even 20 --save runs.pkl
    python benchmarks/screen_watch_early.py --load runs.pkl --rules 3,1,1,0,0 3,1,1,0.25,1

Each session of the tuning set of ``eval_watch.py --tune`` (seed 2025 indices 0..N-1 and the even
indices of seed 2026; never the held-out odd ones) is replayed once through the watcher with its
default settings, and every window's early runs are recorded before the early rule's own size
conditions (:func:`pio_inspect.watch.early.early_runs`, the watcher's own, once with no weak
half-cycle allowed and once with one): three or more consistent qualifying half-cycles (the
half-cycle detector's tests), the open one counted at its peak, current, with two closed ones,
through the offline episode screens; and every window's offline-rule episodes. A rule
``AMPLITUDE,OPEN_PREV,STICK_GROWTH[,STEP[,WEAK]]`` (``amplitude_factor``,
``open_at_least_previous``, ``stick_growth_min``, ``amplitude_factor_step`` and
``weak_half_cycles``, the last two 0 when left out; the attitude growth is 1, as the default's)
is then scored on that record: an offline episode's latency is the first decision (an early run
passing the rule, or an offline-rule episode) overlapping it; a false warning is a cluster
(within the merge gap) of passing decisions overlapping no offline episode. This ignores the
tracking's memory (a run overlapping an episode already reported is not a new onset), so it
screens rules; ``eval_watch.py --tune --sweep`` measures one. On an earlier default it gave
2.11 cycles and 3 of 54 calm sessions, against 2.12 and 3 of 54 measured.
"""

from __future__ import annotations

import argparse
import math
import pickle
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import eval_watch  # noqa: E402

from parsers import read_log  # noqa: E402
from pio_inspect.detect import DetectConfig, Features, build_episodes, detect_in_record  # noqa: E402
from pio_inspect.watch import LiveConfig, ReplayLink, WatchOptions, WatchSession  # noqa: E402
from pio_inspect.watch import live as live_module  # noqa: E402
from pio_inspect.watch.early import EarlyRule, early_runs, run_size, with_open_half_cycle  # noqa: E402


@dataclass(frozen=True)
class Run:
    """One window's decision candidate: an early run (``early``) or an offline-rule episode."""

    early: bool
    now_s: float
    start_s: float
    end_s: float
    amplitude_rad: tuple[float, ...] = ()  # the run's half-cycles' attitude amplitudes
    stick_rad: tuple[float, ...] = ()  # their stick peaks
    open_last: bool = False  # the last one is the open half-cycle
    tolerance: int = 0  # found with this many weak half-cycles allowed (EarlyRule.weak_half_cycles)
    weak: int = 0  # how many of its half-cycles fail the half-cycle tests


#: The weak-half-cycle tolerances recorded (``EarlyRule.weak_half_cycles``).
TOLERANCES = (0, 1)


def _runs(features: Features, config: DetectConfig, now_s: float) -> list[Run]:
    closed = features.half_cycles.count
    grown = with_open_half_cycle(features, config)
    hc = grown.half_cycles
    out = []
    for tolerance in TOLERANCES:
        rule = EarlyRule(weak_half_cycles=tolerance)
        for run in early_runs(grown, config, rule, closed, now_s):
            det, inside = run.detection, run.inside
            if not build_episodes([det], grown, config).episodes:
                continue
            out.append(
                Run(
                    True,
                    now_s,
                    det.start_s,
                    det.end_s,
                    tuple(float(a) for a in hc.response_amplitude_rad[inside]),
                    tuple(float(a) for a in hc.stick_peak_rad[inside]),
                    run.open_last,
                    tolerance,
                    run.weak,
                )
            )
    return out


def record_session(tlog: Path) -> tuple[list[tuple[float, float]], list[Run]]:
    """The offline episodes of ``tlog`` and every window's candidates of a default replay."""
    runs: list[Run] = []
    early, track = live_module.early_episodes, live_module.LiveDetector._track

    def spy_early(
        features: Features, config: DetectConfig, rule: EarlyRule, now_s: float, known_s: Any = ()
    ) -> Any:
        runs.extend(_runs(features, config, now_s))
        return early(features, config, rule, now_s, known_s)

    def spy_track(self: Any, now: float, window_start: float, found: Any) -> Any:
        runs.extend(Run(False, now, e.start_s, e.end_s) for e in found)
        return track(self, now, window_start, found)

    live_module.early_episodes = spy_early  # type: ignore[assignment]
    live_module.LiveDetector._track = spy_track  # type: ignore[method-assign]
    try:
        link = ReplayLink(tlog, speed=0)
        WatchSession(link, WatchOptions(live=LiveConfig()), on_event=lambda e: None).run()
        link.close()
    finally:
        live_module.early_episodes = early
        live_module.LiveDetector._track = track  # type: ignore[method-assign]
    offline = detect_in_record(read_log(tlog)).episodes
    return [(e.start_s, e.end_s, e.frequency_rad_s) for e in offline], runs  # type: ignore[misc]


def passes(run: Run, rule: EarlyRule) -> bool:
    """Whether ``run`` passes ``rule``'s size conditions (the watcher's own, :func:`run_size`)."""
    if not run.early:
        return True
    if run.tolerance != rule.weak_half_cycles:
        return False
    amplitude, stick = np.array(run.amplitude_rad), np.array(run.stick_rad)
    return run_size(rule, amplitude, stick, run.open_last, DetectConfig(), run.weak) is not None


def rule_of(spec: str) -> EarlyRule:
    """The rule of ``AMPLITUDE,OPEN_PREV,STICK_GROWTH[,STEP[,WEAK]]`` (STEP:
    ``amplitude_factor_step``, WEAK: ``weak_half_cycles``, one of :data:`TOLERANCES`)."""
    parts = spec.split(",")
    if not 3 <= len(parts) <= 5:
        raise SystemExit(
            f"screen_watch_early: a rule is AMPLITUDE,OPEN_PREV,STICK_GROWTH[,STEP[,WEAK]], got {spec!r}"
        )
    return EarlyRule(
        amplitude_factor=float(parts[0]),
        open_at_least_previous=bool(int(parts[1])),
        stick_growth_min=float(parts[2]),
        amplitude_factor_step=float(parts[3]) if len(parts) > 3 else 0.0,
        weak_half_cycles=int(parts[4]) if len(parts) > 4 else 0,
    )


def score(sessions: list[Any], rule: EarlyRule) -> str:
    lat: list[float] = []
    false = calm = calm_warned = 0
    for offline, runs in sessions:
        warn = sorted((r for r in runs if passes(r, rule)), key=lambda r: r.now_s)
        for a, b, f in offline:
            hit = next((r for r in warn if r.start_s <= b and r.end_s >= a), None)
            if hit is not None:
                lat.append((hit.now_s - a) * f / (2 * math.pi))
        outside = sorted(
            (r for r in warn if not any(r.start_s <= b and r.end_s >= a for a, b, _ in offline)),
            key=lambda r: r.start_s,
        )
        last_end = -math.inf
        for r in outside:
            false += r.start_s > last_end + DetectConfig().merge_gap_s
            last_end = max(last_end, r.end_s)
        if not offline:
            calm += 1
            calm_warned += bool(warn)
    q = np.percentile(lat, [50, 10, 90]) if lat else [math.nan] * 3
    step = f", x{rule.amplitude_factor_step:g} less per further half-cycle"
    weak = f", {rule.weak_half_cycles} weak half-cycle allowed"
    return (
        f"| x{rule.amplitude_factor:g}{step if rule.amplitude_factor_step else ''}"
        f"{weak if rule.weak_half_cycles else ''}, open read at "
        f"least the previous: {'yes' if rule.open_at_least_previous else 'no'}, "
        f"stick growth x{rule.stick_growth_min:g} | {len(lat)} | {q[0]:.2f} | {q[1]:.2f} | {q[2]:.2f} | "
        f"{false} | {calm_warned} of {calm} |"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--sessions", type=int, default=80, help=f"indices 0..N-1 of seed {eval_watch.TUNING_SEED}"
    )
    ap.add_argument(
        "--tune-even", type=int, default=20, metavar="M", help="and M even indices of the held-out seed"
    )
    ap.add_argument("--save", type=Path, help="write the record (pickle)")
    ap.add_argument("--load", type=Path, help="read a record written by --save instead of replaying")
    ap.add_argument(
        "--rules",
        nargs="+",
        default=["2.5,0,0", "3,1,1"],
        metavar="AMPLITUDE,OPEN_PREV,STICK_GROWTH[,STEP[,WEAK]]",
    )
    args = ap.parse_args(argv)
    if args.load:
        sessions = pickle.loads(args.load.read_bytes())
    else:
        sessions = []
        plan = eval_watch._tuning_plan(eval_watch.TUNING_SEED, args)
        with tempfile.TemporaryDirectory() as tmp:
            for k, (seed, index) in enumerate(plan):
                sessions.append(record_session(eval_watch.session_tlog(index, seed, Path(tmp))))
                if (k + 1) % 10 == 0:
                    print(f"  {k + 1} sessions", file=sys.stderr)
        if args.save:
            args.save.write_bytes(pickle.dumps(sessions))
    print(
        "| rule | offline episodes warned | median latency [cycles] | 10 % | 90 % | "
        "false warnings (clusters) | calm sessions with a warning |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for spec in args.rules:
        print(score(sessions, rule_of(spec)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
