"""``pio-inspect batch PATH...``: analyse many logs in parallel, resumable, with a summary."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from ..store.paths import default_db_path
from . import _output
from .score import add_db_argument

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    p = sub.add_parser(
        "batch",
        help="analyse many logs in parallel (resumes: logs already done are skipped)",
        description="Analyse and score every log (files, or folders searched recursively) with a "
        "process pool or a Dask cluster; write each log's JSON and HTML report, summary.csv, "
        "summary.json and index.html into --out. A rerun skips logs already done (by content "
        "hash); a log that fails is recorded with its message and the others carry on.",
    )
    p.add_argument("paths", nargs="+", metavar="PATH", help="logs or folders of logs")
    p.add_argument("--jobs", type=int, default=1, metavar="N", help="worker processes (default 1)")
    p.add_argument("--out", default="pio-inspect-batch", metavar="DIR", help="output folder")
    p.add_argument("--dask", metavar="ADDRESS", help="run on a Dask scheduler (tcp://host:8786)")
    p.add_argument("--axis", choices=("pitch", "roll"), default="pitch", help="axis (default pitch)")
    p.add_argument(
        "--pilot",
        default="",
        metavar="NAME",
        help="score the sessions under this name and store them in the history (see --db)",
    )
    add_db_argument(p)
    p.add_argument("--no-report", action="store_true", help="skip the per-log HTML reports")
    p.add_argument("--no-whatif", action="store_true", help="skip the what-if replay")
    p.add_argument("--retry-failed", action="store_true", help="process failed logs again")
    p.add_argument("--json", metavar="PATH|-", help="write the run's summary document (- for stdout)")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    if args.jobs < 1:
        raise _output.UsageError(f"--jobs must be at least 1, got {args.jobs}.")
    pilot = args.pilot.strip()
    if args.pilot and not pilot:
        raise _output.UsageError("--pilot must name the pilot (it is blank).")
    _output.check_output_dir("out", args.out)
    _output.check_output_paths(inputs=tuple(args.paths), json=args.json)
    from ..analysis import AnalyseOptions
    from ..batch import run_batch

    options = AnalyseOptions(axis=args.axis, whatif=not args.no_whatif)
    history = (args.db or str(default_db_path())) if pilot else None
    with _output.progress_bar("batch") as progress:
        summary = run_batch(
            args.paths,
            args.out,
            workers=args.jobs,
            options=options,
            pilot=pilot,
            report=not args.no_report,
            retry_failed=args.retry_failed,
            dask_address=args.dask,
            progress=progress,
            history_db=history,
        )
    doc = {
        "out": args.out,
        "total": summary.total,
        "processed": summary.processed,
        "skipped": summary.skipped,
        "ok": summary.ok,
        "failed": summary.failed,
        "not_examined": summary.not_examined,
        "not_logs": list(summary.not_logs),
        "found": summary.found,
        "duplicates": [{"file": f, "same_as": other} for f, other in summary.duplicates],
        "stored_sessions": summary.stored_sessions,
        "history": history,
        "failures": [
            {"file": o.path, "message": o.message} for o in summary.outcomes if o.status == "failed"
        ],
    }
    if args.json:
        _output.write_json(doc, args.json)
    for o in summary.outcomes:
        if o.status == "failed":
            _output.warn(f"failed: {o.message}")
    if args.json != "-":
        n = len(summary.not_logs)
        lines = [
            f"{summary.processed} processed, {summary.skipped} skipped (already done); "
            f"{summary.ok} ok and {summary.failed} failed of {summary.total} in {args.out}"
        ]
        if summary.duplicates:
            k = len(summary.duplicates)
            f, other = summary.duplicates[0]
            more = f" and {k - 1} more" if k > 1 else ""
            lines.append(
                f"{k} log{'' if k == 1 else 's'} not analysed again, the same content as another "
                f"of this run: {_output.terminal_safe(f, 80)} is the same as "
                f"{_output.terminal_safe(other, 80)}{more} (summary.json lists them)"
            )
        if summary.not_examined:
            lines.append(
                f"{summary.not_examined} of the ok logs were not examined for PIO (detection was "
                "not possible; summary.csv gives each reason)"
            )
        if n:
            lines.append(
                f"skipped {n} file{'' if n == 1 else 's'} that "
                f"{'is not a log' if n == 1 else 'are not logs'}"
            )
        if history is not None:
            lines.append(
                f"history: {summary.stored_sessions} new session(s) of pilot "
                f"{_output.terminal_safe(pilot, 60)!r} stored in {history}"
            )
        lines.append(f"index: {args.out}/index.html")
        sys.stdout.write("\n".join(lines) + "\n")
    if not summary.found:
        _output.warn(
            f"no log was found in {', '.join(args.paths)}"
            + (f" ({len(summary.not_logs)} file(s) that are not logs)" if summary.not_logs else "")
            + "; give log files or folders holding them."
        )
        return _output.EXIT_FAILURE
    return _output.EXIT_DAMAGED if summary.failed else _output.EXIT_OK
