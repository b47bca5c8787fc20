"""Two more ways control is lost: rates beyond the vehicle's envelope, and a departure the PIO
detector can no longer follow. :func:`merge_departures` makes one ``loss_of_control`` of the
triggers that fire on the same departure (see docs/events.md).

Each trigger gives the moment control was lost, not the moment the trigger fired: the last rise
of the rate through the envelope, or the last time the attitude left the oscillation the
detector tracked.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from parsers import LogRecord
from parsers.record import FloatArray

from ..order_stats import median_1d
from .model import EventsConfig, Evidence, FlightEvent
from .runs import BoolArray, at_times, departures, finite_values, flying_at, gaps, wrap

if TYPE_CHECKING:
    from ..detect import Episode

__all__ = [
    "RATE_PARAMETERS",
    "RateEnvelope",
    "divergence_departures",
    "follow_window_s",
    "merge_departures",
    "rate_departures",
    "rate_envelope",
]

#: The log parameters that bound the body rate a controller commands, per axis: name and the
#: factor to deg/s. ArduCopter ``ATC_RATE_P/R_MAX`` (deg/s, 0 = no limit), ``ACRO_RP_RATE``
#: (4.2 on, deg/s) or ``ACRO_RP_P`` (before: deg/s per 45 deg of stick, so 45x it is the full
#: stick rate); a QuadPlane's ``Q_A_RATE_*_MAX`` and ``Q_ACRO_*_RATE``; ArduPlane
#: ``ACRO_ROLL/PITCH_RATE``; PX4 ``MC_*RATE_MAX``, ``MC_ACRO_*_MAX``, ``FW_ACRO_X/Y_MAX``,
#: ``FW_R_RMAX``, ``FW_P_RMAX_POS/NEG``.
RATE_PARAMETERS: dict[str, tuple[tuple[str, float], ...]] = {
    "pitch": (
        ("ATC_RATE_P_MAX", 1.0),
        ("ACRO_RP_RATE", 1.0),
        ("ACRO_RP_P", 45.0),
        ("Q_A_RATE_P_MAX", 1.0),
        ("Q_ACRO_PIT_RATE", 1.0),
        ("ACRO_PITCH_RATE", 1.0),
        ("MC_PITCHRATE_MAX", 1.0),
        ("MC_ACRO_P_MAX", 1.0),
        ("FW_ACRO_Y_MAX", 1.0),
        ("FW_P_RMAX_POS", 1.0),
        ("FW_P_RMAX_NEG", 1.0),
    ),
    "roll": (
        ("ATC_RATE_R_MAX", 1.0),
        ("ACRO_RP_RATE", 1.0),
        ("ACRO_RP_P", 45.0),
        ("Q_A_RATE_R_MAX", 1.0),
        ("Q_ACRO_RLL_RATE", 1.0),
        ("ACRO_ROLL_RATE", 1.0),
        ("MC_ROLLRATE_MAX", 1.0),
        ("MC_ACRO_R_MAX", 1.0),
        ("FW_ACRO_X_MAX", 1.0),
        ("FW_R_RMAX", 1.0),
    ),
}
#: A rate parameter beyond this is not a rate limit (a unit mistake, a disabled limit). [deg/s]
_MAX_PLAUSIBLE_DEG_S = 3000.0


@dataclass(frozen=True)
class RateEnvelope:
    """The fastest pitch and roll rates the vehicle's controller would command.

    Attributes
    ----------
    pitch_rad_s, roll_rad_s
        The envelope of each axis: the largest of the log's rate parameters. [rad/s]
    source
        The parameters used (``"ACRO_RP_P 8 (360 deg/s)"``), or the default's name.
    default
        True when the log has no rate parameter and the stated default is used.
    """

    pitch_rad_s: float
    roll_rad_s: float
    source: str
    default: bool


def rate_envelope(record: LogRecord, config: EventsConfig) -> RateEnvelope:
    """The vehicle's rate envelope from its parameters (:data:`RATE_PARAMETERS`), else the
    stated default (``config.rate_envelope_default_rad_s``)."""
    p = record.parameters
    found: dict[str, float] = {}
    used: list[str] = []
    for axis, names in RATE_PARAMETERS.items():
        best = 0.0
        for name, factor in names:
            v = p.get(name)
            if v is None or not math.isfinite(v) or v <= 0 or v * factor > _MAX_PLAUSIBLE_DEG_S:
                continue
            deg_s = float(v) * factor
            best = max(best, deg_s)
            shown = f"{name} {v:g}" + (f" ({deg_s:g} deg/s)" if factor != 1.0 else " deg/s")
            if shown not in used:
                used.append(shown)
        if best > 0:
            found[axis] = math.radians(best)
    if not found:
        d = config.rate_envelope_default_rad_s
        return RateEnvelope(
            d, d, f"default {math.degrees(d):g} deg/s (the log has no rate limit parameter)", True
        )
    pitch = found.get("pitch", found.get("roll", config.rate_envelope_default_rad_s))
    roll = found.get("roll", pitch)
    return RateEnvelope(pitch, roll, ", ".join(used), False)


def _deg(x: float) -> float:
    return round(math.degrees(x), 2)


def rate_departures(
    record: LogRecord,
    flying_t: FloatArray,
    flying: BoolArray,
    config: EventsConfig,
    envelope: RateEnvelope,
) -> list[FlightEvent]:
    """Stretches where a pitch or roll rate exceeds ``rate_envelope_factor`` times the envelope
    for ``rate_min_s`` while flying (armed, motors running, not landed).

    The event starts where the rate last rose through the envelope itself before the excursion
    (the vehicle rotating faster than its controller would ask), and ends where both rates stay
    inside the envelope for a second (``recovered``), else at the last sample.
    """
    axes = {
        axis: sig
        for axis in ("pitch", "roll")
        if (sig := record.signals.get(f"{axis}_rate")) is not None
        and sig.samples >= 2
        and sig.unit == "rad/s"
    }
    if not axes:
        return []
    usable = list(axes.values())
    t = usable[0].time_s
    ratio = np.zeros(t.size)
    limits = {"pitch": envelope.pitch_rad_s, "roll": envelope.roll_rad_s}
    for axis, sig in axes.items():
        env = limits[axis]
        with np.errstate(invalid="ignore"):
            r = np.nan_to_num(np.abs(at_times(sig, t)) / env, nan=0.0)
        ratio = np.maximum(ratio, r)
    fly = flying_at(t, flying_t, flying)
    broken = gaps(t, config.max_gap_s)
    out: list[FlightEvent] = []
    trigger = (ratio > config.rate_envelope_factor) & fly
    if not trigger.any():
        return []  # no run of the trigger: no departure
    back = (ratio > 1.0) & fly
    found = departures(t, trigger, back, ratio <= 1.0, broken, config.rate_min_s)
    for dep in found:
        a, b, start, settle = dep.first, dep.last, dep.start, dep.settle
        end = float(t[settle]) if settle is not None else float(t[-1])
        seg = slice(a, b + 1)
        ev: Evidence = {"trigger": "rates"}
        peaks: list[float] = []
        for name, sig in axes.items():
            v = np.abs(at_times(sig, t[seg]))
            top = _deg(float(np.nanmax(v))) if np.isfinite(v).any() else None
            ev[f"max_{name}_rate_deg_s"] = top
            peaks += [top] if top is not None else []
        k = a + int(np.argmax(ratio[seg]))
        ev.update(
            {
                "rate_at_s": round(float(t[k]), 3),
                "rate_envelope_pitch_deg_s": _deg(envelope.pitch_rad_s),
                "rate_envelope_roll_deg_s": _deg(envelope.roll_rad_s),
                "rate_envelope_source": envelope.source,
                "rate_envelope_factor": config.rate_envelope_factor,
                "rate_min_s": config.rate_min_s,
                "recovered": settle is not None,
                "series": [s.source for s in usable],
            }
        )
        peak = max(peaks, default=0.0)
        out.append(
            FlightEvent(
                "loss_of_control",
                float(t[start]),
                end,
                "fail",
                f"control lost: body rates beyond the vehicle's envelope (up to {peak:.0f} deg/s for "
                f"{dep.run_s:.1f} s, against {config.rate_envelope_factor:g} x "
                f"{max(_deg(envelope.pitch_rad_s), _deg(envelope.roll_rad_s)):g} deg/s from "
                f"{envelope.source})"
                + ("" if settle is not None else "; not recovered before the log ends"),
                ev,
            )
        )
    return out


def follow_window_s(frequency_rad_s: float, config: EventsConfig) -> float:
    """How long after an episode at ``frequency_rad_s`` [rad/s] ends a departure still belongs to
    it: ``divergence_follow_cycles`` of its cycles, at least ``divergence_follow_min_s``. [s]"""
    cycle_s = 2.0 * math.pi / frequency_rad_s if frequency_rad_s > 0 else 0.0
    return max(config.divergence_follow_min_s, config.divergence_follow_cycles * cycle_s)


def divergence_departures(
    record: LogRecord,
    episodes: Sequence[Episode],
    axis: str,
    flying_t: FloatArray,
    flying: BoolArray,
    config: EventsConfig,
    angle_max_rad: float,
) -> list[FlightEvent]:
    """A departure the PIO detector can no longer follow, after each episode on ``axis``.

    The attitude's distance from its reference (the autopilot's desired attitude or a tracking
    target where the log has one, else the attitude's median over the episode) grows more than
    ``departure_rad`` beyond the episode's peak amplitude and stays there for ``departure_min_s``
    while flying, starting inside the episode or within ``divergence_follow_cycles`` of its
    cycles (at least ``divergence_follow_min_s``) after it ends. Without a command to compare with, the attitude must also be beyond the attitude limit (a manoeuvre after a PIO is
    not a departure). The event starts where the attitude last left the oscillation's envelope
    (its peak amplitude about the reference) before the departure, and ends where it comes back
    inside for a second (``recovered``), else at the last sample.
    """
    sig = record.signals.get(axis)
    if sig is None or sig.samples < 2 or not episodes:
        return []
    t = sig.time_s
    x = finite_values(sig)
    ref_sig, ref_kind = record.signals.get(f"{axis}_desired"), "desired"
    if ref_sig is None:
        ref_sig, ref_kind = record.signals.get(f"{axis}_target"), "target"
    ref = at_times(ref_sig, t, angle=True) if ref_sig is not None else None
    fly = flying_at(t, flying_t, flying)
    if ref is None:
        with np.errstate(invalid="ignore"):
            beyond = (np.abs(x) > angle_max_rad) & fly
        if not beyond.any():
            # without a command, a departure needs the attitude beyond the limit while flying:
            # nowhere in the record, so no episode's trigger can hold
            return []
    broken = gaps(t, config.max_gap_s)
    out: list[FlightEvent] = []
    first_s = float(np.nanmin(t)) if t.size and not np.isnan(t).all() else math.nan
    for e in sorted(episodes, key=lambda e: e.start_s):
        amp = math.radians(e.amplitude_deg)
        if not (math.isfinite(amp) and amp > 0 and math.isfinite(e.frequency_rad_s)):
            continue
        follow_s = follow_window_s(e.frequency_rad_s, config)
        if e.end_s + follow_s < first_s:
            # over before the record's first sample, follow-up included: no sample lies inside
            # it and no departure can start within it (an hour-long stream's old episodes
            # cost nothing here)
            continue
        inside_ep = (t >= e.start_s) & (t <= e.end_s)
        if ref is not None:
            d = np.abs(wrap(x - ref))
            kind = ref_kind
        else:
            if not inside_ep.any():
                continue
            inner = x[inside_ep]
            centre = median_1d(inner[~np.isnan(inner)])  # np.nanmedian's value
            d = np.abs(wrap(x - centre))
            kind = "episode median"
        d = np.nan_to_num(d, nan=0.0)
        threshold = amp + config.departure_rad
        far = d > threshold
        if ref is None:
            with np.errstate(invalid="ignore"):
                far &= np.abs(x) > angle_max_rad
        window = (e.start_s, e.end_s + follow_s)
        trigger = far & fly
        if not trigger.any():
            continue  # no run of the trigger: no departure
        found = departures(
            t, trigger, (d > amp) & fly, d <= amp, broken, config.departure_min_s,
            starts_within_s=window,
        )  # fmt: skip
        for dep in found:
            start, settle = dep.start, dep.settle
            end = float(t[settle]) if settle is not None else float(t[-1])
            span = slice(start, (settle if settle is not None else t.size - 1) + 1)
            k = start + int(np.argmax(d[span]))
            ev: Evidence = {
                "trigger": "divergence",
                "episode_start_s": round(e.start_s, 3),
                "episode_end_s": round(e.end_s, 3),
                "episode_amplitude_deg": round(e.amplitude_deg, 2),
                "episode_frequency_rad_s": round(e.frequency_rad_s, 3),
                "divergence_threshold_deg": _deg(threshold),
                "max_departure_deg": _deg(float(d[k])),
                "departure_at_s": round(float(t[k]), 3),
                f"{axis}_at_departure_deg": _deg(float(x[k])),
                "departure_from": kind,
                "follow_s": round(follow_s, 2),
                "recovered": settle is not None,
                "series": [sig.source] + ([ref_sig.source] if ref_sig is not None else []),
            }
            out.append(
                FlightEvent(
                    "loss_of_control",
                    float(t[start]),
                    end,
                    "fail",
                    f"control lost: the {axis} diverged from the PIO the detector tracked "
                    f"({e.amplitude_deg:.0f} deg at {e.frequency_rad_s:.2f} rad/s) to "
                    f"{ev['max_departure_deg']:.0f} deg from the {kind}"
                    + ("" if settle is not None else "; not recovered before the log ends"),
                    ev,
                )
            )
    return out


#: The order in which the triggers of one departure are named when they start together.
_TRIGGERS = ("attitude", "rates", "divergence")


def merge_departures(events: Sequence[FlightEvent]) -> list[FlightEvent]:
    """One ``loss_of_control`` per departure: triggers whose stretches overlap are joined.

    The joined event starts at the earliest trigger's start (the moment control was lost), ends
    at the latest end, keeps the earliest trigger's text and evidence and adds the others' numbers
    (their keys differ), ``triggers`` (in order of onset) and ``recovered`` only if the last one
    recovered.
    """

    def key(e: FlightEvent) -> tuple[float, int]:
        trig = str(e.evidence.get("trigger", "attitude"))
        return e.start_s, _TRIGGERS.index(trig) if trig in _TRIGGERS else len(_TRIGGERS)

    groups: list[list[FlightEvent]] = []
    for e in sorted(events, key=key):
        if groups and e.start_s <= max(g.end_s for g in groups[-1]):
            groups[-1].append(e)
        else:
            groups.append([e])
    out: list[FlightEvent] = []
    for g in groups:
        first = g[0]
        last = max(g, key=lambda e: e.end_s)
        ev: Evidence = dict(first.evidence)
        for e in g[1:]:
            for k, v in e.evidence.items():
                ev.setdefault(k, v)
        triggers = [str(e.evidence.get("trigger", "attitude")) for e in g]
        ev["triggers"] = list(dict.fromkeys(triggers))
        ev.pop("trigger", None)
        ev["recovered"] = bool(last.evidence.get("recovered", False))
        series: list[str] = []
        for e in g:
            s = e.evidence.get("series")
            if isinstance(s, list):
                series += [str(x) for x in s]
        ev["series"] = list(dict.fromkeys(series))
        tail = "; not recovered before the log ends"
        text = first.text.replace(tail, "")
        named = {str(first.evidence.get("trigger", "attitude"))}
        also = []
        for e in g[1:]:
            trig = str(e.evidence.get("trigger", "attitude"))
            if trig not in named:
                named.add(trig)
                also.append(e.text.replace(tail, "").removeprefix("control lost: "))
        if also:
            text = text + "; also " + "; ".join(also)
        if not ev["recovered"]:
            text += tail
        out.append(FlightEvent("loss_of_control", first.start_s, last.end_s, "fail", text, ev))
    return out
