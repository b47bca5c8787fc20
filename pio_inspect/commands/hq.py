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
        help="handling-qualities and PIO-prediction criteria of a vehicle model",
        description="The bandwidth criterion (stick to pitch attitude, actuator and delay "
        "included), Gibson's phase rate, the pitch-rate transient criterion, Neal-Smith, "
        "Smith-Geddes and CAP of the vehicle in CONFIG.toml (see docs/frequency-domain.md and "
        "docs/pio-criteria.md). The packaged Level boundaries are marked unverified; --levels reads "
        "a digitisation of the published figures instead.",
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
    from ..hq.prediction import vehicle_pio_criteria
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
        **vehicle_pio_criteria(
            config.vehicle, config.actuator, category=cat, levels_table=levels_table
        ).to_dict(),
    }


def run(args: argparse.Namespace) -> int:
    _output.check_output_paths(inputs=(args.config,), json=args.json)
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
    lines += _pio_criteria_lines(doc)
    return "\n".join(lines) + "\n"


def _level(v: Any) -> str:
    return "not judged" if v is None else f"Level {v}"


def _pio_criteria_lines(doc: dict[str, Any]) -> list[str]:
    """The Neal-Smith, Smith-Geddes and CAP lines of the summary."""
    ns, sg, cap = doc["neal_smith"], doc["smith_geddes"], doc["cap"]
    lines = [
        f"Neal-Smith (closed-loop bandwidth {ns['bandwidth_rad_s']:g} rad/s, pilot delay "
        f"{ns['pilot_delay_s']:g} s):"
    ]
    if ns["applicable"]:
        lines += [
            f"  pilot compensation {ns['compensation_deg']:+.1f} deg, resonance peak "
            f"{ns['resonance_peak_db']:.1f} dB (droop {ns['droop_db']:.1f} dB)",
            f"  {_level(ns['level'])} ({_boundaries(ns['level_boundaries'])})",
        ]
    else:
        lines.append(f"  {ns['reason']}")
    lines += [
        "Smith-Geddes:",
        f"  criterion frequency {sg['criterion_frequency_rad_s']:.2f} rad/s (gain slope "
        f"{sg['gain_slope_db_oct']:.2f} dB/octave), phase {sg['phase_deg']:.1f} deg",
    ]
    if sg["phase_parameter_deg"] is None:
        lines.append(f"  phase parameter not given: {sg['phase_parameter_reason']}")
    else:
        lines.append(f"  phase parameter {sg['phase_parameter_deg']:.1f} deg")
    pio = "attitude PIO predicted" if sg["attitude_pio"] else "no attitude PIO predicted"
    if sg["nz_pio"]:
        pio += "; normal-acceleration PIO predicted"
    level = _level(sg["level"])
    if sg["level"] is None:
        level += " (the Level depends on the missing phase parameter)"
    lines.append(f"  {pio}; {level} ({_boundaries(sg['level_boundaries'])})")
    lines.append("CAP (control anticipation parameter):")
    if cap["applicable"]:
        lines += [
            f"  CAP {cap['cap']:.3f} 1/(g s^2), short-period damping {cap['damping']:.3f}, "
            f"omega_sp {cap['omega_sp_rad_s']:.3f} rad/s, n/alpha {cap['n_alpha_g_rad']:.2f} g/rad",
            f"  {_level(cap['level'])} (Category {cap['category']}; {_boundaries(cap['level_boundaries'])})",
        ]
    else:
        lines.append(f"  {cap['reason']}")
    return lines
