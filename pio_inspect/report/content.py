"""What the report says: the verdict, the tables and the charts, from one :class:`ReportInput`.

Pure: returns plain strings (escaped later by the template) and :class:`markupsafe.Markup` charts
(escaped when drawn). Display units are degrees, seconds and rad/s; log strings go through
:func:`~pio_inspect.report.safety.display_text` (length cap, visible control and bidi characters).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from markupsafe import Markup

from parsers import LogRecord, Signal

from ..clock import Clock
from ..detect.episodes import category_text
from ..detect.modes import mode_qualifier
from ..events.model import EVENT_KINDS
from ..hq.identified import identified_criteria
from ..identify.pilot import PilotModelFit
from .derive import (
    bandwidth_chart,
    bode_curves,
    default_omega,
    nyquist_curves,
    pilot_fit,
)
from .model import ReportInput, Section, WhatIfSummary, kp_unit_text, task_span
from .safety import display_text
from .svg import Band, ChartFrame, Series, line_chart

__all__ = ["Chart", "Evidence", "Finding", "ReportContent", "build_content"]

DEG = 180.0 / math.pi
MAX_EVENTS = 60
MAX_PARAMETERS = 400
MAX_DIAGNOSTICS = 50
#: Length cap of one note (the analysis's sentences run to a few hundred characters; the cap
#: stays for the log strings they quote). [characters]
MAX_NOTE = 600

#: Line styles of the bandwidth criterion's Level boundaries, in their order (Level 1, Level 2):
#: a solid green and a dashed orange line, so the legend tells them apart.
_BOUNDARY_STYLES = ("s2", "s4 dash", "s3 dash")

_AXIS_SIGNALS = {
    "pitch": ("stick_pitch", "pitch", "pitch_target", "pitch_rate", "elevator_cmd", "elevator"),
    "roll": ("stick_roll", "roll", "roll_target", "roll_rate", "aileron_cmd", "aileron"),
}


@dataclass(frozen=True)
class Chart:
    """One drawn chart or the reason it is missing."""

    key: str
    title: str
    svg: Markup | None
    missing: str = ""
    caption: str = ""


@dataclass(frozen=True)
class Finding:
    """One finding: a heading, a one-line statement, optional table rows, or why it is missing."""

    key: str
    heading: str
    statement: str
    rows: tuple[tuple[str, str], ...] = ()
    missing: str = ""
    tone: str = "neutral"
    table: tuple[tuple[str, ...], ...] = ()
    after: str = ""


@dataclass(frozen=True)
class Evidence:
    """The evidence part: charts and the shared time axis they zoom on."""

    charts: tuple[Chart, ...]
    frames: dict[str, ChartFrame]


@dataclass(frozen=True)
class ReportContent:
    """Everything the template shows, ready for display."""

    title: str
    file: str
    axis: str
    facts: tuple[tuple[str, str], ...]
    verdict: str
    verdict_tone: str
    prediction: str
    findings: tuple[Finding, ...]
    episodes: tuple[dict[str, str], ...] | None
    episodes_missing: str
    episode_caveats: tuple[str, ...]
    set_aside: tuple[str, ...]
    episode_bounds_s: tuple[tuple[float, float], ...]
    damage: tuple[dict[str, str], ...]
    notes: tuple[str, ...]
    evidence: Evidence
    signals: tuple[dict[str, str], ...]
    events: tuple[dict[str, str], ...]
    events_more: int
    parameters: tuple[tuple[str, str], ...]
    parameters_more: int
    tool_version: str
    extra: dict[str, str] = field(default_factory=dict)
    flight_events: tuple[dict[str, str], ...] | None = None
    flight_events_main: tuple[dict[str, str], ...] = ()
    flight_events_counts: str = ""
    flight_events_more: int = 0
    #: What was found where no event was (``"No flight event found: no loss of control."``).
    flight_events_none: str = ""
    #: The kinds not looked for and why (``"Not examined: attitude tracking (no attitude)."``).
    flight_events_not_examined: str = ""
    time_history_count: int = 4
    clock_note: str = ""
    #: The log's clock at t = 0 where the charts run from t = 0 and the log's clock differs
    #: (the zoom line then gives both), else None. [s]
    log_offset_s: float | None = None


def _num(v: float, fmt: str = ".2f", unit: str = "") -> str:
    if v is None or not math.isfinite(v):
        return "n/a"
    return f"{v:{fmt}}{unit}"


def _num_std(v: float, s: float, fmt: str, sfmt: str, unit: str = "") -> str:
    """``"1.43 ± 0.18 /rad"``: a fitted value with its standard deviation as the text output gives
    it (the ± left out where the fit gave none)."""
    if v is None or not math.isfinite(v):
        return "n/a"
    pm = f" ± {s:{sfmt}}" if s is not None and math.isfinite(s) else ""
    return f"{v:{fmt}}{pm}{unit}"


def _response_std(fit: PilotModelFit) -> str:
    """``"; the fitted response within ±1.1 dB / ±43° over 0.5-5 rad/s"`` (one sigma, the largest
    over that band), "" where the fit gave none."""
    db, deg = fit.response_std_db, fit.response_std_deg
    if not (math.isfinite(db) and math.isfinite(deg)):
        return ""
    return f"; the fitted response within ±{db:.1f} dB / ±{deg:.0f}° over 0.5-5 rad/s"


def _kp_unit(inp: ReportInput) -> str:
    """The pilot gain's unit as written (``/rad``, ``rad/rad``), "" when the report has no fit."""
    return "" if inp.pilot_model is None else kp_unit_text(inp.kp_unit)


def _pct(v: float) -> str:
    return "n/a" if not math.isfinite(v) else f"{100.0 * v:.0f}%"


def _time_axis_label(clock: Clock, what: str = "") -> str:
    """A chart's time axis label that says which clock the axis is on.

    ``"time on the log's clock [s]"``, ``"time from t = 0 [s] (log clock = t + 10.000 s)"`` where
    the log's clock differs from t, else ``"time [s]"``; ``what`` follows the unit
    (``", window centres"``).
    """
    if clock.on_log:
        return f"time on the log's clock [s]{what}"
    if clock.differs:
        return f"time from t = 0 [s]{what} (log clock = t + {clock.origin_s or 0.0:.3f} s)"
    return f"time [s]{what}"


def _shifted(bands: list[Band], shift_s: float) -> list[Band]:
    """Bands moved onto a chart's time axis (the log's clock: ``shift_s`` is its origin). [s]"""
    return [Band(b.x0 + shift_s, b.x1 + shift_s, b.kind, b.label) for b in bands]


def _replay_span_s(inp: ReportInput) -> tuple[float, float] | None:
    """The stretch of the log the what-if replayed, from t = 0, where its runs are at hand. [s]"""
    w = inp.whatif_replay
    if w is None or w.log_start_s is None or not math.isfinite(w.log_start_s) or not w.time_s.size:
        return None
    return w.log_start_s + float(w.time_s[0]), w.log_start_s + float(w.time_s[-1])


def _task_text(inp: ReportInput) -> str:
    """The what-if task as shown, the stretch it names on the report's clock.

    ``"regulation reference 29-78 s (log 39-88 s) with the log's remnant"``. The typed analysis
    keeps the stretch as data (``task_timed``). A task read back from a JSON document names its
    stretch from t = 0 to the second; the replay's own start and end are used there where its runs
    are at hand (they round to the task's), so the log's clock is not off by a rounding.
    """
    if inp.whatif is not None and inp.whatif.task_timed is not None:
        return display_text(inp.clock.text(inp.whatif.task_timed), 160)
    task = inp.whatif.task if inp.whatif is not None else ""
    named = task_span(task)
    if named is None:
        return display_text(task, 120)
    a, b, first, last = named
    exact = _replay_span_s(inp)
    if exact is not None and abs(exact[0] - a) <= 0.5 + 1e-6 and abs(exact[1] - b) <= 0.5 + 1e-6:
        a, b = exact
    return display_text(task[:first] + inp.clock.span(a, b, 0) + task[last:], 160)


def _verdict(inp: ReportInput) -> tuple[str, str]:
    """The verdict, most serious first: a loss of control outranks a PIO banner."""
    loc = [e for e in inp.flight_events or () if e.kind == "loss_of_control"]
    if loc and inp.headline is not None:
        return (f"Loss of control: {display_text(inp.headline.text, 300)}.", "bad")
    verdict, tone = _pio_verdict(inp)
    if inp.flight_events_not_examined and not inp.flight_events and not _events_none(inp):
        # no kind of event could be looked for: say so, never "no flight event"
        unexamined = _events_not_examined(inp).replace("Not examined", "not examined", 1)
        return (f"{verdict} Flight events {unexamined}", "unknown" if tone == "good" else tone)
    if tone == "good" and inp.headline is not None and inp.headline.level == "warn":
        return (f"{verdict} Flight events: {display_text(inp.headline.text, 300)}.", "unknown")
    return verdict, tone


def _pio_verdict(inp: ReportInput) -> tuple[str, str]:
    rec = inp.record
    span = f"{rec.duration_s:.0f} s of {inp.axis}-axis data"
    if inp.episodes is None:
        return (f"No PIO verdict: detection is not available ({inp.reason('episodes')}).", "unknown")
    if not inp.episodes:
        return (f"No pilot-induced oscillation found in {span}.", "good")
    in_loop = [e for e in inp.episodes if not mode_qualifier(e.mode or None, inp.axis)]
    worst = max(in_loop or inp.episodes, key=lambda e: e.amplitude_rad)
    n = len(in_loop or inp.episodes)
    what = "1 episode" if n == 1 else f"{n} episodes"
    sev = f"{display_text(worst.severity, 20)} " if worst.severity else ""
    cat = f", Category {display_text(worst.category, 8)}" if worst.category else ""
    sat = (
        f", actuator rate-saturated {_pct(worst.rate_saturated_fraction)} of the time"
        if math.isfinite(worst.rate_saturated_fraction)
        else ""
    )
    where = "" if n == 1 else "; the largest"
    caveat = ""
    if worst.notes:
        in_mode = f" in {display_text(worst.mode, 24)}" if worst.mode else ""
        caveat = f"; flown{in_mode}, with a caveat below: it may not be pilot-induced"
    others = len(inp.episodes) - len(in_loop)
    if in_loop and others:
        caveat += (
            f"; also {others} oscillation{'s' if others != 1 else ''} in a mode where the pilot "
            "may not be in the loop"
        )
    if not in_loop:
        # every episode in a mode where the stick does not command the attitude: an
        # oscillation, not a PIO for certain (the mode's caveat is the headline's, in short)
        q = display_text(mode_qualifier(worst.mode or None, inp.axis), 120)
        return (
            f"Oscillation in {q}: {what} in {span}{where}: {sev}oscillation from "
            f"{inp.clock.at(worst.start_s, 0)} to {inp.clock.at(worst.end_s, 0)} at "
            f"{_num(worst.frequency_rad_s, '.1f')} rad/s "
            f"({_num(worst.frequency_rad_s / (2 * math.pi), '.2f')} Hz), "
            f"±{_num(worst.amplitude_rad * DEG, '.1f')}° in {inp.axis}{sat}{cat}; see its caveat below.",
            "unknown",
        )
    return (
        f"Pilot-induced oscillation: {what} in {span}{where}: {sev}oscillation from "
        f"{inp.clock.at(worst.start_s, 0)} to {inp.clock.at(worst.end_s, 0)} at "
        f"{_num(worst.frequency_rad_s, '.1f')} rad/s "
        f"({_num(worst.frequency_rad_s / (2 * math.pi), '.2f')} Hz), "
        f"±{_num(worst.amplitude_rad * DEG, '.1f')}° in {inp.axis}{sat}{cat}{caveat}.",
        "bad",
    )


def _prediction(inp: ReportInput) -> str:
    """One line under the verdict: what the PCD would have done (empty when unknown)."""
    w = inp.whatif
    if w is None or w.pio_without is None:
        return ""
    ratio = _pct(w.suppression_ratio)
    if not w.pio_without:
        return (
            "What-if: replaying the identified pilot and vehicle does not reproduce an oscillation "
            "even without the PCD, so the replay cannot say whether the PCD would have helped."
        )
    if w.pio_with is False:
        return (
            "What-if: with the phase-compensating corrector (PCD) the replayed loop does not "
            f"oscillate; the amplitude falls to {ratio} of that without it."
        )
    line = f"What-if: the PCD alone would not prevent it; the amplitude would be {ratio} of that without it."
    best = next((c for c in w.correctors if c.name == w.best), None)
    if best is not None:
        what = "prevents it" if not best.pio else "reduces it most"
        line += (
            f" Of the correctors replayed, {display_text(best.name, 40)} ({display_text(best.label, 80)}) "
            f"{what}: amplitude {_pct(best.suppression_ratio)} of that without it, at "
            f"{_pct(best.tracking_error_ratio)} of the tracking error."
        )
    elif w.correctors:
        line += " None of the other correctors replayed is recommended (see the what-if card)."
    return line


def _findings(inp: ReportInput) -> tuple[Finding, ...]:
    out: list[Finding] = []
    fit = inp.pilot_model
    if fit is None:
        out.append(Finding("pilot_model", "Pilot model", "", missing=inp.reason("pilot_model")))
    else:
        p, sd, conf, unit = fit.params, fit.std, fit.confidence, _kp_unit(inp)
        wc = math.nan if fit.crossover_rad_s is None else fit.crossover_rad_s
        pm_deg = math.nan if fit.phase_margin_deg is None else fit.phase_margin_deg
        window = fit.window_s
        out.append(
            Finding(
                "pilot_model",
                "Pilot model",
                f"Fit confidence {display_text(conf, 20)} (VAF {_pct(fit.vaf)}{_response_std(fit)}; "
                "± below is one standard deviation). "
                + (
                    f"The pilot-vehicle loop crosses over at {_num(wc, '.2f')} rad/s "
                    f"with a phase margin of {_num(pm_deg, '.0f')}°"
                    + (" (unstable or on the edge)." if pm_deg < 10 else ".")
                    if math.isfinite(wc) and math.isfinite(pm_deg)
                    else "The loop's crossover is unknown (it needs the vehicle model and a "
                    "pilot fit that the data pin down; the notes say which was missing)."
                )
                + " Model Kp (TL s+1)/(TI s+1) e^-τs:",
                rows=(
                    ("Kp", _num_std(p.kp, sd.kp, ".3g", ".2g", f" {unit}" if unit else "")),
                    *(
                        (
                            (
                                "Kp in the paper's units",
                                _num(inp.kp_deg_per_deg, ".3g", " deg/deg (assumed full scale)"),
                            ),
                        )
                        if math.isfinite(inp.kp_deg_per_deg) and inp.kp_unit == "1/rad"
                        else ()
                    ),
                    ("TL", _num(p.tl_s, ".3f", " s")),
                    ("TI", _num(p.ti_s, ".3f", " s")),
                    ("τ (delay)", _num_std(p.tau_s, sd.tau_s, ".3f", ".3f", " s")),
                    ("VAF", _pct(fit.vaf)),
                    (
                        "fit window",
                        inp.clock.span(window[0], window[1])
                        if all(math.isfinite(x) for x in window)
                        else "n/a",
                    ),
                ),
                tone={"high": "good", "medium": "neutral"}.get(conf, "warn"),
            )
        )
    r = inp.rate_saturation
    if r is None:
        out.append(
            Finding("rate_saturation", "Rate saturation", "", missing=inp.reason("rate_saturation"))
        )
    else:
        how = "estimated from the log" if r.estimated else "as given"
        if math.isfinite(r.rate_limit_rad_s):
            limit = f"{r.rate_limit_rad_s * DEG:.1f} °/s"
        elif math.isfinite(r.rate_limit_per_s):
            limit = f"{r.rate_limit_per_s:.2f} per s of normalised travel"
        else:
            limit = ""
        if not limit:
            statement = (
                "No rate limit was found: the control surface never visibly moved at a capped rate "
                "(give --rate-limit if the limit is known)."
            )
        else:
            n = len(r.intervals_s)
            statement = (
                f"The actuator was at its rate limit ({limit}, {how}) "
                f"{_pct(r.saturated_fraction)} of the time, in {n} interval{'s' if n != 1 else ''}"
                + (" (red strips on the time histories)." if n else ".")
            )
        out.append(
            Finding(
                "rate_saturation",
                "Rate saturation",
                statement,
                tone="bad" if r.saturated_fraction > 0.05 else "good",
            )
        )
    w = inp.whatif
    if w is None:
        out.append(Finding("whatif", "What-if: the PCD", "", missing=inp.reason("whatif")))
    else:

        def state(pio: bool | None) -> str:
            return "unknown" if pio is None else ("PIO" if pio else "no PIO")

        src = {"option": " (from --pcd)", "optimiser": " (optimised)", "paper": " (the paper's)"}.get(
            w.pcd_source, ""
        )
        amps = (
            f"±{_num(w.amplitude_without_rad * DEG, '.2f')}° without the PCD, "
            f"±{_num(w.amplitude_with_rad * DEG, '.2f')}° with it"
        )
        if w.pio_without is False:
            verdict = (
                "no PIO even without the PCD: the replay does not reproduce the logged "
                "oscillation, so it cannot show the PCD's effect"
            )
            tone = "neutral"
        elif w.pio_with is False:
            verdict = f"the PIO is suppressed: the amplitude falls to {_pct(w.suppression_ratio)}"
            tone = "good"
        elif w.pio_with:
            verdict = f"the PIO remains with the PCD (amplitude {_pct(w.suppression_ratio)})"
            tone = "bad"
        else:
            verdict = f"amplitude ratio {_num(w.suppression_ratio, '.2f')}"
            tone = "neutral"
        task = f" (task: {_task_text(inp)})" if w.task else ""
        table, after = _corrector_table(w)
        out.append(
            Finding(
                "whatif",
                "What-if: the PCD and the other correctors" if table else "What-if: the PCD",
                f"Replay of the identified pilot and vehicle{task} with a PCD{src} "
                f"(T1 {w.t1_s:.2f} s, T2 {w.t2_s:.2f} s, k {w.k:.2f}): {verdict} ({amps}).",
                tone=tone,
                table=table,
                after=after,
            )
        )
    return tuple(out)


def _corrector_table(w: WhatIfSummary) -> tuple[tuple[tuple[str, ...], ...], str]:
    """The correctors as a table (header first) and the recommendation under it."""
    if not w.correctors:
        return (), ""
    rows: list[tuple[str, ...]] = [
        ("corrector", "verdict", "amplitude", "frequency", "suppression", "tracking cost")
    ]
    for c in w.correctors:
        state = "diverged" if c.diverged else ("PIO" if c.pio else "no PIO")
        amp = "diverged" if math.isinf(c.amplitude_rad) else f"±{_num(c.amplitude_rad * DEG, '.2g')}°"
        rows.append(
            (
                f"{display_text(c.name, 40)}: {display_text(c.label, 80)}",
                state,
                amp,
                f"{_num(c.frequency_rad_s, '.2f')} rad/s",
                _num(c.suppression_ratio, ".2f"),
                _num(c.tracking_error_ratio, ".2f"),
            )
        )
    best = display_text(w.best, 40) if w.best else "none"
    after = (
        f"Recommended: {best}. {display_text(w.best_reason, 400)} Suppression: the replayed "
        "amplitude with the corrector over that without any; tracking cost: the tracking error "
        "with it over that without it, outside the episode."
    )
    return tuple(rows), after


def _episode_rows(inp: ReportInput) -> tuple[dict[str, str], ...] | None:
    if inp.episodes is None:
        return None
    rows = []
    for i, e in enumerate(inp.episodes):
        rows.append(
            {
                "n": str(i + 1),
                "time": inp.clock.span(e.start_s, e.end_s),
                "duration": f"{e.end_s - e.start_s:.1f}",
                "frequency": _num(e.frequency_rad_s, ".2f"),
                "hz": _num(e.frequency_rad_s / (2 * math.pi), ".2f"),
                "amplitude": _num(e.amplitude_rad * DEG, ".1f"),
                "phase": _num(e.phase_rad * DEG, ".0f"),
                "saturated": _pct(e.rate_saturated_fraction),
                "category": display_text(category_text(e.category), 8),
                "severity": display_text(e.severity, 20) or "–",
                "detectors": display_text(", ".join(e.detectors), 60) or "–",
                "mode": display_text(e.mode, 24) or "–",
            }
        )
    return tuple(rows)


def _episode_caveats(inp: ReportInput) -> tuple[str, ...]:
    """One line per caveat the detector attached to an episode ("Episode 1 (LOITER): ...")."""
    out: list[str] = []
    for i, e in enumerate(inp.episodes or ()):
        mode = f" ({display_text(e.mode, 24)})" if e.mode else ""
        out.extend(f"Episode {i + 1}{mode}: {display_text(n, 400)}" for n in e.notes)
    return tuple(out)


def _set_aside_lines(inp: ReportInput) -> tuple[str, ...]:
    return tuple(
        f"{inp.clock.span(s.start_s, s.end_s)} at {_num(s.frequency_rad_s, '.2f')} rad/s: {display_text(s.reason, 300)}"
        for s in inp.set_aside
    )


def _display_values(sig: Signal) -> tuple[np.ndarray, str]:
    if sig.unit == "rad":
        return sig.values * DEG, "deg"
    if sig.unit == "rad/s":
        return sig.values * DEG, "deg/s"
    if sig.unit == "1":
        return sig.values, "normalised, -1..1"
    return sig.values, display_text(sig.unit, 12)


#: A panel's axis leaves out the samples after a loss of control when they reach beyond this many
#: times the flight's own range (the crash would flatten everything before it).
CRASH_CLIP_RATIO = 1.5


def _y_range(
    series: list[Series], crash_s: float | None
) -> tuple[tuple[float, float] | None, float | None]:
    """An axis range that leaves a crash's spikes out, and the largest value left out (or None)."""
    if crash_s is None:
        return None, None
    before = [s.y[(s.x < crash_s) & np.isfinite(s.y)] for s in series]
    after = [s.y[(s.x >= crash_s) & np.isfinite(s.y)] for s in series]
    if not any(v.size for v in before) or not any(v.size for v in after):
        return None, None
    lo = min(float(v.min()) for v in before if v.size)
    hi = max(float(v.max()) for v in before if v.size)
    span = max(hi - lo, 1e-9)
    a_lo = min(float(v.min()) for v in after if v.size)
    a_hi = max(float(v.max()) for v in after if v.size)
    if a_lo >= lo - (CRASH_CLIP_RATIO - 1) * span and a_hi <= hi + (CRASH_CLIP_RATIO - 1) * span:
        return None, None
    pad = 0.08 * span
    worst = a_hi if abs(a_hi) >= abs(a_lo) else a_lo
    return (lo - pad, hi + pad), worst


def _time_histories(inp: ReportInput, bands: list[Band]) -> tuple[list[Chart], dict[str, ChartFrame]]:
    rec = inp.record
    clock = inp.clock
    shift = clock.value(0.0)
    stick, att, target, rate, cmd, pos = _AXIS_SIGNALS[inp.axis]
    x_end = max(
        [rec.duration_s] + [float(s.time_s[-1]) for s in rec.signals.values() if s.samples],
    )
    x_range = (shift, shift + (x_end if x_end > 0 else 1.0))
    desired = f"{inp.axis}_desired"
    motors = [n for n in sorted(rec.signals, key=_motor_order) if n.startswith("motor_")]
    panels = [
        ("th-stick", "Pilot's stick", [(stick, "stick", "s0")]),
        (
            "th-att",
            f"{inp.axis.capitalize()} attitude",
            [
                (target, "target", "s3 dash"),
                (desired, "autopilot's desired", "s4 dash"),
                (att, inp.axis, "s1"),
            ],
        ),
        ("th-rate", f"{inp.axis.capitalize()} rate", [(rate, f"{inp.axis} rate", "s2")]),
        ("th-surf", "Control surface", [(cmd, "command", "s4"), (pos, "position", "s5 dash")]),
    ]
    if motors:
        styles = ("s0", "s2", "s4", "s5", "s1", "s3", "s0 dash", "s2 dash")
        panels.append(
            (
                "th-motors",
                "Motor outputs",
                [(m, m.replace("_", " "), styles[i % 8]) for i, m in enumerate(motors)],
            )
        )
    loc = [e for e in inp.flight_events or () if e.kind == "loss_of_control"]
    crash_s = loc[0].start_s if loc else None
    charts: list[Chart] = []
    frames: dict[str, ChartFrame] = {}
    shifted = _shifted(bands, shift)
    for cid, title, wanted in panels:
        series = []
        units = set()
        for name, label, style in wanted:
            sig = rec.signal(name)
            if sig is None or sig.samples == 0:
                continue
            values, unit = _display_values(sig)
            units.add(unit)
            series.append(Series(label, sig.time_s + shift, values, style))
        if not series:
            names = " or ".join(n for n, _, _ in wanted if n not in (target, desired))
            charts.append(Chart(cid, title, None, missing=f"the log has no {names} signal"))
            continue
        unit = " / ".join(sorted(units))
        y_range, worst = _y_range(series, None if crash_s is None else crash_s + shift)
        svg, frame = line_chart(
            series,
            title=f"{title} [{unit}]",
            x_label=_time_axis_label(clock),
            y_label=unit,
            bands=shifted,
            x_range=x_range,
            y_range=y_range,
            zero_line=True,
            chart_id=cid,
            zoom=True,
            height=170.0,
        )
        if frame is not None:
            frames[cid] = frame
        caption = ""
        if worst is not None and crash_s is not None:
            caption = (
                f"The axis is scaled to the flight before control was lost at "
                f"{clock.at(crash_s)}; after it the trace reaches {worst:.4g} {unit}, beyond the plot."
            )
        charts.append(Chart(cid, title, svg, caption=caption))
    return charts, frames


def _motor_order(name: str) -> tuple[int, str]:
    tail = name.rsplit("_", 1)[-1]
    return (int(tail) if tail.isdigit() else 0, name)


def _windows_caption(inp: ReportInput) -> str:
    """What the window Kp chart can say: a conditional reading, what the data show, its caveat."""
    wins = inp.pilot_windows
    eps = inp.episodes or ()
    parts = [
        "A Kp rising into an episode (shaded) would mean the pilot tightened the loop there; "
        "a falling or flat Kp does not."
    ]

    def inside(w: PilotModelFit) -> bool:
        mid = 0.5 * (w.window_s[0] + w.window_s[1])
        return any(e.start_s <= mid <= e.end_s for e in eps)

    k_in = [w.params.kp for w in wins if inside(w) and math.isfinite(w.params.kp)]
    k_out = [w.params.kp for w in wins if not inside(w) and math.isfinite(w.params.kp)]
    if k_in and k_out:
        a, b = float(np.median(k_in)), float(np.median(k_out))
        trend = "higher" if a > 1.1 * b else ("lower" if a < b / 1.1 else "about the same")
        parts.append(
            f"Here the windows centred in an episode have a median Kp of {a:.3g}, {trend} "
            f"than the {b:.3g} of the others."
        )
    confs = {w.confidence for w in wins}
    regulation = any("regulation" in n.lower() and "pilot" in n.lower() for n in inp.notes)
    if confs <= {"low", ""} or regulation:
        parts.append(
            "The window fits are low-confidence"
            + (
                " (the log has no target: regulation about a slowly varying reference)"
                if regulation
                else ""
            )
            + ", so their Kp is indicative only."
        )
    return " ".join(parts)


def _event_bands(inp: ReportInput) -> list[Band]:
    """Flight events and mode changes as marks on the time histories."""
    out: list[Band] = []
    for e in inp.flight_events or ():
        text = display_text(inp.clock.text(e.sentence), 160)
        label = f"{e.kind.replace('_', ' ')} ({e.severity}): {text}"
        if e.kind == "loss_of_control":
            out.append(Band(e.start_s, e.end_s, "loss", label))
        elif e.kind == "control_saturation":
            out.append(Band(e.start_s, e.end_s, "event-sat", label))
        elif e.kind == "attitude_tracking" and e.severity == "fail":
            out.append(Band(e.start_s, e.end_s, "event-track", label))
    for ev in inp.record.events:
        if ev.kind == "mode":
            out.append(Band(ev.time_s, ev.time_s, "mode", display_text(ev.text, 40)))
    return out


def _event_rows(inp: ReportInput) -> tuple[dict[str, str], ...] | None:
    """The flight events for the table, with their evidence as ``name value`` pairs (escaped later)."""
    if inp.flight_events is None:
        return None
    rows = []
    for e in inp.flight_events[:MAX_EVENTS]:
        ev = "; ".join(
            f"{display_text(k, 40)} {display_text(_evidence_value(v), 200)}"
            for k, v in e.evidence.items()
        )
        rows.append(
            {
                "kind": e.kind.replace("_", " "),
                "severity": e.severity,
                "time": inp.clock.span(e.start_s, e.end_s, 2),
                "text": display_text(inp.clock.text(e.sentence), 300),
                "evidence": display_text(ev, 1200),
                "tone": "bad" if e.severity == "fail" else "warn",
            }
        )
    return tuple(rows)


#: Rows of the main events table (the rest are in the full list under it).
MAX_MAIN_EVENTS = 6


def _main_event_rows(inp: ReportInput) -> tuple[dict[str, str], ...]:
    """The most serious events: loss of control, the log's end, then failures (a few)."""
    rows = _event_rows(inp) or ()
    order = {"loss of control": 0, "log ends in flight": 1, "control saturation": 2}
    ranked = sorted(
        (
            r
            for r in rows
            if r["kind"] in ("loss of control", "log ends in flight") or r["severity"] == "fail"
        ),
        key=lambda r: order.get(r["kind"], 3),
    )
    return tuple(ranked[:MAX_MAIN_EVENTS])


def _event_counts(inp: ReportInput) -> str:
    """``control saturation 10 (1 fail), attitude tracking 34 (20 fail)``."""
    evs = inp.flight_events or ()
    parts = []
    for kind in ("loss_of_control", "control_saturation", "attitude_tracking", "log_ends_in_flight"):
        these = [e for e in evs if e.kind == kind]
        if these:
            fails = sum(1 for e in these if e.severity == "fail")
            parts.append(f"{kind.replace('_', ' ')} {len(these)} ({fails} fail)")
    return ("Flight events: " + ", ".join(parts) + ".") if parts else ""


def _events_not_examined(inp: ReportInput) -> str:
    """``Not examined: attitude tracking (no attitude); ...`` ("" when every kind was looked for).

    Every kind for one reason (an empty window) is said once; a report whose input does not say
    (a document without ``flight_events_not_examined``) and has no search says that."""
    skipped = inp.flight_events_not_examined
    reasons = {w for _, w in skipped}
    if {k for k, _ in skipped} == set(EVENT_KINDS) and len(reasons) == 1:
        return f"Not examined: {display_text(reasons.pop(), 200)}."
    if inp.flight_events is None and not skipped:
        return "Not examined: the analysis did not search for flight events."
    parts = [
        f"{display_text(k.replace('_', ' '), 30)} ({display_text(w, 120)})"
        for k, w in inp.flight_events_not_examined
    ]
    return ("Not examined: " + "; ".join(parts) + ".") if parts else ""


def _events_none(inp: ReportInput) -> str:
    """The sentence where no event was found: the kinds looked for only ("" when none was)."""
    skipped = {k for k, _ in inp.flight_events_not_examined}
    looked = [k for k in EVENT_KINDS if k not in skipped]
    if not looked or inp.flight_events is None:
        return ""
    names = {
        "loss_of_control": "no loss of control",
        "control_saturation": "no control saturation",
        "attitude_tracking": "no attitude tracking failure",
        "log_ends_in_flight": "the log does not end in flight",
    }
    return "No flight event found: " + ", ".join(names[k] for k in looked) + "."


def _evidence_value(v: object) -> str:
    if isinstance(v, list):
        return ", ".join(str(x) for x in v) or "none"
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def _missing_chart(inp: ReportInput, key: str, section: Section, title: str) -> Chart:
    return Chart(key, title, None, missing=inp.reason(section))


def _evidence(inp: ReportInput) -> Evidence:
    bands: list[Band] = []
    for i, e in enumerate(inp.episodes or ()):
        bands.append(Band(e.start_s, e.end_s, "episode", f"episode {i + 1}"))
    if inp.rate_saturation is not None:
        for a, b in inp.rate_saturation.intervals_s:
            bands.append(Band(a, b, "saturated", "actuator at its rate limit"))
    bands.extend(_event_bands(inp))
    charts, frames = _time_histories(inp, bands)
    # every chart against time is on the time histories' axis (the log's clock with --clock log)
    shift = inp.clock.value(0.0)

    # pilot-model fit
    fit, why = inp.pilot_fit, inp.reason("pilot_fit")
    if fit is None and inp.pilot_model is not None:
        fit, why = pilot_fit(inp.record, inp.pilot_model, inp.vehicle_model, inp.axis)
    if fit is not None:
        f = fit
        unit = "deg" if f.unit == "rad" else "normalised"
        scale = DEG if f.unit == "rad" else 1.0
        svg, _ = line_chart(
            [
                Series("measured stick", f.time_s + shift, f.measured * scale, "s0"),
                Series("pilot model", f.time_s + shift, f.model * scale, "s3"),
            ],
            title=f"Pilot-model fit: the model's stick against the logged stick [{unit}]",
            x_label=_time_axis_label(inp.clock),
            y_label=unit,
            chart_id="pilot-fit",
            zero_line=True,
        )
        charts.append(Chart("pilot-fit", "Pilot-model fit", svg))
    else:
        charts.append(Chart("pilot-fit", "Pilot-model fit", None, missing=why))

    # the pilot's gain window by window
    if len(inp.pilot_windows) >= 2:
        series = []
        conf_styles = {"high": "s2", "medium": "s0", "low": "s4"}
        mids = np.asarray([(w.window_s[0] + w.window_s[1]) / 2 + shift for w in inp.pilot_windows])
        kps = np.asarray([w.params.kp for w in inp.pilot_windows])
        series.append(Series("Kp", mids, kps, "s3"))
        for conf in ("high", "medium", "low"):
            sel = [i for i, w in enumerate(inp.pilot_windows) if w.confidence == conf]
            if sel:
                label = f"{conf} confidence"
                series.append(
                    Series(label, mids[sel], kps[sel], conf_styles.get(conf, "s1"), markers=True)
                )
        x_end = max(inp.record.duration_s, float(max(w.window_s[1] for w in inp.pilot_windows)))
        length = inp.pilot_windows[0].window_s[1] - inp.pilot_windows[0].window_s[0]
        svg, _ = line_chart(
            series,
            title=f"Pilot gain Kp in sliding {length:.0f} s windows, by fit confidence",
            x_label=_time_axis_label(inp.clock, ", window centres"),
            y_label=f"Kp [{kp_unit}]" if (kp_unit := _kp_unit(inp)) else "Kp",
            bands=_shifted([b for b in bands if b.kind == "episode"], shift),
            x_range=(shift, shift + (x_end if x_end > 0 else 1.0)),
            chart_id="pilot-windows",
            height=190.0,
        )
        charts.append(Chart("pilot-windows", "Pilot gain by window", svg, caption=_windows_caption(inp)))

    # Bode
    omega = default_omega()
    bode = inp.bode
    if bode is None and (inp.pilot_model is not None or inp.vehicle_model is not None):
        bode = bode_curves(inp.pilot_model, inp.vehicle_model, omega) or None
    if bode:
        styles = ["s0", "s1", "s4", "s2", "s3", "s5"]
        mag = []
        phase = []
        for i, c in enumerate(bode):
            with np.errstate(divide="ignore"):
                mag.append(
                    Series(c.label, c.omega_rad_s, 20 * np.log10(np.abs(c.response)), styles[i % 6])
                )
            ph = np.unwrap(np.angle(c.response)) * DEG if c.phase_deg is None else c.phase_deg
            phase.append(Series(c.label, c.omega_rad_s, ph, styles[i % 6]))
        svg_m, _ = line_chart(
            mag,
            title="Bode magnitude [dB] (the open loop's 0 dB crossing: crossover)",
            x_label="frequency [rad/s]",
            y_label="dB",
            log_x=True,
            chart_id="bode-mag",
            zero_line=True,
            height=230.0,
        )
        svg_p, _ = line_chart(
            phase,
            title="Bode phase [deg] (the open loop's -180° crossing: where a PIO oscillates)",
            x_label="frequency [rad/s]",
            y_label="deg",
            log_x=True,
            chart_id="bode-phase",
            y_range=(-540.0, 90.0),
            height=230.0,
            guide_y=-180.0,
        )
        charts.append(Chart("bode", "Bode: pilot, vehicle, open loop", Markup(svg_m + svg_p)))
    else:
        charts.append(_missing_chart(inp, "bode", "bode", "Bode: pilot, vehicle, open loop"))

    # Nyquist
    nyq = inp.nyquist
    caption = ""
    if nyq is None and inp.pilot_model is not None and inp.vehicle_model is not None:
        pcd = (inp.whatif.t1_s, inp.whatif.t2_s, inp.whatif.k) if inp.whatif is not None else None
        sat = inp.rate_saturation
        limit, unit = None, "rad"
        if sat is not None and math.isfinite(sat.rate_limit_rad_s):
            limit = sat.rate_limit_rad_s
        elif sat is not None and sat.unit == "1" and math.isfinite(sat.rate_limit_per_s):
            limit, unit = sat.rate_limit_per_s, "1"
        nyq, caption = nyquist_curves(
            inp.pilot_model,
            inp.vehicle_model,
            omega,
            pcd,
            limit,
            rate_unit=unit,
            omega_rate_limited=np.logspace(-0.3, np.log10(30.0), 90),
        )
        caption = (
            "A locus passing left of -1 (circling it) means an unstable loop; where a rate-limited "
            "locus crosses -1 the loop can lock into a limit cycle of that amplitude. " + caption
        ).strip()
    if nyq:
        svg, _ = line_chart(
            [
                Series(c.label, c.x, c.y, ["s2", "s0", "s4", "s5", "s3"][i % 5])
                for i, c in enumerate(nyq)
            ],
            title="Nyquist: open loop near the critical point -1",
            x_label="real",
            y_label="imaginary",
            x_range=(-3.0, 1.0),
            y_range=(-2.5, 1.0),
            extra_points=((-1.0, 0.0, "-1"),),
            chart_id="nyquist",
            width=640.0,
            height=460.0,
            zero_line=True,
        )
        charts.append(Chart("nyquist", "Nyquist with describing functions", svg, caption=caption))
    else:
        charts.append(_missing_chart(inp, "nyquist", "nyquist", "Nyquist with describing functions"))

    # what-if replay
    if inp.whatif_replay is not None:
        w = inp.whatif_replay
        on_log = w.log_start_s is not None and math.isfinite(w.log_start_s)
        # from t = 0 on a stretch of the log, then onto the time histories' clock
        t = w.time_s + (w.log_start_s + shift if on_log and w.log_start_s is not None else 0.0)
        styles = ["s5", "s0", "s1"]
        svg, _ = line_chart(
            [
                Series("target", t, w.target_rad * DEG, "s3 dash"),
                Series("without a corrector", t, w.without_pcd_rad * DEG, "s4"),
                Series("with the PCD", t, w.with_pcd_rad * DEG, "s2"),
                *(
                    Series(display_text(name, 40), t, y * DEG, styles[i % len(styles)])
                    for i, (name, y) in enumerate(w.correctors)
                ),
            ],
            title=(
                f"What-if replay: {inp.axis} attitude without and with each corrector [deg]"
                if w.correctors
                else f"What-if replay: {inp.axis} attitude with and without the PCD [deg]"
            ),
            x_label=_time_axis_label(inp.clock) if on_log else "time from the replay's start [s]",
            y_label="deg",
            chart_id="whatif",
            bands=_shifted([b for b in bands if b.kind == "episode"], shift) if on_log else (),
            zero_line=True,
            height=220.0,
        )
        task = inp.whatif.task if inp.whatif is not None else ""
        caption = (
            f"The identified pilot and vehicle replayed by the simulator on the task "
            f"'{_task_text(inp)}', with the actuator's rate limit."
            if task
            else "The identified pilot and vehicle replayed by the simulator."
        )
        span = _replay_span_s(inp)
        if on_log and span is not None:
            caption += (
                f" Plotted on the time axis of the time histories: the replay covers "
                f"{inp.clock.span(*span)} of the log (episodes shaded); the attitudes are relative "
                "to the logged attitude at the replay's start."
            )
        else:
            caption += " Time runs from the replay's start (the replay is not a stretch of the log)."
        charts.append(Chart("whatif", "What-if replay", svg, caption=caption))
    else:
        charts.append(_missing_chart(inp, "whatif", "whatif_replay", "What-if replay"))

    # bandwidth criterion
    bw = inp.bandwidth
    if bw is None and inp.vehicle_model is not None:
        bw = bandwidth_chart(inp.vehicle_model)
    if bw is not None and bw.applicable:
        series = [
            Series(display_text(c.label, 30), c.x, c.y, _BOUNDARY_STYLES[i % len(_BOUNDARY_STYLES)])
            for i, c in enumerate(bw.boundaries)
        ]
        series.append(
            Series(
                f"vehicle (Level {display_text(bw.level, 4)})" if bw.level else "vehicle",
                np.asarray([bw.w_bw_rad_s]),
                np.asarray([bw.tau_p_s]),
                "s0",
                markers=True,
            )
        )
        svg, _ = line_chart(
            series,
            title="Bandwidth criterion: phase delay against bandwidth",
            x_label="bandwidth ω_BW [rad/s]",
            y_label="τ_p [s]",
            x_range=(0.0, max(10.0, 1.2 * bw.w_bw_rad_s)) if math.isfinite(bw.w_bw_rad_s) else None,
            y_range=(0.0, max(0.3, 1.2 * bw.tau_p_s)) if math.isfinite(bw.tau_p_s) else None,
            chart_id="bandwidth",
            width=640.0,
            height=360.0,
        )
        charts.append(
            Chart("bandwidth", "Bandwidth criterion", svg, caption=display_text(bw.reason, 500))
        )
    else:
        reason = display_text(bw.reason, 300) if bw is not None else inp.reason("bandwidth")
        if bw is not None and not reason:
            reason = "the criterion does not apply to this vehicle"
        charts.append(Chart("bandwidth", "Bandwidth criterion", None, missing=reason))
    return Evidence(tuple(charts), frames)


def _signals_table(rec: LogRecord) -> tuple[dict[str, str], ...]:
    return tuple(
        {
            "name": display_text(name, 40),
            "samples": str(s.samples),
            "rate": f"{s.rate_hz:.1f}",
            "unit": display_text(s.unit, 12),
            "source": display_text(s.source, 80),
        }
        for name, s in list(rec.signals.items())[:100]
    )


def build_content(inp: ReportInput) -> ReportContent:
    """Turn a :class:`ReportInput` into display-ready content."""
    rec = inp.record
    verdict, tone = _verdict(inp)
    evidence = _evidence(inp)
    facts = [
        ("file", display_text(rec.file, 160)),
        ("format", display_text(rec.format, 20)),
        ("duration", f"{rec.duration_s:.1f} s"),
        ("axis", inp.axis),
    ]
    if rec.vehicle:
        facts.append(("vehicle", display_text(rec.vehicle, 80)))
    damage = tuple(
        {
            "kind": display_text(d.kind, 30),
            "message": display_text(d.message, 240),
            "count": str(d.count),
            "where": (
                f"line {d.line}"
                if d.line is not None
                else (f"byte {d.offset}" if d.offset is not None else "")
            ),
        }
        for d in rec.diagnostics
        if d.damage
    )[:MAX_DIAGNOSTICS]
    notes = tuple(display_text(d.message, MAX_NOTE) for d in rec.diagnostics if not d.damage)[
        :MAX_DIAGNOSTICS
    ]
    notes = notes + tuple(display_text(n, MAX_NOTE) for n in inp.notes[:MAX_DIAGNOSTICS])
    events = tuple(
        {
            "time": inp.clock.at(e.time_s, 2),
            "kind": display_text(e.kind, 12),
            "text": display_text(e.text, 160),
            "source": display_text(e.source, 40),
        }
        for e in rec.events[:MAX_EVENTS]
    )
    params = tuple(
        (display_text(k, 40), f"{v:g}") for k, v in list(rec.parameters.items())[:MAX_PARAMETERS]
    )
    return ReportContent(
        title=f"PIO report: {display_text(rec.file.replace(chr(92), '/').rsplit('/', 1)[-1], 60)}",
        file=display_text(rec.file, 160),
        axis=inp.axis,
        facts=tuple(facts),
        verdict=verdict,
        verdict_tone=tone,
        prediction=_prediction(inp),
        findings=(*_findings(inp), _criteria_finding(inp)),
        episodes=_episode_rows(inp),
        episodes_missing=inp.reason("episodes") if inp.episodes is None else "",
        episode_caveats=_episode_caveats(inp),
        set_aside=_set_aside_lines(inp),
        episode_bounds_s=tuple(
            (inp.clock.value(e.start_s), inp.clock.value(e.end_s)) for e in inp.episodes or ()
        ),
        damage=damage,
        notes=notes,
        evidence=evidence,
        signals=_signals_table(rec),
        events=events,
        events_more=max(len(rec.events) - MAX_EVENTS, 0),
        parameters=params,
        parameters_more=max(len(rec.parameters) - MAX_PARAMETERS, 0),
        tool_version=inp.tool_version,
        flight_events=_event_rows(inp),
        flight_events_main=_main_event_rows(inp),
        flight_events_counts=_event_counts(inp),
        flight_events_none=_events_none(inp),
        flight_events_not_examined=_events_not_examined(inp),
        flight_events_more=max(len(inp.flight_events or ()) - MAX_EVENTS, 0),
        time_history_count=sum(1 for ch in evidence.charts if ch.key.startswith("th-")),
        clock_note=display_text(inp.clock.header(), 300),
        log_offset_s=inp.clock.origin_s if inp.clock.differs and not inp.clock.on_log else None,
    )


def _criteria_finding(inp: ReportInput) -> Finding:
    """Neal-Smith, Smith-Geddes and CAP of the identified vehicle (docs/pio-criteria.md)."""
    key, heading = "pio_criteria", "PIO-prediction criteria (identified vehicle)"
    if inp.vehicle_model is None:
        return Finding(key, heading, "", missing=inp.reason("bandwidth"))
    judged = identified_criteria(inp.vehicle_model, inp.airspeed_m_s)
    rows = tuple((name, display_text(text, 240)) for name, text in judged.rows())
    prone = judged.prone
    if judged.indicative:
        return Finding(
            key,
            heading,
            f"Indicative only: {display_text(judged.caveat, 400)}. What the vehicle model alone "
            "would predict for a pilot tracking pitch attitude tightly"
            + (" (PIO-prone by these criteria, on this model)." if prone else ".")
            + " The Level boundaries are from a secondary source and not yet checked against the "
            "published figures (UNVERIFIED).",
            rows=rows,
            tone="warn",
        )
    return Finding(
        key,
        heading,
        "What the vehicle model alone predicts for a pilot tracking pitch attitude tightly "
        + ("(PIO-prone)." if prone else "(not PIO-prone by these criteria).")
        + " The Level boundaries are from a secondary source and not yet checked against the "
        "published figures (UNVERIFIED); the figures themselves are computed exactly "
        "(docs/pio-criteria.md).",
        rows=rows,
        tone="bad" if prone else "neutral",
    )
