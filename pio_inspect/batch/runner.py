"""Run many logs: inputs, resume by content hash, a process pool (or Dask), the ledger, the summary.

The ledger is a :class:`~pio_inspect.store.HistoryStore` in the batch folder (``batch.sqlite``):
each finished log is committed on its own as soon as it comes back, so a killed run loses at most
the logs in flight, and a rerun skips every log whose content hash is in the ledger.
"""

from __future__ import annotations

import csv
import importlib
import json
import os
import re
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from parsers import LogError
from parsers.errors import UnsupportedFormatError
from parsers.sniff import detect_format, require_regular_file

from ..analysis import AnalyseOptions
from ..errors import PioInspectError
from ..store import BatchItem, HistoryStore, content_hash
from .index_page import write_index
from .work import LogJob, LogOutcome, process_log

__all__ = [
    "LEDGER_NAME",
    "LOG_SUFFIXES",
    "BatchSummary",
    "LogSearch",
    "collect_logs",
    "find_logs",
    "is_bag_folder",
    "run_batch",
]

#: The ledger's file name inside the batch folder.
LEDGER_NAME = "batch.sqlite"
#: Skipped when walking a folder (our own outputs and side files no log format uses); files named
#: explicitly are always tried, whatever their name.
_SKIP_SUFFIXES = (
    ".sqlite",
    ".sqlite-wal",
    ".sqlite-shm",
    ".html",
    ".tmp",
    ".json",
    ".md",
    ".txt",
    ".toml",
    ".png",
)


@dataclass(frozen=True)
class BatchSummary:
    """The outcome of one ``batch`` run.

    Attributes
    ----------
    total
        Distinct logs (by content) in the ledger after the run.
    processed
        Logs processed in this run.
    skipped
        Logs skipped because the ledger already had them (an earlier run did them).
    ok, failed
        Ledger counts after the run.
    outcomes
        This run's outcomes, in completion order.
    not_logs
        Files in the walked folders that are not logs (skipped, not failed; :func:`find_logs`).
    not_examined
        Ledger logs read and analysed but where PIO detection was not possible.
    stored_sessions
        Sessions written to the history database this run (``--pilot``).
    found
        Logs the walk over this run's inputs found (0: no log at all; the command warns, status 1).
    duplicates
        Logs of this run with the same content as another of its logs, each as ``(path, the
        other's path)``: analysed once, under the other's name (the ledger is by content).
    """

    total: int
    processed: int
    skipped: int
    ok: int
    failed: int
    outcomes: tuple[LogOutcome, ...] = field(default=())
    not_logs: tuple[str, ...] = ()
    not_examined: int = 0
    stored_sessions: int = 0
    found: int = 0
    duplicates: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True)
class LogSearch:
    """What a walk over the inputs found.

    Attributes
    ----------
    logs
        Files named, log files found in folders, and ROS 2 bag folders (each one log).
    not_logs
        Files in walked folders that are not logs: side files (``.json``, ``.md``, ``.txt``,
        ``.toml``, ``.html``, ``.png``, SQLite files) and files whose content matches no supported
        format (:func:`parsers.sniff.detect_format`) unless their name ends in a log's extension
        (:data:`LOG_SUFFIXES`: then they are damaged logs, tried and failed), and files that are
        not regular files (a FIFO, socket or device, whatever its name: never opened, as opening
        a FIFO blocks). Skipped, not failed.
    """

    logs: tuple[Path, ...]
    not_logs: tuple[Path, ...] = ()


_SPLIT_MEMBER = re.compile(r"^(?P<stem>.+)_(?P<n>\d+)\.(?P<ext>mcap|db3)$")


def is_bag_folder(folder: Path) -> bool:
    """True for a ROS 2 bag folder: it has ``metadata.yaml``, or it holds only a split set.

    A split set is two or more ``<name>_<n>.mcap`` (or ``.db3``) files of one name and extension
    (rosbag2's file splitting), and no other ``.mcap`` / ``.db3`` file.
    """
    if (folder / "metadata.yaml").is_file():
        return True
    try:
        members = [
            f.name for f in folder.iterdir() if f.is_file() and f.suffix.lower() in (".mcap", ".db3")
        ]
    except OSError:
        return False
    matches = [_SPLIT_MEMBER.match(n) for n in members]
    if len(members) < 2 or not all(matches):
        return False
    return len({(m["stem"], m["ext"]) for m in matches if m is not None}) == 1


#: Extensions only logs use: a file with one whose content matches no format is a damaged log
#: (tried, and it fails with the reader's message), not a side file to skip.
LOG_SUFFIXES = (".tlog", ".bin", ".ulg", ".mcap", ".bag", ".db3", ".csv")


def _is_regular(path: Path) -> bool:
    """False for a FIFO, socket or device in a walked folder (skipped, never opened).

    A dangling link stays a log: tried, so that its failure is reported.
    """
    if not path.exists():
        return True
    try:
        require_regular_file(path)
    except LogError:
        return False
    return True


def _is_log_file(path: Path) -> bool:
    """False when the content matches no supported format and the name is not a log's.

    Other read errors (an empty or unreadable file) keep it a log, so that its failure is reported.
    """
    try:
        detect_format(path)
    except UnsupportedFormatError:
        return path.name.lower().endswith(LOG_SUFFIXES)
    except LogError:
        return True  # empty or unreadable: tried, so that the failure is reported
    return True


def find_logs(paths: Iterable[str | Path], out_dir: str | Path | None = None) -> LogSearch:
    """Files named, and logs under folders named (recursively), with the files that are not logs.

    In folders: hidden files and folders and the output folder are ignored; a ROS 2 bag folder
    (:func:`is_bag_folder`) is one log and is not searched further; side files and files whose
    content matches no supported format go to ``not_logs``. A file or folder named explicitly is
    always taken (a file that is not a log then fails with the format's message).

    Raises
    ------
    PioInspectError
        A path does not exist.
    """
    out = None if out_dir is None else Path(out_dir).resolve()
    found: list[Path] = []
    not_logs: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir() and is_bag_folder(p):
            found.append(p)
        elif p.is_dir():
            for root, dirs, files in os.walk(p):
                r = Path(root)
                kept = sorted(
                    d
                    for d in dirs
                    if not d.startswith(".") and (out is None or (r / d).resolve() != out)
                )
                bags = [d for d in kept if is_bag_folder(r / d)]
                found.extend(r / d for d in bags)
                dirs[:] = [d for d in kept if d not in bags]
                for f in sorted(files):
                    path = r / f
                    if f.startswith("."):
                        continue
                    if (
                        f.lower().endswith(_SKIP_SUFFIXES)
                        or not _is_regular(path)
                        or not _is_log_file(path)
                    ):
                        not_logs.append(path)
                    else:
                        found.append(path)
        elif p.exists():
            found.append(p)
        else:
            raise PioInspectError(f"{p}: no such file or folder.")
    return LogSearch(tuple(found), tuple(not_logs))


def collect_logs(paths: Iterable[str | Path], out_dir: str | Path | None = None) -> list[Path]:
    """The logs :func:`find_logs` finds (files named, logs and bag folders under folders named).

    Raises
    ------
    PioInspectError
        A path does not exist.
    """
    return list(find_logs(paths, out_dir).logs)


def _run_pool(jobs: Sequence[LogJob], workers: int) -> Iterator[LogOutcome]:
    if workers <= 1:
        for job in jobs:
            yield _guarded(job)
        return
    import multiprocessing

    ctx = multiprocessing.get_context("forkserver")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        futures: dict[Future[LogOutcome], LogJob] = {pool.submit(process_log, j): j for j in jobs}
        for fut in as_completed(futures):
            yield _result(fut, futures[fut])


def _run_dask(jobs: Sequence[LogJob], address: str) -> Iterator[LogOutcome]:
    try:
        dist: Any = importlib.import_module("distributed")
    except ImportError as exc:
        raise PioInspectError("--dask needs Dask distributed: pip install 'pio-inspect[dask]'.") from exc
    try:
        client = dist.Client(address, timeout=30)
    except (OSError, TimeoutError) as exc:
        raise PioInspectError(f"--dask {address}: cannot reach the scheduler ({exc}).") from exc
    with client:
        futures = client.map(process_log, list(jobs), pure=False)
        by_key = {f.key: j for f, j in zip(futures, jobs, strict=True)}
        for fut in dist.as_completed(futures):
            yield _result(fut, by_key[fut.key])


def _guarded(job: LogJob) -> LogOutcome:
    try:
        return process_log(job)
    except Exception as exc:  # noqa: BLE001 - the batch boundary: one log's bug must not stop the rest
        return _internal_failure(job, exc)


def _result(fut: Any, job: LogJob) -> LogOutcome:
    try:
        out: LogOutcome = fut.result()
    except Exception as exc:  # noqa: BLE001 - the batch boundary (a worker died or a bug in one log)
        return _internal_failure(job, exc)
    return out


def _internal_failure(job: LogJob, exc: BaseException) -> LogOutcome:
    return LogOutcome(
        job.path,
        job.content_hash,
        "failed",
        f"{job.path}: internal error ({type(exc).__name__}: {exc}); this is a bug in pio-inspect.",
    )


def run_batch(
    paths: Iterable[str | Path],
    out_dir: str | Path,
    *,
    workers: int = 1,
    options: AnalyseOptions | None = None,
    pilot: str = "",
    report: bool = True,
    retry_failed: bool = False,
    dask_address: str | None = None,
    split_timings: bool = False,
    progress: Callable[[int, int], None] | None = None,
    history_db: str | Path | None = None,
) -> BatchSummary:
    """Analyse every log not yet in the ledger; write outputs, the summary and the index page.

    Parameters
    ----------
    paths
        Logs and folders of logs.
    out_dir
        The batch folder (created): ``logs/`` per-log JSON and HTML, ``summary.csv``,
        ``summary.json``, ``index.html`` and the ledger ``batch.sqlite``.
    workers
        Processes (1 runs in this process).
    options
        Analysis options for every log.
    pilot
        Name to score the sessions under ("" for none).
    report
        Write each log's HTML report.
    retry_failed
        Process again the logs the ledger holds as failed.
    dask_address
        A Dask scheduler to run the logs on instead of the local pool.
    split_timings
        Time identification, detection and what-if apart (slower; for the benchmark).
    progress
        Called with (done, total) after each log.
    history_db
        With ``pilot``: the history database (created if needed) that every analysed session is
        stored in, under ``pilot``, as ``score`` stores it (so ``history NAME`` shows it). None
        stores nothing.
    """
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PioInspectError(
            f"{out}: cannot create the output folder ({exc.strerror or exc})."
        ) from exc
    opts = options or AnalyseOptions()
    search = find_logs(paths, out)
    logs = list(search.logs)
    history = HistoryStore(history_db) if history_db is not None and pilot else None
    try:
        with HistoryStore(out / LEDGER_NAME) as ledger:
            result = _run_ledger(
                ledger,
                history,
                logs,
                out,
                LogJob("", "", str(out), opts, pilot, report, split_timings),
                retry_failed=retry_failed,
                dask_address=dask_address,
                workers=workers,
                progress=progress,
            )
    finally:
        if history is not None:
            history.close()
    outcomes, skipped, stored, items, pre_failed, duplicates = result
    rows = [_row(i) for i in items] + [_row(_item(o)) for o in pre_failed]
    not_logs = tuple(str(p) for p in search.not_logs)
    _write_summaries(out, rows, not_logs, duplicates)
    write_index(out / "index.html", rows, not_logs=len(not_logs))
    return BatchSummary(
        total=len(rows),
        processed=len(outcomes),
        skipped=skipped,
        ok=sum(r["status"] == "ok" for r in rows),
        failed=sum(r["status"] == "failed" for r in rows),
        outcomes=tuple(outcomes),
        not_logs=not_logs,
        not_examined=sum(bool(r.get("not_examined_reason")) for r in rows),
        stored_sessions=stored,
        found=len(logs),
        duplicates=tuple(duplicates),
    )


def _run_ledger(
    ledger: HistoryStore,
    history: HistoryStore | None,
    logs: Sequence[Path],
    out: Path,
    template: LogJob,
    *,
    retry_failed: bool,
    dask_address: str | None,
    workers: int,
    progress: Callable[[int, int], None] | None,
) -> tuple[list[LogOutcome], int, int, list[BatchItem], list[LogOutcome], list[tuple[str, str]]]:
    """Process the logs the ledger lacks; store each outcome (and its session) as it comes."""
    todo: list[LogJob] = []
    seen: dict[str, str] = {}
    duplicates: list[tuple[str, str]] = []
    skipped = 0
    pre_failed: list[LogOutcome] = []
    for path in logs:
        try:
            digest = content_hash(path)
        except LogError as exc:
            pre_failed.append(LogOutcome(str(path), "", "failed", str(exc)))
            continue
        item = ledger.batch_item(digest)
        done = item is not None and (item.status == "ok" or not retry_failed)
        if history is not None and item is not None and item.status == "ok":
            _store_session(history, template.pilot, item.file, digest, item.json_path, out)
        if digest in seen:
            duplicates.append((str(path), seen[digest]))
            continue
        seen[digest] = str(path)
        if done:
            skipped += 1
            continue
        todo.append(replace(template, path=str(path), content_hash=digest))
    outcomes: list[LogOutcome] = []
    stored = 0
    total = len(todo)
    source = _run_dask(todo, dask_address) if dask_address else _run_pool(todo, workers)
    for outcome in source:
        ledger.record_batch_item(_item(outcome))
        if history is not None and outcome.status == "ok" and outcome.score_document:
            stored += _add_session(history, outcome.score_document)
        outcomes.append(outcome)
        if progress is not None:
            progress(len(outcomes), total)
    for outcome in pre_failed:  # unreadable files have no hash: reported, not in the ledger
        outcomes.append(outcome)
    return outcomes, skipped, stored, ledger.batch_items(), pre_failed, duplicates


def _add_session(history: HistoryStore, doc: dict[str, Any]) -> int:
    """Store one session document in the history; 1 when it was new."""
    score = doc.get("score")
    rating = doc.get("pio_rating")
    return int(
        history.add_session_row(
            pilot=str(doc.get("pilot", "")),
            content_hash=str(doc.get("content_hash", "")),
            file=str(doc.get("file", "")),
            duration_s=float(doc.get("duration_s") or 0.0),
            score=float(score) if isinstance(score, int | float) else None,
            pio_rating=int(rating) if isinstance(rating, int) else None,
            document=doc,
        )
    )


def _store_session(
    history: HistoryStore, pilot: str, file: str, digest: str, json_rel: str | None, out: Path
) -> None:
    """A log the ledger already has: store its session too when the history lacks it."""
    if json_rel is None or history.has_session(pilot, digest):
        return
    try:
        per_log = json.loads((out / json_rel).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return  # the per-log JSON is gone: nothing to store (rerun with --retry-failed redoes it)
    doc = per_log.get("score") if isinstance(per_log, dict) else None
    if isinstance(doc, dict):  # the score does not depend on the name it was computed under
        _add_session(history, {**doc, "pilot": pilot})


def _item(o: LogOutcome) -> BatchItem:
    summary = dict(o.summary)
    summary["timings_s"] = {k: round(v, 4) for k, v in o.timings_s.items()}
    summary["peak_rss_mib"] = None if o.peak_rss_mib != o.peak_rss_mib else round(o.peak_rss_mib, 1)
    return BatchItem(o.content_hash, o.path, o.status, o.message, o.json_path, o.report_path, summary)


SUMMARY_COLUMNS: tuple[str, ...] = (
    "file",
    "content_hash",
    "status",
    "message",
    "format",
    "duration_s",
    "damaged",
    "episodes",
    "pio",
    "worst_severity",
    "not_examined_reason",
    "verdict",
    "score",
    "pio_rating",
    "score_reason",
    "json",
    "report",
)


def _row(item: BatchItem) -> dict[str, Any]:
    s = item.summary
    row: dict[str, Any] = {
        "file": item.file,
        "content_hash": item.content_hash,
        "status": item.status,
        "message": item.message,
        "json": item.json_path,
        "report": item.report_path,
    }
    for k in SUMMARY_COLUMNS:
        if k not in row:
            row[k] = s.get(k)
    if isinstance(row.get("duration_s"), float):
        row["duration_s"] = round(row["duration_s"], 3)  # the log's own ms, not binary round-off
    row["timings_s"] = s.get("timings_s", {})
    row["peak_rss_mib"] = s.get("peak_rss_mib")
    return row


def _write_summaries(
    out: Path,
    rows: list[dict[str, Any]],
    not_logs: tuple[str, ...] = (),
    duplicates: Sequence[tuple[str, str]] = (),
) -> None:
    try:
        with open(out / "summary.csv", "w", newline="", encoding="utf-8") as f:
            w = csv.DictWriter(f, fieldnames=list(SUMMARY_COLUMNS), extrasaction="ignore")
            w.writeheader()
            for r in rows:
                w.writerow({k: "" if r.get(k) is None else r[k] for k in SUMMARY_COLUMNS})
        doc = {
            "total": len(rows),
            "ok": sum(r["status"] == "ok" for r in rows),
            "failed": sum(r["status"] == "failed" for r in rows),
            "not_examined": sum(bool(r.get("not_examined_reason")) for r in rows),
            "not_logs": list(not_logs),
            "duplicates": [{"file": f, "same_as": other} for f, other in duplicates],
            "logs": rows,
        }
        (out / "summary.json").write_text(
            json.dumps(doc, indent=2, ensure_ascii=False) + "\n", encoding="utf-8"
        )
    except OSError as exc:
        raise PioInspectError(f"{out}: cannot write the summary ({exc.strerror or exc}).") from exc
