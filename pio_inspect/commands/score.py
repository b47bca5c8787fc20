"""``pio-inspect score LOG... --pilot NAME``: score trainer sessions and keep them in the history."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from parsers import LogError

from ..errors import PioInspectError
from ..store.paths import default_db_path
from . import _output

if TYPE_CHECKING:
    from ..analysis import AnalyseOptions
    from ..score import PilotStanding
    from ..store import HistoryStore

__all__ = [
    "format_standings",
    "rating_text",
    "register",
    "run",
    "score_text",
    "session_text",
    "standings_and_documents",
]


def register(sub: Any) -> None:
    p = sub.add_parser(
        "score",
        help="score trainer sessions of a pilot and keep them in the history",
        description="Score each session (tracking, pilot model, PIO tendency, aggressiveness, "
        "rate saturation; a PIO rating estimate 1-6 and a composite 0-100), store it in the "
        "history database and rank the pilots. docs/scoring.md explains every number.",
    )
    p.add_argument(
        "logs", nargs="+", metavar="LOG", help="session logs, or folders of them (searched recursively)"
    )
    p.add_argument("--pilot", required=True, metavar="NAME", help="the pilot who flew them")
    add_db_argument(p)
    p.add_argument("--axis", choices=("pitch", "roll"), default="pitch", help="axis (default pitch)")
    p.add_argument("--map", metavar="PATH.toml", help="map log fields to canonical signals")
    p.add_argument("--json", metavar="PATH|-", help="write the JSON document (- for stdout)")
    p.add_argument("--report", metavar="PATH.html", help="write the trainer report (all pilots)")
    p.add_argument("--strict", action="store_true", help="treat any damage as failure")
    p.set_defaults(handler=run)


def add_db_argument(p: argparse.ArgumentParser) -> None:
    """The shared ``--db`` option."""
    p.add_argument(
        "--db",
        metavar="PATH",
        help=f"the history database (default {default_db_path()}, from XDG_DATA_HOME)",
    )


def open_store(args: argparse.Namespace, *, create: bool = True) -> HistoryStore:
    """The history the command's ``--db`` names (or the default one); ``create=False`` for readers."""
    from ..store import HistoryStore

    return HistoryStore(Path(args.db) if args.db else default_db_path(), create=create)


def standings_and_documents(
    store: HistoryStore,
) -> tuple[tuple[PilotStanding, ...], dict[str, list[dict[str, Any]]]]:
    """All pilots ranked, and each pilot's session documents in the order they were scored."""
    from ..score import rank_pilots

    stored = store.sessions()
    standings = rank_pilots(
        [(s.pilot, s.score if s.score is not None else float("nan"), s.pio_rating) for s in stored],
        [s.subscores for s in stored],
        [_lost_at(s.document) for s in stored],
    )
    docs: dict[str, list[dict[str, Any]]] = {}
    for s in stored:
        docs.setdefault(s.pilot, []).append(s.document)
    return standings, docs


def _lost_at(doc: dict[str, Any]) -> float | None:
    """When a stored session lost control (its document's ``loss_of_control``), or None."""
    loc = doc.get("loss_of_control") if isinstance(doc, dict) else None
    t = loc.get("start_s") if isinstance(loc, dict) else None
    return float(t) if isinstance(t, int | float) and not isinstance(t, bool) else None


def _score_one(
    path: str, args: argparse.Namespace, store: HistoryStore, options: AnalyseOptions
) -> tuple[dict[str, Any], int]:
    from ..api import analyse, read_log
    from ..score import score_session
    from ..store import content_hash

    digest = content_hash(path)
    known = store.session_document(args.pilot, digest)
    if known is not None:
        return known, _output.EXIT_OK
    record = read_log(path, mapping=args.map or None, strict=args.strict)
    if args.map:
        from dataclasses import replace

        from parsers import load_channel_map

        options = replace(options, angles_given=load_channel_map(args.map).angles_given)
    result = analyse(record, options)
    session = score_session(record, result, pilot=args.pilot, content_hash=digest)
    doc = session.to_dict()
    store.add_session(session, doc)
    return doc, _output.report_damage(record)


def run(args: argparse.Namespace) -> int:
    if not args.pilot.strip():
        raise _output.UsageError("--pilot must name the pilot (it is empty).")
    _output.check_output_paths(
        inputs=(*args.logs, getattr(args, "map", None)), json=args.json, report=args.report
    )
    from ..analysis import AnalyseOptions
    from ..batch.runner import find_logs
    from ..score import write_trainer_report

    options = AnalyseOptions(axis=args.axis, whatif=False)
    search = find_logs(args.logs)
    logs = [str(p) for p in search.logs]
    if search.not_logs:
        n = len(search.not_logs)
        _output.warn(
            f"skipped {n} file{'' if n == 1 else 's'} that {'is' if n == 1 else 'are'} not logs"
        )
    status = _output.EXIT_OK
    docs: list[dict[str, Any]] = []
    with open_store(args) as store:
        with _output.progress_bar("scoring") as progress:
            for i, path in enumerate(logs):
                try:
                    doc, s = _score_one(path, args, store, options)
                except (LogError, PioInspectError) as exc:
                    _output.error(str(exc))
                    status = _output.EXIT_FAILURE
                    continue
                docs.append(doc)
                if s != _output.EXIT_OK and status == _output.EXIT_OK:
                    status = s
                if progress is not None:
                    progress(i + 1, len(logs))
        standings, by_pilot = standings_and_documents(store)
    if args.json:
        _output.write_json({"sessions": docs, "pilots": [s.to_dict() for s in standings]}, args.json)
    if args.report:
        write_trainer_report(args.report, standings, by_pilot)
    if args.json != "-":
        sys.stdout.write(format_sessions(docs) + format_standings(standings))
        where = Path(args.db) if args.db else default_db_path()
        default = "" if args.db else " (the default; --db names another)"
        sys.stdout.write(f"history database: {_output.terminal_safe(str(where), 200)}{default}\n")
    return status


def _n(v: Any, digits: int = 1) -> str:
    """A number, or "-" for a missing or non-finite one."""
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        return "-"
    return f"{v:.{digits}f}"


def rating_text(d: dict[str, Any]) -> str:
    """``PIO rating 4`` or ``PIO rating: not rated (reason)``, never ``None``."""
    safe = _output.terminal_safe
    r = d.get("pio_rating")
    reason = safe(str(d.get("pio_rating_reason", "") or ""), 200)
    if not isinstance(r, int):
        why = reason.removeprefix("not rated: ") or "no reason recorded"
        return f"PIO rating: not rated ({why})"
    return f"PIO rating {r} ({reason})" if reason else f"PIO rating {r}"


def score_text(d: dict[str, Any]) -> str:
    """``score 61.0`` (with its basis / cap note), or ``score: not scored (reason)``."""
    safe = _output.terminal_safe
    v = d.get("score")
    reason = safe(str(d.get("score_reason", "") or ""), 200)
    if not isinstance(v, int | float) or isinstance(v, bool) or not math.isfinite(v):
        why = reason.removeprefix("not scored: ") or "no reason recorded"
        return f"score: not scored ({why})"
    basis = d.get("score_basis")
    on = f" on {'+'.join(str(b) for b in basis)}" if isinstance(basis, list) and basis else ""
    return f"score {v:.1f}{on}" + (f" ({reason})" if reason else "")


def session_text(d: dict[str, Any]) -> str:
    """Score and rating of one session document in words (one reason when neither exists)."""
    if d.get("score") is None and d.get("pio_rating") is None:
        why = _output.terminal_safe(str(d.get("score_reason", "") or ""), 200)
        why = why.removeprefix("not scored: ") or "no reason recorded"
        return f"not scored, not rated ({why})"
    return f"{score_text(d)}; {rating_text(d)}"


def format_sessions(docs: list[dict[str, Any]]) -> str:
    """One line per session, then the sub-scores' sentences."""
    safe = _output.terminal_safe
    lines: list[str] = []
    for d in docs:
        subs = d.get("subscores", {})
        parts = ", ".join(f"{k} {_n(v, 0)}" for k, v in subs.items())
        lines.append(f"{safe(str(d.get('file', '')), 120)}: {session_text(d)}")
        lines.append(f"  {parts}")
        for name, ev in d.get("evidence", {}).items():
            lines.append(f"  - {name}: {safe(str(ev.get('explanation', '')), 400)}")
    return "\n".join(lines) + ("\n\n" if lines else "")


def format_standings(standings: tuple[PilotStanding, ...]) -> str:
    """The ranking table."""
    safe = _output.terminal_safe
    lines = [
        "rank  pilot                 sessions  scored  mean score  compared  trend/session  "
        "worst rating  control lost"
    ]
    for s in standings:
        trend = "-" if s.trend_per_session is None else f"{s.trend_per_session:+.1f}"
        rank = str(s.rank) if math.isfinite(s.common_score) else "-"
        lines.append(
            f"{rank:>4}  {safe(s.pilot, 20):<20}  {s.sessions:>8}  {s.scored_sessions:>6}  "
            f"{_n(s.mean_score):>10}  {_n(s.common_score):>8}  {trend:>13}  "
            f"{'-' if s.worst_pio_rating is None else s.worst_pio_rating:>12}  "
            f"{s.losses_of_control:>12}"
        )
    basis = next((s.score_basis for s in standings if s.score_basis), ())
    if basis:
        lines.append(
            "mean score: each pilot's own sessions as scored; compared: every scored session "
            "recomputed on the sub-scores all of them have (" + ", ".join(basis) + "), which the "
            "rank follows"
        )
    if any(s.losses_of_control for s in standings):
        lines.append(
            "a pilot with a session in which control was lost ranks below every pilot without one"
        )
    return "\n".join(lines) + "\n"
