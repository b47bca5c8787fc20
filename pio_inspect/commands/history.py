"""``pio-inspect history [NAME]``: a pilot's sessions and trend (or every pilot's ranking)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from ..errors import PioInspectError
from . import _output
from .score import (
    add_db_argument,
    format_standings,
    open_store,
    session_text,
    standings_and_documents,
)

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    p = sub.add_parser(
        "history",
        help="show a pilot's scored sessions and trend, or the ranking of all pilots",
        description="Read the history database: a pilot's sessions in order with the trend of "
        "the score, or (without NAME) the ranking across pilots.",
    )
    p.add_argument("pilot", nargs="?", metavar="NAME", help="the pilot (all pilots when absent)")
    add_db_argument(p)
    p.add_argument("--json", metavar="PATH|-", help="write the JSON document (- for stdout)")
    p.add_argument("--report", metavar="PATH.html", help="write the trainer report (all pilots)")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    _output.check_output_paths(json=args.json, report=args.report)
    from ..score import write_trainer_report

    with open_store(args, create=False) as store:
        standings, docs = standings_and_documents(store)
        names = store.pilots()
    if args.pilot is not None and args.pilot not in names:
        known = ", ".join(names[:20]) or "none yet"
        raise PioInspectError(
            f"no sessions of pilot {args.pilot!r} in the history (pilots: {known}); score some "
            "with pio-inspect score LOG --pilot NAME."
        )
    chosen = [s for s in standings if args.pilot is None or s.pilot == args.pilot]
    doc = {
        "pilots": [s.to_dict() for s in chosen],
        "sessions": [d for s in chosen for d in docs.get(s.pilot, [])],
    }
    if args.json:
        _output.write_json(doc, args.json)
    if args.report:
        write_trainer_report(args.report, standings, docs)
    if args.json != "-":
        out = []
        safe = _output.terminal_safe
        if args.pilot is not None:
            for i, d in enumerate(docs.get(args.pilot, []), 1):
                out.append(f"{i:>3}  {safe(str(d.get('file', '')), 120)}: {session_text(d)}")
            out.append("")
        sys.stdout.write("\n".join(out) + format_standings(tuple(chosen)))
    return _output.EXIT_OK
