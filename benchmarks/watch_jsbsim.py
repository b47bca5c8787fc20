"""The live watcher on sessions flown in JSBSim: the input set ``eval_watch.py --jsbsim SET``.

    python benchmarks/eval_watch.py --jsbsim tuning|held-out [--jobs 2] [--sweep ...] [--write-docs]

The sessions are those of ``benchmarks/eval_jsbsim.py`` (its ``tuning`` set of 27 and its
``held-out`` set of 102, fixed before they were flown), read from its cache
(``benchmarks/.cache/jsbsim``, filled by ``eval_jsbsim.py``; nothing is flown here). Each session's
CSV is written as a tlog the way ``eval_watch.session_tlog`` writes a simulated one (ATTITUDE,
RC_CHANNELS and the surface command as SERVO_OUTPUT_RAW on every sample, the stick quantised to
1 us of PWM; a tlog carries no attitude target), then analysed offline on the whole file and live
from a replay (``eval_watch.compare``).

Truth is the flight's, labelled by ``eval_jsbsim.label`` (PIO / calm / marginal; marginal sessions
are left out of the rates). A PIO session is warned of live when a live episode that was not
retracted overlaps its scoring window (40-95 s, 40-120 s for the slow PIOs); a calm session is
warned when any live onset was made in it, retracted ones included. The **truth onset** is where
the pilot's gain starts to rise (the truth file's ``kp_schedule``: 40 s); the latency after it is
the time the oscillation took to build up plus the time the watcher took to see it, so it is the
delay an instructor would see from the cause, not the detector's delay (that is the latency after
the offline start).
"""

from __future__ import annotations

import io
import math
import sys
import tempfile
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import eval_jsbsim as jsb  # noqa: E402
from eval_watch import Compared, compare_many  # noqa: E402

from parsers import read_log  # noqa: E402
from parsers.writers import FlightHistory  # noqa: E402
from parsers.writers.tlog import write_tlog  # noqa: E402
from pio_inspect.watch import LiveConfig  # noqa: E402

SETS = ("tuning", "held-out")
#: An ended live episode starting more than this before the offline start is listed. [s]
EARLIER_S = 0.1


@dataclass(frozen=True)
class JsbSession:
    """One flown session, its truth and its live-against-offline comparison for each rule.

    Attributes
    ----------
    name
        Aircraft, pilot, rate limit, seed and kind.
    label
        ``pio``, ``calm`` or ``marginal`` (``eval_jsbsim.label``, from the flight).
    window_s
        The PIO scoring window. [s]
    truth_onset_s
        Where the pilot's gain starts to rise (NaN: a calm session). [s]
    truth_frequency_rad_s
        The truth's oscillation frequency (high-gain window, or the whole calm session). [rad/s]
    truth_amplitude_deg
        The truth's oscillation amplitude (as the frequency). [deg]
    results
        One comparison per live setting, in the order given.
    """

    name: str
    label: str
    window_s: tuple[float, float]
    truth_onset_s: float
    truth_frequency_rad_s: float
    truth_amplitude_deg: float
    results: tuple[Compared, ...]


def cases(name: str) -> list[jsb.Case]:
    """The sessions of ``eval_jsbsim``'s set ``name`` (``tuning`` or ``held-out``)."""
    return {"tuning": jsb.tuning_cases, "held-out": jsb.held_out_cases}[name]()


def missing(todo: Sequence[jsb.Case]) -> list[jsb.Case]:
    """The sessions not in the cache (``eval_jsbsim.py --set SET`` flies them)."""
    return [
        c
        for c in todo
        if not (jsb.CACHE / f"{c.key}.csv").exists() or not (jsb.CACHE / f"{c.key}.truth.json").exists()
    ]


def session_name(c: jsb.Case) -> str:
    kind = f" ({c.kind})" if c.kind else ""
    if c.kind == "large sine":
        a, w = max(c.task)
        kind = f" (large sine {a:g} deg @ {w:g} rad/s)"
    return (
        f"{c.aircraft} {c.speed_kt:g} kt, pilot {c.pilot[0]:g}/{c.pilot[1]:g}/{c.pilot[2]:g}, "
        f"{c.rate_limit_deg_s:g} deg/s, seed {c.seed}, {'PIO' if c.pio else 'calm'}{kind}"
    )


def truth_onset_s(truth: dict[str, Any]) -> float:
    """Where the pilot's gain first starts to rise (the schedule's knot before its first rise). [s]"""
    sched = truth.get("kp_schedule")
    if not sched:
        return math.nan
    t, kp = sched["times_s"], sched["kp"]
    for k in range(len(kp) - 1):
        if kp[k + 1] > kp[k]:
            return float(t[k])
    return math.nan


def jsbsim_tlog(csv: Path, out: Path) -> Path:
    """The flown session ``csv`` as a tlog at ``out``: attitude, stick and surface command on
    every sample (as ``eval_watch.session_tlog`` writes a simulated session)."""
    rec = read_log(csv)
    t = rec.signals["pitch"].time_s

    def on_grid(name: str, lim: float) -> np.ndarray[Any, Any]:
        s = rec.signals[name]
        v = np.interp(t, s.time_s, np.nan_to_num(s.values))
        return np.clip(v, -lim, lim)

    signals = {
        "pitch": on_grid("pitch", math.inf),
        "stick_pitch": on_grid("stick_pitch", 1.0),
        "elevator_cmd": on_grid("elevator_cmd", 1.0),
    }
    write_tlog(out, FlightHistory(t, signals), rc_every=1)
    return out


def run_session(job: tuple[jsb.Case, tuple[LiveConfig, ...]]) -> JsbSession:
    """Compare live and offline on one cached session, for each live setting."""
    case, lives = job
    csv, truth, whole, _ = jsb._flown(case, False)
    lab = jsb.label({"case": case, "truth": truth, "whole": whole})
    osc = truth["high_gain"] if case.pio else whole
    freq = math.nan if osc is None or not osc["frequency_rad_s"] else float(osc["frequency_rad_s"])
    amp = math.nan if osc is None or osc["amplitude_deg"] is None else float(osc["amplitude_deg"])
    name = session_name(case)
    with tempfile.TemporaryDirectory() as tmp:
        tlog = jsbsim_tlog(csv, Path(tmp) / "session.tlog")
        results = compare_many(name, tlog, list(lives))
    return JsbSession(
        name,
        lab,
        case.window_s,
        truth_onset_s(truth) if case.pio else math.nan,
        freq,
        amp,
        tuple(results),
    )


def run(name: str, lives: Sequence[LiveConfig], jobs: int = 1) -> list[JsbSession]:
    """Every session of the set ``name`` (``jobs`` processes), in the set's order."""
    todo = [(c, tuple(lives)) for c in cases(name)]
    t0 = time.perf_counter()
    out: list[JsbSession] = []

    def progress(s: JsbSession) -> None:
        out.append(s)
        r = s.results[0]
        print(
            f"  {len(out)}/{len(todo)} {s.name}: {s.label}, offline {r.offline_episodes}, "
            f"live {r.live_episodes} (retracted {r.retracted}) "
            f"({time.perf_counter() - t0:.0f} s)",
            file=sys.stderr,
            flush=True,
        )

    if jobs <= 1:
        for job in todo:
            progress(run_session(job))
    else:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            for s in pool.map(run_session, todo):
                progress(s)
    return out


def _q(x: list[float], p: float) -> str:
    return f"{np.percentile(x, p):.2f}" if x else "-"


def _dist(label: str, x: list[float]) -> str:
    return (
        f"| {label} | {len(x)} | {_q(x, 50)} | {_q(x, 10)} | {_q(x, 90)} | {_q(x, 0)} | {_q(x, 100)} |\n"
    )


def _confirmed_in_window(s: JsbSession, r: Compared) -> list[Any]:
    a, b = s.window_s
    return [w for w in r.warnings if not w.retracted and w.overlaps(a, b)]


def before_onset(s: JsbSession, r: Compared) -> list[Any]:
    """The warnings decided before the session's truth onset (on its calm stretch)."""
    return [w for w in r.warnings if w.detected_at_s < s.truth_onset_s]


def table(sessions: Sequence[JsbSession], k: int = 0) -> str:
    """The tables and the notable sessions of live setting ``k`` (markdown)."""
    rs = [(s, s.results[k]) for s in sessions]
    pio = [(s, r) for s, r in rs if s.label == "pio"]
    calm = [(s, r) for s, r in rs if s.label == "calm"]
    marg = sum(s.label == "marginal" for s in sessions)
    ms = [m for _, r in rs for m in r.matches]
    hit = [m for m in ms if m.matched]
    calm_warned = [(s, r) for s, r in calm if r.warnings]
    pio_warned = [(s, r) for s, r in pio if _confirmed_in_window(s, r)]
    warned_names = {s.name for s, _ in pio_warned}

    def offline_in_window(s: JsbSession, r: Compared) -> bool:
        a, b = s.window_s
        return any(e0 <= b and e1 >= a for e0, e1, _ in r.offline)

    pio_offline = sum(offline_in_window(s, r) for s, r in pio)
    out = io.StringIO()
    p = out.write
    p(
        "| sessions | PIO / calm / marginal (truth) | offline episodes | matched live | "
        "PIO sessions warned live | calm sessions with a live warning | warnings in a PIO session "
        "before its truth onset (its calm stretch) | early warnings retracted | "
        "warnings outside every offline episode | warnings before the offline start | "
        "ended live episodes starting before the offline start | further live episodes inside an "
        "offline one (a split) | PIO sessions found offline (the tlog) | calm sessions with an "
        "offline episode |\n"
    )
    p("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n")
    p(
        f"| {len(sessions)} | {len(pio)} / {len(calm)} / {marg} | {len(ms)} | {len(hit)} | "
        f"{jsb._rate(len(pio_warned), len(pio))} | {jsb._rate(len(calm_warned), len(calm))} | "
        f"{sum(len(before_onset(s, r)) for s, r in pio)} | {sum(r.retracted for _, r in rs)} | {sum(r.outside for _, r in rs)} | "
        f"{sum(r.early for _, r in rs)} | {sum(m.start_shift_s < -EARLIER_S for m in hit)} | "
        f"{sum(r.split for _, r in rs)} | {pio_offline}/{len(pio)} | "
        f"{sum(r.offline_episodes > 0 for _, r in calm)}/{len(calm)} |\n\n"
    )
    after_truth_s: list[float] = []
    after_truth_c: list[float] = []
    offline_after_truth_s: list[float] = []
    for s, r in pio_warned:
        w = min(_confirmed_in_window(s, r), key=lambda w: w.detected_at_s)
        lat = w.detected_at_s - s.truth_onset_s
        freq = s.truth_frequency_rad_s if math.isfinite(s.truth_frequency_rad_s) else w.frequency_rad_s
        after_truth_s.append(lat)
        after_truth_c.append(lat * freq / (2 * math.pi))
        a, b = s.window_s
        starts = [e0 for e0, e1, _ in r.offline if e0 <= b and e1 >= a]
        if starts:
            offline_after_truth_s.append(min(starts) - s.truth_onset_s)
    p("| latency | n | median | 10 % | 90 % | min | max |\n")
    p("| --- | --- | --- | --- | --- | --- | --- |\n")
    p(_dist("warning after the offline start [s]", [m.latency_s for m in hit]))
    p(_dist("warning after the offline start [cycles of the episode]", [m.latency_cycles for m in hit]))
    p(_dist("warning after the truth onset (gain starts rising) [s]", after_truth_s))
    p(_dist("warning after the truth onset [cycles of the truth's frequency]", after_truth_c))
    p(_dist("offline start after the truth onset [s]", offline_after_truth_s))
    p(_dist("ended episode's start minus the offline start [s]", [m.start_shift_s for m in hit]))
    notes: list[str] = []
    for s, r in calm_warned:
        for w in r.warnings:
            notes.append(
                f"calm session warned: {s.name} (truth {s.truth_amplitude_deg:.2f} deg @ "
                f"{s.truth_frequency_rad_s:.2f} rad/s): at {w.detected_at_s:.1f} s, "
                f"{w.frequency_rad_s:.2f} rad/s, {w.amplitude_deg:.2f} deg, "
                f"{'early rule' if w.early else 'offline rules'}, "
                f"{'retracted' if w.retracted else 'confirmed'}"
            )
    for s, r in pio:
        for w in before_onset(s, r):
            notes.append(
                f"warned before the truth onset: {s.name}: at {w.detected_at_s:.1f} s, "
                f"{w.frequency_rad_s:.2f} rad/s, {w.amplitude_deg:.2f} deg"
            )
        if s.name in warned_names:
            continue
        found = "found offline" if offline_in_window(s, r) else "not found offline either"
        notes.append(
            f"PIO not warned live: {s.name} (truth {s.truth_amplitude_deg:.2f} deg @ "
            f"{s.truth_frequency_rad_s:.2f} rad/s), {found}"
        )
    for s, r in rs:
        for m in r.matches:
            if m.matched and m.latency_s < 0:
                notes.append(
                    f"warned before the offline start: {s.name}: {-m.latency_s:.2f} s before "
                    f"{m.offline_start_s:.2f} s"
                )
            if m.matched and m.start_shift_s < -EARLIER_S:
                notes.append(
                    f"ended live episode starts before the offline start: {s.name}: "
                    f"{-m.start_shift_s:.2f} s before {m.offline_start_s:.2f} s "
                    f"(offline {m.frequency_rad_s:.2f} rad/s)"
                )
            if not m.matched:
                notes.append(
                    f"offline episode not matched live: {s.name}: from {m.offline_start_s:.2f} s "
                    f"at {m.frequency_rad_s:.2f} rad/s"
                )
        if r.split:
            notes.append(
                f"split: {s.name}: {len(r.warnings)} live episodes, {r.offline_episodes} offline ("
                + "; ".join(
                    f"{w.start_s:.1f}-{w.end_s:.1f} s at {w.frequency_rad_s:.2f} rad/s"
                    for w in r.warnings
                )
                + " live; "
                + "; ".join(f"{a:.1f}-{b:.1f} s at {f:.2f} rad/s" for a, b, f in r.offline)
                + " offline)"
            )
        for w in r.warnings:
            if w.retracted and s.label != "calm":
                notes.append(
                    f"warning retracted: {s.name} ({s.label}): at {w.detected_at_s:.1f} s, "
                    f"{w.start_s:.1f}-{w.end_s:.1f} s at {w.frequency_rad_s:.2f} rad/s, "
                    f"{w.amplitude_deg:.2f} deg"
                )
            if not any(w.overlaps(e0, e1) for e0, e1, _ in r.offline):
                notes.append(
                    f"warning outside every offline episode: {s.name} ({s.label}): "
                    f"{w.start_s:.1f}-{w.end_s:.1f} s at {w.frequency_rad_s:.2f} rad/s, "
                    f"{w.amplitude_deg:.2f} deg, {'retracted' if w.retracted else 'confirmed'}"
                )
    if notes:
        p("\n" + "".join(f"- {n}\n" for n in notes))
    return out.getvalue()
