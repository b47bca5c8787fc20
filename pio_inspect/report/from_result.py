"""Build a :class:`ReportInput` from a log record and the ``analyse --json`` document.

The document's names are the contract of docs/json.md (``pilot_model``, ``vehicle_model``,
``rate_saturation``, ``episodes``, ``whatif``; degrees where the name says ``_deg``). Reading the
document rather than the analysis objects keeps the report working while those objects change:
whatever is absent or malformed becomes "not available" with a reason, never an exception.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from typing import Any, Literal

from parsers import LogRecord

from ..clock import Clock
from ..events.headline import Headline
from ..events.model import EVENT_KINDS, FlightEvent
from ..whatif.result import WhatIfResult
from .model import (
    CorrectorRow,
    EpisodeRow,
    PilotModelSummary,
    PilotWindow,
    RateSaturationSummary,
    ReportInput,
    Section,
    SetAsideInterval,
    VehicleModelSummary,
    WhatIfReplay,
    WhatIfSummary,
)

__all__ = [
    "replay_from_whatif",
    "replay_log_start_s",
    "report_input_from_result",
    "whatif_summary",
]

_RAD = math.pi / 180.0


def _float(d: Mapping[str, Any], key: str, default: float = float("nan")) -> float:
    v = d.get(key)
    if isinstance(v, bool) or not isinstance(v, int | float):
        return default
    return float(v)


def _items(v: Any) -> tuple[Any, ...]:
    """The elements of a JSON array, or none when ``v`` is not one."""
    return tuple(v) if isinstance(v, list | tuple) else ()


def _pair(v: Any) -> tuple[float, float] | None:
    if (
        isinstance(v, list | tuple)
        and len(v) == 2
        and all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)
    ):
        return float(v[0]), float(v[1])
    return None


def _pilot(d: Any) -> PilotModelSummary | None:
    if not isinstance(d, Mapping):
        return None
    kp, tl, ti, tau = (_float(d, k) for k in ("kp", "tl_s", "ti_s", "tau_s"))
    if not all(math.isfinite(v) for v in (kp, tl, ti, tau)):
        return None
    return PilotModelSummary(
        kp=kp,
        tl_s=tl,
        ti_s=ti,
        tau_s=tau,
        vaf=_float(d, "vaf"),
        crossover_rad_s=_float(d, "crossover_rad_s"),
        phase_margin_rad=_float(d, "phase_margin_deg") * _RAD,
        window_s=_pair(d.get("window_s")),
        confidence_label=str(d.get("confidence") or "")[:20],
        kp_unit=str(d.get("kp_unit") or "")[:10],
        kp_deg_per_deg=_float(d, "kp_deg_per_deg"),
    )


def _windows(v: Any) -> tuple[PilotWindow, ...]:
    out = []
    for w in _items(v):
        if not isinstance(w, Mapping):
            continue
        span, kp = _pair(w.get("window_s")), _float(w, "kp")
        if span is None or not (math.isfinite(kp) and all(math.isfinite(x) for x in span)):
            continue
        out.append(PilotWindow(span[0], span[1], kp, str(w.get("confidence") or "")[:20]))
    return tuple(out)


def _coeffs(v: Any) -> tuple[float, ...] | None:
    if not isinstance(v, list | tuple) or not v:
        return None
    if not all(isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) for x in v):
        return None
    return tuple(float(x) for x in v)


def _vehicle(d: Any) -> VehicleModelSummary | None:
    if not isinstance(d, Mapping):
        return None
    num, den = _coeffs(d.get("num")), _coeffs(d.get("den"))
    if num is None or den is None or den[0] == 0:
        return None
    tau_a = _float(d, "actuator_time_constant_s")
    return VehicleModelSummary(
        num=num,
        den=den,
        delay_s=_float(d, "delay_s", 0.0),
        vaf=_float(d, "vaf"),
        actuator_time_constant_s=tau_a if math.isfinite(tau_a) and tau_a > 0 else None,
    )


def _saturation(d: Any) -> RateSaturationSummary | None:
    if not isinstance(d, Mapping):
        return None
    intervals = tuple(p for p in (_pair(v) for v in _items(d.get("intervals_s"))) if p is not None)
    return RateSaturationSummary(
        rate_limit_rad_s=_float(d, "rate_limit_deg_s") * _RAD,
        estimated=bool(d.get("estimated", False)),
        saturated_fraction=_float(d, "saturated_fraction"),
        intervals_s=intervals,
        rate_limit_per_s=_float(d, "rate_limit_per_s"),
        unit=str(d.get("unit") or "rad"),
    )


def _episodes(v: Any) -> tuple[EpisodeRow, ...] | None:
    if not isinstance(v, list | tuple):
        return None
    rows = []
    for e in v:
        if not isinstance(e, Mapping):
            continue
        start, end = _float(e, "start_s"), _float(e, "end_s")
        if not (math.isfinite(start) and math.isfinite(end)):
            continue
        detectors = e.get("detectors") or ()
        rows.append(
            EpisodeRow(
                start_s=start,
                end_s=end,
                frequency_rad_s=_float(e, "frequency_rad_s"),
                amplitude_rad=_float(e, "amplitude_deg") * _RAD,
                phase_rad=_float(e, "phase_deg") * _RAD,
                rate_saturated_fraction=_float(e, "rate_saturated_fraction"),
                severity=str(e.get("severity") or ""),
                category=str(e.get("category") or ""),
                detectors=tuple(str(x) for x in detectors)
                if isinstance(detectors, list | tuple)
                else (),
                mode=str(e.get("mode") or ""),
                notes=tuple(str(n) for n in _items(e.get("notes")) if n),
            )
        )
    return tuple(rows)


def _set_aside(detection: Any) -> tuple[SetAsideInterval, ...]:
    if not isinstance(detection, Mapping):
        return ()
    out = []
    for r in _items(detection.get("rejected")):
        if not isinstance(r, Mapping):
            continue
        start, end = _float(r, "start_s"), _float(r, "end_s")
        if math.isfinite(start) and math.isfinite(end):
            out.append(
                SetAsideInterval(start, end, _float(r, "frequency_rad_s"), str(r.get("reason") or ""))
            )
    return tuple(out)


def _whatif(d: Any) -> WhatIfSummary | None:
    if not isinstance(d, Mapping):
        return None
    pcd = d.get("pcd")
    without, with_ = d.get("without_pcd"), d.get("with_pcd")
    if (
        not isinstance(pcd, Mapping)
        or not isinstance(without, Mapping)
        or not isinstance(with_, Mapping)
    ):
        return None

    def pio(x: Mapping[str, Any]) -> bool | None:
        v = x.get("pio")
        return v if isinstance(v, bool) else None

    return WhatIfSummary(
        t1_s=_float(pcd, "t1_s"),
        t2_s=_float(pcd, "t2_s"),
        k=_float(pcd, "k", 1.0),
        pio_without=pio(without),
        pio_with=pio(with_),
        amplitude_without_rad=_float(without, "amplitude_deg") * _RAD,
        amplitude_with_rad=_float(with_, "amplitude_deg") * _RAD,
        suppression_ratio=_float(d, "suppression_ratio"),
        pcd_source=str(d.get("pcd_source") or ""),
        task=str(d.get("task") or ""),
        notes=tuple(str(n) for n in _items(d.get("notes")) if n),
    )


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


def _reason(doc: Mapping[str, Any], key: str, what: str) -> str:
    """Why ``key`` is missing: the analysis's own note about it if it has one, else a sentence.

    Of the notes naming the part, the one that refuses it ("pilot model: no fit, the model
    explains only 17% ...") is the reason; the others (resampling, sign conventions) are
    context, and the first of them is shown only where no note refuses the part.
    """
    prefixes = _NOTE_PREFIXES.get(key, (key,))
    about: list[str] = []
    for diag in _items(doc.get("diagnostics")):
        if isinstance(diag, Mapping):
            msg = str(diag.get("message", ""))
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
    if key not in doc:
        return f"this version of the analysis does not produce the {what}"
    return f"the analysis could not produce the {what} for this log"


def replay_from_whatif(result: WhatIfResult, log_start_s: float | None = None) -> WhatIfReplay | None:
    """The what-if replay's time histories from the simulator's result (None without a PCD run).

    ``log_start_s`` is the log time of the replay's start (:func:`replay_log_start_s`), or None
    where the replay is not a stretch of the log. [s]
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
        notes=tuple(str(n) for n in prediction.notes),
        correctors=rows,
        best=res.best or "",
        best_reason=res.best_reason,
    )


_TASK_SPAN = re.compile(r"(\d+(?:\.\d+)?)-(\d+(?:\.\d+)?) s\b")


def replay_log_start_s(whatif: Any, duration_s: float) -> float | None:
    """The log time at which the what-if replay starts, from the ``whatif`` document.

    Its ``log_start_s`` where present (and a finite number). Otherwise (older documents): the
    replay of a log stretch names it in its task (``"log target 29-78 s ..."``, to the second);
    a replay of the worst episode ends where the episode ends, so its start is that end minus the
    replay's duration, kept where it agrees with the task's rounded start (else the task's start).
    None for a replay that is not a stretch of the log (a step input) or a malformed document.

    Parameters
    ----------
    whatif
        The ``whatif`` object of ``analyse --json``.
    duration_s
        Length of the replayed runs. [s]
    """
    if not isinstance(whatif, Mapping):
        return None
    given = whatif.get("log_start_s")
    if isinstance(given, int | float) and not isinstance(given, bool) and math.isfinite(given):
        return float(given)
    # documents written before ``log_start_s`` existed: from the task's span
    m = _TASK_SPAN.search(str(whatif.get("task") or ""))
    if m is None:
        return None
    start, end = float(m.group(1)), float(m.group(2))
    episode = whatif.get("episode")
    span = _pair(episode.get("window_s")) if isinstance(episode, Mapping) else None
    if span is not None and math.isfinite(duration_s) and abs(span[1] - end) <= 1.0:
        exact = span[1] - duration_s
        if abs(exact - start) <= 1.0:
            return exact
    return start


def report_input_from_result(
    record: LogRecord,
    doc: Mapping[str, Any],
    *,
    tool_version: str = "",
    whatif_result: WhatIfResult | None = None,
    whatif_prediction: Any = None,
    clock: Clock | None = None,
    headline: Headline | None = None,
) -> ReportInput:
    """A :class:`ReportInput` from a record and its ``analyse --json`` document.

    Parameters
    ----------
    record
        The log as read.
    doc
        The analysis document (``AnalysisResult.to_dict()``), possibly partial.
    tool_version
        Shown in the footer.
    whatif_result
        The simulator's what-if runs, for the replay plot (None: not available).
    whatif_prediction
        The typed what-if (:class:`pio_inspect.whatif.replay.WhatIfPrediction`): where given,
        the what-if card is built from it rather than from the document.
    clock
        How times are shown; from the document's ``time_origin_s`` when None.
    headline
        The verdict line (:func:`pio_inspect.events.headline.headline`), where known.
    """
    axis_v = doc.get("axis", "pitch")
    axis: Literal["pitch", "roll"] = "roll" if axis_v == "roll" else "pitch"
    missing: dict[Section, str] = {}
    pilot = _pilot(doc.get("pilot_model"))
    if pilot is None:
        missing["pilot_model"] = _reason(doc, "pilot_model", "pilot model")
    vehicle = _vehicle(doc.get("vehicle_model"))
    if vehicle is None:
        missing["vehicle_model"] = _reason(doc, "vehicle_model", "vehicle model")
    sat = _saturation(doc.get("rate_saturation"))
    if sat is None:
        missing["rate_saturation"] = _reason(doc, "rate_saturation", "rate saturation")
    episodes = _episodes(doc.get("episodes"))
    detection = doc.get("detection", {})
    if "detection" in doc and not (isinstance(detection, Mapping) and detection.get("supported")):
        # the detectors did not run: an empty list of episodes means "not looked", not "none"
        episodes = None
        why = detection.get("reason") if isinstance(detection, Mapping) else None
        missing["episodes"] = str(why) if why else _reason(doc, "detection", "detection")
    elif episodes is None:
        missing["episodes"] = _reason(doc, "episodes", "episode detection")
    if whatif_prediction is not None:
        whatif = whatif_summary(whatif_prediction)
        if whatif is None:
            why = str(getattr(whatif_prediction, "reason", "") or "the what-if did not run")
            missing["whatif"] = f"what-if: not run, {why}"
    else:
        whatif = _whatif(doc.get("whatif"))
    if whatif is None and "whatif" not in missing:
        missing["whatif"] = _reason(doc, "whatif", "what-if prediction")
    if pilot is None or vehicle is None:
        missing["bode"] = "needs the identified pilot and vehicle models"
        missing["nyquist"] = "needs the identified pilot and vehicle models"
        if pilot is None and vehicle is None:
            missing["bode"] = "needs an identified pilot or vehicle model"
    if pilot is None:
        missing["pilot_fit"] = "needs an identified pilot model"
    replay = None
    if whatif_result is not None:
        t = whatif_result.without_pcd.time_s
        length = float(t[-1] - t[0]) if t.size else float("nan")
        replay = replay_from_whatif(whatif_result, replay_log_start_s(doc.get("whatif"), length))
    if replay is None and "whatif" in missing and whatif_prediction is not None:
        missing["whatif_replay"] = missing["whatif"]
    elif replay is None:
        missing["whatif_replay"] = (
            "the what-if has no run with the PCD"
            if whatif_result is not None
            else "the analysis did not run the what-if replay"
        )
    missing.setdefault("bandwidth", "needs an identified vehicle model")
    # the analysis's own diagnostics (the record's are shown from the record itself)
    known = {d.message for d in record.diagnostics}
    messages = [
        str(d.get("message"))
        for d in _items(doc.get("diagnostics"))
        if isinstance(d, Mapping) and d.get("message") and str(d.get("message")) not in known
    ]
    if isinstance(detection, Mapping) and detection.get("supported") and detection.get("reason"):
        messages.append(f"detection: {detection.get('reason')}")
    if whatif is not None:
        messages.extend(f"what-if: {n}" for n in whatif.notes)
    notes = tuple(dict.fromkeys(messages))
    if clock is None:
        origin = doc.get("time_origin_s")
        clock = Clock(
            float(origin) if isinstance(origin, (int, float)) else None,
            str(doc.get("time_origin_clock") or ""),
        )
    return ReportInput(
        record=record,
        notes=notes,
        axis=axis,
        episodes=episodes,
        set_aside=_set_aside(detection),
        pilot_model=pilot,
        pilot_windows=_windows(doc.get("pilot_windows")),
        vehicle_model=vehicle,
        rate_saturation=sat,
        whatif=whatif,
        whatif_replay=replay,
        missing=missing,
        tool_version=tool_version,
        flight_events=_flight_events(doc.get("flight_events")),
        headline=headline,
        clock=clock,
        airspeed_m_s=_positive(doc.get("airspeed_m_s")),
    )


def _positive(raw: Any) -> float | None:
    """A positive finite number from the document, else None."""
    if isinstance(raw, bool) or not isinstance(raw, (int, float)):
        return None
    v = float(raw)
    return v if math.isfinite(v) and v > 0 else None


def _flight_events(raw: Any) -> tuple[FlightEvent, ...] | None:
    """The document's ``flight_events`` back as :class:`FlightEvent` (bad entries left out)."""
    if not isinstance(raw, list):
        return None
    out: list[FlightEvent] = []
    for d in raw:
        if not isinstance(d, Mapping):
            continue
        kind, sev = d.get("kind"), d.get("severity")
        a, b = d.get("start_s"), d.get("end_s")
        if kind not in EVENT_KINDS or sev not in ("warn", "fail"):
            continue
        if not (isinstance(a, (int, float)) and isinstance(b, (int, float))):
            continue
        ev = d.get("evidence")
        out.append(
            FlightEvent(
                kind,
                float(a),
                float(b),
                sev,
                str(d.get("text", "")),
                dict(ev) if isinstance(ev, Mapping) else {},
            )
        )
    return tuple(out)
