"""``pio-inspect hq CONFIG.toml``: handling-qualities criteria of the vehicle model."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING, Any

from . import _output

if TYPE_CHECKING:
    from ..config import ModelConfig
    from ..hq.levels import Category, LevelsTable

__all__ = ["build_document", "format_hq", "register", "run"]


def register(sub: Any) -> None:
    p = sub.add_parser(
        "hq",
        help="handling-qualities criteria of a vehicle model (bandwidth, transient)",
        description="The bandwidth criterion (stick to pitch attitude, actuator and delay "
        "included), Gibson's phase rate and the pitch-rate transient criterion of the vehicle in "
        "CONFIG.toml (see docs/frequency-domain.md). The packaged Level boundaries are marked "
        "unverified; --levels reads a digitisation of the published figures instead.",
    )
    p.add_argument("config", metavar="CONFIG.toml", help="model configuration")
    p.add_argument("--json", metavar="PATH|-", help="write the JSON document (- for stdout)")
    p.add_argument(
        "--category",
        choices=("A", "C"),
        default="A",
        help="flight-phase category of the bandwidth Level (default A)",
    )
    p.add_argument(
        "--levels",
        metavar="LEVELS.toml",
        help="Level boundaries to judge against, in the schema of the packaged "
        "pio_inspect/data/hq_levels_v1.toml (see docs/frequency-domain.md); default: the packaged ones",
    )
    p.set_defaults(handler=run)


def build_document(
    config: ModelConfig, category: str = "A", levels_table: LevelsTable | None = None
) -> dict[str, Any]:
    """The ``hq --json`` document (Level boundaries from ``levels_table``, the packaged ones by default)."""
    from ..hq import vehicle_bandwidth
    from ..hq.transient import transient_criterion

    cat: Category = "C" if category == "C" else "A"
    rest: Category = "A" if cat == "C" else "C"
    bw = vehicle_bandwidth(config, category=cat, levels_table=levels_table)
    other = vehicle_bandwidth(config, category=rest, levels_table=levels_table)
    bandwidth = bw.to_dict()
    bandwidth["level_by_category"] = {cat: bw.level, other.category: other.level}
    return {
        "file": config.path,
        "bandwidth": bandwidth,
        "gibson": {
            "phase_rate_deg_hz": bw.phase_rate_deg_hz,
            "w180_rad_s": bw.w180_rad_s,
            "applicable": bw.applicable,
        },
        "transient": transient_criterion(config, levels_table=levels_table).to_dict(),
    }


def run(args: argparse.Namespace) -> int:
    _output.check_output_paths(json=args.json)
    from ..config import load_model_config
    from ..hq.levels import load_levels

    config = load_model_config(args.config)
    table = load_levels(args.levels) if args.levels else None
    doc = build_document(config, args.category, table)
    if args.json:
        _output.write_json(doc, args.json)
    if args.json != "-":
        sys.stdout.write(format_hq(doc))
    return _output.EXIT_OK


def _f(v: Any, fmt: str) -> str:
    return "-" if v is None else format(v, fmt)


def _boundaries(lb: dict[str, Any]) -> str:
    state = "verified" if lb["verified"] else "UNVERIFIED"
    where = f" from {_output.terminal_safe(str(lb['file']), 200)}" if lb.get("file") else ""
    return f"boundaries {state}{where}"


def format_hq(doc: dict[str, Any]) -> str:
    """The human-readable summary of ``hq``."""
    b = doc["bandwidth"]
    t = doc["transient"]
    lines = [f"file        {_output.terminal_safe(str(doc['file']), 300)}", "bandwidth criterion:"]
    if b["applicable"]:
        lines += [
            f"  w_BW      {b['w_bw_rad_s']:.3f} rad/s ({b['limited_by']}-limited; "
            f"phase {_f(b['w_bw_phase_rad_s'], '.3f')}, gain {_f(b['w_bw_gain_rad_s'], '.3f')})",
            f"  w_180     {b['w180_rad_s']:.3f} rad/s",
            f"  tau_p     {b['tau_p_s']:.3f} s",
            f"  phase rate {b['phase_rate_deg_hz']:.1f} deg/Hz (Gibson)",
            f"  Level     {b['level']} (Category {b['category']}; {_boundaries(b['level_boundaries'])})",
        ]
    else:
        lines.append(f"  {b['reason']}")
    lines.append("transient criterion (pitch-rate step):")
    if t["applicable"]:
        lines += [
            f"  omega_ss  {t['omega_ss_rad_s']:.3f} rad/s per {t['step_deg']:.3g} deg of stick",
            f"  d_omega1  {t['d_omega1_rad_s']:.3f} rad/s   d_omega2 {_f(t['d_omega2_rad_s'], '.3f')} rad/s",
            f"  div       {_f(t['div'], '.3f')}   tau_0 {t['tau0_s']:.3f} s",
            f"  Level     {_f(t['level'], 'd')} ({_boundaries(t['level_boundaries'])})",
        ]
    else:
        lines.append(f"  {t['reason']}")
    return "\n".join(lines) + "\n"
