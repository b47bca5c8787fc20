"""``control_saturation``: outputs at their limits while flying.

Three sources, each its own event: motor outputs clipping at the low or high limit of their
in-flight range (:func:`pio_inspect.events.state.motor_limits`), the rate controller's output
pinned at its limit (ArduPilot RATE.POut/ROut), and a control surface at its rate limit (the
rate-saturation analysis of :mod:`pio_inspect.identify.saturation`).
"""

from __future__ import annotations

import numpy as np

from parsers import LogRecord, Signal
from parsers.record import FloatArray

from ..identify.saturation import SaturationReport
from .model import EventsConfig, FlightEvent
from .runs import BoolArray, at_times, flying_at, gaps, run_end, runs, step_at
from .state import MotorLimits

__all__ = ["motor_clipping", "motors_clipping_between", "rate_output_pinned", "surface_rate_limit"]


def _clip_masks(m: Signal, limits: MotorLimits, config: EventsConfig) -> tuple[BoolArray, BoolArray]:
    """Samples of one motor at the low and the high limit.

    A motor at or below a stopped motor's output (``off`` plus the running fraction) is stopped,
    not clipping: a low limit only counts where the mixer has an idle floor above that (ArduCopter
    ``THR_MIN`` / ``MOT_SPIN_MIN``); without one, :func:`motor_clipping` asks for another motor
    running in the upper half of the range at the same time (the mixer asymmetric at its floor).
    """
    band = config.motor_clip_fraction * limits.span
    stopped = limits.off + config.motors_running_fraction * (limits.high - limits.off)
    v = m.values
    with np.errstate(invalid="ignore"):
        low = (v <= limits.low + band) & (v > stopped)
        if limits.low <= stopped:
            low = v <= limits.low + band
        high = v >= limits.high - band
    return low, high


def _floorless(limits: MotorLimits, config: EventsConfig) -> bool:
    """True when the low limit is not above a stopped motor's output (no idle floor known)."""
    return limits.low <= limits.off + config.motors_running_fraction * (limits.high - limits.off)


def motors_clipping_between(
    motors: list[Signal], limits: MotorLimits | None, config: EventsConfig, a_s: float, b_s: float
) -> list[str]:
    """``"motor 1 low"``-style names of the motors that clip in ``[a_s, b_s]`` (for evidence)."""
    if limits is None:
        return []
    out: list[str] = []
    for n, m in enumerate(motors, start=1):
        sel = (m.time_s >= a_s) & (m.time_s <= b_s)
        if not sel.any():
            continue
        low, high = _clip_masks(m, limits, config)
        name = m.name.replace("_", " ")
        if high[sel].any():
            out.append(f"{name} high")
        elif low[sel].any():
            out.append(f"{name} low")
        del n
    return out


def motor_clipping(
    motors: list[Signal],
    limits: MotorLimits | None,
    flying_t: FloatArray,
    flying: BoolArray,
    config: EventsConfig,
) -> list[FlightEvent]:
    """Stretches (at least ``saturation_min_s``) where any motor sits at a limit while flying."""
    if not motors or limits is None:
        return []
    t = motors[0].time_s
    per: list[tuple[str, BoolArray, BoolArray]] = []
    for m in motors:
        low, high = _clip_masks(m, limits, config)
        if m.time_s.size != t.size or not np.array_equal(m.time_s, t):
            low = step_at(Signal(m.name, m.time_s, low.astype(np.float64), "1", m.source), t) > 0.5
            high = step_at(Signal(m.name, m.time_s, high.astype(np.float64), "1", m.source), t) > 0.5
        per.append((m.name, low, high))
    fly = flying_at(t, flying_t, flying)
    if _floorless(limits, config):
        upper: BoolArray = np.zeros(t.size, dtype=bool)
        mid = limits.low + 0.5 * limits.span
        for m in motors:
            with np.errstate(invalid="ignore"):
                upper |= np.nan_to_num(at_times(m, t), nan=-np.inf) > mid
        per = [(n, lo & upper, hi) for n, lo, hi in per]
    any_clip = np.zeros(t.size, dtype=bool)
    for _, low, high in per:
        any_clip |= low | high
    broken = gaps(t, config.max_gap_s)
    out: list[FlightEvent] = []
    for a, b in runs(any_clip & fly, broken):
        end = run_end(t, b, broken)
        if end - float(t[a]) < config.saturation_min_s:
            continue
        seg = slice(a, b + 1)
        lows = [n.replace("_", " ") for n, lo, _ in per if lo[seg].any()]
        highs = [n.replace("_", " ") for n, _, hi in per if hi[seg].any()]
        share = float(np.mean(any_clip[seg]))
        parts = []
        if lows:
            parts.append(f"{', '.join(lows)} at the low limit")
        if highs:
            parts.append(f"{', '.join(highs)} at the high limit")
        unit = "us" if limits.unit == "us" else ""
        out.append(
            FlightEvent(
                "control_saturation",
                float(t[a]),
                end,
                "fail" if highs and lows else "warn",
                "motor outputs clipping: " + "; ".join(parts),
                {
                    "source": "motors",
                    "clipping_low": lows,
                    "clipping_high": highs,
                    f"low_limit{'_us' if unit else ''}": round(limits.low, 1),
                    f"high_limit{'_us' if unit else ''}": round(limits.high, 1),
                    "limits_from": limits.source,
                    "band_fraction": config.motor_clip_fraction,
                    "clipping_share": round(share, 3),
                    "series": [m.source for m in motors],
                },
            )
        )
    return _merge(out, config.saturation_min_s)


def _merge(events: list[FlightEvent], gap_s: float) -> list[FlightEvent]:
    """Join motor-clipping stretches closer than ``gap_s`` (one manoeuvre, one event)."""
    out: list[FlightEvent] = []
    for e in events:
        if out and e.start_s - out[-1].end_s <= gap_s:
            p = out[-1]
            lows = sorted(set(_names(p, "clipping_low")) | set(_names(e, "clipping_low")))
            highs = sorted(set(_names(p, "clipping_high")) | set(_names(e, "clipping_high")))
            ev = dict(p.evidence)
            ev["clipping_low"], ev["clipping_high"] = lows, highs
            parts = []
            if lows:
                parts.append(f"{', '.join(lows)} at the low limit")
            if highs:
                parts.append(f"{', '.join(highs)} at the high limit")
            out[-1] = FlightEvent(
                "control_saturation",
                p.start_s,
                e.end_s,
                "fail" if lows and highs else "warn",
                "motor outputs clipping: " + "; ".join(parts),
                ev,
            )
        else:
            out.append(e)
    return out


def _names(e: FlightEvent, key: str) -> list[str]:
    v = e.evidence.get(key)
    return [str(x) for x in v] if isinstance(v, list) else []


def rate_output_pinned(
    record: LogRecord, flying_t: FloatArray, flying: BoolArray, config: EventsConfig
) -> list[FlightEvent]:
    """Stretches where the pitch or roll rate controller's output is at its limit while flying."""
    out: list[FlightEvent] = []
    for name, axis in (("pitch_rate_out", "pitch"), ("roll_rate_out", "roll")):
        sig = record.signals.get(name)
        if sig is None or sig.samples < 2:
            continue
        t = sig.time_s
        with np.errstate(invalid="ignore"):
            pinned = np.abs(sig.values) >= config.rate_out_pinned
        fly = flying_at(t, flying_t, flying)
        broken = gaps(t, config.max_gap_s)
        for a, b in runs(pinned & fly, broken):
            end = run_end(t, b, broken)
            if end - float(t[a]) < config.saturation_min_s and b - a < 1:
                continue
            seg = sig.values[a : b + 1]
            out.append(
                FlightEvent(
                    "control_saturation",
                    float(t[a]),
                    end,
                    "warn",
                    f"{axis} rate controller output pinned at its limit for {end - float(t[a]):.2f} s",
                    {
                        "source": f"{axis} rate controller",
                        "samples_pinned": int(b - a + 1),
                        "output_min": round(float(np.nanmin(seg)), 3),
                        "output_max": round(float(np.nanmax(seg)), 3),
                        "pinned_at_fraction": config.rate_out_pinned,
                        "series": [sig.source],
                    },
                )
            )
    return out


def surface_rate_limit(
    report: SaturationReport | None, flying_t: FloatArray, flying: BoolArray, config: EventsConfig
) -> list[FlightEvent]:
    """The rate-saturation analysis's intervals, where the vehicle was flying."""
    if report is None or report.rate_limit_per_s is None:
        return []
    out: list[FlightEvent] = []
    for a_s, b_s in report.intervals_s:
        mid = np.asarray([a_s, 0.5 * (a_s + b_s), b_s])
        if not flying_at(mid, flying_t, flying).any() and flying_t.size:
            continue
        if b_s - a_s < config.saturation_min_s:
            continue
        limit = report.rate_limit_per_s
        shown = f"{np.degrees(limit):.1f} deg/s" if report.unit == "rad" else f"{limit:.3g} /s"
        out.append(
            FlightEvent(
                "control_saturation",
                float(a_s),
                float(b_s),
                "warn",
                f"{report.signal} at its rate limit ({shown})",
                {
                    "source": "surface rate limit",
                    "signal": report.signal,
                    "rate_limit": shown,
                    "estimated": report.estimated,
                    "series": [report.signal],
                },
            )
        )
    return out


def at(sig: Signal, t: FloatArray) -> FloatArray:
    """Re-export for callers that sample a signal on other times."""
    return at_times(sig, t)
