"""A report of a saved ``analyse --json`` document: the thin adapter where there is no typed result.

Every report the tool makes itself (``analyse --report``, ``batch``, ``watch --report``) is built
from the typed :class:`~pio_inspect.analysis.AnalysisResult` by :mod:`.from_analysis`. This module
serves a document read back from disk (a user's saved ``--json`` output, the report tests' hostile
documents): it reads the document's names (docs/json.md: ``pilot_model``, ``vehicle_model``,
``rate_saturation``, ``episodes``, ``whatif``; degrees where the name says ``_deg``) into the same
types, the analysis's own fits among them, and hands them to the same
:func:`~pio_inspect.report.from_analysis.assemble_report_input`. Whatever is absent or malformed
becomes "not available" with a reason, never an exception.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, Literal

from parsers import LogRecord

from ..clock import Clock
from ..events.headline import Headline
from ..events.model import EVENT_KINDS, FlightEvent
from ..identify.pilot import PilotModelFit
from ..identify.vehicle import ActuatorFit, VehicleModelFit
from ..loop.actuator import Actuator
from ..loop.pilot import Pilot
from ..loop.vehicle import Vehicle
from ..whatif.result import WhatIfResult
from .from_analysis import assemble_report_input, replay_from_whatif, whatif_summary
from .model import (
    CorrectorRow,
    EpisodeRow,
    RateSaturationSummary,
    ReportInput,
    SetAsideInterval,
    WhatIfSummary,
    task_span,
)

__all__ = [
    "replay_from_whatif",
    "replay_log_start_s",
    "report_input_from_result",
    "whatif_summary",
]

_RAD = math.pi / 180.0
_NAN_PILOT = Pilot(math.nan, math.nan, math.nan, math.nan)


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


def _optional(d: Mapping[str, Any], key: str) -> float | None:
    v = _float(d, key)
    return v if math.isfinite(v) else None


def _confidence(word: Any, vaf: float) -> Literal["high", "medium", "low"]:
    """The document's confidence word, else the identification's rule on the VAF (>= 0.8 high,
    >= 0.5 medium)."""
    if word == "high" or word == "medium" or word == "low":
        return word  # type: ignore[no-any-return]
    return "high" if vaf >= 0.8 else ("medium" if vaf >= 0.5 else "low")


def _pilot_fit(d: Any, *, window_keys: bool = False) -> PilotModelFit | None:
    """A pilot fit from its document (``kp`` and, for a main fit, every parameter finite; the
    rest may be missing)."""
    if not isinstance(d, Mapping):
        return None
    kp, tl, ti, tau = (_float(d, k) for k in ("kp", "tl_s", "ti_s", "tau_s"))
    span = _pair(d.get("window_s"))
    if window_keys:  # a sliding window: its span and gain are what the report draws
        if span is None or not (math.isfinite(kp) and all(math.isfinite(x) for x in span)):
            return None
    elif not all(math.isfinite(v) for v in (kp, tl, ti, tau)):
        return None
    vaf = _float(d, "vaf")
    method = d.get("method")
    sd = d.get("std")
    std = (
        Pilot(*(_float(sd, k) for k in ("kp", "tl_s", "ti_s", "tau_s")))
        if isinstance(sd, Mapping)
        else _NAN_PILOT
    )
    return PilotModelFit(
        params=Pilot(kp, tl, ti, tau),
        std=std,
        covariance=(),
        vaf=vaf,
        window_s=span or (math.nan, math.nan),
        method=method
        if method in ("frequency-domain", "time-domain", "regulation-fallback")
        else "time-domain",
        confidence=_confidence(d.get("confidence"), vaf),
        response_std_db=_float(d, "response_std_db"),
        response_std_deg=_float(d, "response_std_deg"),
        crossover_rad_s=_optional(d, "crossover_rad_s"),
        phase_margin_deg=_optional(d, "phase_margin_deg"),
    )


def _windows(v: Any) -> tuple[PilotModelFit, ...]:
    fits = (_pilot_fit(w, window_keys=True) for w in _items(v))
    return tuple(f for f in fits if f is not None)


def _coeffs(v: Any) -> tuple[float, ...] | None:
    if not isinstance(v, list | tuple) or not v:
        return None
    if not all(isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) for x in v):
        return None
    return tuple(float(x) for x in v)


def _vehicle_fit(d: Any) -> VehicleModelFit | None:
    """A vehicle fit from its document (its coefficients must be finite)."""
    if not isinstance(d, Mapping):
        return None
    num, den = _coeffs(d.get("num")), _coeffs(d.get("den"))
    if num is None or den is None or den[0] == 0:
        return None
    tau_a = _float(d, "actuator_time_constant_s")
    return VehicleModelFit(
        vehicle=Vehicle(num, den, _float(d, "delay_s", 0.0)),
        vaf=_float(d, "vaf"),
        order="second-order" if d.get("order") == "second-order" else "first-order",
        input_signal=str(d.get("input") or "")[:40],
        window_s=_pair(d.get("window_s")) or (math.nan, math.nan),
        used_fraction=_float(d, "used_fraction"),
        sample_rate_hz=_float(d, "sample_rate_hz"),
        actuator=ActuatorFit(Actuator(tau_a), delay_s=math.nan, gain=math.nan, vaf=math.nan)
        if math.isfinite(tau_a) and tau_a > 0
        else None,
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
        correctors=tuple(r for r in (_corrector(c) for c in _items(d.get("compensators"))) if r),
        best=str(d.get("best") or ""),
        best_reason=str(d.get("best_reason") or ""),
    )


def _corrector(c: Any) -> CorrectorRow | None:
    """One entry of ``whatif.compensators`` (None where it has no name)."""
    if not isinstance(c, Mapping) or not c.get("name"):
        return None
    return CorrectorRow(
        name=str(c.get("name")),
        label=str(c.get("label") or ""),
        pio=c.get("pio") is True,
        diverged=c.get("diverged") is True,
        amplitude_rad=_float(c, "amplitude_deg") * _RAD,
        frequency_rad_s=_float(c, "frequency_rad_s"),
        suppression_ratio=_float(c, "suppression_ratio"),
        tracking_error_ratio=_float(c, "tracking_error_ratio"),
        note=str(c.get("note") or ""),
    )


def _refusal(d: Any) -> str | None:
    """Why a what-if the document says was not run was not run (None where it ran or is absent)."""
    if isinstance(d, Mapping) and d.get("run") is False:
        return str(d.get("reason") or "")
    return None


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
    named = task_span(str(whatif.get("task") or ""))
    if named is None:
        return None
    start, end = named[0], named[1]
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
    clock: Clock | None = None,
    headline: Headline | None = None,
) -> ReportInput:
    """A :class:`ReportInput` from a record and a saved ``analyse --json`` document.

    Where the typed result is at hand, use
    :func:`~pio_inspect.report.from_analysis.report_input_from_analysis` instead.

    Parameters
    ----------
    record
        The log as read.
    doc
        The analysis document (``AnalysisResult.to_dict()`` as JSON gives it back), possibly
        partial or malformed.
    tool_version
        Shown in the footer.
    whatif_result
        The simulator's what-if runs, for the replay plot (None: not available).
    clock
        How times are shown; from the document's ``time_origin_s`` when None.
    headline
        The verdict line (:func:`pio_inspect.events.headline.headline`), where known.
    """
    detection = doc.get("detection", {})
    pilot_doc = doc.get("pilot_model")
    paper = _float(pilot_doc, "kp_deg_per_deg") if isinstance(pilot_doc, Mapping) else math.nan
    replay_start = None
    if whatif_result is not None:
        t = whatif_result.without_pcd.time_s
        length = float(t[-1] - t[0]) if t.size else float("nan")
        replay_start = replay_log_start_s(doc.get("whatif"), length)
    if clock is None:
        origin = doc.get("time_origin_s")
        clock = Clock(
            float(origin) if isinstance(origin, (int, float)) else None,
            str(doc.get("time_origin_clock") or ""),
        )
    supported = isinstance(detection, Mapping) and bool(detection.get("supported"))
    return assemble_report_input(
        record,
        messages=[
            str(d.get("message"))
            for d in _items(doc.get("diagnostics"))
            if isinstance(d, Mapping) and d.get("message")
        ],
        produced=frozenset(k for k in doc if isinstance(k, str)),
        axis="roll" if doc.get("axis", "pitch") == "roll" else "pitch",
        pilot=_pilot_fit(pilot_doc),
        pilot_windows=_windows(doc.get("pilot_windows")),
        vehicle=_vehicle_fit(doc.get("vehicle_model")),
        saturation=_saturation(doc.get("rate_saturation")),
        episodes=_episodes(doc.get("episodes")),
        detection_supported=supported if "detection" in doc else None,
        detection_reason=str(detection.get("reason") or "") if isinstance(detection, Mapping) else "",
        set_aside=_set_aside(detection),
        whatif=_whatif(doc.get("whatif")),
        whatif_refusal=_refusal(doc.get("whatif")),
        runs=whatif_result,
        replay_log_start_s=replay_start,
        flight_events=_flight_events(doc.get("flight_events")),
        flight_events_not_examined=_not_examined(doc.get("flight_events_not_examined")),
        headline=headline,
        clock=clock,
        tool_version=tool_version,
        kp_unit=str(pilot_doc.get("kp_unit") or "")[:10] if isinstance(pilot_doc, Mapping) else "",
        kp_deg_per_deg=paper,
        airspeed_m_s=_positive(doc.get("airspeed_m_s")),
    )


def _positive(raw: Any) -> float | None:
    """A positive finite number from the document, else None."""
    if isinstance(raw, bool) or not isinstance(raw, (int, float)):
        return None
    v = float(raw)
    return v if math.isfinite(v) and v > 0 else None


def _not_examined(raw: Any) -> tuple[tuple[str, str], ...]:
    """The document's ``flight_events_not_examined`` as ``(kind, why)`` (bad entries left out)."""
    return tuple(
        (str(d["kind"]), str(d.get("reason", "")))
        for d in _items(raw)
        if isinstance(d, Mapping) and d.get("kind") in EVENT_KINDS
    )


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
