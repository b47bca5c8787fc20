"""``score`` and ``history`` through ``main``: the JSON contract, the history, the trainer report."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from parsers.writers import FlightHistory
from parsers.writers.csv import write_csv
from pio_inspect.cli import main
from tests.score_sessions import history_signals, simulate_pilot

PAYLOAD = '</td><script>alert(1)</script>"><img src=x onerror=alert(2)>'


@pytest.fixture(scope="module")
def sessions(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    d = tmp_path_factory.mktemp("sessions")
    calm, wild = d / "calm.csv", d / "wild.csv"
    for path, (kp, tau) in ((calm, (0.2, 0.1)), (wild, (0.6, 0.3))):
        t, sig = history_signals(simulate_pilot(kp, tau, 0.2, seed=3))
        write_csv(path, FlightHistory(t, sig))
    return calm, wild


def test_score_json_history_and_report(
    sessions: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    calm, wild = sessions
    db = tmp_path / "h.sqlite"
    out = tmp_path / "s.json"
    assert main(["score", str(calm), "--pilot", "Ann", "--db", str(db), "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "PIO rating" in text  # the readable summary without --json -
    assert f"history database: {db}\n" in text  # where the session went
    report = tmp_path / "t.html"
    args = ["score", str(wild), "--pilot", PAYLOAD, "--db", str(db), "--json", "-"]
    assert main([*args, "--report", str(report)]) == 0
    doc = json.loads(capsys.readouterr().out)  # --json -: only the document on stdout
    (session,) = doc["sessions"]
    assert set(session) >= {"file", "pilot", "score", "pio_rating", "subscores"}
    assert set(session["subscores"]) >= {"tracking", "pio_tendency", "aggressiveness"}
    assert 0 <= session["score"] <= 100
    assert 1 <= session["pio_rating"] <= 6
    pilots = {p["pilot"]: p for p in doc["pilots"]}
    assert set(pilots) == {"Ann", PAYLOAD}
    assert pilots["Ann"]["rank"] == 1  # the calm pilot ranks first
    assert pilots[PAYLOAD]["rank"] == 2
    assert set(pilots["Ann"]) >= {"pilot", "sessions", "mean_score", "rank"}

    first = json.loads(out.read_text(encoding="utf-8"))["sessions"][0]
    # scoring the same log again reuses the stored session
    assert main(["score", str(calm), "--pilot", "Ann", "--db", str(db), "--json", str(out)]) == 0
    assert json.loads(out.read_text(encoding="utf-8"))["sessions"][0] == first
    capsys.readouterr()
    assert main(["history", "Ann", "--db", str(db), "--json", "-"]) == 0
    hist = json.loads(capsys.readouterr().out)
    assert hist["pilots"][0]["sessions"] == 1
    assert len(hist["sessions"]) == 1

    page = report.read_text(encoding="utf-8")
    assert "<script" not in page
    assert "<img" not in page
    assert "Content-Security-Policy" in page
    assert "Ann" in page
    assert "Ranking" in page


def test_bad_inputs_give_one_line(
    sessions: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    db = tmp_path / "h.sqlite"
    junk = tmp_path / "junk.csv"
    junk.write_bytes(b"\x00\x01garbage")
    assert main(["score", str(junk), "--pilot", "Ann", "--db", str(db)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("pio-inspect: error: ")
    assert "junk.csv" in err
    assert "Traceback" not in err
    assert main(["history", "Nobody", "--db", str(db)]) == 1
    assert "Nobody" in capsys.readouterr().err
    not_db = tmp_path / "not.sqlite"
    not_db.write_bytes(b"x" * 4096)
    assert main(["history", "--db", str(not_db)]) == 1
    assert "not.sqlite" in capsys.readouterr().err
