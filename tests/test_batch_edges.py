"""Batch at its edges (issue 17): a FIFO named like a log, an empty folder, damage on the index page."""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from deadline_helpers import deadline as bounded

from parsers.errors import LogNotFoundError
from parsers.writers import FlightHistory
from parsers.writers.csv import write_csv
from pio_inspect.analysis import AnalyseOptions
from pio_inspect.batch import render_index, run_batch
from pio_inspect.batch.runner import find_logs
from pio_inspect.cli import main
from pio_inspect.store import content_hash

_OPTIONS = AnalyseOptions(whatif=False, sliding_window_s=0.0)


@pytest.fixture
def deadline() -> Iterator[None]:
    """Fail, instead of hanging the suite, when the test blocks for 120 s (an open() on a FIFO)."""
    with bounded(120, "an open() on a FIFO?"):
        yield


def _short_csv(path: Path) -> None:
    t = np.arange(0.0, 3.0, 0.02)
    sig = {"pitch": 0.05 * np.sin(2 * np.pi * t), "stick_pitch": 0.3 * np.sin(2 * np.pi * t + 0.5)}
    write_csv(path, FlightHistory(t, sig))


@pytest.fixture
def with_fifo(tmp_path: Path) -> Path:
    d = tmp_path / "flights"
    d.mkdir()
    _short_csv(d / "short.csv")
    os.mkfifo(d / "pipe.tlog")  # no writer ever comes: opening it for reading would block
    return d


def test_walk_skips_a_fifo_named_like_a_log(with_fifo: Path, deadline: None) -> None:
    found = find_logs([with_fifo])
    assert [p.name for p in found.logs] == ["short.csv"]
    assert [p.name for p in found.not_logs] == ["pipe.tlog"]


def test_batch_over_a_folder_with_a_fifo_finishes(
    with_fifo: Path, tmp_path: Path, deadline: None, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    rc = main(["batch", str(with_fifo), "--out", str(out), "--no-report", "--no-whatif"])
    assert rc == 0
    printed = capsys.readouterr().out
    assert "1 ok and 0 failed of 1" in printed
    assert "skipped 1 file that is not a log" in printed
    doc = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert [Path(p).name for p in doc["not_logs"]] == ["pipe.tlog"]


def test_a_fifo_named_explicitly_fails_without_opening(
    with_fifo: Path, tmp_path: Path, deadline: None
) -> None:
    fifo = with_fifo / "pipe.tlog"
    with pytest.raises(LogNotFoundError, match="not a regular file"):
        content_hash(fifo)
    s = run_batch([fifo], tmp_path / "out", options=_OPTIONS, report=False)
    assert (s.failed, s.ok, s.found) == (1, 0, 1)
    assert "pipe.tlog: is not a regular file" in s.outcomes[0].message


def test_empty_folder_warns_and_fails(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "notes.txt").write_text("no flights today\n", encoding="utf-8")
    out = tmp_path / "out"
    assert main(["batch", str(empty), "--out", str(out), "--no-report"]) == 1
    err = capsys.readouterr().err
    assert err.count("pio-inspect: warning: no log was found in") == 1
    assert "1 file(s) that are not logs" in err
    page = (out / "index.html").read_text(encoding="utf-8")
    assert "No log was found in the folders given" in page


def test_index_shows_damage_and_one_reason_column(tmp_path: Path) -> None:
    d = tmp_path / "flights"
    d.mkdir()
    _short_csv(d / "clean.csv")
    lines = (d / "clean.csv").read_text(encoding="utf-8").splitlines()
    cells = lines[40].split(",")
    cells[1] = "garbage"  # one bad cell: the reader leaves it out and counts it as damage
    lines[40] = ",".join(cells)
    (d / "damaged.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
    out = tmp_path / "out"
    s = run_batch([d], out, options=_OPTIONS, report=False)
    assert (s.ok, s.failed) == (2, 0)
    page = (out / "index.html").read_text(encoding="utf-8")
    rows = page.split('<tr class="')[1:]
    by_name = {r.split("<td>")[1].split("</td>")[0].rsplit("/", 1)[-1]: r for r in rows}
    assert by_name["damaged.csv"].startswith('damaged">')
    assert "<td>damaged</td>" in by_name["damaged.csv"]
    assert "<td>ok</td>" in by_name["clean.csv"]
    assert "2 analysed (1 of them damaged" in page
    for row in rows:  # both are too short to examine: the reason is given once per row
        reason = "shorter" if "shorter" in row else "overlap"
        assert row.count("not examined") == 2  # the episodes cell, and the reason column
        assert row.count(reason) == 1


def test_index_reason_column_keeps_a_failure_and_a_distinct_score_note() -> None:
    rows = [
        {"file": "a.tlog", "status": "failed", "message": "a.tlog: no MAVLink frame"},
        {
            "file": "b.csv",
            "status": "ok",
            "damaged": "True",  # as summary.csv spells it
            "episodes": 1,
            "score": 40.0,
            "score_reason": "capped at 50 by PIO rating 4",
        },
    ]
    page = render_index(rows)
    assert page.count("a.tlog: no MAVLink frame") == 1
    assert "capped at 50 by PIO rating 4; damaged: the result uses what could be recovered" in page
