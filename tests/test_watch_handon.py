"""The live watcher's hold and hand-on (pio_inspect/watch/live.py) on sessions whose arrangement
is known by construction, against the offline analysis of the same frames.

- **The hand-on** (``LiveDetector._split_off``): a fast PIO that slows into the band's low
  channel is held for the slow pass; when the oscillation there is a second offline episode, the
  held episode's live view covers it too, and at the end measurement it becomes an episode of
  its own. Without it, the second offline episode has no live episode.
- **A weak half-cycle at the window's edge** (``LiveDetector._slowing_run``): the newest
  half-cycle of the main window's low channel reads about half its amplitude while it is at the
  window's edge; judged there, one such reading ended the slowing run for one analysis, and the
  hold with it, so that one offline episode became two live ones.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from deadline_helpers import deadline
from test_watch_live import _kind, _replay, _shaped_history

from parsers import read_log
from parsers.writers import FlightHistory
from parsers.writers.tlog import write_tlog
from pio_inspect.detect import Episode, detect_in_record
from pio_inspect.watch import LiveConfig, WatchEvent
from pio_inspect.watch.live import LiveDetector

TEST_TIMEOUT_S = 300
CFG = LiveConfig()
LOW_EDGE_RAD_S = CFG.detect.band_rad_s[0]
#: The longest an episode is held for the slow pass after its end (docs/watch.md: about 43 s).
HOLD_BOUND_S = CFG.close_delay_s(LOW_EDGE_RAD_S)


@pytest.fixture(autouse=True)
def _time_limit() -> Iterator[None]:
    with deadline(TEST_TIMEOUT_S):
        yield


def _offline(path: Path, history: FlightHistory) -> tuple[Episode, ...]:
    write_tlog(path, history, rc_every=1)
    return detect_in_record(read_log(path)).episodes


def _live(events: list[WatchEvent]) -> list[dict[str, float]]:
    return events[-1].data["episodes"]  # type: ignore[return-value]


# ----------------------------------------------------------------------------- the hand-on
def _two_pios() -> FlightHistory:
    """A 4 deg PIO at 1.8 rad/s from 40 s (the stick leading the attitude by 120 deg) slows to
    0.7 rad/s over 48-54 s; from 55 s to 62 s the attitude follows the stick (a lag of 20 deg, no
    PIO rule passes it) at 2.5 deg; from 64 s the lag is 120 deg again and the slow oscillation
    grows to 5 deg over 64-70 s and goes on to 130 s: two PIOs, the second slow, joined by an
    oscillation strong enough to hold the first for the slow pass."""
    return _shaped_history(
        freq_rad_s=((48.0, 1.8), (49.5, 1.6), (51.0, 1.2), (52.5, 0.8), (54.0, 0.7)),
        amplitude_deg=(
            (40.0, 0.0),
            (46.0, 4.0),
            (54.0, 4.0),
            (56.0, 2.5),
            (64.0, 2.5),
            (70.0, 5.0),
            (130.0, 5.0),
            (130.02, 0.0),
        ),
        lag_deg=((53.0, 120.0), (55.0, 20.0), (62.0, 20.0), (64.0, 120.0)),
        end_s=170.0,
    )


@pytest.fixture(scope="module")
def two_pios(tmp_path_factory: pytest.TempPathFactory) -> tuple[tuple[Episode, ...], list[WatchEvent]]:
    path = tmp_path_factory.mktemp("handon") / "two.tlog"
    offline = _offline(path, _two_pios())
    return offline, _replay(path)


def test_the_second_pio_is_handed_on_as_an_episode_of_its_own(
    two_pios: tuple[tuple[Episode, ...], list[WatchEvent]],
) -> None:
    """Offline: two episodes, the fast one and the slow one more than the merge gap after it.
    Live: the fast one's episode is held while the oscillation slows and goes on; the main
    window's view of the slow PIO lies inside the hold's reach, so it is that episode's; the end
    measurement finds both offline episodes in what it covered and hands the second on. The
    live list equals the offline one: the same count, each live episode starting no earlier
    than its offline one (to a sample of the data kept) and ending where it ends, each onset
    after its offline start. The handed-on onset comes at the covering episode's end, within
    the hold's bound of the second episode's end (docs/watch.md, "Decisions"); until then the
    covering episode's ``pio_update``s report the slow PIO (its frequency) within three of its
    cycles of its offline start, so the warning never lapses."""
    offline, events = two_pios
    assert len(offline) == 2
    fast, slow = offline
    assert fast.frequency_rad_s > 1.0 > slow.frequency_rad_s
    assert slow.start_s > fast.end_s + CFG.detect.merge_gap_s
    live = _live(events)
    assert len(live) == len(offline)
    onsets = _kind(events, "pio_onset")
    assert len(onsets) == 2
    assert events[-1].data["retracted_warnings"] == []
    for ep, off, onset in zip(live, offline, onsets, strict=True):
        assert ep["start_s"] >= off.start_s - 0.03
        assert abs(ep["start_s"] - off.start_s) <= 0.5
        assert abs(ep["end_s"] - off.end_s) <= 0.5
        assert onset.data["episode"] == ep["episode"]
        assert onset.detected_at_s > off.start_s
    # the first onset: the early rule's, within about one and a half of its cycles
    assert onsets[0].detected_at_s - fast.start_s <= 2.0 * 2 * math.pi / fast.frequency_rad_s
    # the hand-on: when the covering episode ends, within the hold's bound of the second's end
    (first_end,) = [e for e in _kind(events, "pio_end") if e.data["episode"] == 1]
    assert onsets[1].detected_at_s == first_end.detected_at_s
    assert slow.end_s < onsets[1].detected_at_s <= slow.end_s + HOLD_BOUND_S + CFG.hop_s
    # meanwhile the covering episode reports the slow PIO, within three of its cycles
    slow_updates = [
        e
        for e in _kind(events, "pio_update")
        if e.data["episode"] == 1 and float(e.data["frequency_rad_s"]) < 1.0  # type: ignore[arg-type]
    ]
    assert slow_updates
    first_seen = slow_updates[0].detected_at_s
    assert slow.start_s < first_seen <= slow.start_s + 3 * 2 * math.pi / slow.frequency_rad_s


def test_without_the_hand_on_the_second_pio_is_lost(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The same session with ``_split_off`` disabled: one live episode where offline has two
    (the test above tests the hand-on)."""
    path = tmp_path / "two.tlog"
    offline = _offline(path, _two_pios())
    monkeypatch.setattr(LiveDetector, "_split_off", lambda self, now, tr, later: [])
    live = _live(_replay(path))
    assert len(offline) == 2
    assert len(live) == 1


# ----------------------------------------------------------------------------- the weak edge
def _slow_pio_with_a_faster_onset() -> FlightHistory:
    """A 3 deg PIO at 1.8 rad/s from 40 s (the stick leading the attitude by 120 deg) slows to
    0.6 rad/s over 44-60 s and dips to 1.6 deg (60-90 s), then grows to 4 deg over 90-96 s and
    goes on to 130 s: one oscillation, which the offline analysis calls one low-channel episode
    (it replaces the faster onset)."""
    return _shaped_history(
        freq_rad_s=((44.0, 1.8), (48.0, 1.6), (52.0, 1.25), (56.0, 0.9), (60.0, 0.6)),
        amplitude_deg=(
            (40.0, 0.0),
            (48.0, 3.0),
            (56.0, 3.0),
            (60.0, 1.6),
            (90.0, 1.6),
            (96.0, 4.0),
            (130.0, 4.0),
            (130.02, 0.0),
        ),
        end_s=170.0,
    )


def test_the_newest_half_cycle_reads_weak_at_the_windows_edge(tmp_path: Path) -> None:
    """The arrangement below tests what it says: in the main window ending at 85 s, the low
    channel's newest half-cycle (ended under a second before) fails the slow pass's gate (half
    the half-cycle detector's attitude threshold, 0.75 deg), while the same half-cycle, read
    from a window ending one of its lengths later, and the three before it pass (1.6 deg
    oscillation)."""
    path = tmp_path / "weak.tlog"
    write_tlog(path, _slow_pio_with_a_faster_onset(), rc_every=1)
    record = read_log(path)
    gate_rad = 0.5 * CFG.detect.rover.response_amplitude_min_rad

    def low_half_cycles(now_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        result = detect_in_record(record, start_s=now_s - CFG.window_s, end_s=now_s, stick_sign=1.0)
        assert result.low_features is not None
        hc = result.low_features.half_cycles
        return hc.start_s, hc.end_s, hc.response_amplitude_rad

    start, end, amp = low_half_cycles(85.0)
    newest = int(np.argmax(end))
    assert 85.0 - end[newest] < end[newest] - start[newest]  # at the window's edge
    assert amp[newest] < gate_rad
    assert np.all(amp[newest - 3 : newest] >= gate_rad)
    later = 85.0 + (end[newest] - start[newest])
    s2, e2, a2 = low_half_cycles(later)
    same = int(np.argmin(np.abs(s2 - start[newest])))
    assert abs(e2[same] - end[newest]) < 1.0
    assert a2[same] >= gate_rad


def test_one_weak_half_cycle_at_the_edge_does_not_end_the_hold(tmp_path: Path) -> None:
    """One offline episode (the slow PIO, 0.6 rad/s); live, the faster onset's episode is held
    while the oscillation slows, and the slow pass takes it over: one live episode, one onset
    (the faster onset's, within a cycle of the slow oscillation of the offline start), starting
    no earlier than offline, ending where it ends. Before the newest half-cycle at the window's
    edge was set aside, the hold ended at 85.5 s (29 s after the episode's end, inside the
    hold's 43 s bound) and the slow PIO was a second live episode, its continuation."""
    path = tmp_path / "weak.tlog"
    offline = _offline(path, _slow_pio_with_a_faster_onset())
    assert len(offline) == 1
    (off,) = offline
    assert 0.5 < off.frequency_rad_s < 0.7
    events = _replay(path)
    live = _live(events)
    assert len(live) == 1
    (ep,) = live
    assert events[-1].data["retracted_warnings"] == []
    assert ep["start_s"] >= off.start_s - 0.03
    assert abs(ep["end_s"] - off.end_s) <= 0.5
    (onset,) = _kind(events, "pio_onset")
    assert off.start_s < onset.detected_at_s < off.start_s + 2 * math.pi / off.frequency_rad_s


def test_judged_at_the_edge_the_weak_half_cycle_splits_the_episode(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The same session with the newest half-cycle judged at the window's edge (as before):
    two live episodes where offline has one (the test above tests the fix)."""
    path = tmp_path / "weak.tlog"
    offline = _offline(path, _slow_pio_with_a_faster_onset())
    monkeypatch.setattr(LiveDetector, "_at_edge", staticmethod(lambda now, low, i: False))
    live = _live(_replay(path))
    assert len(offline) == 1
    assert len(live) == 2
