"""``pio-inspect watch CONNECTION``: live PIO warning from a MAVLink link (or a replayed log)."""

from __future__ import annotations

import argparse
import math
import os
import sys
from typing import Any

__all__ = ["register", "run"]


def _finite(text: str, zero_ok: bool) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and (value > 0 or (zero_ok and value == 0))):
        need = "0 (as fast as possible) or a positive factor" if zero_ok else "a positive number"
        raise argparse.ArgumentTypeError(f"expected {need}, got {text!r}")
    return value


def _positive(text: str) -> float:
    return _finite(text, zero_ok=False)


#: The slowest replay: 100 s of log per 10,000 s; slower is a mistyped factor, not a replay.
_MIN_SPEED = 0.01


def _speed(text: str) -> float:
    value = _finite(text, zero_ok=True)
    if 0 < value < _MIN_SPEED:
        raise argparse.ArgumentTypeError(
            f"expected 0 (as fast as possible) or a factor of at least {_MIN_SPEED:g}, got {text!r}"
        )
    return value


def register(sub: Any) -> None:
    p = sub.add_parser(
        "watch",
        help="live PIO warning from a MAVLink link (udpin/udpout/tcp/serial) or a replayed log",
        description="Watch a MAVLink link and warn of a PIO while it happens. CONNECTION is "
        "udpin:HOST:PORT (listen, e.g. udpin:0.0.0.0:14550), udpout:HOST:PORT, tcp:HOST:PORT or "
        "serial:DEVICE:BAUD; or give --replay LOG instead.",
    )
    p.add_argument("connection", metavar="CONNECTION", nargs="?", help="the link to watch")
    p.add_argument(
        "--replay", metavar="LOG", help="play a log as if it were live (instead of CONNECTION)"
    )
    p.add_argument(
        "--speed",
        type=_speed,
        default=1.0,
        metavar="X",
        help="replay speed factor (default 1; 0: as fast as possible)",
    )
    p.add_argument("--json", metavar="PATH|-", help="write the events as JSON lines (- for stdout)")
    p.add_argument(
        "--axis", choices=("pitch", "roll"), default="pitch", help="axis to watch (default pitch)"
    )
    p.add_argument(
        "--system-id",
        type=int,
        metavar="N",
        help="MAVLink system id of the vehicle (default: the one sending ATTITUDE)",
    )
    p.add_argument("--idle-exit", type=_positive, metavar="S", help="stop after S seconds without data")
    p.add_argument(
        "--heartbeat-timeout",
        type=_positive,
        default=5.0,
        metavar="S",
        help="report a missing HEARTBEAT or ATTITUDE after S seconds (default 5)",
    )
    p.add_argument(
        "--map",
        metavar="PATH.toml",
        help="map MAVLink fields to the stick, attitude and surface command (the offline --map file)",
    )
    p.add_argument("--record", metavar="PATH.tlog", help="write the received frames as a tlog")
    p.add_argument(
        "--report", metavar="PATH.html", help="on exit, write the offline report of what was received"
    )
    p.add_argument(
        "--quiet", action="store_true", help="no terminal view and no event lines: the summary only"
    )
    p.add_argument("--bell", action="store_true", help="ring the terminal bell at each PIO onset")
    p.add_argument(
        "--notify",
        action="store_true",
        help="send a MAVLink STATUSTEXT warning back over the link at each PIO onset",
    )
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    # one core: a multi-threaded BLAS on a busy ground-station machine is slower, not faster
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    import tempfile
    from pathlib import Path

    from ..watch import WatchError, WatchOptions, WatchSession, open_link, parse_connection
    from ..watch.replay import ReplayLink
    from . import _output

    if args.connection is None and args.replay is None:
        raise _output.UsageError(
            "give a CONNECTION to watch (e.g. udpin:0.0.0.0:14550) or --replay LOG."
        )
    if args.connection is not None and args.replay is not None:
        raise _output.UsageError(
            "give either CONNECTION (e.g. udpin:0.0.0.0:14550) or --replay LOG, not both."
        )
    if args.system_id is not None and not 1 <= args.system_id <= 255:
        raise _output.UsageError(
            f"--system-id must be a MAVLink system id, 1-255, got {args.system_id}."
        )
    _output.check_output_paths(
        inputs=(args.replay, args.map), json=args.json, record=args.record, report=args.report
    )
    mapping = None
    if args.map:
        from ..watch.mapped import load_live_map

        mapping = load_live_map(args.map, args.axis)
        if mapping.unused:
            sys.stderr.write(
                f"pio-inspect: note: {args.map}: not read live: {', '.join(mapping.unused)}\n"
            )
    link = (
        ReplayLink(args.replay, args.speed)
        if args.replay
        else open_link(parse_connection(args.connection))
    )
    json_out: Any = None
    record_path = Path(args.record) if args.record else None
    tmpdir: tempfile.TemporaryDirectory[str] | None = None
    if args.report and record_path is None:
        tmpdir = tempfile.TemporaryDirectory(prefix="pio-inspect-watch-")
        record_path = Path(tmpdir.name) / "session.tlog"
    record_fh: Any = None
    try:
        if args.json == "-":
            json_out = sys.stdout
        elif args.json:
            try:
                json_out = open(args.json, "w", encoding="utf-8")  # noqa: SIM115
            except OSError as exc:
                raise WatchError(f"{args.json}: cannot write the events ({exc.strerror}).") from exc
        if record_path is not None:
            try:
                record_fh = record_path.open("wb")
            except OSError as exc:
                raise WatchError(f"{record_path}: cannot write the recording ({exc.strerror}).") from exc
        status = _watch(args, link, json_out, record_fh, WatchSession, WatchOptions, mapping)
        if record_fh is not None:
            record_fh.close()
            record_fh = None
        if args.report and record_path is not None:
            _report(record_path, args, _output, getattr(link, "vehicle", ""))
        return status
    finally:
        link.close()
        if record_fh is not None:
            record_fh.close()
        if json_out is not None and json_out is not sys.stdout:
            json_out.close()
        if tmpdir is not None:
            tmpdir.cleanup()


def _watch(
    args: argparse.Namespace,
    link: Any,
    json_out: Any,
    record_fh: Any,
    session_cls: Any,
    options_cls: Any,
    mapping: Any = None,
) -> int:
    import json

    from ..watch.events import WatchEvent

    view: Any = None
    show_view = not args.quiet and args.json != "-" and sys.stderr.isatty()
    if show_view:
        from rich.console import Console

        from ..watch.view import TerminalView

        view = TerminalView(Console(stderr=True), bell=args.bell)

    def on_event(event: WatchEvent) -> None:
        if json_out is not None:
            json_out.write(json.dumps(event.to_dict(), ensure_ascii=False, allow_nan=False) + "\n")
            json_out.flush()
        if view is not None:
            view.on_event(event)
        elif not args.quiet and args.json != "-":
            line = _event_line(event)
            if line:
                sys.stderr.write(line + "\n")
                if args.bell and event.event == "pio_onset":
                    sys.stderr.write("\a")
                sys.stderr.flush()

    options = options_cls(
        axis=args.axis,
        system_id=args.system_id,
        idle_exit_s=args.idle_exit,
        heartbeat_timeout_s=args.heartbeat_timeout,
        notify=args.notify,
        mapping=mapping,
    )
    session: Any = session_cls(
        link,
        options,
        on_event=on_event,
        record=record_fh,
        flight_events=_flight_event_hook(args.axis),
        on_tick=(lambda: view.refresh(session)) if view is not None else None,
    )
    if view is not None:
        with view:
            summary = session.run()
            view.refresh(session, force=True)
    else:
        summary = session.run()
    doc = summary.to_dict()
    if args.json != "-":
        sys.stdout.write(format_summary(doc))
    return _damage_status(session.splitter.counts)


def _damage_status(counts: Any) -> int:
    """Status 3 (a result from damaged input, as ``analyse`` gives it) when frames were skipped as
    damage (:meth:`~pio_inspect.watch.frames.FrameCounts.skipped`), with one line on standard
    error saying how many; 0 otherwise."""
    from . import _output

    skipped = counts.skipped()
    if not any(skipped.values()):
        return _output.EXIT_OK
    counted = ", ".join(f"{n} {what}" for what, n in skipped.items() if n)
    _output.warn(
        f"watch: the stream was damaged; the result uses the {counts.frames} valid frames "
        f"({counted} skipped)."
    )
    return _output.EXIT_DAMAGED


def _flight_event_hook(axis: str) -> Any:
    """The flight-event finder of :mod:`pio_inspect.events` where that package is installed."""
    from ..watch.flight_events import flight_event_hook

    return flight_event_hook(axis)


def _event_line(event: Any) -> str:
    from ._output import terminal_safe

    d = event.to_dict()
    at = d.get("detected_at_s")
    when = f"[{at:8.1f} s]" if isinstance(at, float) else "[       - ]"
    if event.event == "pio_onset":
        early = " (early warning, to be confirmed)" if d.get("confirmed") is False else ""
        return (
            f"{when} PIO WARNING{early}: oscillation since {d['start_s']:.1f} s at "
            f"{d['frequency_rad_s']:.2f} rad/s, {d['amplitude_deg']:.1f} deg ({d['severity']})"
        )
    if event.event == "pio_update" and d.get("confirmed_at_s") == d.get("detected_at_s"):
        return f"{when} PIO confirmed: the oscillation since {d['start_s']:.1f} s"
    if event.event == "pio_end" and d.get("confirmed") is False:
        return f"{when} PIO warning retracted: the oscillation since {d['start_s']:.1f} s did not go on"
    if event.event == "pio_end":
        return (
            f"{when} PIO over: {d['start_s']:.1f}-{d['end_s']:.1f} s, {d['frequency_rad_s']:.2f} rad/s"
        )
    if event.event == "link":
        return f"{when} link {d['state']}: {terminal_safe(str(d.get('text', '')), 200)}"
    if event.event == "flight_event":
        return f"{when} {terminal_safe(str(d.get('kind', 'flight event')))}: {terminal_safe(str(d.get('text', '')), 200)}"
    return ""


def format_summary(summary: dict[str, Any]) -> str:
    """The text printed on exit."""
    from ._output import terminal_safe

    eps = summary.get("episodes") or []
    frames = summary.get("frames") or {}
    dur = summary.get("duration_s")
    lines = [
        "watch summary",
        f"  watched    {dur:.1f} s of stream time"
        if isinstance(dur, float) and summary.get("time_origin_s") is not None
        else "  watched    no attitude received",
        f"  vehicle    system {summary.get('system_id')}"
        if summary.get("system_id") is not None
        else "  vehicle    none seen",
        f"  frames     {frames.get('frames', 0)} valid, {frames.get('bad_checksum', 0)} bad checksums, "
        f"{frames.get('garbage_bytes', 0)} garbage bytes, {frames.get('truncated', 0)} truncated",
        f"  late/dup   {summary.get('late_or_duplicate', 0)} samples dropped",
        f"  PIO        {'yes' if eps else 'no'} ({len(eps)} episode{'' if len(eps) == 1 else 's'})"
        if eps or summary.get("judged", True)
        else f"  PIO        not judged: {terminal_safe(str(summary.get('not_judged_reason')), 300)}",
    ]
    for e in eps:
        lines.append(
            f"    #{e['episode']}  {e['start_s']:.1f}-{e['end_s']:.1f} s  {e['frequency_rad_s']:.2f} rad/s  "
            f"{e['amplitude_deg']:.1f} deg  {e['severity']}  (warned {e['latency_s']:.1f} s after its start)"
        )
    return "\n".join(lines) + "\n"


def _report(path: Any, args: argparse.Namespace, output: Any, vehicle: str = "") -> None:
    """The offline report of the recording; a replay's names the replayed log (not the recording,
    which may be a temporary file) and, where the log's reader names it, the log's vehicle."""
    import dataclasses

    from parsers import ReadOptions, read_log

    from ..analysis import AnalyseOptions, analyse_record
    from ..report import write_analysis_report

    if not path.is_file() or path.stat().st_size == 0:
        output.warn("watch: nothing was received; no report written.")
        return
    from parsers import load_channel_map

    cmap = load_channel_map(args.map) if args.map else None
    record = read_log(path, ReadOptions(system_id=args.system_id, mapping=cmap))
    if args.replay:
        record = dataclasses.replace(record, file=str(args.replay), vehicle=vehicle or record.vehicle)
    result = analyse_record(record, AnalyseOptions(axis=args.axis))
    write_analysis_report(record, result, args.report)
    sys.stderr.write(f"pio-inspect: report written to {output.terminal_safe(args.report, 300)}\n")
