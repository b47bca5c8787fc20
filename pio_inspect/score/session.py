"""Score one session from its log record and its analysis."""

from __future__ import annotations

import math
from dataclasses import replace
from functools import partial

from parsers import LogRecord
from parsers.record import FloatArray

from ..analysis import AXIS_SIGNALS, AnalysisResult
from ..clock import Clock
from ..identify.grid import GridError, common_grid
from .model import (
    COMPOSITE_CAP_BY_RATING,
    LOSS_OF_CONTROL_CAP,
    PILOT_SUBSCORES,
    PIO_TENDENCY_CAP_BY_RATING,
    SUBSCORE_NAMES,
    WEIGHTS,
    SessionScore,
    SubScore,
)
from .rating import pio_rating
from .subscores import (
    STILL_STICK_RMS,
    aggressiveness_score,
    pilot_model_score,
    pilot_out_of_loop,
    pio_tendency_score,
    rate_saturation_score,
    tracking_score,
)

__all__ = ["cap_by_loss_of_control", "cap_by_rating", "composite", "score_session", "why_no_detection"]

_GRID_RATE_HZ = 50.0


def composite(
    subscores: tuple[SubScore, ...],
    weights: dict[str, float] | None = None,
    basis: tuple[str, ...] | None = None,
) -> float:
    """Weighted mean of the available sub-scores (weights renormalised); NaN when none is.

    ``basis`` restricts the mean to those sub-scores (a ranking's common set); one of them
    missing from ``subscores`` makes the result NaN, since the score would rest on less.
    """
    w = WEIGHTS if weights is None else weights
    values = {s.name: s.value for s in subscores}
    names = [n for n in SUBSCORE_NAMES if values.get(n) is not None] if basis is None else basis
    if any(values.get(n) is None for n in names):
        return math.nan
    pairs = [(w[n], float(values[n] or 0.0)) for n in names if n in w]
    total = sum(p for p, _ in pairs)
    if total <= 0:
        return math.nan
    return sum(p * v for p, v in pairs) / total


def cap_by_rating(score: float, rating: int | None) -> tuple[float, str]:
    """The composite held under :data:`COMPOSITE_CAP_BY_RATING`, and a note when it was capped."""
    cap = COMPOSITE_CAP_BY_RATING.get(rating) if rating is not None else None
    if cap is None or not math.isfinite(score) or score <= cap:
        return score, ""
    return cap, (
        f"capped at {cap:.0f} by PIO rating {rating}; the sub-scores' weighted mean was {score:.1f}"
    )


def cap_by_loss_of_control(score: float, lost_at_s: float | None, when: str = "") -> tuple[float, str]:
    """The composite held under :data:`LOSS_OF_CONTROL_CAP` when control was lost, and why.

    ``when`` is the loss's time as the text shows it (``"227.6 s (log 239.1 s)"``, the session's
    :class:`~pio_inspect.clock.Clock`; from t = 0 where not given).
    """
    if lost_at_s is None or not math.isfinite(score) or score <= LOSS_OF_CONTROL_CAP:
        return score, ""
    return LOSS_OF_CONTROL_CAP, (
        f"capped at {LOSS_OF_CONTROL_CAP:.0f}: control was lost at {when or Clock().at(lost_at_s)} (the "
        f"loss_of_control flight event); the sub-scores' weighted mean was {score:.1f}"
    )


def _cap_tendency(sub: SubScore, rating: int) -> SubScore:
    cap = PIO_TENDENCY_CAP_BY_RATING.get(rating)
    if cap is None or sub.value is None or sub.value <= cap:
        return sub
    evidence = {**sub.evidence, "uncapped_value": sub.value, "capped_by_rating": rating}
    note = (
        f" Capped at {cap:.0f} (from {sub.value:.0f}) because the oscillation rates {rating} on "
        "the PIO scale: its share of the session alone understates it."
    )
    return replace(sub, value=cap, evidence=evidence, explanation=sub.explanation + note)


def why_no_detection(result: AnalysisResult) -> str:
    """Why detection was not possible: its own reason, else the analysis notes that say why it
    never ran (missing signals, an empty window)."""
    detection = result.detection
    if detection is not None and detection.reason:
        return detection.reason
    notes = [
        d.message
        for d in result.diagnostics
        if not d.damage and d.message.startswith(("no ", "the analysis window"))
    ]
    return "detection did not run: " + " ".join(notes)[:300] if notes else "detection did not run"


def _stick(
    record: LogRecord, name: str, start: float, end: float
) -> tuple[FloatArray | None, float, str]:
    """The stick on a grid, its step and, when there is none, why."""
    if name not in record.signals:
        return None, 1.0 / _GRID_RATE_HZ, f"the log has no stick signal ({name})"
    try:
        g = common_grid(
            {name: record.signals[name]},
            start_s=start,
            end_s=end,
            max_rate_hz=_GRID_RATE_HZ,
            min_duration_s=5.0,
        )
    except GridError as exc:
        return None, 1.0 / _GRID_RATE_HZ, f"the stick signal ({name}) cannot be used: {exc}"
    return g.values[name], g.dt_s, ""


def _still_rms(record: LogRecord, name: str) -> float:
    """The untouched-stick threshold for this stick's unit (normalised sticks only)."""
    sig = record.signals.get(name)
    return STILL_STICK_RMS if sig is not None and sig.unit == "1" else 0.0


def score_session(
    record: LogRecord, result: AnalysisResult, *, pilot: str, content_hash: str = ""
) -> SessionScore:
    """Sub-scores, PIO rating estimate and composite of one session.

    The composite is null when detection could not run (no PIO evidence) or when none of
    :data:`PILOT_SUBSCORES` could be measured (nothing the pilot did is in the log); it is held
    under :data:`COMPOSITE_CAP_BY_RATING` at PIO ratings 4-6, and the PIO-tendency sub-score under
    :data:`PIO_TENDENCY_CAP_BY_RATING`.

    Parameters
    ----------
    record
        The log as :func:`parsers.read_log` returned it.
    result
        Its analysis (:func:`pio_inspect.analysis.analyse_record`).
    pilot
        The pilot's name.
    content_hash
        SHA-256 of the log's bytes, for the history.
    """
    names = AXIS_SIGNALS[result.axis]
    start, end = result.window_s
    target = attitude = None
    dt_t = 1.0 / _GRID_RATE_HZ
    wanted = [n for n in (names.target, names.attitude) if n in record.signals]
    if len(wanted) == 2:
        try:
            g = common_grid(
                {n: record.signals[n] for n in wanted},
                start_s=start,
                end_s=end,
                max_rate_hz=_GRID_RATE_HZ,
                min_duration_s=5.0,
            )
        except GridError:
            pass
        else:
            target, attitude, dt_t = g.values[names.target], g.values[names.attitude], g.dt_s
    tracking = tracking_score(target, attitude, dt_t)
    stick, dt_s, stick_why = _stick(record, names.stick, start, end)
    detection = result.detection
    supported = detection is not None and detection.supported
    coached, aside = pilot_out_of_loop(tuple(result.episodes), result.axis)
    subs = {
        "tracking": tracking,
        "pilot_model": pilot_model_score(result.pilot_model),
        "pio_tendency": pio_tendency_score(
            coached,
            result.window_s,
            supported,
            "" if supported else why_no_detection(result),
            set_aside=aside,
            axis=result.axis,
        ),
        "aggressiveness": aggressiveness_score(
            stick, dt_s, missing_reason=stick_why, still_rms=_still_rms(record, names.stick)
        ),
        "rate_saturation": rate_saturation_score(result.rate_saturation),
    }
    pm = result.pilot_model.phase_margin_deg if result.pilot_model is not None else None
    sat = result.rate_saturation.saturated_fraction if result.rate_saturation is not None else None
    loc = result.flight_events.loss_of_control if result.flight_events is not None else None
    lost_at = None if loc is None else loc.start_s
    base = partial(
        SessionScore,
        file=result.file,
        pilot=pilot,
        content_hash=content_hash,
        duration_s=float(result.duration_s),
        loss_of_control_s=lost_at,
    )
    if not supported:
        # Without the PIO evidence neither the rating nor a composite would mean anything.
        why = why_no_detection(result)
        return base(
            score=math.nan,
            pio_rating=None,
            pio_rating_reason=f"not rated: the log cannot show oscillations: {why}",
            subscores=tuple(subs[n] for n in SUBSCORE_NAMES),
            score_reason=f"not scored: PIO detection was not possible: {why}",
        )
    rating, reason = pio_rating(coached, result.window_s, phase_margin_deg=pm, saturated_fraction=sat)
    if aside:
        n = len(aside)
        modes = ", ".join(dict.fromkeys(e.mode or "" for e in aside))
        reason += (
            f"; {n} oscillation{'s' if n != 1 else ''} in {modes} set aside: the pilot was not in "
            "the attitude loop there"
        )
    subs["pio_tendency"] = _cap_tendency(subs["pio_tendency"], rating)
    ordered = tuple(subs[n] for n in SUBSCORE_NAMES)
    if all(subs[n].value is None for n in PILOT_SUBSCORES):
        return base(
            score=math.nan,
            pio_rating=rating,
            pio_rating_reason=reason,
            subscores=ordered,
            score_reason="not scored: nothing the pilot did could be measured: no tracking, no "
            "pilot-model fit, no stick activity (see the sub-scores)",
        )
    basis = tuple(n for n in SUBSCORE_NAMES if subs[n].value is not None)
    score, note = cap_by_rating(composite(ordered), rating)
    when = (
        Clock(result.time_origin_s, result.time_origin_clock).at(lost_at) if lost_at is not None else ""
    )
    score, lost_note = cap_by_loss_of_control(score, lost_at, when)
    return base(
        score=score,
        pio_rating=rating,
        pio_rating_reason=reason,
        subscores=ordered,
        score_basis=basis,
        score_reason="; ".join(n for n in (lost_note, note) if n),
    )
