"""The command line on log171.bin: the JSON's clock and events, the verdict, --clock log, the capped score."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pio_inspect.cli import main

LOG171 = Path(__file__).resolve().parents[2] / "shared" / "real_logs" / "ardupilot-bin" / "log171.bin"


@pytest.fixture(scope="module")
def analysed(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, object], str]:
    if not LOG171.is_file():
        pytest.skip("the shared real logs are not available")
    out = tmp_path_factory.mktemp("a") / "a.json"
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        status = main(["analyse", str(LOG171), "--no-whatif", "--json", str(out)])
    assert status == 0
    return json.loads(out.read_text(encoding="utf-8")), buf.getvalue()


def test_json_clock_and_events(analysed: tuple[dict[str, object], str]) -> None:
    doc, _ = analysed
    assert doc["time_origin_s"] == pytest.approx(11.459)
    events = doc["flight_events"]
    assert isinstance(events, list)
    assert events[0]["kind"] == "loss_of_control"  # most serious first
    assert events[0]["start_s"] + doc["time_origin_s"] == pytest.approx(239.08, abs=0.05)
    kinds = {e["kind"] for e in events}
    assert kinds == {"loss_of_control", "control_saturation", "attitude_tracking", "log_ends_in_flight"}
    assert all(set(e) == {"kind", "start_s", "end_s", "severity", "text", "evidence"} for e in events)


def test_the_verdict_says_what_happened(analysed: tuple[dict[str, object], str]) -> None:
    _, text = analysed
    verdict = next(line for line in text.splitlines() if line.startswith("verdict"))
    # the tumble first; the LOITER wobble 117 s before it is named apart from it (not as its
    # cause) and not as a PIO (in LOITER the stick does not command the attitude)
    assert verdict.startswith("verdict   control lost at 227.6 s (log 239.1 s), not recovered; ")
    assert (
        "earlier and apart from it (117 s before), oscillation in LOITER (an autopilot mode: not "
        "necessarily pilot-induced) at 1.35 rad/s from 102.8 s (log 114.2 s)" in verdict
    )
    assert "PIO" not in verdict
    assert "saturation surface rate limit not analysed" in text


def test_clock_log(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    if not LOG171.is_file():
        pytest.skip("the shared real logs are not available")
    assert main(["analyse", str(LOG171), "--no-whatif", "--clock", "log"]) == 0
    text = capsys.readouterr().out
    assert "times on the log's boot clock (TimeMS); t = 0 is at 11.459 s on it" in text
    assert "control lost at 239.1 s" in text
    assert "(log " not in text


def test_score_of_the_tumble_is_capped(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    if not LOG171.is_file():
        pytest.skip("the shared real logs are not available")
    out = tmp_path / "s.json"
    db = tmp_path / "h.db"
    assert main(["score", str(LOG171), "--pilot", "Bob", "--db", str(db), "--json", str(out)]) == 0
    doc = json.loads(out.read_text(encoding="utf-8"))
    (s,) = doc["sessions"]
    assert s["score"] == pytest.approx(20.0)
    assert s["score_reason"].startswith("capped at 20: control was lost at 227.6 s (log 239.1 s)")
    assert s["loss_of_control"]["start_s"] == pytest.approx(227.62, abs=0.05)
    (bob,) = doc["pilots"]
    assert bob["losses_of_control"] == 1
    assert bob["mean_score"] == pytest.approx(20.0)


def test_flight_events_honour_the_window(
    tmp_path: Path, analysed: tuple[dict[str, object], str]
) -> None:
    """``--start 100 --end 228``: events wholly outside are left out, the tumble's loss of control
    (from 227.62 s) is clipped at 228 s and keeps its whole span; a note counts both, checked
    against the whole log's events."""
    whole, _ = analysed
    events = whole["flight_events"]
    assert isinstance(events, list)
    lo, hi = 100.0, 228.0
    outside = [e for e in events if e["end_s"] < lo or e["start_s"] > hi]
    across = [e for e in events if e not in outside and (e["start_s"] < lo or e["end_s"] > hi)]
    assert outside
    assert across
    out = tmp_path / "w.json"
    args = ["analyse", str(LOG171), "--no-whatif", "--start", "100", "--end", "228", "--json", str(out)]
    assert main(args) == 0
    doc = json.loads(out.read_text(encoding="utf-8"))
    got = doc["flight_events"]
    assert len(got) == len(events) - len(outside)
    assert all(lo <= e["start_s"] and e["end_s"] <= hi for e in got)
    loc = got[0]
    assert loc["kind"] == "loss_of_control"
    assert loc["start_s"] == pytest.approx(227.62, abs=0.01)
    assert loc["end_s"] == pytest.approx(hi)
    assert loc["evidence"]["clipped_from_s"] == [events[0]["start_s"], events[0]["end_s"]]
    notes = [d["message"] for d in doc["diagnostics"]]
    line = f"{len(outside)} flight event(s) outside the analysis window 100.0 s to 228.0 s left out, "
    assert any(n.startswith(f"flight events: {line}{len(across)} clipped to it") for n in notes), notes


def test_a_window_before_the_tumble_has_no_loss_of_control(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    if not LOG171.is_file():
        pytest.skip("the shared real logs are not available")
    out = tmp_path / "e.json"
    assert main(["analyse", str(LOG171), "--no-whatif", "--end", "121", "--json", str(out)]) == 0
    doc = json.loads(out.read_text(encoding="utf-8"))
    kinds = {e["kind"] for e in doc["flight_events"]}
    assert "loss_of_control" not in kinds
    assert "log_ends_in_flight" not in kinds
    assert all(e["end_s"] <= 121.0 for e in doc["flight_events"])
    verdict = next(ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("verdict"))
    assert "control lost" not in verdict
