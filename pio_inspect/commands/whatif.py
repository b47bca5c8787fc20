"""``pio-inspect whatif CONFIG.toml``: the loop with and without the PCD, side by side."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import PioInspectError
from . import _output

if TYPE_CHECKING:
    from ..sim import SimulationResult, WhatIfResult

__all__ = ["format_whatif", "register", "run", "write_csv"]

_DEG = 180.0 / math.pi


def register(sub: Any) -> None:
    p = sub.add_parser(
        "whatif",
        help="simulate a pilot-vehicle model with and without the PCD and compare",
        description="Simulate the closed loop of CONFIG.toml (vehicle, actuator, pilot, task) "
        "without the PCD and, when the config has a [pcd] table, with it; print the comparison.",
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
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    if not (math.isfinite(args.dt) and 0 < args.dt <= 0.05):
        raise _output.UsageError(f"--dt must be in (0, 0.05] s, got {args.dt}.")
    if args.duration is not None and not (math.isfinite(args.duration) and 0 < args.duration <= 36000):
        raise _output.UsageError(f"--duration must be in (0, 36000] s, got {args.duration}.")
    if not (math.isfinite(args.csv_step) and args.csv_step > 0):
        raise _output.UsageError(f"--csv-step must be > 0, got {args.csv_step}.")
    _output.check_output_paths(json=args.json, csv=args.csv)
    from ..config import load_model_config
    from ..sim import whatif

    config = load_model_config(args.config)
    try:
        result = whatif(config, dt_s=args.dt, duration_s=args.duration)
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
    if result.with_pcd is not None:
        runs.append(("with PCD", result.with_pcd))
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
    if w.diverged or (result.with_pcd is not None and result.with_pcd.verdict.diverged):
        lines.append("note: a run diverged (|error| > 1000 rad) and was stopped.")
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
