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

    python benchmarks/screen_watch_early.py --load runs.pkl --features 1.5,1,1 --coupling

``--features`` compares the coupling measures (novelty against the 15 s before the run, stick
growth, the lag, its phase lock, the attitude-to-stick ratio's spread, the frequency's spread) of
the runs a relaxed rule adds: the first run of each PIO the default warns later, against the first
run of each of the relaxed rule's false warnings. ``--coupling`` screens a grid of second ways
through (a lower amplitude factor with novelty, stick growth and a consistent frequency) added to
the default rule (docs/watch.md, "What three half-cycles can tell").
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
from pio_inspect.watch.early import (  # noqa: E402
    EarlyRule,
    baseline_amplitude_rad,
    early_runs,
    run_size,
    with_open_half_cycle,
)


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
    # the coupling measures of --features (NaN where the window holds no baseline)
    frequency_rad_s: tuple[float, ...] = ()  # its half-cycles' frequencies
    lag_deg: tuple[float, ...] = ()  # their lags of the attitude behind the stick
    phase_lock: float = math.nan  # resultant length of the lag's samples over the run, 0..1
    gain_spread: float = math.nan  # coefficient of variation of |attitude| / |stick| amplitudes
    novelty: float = math.nan  # largest attitude amplitude / the baseline's mean amplitude
    stick_novelty: float = math.nan  # largest stick peak / the baseline's mean stick amplitude


#: The weak-half-cycle tolerances recorded (``EarlyRule.weak_half_cycles``).
TOLERANCES = (0, 1)


def _coupling(
    features: Features, start_s: float, now_s: float, amplitude: float, stick: float
) -> dict[str, float]:
    """The run's coupling measures over its samples (``start_s`` .. ``now_s``) and its baseline
    (:attr:`EarlyRule.baseline_s` before it; NaN where the window does not hold it)."""
    t = features.time_s
    sel = (t >= start_s) & (t <= now_s)
    lag = np.deg2rad(features.lag_deg[sel])
    ratio = features.response_amplitude_rad[sel] / np.maximum(features.stick_amplitude_rad[sel], 1e-12)
    length = EarlyRule().baseline_s
    base = baseline_amplitude_rad(features, start_s, length)
    before = (t >= start_s - length) & (t < start_s)
    stick_base = (
        float(np.mean(features.stick_amplitude_rad[before])) if math.isfinite(base) else math.nan
    )
    return {
        "phase_lock": float(abs(np.mean(np.exp(1j * lag)))) if lag.size else math.nan,
        "gain_spread": float(np.std(ratio) / np.mean(ratio)) if ratio.size else math.nan,
        "novelty": amplitude / base if base > 0 else math.nan,
        "stick_novelty": stick / stick_base if stick_base > 0 else math.nan,
    }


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
            amplitude = hc.response_amplitude_rad[inside]
            stick = hc.stick_peak_rad[inside]
            out.append(
                Run(
                    True,
                    now_s,
                    det.start_s,
                    det.end_s,
                    tuple(float(a) for a in amplitude),
                    tuple(float(a) for a in stick),
                    run.open_last,
                    tolerance,
                    run.weak,
                    tuple(float(a) for a in hc.frequency_rad_s[inside]),
                    tuple(float(a) for a in hc.lag_deg[inside]),
                    **_coupling(
                        grown, det.start_s, now_s, float(np.max(amplitude)), float(np.max(stick))
                    ),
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


@dataclass(frozen=True)
class Coupled:
    """A second way through for a run the early rule sets aside: a lower amplitude factor with
    coupling evidence (``--coupling``): novelty, stick growth and a consistent frequency."""

    amplitude_factor: float
    novelty_min: float
    stick_growth_min: float
    frequency_spread_max: float

    def __call__(self, run: Run) -> bool:
        if not run.early or run.tolerance != 0:
            return False
        looser = EarlyRule(
            amplitude_factor=self.amplitude_factor, stick_growth_min=self.stick_growth_min
        )
        if (
            run_size(
                looser,
                np.array(run.amplitude_rad),
                np.array(run.stick_rad),
                run.open_last,
                DetectConfig(),
            )
            is None
        ):
            return False
        spread = float(np.ptp(run.frequency_rad_s) / np.median(run.frequency_rad_s))
        return bool(run.novelty >= self.novelty_min and spread <= self.frequency_spread_max)


def coupling_screen(sessions: list[Any]) -> str:
    """Every :class:`Coupled` of a grid, added to the default rule; the rules that warn no more calm
    sessions than the default, fastest first, and the fastest rule of all."""
    grid = [
        Coupled(a, n, g, f)
        for a in (1.5, 2.0, 2.5)
        for n in (0.0, 2.0, 2.5, 3.0)
        for g in (1.0, 1.2, 1.4)
        for f in (math.inf, 0.2, 0.1)
    ]
    base = _scored(sessions, EarlyRule())
    rows = [(_scored(sessions, EarlyRule(), c), c) for c in grid]
    keep = sorted((r for r in rows if r[0][5] <= base[5]), key=lambda r: (r[0][1], r[0][4]))
    fastest = min(rows, key=lambda r: (r[0][1], r[0][5]))

    def line(c: Coupled | None, sc: tuple[int, float, float, float, int, int, int]) -> str:
        what = (
            "the default alone"
            if c is None
            else (
                f"the default, or x{c.amplitude_factor:g} with novelty >= {c.novelty_min:g}, stick growth "
                f"x{c.stick_growth_min:g}, frequency spread <= {c.frequency_spread_max:g}"
            )
        )
        return f"| {what} | {sc[1]:.2f} | {sc[3]:.2f} | {sc[4]} | {sc[5]} of {sc[6]} |"

    lines = [
        f"| rule ({len(grid)} screened) | median latency [cycles] | 90 % | false warnings (clusters) | "
        "calm sessions with a warning |",
        "| --- | --- | --- | --- | --- |",
        line(None, base),
    ]
    lines += [line(c, sc) for sc, c in keep[:5]]
    fastest_line = line(fastest[1], fastest[0]).replace(" |", " (the fastest of all) |", 1)
    lines.append(fastest_line)
    return "\n".join(lines)


def passes(run: Run, rule: EarlyRule, also: Coupled | None = None) -> bool:
    """Whether ``run`` passes ``rule``'s size conditions (the watcher's own, :func:`run_size`)."""
    if not run.early:
        return True
    if also is not None and also(run):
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


def first_warnings(
    offline: list[Any], runs: list[Run], rule: EarlyRule, also: Coupled | None = None
) -> list[tuple[Any, Run | None]]:
    """Each offline episode ``(start, end, frequency)`` with the first decision of ``rule``
    (or ``also``) overlapping it (None: none)."""
    warn = sorted((r for r in runs if passes(r, rule, also)), key=lambda r: r.now_s)
    return [
        (ep, next((r for r in warn if r.start_s <= ep[1] and r.end_s >= ep[0]), None)) for ep in offline
    ]


def false_warnings(
    offline: list[Any], runs: list[Run], rule: EarlyRule, also: Coupled | None = None
) -> list[Run]:
    """The first decision of each cluster (within the merge gap) of ``rule``'s (or ``also``'s)
    decisions overlapping no offline episode."""
    outside = sorted(
        (
            r
            for r in runs
            if passes(r, rule, also) and not any(r.start_s <= b and r.end_s >= a for a, b, _ in offline)
        ),
        key=lambda r: r.start_s,
    )
    out: list[Run] = []
    last_end = -math.inf
    for r in outside:
        if r.start_s > last_end + DetectConfig().merge_gap_s:
            out.append(r)
        last_end = max(last_end, r.end_s)
    return out


def _scored(
    sessions: list[Any], rule: EarlyRule, also: Coupled | None = None
) -> tuple[int, float, float, float, int, int, int]:
    """Episodes warned; median, 10 % and 90 % latency [cycles]; false warnings (clusters); calm
    sessions warned; calm sessions."""
    lat: list[float] = []
    false = calm = calm_warned = 0
    for offline, runs in sessions:
        for (a, _, f), hit in first_warnings(offline, runs, rule, also):
            if hit is not None:
                lat.append((hit.now_s - a) * f / (2 * math.pi))
        false += len(false_warnings(offline, runs, rule, also))
        if not offline:
            calm += 1
            calm_warned += any(passes(r, rule, also) for r in runs)
    q = np.percentile(lat, [50, 10, 90]) if lat else [math.nan] * 3
    return len(lat), float(q[0]), float(q[1]), float(q[2]), false, calm_warned, calm


def score(sessions: list[Any], rule: EarlyRule) -> str:
    n, q50, q10, q90, false, calm_warned, calm = _scored(sessions, rule)
    step = f", x{rule.amplitude_factor_step:g} less per further half-cycle"
    weak = f", {rule.weak_half_cycles} weak half-cycle allowed"
    return (
        f"| x{rule.amplitude_factor:g}{step if rule.amplitude_factor_step else ''}"
        f"{weak if rule.weak_half_cycles else ''}, open read at "
        f"least the previous: {'yes' if rule.open_at_least_previous else 'no'}, "
        f"stick growth x{rule.stick_growth_min:g} | {n} | {q50:.2f} | {q10:.2f} | {q90:.2f} | "
        f"{false} | {calm_warned} of {calm} |"
    )


#: The measures of ``--features``: name, unit, and how a run gives it.
MEASURES: tuple[tuple[str, str, Any], ...] = (
    ("attitude amplitude as the rule reads it", "deg", lambda r: math.degrees(_read(r))),
    ("half-cycles", "", lambda r: len(r.amplitude_rad)),
    ("attitude growth (last / first)", "", lambda r: r.amplitude_rad[-1] / r.amplitude_rad[0]),
    (
        "stick growth (largest after the first / first)",
        "",
        lambda r: max(r.stick_rad[1:]) / r.stick_rad[0],
    ),
    ("novelty (attitude over its 15 s baseline)", "", lambda r: r.novelty),
    ("stick novelty (stick over its 15 s baseline)", "", lambda r: r.stick_novelty),
    ("lag's distance from 180 deg (mean)", "deg", lambda r: abs(float(np.mean(r.lag_deg)) - 180.0)),
    ("phase lock (resultant length of the lag)", "", lambda r: r.phase_lock),
    ("spread of the attitude-to-stick amplitude ratio (CV)", "", lambda r: r.gain_spread),
    (
        "frequency spread (range / median)",
        "",
        lambda r: float(np.ptp(r.frequency_rad_s) / np.median(r.frequency_rad_s)),
    ),
)


def _read(run: Run) -> float:
    """The run's last attitude amplitude as the default rule reads it. [rad]"""
    last = run.amplitude_rad[-1]
    return max(last, run.amplitude_rad[-2]) if run.open_last else last


def features_table(sessions: list[Any], relaxed: EarlyRule, late_cycles: float = 0.3) -> str:
    """The coupling measures of two groups of early runs that ``relaxed`` passes: the first run of
    each offline episode that the default rule warns at least ``late_cycles`` later (or not
    early), and the first run of each of ``relaxed``'s false warnings (10th, 50th, 90th
    percentiles)."""
    default = EarlyRule()
    late: list[Run] = []
    false: list[Run] = []
    for offline, runs in sessions:
        ours = dict(first_warnings(offline, runs, relaxed))
        for ep, hit in first_warnings(offline, runs, default):
            first = ours.get(ep)
            if first is None or not first.early or first.tolerance != relaxed.weak_half_cycles:
                continue
            if hit is None or (hit.now_s - first.now_s) * ep[2] / (2 * math.pi) >= late_cycles:
                late.append(first)
        false += [r for r in false_warnings(offline, runs, relaxed) if r.early]

    def q(group: list[Run], fn: Any) -> str:
        values = np.array([fn(r) for r in group], dtype=float)
        values = values[np.isfinite(values)]
        if not values.size:
            return "-"
        return " / ".join(f"{v:.2f}" for v in np.percentile(values, [10, 50, 90]))

    lines = [
        f"| measure (10 % / median / 90 %) | {len(late)} runs of PIOs the default warns later | "
        f"{len(false)} runs of false warnings |",
        "| --- | --- | --- |",
    ]
    for name, unit, fn in MEASURES:
        label = f"{name} [{unit}]" if unit else name
        lines.append(f"| {label} | {q(late, fn)} | {q(false, fn)} |")
    return "\n".join(lines)


def tuning_arguments(ap: argparse.ArgumentParser, rules: list[str], metavar: str) -> None:
    """The screens' shared options: the tuning set, the record's file, the rules to score."""
    ap.add_argument(
        "--sessions", type=int, default=80, help=f"indices 0..N-1 of seed {eval_watch.TUNING_SEED}"
    )
    ap.add_argument(
        "--tune-even", type=int, default=20, metavar="M", help="and M even indices of the held-out seed"
    )
    ap.add_argument("--save", type=Path, help="write the record (pickle)")
    ap.add_argument("--load", type=Path, help="read a record written by --save instead of replaying")
    ap.add_argument("--rules", nargs="+", default=rules, metavar=metavar)


def recorded(args: argparse.Namespace, record: Any) -> list[Any]:
    """The tuning set's records: read from ``args.load``, or each session of the plan
    (``args.sessions``, ``args.tune_even``) simulated and replayed through ``record`` (a tlog's
    path to its record), written to ``args.save`` when given."""
    if args.load:
        return list(pickle.loads(args.load.read_bytes()))
    sessions = []
    plan = eval_watch._tuning_plan(eval_watch.TUNING_SEED, args)
    with tempfile.TemporaryDirectory() as tmp:
        for k, (seed, index) in enumerate(plan):
            sessions.append(record(eval_watch.session_tlog(index, seed, Path(tmp))))
            if (k + 1) % 10 == 0:
                print(f"  {k + 1} sessions", file=sys.stderr)
    if args.save:
        args.save.write_bytes(pickle.dumps(sessions))
    return sessions


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    tuning_arguments(ap, ["2.5,0,0", "3,1,1"], "AMPLITUDE,OPEN_PREV,STICK_GROWTH[,STEP[,WEAK]]")
    ap.add_argument(
        "--features",
        metavar="AMPLITUDE,OPEN_PREV,STICK_GROWTH",
        help="also print the coupling measures of the runs this relaxed rule adds: those of PIOs "
        "the default warns later against those of its false warnings",
    )
    ap.add_argument(
        "--coupling",
        action="store_true",
        help="also screen a grid of second ways through (a lower amplitude with novelty, stick "
        "growth and a consistent frequency) added to the default rule",
    )
    args = ap.parse_args(argv)
    sessions = recorded(args, record_session)
    print(
        "| rule | offline episodes warned | median latency [cycles] | 10 % | 90 % | "
        "false warnings (clusters) | calm sessions with a warning |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for spec in args.rules:
        print(score(sessions, rule_of(spec)))
    if args.features:
        print()
        print(features_table(sessions, rule_of(args.features)))
    if args.coupling:
        print()
        print(coupling_screen(sessions))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
