"""The five sub-scores of a session, each from arrays or typed results (pure functions).

Each function returns a :class:`~pio_inspect.score.model.SubScore` with the numbers behind it and
a sentence a pilot understands. The reference bands and where they come from are in
docs/scoring.md; the mappings from evidence to 0-100 are ours (no published scoring exists), chosen
so that the calm, well-damped pilot of the sample sessions scores high and a diverging one low.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.signal

from parsers.record import FloatArray

from ..detect import Episode
from ..detect.modes import mode_caveat, stick_commands_attitude
from ..identify import PilotModelFit, SaturationReport
from .model import SubScore

__all__ = [
    "CROSSOVER_BAND_RAD_S",
    "DELAY_BAND_S",
    "STILL_STICK_RMS",
    "aggressiveness_score",
    "pilot_model_score",
    "pilot_out_of_loop",
    "pio_tendency_score",
    "rate_saturation_score",
    "set_aside_text",
    "severity_weight",
    "tracking_score",
]

#: McRuer's typical crossover frequencies (docs/sources.md, recalled). [rad/s]
CROSSOVER_BAND_RAD_S = (1.5, 4.0)
#: McRuer's typical effective delays (docs/sources.md, recalled). [s]
DELAY_BAND_S = (0.1, 0.4)
#: A lead above this is a sign of high workload (docs/sources.md: TL "up to 1-2 s"). [s]
LEAD_WORKLOAD_S = 1.0
#: The largest one-sigma uncertainty of the delay that is graded: a third of the band's width
#: (a delay known to +- 0.1 s can still be told inside from outside 0.1-0.4 s). [s]
DELAY_STD_MAX_S = 0.1
#: The same for the lead: half the workload threshold. [s]
LEAD_STD_MAX_S = 0.5
#: Phase margin at or above which the loop counts as well damped (our choice). [deg]
GOOD_PHASE_MARGIN_DEG = 30.0
#: Tracking scores half marks when the in-band error is this share of the in-band target. [-]
TRACKING_HALF_RATIO = 0.5
#: Stick "effective frequency" (rms stick rate over rms stick) scoring full marks, and zero. [rad/s]
CALM_STICK_RAD_S = (2.0, 8.0)
#: Normalised stick rms (full deflection 1) under which the stick counts as untouched: 1% of full
#: deflection, ten times a PWM channel's jitter of one or two microseconds. [-]
STILL_STICK_RMS = 0.01
#: Weighted share of the window in oscillation that scores zero PIO tendency. [-]
PIO_SHARE_ZERO = 1.0
#: Share of the window at the rate limit that scores zero. [-]
SATURATION_SHARE_ZERO = 0.2

_SEVERITY_WEIGHT = {"mild": 0.5, "moderate": 0.75, "severe": 1.0}


def severity_weight(severity: str) -> float:
    """Weight of an episode's time by its severity (mild 0.5, moderate 0.75, severe 1)."""
    return _SEVERITY_WEIGHT.get(severity, 1.0)


def _low_pass(x: FloatArray, dt_s: float, corner_rad_s: float) -> FloatArray:
    nyq = math.pi / dt_s
    if corner_rad_s >= 0.9 * nyq or x.size < 30:
        return x
    sos = scipy.signal.butter(2, corner_rad_s / nyq, output="sos")
    return np.asarray(scipy.signal.sosfiltfilt(sos, x), dtype=float)


def _linear(x: float, full: float, zero: float) -> float:
    """100 at ``x <= full``, 0 at ``x >= zero``, linear between (``full < zero``)."""
    if not math.isfinite(x):
        return 0.0
    return 100.0 * float(np.clip((zero - x) / (zero - full), 0.0, 1.0))


def tracking_score(
    target_rad: FloatArray | None, attitude_rad: FloatArray | None, dt_s: float
) -> SubScore:
    """How closely the attitude followed the target, in the band where a pilot tracks.

    Error and target are low-passed at the top of McRuer's crossover range (4 rad/s, second-order
    Butterworth, zero phase) so that fast remnant is judged by the aggressiveness score, not here;
    the ratio ``r = rms(error) / rms(target)`` maps to ``100 / (1 + (r / 0.5)^2)``: 100 for perfect
    tracking, 50 when the error is half the target, 20 when it is as large as the target (no
    tracking at all).
    """
    if target_rad is None or attitude_rad is None:
        return SubScore(
            "tracking",
            None,
            {},
            "Not scored: the log has no tracking target, so there is nothing to compare the "
            "aircraft's attitude with.",
        )
    corner = CROSSOVER_BAND_RAD_S[1]
    tgt = _low_pass(np.asarray(target_rad, dtype=float), dt_s, corner)
    err = _low_pass(np.asarray(target_rad - attitude_rad, dtype=float), dt_s, corner)
    rms_t = float(np.sqrt(np.mean((tgt - tgt.mean()) ** 2)))
    rms_e = float(np.sqrt(np.mean(err**2)))
    if rms_t < 1e-6:
        return SubScore(
            "tracking",
            None,
            {"rms_error_deg": math.degrees(rms_e)},
            "Not scored: the target never moves, so this was not a tracking task.",
        )
    ratio = rms_e / rms_t
    value = 100.0 / (1.0 + (ratio / TRACKING_HALF_RATIO) ** 2)
    return SubScore(
        "tracking",
        value,
        {
            "rms_error_deg": math.degrees(rms_e),
            "rms_target_deg": math.degrees(rms_t),
            "error_ratio": ratio,
            "band_upper_rad_s": corner,
        },
        f"Your attitude error stayed at {100 * ratio:.0f}% of the size of the target's moves "
        f"(typically {math.degrees(rms_e):.1f} deg off). Below 50% is good tracking; near 100% "
        "means the aircraft was hardly following the target.",
    )


def pilot_model_score(fit: PilotModelFit | None) -> SubScore:
    """The identified pilot against McRuer's crossover law.

    Four parts, averaged: crossover frequency inside 1.5-4 rad/s (falling to 0 at half and at twice
    the band's edges); phase margin (100 at 30 deg or more, 0 at 0 deg or less); effective delay
    inside 0.1-0.4 s (0 at twice the upper edge); lead TL (100 up to 1 s, 0 at 2 s: a large lead is
    the pilot working hard to make up for a sluggish aircraft). Parts without a value (no vehicle
    fit for the loop) are left out.
    """
    if fit is None:
        return SubScore(
            "pilot_model",
            None,
            {},
            "Not scored: your control could not be fitted with the crossover model in this log "
            "(see the analysis notes for why).",
        )
    parts: dict[str, float] = {}
    wc, pm = fit.crossover_rad_s, fit.phase_margin_deg
    lo, hi = CROSSOVER_BAND_RAD_S
    if wc is not None and math.isfinite(wc):
        if wc < lo:
            parts["crossover"] = _linear(-wc, -lo, -lo / 2)
        else:
            parts["crossover"] = _linear(wc, hi, 2 * hi)
    if pm is not None and math.isfinite(pm):
        parts["phase_margin"] = _linear(-pm, -GOOD_PHASE_MARGIN_DEG, 0.0)
    tau, tau_sd = fit.params.tau_s, fit.std.tau_s
    delay_known = not tau_sd > DELAY_STD_MAX_S  # NaN (its spread not known): stated as before
    lead_known = not fit.std.tl_s > LEAD_STD_MAX_S
    if delay_known:
        parts["delay"] = _linear(tau, DELAY_BAND_S[1], 2 * DELAY_BAND_S[1])
    if lead_known:
        parts["lead"] = _linear(fit.params.tl_s, LEAD_WORKLOAD_S, 2 * LEAD_WORKLOAD_S)
    # the lead alone (a workload sign) does not grade the loop: without the crossover, the
    # margin or the delay there is nothing of the crossover law to score
    graded = any(k in parts for k in ("crossover", "phase_margin", "delay"))
    value = float(np.mean(list(parts.values()))) if graded else None
    words: list[str] = []
    if wc is not None and math.isfinite(wc):
        where = "inside" if lo <= wc <= hi else ("below" if wc < lo else "above")
        words.append(
            f"you closed the loop at {wc:.1f} rad/s, {where} the usual 1.5-4 rad/s of skilled pilots"
        )
    if pm is not None and math.isfinite(pm):
        words.append(
            f"with {pm:.0f} deg of phase margin ("
            + (
                "comfortably damped"
                if pm >= GOOD_PHASE_MARGIN_DEG
                else "close to oscillating"
                if pm > 0
                else "past the point where the loop oscillates"
            )
            + ")"
        )
    if delay_known:
        sd = f" (+- {tau_sd:.2f} s)" if math.isfinite(tau_sd) else ""
        words.append(f"your reaction delay was about {tau:.2f} s{sd}")
    else:
        words.append(
            f"your reaction delay could not be told from this log ({tau:.2f} +- {tau_sd:.2f} s, "
            "more than the score can grade: not scored)"
        )
    if lead_known and fit.params.tl_s > LEAD_WORKLOAD_S:
        words.append(
            f"and you anticipated heavily (lead {fit.params.tl_s:.1f} s), a sign of high workload"
        )
    text = "; ".join(words)
    if not graded:
        text = "not scored: " + text
    return SubScore(
        "pilot_model",
        value,
        {
            "crossover_rad_s": wc,
            "phase_margin_deg": pm,
            "effective_delay_s": tau,
            "lead_s": fit.params.tl_s,
            "kp": fit.params.kp,
            "vaf": fit.vaf,
            "confidence": fit.confidence,
            **{f"part_{k}": v for k, v in parts.items()},
        },
        text[0].upper() + text[1:] + f". (Fit confidence: {fit.confidence}.)",
    )


def pilot_out_of_loop(
    episodes: tuple[Episode, ...], axis: str
) -> tuple[tuple[Episode, ...], tuple[Episode, ...]]:
    """The episodes the pilot may answer for, and those set aside: flown in a mode where the
    ``axis`` stick does not command the attitude (:func:`pio_inspect.detect.modes.stick_commands_attitude`
    False: LOITER, AUTO...), so the pilot was not in the attitude loop. A mode the tool does not
    know keeps its episode (with the detector's caveat)."""
    out = [stick_commands_attitude(e.mode or "", axis) is False for e in episodes]
    return (
        tuple(e for e, o in zip(episodes, out, strict=True) if not o),
        tuple(e for e, o in zip(episodes, out, strict=True) if o),
    )


def set_aside_text(aside: tuple[Episode, ...], axis: str) -> str:
    """``"1 oscillation (8 s, in LOITER) set aside, not counted as yours: in LOITER the pitch
    stick does not command the attitude ..."`` ("" when none), the mode's caveat
    (:func:`pio_inspect.detect.modes.mode_caveat`) said once per mode."""
    if not aside:
        return ""
    modes = list(dict.fromkeys(e.mode or "" for e in aside))
    length = sum(max(e.end_s - e.start_s, 0.0) for e in aside)
    n = len(aside)
    caveats = "; ".join(mode_caveat(m, axis) for m in modes)
    return (
        f"{n} oscillation{'s' if n != 1 else ''} ({length:.0f} s, in {', '.join(modes)}) set aside, "
        f"not counted as yours: {caveats}."
    )


def pio_tendency_score(
    episodes: tuple[Episode, ...],
    window_s: tuple[float, float],
    supported: bool = True,
    reason: str = "",
    *,
    set_aside: tuple[Episode, ...] = (),
    axis: str = "pitch",
) -> SubScore:
    """Time spent in pilot-induced oscillation, weighted by severity.

    ``share = sum(severity weight x episode length) / window length``; the score is
    ``100 (1 - share)``, clipped: no oscillation scores 100, severe oscillation for the whole
    session scores 0. ``reason`` says why detection was not possible when ``supported`` is false.
    ``set_aside`` are episodes flown where the pilot was not in the loop
    (:func:`pilot_out_of_loop`): not counted, and said so, with no advice to the pilot on them.
    """
    length = max(window_s[1] - window_s[0], 1e-9)
    if not supported:
        return SubScore(
            "pio_tendency",
            None,
            {},
            f"Not scored: this log cannot show oscillations in the PIO band ({reason})."
            if reason
            else "Not scored: this log cannot show oscillations in the PIO band (too slow a "
            "sample rate or missing signals).",
        )
    weighted = sum(severity_weight(e.severity) * max(e.end_s - e.start_s, 0.0) for e in episodes)
    plain = sum(max(e.end_s - e.start_s, 0.0) for e in episodes)
    share = weighted / length
    value = _linear(share, 0.0, PIO_SHARE_ZERO)
    worst = max((e.severity for e in episodes), key=severity_weight, default="none")
    peak = max((e.amplitude_deg for e in episodes), default=0.0)
    aside = set_aside_text(set_aside, axis)
    if not episodes and aside:
        text = f"No pilot-induced oscillation counted: {aside}"
    elif not episodes:
        text = "No pilot-induced oscillation was found: the aircraft never rocked against your inputs."
    else:
        text = (
            f"{len(episodes)} oscillation episode(s) where the aircraft swung against your inputs, "
            f"{plain:.0f} s in all ({100 * plain / length:.0f}% of the session), the worst {worst}, "
            f"up to {peak:.1f} deg. Easing off the stick (lower gain) is what breaks such a cycle."
        )
        if aside:
            text += f" Also {aside[0].lower()}{aside[1:]}"
    return SubScore(
        "pio_tendency",
        value,
        {
            "episodes": len(episodes),
            "time_in_oscillation_s": plain,
            "time_share": plain / length,
            "weighted_share": share,
            "worst_severity": worst,
            "max_amplitude_deg": peak,
            "set_aside_episodes": len(set_aside),
            "set_aside_modes": ", ".join(dict.fromkeys(e.mode or "" for e in set_aside)),
        },
        text,
    )


def _reversals(x: FloatArray, hysteresis: float) -> int:
    """Direction changes of ``x`` that each undo at least ``hysteresis``."""
    if x.size < 3 or hysteresis <= 0:
        return 0
    count, direction = 0, 0
    ext = float(x[0])
    for v in x[1:]:
        fv = float(v)
        if direction >= 0:
            if fv > ext:
                ext = fv
            elif ext - fv >= hysteresis:
                count += direction > 0
                direction, ext = -1, fv
        if direction < 0:
            if fv < ext:
                ext = fv
            elif fv - ext >= hysteresis:
                count += 1
                direction, ext = 1, fv
    return count


def aggressiveness_score(
    stick: FloatArray | None,
    dt_s: float,
    *,
    missing_reason: str = "",
    still_rms: float = 0.0,
) -> SubScore:
    """How busy the stick was: its effective frequency and its reversals.

    The stick is low-passed at 10 rad/s (the top of the PIO band); its effective frequency
    ``rms(stick rate) / rms(stick)`` does not depend on the stick's units. 100 up to 2 rad/s, 0 at
    8 rad/s and beyond. Reversals (direction changes undoing at least a quarter of the stick's
    standard deviation) are reported per minute as evidence.

    ``missing_reason`` says why ``stick`` is None (default: the log has no stick signal); a stick
    whose rms stays under ``still_rms`` (in its own units; :data:`STILL_STICK_RMS` for a normalised
    stick) counts as untouched and is not scored.
    """
    if stick is None or stick.size < 10:
        why = missing_reason or (
            "the log has no stick signal" if stick is None else "the stick has under 10 samples"
        )
        return SubScore("aggressiveness", None, {}, f"Not scored: {why}.")
    s = _low_pass(np.asarray(stick, dtype=float), dt_s, 10.0)
    s = s - float(np.mean(s))
    rms = float(np.sqrt(np.mean(s**2)))
    if rms < max(still_rms, 1e-9):
        return SubScore(
            "aggressiveness",
            None,
            {"stick_rms": rms},
            "Not scored: the stick never moved (no pilot activity)."
            if rms < 1e-9
            else f"Not scored: the stick hardly moved (rms {rms:.4f}, under {still_rms:g}): "
            "no pilot activity to judge (an autopilot or a bench log).",
        )
    rate = np.gradient(s, dt_s)
    w_eff = float(np.sqrt(np.mean(rate**2))) / rms
    minutes = s.size * dt_s / 60.0
    rev = _reversals(s, 0.25 * rms)
    value = _linear(w_eff, CALM_STICK_RAD_S[0], CALM_STICK_RAD_S[1])
    if w_eff <= CALM_STICK_RAD_S[0]:
        calm = "smooth"
    elif value >= 80:
        calm = "fairly smooth"
    elif value >= 40:
        calm = "busy"
    else:
        calm = "very busy, close to stirring"
    return SubScore(
        "aggressiveness",
        value,
        {
            "stick_effective_frequency_rad_s": w_eff,
            "reversals_per_min": rev / minutes if minutes > 0 else 0.0,
            "stick_rms": rms,
        },
        f"Your stick work was {calm}: it moved at an effective {w_eff:.1f} rad/s with "
        f"{rev / minutes if minutes > 0 else 0.0:.0f} reversals a minute. Smooth, deliberate "
        "inputs (below about 2 rad/s) leave the aircraft less to fight.",
    )


def rate_saturation_score(report: SaturationReport | None) -> SubScore:
    """Share of the session with the control surface moving at its rate limit.

    100 when never at the limit, 0 at 20% of the time or more. A rate-limited surface lags the
    stick by up to 90 deg more, the usual trigger of a severe (Category II) PIO.
    """
    if report is None:
        return SubScore(
            "rate_saturation",
            None,
            {},
            "Not scored: the log has no control-surface signal to check against its rate limit.",
        )
    frac = float(report.saturated_fraction)
    value = _linear(frac, 0.0, SATURATION_SHARE_ZERO)
    if frac <= 0:
        text = "The control surface never hit its speed limit: your inputs stayed within what it can follow."
    else:
        text = (
            f"The control surface was moving as fast as it can for {100 * frac:.0f}% of the session. "
            "There it lags your stick and can feed an oscillation; large, fast inputs cause it."
        )
    return SubScore(
        "rate_saturation",
        value,
        {"saturated_fraction": frac, "intervals": len(report.intervals_s)},
        text,
    )
