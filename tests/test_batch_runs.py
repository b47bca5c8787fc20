"""Batch runs: a corrupt log among good ones, resume by content hash, SIGKILL mid-run, Dask."""

from __future__ import annotations

import csv
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from parsers.writers import FlightHistory
from parsers.writers.csv import write_csv
from pio_inspect.analysis import AnalyseOptions
from pio_inspect.batch import LEDGER_NAME, render_index, run_batch
from pio_inspect.store import HistoryStore
from tests.score_sessions import history_signals, simulate_pilot

ROOT = Path(__file__).resolve().parents[1]
_OPTIONS = AnalyseOptions(whatif=False, sliding_window_s=0.0)


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Three good simulated sessions (CSV) and one corrupt log (a tlog header followed by noise)."""
    d = tmp_path_factory.mktemp("logs")
    for i, (kp, tau) in enumerate(((0.2, 0.1), (0.3, 0.15), (0.6, 0.3))):
        t, sig = history_signals(simulate_pilot(kp, tau, 0.2, seed=i))
        write_csv(d / f"session_{i}.csv", FlightHistory(t, sig))
    (d / "corrupt.tlog").write_bytes(b"\x00" * 8 + b"\xfe" + bytes(range(256)) * 3)
    return d


def _csv_rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def test_corrupt_log_is_recorded_and_the_rest_finish(logs: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    summary = run_batch([logs], out, workers=2, options=_OPTIONS, report=True)
    assert (summary.total, summary.ok, summary.failed, summary.processed) == (4, 3, 1, 4)
    rows = _csv_rows(out / "summary.csv")
    assert len(rows) == 4
    failed = [r for r in rows if r["status"] == "failed"]
    assert len(failed) == 1
    assert failed[0]["file"].endswith("corrupt.tlog")
    assert "corrupt.tlog" in failed[0]["message"]
    doc = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert (doc["total"], doc["ok"], doc["failed"]) == (4, 3, 1)
    for r in rows:
        if r["status"] == "ok":
            per_log = json.loads((out / r["json"]).read_text(encoding="utf-8"))
            assert per_log["content_hash"] == r["content_hash"]
            assert (out / r["report"]).is_file()
    index = (out / "index.html").read_text(encoding="utf-8")
    assert index.count('href="logs/') == 6  # a report and a JSON link per good log
    # the diverging pilot (Kp 0.6, tau 0.3: past the boundary, pitch within +-2 rad) scores below
    # the calm one
    by_name = {Path(r["file"]).name: r for r in rows}
    assert float(by_name["session_2.csv"]["score"]) < float(by_name["session_0.csv"]["score"])

    again = run_batch([logs], out, workers=1, options=_OPTIONS)
    assert (again.processed, again.skipped, again.total) == (0, 4, 4)
    retry = run_batch([logs], out, workers=1, options=_OPTIONS, retry_failed=True)
    assert (retry.processed, retry.failed, retry.ok) == (1, 1, 3)


def test_a_renamed_copy_is_skipped_by_content(logs: Path, tmp_path: Path) -> None:
    src = tmp_path / "in"
    src.mkdir()
    (src / "a.csv").write_bytes((logs / "session_0.csv").read_bytes())
    (src / "copy_of_a.csv").write_bytes((logs / "session_0.csv").read_bytes())
    s = run_batch([src], tmp_path / "out", workers=1, options=_OPTIONS, report=False)
    # a fresh output folder: nothing was done before, the copy is a duplicate, not "already done"
    assert (s.processed, s.skipped, s.total) == (1, 0, 1)
    assert s.duplicates == ((str(src / "copy_of_a.csv"), str(src / "a.csv")),)
    doc = json.loads((tmp_path / "out" / "summary.json").read_text(encoding="utf-8"))
    assert doc["duplicates"] == [{"file": str(src / "copy_of_a.csv"), "same_as": str(src / "a.csv")}]
    again = run_batch([src], tmp_path / "out", workers=1, options=_OPTIONS, report=False)
    assert (again.processed, again.skipped, len(again.duplicates)) == (0, 1, 1)


def test_sigkill_mid_batch_then_rerun_completes(logs: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    good = sorted(logs.glob("session_*.csv"))
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "pio_inspect.cli", "batch", *map(str, good), "--out", str(out)]
    proc = subprocess.Popen(
        [*cmd, "--jobs", "1", "--no-report", "--no-whatif"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    ledger = out / LEDGER_NAME
    deadline = time.monotonic() + 120
    done = 0
    while time.monotonic() < deadline and proc.poll() is None:
        if ledger.exists():
            con = sqlite3.connect(ledger, timeout=5)
            try:
                done = con.execute("SELECT count(*) FROM batch_items").fetchone()[0]
            except sqlite3.OperationalError:  # schema not created yet
                done = 0
            con.close()
            if done >= 1:
                break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert done >= 1, "the batch did not record a log in time"
    with HistoryStore(ledger) as store:
        assert store.integrity_ok()
        before = {i.content_hash for i in store.batch_items()}
    assert 1 <= len(before) <= 3
    rerun = run_batch(good, out, workers=1, options=_OPTIONS, report=False)
    assert rerun.skipped == len(before)
    assert rerun.processed == 3 - len(before)
    assert (rerun.total, rerun.ok) == (3, 3)


def test_dask_local_cluster_runs_the_same_work(logs: Path, tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    paths = [logs / "session_0.csv", logs / "corrupt.tlog"]
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None
    ) as cluster:
        s = run_batch(
            paths,
            tmp_path / "out",
            options=_OPTIONS,
            report=False,
            dask_address=cluster.scheduler_address,
        )
    assert (s.total, s.ok, s.failed) == (2, 1, 1)
    local = run_batch(paths[:1], tmp_path / "local", options=_OPTIONS, report=False)
    assert local.outcomes[0].summary["score"] == next(
        o.summary["score"] for o in s.outcomes if o.status == "ok"
    )


def test_index_page_keeps_log_strings_inert() -> None:
    rows = [
        {
            "file": '</td><script>alert(1)</script>"><img src=x onerror=alert(2)>\u202e',
            "status": "ok",
            "message": "<!--",
            "report": "javascript:alert(3)",
            "json": "logs/ok-123.json",
            "score": float("nan"),
        }
    ]
    page = render_index(rows)
    assert "<script>" not in page
    assert "<img" not in page
    assert "javascript:" not in page
    assert "<!--" not in page
    assert "\u202e" not in page
    assert 'href="logs/ok-123.json"' in page
    assert "Content-Security-Policy" in page
    assert "script-src &#39;none&#39;" in page  # no script may run at all
    assert ">nan<" not in page


def test_batch_command_exit_status_and_json(
    logs: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from pio_inspect.cli import main

    out = tmp_path / "out"
    args = ["batch", str(logs / "session_0.csv"), str(logs / "corrupt.tlog"), "--out", str(out)]
    assert main([*args, "--no-report", "--no-whatif", "--json", "-"]) == 3  # a log failed
    captured = capsys.readouterr()
    doc = json.loads(captured.out)
    assert (doc["total"], doc["ok"], doc["failed"], doc["processed"]) == (2, 1, 1, 2)
    assert doc["failures"][0]["file"].endswith("corrupt.tlog")
    assert "corrupt.tlog" in captured.err
    assert "Traceback" not in captured.err
    assert main(["batch", str(tmp_path / "missing"), "--out", str(out)]) == 1
    assert "missing" in capsys.readouterr().err
    assert main(["batch", str(logs), "--jobs", "0"]) == 2  # a usage error
