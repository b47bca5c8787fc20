"""``pio-inspect fly AIRCRAFT``: a tracking session flown by the pilot model in a JSBSim aircraft."""

from __future__ import annotations

import argparse
import itertools
import math
import sys
from pathlib import Path
from typing import Any

from . import _output

__all__ = ["parse_gain_schedule", "parse_pilot", "parse_task", "register", "run"]

#: The project's sum-of-sines task (the sample logs' amplitudes and frequencies).
DEFAULT_SINES = ((2.0, 0.31), (1.2, 0.73), (0.6, 1.57))


def register(sub: Any) -> None:
    p = sub.add_parser(
        "fly",
        help="fly a tracking session with the pilot model in a JSBSim aircraft (needs jsbsim)",
        description="Trim a JSBSim aircraft at a speed and altitude, fly a pitch (or roll) "
        "tracking task with the McRuer pilot through a rate-limited actuator (optionally a PCD and a "
        "pilot-gain schedule), and write the session as CSV or tlog with a truth JSON beside it. "
        "Needs the optional jsbsim package: pip install 'pio-inspect[jsbsim]'.",
    )
    p.add_argument("aircraft", nargs="?", metavar="AIRCRAFT", help="JSBSim aircraft, e.g. c172p")
    p.add_argument("--list", action="store_true", help="list the JSBSim aircraft and exit")
    p.add_argument(
        "--axis", choices=("pitch", "roll"), default="pitch", help="axis flown (default pitch)"
    )
    p.add_argument(
        "--speed", metavar="KT", type=float, default=100.0, help="calibrated airspeed, kt (default 100)"
    )
    p.add_argument(
        "--altitude", metavar="FT", type=float, default=5000.0, help="altitude, ft (default 5000)"
    )
    p.add_argument("--no-trim", action="store_true", help="fly from the initial condition untrimmed")
    p.add_argument(
        "--pilot",
        metavar="KP,TL,TI,TAU",
        default="1.0,0.49,0.6,0.18",
        help="pilot gain (rad of surface per rad of error), lead, lag and delay in s "
        "(default 1.0,0.49,0.6,0.18)",
    )
    p.add_argument(
        "--gain-schedule",
        metavar="T:F,...",
        help="pilot-gain multiplier, piecewise linear through time:factor points, "
        "e.g. 40:1,50:4,85:4,90:1 (default none)",
    )
    p.add_argument(
        "--remnant",
        metavar="DEG",
        type=float,
        default=0.3,
        help="remnant std, deg of surface (default 0.3)",
    )
    p.add_argument("--seed", metavar="N", type=int, default=0, help="remnant seed (default 0)")
    p.add_argument(
        "--rate-limit", metavar="DEG_S", type=float, help="actuator rate limit, deg/s (default none)"
    )
    p.add_argument(
        "--position-limit",
        metavar="DEG",
        type=float,
        help="limit of the deflection from trim, deg (default the aircraft's range)",
    )
    p.add_argument(
        "--actuator-tau",
        metavar="S",
        type=float,
        default=0.05,
        help="actuator time constant, s (default 0.05)",
    )
    p.add_argument(
        "--pcd", metavar="T1,T2[,K]", help="put the PCD between stick and actuator (s, s, gain)"
    )
    p.add_argument(
        "--compensator",
        metavar="NAME[:KEY=VALUE,...]",
        help="put a corrector between stick and actuator, by its what-if name with its parameters "
        "(SI, as in the JSON's params): pcd:t1_s=0.8,t2_s=0.35, command_gain:gain=0.5, "
        "phase_compensated_rate_limiter (at 99.9%% of --rate-limit), ...",
    )
    p.add_argument(
        "--task",
        metavar="sines|sines:A@W,...|step[:DEG]",
        default="sines",
        help="tracking task: the default sum of sines (2@0.31,1.2@0.73,0.6@1.57: deg@rad/s), your own "
        "sines, or a step (default 1 deg)",
    )
    p.add_argument(
        "--duration", metavar="S", type=float, default=120.0, help="session length, s (default 120)"
    )
    p.add_argument(
        "--dt",
        metavar="S",
        type=float,
        default=0.01,
        help="JSBSim step and log interval, s (default 0.01)",
    )
    p.add_argument(
        "--attitude-limit",
        metavar="DEG",
        type=float,
        default=60.0,
        help="stop when the attitude leaves the start by more, deg (default 60)",
    )
    p.add_argument(
        "--out", metavar="PATH.csv|.tlog", help="write the session (and PATH.truth.json beside it)"
    )
    p.add_argument("--truth", metavar="PATH", help="write the truth JSON here instead")
    p.add_argument("--json", metavar="PATH|-", help="write the truth JSON document (- for stdout)")
    p.set_defaults(handler=run)


def _numbers(option: str, text: str, count: tuple[int, ...]) -> list[float]:
    parts = [s.strip() for s in text.split(",")]
    try:
        values = [float(s) for s in parts]
    except ValueError as exc:
        raise _output.UsageError(f"{option} takes comma-separated numbers, got {text!r}.") from exc
    if len(values) not in count or not all(math.isfinite(v) for v in values):
        want = " or ".join(str(c) for c in count)
        raise _output.UsageError(f"{option} takes {want} finite numbers, got {text!r}.")
    return values


def parse_pilot(text: str) -> Any:
    """``"KP,TL,TI,TAU"`` to a :class:`~pio_inspect.config.PilotConfig` (UsageError otherwise)."""
    from ..config import PilotConfig

    kp, tl, ti, tau = _numbers("--pilot", text, (4,))
    if not (kp > 0 and tl >= 0 and ti >= 0 and 0 <= tau <= 5 and (ti > 0 or tl == 0)):
        raise _output.UsageError(
            f"--pilot needs KP > 0, TL >= 0, TI > 0 (or TL = TI = 0) and 0 <= TAU <= 5 s, got {text!r}."
        )
    return PilotConfig(kp=kp, tl_s=tl, ti_s=ti, tau_s=tau)


def parse_gain_schedule(text: str | None) -> Any:
    """``"T:F,T:F,..."`` to a :class:`~pio_inspect.sim.GainSchedule`, or None."""
    if text is None:
        return None
    from ..sim.tasks import GainSchedule

    times: list[float] = []
    factors: list[float] = []
    for item in text.split(","):
        pair = item.split(":")
        try:
            t, f = (float(s) for s in pair)
        except ValueError as exc:
            raise _output.UsageError(f"--gain-schedule takes time:factor pairs, got {item!r}.") from exc
        times.append(t)
        factors.append(f)
    if not all(math.isfinite(v) and v >= 0 for v in times + factors):
        raise _output.UsageError(f"--gain-schedule takes finite times and factors >= 0, got {text!r}.")
    if any(b <= a for a, b in itertools.pairwise(times)):
        raise _output.UsageError(f"--gain-schedule times must increase, got {text!r}.")
    return GainSchedule(times_s=tuple(times), kp_factor=tuple(factors))


def parse_task(text: str, duration_s: float) -> Any:
    """``sines``, ``sines:A@W,...`` (deg @ rad/s) or ``step[:DEG]`` to an InputConfig."""
    from ..config import InputConfig

    kind, _, rest = text.partition(":")
    kind = kind.strip().lower()
    if kind == "step":
        amp = _numbers("--task step", rest, (1,))[0] if rest else 1.0
        return InputConfig(kind="step", amplitude_rad=math.radians(amp), duration_s=duration_s)
    if kind != "sines":
        raise _output.UsageError(f"--task is sines, sines:A@W,... or step[:DEG], got {text!r}.")
    pairs: list[tuple[float, float]] = list(DEFAULT_SINES)
    if rest:
        pairs = []
        for item in rest.split(","):
            a, at, w = item.partition("@")
            try:
                pair = (float(a), float(w))
            except ValueError as exc:
                raise _output.UsageError(
                    f"--task sines takes AMPLITUDE_DEG@FREQUENCY_RAD_S pairs, got {item!r}."
                ) from exc
            if not (at and all(math.isfinite(v) for v in pair) and pair[1] > 0):
                raise _output.UsageError(
                    f"--task sines needs finite amplitudes and frequencies > 0, got {item!r}."
                )
            pairs.append(pair)
    return InputConfig(
        kind="sines",
        amplitudes_rad=tuple(math.radians(a) for a, _ in pairs),
        frequencies_rad_s=tuple(w for _, w in pairs),
        duration_s=duration_s,
    )


def _positive(option: str, value: float | None, upper: float = math.inf) -> None:
    if value is not None and not (math.isfinite(value) and 0 < value <= upper):
        raise _output.UsageError(f"{option} must be > 0 and at most {upper:g}, got {value}.")


def _compensator(text: str, rate_limit_rad_s: float | None) -> Any:
    """``--compensator NAME[:KEY=VALUE,...]`` (:func:`pio_inspect.loop.registry.build_compensator`).

    Raises
    ------
    UsageError
        For an unknown name, a malformed text, or a parameter that is unknown, missing or invalid.
    """
    from ..loop import registry

    try:
        return registry.build_compensator(text, registry.LoopSetting(rate_limit_rad_s=rate_limit_rad_s))
    except ValueError as exc:  # CompensatorError is one: it names the parameter
        raise _output.UsageError(f"--compensator: {str(exc).rstrip('.')}.") from exc


def run(args: argparse.Namespace) -> int:
    from ..fly import FlightCondition, SessionSpec, fly, list_aircraft
    from ..fly.record import history, truth

    if args.list:
        for name in list_aircraft():
            print(name)
        return _output.EXIT_OK
    if args.aircraft is None:
        raise _output.UsageError("fly needs an AIRCRAFT (pio-inspect fly --list shows them).")
    _positive("--duration", args.duration, 3600.0)
    _positive("--dt", args.dt, 0.05)
    _positive("--speed", args.speed, 1900.0)
    _positive("--altitude", args.altitude, 98000.0)
    _positive("--rate-limit", args.rate_limit, 1e5)
    _positive("--position-limit", args.position_limit, 180.0)
    _positive("--attitude-limit", args.attitude_limit, 180.0)
    _positive("--actuator-tau", args.actuator_tau, 10.0)
    if args.dt < 0.001:
        raise _output.UsageError(f"--dt must be at least 0.001 s, got {args.dt}.")
    if not (math.isfinite(args.remnant) and args.remnant >= 0):
        raise _output.UsageError(f"--remnant must be >= 0 deg, got {args.remnant}.")
    out = None if args.out is None else Path(args.out)
    if out is not None and out.suffix.lower() not in (".csv", ".tlog"):
        raise _output.UsageError(f"--out must end in .csv or .tlog, got {args.out!r}.")
    truth_out = args.truth
    if truth_out is None and out is not None:
        truth_out = str(out.with_name(out.stem + ".truth.json"))
    _output.check_output_paths(out=args.out, truth=truth_out, json=args.json)

    from ..config import ActuatorConfig
    from ..sim.tasks import Remnant

    pcd = None
    if args.pcd is not None:
        from ._pio_summary import parse_pcd  # heavy (the analysis): only when a PCD is asked for

        parsed = parse_pcd(args.pcd)
        if isinstance(parsed, str):
            raise _output.UsageError("fly takes --pcd T1,T2[,K] (no 'optimise').")
        pcd = parsed
    compensator = None
    if args.compensator is not None:
        if pcd is not None:
            raise _output.UsageError("fly takes --pcd or --compensator, not both.")
        compensator = _compensator(
            args.compensator,
            None if args.rate_limit is None else math.radians(args.rate_limit),
        )
    spec = SessionSpec(
        aircraft=args.aircraft,
        condition=FlightCondition(
            speed_m_s=args.speed * 1852.0 / 3600.0,
            altitude_m=args.altitude * 0.3048,
            trim=not args.no_trim,
        ),
        pilot=parse_pilot(args.pilot),
        task=parse_task(args.task, args.duration),
        actuator=ActuatorConfig(
            time_constant_s=args.actuator_tau,
            rate_limit_rad_s=None if args.rate_limit is None else math.radians(args.rate_limit),
            position_limit_rad=None
            if args.position_limit is None
            else math.radians(args.position_limit),
        ),
        axis=args.axis,
        pcd=pcd,
        compensator=compensator,
        remnant=Remnant(std_rad=math.radians(args.remnant), seed=args.seed)
        if args.remnant > 0
        else None,
        gain_schedule=parse_gain_schedule(args.gain_schedule),
        attitude_limit_rad=math.radians(args.attitude_limit),
        dt_s=args.dt,
    )
    session = fly(spec)
    doc = truth(session)
    if out is not None:
        log = history(session)
        if out.suffix.lower() == ".csv":
            from parsers.writers.csv import write_csv

            write_csv(out, log)
        else:
            from parsers.writers.tlog import write_tlog

            write_tlog(out, log)
    if truth_out is not None:
        _output.write_json(doc, truth_out)
    if args.json is not None:
        _output.write_json(doc, args.json)
    if args.json != "-":
        _summary(doc, out, sys.stdout)
    if session.stop is not None:
        _output.warn(f"{session.spec.aircraft}: {session.stop.text}.")
    return _output.EXIT_OK


def _summary(doc: dict[str, Any], out: Path | None, stream: Any) -> None:
    c = doc["condition"]
    trim = "trimmed" if c["trimmed"] else "untrimmed"
    lines = [
        f"{doc['aircraft']}: {doc['axis']} tracking, {doc['duration_s']:.1f} s at {c['speed_kt']:.0f} kt, "
        f"{c['altitude_ft']:.0f} ft ({trim}, start attitude {c['start_attitude_deg']:.1f} deg)",
        f"  stick full scale {doc['full_scale_deg']:.1f} deg of surface; actuator rate-saturated "
        f"{doc['rate_saturated_fraction']:.1%} of the time, stick at full travel "
        f"{doc['stick_at_travel_fraction']:.1%}",
    ]
    comp = doc.get("compensator")
    if comp is not None:
        lines.append(
            f"  corrector between stick and actuator: {_output.terminal_safe(comp['label'], 120)}"
        )
    hg = doc.get("high_gain")
    if hg is not None:
        f = hg["frequency_rad_s"]
        freq = "" if f is None else f" at {f:.2f} rad/s"
        lines.append(
            f"  high-gain window {hg['window_s'][0]:.0f}-{hg['window_s'][1]:.0f} s: oscillation "
            f"{hg['amplitude_deg']:.2g} deg{freq} (band-passed tracking error)"
        )
    if doc["stopped"] is not None:
        lines.append(f"  {doc['stopped']['text']}")
    if out is not None:
        lines.append(f"  wrote {out} and its truth JSON")
    stream.write("\n".join(lines) + "\n")
