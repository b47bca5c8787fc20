"""``pio-inspect whatif CONFIG.toml``: the loop without and with its correctors, side by side."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import PioInspectError
from . import _output

if TYPE_CHECKING:
    from ..config import ModelConfig
    from ..sim import SimulationResult
    from ..whatif import WhatIfResult

__all__ = ["format_whatif", "register", "run", "write_csv"]

_DEG = 180.0 / math.pi


def register(sub: Any) -> None:
    p = sub.add_parser(
        "whatif",
        help="simulate a pilot-vehicle model without and with the PCD (or other correctors) and compare",
        description="Simulate the closed loop of CONFIG.toml (vehicle, actuator, pilot, task) "
        "without a corrector and, when the config has a [pcd] table, with it (and with each "
        "--compensator); print the comparison.",
    )
    p.add_argument("config", metavar="CONFIG.toml", help="model configuration (see docs/simulation.md)")
    p.add_argument("--json", metavar="PATH|-", help="write the JSON document (- for stdout)")
    p.add_argument("--csv", metavar="PATH", help="write the time histories as CSV")
    p.add_argument(
        "--csv-step",
        metavar="S",
        type=float,
        default=0.01,
        help="time step of the CSV rows in seconds (samples of the simulation; default 0.01)",
    )
    p.add_argument(
        "--dt", metavar="S", type=float, default=0.001, help="simulation step (default 0.001 s)"
    )
    p.add_argument(
        "--duration", metavar="S", type=float, help="run length (default: [input] duration_s)"
    )
    add_compensator_argument(p)
    p.set_defaults(handler=run)


def add_compensator_argument(p: Any) -> None:
    """``--compensator NAME`` (repeatable, or comma-separated) of ``whatif`` and ``optimise``."""
    p.add_argument(
        "--compensator",
        metavar="NAME",
        action="append",
        help="also replay this corrector: pcd, pcd_optimised, phase_compensated_rate_limiter, "
        "command_gain, any other registered corrector, or all (repeat or separate with commas; "
        "default the config's [pcd] only)",
    )


def compensator_names(values: list[str] | None) -> tuple[str, ...] | None:
    """The ``--compensator`` names, checked (None when the option was not given).

    Raises
    ------
    UsageError
        For an unknown name (the message lists the known ones).
    """
    if not values:
        return None
    from ._pio_summary import parse_compensators

    try:
        return parse_compensators(",".join(values))
    except _output.UsageError as exc:
        raise _output.UsageError(str(exc).replace("--compensators", "--compensator")) from exc


def correctors_for(config: ModelConfig, names: tuple[str, ...] | None) -> tuple[Any, tuple[str, ...]]:
    """The correctors to replay for a configuration: its PCD, plus ``names`` (with notes).

    Raises
    ------
    PioInspectError
        Where a corrector cannot be set up for the loop (the message says which and why).
    """
    from ..whatif import build_correctors

    if names is None:
        return None, ()
    if config.pcd is not None and "pcd" not in names:
        names = ("pcd", *names)
    return build_correctors(names, config, pcd=config.pcd, pcd_note="the config's [pcd]")


def run(args: argparse.Namespace) -> int:
    if not (math.isfinite(args.dt) and 0 < args.dt <= 0.05):
        raise _output.UsageError(f"--dt must be in (0, 0.05] s, got {args.dt}.")
    if args.duration is not None and not (math.isfinite(args.duration) and 0 < args.duration <= 36000):
        raise _output.UsageError(f"--duration must be in (0, 36000] s, got {args.duration}.")
    if not (math.isfinite(args.csv_step) and args.csv_step > 0):
        raise _output.UsageError(f"--csv-step must be > 0, got {args.csv_step}.")
    _output.check_output_paths(inputs=(args.config,), json=args.json, csv=args.csv)
    names = compensator_names(getattr(args, "compensator", None))
    from ..config import load_model_config
    from ..whatif import whatif

    config = load_model_config(args.config)
    built, notes = correctors_for(config, names)
    try:
        result = whatif(config, compensators=built, notes=notes, dt_s=args.dt, duration_s=args.duration)
    except ValueError as exc:
        raise PioInspectError(f"{args.config}: cannot simulate: {exc}.") from exc
    if args.csv:
        try:
            write_csv(result, args.csv, args.csv_step)
        except OSError as exc:
            raise PioInspectError(f"{args.csv}: cannot write the CSV ({exc.strerror}).") from exc
    if args.json:
        doc = result.to_dict()
        doc["config"] = args.config
        doc["dt_s"] = args.dt
        doc["duration_s"] = float(result.without_pcd.time_s[-1])
        _output.write_json(doc, args.json)
    if args.json != "-":
        sys.stdout.write(format_whatif(result, args.config))
    return _output.EXIT_OK


def _fmt(x: float, spec: str) -> str:
    if math.isinf(x):
        return "diverged"
    return "n/a" if math.isnan(x) else format(x, spec)


def format_whatif(result: WhatIfResult, config_path: str) -> str:
    """The human-readable comparison."""
    import numpy as np

    safe = _output.terminal_safe
    runs: list[tuple[str, SimulationResult]] = [("without PCD", result.without_pcd)]
    for r in result.runs:
        runs.append(("with PCD" if r.name == "pcd" else r.name[:13], r.run))
    t_end = float(result.without_pcd.time_s[-1])
    lines = [
        f"config    {safe(config_path, 300)}",
        f"run       {t_end:.1f} s at {result.without_pcd.dt_s * 1000:g} ms steps",
        "",
        f"{'':<14}" + "".join(f"{name:>14}" for name, _ in runs),
    ]
    rows: list[tuple[str, Any]] = [
        ("PIO", lambda r: "yes" if r.verdict.pio else "no"),
        ("amplitude deg", lambda r: _fmt(r.verdict.amplitude_deg, ".3f")),
        ("growth ratio", lambda r: _fmt(r.verdict.growth_ratio, ".3f")),
        ("freq rad/s", lambda r: _fmt(r.verdict.frequency_rad_s, ".2f")),
        ("rate-sat %", lambda r: _fmt(100.0 * r.verdict.rate_saturated_fraction, ".2f")),
        ("peak pitch deg", lambda r: _fmt(float(np.nanmax(np.abs(r.pitch_rad))) * _DEG, ".2f")),
    ]
    for label, cell in rows:
        lines.append(f"{label:<14}" + "".join(f"{cell(r):>14}" for _, r in runs))
    lines.append("")
    w = result.without_pcd.verdict
    if result.with_pcd is None:
        lines.append("no [pcd] table in the config: only the loop without the PCD was simulated.")
    else:
        p = result.with_pcd.verdict
        ratio = result.suppression_ratio
        ratio_txt = "n/a" if ratio is None else f"{ratio:.3f}"
        lines.append(f"suppression ratio (final amplitude with / without PCD): {ratio_txt}")
        if w.pio and not p.pio:
            lines.append("verdict: PIO without the PCD; the PCD removes it.")
        elif w.pio and p.pio:
            lines.append("verdict: PIO without the PCD and with it: the PCD does not remove it.")
        elif not w.pio and p.pio:
            lines.append("verdict: no PIO without the PCD, but a PIO with it.")
        else:
            lines.append("verdict: no PIO either way.")
    if len(result.runs) > 1 or (result.runs and result.runs[0].name != "pcd"):
        from ._pio_summary import corrector_lines

        table = corrector_lines(result, "over the whole run")
        lines.extend(line.removeprefix(" " * 10) for line in table)
    for n in result.notes:
        lines.append(f"note: {safe(n, 300)}")
    if w.diverged or any(r.diverged for r in result.runs):
        lines.append("note: a run diverged (|error| > 1000 rad) and was stopped; it is reported.")
    lines.append("(definitions: docs/simulation.md)")
    return "\n".join(lines) + "\n"


def write_csv(result: WhatIfResult, path: str, step_s: float) -> None:
    """Write the histories every ``step_s`` (the columns of docs/json.md first)."""
    import numpy as np

    base = result.without_pcd
    stride = max(1, round(step_s / base.dt_s))
    idx = np.arange(0, base.time_s.size, stride)
    cols: dict[str, Any] = {
        "time_s": base.time_s[idx],
        "target_deg": base.target_rad[idx] * _DEG,
        "pitch_deg_without_pcd": base.pitch_rad[idx] * _DEG,
    }
    if result.with_pcd is not None:
        cols["pitch_deg_with_pcd"] = result.with_pcd.pitch_rad[idx] * _DEG
    for entry in result.runs:
        if entry.name != "pcd":
            cols[f"pitch_deg_with_{entry.name}"] = entry.run.pitch_rad[idx] * _DEG
    runs = [("without_pcd", base)]
    if result.with_pcd is not None:
        runs.append(("with_pcd", result.with_pcd))
    for tag, r in runs:
        cols[f"pitch_rate_deg_s_{tag}"] = r.pitch_rate_rad_s[idx] * _DEG
        cols[f"pilot_out_deg_{tag}"] = r.pilot_out_rad[idx] * _DEG
        cols[f"actuator_cmd_deg_{tag}"] = r.actuator_cmd_rad[idx] * _DEG
        cols[f"surface_deg_{tag}"] = r.surface_rad[idx] * _DEG
        cols[f"surface_rate_deg_s_{tag}"] = r.surface_rate_rad_s[idx] * _DEG
        cols[f"rate_saturated_{tag}"] = r.rate_saturated[idx].astype(int)
    names = list(cols)
    data = np.column_stack([np.asarray(cols[k], dtype=float) for k in names])
    with Path(path).open("w", encoding="utf-8", newline="") as fh:
        fh.write(",".join(names) + "\n")
        for row in data:
            fh.write(",".join(_cell(v) for v in row) + "\n")


def _cell(v: float) -> str:
    if not math.isfinite(v):
        return ""
    return f"{v:.6g}"
