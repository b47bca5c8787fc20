"""``watch --replay`` of a log that is not a tlog: the watcher sees what the offline record holds.

A DataFlash .bin, a CSV or a ULog is replayed as the MAVLink frames of what the watcher reads
(:mod:`pio_inspect.watch.replay`); its episodes, their mode and category, the clock origin and
the flight events are checked against ``analyse`` of the same file (the offline analysis is the
independent reference here: it reads the log with its own reader, not through MAVLink).
Each test below failed on the replay that carried only the attitude and the stick (commit
4ea1f6d): mode "MANUAL", category "I", time_origin_s 10.0, a false loss of control at 115 s,
the default rate envelope, "fixed wing" and a temporary file's name in the report.
"""

from __future__ import annotations

import io
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from deadline_helpers import deadline

from parsers import read_log
from parsers._mavlink_dialect import dialect
from parsers.writers import FlightHistory
from parsers.writers.tlog import write_tlog
from pio_inspect.analysis import AnalyseOptions, AnalysisResult, analyse_record
from pio_inspect.cli import main
from pio_inspect.watch import ReplayLink, WatchEvent, WatchOptions, WatchSession
from pio_inspect.watch.flight_events import flight_event_hook
from pio_inspect.watch.frames import FrameSplitter
from pio_inspect.watch.vehicle import VehicleStream

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT.parent / "shared" / "real_logs"
LOG171 = REAL / "ardupilot-bin" / "log171.bin"
ULOG = REAL / "px4-ulog" / "sample.ulg"
SAMPLE_BIN = ROOT / "sample_logs" / "pio_flight.bin"
SAMPLE_CSV = ROOT / "sample_logs" / "pio_flight.csv"


@pytest.fixture(autouse=True)
def _time_limit() -> Iterator[None]:
    with deadline(300):
        yield


def _watch(path: Path) -> tuple[list[WatchEvent], bytes]:
    """The events of a replay of ``path`` and the recording of its frames (``--record``)."""
    link = ReplayLink(path, speed=0)
    events: list[WatchEvent] = []
    recording = io.BytesIO()
    session = WatchSession(
        link,
        WatchOptions(),
        on_event=events.append,
        record=recording,
        flight_events=flight_event_hook("pitch"),
    )
    session.run()
    link.close()
    return events, recording.getvalue()


def _analyse(path: Path) -> AnalysisResult:
    return analyse_record(read_log(path), AnalyseOptions(axis="pitch"))


_CACHE: dict[Path, tuple[list[WatchEvent], AnalysisResult, bytes]] = {}


def _replayed(path: Path) -> tuple[list[WatchEvent], AnalysisResult, bytes]:
    if not path.is_file():
        pytest.skip(f"{path.name} is not available")
    if path not in _CACHE:
        events, recording = _watch(path)
        _CACHE[path] = (events, _analyse(path), recording)
    return _CACHE[path]


def _both(path: Path) -> tuple[list[WatchEvent], AnalysisResult]:
    events, offline, _ = _replayed(path)
    return events, offline


def _summary(events: list[WatchEvent]) -> dict[str, object]:
    assert events[-1].event == "summary"
    return events[-1].data


def _live_episodes(events: list[WatchEvent]) -> list[dict[str, object]]:
    eps = _summary(events)["episodes"]
    assert isinstance(eps, list)
    return eps


def _assert_same_episodes(events: list[WatchEvent], offline: AnalysisResult, tol_s: float) -> None:
    live = _live_episodes(events)
    off = offline.episodes
    assert len(live) == len(off)
    for w, a in zip(live, off, strict=True):
        assert abs(float(w["start_s"]) - a.start_s) <= tol_s  # type: ignore[arg-type]
        assert abs(float(w["end_s"]) - a.end_s) <= tol_s  # type: ignore[arg-type]
        assert w["mode"] == a.mode
        assert w["category"] == a.category
        if a.rate_saturated_fraction is None or not np.isfinite(a.rate_saturated_fraction):
            assert w["rate_saturated_fraction"] is None
        else:
            assert w["rate_saturated_fraction"] == pytest.approx(a.rate_saturated_fraction, abs=0.02)


# ----------------------------------------------------------------------------- log171 (a copter)
def test_log171_has_the_offline_mode_category_clock_and_episode() -> None:
    events, offline = _both(LOG171)
    assert _summary(events)["time_origin_s"] == pytest.approx(11.459, abs=5e-4)
    assert offline.time_origin_s == pytest.approx(11.459, abs=5e-4)
    vehicle = [e for e in events if e.event == "link" and e.data["state"] == "vehicle"]
    assert vehicle[0].data["time_origin_s"] == pytest.approx(11.459, abs=5e-4)
    # the offline episode 102.8-110.3 s in LOITER, no surface: category unknown
    assert [e.mode for e in offline.episodes] == ["LOITER"]
    _assert_same_episodes(events, offline, tol_s=0.5)
    onsets = [e for e in events if e.event == "pio_onset"]
    assert onsets[0].data["rate_saturated_fraction"] is None


def test_log171_has_no_false_loss_of_control_and_reads_the_logs_rate_limit() -> None:
    events, offline = _both(LOG171)
    assert offline.flight_events is not None
    off_loc = [e for e in offline.flight_events.events if e.kind == "loss_of_control"]
    live_loc = [
        e.data for e in events if e.event == "flight_event" and e.data["kind"] == "loss_of_control"
    ]
    # offline: one loss of control, at 227.6 s (the crash); none at 115 s, where the pitch
    # follows the log's desired pitch
    assert [round(e.start_s) for e in off_loc] == [228]
    assert [round(float(e["start_s"])) for e in live_loc] == [228]  # type: ignore[arg-type]
    assert "ACRO_RP_P" in str(live_loc[0]["text"])
    # the attitude-tracking check reads the desired attitude (ATTITUDE_TARGET)
    off_track = {round(e.start_s) for e in offline.flight_events.events if e.kind == "attitude_tracking"}
    live_track = {
        round(float(e.data["start_s"]))  # type: ignore[arg-type]
        for e in events
        if e.event == "flight_event" and e.data["kind"] == "attitude_tracking"
    }
    assert len(live_track) >= 0.8 * len(off_track)
    assert len(live_track & off_track) >= 0.8 * len(off_track)


def test_log171_report_names_the_log_and_its_vehicle(tmp_path: Path) -> None:
    if not LOG171.is_file():
        pytest.skip("log171.bin is not available")
    report = tmp_path / "w.html"
    argv = ["watch", "--replay", str(LOG171), "--speed", "0", "--quiet", "--report", str(report)]
    assert main(argv) == 0
    html = report.read_text(encoding="utf-8")
    assert "log171.bin" in html
    assert "session.tlog" not in html
    assert "pio-inspect-watch-" not in html
    assert "fixed wing" not in html
    assert "APM:Copter V3.3-dev" in html
    assert "desired attitude not achieved" in html


# ----------------------------------------------------------------------------- samples
def test_the_dataflash_sample_keeps_its_category_and_no_mode() -> None:
    events, offline = _both(SAMPLE_BIN)
    assert _summary(events)["time_origin_s"] == 0.0 == offline.time_origin_s
    assert [e.category for e in offline.episodes] == ["II", "II"]
    assert [e.mode for e in offline.episodes] == [None, None]  # the log has no MODE message
    _assert_same_episodes(events, offline, tol_s=0.1)


def test_the_csv_sample_keeps_its_category_from_the_surface_position() -> None:
    events, offline = _both(SAMPLE_CSV)
    assert _summary(events)["time_origin_s"] == 0.0 == offline.time_origin_s
    live = _live_episodes(events)
    assert [e.category for e in offline.episodes] == ["II", "II"]
    assert [e["category"] for e in live] == ["II", "II"]
    assert [e["mode"] for e in live] == [None, None]
    # the first episode as offline; the second's bounds move by about a second: the CSV's
    # pitch_target, which the offline detector reads, has no MAVLink message the watcher reads
    first = offline.episodes[0]
    assert float(live[0]["start_s"]) == pytest.approx(first.start_s, abs=0.1)  # type: ignore[arg-type]
    assert float(live[0]["rate_saturated_fraction"]) == pytest.approx(  # type: ignore[arg-type]
        first.rate_saturated_fraction, abs=0.02
    )
    assert float(live[1]["start_s"]) == pytest.approx(offline.episodes[1].start_s, abs=1.5)  # type: ignore[arg-type]


def test_the_ulog_keeps_its_clock_and_claims_no_stick() -> None:
    events, offline = _both(ULOG)
    assert offline.time_origin_s is not None
    assert _summary(events)["time_origin_s"] == pytest.approx(offline.time_origin_s, abs=5e-4)
    # the log has no stick: not judged, as offline (the old replay sent a stick at rest)
    summary = _summary(events)
    assert summary["judged"] is False
    assert "RC_CHANNELS" in str(summary["not_judged_reason"])
    assert offline.judged_episodes is None


@pytest.mark.parametrize("path", [LOG171, SAMPLE_BIN], ids=["log171", "pio_flight.bin"])
def test_the_recording_of_a_replay_analyses_to_the_logs_episodes(path: Path, tmp_path: Path) -> None:
    # what the replay sent, analysed offline as a tlog, is the log's own analysis: the frames
    # carry each signal at its own sample times, the mode, the clock and the parameters
    _, offline, recording = _replayed(path)
    tlog = tmp_path / "recording.tlog"
    tlog.write_bytes(recording)
    again = _analyse(tlog)
    assert again.time_origin_s == pytest.approx(offline.time_origin_s, abs=5e-4)
    assert len(again.episodes) == len(offline.episodes) > 0
    for a, b in zip(again.episodes, offline.episodes, strict=True):
        assert (a.start_s, a.end_s) == pytest.approx((b.start_s, b.end_s), abs=0.01)
        assert a.frequency_rad_s == pytest.approx(b.frequency_rad_s, rel=0.01)
        assert (a.mode, a.category) == (b.mode, b.category)


# ----------------------------------------------------------------------------- the parts
def test_a_heartbeat_of_no_flight_controller_names_no_mode_or_arming() -> None:
    mav = dialect().MAVLink(None, srcSystem=1, srcComponent=1)
    stream = VehicleStream()
    raw = [
        mav.attitude_encode(1000, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0).pack(mav),
        mav.heartbeat_encode(0, 8, 0, 0, 4).pack(mav),  # MAV_AUTOPILOT_INVALID
    ]
    for frame in FrameSplitter().feed(b"".join(raw), datagram=False):
        stream.handle(frame)
    assert stream.heartbeat_count == 1
    assert stream.mode is None
    assert stream.mode_changes == []
    assert stream.arm_changes == []


def test_the_tlog_writer_carries_type_arming_desired_attitude_motors_and_landing(
    tmp_path: Path,
) -> None:
    t = np.arange(0.0, 6.0, 0.02)
    sig = {
        "pitch": 0.1 * np.sin(t),
        "stick_pitch": 0.2 * np.sin(t),
        "pitch_desired": 0.3 * np.sin(0.5 * t),
        "roll_desired": -0.2 * np.cos(0.5 * t),
        "motor_1": np.rint(1400.0 + 100.0 * np.sin(t)),
        "landed": (t < 2.0).astype(np.float64),
    }
    params = {"SERVO3_FUNCTION": 33.0, "ACRO_RP_P": 4.5}
    hist = FlightHistory(
        t, sig, parameters=params, modes=((0.0, 0), (3.0, 2)), vehicle_type=2,
        arming=((0.0, False), (1.5, True)),
    )  # fmt: skip
    path = tmp_path / "w.tlog"
    write_tlog(path, hist, rc_every=1, exact_heartbeats=True, default_parameters=False)
    rec = read_log(path)
    assert rec.vehicle.startswith("ArduPilot quadrotor")
    modes = [(round(e.time_s, 3), e.text) for e in rec.events if e.kind == "mode"]
    assert modes == [(0.0, "STABILIZE"), (3.0, "ALT_HOLD")]  # ArduCopter's modes 0 and 2
    arms = [(round(e.time_s, 3), e.text) for e in rec.events if e.kind == "arm"]
    assert arms == [(1.5, "armed")]
    for name in ("pitch_desired", "roll_desired", "motor_1"):
        got = rec.signals[name]
        assert np.allclose(np.interp(t, got.time_s, got.values), sig[name], atol=1e-6)
    landed = rec.signals["landed"]
    assert np.array_equal(landed.values, sig["landed"])
    assert rec.parameters["ACRO_RP_P"] == pytest.approx(4.5)
