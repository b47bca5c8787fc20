"""The work on one log of a batch: read, analyse, score, write its JSON and report.

:func:`process_log` is a top-level function of picklable arguments so that a process pool or a
Dask worker can run it. A log that cannot be read or analysed comes back as a ``"failed"``
:class:`LogOutcome` with its one-line message; the batch carries on.
"""

from __future__ import annotations

import math
import re
import resource
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

from parsers import LogError, read_log

from ..analysis import AnalyseOptions, analyse_record
from ..clock import Clock
from ..errors import PioInspectError
from ..events.headline import analysis_headline
from ..score.session import score_session, why_no_detection

__all__ = ["LogJob", "LogOutcome", "detection_summary", "output_stem", "process_log"]

_SAFE = re.compile(r"[^A-Za-z0-9_.-]+")


def output_stem(path: str | Path, content_hash: str) -> str:
    """A file-system and URL-safe name for a log's outputs: ``<name>-<hash prefix>``."""
    name = _SAFE.sub("_", Path(path).stem)[:60].strip("._") or "log"
    return f"{name}-{content_hash[:12]}"


@dataclass(frozen=True)
class LogJob:
    """One log to process.

    Attributes
    ----------
    path
        The log.
    content_hash
        SHA-256 of its bytes (names its outputs).
    out_dir
        The batch folder; outputs go to ``out_dir/logs``.
    options
        Analysis options.
    pilot
        Name the session is scored under ("" for none).
    report
        Write the HTML report.
    split_timings
        Also time identification, detection and what-if separately (the benchmark; runs the
        detection twice and the what-if on its own).
    """

    path: str
    content_hash: str
    out_dir: str
    options: AnalyseOptions = field(default_factory=AnalyseOptions)
    pilot: str = ""
    report: bool = True
    split_timings: bool = False


@dataclass(frozen=True)
class LogOutcome:
    """What became of one log.

    Attributes
    ----------
    path, content_hash
        The log.
    status
        ``"ok"`` or ``"failed"``.
    message
        The error message of a failed log ("" when ok).
    json_path, report_path
        Outputs, relative to the batch folder, or None.
    summary
        The log's summary row (format, duration, episodes, score, rating). When detection could
        not run, ``episodes``, ``pio`` and ``worst_severity`` are None and ``not_examined_reason``
        says why (a log that was not examined is not a log without PIO).
    score_document
        The session's score document (``score --json``'s session entry), for the history.
    timings_s
        Wall time per stage: ``read``, ``analyse`` (or ``identify``, ``detect``, ``whatif`` with
        split timings), ``score``, ``report``. [s]
    peak_rss_mib
        The worker process's peak resident memory so far. [MiB]
    """

    path: str
    content_hash: str
    status: Literal["ok", "failed"]
    message: str = ""
    json_path: str | None = None
    report_path: str | None = None
    summary: dict[str, Any] = field(default_factory=dict)
    timings_s: dict[str, float] = field(default_factory=dict)
    peak_rss_mib: float = math.nan
    score_document: dict[str, Any] = field(default_factory=dict)


def _peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB on Linux


def process_log(job: LogJob) -> LogOutcome:
    """Read, analyse, score and write one log; a controlled failure is returned, not raised."""
    timings: dict[str, float] = {}
    try:
        t = time.perf_counter()
        record = read_log(job.path)
        timings["read"] = time.perf_counter() - t
        if job.split_timings:
            result = _analyse_split(record, job.options, timings)
        else:
            t = time.perf_counter()
            result = analyse_record(record, job.options)
            timings["analyse"] = time.perf_counter() - t
        t = time.perf_counter()
        score = score_session(record, result, pilot=job.pilot, content_hash=job.content_hash)
        timings["score"] = time.perf_counter() - t
        stem = output_stem(job.path, job.content_hash)
        logs = Path(job.out_dir) / "logs"
        logs.mkdir(parents=True, exist_ok=True)
        doc = result.to_dict()
        doc["content_hash"] = job.content_hash
        doc["score"] = score.to_dict()
        json_rel = f"logs/{stem}.json"
        _write_json(Path(job.out_dir) / json_rel, doc)
        report_rel = None
        if job.report:
            from ..report import write_analysis_report

            t = time.perf_counter()
            report_rel = f"logs/{stem}.html"
            write_analysis_report(record, result, Path(job.out_dir) / report_rel)
            timings["report"] = time.perf_counter() - t
    except (LogError, PioInspectError, OSError) as exc:
        return LogOutcome(
            job.path,
            job.content_hash,
            "failed",
            str(exc),
            timings_s=timings,
            peak_rss_mib=_peak_rss_mib(),
        )
    summary = {
        "format": result.format,
        "duration_s": result.duration_s,
        "damaged": result.damaged,
        **detection_summary(result),
        "verdict": analysis_headline(result, Clock(result.time_origin_s, result.time_origin_clock)).text,
        "score": None if not math.isfinite(score.score) else round(score.score, 2),
        "pio_rating": score.pio_rating,
        "score_reason": score.score_reason,
    }
    return LogOutcome(
        job.path,
        job.content_hash,
        "ok",
        "",
        json_rel,
        report_rel,
        summary,
        timings,
        _peak_rss_mib(),
        doc["score"],
    )


def detection_summary(result: Any) -> dict[str, Any]:
    """``episodes``, ``pio``, ``worst_severity`` and ``not_examined_reason`` of an analysis.

    When detection did not run (``detection.supported`` false, or no detection at all) the first
    three are None, not 0 / False / "none": the log was not examined, which says nothing about PIO.
    """
    detection = getattr(result, "detection", None)
    if detection is None or not detection.supported:
        reason = getattr(detection, "reason", "") or why_no_detection(result)
        return {
            "episodes": None,
            "pio": None,
            "worst_severity": None,
            "not_examined_reason": reason,
        }
    episodes = tuple(result.episodes)
    worst = max((e.severity for e in episodes), key=_SEVERITY_ORDER.index, default="none")
    return {
        "episodes": len(episodes),
        "pio": bool(episodes),
        "worst_severity": worst,
        "not_examined_reason": "",
    }


_SEVERITY_ORDER = ("none", "mild", "moderate", "severe")


def _write_json(path: Path, doc: dict[str, Any]) -> None:
    from ..jsondoc import json_text

    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json_text(doc), encoding="utf-8")
    tmp.replace(path)


def _analyse_split(record: Any, options: AnalyseOptions, timings: dict[str, float]) -> Any:
    """The analysis with identification, detection and what-if timed apart (benchmark only)."""
    from ..whatif.replay import detect_and_replay

    t = time.perf_counter()
    base = analyse_record(record, replace(options, whatif=False))
    both = time.perf_counter() - t
    replay_args: dict[str, Any] = {
        "axis": options.axis,
        "window_s": base.window_s,
        "config": options.detect,
        "pilot": base.pilot_model,
        "pilot_windows": base.pilot_windows,
        "vehicle": base.vehicle_model,
        "saturation": base.rate_saturation,
        "pcd": options.pcd,
        "correctors": options.compensators,
    }
    t = time.perf_counter()
    detect_and_replay(record, replay=False, **replay_args)
    timings["detect"] = time.perf_counter() - t
    timings["identify"] = max(both - timings["detect"], 0.0)
    if not options.whatif:
        timings["whatif"] = 0.0
        return base
    t = time.perf_counter()
    detection, prediction, _ = detect_and_replay(record, replay=True, **replay_args)
    timings["whatif"] = max(time.perf_counter() - t - timings["detect"], 0.0)
    return replace(base, detection=detection, whatif=prediction)
