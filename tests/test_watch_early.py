"""The live watcher's early warning (pio_inspect/watch/early.py) against signals whose onset is
known by construction.

An attitude oscillation 180 deg behind the stick is switched on at a known time from calm; the
early rule must warn after it (never before two closed half-cycles and the peak of the third
have been seen, 1.25 cycles) and within 1.75 cycles of it (that floor, one 0.5 s hop, and the
zero-phase filter's lag at the window's newest edge). The same oscillation in phase with the
stick (a tracking response, not a PIO) must not be warned of, and a stationary oscillation is no
onset for the novelty condition.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from deadline_helpers import deadline

from parsers import LogRecord, read_log
from parsers.writers import FlightHistory
from parsers.writers.tlog import write_tlog
from pio_inspect.detect import DetectConfig, Features, detect_in_record
from pio_inspect.watch import EarlyRule, LiveConfig, ReplayLink, WatchEvent, WatchOptions, WatchSession
from pio_inspect.watch.early import early_episodes, early_runs, with_open_half_cycle

ONSET_S = 40.0
W_RAD_S = 2.5
CYCLE_S = 2 * math.pi / W_RAD_S
TEST_TIMEOUT_S = 300


@pytest.fixture(autouse=True)
def _time_limit() -> Iterator[None]:
    with deadline(TEST_TIMEOUT_S):
        yield


def _history(lag_deg: float, onset_s: float = ONSET_S, amplitude_deg: float = 4.0) -> FlightHistory:
    """Calm (noise) until ``onset_s``, then a sinusoid of constant amplitude: the stick at 25% of
    travel, the attitude ``lag_deg`` behind it. A slow 0.3 rad/s tracking motion (the attitude
    rising with the stick) tells the stick's sense."""
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 90.0, 0.02)
    on = t >= onset_s
    phase = W_RAD_S * (t - onset_s)
    slow = 0.1 * np.sin(0.3 * t)
    stick = slow + 0.01 * rng.standard_normal(t.size) + np.where(on, 0.25 * np.sin(phase), 0.0)
    pitch = (
        np.radians(2.0) * -np.cos(0.3 * t)
        + np.radians(0.1) * rng.standard_normal(t.size)
        + np.where(on, np.radians(amplitude_deg) * np.sin(phase - math.radians(lag_deg)), 0.0)
    )
    return FlightHistory(t, {"pitch": pitch, "stick_pitch": stick})


_ONSETS: dict[tuple[Path, EarlyRule], list[WatchEvent]] = {}


def _onsets(path: Path, rule: EarlyRule) -> list[WatchEvent]:
    """The onsets of a replay of ``path`` with ``rule`` (each replay made once per module)."""
    if (path, rule) not in _ONSETS:
        _ONSETS[(path, rule)] = _replay_onsets(path, rule)
    return _ONSETS[(path, rule)]


def _replay_onsets(path: Path, rule: EarlyRule) -> list[WatchEvent]:
    link = ReplayLink(path, speed=0)
    events: list[WatchEvent] = []
    WatchSession(link, WatchOptions(live=LiveConfig(early=rule)), on_event=events.append).run()
    link.close()
    return [e for e in events if e.event == "pio_onset"]


@pytest.fixture(scope="module")
def pio_tlog(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("early") / "onset.tlog"
    write_tlog(path, _history(180.0), rc_every=1)
    return path


def test_the_onset_is_warned_within_one_and_three_quarter_cycles(pio_tlog: Path) -> None:
    """The default rule (the open half-cycle counted at its peak) warns between its floor (1.25
    cycles after the onset) and 1.75 cycles after it, of the oscillation that started there."""
    assert EarlyRule().at_peak
    (onset,) = _onsets(pio_tlog, EarlyRule())
    cycles = (onset.detected_at_s - ONSET_S) / CYCLE_S
    assert 1.25 <= cycles <= 1.75, cycles
    assert onset.data["rule"] == "early"
    assert abs(float(onset.data["start_s"]) - ONSET_S) < 0.5  # type: ignore[arg-type]
    assert abs(float(onset.data["frequency_rad_s"]) - W_RAD_S) < 0.3 * W_RAD_S  # type: ignore[arg-type]


def test_counting_the_open_half_cycle_at_its_peak_warns_sooner(pio_tlog: Path) -> None:
    """The same rule waiting for the third half-cycle's closing zero crossing warns later (at
    least 1.5 cycles after the onset: three half-cycles), and the offline rules alone later still."""
    at_peak = _onsets(pio_tlog, EarlyRule())[0].detected_at_s
    closed = _onsets(pio_tlog, replace(EarlyRule(), at_peak=False))
    assert closed[0].detected_at_s >= ONSET_S + 1.5 * CYCLE_S
    assert at_peak < closed[0].detected_at_s
    offline = _onsets(pio_tlog, EarlyRule(half_cycles=0))
    assert offline[0].detected_at_s > closed[0].detected_at_s
    assert offline[0].data["rule"] == "offline"


def test_no_warning_on_a_tracking_oscillation_of_the_same_size(tmp_path: Path) -> None:
    """The same oscillation with the attitude in phase with the stick (tracking, not a PIO):
    neither the early rule nor the offline rules warn."""
    path = tmp_path / "tracking.tlog"
    write_tlog(path, _history(0.0), rc_every=1)
    assert _onsets(path, EarlyRule()) == []
    assert detect_in_record(read_log(path)).episodes == ()


def _record(history: FlightHistory, tmp_path: Path) -> LogRecord:
    path = tmp_path / "f.tlog"
    write_tlog(path, history, rc_every=1)
    return read_log(path)


def _features(record: LogRecord, now_s: float) -> Features:
    result = detect_in_record(record, start_s=now_s - 30.0, end_s=now_s, stick_sign=1.0)
    assert result.features is not None
    return result.features


def test_the_open_half_cycle_is_counted_only_once_it_has_peaked(tmp_path: Path) -> None:
    """A stationary oscillation seen up to each 0.1 s over two half-cycles: less than half a
    half-cycle after the window's last stick zero crossing, or while the band-passed stick still
    rises, nothing is appended; otherwise one half-cycle from that crossing, of the previous one's length, with
    the stick's peak behind the newest sample, its attitude amplitude at most 30% above the true
    4 deg and, from 0.85 of the half-cycle on, at least 0.8 of the previous half-cycle's, its lag
    near 180 deg. Both cases occur."""
    cfg = DetectConfig()
    half = math.pi / W_RAD_S
    record = _record(_history(180.0, onset_s=0.0), tmp_path)
    seen = {"appended": 0, "not yet": 0}
    for now in np.arange(40 * half, 42 * half, 0.1):
        features = _features(record, float(now))
        grown = with_open_half_cycle(features, cfg)
        last = float(features.half_cycles.end_s[-1])
        prev = float(features.half_cycles.end_s[-1] - features.half_cycles.start_s[-1])
        x = np.abs(features.stick_bp[features.time_s > last])
        if grown is features:
            # not yet: too soon after the crossing, or the stick still rising at the newest sample
            assert now - last < 0.5 * prev or int(np.argmax(x)) == x.size - 1
            seen["not yet"] += 1
            continue
        assert int(np.argmax(x)) < x.size - 1  # peaked
        assert now - last >= 0.5 * prev
        assert grown.half_cycles.count == features.half_cycles.count + 1
        hc = grown.half_cycles
        assert float(hc.start_s[-1]) == last
        assert float(hc.end_s[-1] - hc.start_s[-1]) == pytest.approx(prev)
        # the zero-phase filter's newest edge shrinks it just after the peak (measured: 1.9 deg
        # at 0.54 of the half-cycle); it is never above the oscillation's size by more than the
        # closed half-cycles' reading (4.2-4.9 deg), and is that reading by 0.85 of the half-cycle
        amp = float(hc.response_amplitude_rad[-1])
        assert 0.0 < amp <= math.radians(4.0) * 1.3
        if now - last >= 0.85 * prev:
            assert amp >= 0.8 * float(hc.response_amplitude_rad[-2])
        assert abs(float(hc.lag_deg[-1]) - 180.0) < 30.0
        seen["appended"] += 1
    assert seen["appended"], seen
    assert seen["not yet"], seen


def test_novelty_sets_a_stationary_oscillation_aside_and_keeps_an_onset(tmp_path: Path) -> None:
    """With the novelty condition, an oscillation that has gone on for the whole window (its
    baseline as large as itself) is no onset in any window in which the rule without it finds a
    run, and the same oscillation just switched on is one in some window of its third cycle."""
    cfg = DetectConfig()
    plain = EarlyRule(growth_min=0.5, amplitude_factor=1.0)
    novel = replace(plain, novelty_factor=2.0)
    steady = _record(_history(180.0, onset_s=0.0), tmp_path)
    found = 0
    for now in np.arange(60.0, 60.0 + CYCLE_S, 0.25):
        features = _features(steady, float(now))
        if early_episodes(features, cfg, plain, float(now)):
            found += 1
            assert early_episodes(features, cfg, novel, float(now)) == ()
    assert found  # a run is there, and only the novelty condition sets it aside
    (tmp_path / "fresh").mkdir()
    fresh = _record(_history(180.0), tmp_path / "fresh")
    times = np.arange(ONSET_S + 1.25 * CYCLE_S, ONSET_S + 2.25 * CYCLE_S, 0.25)
    assert any(early_episodes(_features(fresh, float(t)), cfg, novel, float(t)) for t in times)


def test_the_open_half_cycle_does_not_veto_a_steady_oscillation(tmp_path: Path) -> None:
    """A stationary oscillation, seen in windows over two half-cycles: where the open half-cycle
    is appended it reads low at the window's edge (the zero-phase filter), and on its own reading
    the growth condition sets the run aside in some of those windows; read at least as the
    closed half-cycle before it (the default), the run is found in every one of them."""
    cfg = DetectConfig()
    half = math.pi / W_RAD_S
    rule = EarlyRule(growth_min=0.8, amplitude_factor=1.0, stick_growth_min=0.0)
    own = replace(rule, open_at_least_previous=False)
    assert rule.open_at_least_previous
    record = _record(_history(180.0, onset_s=0.0), tmp_path)
    appended = vetoed = 0
    for now in np.arange(40 * half, 42 * half, 0.1):
        features = _features(record, float(now))
        if with_open_half_cycle(features, cfg) is features:
            continue
        appended += 1
        assert early_episodes(features, cfg, rule, float(now))
        vetoed += not early_episodes(features, cfg, own, float(now))
    assert appended
    assert vetoed


def _fading_stick(onset_s: float = ONSET_S) -> FlightHistory:
    """From ``onset_s`` an attitude oscillation of a constant 5 deg, 180 deg behind a stick
    whose oscillation fades by a factor 0.6 every half-cycle (the pilot damping it out)."""
    history = _history(180.0, onset_s=onset_s, amplitude_deg=5.0)
    t = history.time_s
    on = t >= onset_s
    decay = np.exp(math.log(0.6) * np.maximum(t - onset_s, 0.0) / (math.pi / W_RAD_S))
    wave = 0.25 * np.sin(W_RAD_S * (t - onset_s))
    stick = history.signals["stick_pitch"] - np.where(on, wave, 0.0) + np.where(on, wave * decay, 0.0)
    return FlightHistory(t, {"pitch": history.signals["pitch"], "stick_pitch": stick})


def test_a_stick_that_fades_is_no_onset(tmp_path: Path) -> None:
    """Pilot-vehicle coupling: the same 5 deg attitude oscillation, with a stick whose own
    oscillation fades from the onset on, is no early onset in any window of its second and
    third cycles with the default stick-growth condition, and is one in some window without it."""
    cfg = DetectConfig()
    record = _record(_fading_stick(), tmp_path)
    rule = EarlyRule()
    assert rule.stick_growth_min == 1.0
    loose = replace(rule, stick_growth_min=0.0)
    times = np.arange(ONSET_S + 1.0 * CYCLE_S, ONSET_S + 3.0 * CYCLE_S, 0.1)
    found = 0
    for now in times:
        features = _features(record, float(now))
        assert early_episodes(features, cfg, rule, float(now)) == ()
        found += bool(early_episodes(features, cfg, loose, float(now)))
    assert found


def test_the_rule_checks_its_settings() -> None:
    with pytest.raises(ValueError, match="stick_growth_min"):
        EarlyRule(stick_growth_min=-1.0)
    with pytest.raises(ValueError, match="novelty_factor"):
        EarlyRule(novelty_factor=-1.0)
    with pytest.raises(ValueError, match="baseline_s"):
        EarlyRule(baseline_s=0.0)


@pytest.fixture(scope="module")
def small_pio_tlog(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The onset of a steady 3.5 deg PIO: above twice the detector's 1.5 deg half-cycle
    threshold, below the three times a three-half-cycle run needs."""
    path = tmp_path_factory.mktemp("early") / "small.tlog"
    write_tlog(path, _history(180.0, amplitude_deg=3.5), rc_every=1)
    return path


def test_a_longer_run_warns_a_smaller_oscillation(small_pio_tlog: Path) -> None:
    """With ``amplitude_factor_step`` 0.5, a run of four half-cycles needs x2.5 and one of five
    x2: the 3.5 deg PIO is warned by the early rule between four half-cycles, the fourth at its
    peak (1.75 cycles), and 2.5 cycles after its onset; without the step only the offline rules
    warn of it, three cycles or more after it."""
    assert EarlyRule().amplitude_factor_step == 0.0  # off by default
    rule = EarlyRule(amplitude_factor_step=0.5)
    assert rule.amplitude_factor_for(3) == 3.0
    assert rule.amplitude_factor_for(4) == 2.5
    assert rule.amplitude_factor_for(5) == 2.0
    assert rule.amplitude_factor_for(12) == 1.0  # never below the detector's own threshold
    (onset,) = _onsets(small_pio_tlog, rule)
    cycles = (onset.detected_at_s - ONSET_S) / CYCLE_S
    assert 1.75 <= cycles <= 2.5, cycles
    assert onset.data["rule"] == "early"
    assert abs(float(onset.data["start_s"]) - ONSET_S) < 0.5  # type: ignore[arg-type]
    (plain,) = _onsets(small_pio_tlog, replace(rule, amplitude_factor_step=0.0))
    assert plain.data["rule"] == "offline"
    assert plain.detected_at_s >= ONSET_S + 3.0 * CYCLE_S


def test_the_tuned_candidate_warns_a_smaller_pio_sooner(small_pio_tlog: Path) -> None:
    """The rule the tuning set chose (x3 lowered by 0.25 per further qualifying half-cycle, one
    weak half-cycle bridged; not the default: it warned a calm held-out session) warns the
    3.5 deg PIO early, within 2.5 cycles of its onset (measured: 2.19), where the default (no
    step, no weak half-cycle) leaves it to the offline rules, three cycles or more after it."""
    candidate = EarlyRule(amplitude_factor_step=0.25, weak_half_cycles=1)
    (onset,) = _onsets(small_pio_tlog, candidate)
    assert onset.data["rule"] == "early"
    assert 1.75 <= (onset.detected_at_s - ONSET_S) / CYCLE_S <= 2.5
    (late,) = _onsets(small_pio_tlog, EarlyRule())
    assert late.data["rule"] == "offline"
    assert late.detected_at_s >= ONSET_S + 3.0 * CYCLE_S


def _dipped(dip_half_cycle: int, amplitude_deg: float = 6.0) -> FlightHistory:
    """The 180 deg PIO of ``amplitude_deg`` from the onset, with the attitude's oscillation all
    but gone (10% of it) during its half-cycle number ``dip_half_cycle`` (0 the first)."""
    history = _history(180.0, amplitude_deg=amplitude_deg)
    t = history.time_s
    half = math.pi / W_RAD_S
    dip = (t >= ONSET_S + dip_half_cycle * half) & (t < ONSET_S + (dip_half_cycle + 1) * half)
    wave = np.radians(amplitude_deg) * np.sin(W_RAD_S * (t - ONSET_S) - math.pi)
    pitch = history.signals["pitch"] - np.where(dip, 0.9 * wave, 0.0)
    return FlightHistory(t, {"pitch": pitch, "stick_pitch": history.signals["stick_pitch"]})


def test_a_weak_half_cycle_is_bridged_when_allowed(tmp_path: Path) -> None:
    """The PIO whose third half-cycle fails the half-cycle tests: in the windows after it, up
    to its fifth half-cycle closing, no run of three qualifying half-cycles goes past it, so the
    rule without tolerance finds no current run in some of them; with ``weak_half_cycles`` 1 a
    run from the onset through the weak half-cycle is found in each of those (4 of its 5
    qualifying), and never one holding two weak half-cycles."""
    cfg = DetectConfig()
    half = math.pi / W_RAD_S
    record = _record(_dipped(2), tmp_path)
    strict = EarlyRule()
    assert strict.weak_half_cycles == 0  # the default
    tolerant = replace(strict, weak_half_cycles=1)
    bridged = broken = 0
    for now in np.arange(ONSET_S + 4.5 * half, ONSET_S + 5.0 * half, 0.1):
        features = _features(record, float(now))
        grown = with_open_half_cycle(features, cfg)
        closed = features.half_cycles.count
        runs = early_runs(grown, cfg, tolerant, closed, float(now))
        assert all(run.weak <= 1 for run in runs)
        weak = [run for run in runs if run.weak == 1]
        if weak:
            bridged += 1
            assert abs(weak[0].detection.start_s - ONSET_S) < 0.3
            assert weak[0].detection.end_s > ONSET_S + 4.0 * half
            assert int(np.count_nonzero(weak[0].qualifying)) >= 4
        broken += not early_episodes(features, cfg, strict, float(now))
        assert early_episodes(features, cfg, tolerant, float(now)) or not weak
    assert bridged
    assert broken


def test_the_new_settings_are_checked() -> None:
    with pytest.raises(ValueError, match="amplitude_factor_step"):
        EarlyRule(amplitude_factor_step=-0.5)
    with pytest.raises(ValueError, match="weak_half_cycles"):
        EarlyRule(weak_half_cycles=-1)
