"""Live against offline: the watcher's warnings on the sample and on simulated benchmark sessions.

    python benchmarks/eval_watch.py [--sessions 60] [--write-docs]

For each input the same tlog is analysed twice: offline (:func:`pio_inspect.detect.detect_in_record`
on the whole file, the reference) and live (:class:`pio_inspect.watch.WatchSession` on a replay at
full speed, which sees each frame once, in order, as a link delivers it). Inputs:

- the shipped ``sample_logs/pio_flight.tlog`` and ``calm_flight.csv`` (replayed as a tlog);
- simulated sessions of the detection benchmark (``benchmarks/eval_detection.py``: random vehicles,
  pilots, actuators, tasks and log rates 10-250 Hz, seed 2026), the **held-out** (odd) indices
  only; nothing here was tuned on them. Each is written as a tlog (ATTITUDE and RC_CHANNELS on
  every sample, the stick quantised to 1 us of PWM as in that benchmark).

Reported: for every offline episode, whether a live episode matches it (overlap), the warning's
latency (the live onset's ``detected_at_s`` minus the offline start) in seconds and in cycles of
the episode's frequency, and the difference of the ended episode's start; live episodes without
an offline one (false warnings against the offline reference); warnings in sessions offline calls
calm. ``--write-docs`` puts the table into docs/watch.md between its ``eval-watch`` markers.

    python benchmarks/eval_watch.py --jsbsim tuning|held-out [--jobs 2] [--sweep ...] [--write-docs]

instead takes the sessions flown in JSBSim by ``benchmarks/eval_jsbsim.py`` (its tuning set of 27
or its held-out set of 102, from its cache), written as tlogs the same way, and scores the live
warnings against the flight's own truth as well (``benchmarks/watch_jsbsim.py``); ``--write-docs``
(held-out only) fills the ``eval-watch-jsbsim`` markers.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import io  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass, replace  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from eval_detection import DEG, _decimate, _run, make_session  # noqa: E402

from parsers import read_log  # noqa: E402
from parsers.writers import FlightHistory  # noqa: E402
from parsers.writers.tlog import write_tlog  # noqa: E402
from pio_inspect.detect import DetectConfig, detect_in_record  # noqa: E402
from pio_inspect.watch import (  # noqa: E402
    EarlyRule,
    LiveConfig,
    ReplayLink,
    WatchEvent,
    WatchOptions,
    WatchSession,
)
from pio_inspect.watch import live as live_module  # noqa: E402

#: Sessions the early rule is tuned on: every index of this seed (``--tune --sessions N``), plus
#: the even indices of the held-out seed (the detection benchmark's tuning half, ``--tune-even M``).
TUNING_SEED = 2025
#: Sessions reported: odd indices of this seed (the detection benchmark's held-out half).
HELD_OUT_SEED = 2026
#: The stick's sense in our simulator's sessions: positive stick raises the attitude (every
#: vehicle of ``eval_detection.make_session`` has a positive gain), so the offline reference
#: may be told where its own estimate of the sense (:func:`pio_inspect.detect.estimate_stick_sign`
#: on the whole log) is wrong.
SIMULATED_SIGN = 1.0


@dataclass(frozen=True)
class Match:
    name: str
    offline_start_s: float
    frequency_rad_s: float
    matched: bool
    latency_s: float
    start_shift_s: float
    early: bool  # the first warning came from the early rule

    @property
    def latency_cycles(self) -> float:
        return self.latency_s * self.frequency_rad_s / (2 * math.pi)


@dataclass(frozen=True)
class LiveWarning:
    """One live onset as the watcher reported it, with its end (``end_s`` inf: still open)."""

    start_s: float
    end_s: float
    detected_at_s: float
    frequency_rad_s: float
    amplitude_deg: float
    early: bool  # made by the early rule
    retracted: bool  # an early warning the offline rules did not confirm

    def overlaps(self, start_s: float, end_s: float) -> bool:
        return self.start_s <= end_s and self.end_s >= start_s


@dataclass(frozen=True)
class Compared:
    name: str
    matches: tuple[Match, ...]
    live_only: int  # confirmed live episodes matching no offline one
    split: int  # of live_only: overlapping an offline episode another live one matched
    offline_episodes: int
    live_episodes: int  # every onset, retracted ones included
    early: int  # onsets decided before the offline start (must be 0)
    retracted: int  # early warnings the offline rules did not confirm
    outside: int  # warnings (any onset, retracted included) overlapping no offline episode
    warnings: tuple[LiveWarning, ...] = ()  # every live onset, in order
    offline: tuple[tuple[float, float, float], ...] = ()  # offline (start, end [s], frequency)
    #: Where the stick's sense is known (our simulator's: +1) and the whole log's estimate took
    #: the opposite one: the live warnings (onsets, retracted included) that the offline
    #: analysis with the known sense finds an episode at (None: the estimate was right, or the
    #: sense is not known).
    wrong_sense_found: int | None = None


def _interval(on: WatchEvent, end: WatchEvent | None) -> tuple[float, float]:
    if end is None:
        return float(on.data["start_s"]), math.inf  # type: ignore[arg-type]
    return float(end.data["start_s"]), float(end.data["end_s"])  # type: ignore[arg-type]


class _Memo:
    """The window analyses of one input, kept while several early rules replay it.

    The offline detector's result on a window depends on the window's samples only, not on the
    early rule, so each rule after the first reuses it (a tuning sweep costs about one replay).
    """

    def __init__(self) -> None:
        self.results: dict[tuple[object, ...], Any] = {}

    def __call__(self, record: Any, **kw: Any) -> Any:
        axis = kw.get("axis", "pitch")
        key: tuple[object, ...] = (axis, kw.get("stick_sign"), kw.get("saturation_intervals_s"))
        for name in (axis, f"stick_{axis}"):
            sig = record.signals[name]
            key += (sig.time_s.size, float(sig.time_s[0]) if sig.time_s.size else 0.0)
            key += (float(sig.time_s[-1]) if sig.time_s.size else 0.0,)
        if key not in self.results:
            self.results[key] = detect_in_record(record, **kw)
        return self.results[key]


def compare_many(
    name: str, tlog: Path, lives: list[LiveConfig], known_sign: float | None = None
) -> list[Compared]:
    """:func:`compare` for several live settings on one input, the window analyses shared."""
    memo = _Memo()
    saved = live_module.detect_in_record
    live_module.detect_in_record = memo  # type: ignore[assignment]
    try:
        return [compare(name, tlog, live, known_sign) for live in lives]
    finally:
        live_module.detect_in_record = saved


def compare(name: str, tlog: Path, live: LiveConfig, known_sign: float | None = None) -> Compared:
    """Live against offline on one input; ``known_sign`` is the stick's true sense where it is
    known (our simulator's sessions: +1), to tell when the offline reference estimated it wrong."""
    record = read_log(tlog)
    reference = detect_in_record(record, config=live.detect)
    offline = reference.episodes
    known_episodes: tuple[tuple[float, float], ...] | None = None
    if known_sign is not None and reference.stick_sign != known_sign:
        redo = detect_in_record(record, config=live.detect, stick_sign=known_sign)
        known_episodes = tuple((e.start_s, e.end_s) for e in redo.episodes)
    link = ReplayLink(tlog, speed=0)
    events: list[WatchEvent] = []
    WatchSession(link, WatchOptions(live=live), on_event=events.append).run()
    link.close()
    onsets = [e for e in events if e.event == "pio_onset"]
    ends = {int(e.data["episode"]): e for e in events if e.event == "pio_end"}  # type: ignore[call-overload]
    retracted = {n for n, e in ends.items() if e.data.get("confirmed") is False}
    used: set[int] = set()
    matches: list[Match] = []
    early = 0
    for ep in offline:
        hit = None
        for on in onsets:
            n = int(on.data["episode"])  # type: ignore[call-overload]
            if n in used or n in retracted:
                continue
            a, b = _interval(on, ends.get(n))
            if a <= ep.end_s and b >= ep.start_s:
                hit = (n, on, a)
                break
        if hit is None:
            matches.append(Match(name, ep.start_s, ep.frequency_rad_s, False, math.nan, math.nan, False))
            continue
        n, on, a = hit
        used.add(n)
        early += on.detected_at_s < ep.start_s
        matches.append(
            Match(
                name,
                ep.start_s,
                ep.frequency_rad_s,
                True,
                on.detected_at_s - ep.start_s,
                a - ep.start_s,
                on.data.get("confirmed") is False,
            )
        )
    split = outside = 0
    for on in onsets:
        n = int(on.data["episode"])  # type: ignore[call-overload]
        a, b = _interval(on, ends.get(n))
        overlaps = any(a <= ep.end_s and b >= ep.start_s for ep in offline)
        outside += not overlaps
        if n in used or n in retracted or n not in ends:
            continue
        split += overlaps
    confirmed = len(onsets) - len(retracted)
    warnings = []
    for on in onsets:
        n = int(on.data["episode"])  # type: ignore[call-overload]
        a, b = _interval(on, ends.get(n))
        warnings.append(
            LiveWarning(
                a,
                b,
                float(on.detected_at_s),  # type: ignore[arg-type]
                float(on.data["frequency_rad_s"]),  # type: ignore[arg-type]
                float(on.data["amplitude_deg"]),  # type: ignore[arg-type]
                on.data.get("rule") == "early",
                n in retracted,
            )
        )
    wrong_sense_found = None
    if known_episodes is not None:
        wrong_sense_found = sum(any(w.overlaps(a, b) for a, b in known_episodes) for w in warnings)
    return Compared(
        name,
        tuple(matches),
        confirmed - len(used),
        split,
        len(offline),
        len(onsets),
        early,
        len(retracted),
        outside,
        tuple(warnings),
        tuple((e.start_s, e.end_s, e.frequency_rad_s) for e in offline),
        wrong_sense_found,
    )


def session_tlog(index: int, seed: int, out: Path) -> Path:
    s = make_session(index, seed)
    r = _run(s, None)
    cfg = DetectConfig()
    rng = np.random.default_rng(s.index + 7)
    pitch = np.nan_to_num(r.pitch_rad) + rng.normal(0, 0.05 * DEG, r.pitch_rad.size)
    stick = np.round(np.nan_to_num(r.pilot_out_rad) / cfg.stick_full_scale_rad * 500.0) / 500.0
    st = _decimate(r.time_s, np.clip(stick, -1, 1), s.log_rate_hz, s.cut_s)
    at = _decimate(r.time_s, pitch, s.log_rate_hz, s.cut_s)
    # the surface, normalised by its travel (the rate limit, where there is one, in travel / s)
    travel = s.config.actuator.position_limit_rad
    el = _decimate(r.time_s, np.nan_to_num(r.surface_rad) / travel, s.log_rate_hz, s.cut_s)
    path = out / f"session_{index}.tlog"
    signals = {"pitch": at.values, "stick_pitch": st.values, "elevator_cmd": el.values}
    write_tlog(path, FlightHistory(at.time_s, signals), rc_every=1)
    return path


def session_rate_limit(index: int, seed: int) -> float | None:
    """The simulated actuator's rate limit in travel per second (None: no limit). [1/s]"""
    act = make_session(index, seed).config.actuator
    return None if act.rate_limit_rad_s is None else act.rate_limit_rad_s / act.position_limit_rad


def _q(x: list[float], p: float) -> str:
    return f"{np.percentile(x, p):.2f}" if x else "-"


def table(results: list[Compared]) -> str:
    ms = [m for r in results for m in r.matches]
    hit = [m for m in ms if m.matched]
    lat_s = [m.latency_s for m in hit]
    lat_c = [m.latency_cycles for m in hit]
    shift = [m.start_shift_s for m in hit]
    calm = [r for r in results if r.offline_episodes == 0]
    out = io.StringIO()
    p = out.write
    split = sum(r.split for r in results)
    p(
        "| inputs | offline episodes | matched live | first warned by the early rule | "
        "further live episodes inside an offline one (a split) | confirmed live episodes with no "
        "offline one | early warnings retracted | warnings outside every offline episode | "
        "warnings before the offline start | calm inputs (offline) with a live warning |\n"
    )
    p("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n")
    p(
        f"| {len(results)} | {len(ms)} | {len(hit)} | {sum(m.early for m in hit)} | {split} | "
        f"{sum(r.live_only for r in results) - split} | {sum(r.retracted for r in results)} | "
        f"{sum(r.outside for r in results)} | {sum(r.early for r in results)} | "
        f"{sum(r.live_episodes > 0 for r in calm)} of {len(calm)} |\n\n"
    )
    p("| warning latency after the offline start | median | 10 % | 90 % | max |\n")
    p("| --- | --- | --- | --- | --- |\n")
    p(f"| seconds | {_q(lat_s, 50)} | {_q(lat_s, 10)} | {_q(lat_s, 90)} | {_q(lat_s, 100)} |\n")
    p(
        f"| cycles of the episode's frequency | {_q(lat_c, 50)} | {_q(lat_c, 10)} | {_q(lat_c, 90)} | {_q(lat_c, 100)} |\n"
    )
    p(
        f"| ended episode's start minus the offline start [s] | {_q(shift, 50)} | {_q(shift, 10)} | {_q(shift, 90)} | {_q(shift, 100)} |\n"
    )
    wrong = [r for r in calm if r.live_episodes > 0 and r.wrong_sense_found is not None]
    if wrong:
        p(
            f"\nOf the calm inputs with a live warning, {len(wrong)} were judged calm by an offline "
            "analysis of the whole log that took the stick's sense opposite to the simulator's "
            f"({', '.join(r.name for r in wrong)}); with the simulator's sense it finds an episode "
            f"where the live warning is in {sum(int(r.wrong_sense_found or 0) > 0 for r in wrong)} "
            "of them.\n"
        )
    return out.getvalue()


def run_sessions(indices: list[int], seed: int, live: LiveConfig, work: Path) -> list[Compared]:
    t0 = time.perf_counter()
    results: list[Compared] = []
    for k, index in enumerate(indices):
        r = compare(f"session {index}", session_tlog(index, seed, work), live, SIMULATED_SIGN)
        results.append(r)
        if r.live_only or r.outside or any(not m.matched for m in r.matches):
            print(
                f"  {r.name}: offline {r.offline_episodes}, live {r.live_episodes}, "
                f"retracted {r.retracted}, outside {r.outside}, "
                f"unmatched offline {[round(m.offline_start_s, 1) for m in r.matches if not m.matched]}",
                file=sys.stderr,
            )
        if (k + 1) % 10 == 0:
            print(f"  {k + 1} sessions ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    return results


RULE_SPEC = (
    "K,GROWTH,AMPLITUDE,LAG[,PEAK[,NOVELTY[,BASELINE_S[,OPEN_PREV[,STICK_GROWTH[,STEP[,WEAK]]]]]]]"
)


def _rule(spec: str, base: EarlyRule) -> EarlyRule:
    """:data:`RULE_SPEC` (PEAK and OPEN_PREV 1 or 0: ``at_peak``, ``open_at_least_previous``);
    the fields left out keep ``base``'s values."""
    parts = spec.split(",")
    if not 4 <= len(parts) <= 11:
        raise SystemExit(f"eval_watch: a rule is {RULE_SPEC}, got {spec!r}")
    k, g, amp, lag = parts[:4]
    return replace(
        base,
        half_cycles=int(k),
        growth_min=float(g),
        amplitude_factor=float(amp),
        lag_margin_deg=float(lag),
        at_peak=bool(int(parts[4])) if len(parts) > 4 else base.at_peak,
        novelty_factor=float(parts[5]) if len(parts) > 5 else base.novelty_factor,
        baseline_s=float(parts[6]) if len(parts) > 6 else base.baseline_s,
        open_at_least_previous=bool(int(parts[7])) if len(parts) > 7 else base.open_at_least_previous,
        stick_growth_min=float(parts[8]) if len(parts) > 8 else base.stick_growth_min,
        amplitude_factor_step=float(parts[9]) if len(parts) > 9 else base.amplitude_factor_step,
        weak_half_cycles=int(parts[10]) if len(parts) > 10 else base.weak_half_cycles,
    )


def _describe(rule: EarlyRule) -> str:
    text = (
        f"{rule.half_cycles} half-cycles, growth {rule.growth_min:g}, "
        f"amplitude x{rule.amplitude_factor:g}, lag margin {rule.lag_margin_deg:g} deg"
    )
    if rule.at_peak:
        text += ", the open half-cycle at its peak"
    if rule.novelty_factor > 0:
        text += f", novelty x{rule.novelty_factor:g} over {rule.baseline_s:g} s"
    if rule.at_peak and rule.open_at_least_previous:
        text += ", the open half-cycle read at least as the one before it"
    if rule.stick_growth_min > 0:
        text += f", stick growth x{rule.stick_growth_min:g}"
    if rule.amplitude_factor_step > 0:
        text += f", the amplitude factor {rule.amplitude_factor_step:g} less per further half-cycle"
    if rule.weak_half_cycles > 0:
        text += f", {rule.weak_half_cycles} weak half-cycle(s) bridged"
    return text


def _body(rule: EarlyRule, results: list[Compared], args: argparse.Namespace) -> str:
    samples, sessions = results[:2], results[2:]
    text = io.StringIO()
    text.write("The shipped samples:\n\n")
    for r in samples:
        for m in r.matches:
            text.write(
                f"- {r.name}: offline episode from {m.offline_start_s:.2f} s at {m.frequency_rad_s:.2f} rad/s; "
                f"warned {m.latency_s:.2f} s ({m.latency_cycles:.2f} cycles) after it"
                f"{' (early rule)' if m.early else ''}\n"
            )
        text.write(
            f"- {r.name}: {r.live_episodes} live warnings, {r.outside} outside every offline "
            f"episode, {r.retracted} retracted\n"
        )
    text.write(
        f"\nSimulated held-out sessions ({len(sessions)}, odd indices, seed {args.seed}) and the "
        f"two samples, early rule {_describe(rule)}:\n\n"
    )
    text.write(table(results))
    return text.getvalue()


def _tuning_plan(seed: int, args: argparse.Namespace) -> list[tuple[int, int]]:
    """The tuning sessions as (seed, index): every index of ``seed``, then the even ones of the
    held-out seed (never its odd ones)."""
    plan = [(seed, k) for k in range(args.sessions)]
    return plan + [(HELD_OUT_SEED, 2 * k) for k in range(args.tune_even)]


def _plan_text(seed: int, args: argparse.Namespace) -> str:
    text = f"{args.sessions} sessions (indices 0-{args.sessions - 1}) of seed {seed}"
    if args.tune_even:
        text += f" and {args.tune_even} (even indices) of seed {HELD_OUT_SEED}"
    return text


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sessions", type=int, default=60, help="benchmark sessions")
    ap.add_argument(
        "--seed", type=int, default=HELD_OUT_SEED, help=f"session seed (held out: {HELD_OUT_SEED})"
    )
    ap.add_argument(
        "--tune",
        action="store_true",
        help=f"the tuning set instead: indices 0..N-1 of seed {TUNING_SEED} and the first "
        f"--tune-even even indices of seed {HELD_OUT_SEED} (no samples, no docs)",
    )
    ap.add_argument(
        "--tune-even",
        type=int,
        default=0,
        metavar="M",
        help=f"with --tune: also the even indices 0, 2, .. 2(M-1) of seed {HELD_OUT_SEED}",
    )
    ap.add_argument("--half-cycles", type=int, default=None, help="the early rule's half-cycles")
    ap.add_argument("--growth", type=float, default=None, help="the early rule's growth_min")
    ap.add_argument("--amplitude", type=float, default=None, help="the early rule's amplitude_factor")
    ap.add_argument("--lag-margin", type=float, default=None, help="the early rule's lag_margin_deg")
    ap.add_argument(
        "--sweep",
        nargs="+",
        metavar=RULE_SPEC,
        help="several early rules at once (half-cycles, growth_min, amplitude_factor, "
        "lag_margin_deg, at_peak 0/1, novelty_factor, baseline_s, open_at_least_previous 0/1, "
        "stick_growth_min, amplitude_factor_step, weak_half_cycles), one table each",
    )
    ap.add_argument(
        "--report-rule",
        type=int,
        default=0,
        metavar="N",
        help="with --sweep on the held-out set: the rule (0-based, the one the tuning set chose) "
        "whose table --write-docs writes",
    )
    ap.add_argument(
        "--jsbsim",
        choices=("tuning", "held-out"),
        default=None,
        help="instead: the sessions flown in JSBSim (eval_jsbsim.py's tuning set of 27 or held-out "
        "set of 102, read from its cache), scored against the flight's truth; --sweep and the rule "
        "options apply; --write-docs (held-out only) fills the eval-watch-jsbsim section",
    )
    ap.add_argument("--jobs", type=int, default=1, help="processes for --jsbsim (default %(default)s)")
    ap.add_argument("--write-docs", action="store_true")
    args = ap.parse_args(argv)
    base = EarlyRule()
    rule = replace(
        base,
        half_cycles=base.half_cycles if args.half_cycles is None else args.half_cycles,
        growth_min=base.growth_min if args.growth is None else args.growth,
        amplitude_factor=base.amplitude_factor if args.amplitude is None else args.amplitude,
        lag_margin_deg=base.lag_margin_deg if args.lag_margin is None else args.lag_margin,
    )
    live = LiveConfig(early=rule)
    if args.jsbsim:
        return _main_jsbsim(args, [_rule(spec, base) for spec in args.sweep] if args.sweep else [rule])
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        if args.tune and args.sweep:
            seed = TUNING_SEED if args.seed == HELD_OUT_SEED else args.seed
            rules = [_rule(spec, base) for spec in args.sweep]
            lives = [LiveConfig(early=r) for r in rules]
            tuned: list[list[Compared]] = [[] for _ in rules]
            plan = _tuning_plan(seed, args)
            for k, (s_seed, index) in enumerate(plan):
                tlog = session_tlog(index, s_seed, work)
                name = f"session {s_seed}/{index}"
                for acc, r in zip(tuned, compare_many(name, tlog, lives, SIMULATED_SIGN), strict=True):
                    acc.append(r)
                if (k + 1) % 10 == 0:
                    print(f"  {k + 1} sessions ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
            for rule_k, acc in zip(rules, tuned, strict=True):
                sys.stdout.write(f"\ntuning set: {_plan_text(seed, args)}; {_describe(rule_k)}\n\n")
                sys.stdout.write(table(acc))
            return 0
        if args.tune:
            seed = TUNING_SEED if args.seed == HELD_OUT_SEED else args.seed
            results = []
            for s_seed, index in _tuning_plan(seed, args):
                results += run_sessions([index], s_seed, live, work)
            sys.stdout.write(f"tuning set: {_plan_text(seed, args)}; {_describe(rule)}\n\n")
            sys.stdout.write(table(results))
            return 0
        if args.sweep:
            # several candidate rules at once (the window analyses shared); only one of them, the
            # one the tuning set chose, is reported
            rules = [_rule(spec, base) for spec in args.sweep]
        else:
            rules = [rule]
        lives = [LiveConfig(early=r) for r in rules]
        per_rule: list[list[Compared]] = [[] for _ in rules]
        inputs = [
            ("pio_flight.tlog", ROOT / "sample_logs" / "pio_flight.tlog"),
            ("calm_flight.csv", ROOT / "sample_logs" / "calm_flight.csv"),
        ]
        for name, path in inputs:
            for acc, r in zip(per_rule, compare_many(name, path, lives), strict=True):
                acc.append(r)
        for k in range(args.sessions):
            index = 2 * k + 1
            tlog = session_tlog(index, args.seed, work)
            runs = compare_many(f"session {index}", tlog, lives, SIMULATED_SIGN)
            for acc, r in zip(per_rule, runs, strict=True):
                acc.append(r)
            if (k + 1) % 10 == 0:
                print(f"  {k + 1} sessions ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    bodies = [_body(r, acc, args) for r, acc in zip(rules, per_rule, strict=True)]
    for r, body in zip(rules, bodies, strict=True):
        if len(rules) > 1:
            sys.stdout.write(f"\n=== {r}\n")
        sys.stdout.write(body)
    body = bodies[args.report_rule if args.sweep else 0]
    print(f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    if args.write_docs:
        doc = ROOT / "docs" / "watch.md"
        page = doc.read_text(encoding="utf-8")
        a, b = "<!-- eval-watch -->", "<!-- /eval-watch -->"
        head, rest = page.split(a, 1)
        _, tail = rest.split(b, 1)
        doc.write_text(f"{head}{a}\n{body}{b}{tail}", encoding="utf-8")
    return 0


def _main_jsbsim(args: argparse.Namespace, rules: list[EarlyRule]) -> int:
    import eval_jsbsim
    import watch_jsbsim

    if args.write_docs and args.jsbsim != "held-out":
        print("eval_watch: --write-docs takes the held-out set only", file=sys.stderr)
        return 2
    gone = watch_jsbsim.missing(watch_jsbsim.cases(args.jsbsim))
    if gone:
        print(
            f"eval_watch: {len(gone)} {args.jsbsim} sessions are not in {eval_jsbsim.CACHE} "
            f"(first: {gone[0].key}); fly them with benchmarks/eval_jsbsim.py --set {args.jsbsim}",
            file=sys.stderr,
        )
        return 2
    t0 = time.perf_counter()
    sessions = watch_jsbsim.run(args.jsbsim, [LiveConfig(early=r) for r in rules], args.jobs)
    bodies = []
    for k, r in enumerate(rules):
        bodies.append(
            f"JSBSim {args.jsbsim} set ({len(sessions)} sessions), early rule {r.half_cycles} "
            f"half-cycles, growth {r.growth_min:g}, amplitude x{r.amplitude_factor:g}, lag margin "
            f"{r.lag_margin_deg:g} deg ({r}):\n\n{watch_jsbsim.table(sessions, k)}"
        )
        sys.stdout.write(f"\n{bodies[-1]}")
    print(f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    if args.write_docs:
        body = bodies[args.report_rule if args.sweep else 0]
        eval_jsbsim.write_section(body, "eval-watch-jsbsim", ROOT / "docs" / "watch.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
