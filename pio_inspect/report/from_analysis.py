"""Build a :class:`ReportInput` from a log record and its typed analysis result.

This is how ``analyse --report``, ``batch`` and ``watch --report`` make their reports: from the
:class:`~pio_inspect.analysis.AnalysisResult` itself (its fits, episodes, what-if and flight
events), never by writing the ``--json`` document and reading it back. The JSON document is one
more view of the same result; a report of a saved document goes through the thin adapter
:mod:`.from_result`, which ends in the same :func:`assemble_report_input`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any, Literal

from parsers import LogRecord

from ..clock import Clock
from ..detect.episodes import Episode, Rejection
from ..events.headline import Headline
from ..events.model import FlightEvent
from ..identify.pilot import PilotModelFit
from ..identify.saturation import SaturationReport
from ..identify.vehicle import VehicleModelFit
from ..whatif.result import WhatIfResult
from .model import (
    CorrectorRow,
    EpisodeRow,
    RateSaturationSummary,
    ReportInput,
    Section,
    SetAsideInterval,
    WhatIfReplay,
    WhatIfSummary,
)

__all__ = [
    "assemble_report_input",
    "episode_row",
    "missing_reason",
    "replay_from_whatif",
    "report_input_from_analysis",
    "saturation_summary",
    "whatif_summary",
]

_RAD = math.pi / 180.0

#: How the analysis's notes name each part (they start "<name>: ...").
_NOTE_PREFIXES: dict[str, tuple[str, ...]] = {
    "pilot_model": ("pilot model",),
    "vehicle_model": ("vehicle model",),
    "rate_saturation": ("rate saturation",),
    "episodes": ("detection", "episodes"),
    "detection": ("detection",),
    "whatif": ("what-if", "whatif"),
}

#: How a note that refuses a part reads after its "<name>: " prefix ("no fit, ...", "no what-if: ...").
_REFUSALS = ("no ", "not ", "cannot ", "could not ", "failed", "refused")


def missing_reason(messages: Iterable[str], key: str, what: str, *, produced: bool = True) -> str:
    """Why the part ``key`` is missing: the analysis's own note about it if it has one, else a sentence.

    Of the notes naming the part, the one that refuses it ("pilot model: no fit, the model
    explains only 17% ...") is the reason; the others (resampling, sign conventions) are
    context, and the first of them is shown only where no note refuses the part.

    Parameters
    ----------
    messages
        The analysis's diagnostics, as messages.
    key
        The part (``"pilot_model"``, ``"whatif"``, ...).
    what
        The part in words, for the fallback sentence.
    produced
        False where this version of the analysis does not produce the part at all.
    """
    prefixes = _NOTE_PREFIXES.get(key, (key,))
    about: list[str] = []
    for msg in messages:
        low = msg.lower()
        for p in prefixes:
            at = 0 if low.startswith(p) else low.find(f"{p}:")
            if at < 0:
                continue
            rest = low[at + len(p) :].lstrip(": ")
            if rest.startswith(_REFUSALS):
                return msg
            about.append(msg)
            break
    if about:
        return about[0]
    if not produced:
        return f"this version of the analysis does not produce the {what}"
    return f"the analysis could not produce the {what} for this log"


def replay_from_whatif(result: WhatIfResult, log_start_s: float | None = None) -> WhatIfReplay | None:
    """The what-if replay's time histories from the simulator's result (None without a PCD run).

    ``log_start_s`` is the log time of the replay's start, or None where the replay is not a
    stretch of the log. [s]
    """
    a, b = result.without_pcd, result.with_pcd
    if b is None or a.time_s.shape != b.time_s.shape:
        return None
    others = tuple(
        (r.name, r.run.pitch_rad)
        for r in result.runs
        if r.name != "pcd" and r.run.pitch_rad.shape == a.time_s.shape
    )
    return WhatIfReplay(
        time_s=a.time_s,
        target_rad=a.target_rad,
        without_pcd_rad=a.pitch_rad,
        with_pcd_rad=b.pitch_rad,
        log_start_s=log_start_s,
        correctors=others,
    )


def _ratio(v: float | None) -> float:
    return math.nan if v is None else float(v)


def whatif_summary(prediction: Any) -> WhatIfSummary | None:
    """The what-if card's content from the typed what-if of ``analyse``
    (:class:`pio_inspect.whatif.replay.WhatIfPrediction`); None where it did not run."""
    res = getattr(prediction, "result", None)
    if prediction is None or not getattr(prediction, "run", False) or not isinstance(res, WhatIfResult):
        return None
    without, with_ = res.without_pcd.verdict, res.with_pcd
    rows = tuple(
        CorrectorRow(
            name=r.name,
            label=r.compensator.label,
            pio=r.pio,
            diverged=r.diverged,
            amplitude_rad=r.amplitude_deg * _RAD,
            frequency_rad_s=r.frequency_rad_s,
            suppression_ratio=_ratio(r.suppression_ratio),
            tracking_error_ratio=_ratio(r.tracking_error_ratio),
            note=r.note,
        )
        for r in res.runs
    )
    pcd = prediction.pcd
    return WhatIfSummary(
        t1_s=pcd.t1_s,
        t2_s=pcd.t2_s,
        k=pcd.k,
        pio_without=bool(without.pio),
        pio_with=None if with_ is None else bool(with_.verdict.pio),
        amplitude_without_rad=without.amplitude_deg * _RAD,
        amplitude_with_rad=math.nan if with_ is None else with_.verdict.amplitude_deg * _RAD,
        suppression_ratio=_ratio(res.suppression_ratio),
        pcd_source=str(prediction.pcd_source),
        task=str(prediction.task),
        task_timed=prediction.task_timed,
        notes=tuple(str(n) for n in prediction.notes),
        correctors=rows,
        best=res.best or "",
        best_reason=res.best_reason,
    )


def episode_row(e: Episode) -> EpisodeRow:
    """The report's row of a detected episode (degrees to radians)."""
    return EpisodeRow(
        start_s=e.start_s,
        end_s=e.end_s,
        frequency_rad_s=e.frequency_rad_s,
        amplitude_rad=e.amplitude_deg * _RAD,
        phase_rad=e.phase_deg * _RAD,
        rate_saturated_fraction=e.rate_saturated_fraction,
        severity=str(e.severity),
        category=str(e.category or ""),
        detectors=tuple(e.detectors),
        mode=str(e.mode or ""),
        notes=tuple(n for n in e.notes if n),
    )


def saturation_summary(s: SaturationReport) -> RateSaturationSummary:
    """The report's view of the rate-saturation report (None limits as NaN)."""
    rad = s.rate_limit_rad_s
    return RateSaturationSummary(
        rate_limit_rad_s=math.nan if rad is None else rad,
        estimated=s.estimated,
        saturated_fraction=s.saturated_fraction,
        intervals_s=tuple(s.intervals_s),
        rate_limit_per_s=math.nan if s.rate_limit_per_s is None else s.rate_limit_per_s,
        unit=s.unit or "rad",
    )


def _set_aside(rejected: Iterable[Rejection]) -> tuple[SetAsideInterval, ...]:
    return tuple(
        SetAsideInterval(r.start_s, r.end_s, r.frequency_rad_s, r.reason)
        for r in rejected
        if math.isfinite(r.start_s) and math.isfinite(r.end_s)
    )


def assemble_report_input(
    record: LogRecord,
    *,
    messages: Sequence[str],
    produced: frozenset[str],
    axis: Literal["pitch", "roll"] = "pitch",
    pilot: PilotModelFit | None = None,
    pilot_windows: tuple[PilotModelFit, ...] = (),
    vehicle: VehicleModelFit | None = None,
    saturation: RateSaturationSummary | None = None,
    episodes: tuple[EpisodeRow, ...] | None = None,
    detection_supported: bool | None = None,
    detection_reason: str = "",
    set_aside: tuple[SetAsideInterval, ...] = (),
    whatif: WhatIfSummary | None = None,
    whatif_refusal: str | None = None,
    runs: WhatIfResult | None = None,
    replay_log_start_s: float | None = None,
    flight_events: tuple[FlightEvent, ...] | None = None,
    flight_events_not_examined: tuple[tuple[str, str], ...] = (),
    headline: Headline | None = None,
    clock: Clock | None = None,
    tool_version: str = "",
    kp_unit: str = "",
    kp_deg_per_deg: float = math.nan,
    airspeed_m_s: float | None = None,
) -> ReportInput:
    """The :class:`ReportInput` of an analysis's parts, with the reason for every missing one.

    Parameters
    ----------
    record
        The log as read.
    messages
        The analysis's diagnostics (the record's ledger and the analysis's notes), as messages.
    produced
        The parts this analysis produces at all (``"pilot_model"``, ``"whatif"``, ...): a part
        outside it is "not produced by this version", inside it "could not be produced".
    detection_supported
        Whether the detectors ran (None: not known); where they did not, the episodes are "not
        looked", not "none", and ``detection_reason`` says why.
    whatif_refusal
        Why the typed what-if did not run (None: no typed what-if was given).
    runs, replay_log_start_s
        The simulator's what-if runs for the replay chart, and the log time of their start. [s]
    kp_unit, kp_deg_per_deg
        The pilot gain's unit and its value in the paper's units. [deg/deg]
    airspeed_m_s
        The log's airspeed over the window, for the PIO criteria (None: none in the log). [m/s]
    """
    missing: dict[Section, str] = {}

    def why(key: str, what: str) -> str:
        return missing_reason(messages, key, what, produced=key in produced)

    if pilot is None:
        missing["pilot_model"] = why("pilot_model", "pilot model")
    if vehicle is None:
        missing["vehicle_model"] = why("vehicle_model", "vehicle model")
    if saturation is None:
        missing["rate_saturation"] = why("rate_saturation", "rate saturation")
    if detection_supported is False:
        # the detectors did not run: an empty list of episodes means "not looked", not "none"
        episodes = None
        missing["episodes"] = detection_reason or why("detection", "detection")
    elif episodes is None:
        missing["episodes"] = why("episodes", "episode detection")
    if whatif is None and whatif_refusal is not None:
        missing["whatif"] = f"what-if: not run, {whatif_refusal or 'the what-if did not run'}"
    elif whatif is None:
        missing["whatif"] = why("whatif", "what-if prediction")
    if pilot is None or vehicle is None:
        missing["bode"] = "needs the identified pilot and vehicle models"
        missing["nyquist"] = "needs the identified pilot and vehicle models"
        if pilot is None and vehicle is None:
            missing["bode"] = "needs an identified pilot or vehicle model"
    if pilot is None:
        missing["pilot_fit"] = "needs an identified pilot model"
    replay = None if runs is None else replay_from_whatif(runs, replay_log_start_s)
    if replay is None and "whatif" in missing and whatif_refusal is not None:
        missing["whatif_replay"] = missing["whatif"]
    elif replay is None:
        missing["whatif_replay"] = (
            "the what-if has no run with the PCD"
            if runs is not None
            else "the analysis did not run the what-if replay"
        )
    missing.setdefault("bandwidth", "needs an identified vehicle model")
    # the analysis's own diagnostics (the record's are shown from the record itself)
    known = {d.message for d in record.diagnostics}
    notes = [m for m in messages if m and m not in known]
    if detection_supported and detection_reason:
        notes.append(f"detection: {detection_reason}")
    if whatif is not None:
        notes.extend(f"what-if: {n}" for n in whatif.notes)
    return ReportInput(
        record=record,
        notes=tuple(dict.fromkeys(notes)),
        axis=axis,
        episodes=episodes,
        set_aside=set_aside,
        pilot_model=pilot,
        pilot_windows=pilot_windows,
        vehicle_model=vehicle,
        rate_saturation=saturation,
        whatif=whatif,
        whatif_replay=replay,
        missing=missing,
        tool_version=tool_version,
        flight_events=flight_events,
        flight_events_not_examined=flight_events_not_examined,
        headline=headline,
        clock=clock or Clock(),
        kp_unit=kp_unit,
        kp_deg_per_deg=kp_deg_per_deg,
        airspeed_m_s=airspeed_m_s,
    )


#: Every part the typed analysis produces (a part it leaves out "could not be produced").
_PRODUCED = frozenset(
    ("pilot_model", "vehicle_model", "rate_saturation", "episodes", "detection", "whatif")
)


def report_input_from_analysis(
    record: LogRecord,
    result: Any,
    *,
    tool_version: str = "",
    clock: Clock | None = None,
    headline: Headline | None = None,
) -> ReportInput:
    """A :class:`ReportInput` from a record and its :class:`~pio_inspect.analysis.AnalysisResult`.

    Parameters
    ----------
    record
        The log as read.
    result
        Its analysis (the fits, episodes, what-if and flight events are used as they are).
    tool_version
        Shown in the footer.
    clock
        How times are shown; the result's log clock when None.
    headline
        The verdict line (:func:`pio_inspect.events.headline.headline`), where known.
    """
    detection = result.detection
    prediction = result.whatif
    runs = getattr(prediction, "result", None) if prediction is not None else None
    pilot: PilotModelFit | None = result.pilot_model
    paper = None if pilot is None else result.kp_deg_per_deg(pilot.params.kp)
    events = result.flight_events
    shown = clock or Clock(result.time_origin_s, result.time_origin_clock)
    return assemble_report_input(
        record,
        # the notes' times on the report's clock, like every other time in it
        messages=[shown.text(d.timed or d.message) for d in result.diagnostics],
        produced=_PRODUCED,
        axis="roll" if result.axis == "roll" else "pitch",
        pilot=pilot,
        pilot_windows=tuple(result.pilot_windows),
        vehicle=result.vehicle_model,
        saturation=None
        if result.rate_saturation is None
        else saturation_summary(result.rate_saturation),
        episodes=tuple(episode_row(e) for e in result.episodes),
        detection_supported=detection is not None and bool(detection.supported),
        detection_reason="" if detection is None else str(detection.reason or ""),
        set_aside=() if detection is None else _set_aside(detection.rejected),
        whatif=whatif_summary(prediction),
        whatif_refusal=None
        if prediction is None
        else str(getattr(prediction, "reason", "") or "the what-if did not run"),
        runs=runs if isinstance(runs, WhatIfResult) else None,
        replay_log_start_s=None if prediction is None else prediction.log_start_s,
        flight_events=None if events is None else tuple(events.events),
        flight_events_not_examined=tuple(result.flight_events_not_examined),
        headline=headline,
        clock=shown,
        tool_version=tool_version,
        kp_unit=result.kp_unit,
        kp_deg_per_deg=math.nan if paper is None else float(paper),
        airspeed_m_s=getattr(result, "airspeed_m_s", None),
    )
