"""An episode's evolution: amplitude and frequency at the same moment (its peak), its onset, its track."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from parsers import read_log
from pio_inspect.analysis import AnalyseOptions, analyse_record
from pio_inspect.detect.episodes import TRACK_POINTS, episode_track

SAMPLE = Path(__file__).resolve().parents[1] / "sample_logs" / "pio_flight.csv"


def test_track_of_known_half_cycles() -> None:
    """Cycles whose frequency falls from 3 to 2 rad/s while the amplitude grows (Category II)."""
    w = np.linspace(3.0, 2.0, 10)  # one frequency per cycle
    edges = np.concatenate(([0.0], np.cumsum(2 * np.pi / w)))
    hs, he, amp = [], [], []
    for k in range(10):
        mid = 0.5 * (edges[k] + edges[k + 1])
        hs += [edges[k], mid]
        he += [mid, edges[k + 1]]
        amp += [math.radians(1.0 + k)] * 2
    track = episode_track(np.array(hs), np.array(he), np.array(amp), 0.0, float(edges[-1]))
    assert len(track) == 10
    assert [p[2] for p in track] == pytest.approx(w.tolist(), rel=1e-9)
    assert [p[1] for p in track] == pytest.approx([1.0 + k for k in range(10)], rel=1e-9)
    assert [p[0] for p in track] == pytest.approx((0.5 * (edges[:-1] + edges[1:])).tolist())


def test_track_is_short() -> None:
    n = 40
    hs = np.arange(2 * n) * 0.5
    track = episode_track(hs, hs + 0.5, np.full(2 * n, 0.1), 0.0, float(n))
    assert len(track) == TRACK_POINTS
    assert all(p[2] == pytest.approx(2 * np.pi) for p in track)  # 1 s cycles, grouped


@pytest.fixture(scope="module")
def sample_result():  # type: ignore[no-untyped-def]
    rec = read_log(SAMPLE)
    return rec, analyse_record(rec, AnalyseOptions(whatif=False))


def test_peak_amplitude_and_frequency_belong_to_one_moment(sample_result) -> None:  # type: ignore[no-untyped-def]
    """At the episode's peak, the raw pitch (measured here independently) oscillates at the
    reported frequency and amplitude; the onset frequency is another one."""
    rec, result = sample_result
    ep = max(result.episodes, key=lambda e: e.amplitude_deg)
    assert len(ep.track) >= 2
    k = int(np.argmax([a for _, a, _ in ep.track]))
    t_peak = ep.track[k][0]
    assert ep.amplitude_deg == pytest.approx(ep.track[k][1])
    assert ep.onset_frequency_rad_s == pytest.approx(ep.track[0][2])
    assert ep.to_dict()["track"][k]["time_s"] == pytest.approx(t_peak, abs=0.01)
    pitch = rec.signals["pitch"]
    dt = float(np.median(np.diff(pitch.time_s)))
    sos = signal.butter(2, [1.0, 6.0], btype="bandpass", fs=2 * np.pi / dt, output="sos")
    x = signal.sosfiltfilt(sos, pitch.values)
    period = 2 * np.pi / ep.frequency_rad_s
    sel = np.abs(pitch.time_s - t_peak) <= period
    xs, ts = x[sel], pitch.time_s[sel]
    up = np.flatnonzero((xs[:-1] < 0) & (xs[1:] >= 0))
    local_w = 2 * np.pi / float(np.mean(np.diff(ts[up])))
    local_amp = math.degrees(0.5 * float(np.ptp(xs)))
    assert local_w == pytest.approx(ep.frequency_rad_s, rel=0.15)
    assert local_amp == pytest.approx(ep.amplitude_deg, rel=0.35)
    if abs(ep.onset_frequency_rad_s / ep.frequency_rad_s - 1.0) > 0.05:
        assert abs(local_w - ep.frequency_rad_s) < abs(local_w - ep.onset_frequency_rad_s)
