"""``pio-inspect info LOG``: what a log holds (format, duration, signals, events, damage)."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING, Any

from . import _output

if TYPE_CHECKING:
    from parsers import LogRecord

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    p = sub.add_parser("info", help="what is in a log: format, duration, signals, diagnostics")
    p.add_argument("log", metavar="LOG", help="a flight log (format recognised from its content)")
    p.add_argument("--json", metavar="PATH|-", help="write the JSON document (- for stdout)")
    p.add_argument("--map", metavar="PATH.toml", help="map log fields to canonical signals")
    p.add_argument("--system-id", type=int, help="MAVLink system id of the vehicle")
    p.add_argument("--strict", action="store_true", help="treat any damage as failure")
    p.set_defaults(handler=run)


def read_for_command(args: argparse.Namespace) -> LogRecord:
    """Read ``args.log`` with the options every log command shares (map, system id, strict)."""
    from ..api import read_log

    system_id = getattr(args, "system_id", None)
    if system_id is not None and not 0 <= system_id <= 255:
        raise _output.UsageError(f"--system-id must be a MAVLink system id, 0-255, got {system_id}.")
    with _output.progress_bar(f"reading {args.log}") as progress:
        return read_log(
            args.log,
            mapping=getattr(args, "map", None) or None,
            system_id=system_id,
            strict=getattr(args, "strict", False),
            progress=progress,
        )


def run(args: argparse.Namespace) -> int:
    _output.check_output_paths(inputs=(args.log, getattr(args, "map", None)), json=args.json)
    record = read_for_command(args)
    if args.json:
        _output.write_json(record.to_dict(), args.json)
    if args.json != "-":
        sys.stdout.write(format_info(record))
    return _output.report_damage(record)


def format_info(record: LogRecord) -> str:
    """The human-readable summary of ``info``."""
    import numpy as np

    safe = _output.terminal_safe
    lines = [
        f"file      {safe(record.file, 300)}",
        f"format    {record.format}",
        f"duration  {_duration_text(record)}",
    ]
    if record.vehicle:
        lines.append(f"vehicle   {safe(record.vehicle)}")
    if record.time_origin_s is not None:
        lines.append(
            f"clock     t = 0 is {record.time_origin_s:.3f} s on the log's "
            f"{safe(record.time_origin_clock or 'clock', 80)}"
        )
    if len(record.segments) > 1:
        lines.append(f"segments  {len(record.segments)} (clock resets or reboots split the log)")
    lines.append("")
    if record.signals:
        width = max(14, *(len(safe(name, 40)) for name in record.signals))
        lines.append(f"{'signal':<{width}} {'samples':>8} {'rate Hz':>8}  {'unit':<6} source")
        for name, s in record.signals.items():
            valid = int(np.count_nonzero(np.isfinite(s.values)))
            invalid = "" if valid == s.samples else f" ({valid} of {s.samples} samples valid)"
            lines.append(
                f"{safe(name, 40):<{width}} {s.samples:>8} {s.rate_hz:>8.1f}  {s.unit:<6} "
                f"{safe(s.source, 80)}{invalid}"
            )
    else:
        lines.append("no canonical signals found (see the diagnostics; a --map file can name them)")
    if record.events:
        lines.append("")
        lines.append(f"events ({len(record.events)}):")
        for e in record.events[:20]:
            lines.append(f"  {e.time_s:8.2f} s  {e.kind:<7} {safe(e.text, 100)}")
        if len(record.events) > 20:
            lines.append(f"  ... {len(record.events) - 20} more (see --json)")
    if record.parameters:
        lines.append("")
        lines.append(f"parameters: {len(record.parameters)}")
    if record.diagnostics:
        lines.append("")
        lines.append("diagnostics:")
        for d in record.diagnostics:
            tag = "damage" if d.damage else "note"
            kind = "" if d.kind == tag else f"{d.kind}: "  # no "[note] note:"
            count = _output.count_text(d.kind, d.message, d.count, d.damage)
            lines.append(f"  [{tag}] {kind}{safe(d.message, 300)}{count}")
    return "\n".join(lines) + "\n"


def _duration_text(record: LogRecord) -> str:
    """The log's span, or why there is none: it is measured on the signals read."""
    canonical = any(not n.startswith("raw:") and s.samples for n, s in record.signals.items())
    if canonical:
        return f"{record.duration_s:.1f} s"
    if record.signals and record.duration_s > 0:
        return f"{record.duration_s:.1f} s (of the raw streams; no canonical signals)"
    return "unknown: no canonical signals, and no message times were read"
