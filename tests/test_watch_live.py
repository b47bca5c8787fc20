"""pio-inspect watch, second part: the early warning, live rate saturation, flight events, --map,
timeouts on a replay's clock, and an independent MAVLink relay (MAVProxy).

References, each known independently of the watcher: the offline analysis of the same frames
(:func:`pio_inspect.detect.detect_in_record`, the offline saturation check
:func:`pio_inspect.identify.saturation.saturation_report`, :func:`pio_inspect.events.find_flight_events`),
the shipped sample's simulated truth (a 6 deg/s = 0.6 travel/s actuator rate limit, a PIO between
about 50 and 90 s) and the simulated benchmark sessions' actuator.
"""

from __future__ import annotations

import importlib.util
import json
import math
import socket
import struct
import subprocess
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from deadline_helpers import deadline

from parsers import ReadOptions, load_channel_map, read_log
from parsers._mavlink_dialect import dialect
from parsers.writers import FlightHistory
from parsers.writers.tlog import write_tlog
from pio_inspect.detect import DetectConfig, Episode, detect_in_record
from pio_inspect.events import find_flight_events
from pio_inspect.identify.saturation import saturation_report
from pio_inspect.watch import (
    EarlyRule,
    LiveConfig,
    ReplayLink,
    WatchEvent,
    WatchOptions,
    WatchSession,
    tlog_entries,
)
from pio_inspect.watch.flight_events import flight_event_hook

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_logs" / "pio_flight.tlog"
TRUTH = json.loads((ROOT / "sample_logs" / "pio_flight.truth.json").read_text())
TEST_TIMEOUT_S = 300


@pytest.fixture(autouse=True)
def _time_limit() -> Iterator[None]:
    """Every test here is bounded: SIGALRM fails it after TEST_TIMEOUT_S."""
    with deadline(TEST_TIMEOUT_S):
        yield


def _replay(path: Path, **options: object) -> list[WatchEvent]:
    link = ReplayLink(path, speed=0)
    events: list[WatchEvent] = []
    hook = flight_event_hook(str(options.get("axis", "pitch")))
    WatchSession(link, WatchOptions(**options), on_event=events.append, flight_events=hook).run()  # type: ignore[arg-type]
    link.close()
    return events


def _kind(events: list[WatchEvent], kind: str) -> list[WatchEvent]:
    return [e for e in events if e.event == kind]


@pytest.fixture(scope="module")
def sample_events() -> list[WatchEvent]:
    return _replay(SAMPLE)


# ----------------------------------------------------------------------------- early warning
def test_the_early_rule_warns_sooner_and_the_offline_rules_confirm(
    sample_events: list[WatchEvent],
) -> None:
    """The sample: each offline episode is warned of by the early rule within about two cycles of
    its offline start (the offline rules alone took 3.2 cycles), never before it, and confirmed
    by the offline rules later (a pio_update with confirmed true); nothing is retracted."""
    offline = detect_in_record(read_log(SAMPLE)).episodes
    onsets = _kind(sample_events, "pio_onset")
    assert len(onsets) == len(offline) == 2
    for onset, ep in zip(onsets, offline, strict=True):
        cycles = (onset.detected_at_s - ep.start_s) * ep.frequency_rad_s / (2 * math.pi)
        assert 0.0 < cycles <= 2.25, cycles
        assert onset.data["rule"] == "early"
        assert onset.data["confirmed"] is False
        n = onset.data["episode"]
        confirm = [
            e
            for e in _kind(sample_events, "pio_update")
            if e.data["episode"] == n and e.data["confirmed"]
        ]
        assert confirm
        assert confirm[0].detected_at_s > onset.detected_at_s
        (end,) = [e for e in _kind(sample_events, "pio_end") if e.data["episode"] == n]
        assert end.data["confirmed"] is True
    summary = sample_events[-1].data
    assert summary["retracted_warnings"] == []


def test_without_the_early_rule_the_warning_comes_later() -> None:
    """EarlyRule(half_cycles=0) is the offline rules alone: the same episodes, later warnings."""
    late = _replay(SAMPLE, live=LiveConfig(early=EarlyRule(half_cycles=0)))
    early = _replay(SAMPLE)
    a = [e.detected_at_s for e in _kind(early, "pio_onset")]
    b = [e.detected_at_s for e in _kind(late, "pio_onset")]
    assert len(a) == len(b) == 2
    assert all(x + 1.0 < y for x, y in zip(a, b, strict=True))
    assert all(e.data["rule"] == "offline" for e in _kind(late, "pio_onset"))


def _burst_history(cycles: float, freq: float = 2.5) -> FlightHistory:
    """Calm tracking with one burst of a growing attitude oscillation 180 deg behind the stick."""
    rng = np.random.default_rng(5)
    t = np.arange(0.0, 90.0, 0.02)
    stick = 0.01 * rng.standard_normal(t.size)
    pitch = np.radians(0.1) * rng.standard_normal(t.size)
    start, length = 40.0, cycles * 2 * math.pi / freq
    inside = (t >= start) & (t < start + length)
    ramp = np.clip((t - start) / length, 0.0, 1.0)
    burst = np.sin(freq * (t - start))
    stick = stick + np.where(inside, 0.25 * (0.5 + ramp) * burst, 0.0)
    pitch = pitch + np.where(inside, np.radians(4.0) * (0.5 + ramp) * -burst, 0.0)
    return FlightHistory(t, {"pitch": pitch, "stick_pitch": stick})


def test_an_unconfirmed_early_warning_is_retracted(tmp_path: Path) -> None:
    """1.75 cycles of a growing oscillation 180 deg behind the stick, then calm: the early rule
    warns, the offline rules (three cycles at least) never find it, the warning is retracted with
    pio_end confirmed false, and the summary says no PIO."""
    path = tmp_path / "burst.tlog"
    write_tlog(path, _burst_history(1.75), rc_every=1)
    assert detect_in_record(read_log(path)).episodes == ()
    events = _replay(path)
    (onset,) = _kind(events, "pio_onset")
    assert onset.data["confirmed"] is False
    assert 40.0 < onset.detected_at_s < 40.0 + 2 * 2 * math.pi / 2.5 + 1.5
    (end,) = _kind(events, "pio_end")
    assert end.data["confirmed"] is False
    assert end.data["episode"] == onset.data["episode"]
    assert "retracted" in end.data["notes"][0]  # type: ignore[index]
    summary = events[-1].data
    assert summary["pio"] is False
    assert summary["episodes"] == []
    assert summary["retracted_warnings"] == [onset.data["episode"]]


def test_the_early_rule_reads_the_detector_config(tmp_path: Path) -> None:
    """A detector whose attitude threshold is above the burst's amplitude: no early warning either
    (the early rule has no thresholds of its own for what the detector already tests)."""
    path = tmp_path / "burst.tlog"
    write_tlog(path, _burst_history(1.75), rc_every=1)
    base = DetectConfig()
    strict = DetectConfig(rover=type(base.rover)(response_amplitude_min_rad=math.radians(20.0)))
    events = _replay(path, live=LiveConfig(detect=strict))
    assert not _kind(events, "pio_onset")


# ----------------------------------------------------------------------------- slow PIOs
def _slow_history(freq: float = 0.55) -> FlightHistory:
    """Calm, then an attitude oscillation at ``freq`` [rad/s] growing from nothing over 40-115 s
    (3.5 to 6 deg), the stick leading it by 120 deg as a pilot's would, then calm to 150 s."""
    rng = np.random.default_rng(7)
    t = np.arange(0.0, 150.0, 0.02)
    stick = 0.01 * rng.standard_normal(t.size)
    pitch = np.radians(0.1) * rng.standard_normal(t.size)
    start, stop = 40.0, 115.0
    inside = (t >= start) & (t < stop)
    grow = np.clip((t - start) / 15.0, 0.0, 1.0) * (
        1.0 + 0.7 * np.clip((t - start) / (stop - start), 0, 1)
    )
    phase = freq * (t - start)
    stick = stick + np.where(inside, 0.25 * grow * np.sin(phase), 0.0)
    pitch = pitch + np.where(inside, np.radians(3.5) * grow * np.sin(phase - 2 * math.pi / 3), 0.0)
    return FlightHistory(t, {"pitch": pitch, "stick_pitch": stick})


def _one_episode_each(path: Path, history: FlightHistory) -> tuple[Episode, list[WatchEvent], Any]:
    """``history`` written as a tlog at ``path``: its one offline episode, the watcher's events on
    a replay and the one episode of the watcher's summary."""
    write_tlog(path, history, rc_every=1)
    (offline,) = detect_in_record(read_log(path)).episodes
    events = _replay(path)
    (live,) = events[-1].data["episodes"]  # type: ignore[misc]
    return offline, events, live


def test_a_slow_pio_is_reported_once_as_offline(tmp_path: Path) -> None:
    """A 0.55 rad/s PIO (the band's low channel; three of its cycles, 34 s, do not fit the 30 s
    main window): the offline analysis finds one episode; the watcher (its slow pass) reports it
    once, confirmed, starting no earlier than the offline start, ending where it ends."""
    offline, events, live = _one_episode_each(tmp_path / "slow.tlog", _slow_history())
    assert 0.5 < offline.frequency_rad_s < 0.6
    assert live["start_s"] >= round(offline.start_s, 2)  # the summary rounds to 0.01 s
    assert live["start_s"] < offline.end_s
    assert live["end_s"] > offline.start_s
    assert abs(live["end_s"] - offline.end_s) <= 0.5
    assert live["frequency_rad_s"] < 1.0
    onsets = [e for e in _kind(events, "pio_onset") if e.data["episode"] == live["episode"]]
    assert len(onsets) == 1
    assert onsets[0].detected_at_s > offline.start_s


def test_without_the_slow_pass_the_slow_pio_is_missed(tmp_path: Path) -> None:
    """The same session with the slow pass off (its window no longer than the main one): the
    30 s window alone does not report the slow PIO, so the test above tests the slow pass."""
    path = tmp_path / "slow.tlog"
    write_tlog(path, _slow_history(), rc_every=1)
    base = DetectConfig()
    upper = DetectConfig(band_rad_s=(base.low_channel_below_rad_s, base.band_rad_s[1]))
    assert LiveConfig(detect=upper).slow_window_s() == LiveConfig().window_s
    slow_less = LiveConfig(slow_hop_s=math.inf)
    events = _replay(path, live=slow_less)
    assert [e for e in events[-1].data["episodes"] if e["frequency_rad_s"] < 1.0] == []  # type: ignore[attr-defined]


# ----------------------------------------------------------------------------- rate saturation
def _drifting_history() -> FlightHistory:
    """Calm, then from 40 s an oscillation at 1.8 rad/s whose frequency drifts down to 0.6 rad/s
    over 44-60 s (a smooth step) and stays there to 115 s, then calm to 150 s: the attitude 3.5 deg
    (grown from nothing over 8 s), the stick leading it by 120 deg as a pilot's would. Its faster
    start is the band's upper channel, the rest the low channel."""
    rng = np.random.default_rng(7)
    t = np.arange(0.0, 150.0, 0.02)
    stick = 0.01 * rng.standard_normal(t.size)
    pitch = np.radians(0.1) * rng.standard_normal(t.size)
    start, stop = 40.0, 115.0
    x = np.clip((t - start - 4.0) / 16.0, 0.0, 1.0)
    freq = 1.8 + (0.6 - 1.8) * (3 * x**2 - 2 * x**3)
    phase = np.cumsum(freq) * 0.02
    phase -= phase[np.searchsorted(t, start)]
    inside = (t >= start) & (t < stop)
    grow = np.clip((t - start) / 8.0, 0.0, 1.0)
    stick = stick + np.where(inside, 0.25 * grow * np.sin(phase), 0.0)
    pitch = pitch + np.where(inside, np.radians(3.5) * grow * np.sin(phase - 2 * math.pi / 3), 0.0)
    return FlightHistory(t, {"pitch": pitch, "stick_pitch": stick})


def test_a_pio_slowing_into_the_low_channel_is_one_live_episode(tmp_path: Path) -> None:
    """A PIO whose frequency drifts from 1.8 to 0.6 rad/s: the offline analysis finds one
    low-channel episode (it replaces the faster start the upper channel sees). The main window
    warns of the faster start; that episode stays open while the oscillation slows, until the
    slow pass takes it over: one live episode, warned within a cycle of the slow oscillation
    after the offline start (the slow pass alone needs three), its pio_update giving the new
    frequency, ending where the offline one ends and starting no earlier (to a sample)."""
    offline, events, live = _one_episode_each(tmp_path / "drift.tlog", _drifting_history())
    assert 0.5 < offline.frequency_rad_s < 0.7
    assert events[-1].data["retracted_warnings"] == []
    assert live["start_s"] >= offline.start_s - 0.03  # the data kept is on a grid of its own
    assert abs(live["end_s"] - offline.end_s) <= 0.5
    assert live["frequency_rad_s"] < 1.0
    (onset,) = _kind(events, "pio_onset")
    assert onset.data["frequency_rad_s"] > 1.0  # the faster start, as the main window saw it
    assert offline.start_s < onset.detected_at_s < offline.start_s + 2 * math.pi / 0.6
    updates = [e for e in _kind(events, "pio_update") if e.data["episode"] == onset.data["episode"]]
    assert any(e.data["frequency_rad_s"] < 1.0 for e in updates)  # type: ignore[operator]
    (end,) = _kind(events, "pio_end")
    assert end.detected_at_s > offline.end_s


def _knots(t: np.ndarray, knots: Sequence[tuple[float, float]]) -> np.ndarray:
    """``knots`` ((time [s], value) pairs) at the times ``t``, linearly between them."""
    return np.interp(t, [k[0] for k in knots], [k[1] for k in knots])


def _shaped_history(
    freq_rad_s: Sequence[tuple[float, float]],
    amplitude_deg: Sequence[tuple[float, float]],
    lag_deg: Sequence[tuple[float, float]] = ((0.0, 120.0),),
    end_s: float = 150.0,
) -> FlightHistory:
    """Calm to ``end_s`` with an oscillation whose frequency [rad/s], attitude amplitude [deg] and
    attitude lag behind the stick [deg] follow the knots (the stick 0.25 per 3.5 deg of
    attitude, as in :func:`_drifting_history`; a lag near 120 deg is a pilot's, near 0 a
    vehicle following its stick, which no PIO rule passes)."""
    rng = np.random.default_rng(7)
    t = np.arange(0.0, end_s, 0.02)
    phase = np.cumsum(_knots(t, freq_rad_s)) * 0.02
    amp = np.radians(_knots(t, amplitude_deg))
    lag = np.radians(_knots(t, lag_deg))
    stick = 0.01 * rng.standard_normal(t.size) + 0.25 * amp / math.radians(3.5) * np.sin(phase)
    pitch = np.radians(0.1) * rng.standard_normal(t.size) + amp * np.sin(phase - lag)
    return FlightHistory(t, {"pitch": pitch, "stick_pitch": stick})


def test_a_second_view_of_a_held_episode_is_that_episode(tmp_path: Path) -> None:
    """A PIO at 1.8 rad/s slowing to 0.7 rad/s over 44-60 s (3 deg), which then grows to 12 deg
    over 64-70 s and goes on to 115 s: one oscillation, and the offline analysis finds one
    low-channel episode (it replaces the faster start). While the faster start's episode is
    held (the oscillation slowing), the main window sees the growing slow oscillation as an
    episode of its own starting more than the merge gap after the held one's end: it is the
    held episode's (it reaches to the end of the slowing run), not a second onset. One live
    episode, one onset, bounds as offline (before, a second episode of 0.2 s was reported)."""
    history = _shaped_history(
        freq_rad_s=((44.0, 1.8), (48.0, 1.6), (52.0, 1.25), (56.0, 0.9), (60.0, 0.7)),
        amplitude_deg=(
            (40.0, 0.0),
            (48.0, 3.0),
            (64.0, 3.0),
            (70.0, 12.0),
            (115.0, 12.0),
            (115.02, 0.0),
        ),
    )
    offline, events, live = _one_episode_each(tmp_path / "regrow.tlog", history)
    assert 0.6 < offline.frequency_rad_s < 0.8
    assert len(_kind(events, "pio_onset")) == 1
    assert events[-1].data["retracted_warnings"] == []
    assert live["start_s"] >= offline.start_s - 0.03
    assert abs(live["start_s"] - offline.start_s) <= 0.5
    assert abs(live["end_s"] - offline.end_s) <= 0.5


def test_the_hold_ends_at_its_bound(tmp_path: Path) -> None:
    """A PIO at 1.8 rad/s (3.5 deg) that slows to 0.6 rad/s over 48-54 s and goes on at 2.5 deg
    to 170 s, but with the attitude following the stick (a lag of 20 deg, no PIO rule passes
    it): the slowing run holds the episode, and the slow oscillation never becomes an
    episode. The offline analysis finds the fast part only; the live episode is that one
    and ends when the hold's bound runs out: at the first analysis more than the close
    delay at the band's lower edge (42.7 s at 0.5 rad/s) after the episode's end, not at
    its own close delay (18 s at 1.4 rad/s), nor when the slow oscillation stops."""
    history = _shaped_history(
        freq_rad_s=((48.0, 1.8), (49.5, 1.6), (51.0, 1.2), (52.5, 0.8), (54.0, 0.6)),
        amplitude_deg=((40.0, 0.0), (48.0, 3.5), (56.0, 3.5), (60.0, 2.5), (170.0, 2.5), (170.02, 0.0)),
        lag_deg=((54.0, 120.0), (58.0, 20.0)),
        end_s=180.0,
    )
    offline, events, live = _one_episode_each(tmp_path / "held.tlog", history)
    assert offline.frequency_rad_s > 1.0
    assert abs(live["start_s"] - offline.start_s) <= 0.5
    assert abs(live["end_s"] - offline.end_s) <= 0.5
    cfg = LiveConfig()
    bound = cfg.close_delay_s(cfg.detect.band_rad_s[0])
    assert bound == pytest.approx(3.0 + 6 * math.pi / 0.5 + 2.0)  # docs/watch.md: about 43 s
    (end,) = _kind(events, "pio_end")
    held_s = end.detected_at_s - live["end_s"]
    assert held_s > cfg.close_delay_s(live["frequency_rad_s"]) + 10.0  # it was held
    assert bound - 0.5 <= held_s <= bound + cfg.hop_s + 0.5, held_s


def _offline_episodes_with_saturation(path: Path) -> tuple[object, tuple[object, ...]]:
    """The offline analysis's two steps: the saturation check on the whole log, then the
    detector with its intervals (what analyse_record does)."""
    rec = read_log(path)
    sat = saturation_report(rec.signals["elevator_cmd"])
    return sat, detect_in_record(rec, saturation_intervals_s=sat.intervals_s).episodes


def test_live_rate_saturation_equals_the_offline_check_on_the_sample(
    sample_events: list[WatchEvent],
) -> None:
    sat, offline = _offline_episodes_with_saturation(SAMPLE)
    truth = TRUTH["actuator"]["rate_limit_normalised_per_s"]
    ends = _kind(sample_events, "pio_end")
    assert len(ends) == len(offline) == 2
    for end, ep in zip(ends, offline, strict=True):
        assert end.data["rate_saturated_fraction"] == pytest.approx(ep.rate_saturated_fraction, abs=0.02)  # type: ignore[attr-defined]
        assert end.data["category"] == ep.category == "II"  # type: ignore[attr-defined]
    live = sample_events[-1].data["rate_saturation"]
    assert live["rate_limit_per_s"] == pytest.approx(truth, rel=0.01)  # type: ignore[index]
    assert live["rate_limit_per_s"] == pytest.approx(sat.rate_limit_per_s, rel=1e-6)  # type: ignore[index, attr-defined]
    # the updates carry it too, once the limit can be seen
    assert any(
        isinstance(e.data["rate_saturated_fraction"], float) for e in _kind(sample_events, "pio_update")
    )


def test_live_rate_saturation_on_a_benchmark_session_with_a_known_limit(tmp_path: Path) -> None:
    """A held-out simulated session with an actuator rate limit that the offline check finds (on
    some sessions its plateau estimate takes the PWM quantum instead; those are skipped here): the
    limit found live is the simulated one, and each episode's saturated fraction is the offline
    check's."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from eval_watch import HELD_OUT_SEED, session_rate_limit, session_tlog

    for index in range(1, 60, 2):
        limit = session_rate_limit(index, HELD_OUT_SEED)
        if limit is None:
            continue
        path = session_tlog(index, HELD_OUT_SEED, tmp_path)
        sat, offline = _offline_episodes_with_saturation(path)
        found = sat.rate_limit_per_s  # type: ignore[attr-defined]
        if offline and found is not None and abs(found / limit - 1.0) < 0.03:
            break
    else:
        pytest.fail("no held-out session whose rate limit the offline check finds")
    events = _replay(path)
    live = events[-1].data["rate_saturation"]
    assert live["rate_limit_per_s"] == pytest.approx(limit, rel=0.03)  # type: ignore[index]
    ends = [e for e in _kind(events, "pio_end") if e.data["confirmed"]]
    assert len(ends) == len(offline)
    for end, ep in zip(ends, offline, strict=True):
        assert end.data["rate_saturated_fraction"] == pytest.approx(ep.rate_saturated_fraction, abs=0.05)  # type: ignore[attr-defined]


# ----------------------------------------------------------------------------- flight events
def test_the_samples_elevator_rate_limit_is_a_live_flight_event(
    sample_events: list[WatchEvent],
) -> None:
    """Offline: control saturation of the elevator at 53.0-73.3 s and 84.7-87.3 s. Live: the same
    two stretches are reported while they happen (each within seconds of its start, the live
    check running every second)."""
    rec = read_log(SAMPLE)
    offline = [
        e
        for e in find_flight_events(rec, surface=saturation_report(rec.signals["elevator_cmd"])).events
        if e.kind == "control_saturation"
    ]
    assert len(offline) == 2
    live = [e for e in _kind(sample_events, "flight_event") if e.data["kind"] == "control_saturation"]
    for off in offline:
        hits = [e for e in live if abs(float(e.data["start_s"]) - off.start_s) < 0.5]  # type: ignore[arg-type]
        assert hits, (off, [e.data for e in live])
        # the check runs every second: the first stretch waits for its plateau to show a limit
        # (57.0 s), the second comes within 2 s (tests/test_watch_saturation.py has the bounds)
        assert off.start_s < hits[0].detected_at_s < off.start_s + 5.0
    summary = {(f["kind"], round(float(f["start_s"]))) for f in sample_events[-1].data["flight_events"]}  # type: ignore[index, union-attr]
    assert {("control_saturation", round(off.start_s)) for off in offline} <= summary
    end_of = {
        round(float(f["start_s"])): float(f["end_s"]) for f in sample_events[-1].data["flight_events"]
    }  # type: ignore[index, union-attr]
    for off in offline:
        assert end_of[round(off.start_s)] == pytest.approx(off.end_s, abs=0.5)


def _departure_tlog(path: Path) -> None:
    """60 s at 50 Hz, armed and in the air: from 40 s the pitch departs to 70 deg while the
    autopilot's desired pitch (ATTITUDE_TARGET) keeps following its gentle sine."""
    mav = dialect().MAVLink(None, srcSystem=1, srcComponent=1)
    out = bytearray()
    rng = np.random.default_rng(1)
    for k in range(50 * 60):
        t = k / 50.0
        ms = 10_000 + 20 * k
        des = math.radians(2.0 * math.sin(1.3 * t))
        pitch = des + rng.normal(0, 1e-3) + (math.radians(min(70.0, 25.0 * (t - 40))) if t > 40 else 0.0)
        q = [math.cos(des / 2), 0.0, math.sin(des / 2), 0.0]
        msgs = [
            mav.attitude_encode(ms, 0.01, pitch, 0.0, 0.0, 0.0, 0.0),
            mav.attitude_target_encode(ms, 0, q, 0.0, 0.0, 0.0, 0.5),
            mav.rc_channels_encode(
                ms, 8, 1500, 1500 + round(20 * math.sin(1.3 * t)), *([1500] * 16), 255
            ),
        ]
        if k % 50 == 0:
            msgs.append(mav.heartbeat_encode(1, 3, 128 | 1, 0, 4))  # armed
            msgs.append(mav.extended_sys_state_encode(0, 2))  # in the air
        for m in msgs:
            out += struct.pack(">Q", round((1.7e9 + t) * 1e6)) + m.pack(mav)
    path.write_bytes(bytes(out))


def test_loss_of_control_from_attitude_target_live_as_offline(tmp_path: Path) -> None:
    """ATTITUDE_TARGET, HEARTBEAT's armed flag and EXTENDED_SYS_STATE decoded live: the departure
    is a live loss_of_control and attitude_tracking, as the offline finder gives them on the same
    file."""
    path = tmp_path / "departure.tlog"
    _departure_tlog(path)
    rec = read_log(path)
    assert "landed" in rec.signals
    assert "armed" in rec.signals
    assert "pitch_desired" in rec.signals  # ATTITUDE_TARGET's quaternion, by the file reader
    found = find_flight_events(rec).events
    events = _replay(path)
    for kind in ("loss_of_control", "attitude_tracking"):
        offline = [e for e in found if e.kind == kind]
        assert len(offline) == 1, found
        live = [e for e in _kind(events, "flight_event") if e.data["kind"] == kind]
        assert len(live) == 1, kind
        assert float(live[0].data["start_s"]) == pytest.approx(offline[0].start_s, abs=0.25)  # type: ignore[arg-type]
        assert offline[0].start_s <= live[0].detected_at_s <= offline[0].start_s + 3.0


# ----------------------------------------------------------------------------- --map
def test_map_reads_the_ground_stations_manual_control(tmp_path: Path) -> None:
    """The stick only in MANUAL_CONTROL (from the ground station, addressed to the vehicle): with
    the map the offline reader uses, the live episodes are the offline ones of the same file."""
    rec = read_log(ROOT / "sample_logs" / "pio_flight.csv")
    p, s = rec.signals["pitch"], rec.signals["stick_pitch"]
    hist = FlightHistory(
        p.time_s, {"pitch": p.values, "stick_pitch": np.interp(p.time_s, s.time_s, s.values)}
    )
    tlog = tmp_path / "mc.tlog"
    write_tlog(tlog, hist, manual_control=True, rc_channels=False, rc_every=1)
    toml = tmp_path / "map.toml"
    toml.write_text('[signals.stick_pitch]\nsource = "MANUAL_CONTROL.x"\nscale = -0.001\n')
    offline = detect_in_record(read_log(tlog, ReadOptions(mapping=load_channel_map(toml)))).episodes
    assert len(offline) == 2
    from pio_inspect.watch.mapped import load_live_map

    without = _replay(tlog)
    assert not _kind(without, "pio_onset")  # no RC_CHANNELS: no stick
    assert any(e.data.get("state") == "missing" for e in _kind(without, "link"))
    events = _replay(tlog, mapping=load_live_map(toml, "pitch"))
    ends = [e for e in _kind(events, "pio_end") if e.data["confirmed"]]
    assert len(ends) == 2
    for end, ep in zip(ends, offline, strict=True):
        assert float(end.data["start_s"]) == pytest.approx(ep.start_s, abs=0.5)  # type: ignore[arg-type]
        assert float(end.data["end_s"]) == pytest.approx(ep.end_s, abs=0.5)  # type: ignore[arg-type]
    assert not any(e.data.get("state") == "missing" for e in _kind(events, "link"))


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "pio_inspect.cli", *args],
        capture_output=True,
        text=True,
        timeout=240,
        cwd=ROOT,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
    )


def test_a_bad_map_is_one_clear_error_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('[signals.stick_pitch]\nsource = "ATT.Pitch"\n')
    r = _cli("watch", "--replay", str(SAMPLE), "--speed", "0", "--quiet", "--map", str(bad))
    assert r.returncode != 0
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("pio-inspect: error:"), r.stderr
    assert "ATT.Pitch" in lines[0]
    assert "bad.toml" in lines[0]
    assert "Traceback" not in r.stderr


# ----------------------------------------------------------------------------- replay clock
def _with_gap(src: Path, dst: Path, gap: tuple[float, float]) -> None:
    entries = list(tlog_entries(src))
    t0 = entries[0][0]
    keep = [(s, f) for s, f in entries if not gap[0] <= (s - t0) / 1e6 < gap[1]]
    dst.write_bytes(b"".join(struct.pack(">Q", s) + f for s, f in keep))


def test_link_loss_and_heartbeat_timeout_on_the_replays_clock(tmp_path: Path) -> None:
    """A 10 s hole in the log, replayed at 50x (0.2 s of wall time): the link is lost, the
    heartbeat times out and both come back, each measured on the log's own clock."""
    gapped = tmp_path / "gap.tlog"
    _with_gap(SAMPLE, gapped, (30.0, 40.0))
    r = _cli("watch", "--replay", str(gapped), "--speed", "50", "--json", "-")
    assert r.returncode == 0, r.stderr
    links = [json.loads(line) for line in r.stdout.splitlines() if '"link"' in line]
    states = [e["state"] for e in links]
    for s in ("lost", "heartbeat_timeout", "recovered", "heartbeat"):
        assert s in states, states
    lost = next(e for e in links if e["state"] == "lost")
    back = next(e for e in links if e["state"] == "recovered")
    assert lost["silence_s"] == pytest.approx(10.0, abs=0.1)
    assert back["silence_s"] == pytest.approx(10.0, abs=0.1)
    assert lost["detected_at_s"] == pytest.approx(30.0, abs=0.1)  # on the stream clock
    assert lost["wall_s"] < 9.0  # not a wall-clock timeout: the whole replay took less


def test_a_session_heard_from_its_middle_is_measured_as_its_recording(tmp_path: Path) -> None:
    """The sample heard from its frame 1800 on (17.6 s in, as by a watcher that started late
    behind a relay): the offline analysis of what was heard merges the sample's two episodes
    (3.4 s apart, against the 3 s merge gap) into one, while the live windows saw the gap and
    warned of the second. When the first is due to end, its measurement on all the data kept
    (the offline rules) finds it going on: it is not over, and the second warning is retracted
    as the same oscillation. One live episode with the offline bounds (before: two, the second
    1.25 s long, the way test_watch_behind_mavproxy once failed on a busy machine)."""
    late = tmp_path / "late.tlog"
    late.write_bytes(b"".join(struct.pack(">Q", s) + f for s, f in list(tlog_entries(SAMPLE))[1800:]))
    (offline,) = detect_in_record(read_log(late)).episodes
    events = _replay(late)
    assert len(_kind(events, "pio_onset")) == 2
    (live,) = events[-1].data["episodes"]  # type: ignore[misc]
    assert events[-1].data["retracted_warnings"] == [2]
    assert live["start_s"] == pytest.approx(offline.start_s, abs=0.5)
    assert live["end_s"] == pytest.approx(offline.end_s, abs=0.5)


# ----------------------------------------------------------------------------- a real relay
def _port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


#: pymavlink plays a tlog to a UDP port at a speed factor (its reader and sender, not ours).
_PLAYER = """
import sys, time
from pymavlink import mavutil
log, port, speed = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
src = mavutil.mavlink_connection(log, dialect="ardupilotmega")
out = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", dialect="ardupilotmega")
t0 = w0 = None
while (m := src.recv_match()) is not None:
    if m.get_type() == "BAD_DATA":
        continue
    if t0 is None:
        t0, w0 = m._timestamp, time.monotonic()
    while (d := w0 + (m._timestamp - t0) / speed - time.monotonic()) > 0:
        time.sleep(min(d, 0.05))
    out.write(m.get_msgbuf())
"""


@pytest.mark.skipif(importlib.util.find_spec("MAVProxy") is None, reason="MAVProxy not installed")
def test_watch_behind_mavproxy(tmp_path: Path) -> None:
    """An independent ground-station relay: pymavlink plays the sample tlog into MAVProxy, MAVProxy
    forwards to the watcher's udpin port. The recording analyses offline to the episodes the
    watcher reported (MAVProxy on a busy machine may drop frames, so the reference is what the
    watcher received)."""
    a, b = _port(), _port()
    proxy = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "MAVProxy.mavproxy",
            f"--master=udpin:127.0.0.1:{a}",
            f"--out=udpout:127.0.0.1:{b}",
            "--daemon",
            "--non-interactive",
            "--default-modules=",
            f"--state-basedir={tmp_path}",
            f"--logfile={tmp_path / 'mavproxy.tlog'}",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    rec = tmp_path / "rec.tlog"
    events = tmp_path / "events.jsonl"
    watch = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "pio_inspect.cli",
            "watch",
            f"udpin:127.0.0.1:{b}",
            "--idle-exit",
            "6",
            "--json",
            str(events),
            "--record",
            str(rec),
            "--quiet",
        ],
        cwd=ROOT,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 90
        # MAVProxy and the watcher take several seconds to start (more on a busy machine): the
        # sender starts once both listen, so that the watcher hears the whole session. Joined
        # mid-session, the recording starts later, and where it starts moves the offline
        # analysis's own frames and filter edges: the sample's two episodes, 3.4 s apart
        # against the 3 s merge gap, are then one episode offline for some starts (frames
        # 1800-2300 of the sample), where the live windows, which saw the gap, warned twice.
        while time.monotonic() < deadline:
            probe = subprocess.run(["ss", "-lun"], capture_output=True, text=True).stdout
            if f"127.0.0.1:{a} " in probe and f"127.0.0.1:{b} " in probe:
                break
            time.sleep(0.5)
        else:
            pytest.skip("MAVProxy or the watcher did not open its port within 90 s")
        time.sleep(1.0)
        sender = subprocess.run(
            [sys.executable, "-c", _PLAYER, str(SAMPLE), str(a), "2"],
            capture_output=True,
            text=True,
            timeout=200,
        )
        assert sender.returncode == 0, sender.stderr
        watch.wait(timeout=60)
    finally:
        for proc in (watch, proxy):
            if proc.poll() is None:
                proc.terminate()
                proc.wait(timeout=20)
    lines = [json.loads(x) for x in events.read_text().splitlines()]
    summary = lines[-1]
    assert summary["event"] == "summary"
    assert summary["frames"]["frames"] > 0.8 * len(list(tlog_entries(SAMPLE)))
    sent = [frame for _, frame in tlog_entries(SAMPLE)]
    assert next(iter(tlog_entries(rec)))[1] in sent[:100]  # heard from the session's first second
    assert summary["frames"]["bad_checksum"] == 0
    assert "255" in summary["other_systems"]  # MAVProxy's own ground-station heartbeat
    offline = detect_in_record(read_log(rec)).episodes
    live = summary["episodes"]
    assert len(live) == len(offline) >= 1
    for ep, off in zip(live, offline, strict=True):
        assert ep["start_s"] == pytest.approx(off.start_s, abs=0.5)
        assert ep["end_s"] == pytest.approx(off.end_s, abs=0.5)
