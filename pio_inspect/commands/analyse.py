"""``pio-inspect analyse LOG``: the pilot, the vehicle, the rate saturation, PIO episodes and the what-if."""

from __future__ import annotations

import argparse
import math
import sys
from typing import TYPE_CHECKING, Any

from . import _output
from ._criteria_summary import criteria_lines
from ._events_summary import verdict_lines
from ._pio_summary import (
    add_pio_arguments,
    detection_lines,
    parse_compensators,
    parse_pcd,
    pio_exit_status,
)
from .info import read_for_command

if TYPE_CHECKING:
    from ..analysis import AnalyseOptions, AnalysisResult
    from ..clock import Clock

__all__ = ["format_analysis", "options_from_args", "register", "result_clock", "run"]

_DEG = math.pi / 180.0


def register(sub: Any) -> None:
    p = sub.add_parser(
        "analyse",
        help="identify the pilot, the vehicle and the actuator's rate saturation from a log, "
        "find its PIO episodes and run the what-if with and without a PCD",
        description="Fit the pilot's crossover model (Kp, TL, TI, tau), the vehicle (stick to "
        "pitch rate with its delay) and the actuator's rate limit from a flight or simulator log; "
        "find the PIO episodes in it; and replay the identified pilot-vehicle loop through the "
        "simulator with and without the pseudo-linear correcting device, PCD (the what-if; "
        "--pcd chooses the corrector, --no-whatif skips it).",
    )
    p.add_argument("log", metavar="LOG", help="a flight log (format recognised from its content)")
    p.add_argument("--axis", choices=("pitch", "roll"), default="pitch", help="axis (default pitch)")
    p.add_argument("--map", metavar="PATH.toml", help="map log fields to canonical signals")
    p.add_argument("--system-id", type=int, help="MAVLink system id of the vehicle")
    p.add_argument(
        "--rate-limit",
        metavar="DEG_S",
        type=float,
        help="known actuator rate limit in deg/s (estimated from the log when absent)",
    )
    p.add_argument("--start", metavar="S", type=float, help="start of the analysis window [s]")
    p.add_argument("--end", metavar="S", type=float, help="end of the analysis window [s]")
    p.add_argument(
        "--window",
        metavar="S",
        type=float,
        default=30.0,
        help="length of the sliding pilot fits in seconds (0 for none; default 30)",
    )
    p.add_argument(
        "--clock",
        choices=("record", "log"),
        default="record",
        help="times in the text and the report: from t = 0 with the log's own clock beside them "
        "(record, default) or on the log's own clock, e.g. the boot clock (log); the JSON keeps "
        "t = 0 and gives time_origin_s",
    )
    p.add_argument("--json", metavar="PATH|-", help="write the JSON document (- for stdout)")
    p.add_argument("--report", metavar="PATH.html", help="write a self-contained HTML report")
    p.add_argument("--strict", action="store_true", help="treat any damage as failure")
    add_pio_arguments(p)
    p.set_defaults(handler=run)


def options_from_args(args: argparse.Namespace) -> AnalyseOptions:
    """Check the numeric options and build :class:`AnalyseOptions` (SI).

    Raises
    ------
    UsageError
        For an option's invalid value (the CLI's status 2).
    """
    for name in ("rate_limit", "start", "end", "window"):
        v = getattr(args, name, None)
        if v is not None and not math.isfinite(v):
            raise _output.UsageError(f"--{name.replace('_', '-')} must be a finite number, got {v}.")
    if args.rate_limit is not None and args.rate_limit <= 0:
        raise _output.UsageError(
            f"--rate-limit must be greater than zero (deg/s), got {args.rate_limit}."
        )
    if args.start is not None and args.end is not None and args.end <= args.start:
        raise _output.UsageError(f"--end ({args.end}) must be later than --start ({args.start}).")
    if args.start is None and args.end is not None and args.end <= 0:
        raise _output.UsageError(
            f"--end ({args.end}) must be later than the log's start (0 s, the times are from it)."
        )
    if args.window < 0:
        raise _output.UsageError(f"--window must not be negative, got {args.window}.")
    from ..analysis import AnalyseOptions

    return AnalyseOptions(
        axis=args.axis,
        rate_limit_rad_s=None if args.rate_limit is None else args.rate_limit * _DEG,
        start_s=args.start,
        end_s=args.end,
        sliding_window_s=args.window,
        pcd=parse_pcd(getattr(args, "pcd", None)),
        whatif=not getattr(args, "no_whatif", False),
        compensators=parse_compensators(getattr(args, "compensators", None)),
    )


def run(args: argparse.Namespace) -> int:
    options = options_from_args(args)
    _output.check_output_paths(
        inputs=(args.log, getattr(args, "map", None)),
        json=args.json,
        report=getattr(args, "report", None),
    )
    from ..api import analyse, write_report

    record = read_for_command(args)
    if getattr(args, "map", None):
        from dataclasses import replace

        from parsers import load_channel_map

        options = replace(options, angles_given=load_channel_map(args.map).angles_given)
    from ..clock import Clock, ClockChoice
    from ..errors import AnalysisError

    choice = getattr(args, "clock", "record")
    try:
        result = analyse(record, options)
    except AnalysisError as exc:
        if exc.timed is None:
            raise
        # a refusal that names times says them on the user's clock, like the text
        on: ClockChoice = "log" if choice == "log" else "record"
        shown = Clock(record.time_origin_s, record.time_origin_clock, on)
        raise AnalysisError(shown.text(exc.timed)) from exc
    if args.json:
        _output.write_json(result.to_dict(), args.json)
    clock = result_clock(result, choice)
    if getattr(args, "report", None):
        write_report(record, result, args.report, clock=clock)
    if args.json != "-":
        sys.stdout.write(format_analysis(result, clock))
    if getattr(args, "report", None):
        sys.stderr.write(f"pio-inspect: report written to {_output.terminal_safe(args.report, 300)}\n")
    return pio_exit_status(args, result, _output.report_damage(record))


def result_clock(result: AnalysisResult, choice: str = "record") -> Clock:
    """How the text and the report show this result's times (``--clock``)."""
    from ..clock import Clock

    return Clock(result.time_origin_s, result.time_origin_clock, "log" if choice == "log" else "record")


def _pm(v: float | None) -> str:
    return "n/a" if v is None else f"{v:.0f} deg"


def _kp_units(result: AnalysisResult, kp: float) -> list[str]:
    """What Kp's unit means and, where the stick's scale is known, Kp in the paper's units."""
    paper = result.kp_deg_per_deg(kp)
    axis = result.axis
    if result.kp_unit == "1/rad" and paper is not None:
        full = math.degrees(result.stick_full_scale_rad)
        return [
            f"          Kp /rad: normalised stick per rad of {axis} error; {paper:.3g} deg of stick per "
            f"deg of error in the paper's (and whatif's) units, for an assumed {full:g} deg full scale"
        ]
    if result.kp_unit == "rad/rad":
        return [f"          Kp in rad of stick per rad of {axis} error (deg per deg, the paper's units)"]
    return []


def format_analysis(result: AnalysisResult, clock: Clock | None = None) -> str:
    """The short readable summary: the verdict, flight events, pilot (with confidence), vehicle,
    saturation, PIO episodes, then why not."""
    safe = _output.terminal_safe
    clock = clock or result_clock(result)
    a, b = result.window_s
    lines = [
        f"file      {safe(result.file, 300)}",
        f"format    {result.format}, {result.duration_s:.1f} s, axis {result.axis}, "
        f"window {clock.span(a, b)}",
    ]
    if clock.header():
        lines.append(f"clock     {safe(clock.header(), 300)}")
    lines.extend(verdict_lines(result, clock))
    lines.append("")
    p = result.pilot_model
    if p is None:
        lines.append("pilot     no fit (see the notes below)")
    else:
        q, s = p.params, p.std
        from ..report.model import kp_unit_text

        unit = kp_unit_text(result.kp_unit)
        lines.append(
            f"pilot     Kp {q.kp:.3g} ± {s.kp:.2g}{' ' + unit if unit else ''}  TL {q.tl_s:.2f} s  "
            f"TI {q.ti_s:.2f} s  tau {q.tau_s:.3f} ± {s.tau_s:.3f} s  VAF {100 * p.vaf:.0f}%"
        )
        lines.extend(_kp_units(result, q.kp))
        cross = "n/a" if p.crossover_rad_s is None else f"{p.crossover_rad_s:.2f} rad/s"
        lines.append(
            f"          {p.confidence} confidence ({p.method}, ±{p.response_std_db:.1f} dB / "
            f"±{p.response_std_deg:.0f} deg over 0.5-5 rad/s); crossover {cross}, "
            f"phase margin {_pm(p.phase_margin_deg)}; {clock.span(*p.window_s)}"
        )
        if result.pilot_windows:
            kps = ", ".join(f"{w.params.kp:.3g} ± {w.std.kp:.2g}" for w in result.pilot_windows[:12])
            more = " ..." if len(result.pilot_windows) > 12 else ""
            lines.append(f"          Kp by {len(result.pilot_windows)} sliding windows: {kps}{more}")
    v = result.vehicle_model
    if v is None:
        lines.append("vehicle   no fit (see the notes below)")
    else:
        num = " ".join(f"{c:.4g}" for c in v.num)
        den = " ".join(f"{c:.4g}" for c in v.den)
        act = (
            ""
            if v.actuator is None
            else f"; actuator time constant {v.actuator.time_constant_s * 1000:.0f} ms"
        )
        lines.append(
            f"vehicle   {v.input_signal} -> rate: [{num}] / [{den}], delay {v.delay_s:.3f} s, "
            f"VAF {100 * v.vaf:.0f}%{act}"
        )
        lines.extend(criteria_lines(result))
    sat = result.rate_saturation
    if sat is None:
        lines.append(
            "saturation surface rate limit not analysed (no surface signal); motor and rate "
            "controller saturation are flight events"
        )
    else:
        if sat.rate_limit_per_s is None:
            limit = "no rate limit reached"
        elif sat.unit == "rad":
            limit = f"rate limit {sat.rate_limit_per_s / _DEG:.1f} deg/s"
        else:
            limit = f"rate limit {sat.rate_limit_per_s:.3g} /s (normalised)"
        how = "estimated" if sat.estimated else "given"
        lines.append(
            f"saturation {limit} ({how}, from {sat.signal}); saturated {100 * sat.saturated_fraction:.1f}% "
            f"of the time in {len(sat.intervals_s)} interval(s)"
        )
        ev = sat.autopilot
        if ev is not None:
            parts = []
            if ev.limit_fraction is not None:
                parts.append(f"output limit flag {100 * ev.limit_fraction:.1f}%")
            if ev.dmod_reduced_fraction is not None:
                parts.append(f"Dmod < 1 {100 * ev.dmod_reduced_fraction:.1f}%")
            if parts:
                lines.append(f"          autopilot {ev.source}: {', '.join(parts)} of samples")
    lines.extend(detection_lines(result, clock))
    notes = _field_listings_folded(result, clock)
    for label, fit_notes in (
        ("pilot model", p.notes if p is not None else ()),
        ("vehicle model", v.notes if v is not None else ()),
        ("rate saturation", sat.notes if sat is not None else ()),
    ):
        notes.extend(f"{label}: {clock.text(n)}" for n in fit_notes)
    if notes:
        lines.append("")
        lines.append("notes:")
        for n in notes:
            lines.append(f"  - {safe(n, 400)}")
    return "\n".join(lines) + "\n"


#: Field listings (one per protobuf channel, for writing a --map) shown in the summary at most.
_MAX_LISTINGS = 6


def _field_listings_folded(result: AnalysisResult, clock: Clock | None = None) -> list[str]:
    """The record's notes (their times on ``clock``, the result's own by default), with the
    channels' field listings folded into one line.

    The listings help only where the axis's stick or attitude is missing (a --map is then needed);
    otherwise they are ``info``'s business, and a file with many channels would bury the other
    notes under them.
    """
    clock = clock or result_clock(result)
    notes: list[str] = []
    listings: list[str] = []
    for d in result.diagnostics:
        if d.damage:
            continue
        if d.message.startswith("channel ") and " fields for --map as " in d.message:
            listings.append(d.message)
        else:
            notes.append(clock.text(d.timed or d.message))
    wanted = ("stick_pitch", "pitch") if result.axis == "pitch" else ("stick_roll", "roll")
    missing = any(
        d.kind == "no-signal" and any(d.message.startswith(f"no {w} ") for w in wanted)
        for d in result.diagnostics
    )
    shown = listings[:_MAX_LISTINGS] if missing else []
    notes.extend(shown)
    if len(listings) > len(shown):
        more = len(listings) - len(shown)
        notes.append(
            f"{more} {'more ' if shown else ''}channel field listing(s) for --map not shown: "
            f"`pio-inspect info {result.file}` lists them."
        )
    return notes
