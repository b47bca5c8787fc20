"""The two detectors and the episode builder on synthetic signals whose truth is known by design."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pio_inspect.detect import (
    DetectConfig,
    Detection,
    SampledSignal,
    build_episodes,
    compute_features,
    detect,
    merge_episodes,
)
from pio_inspect.detect.features import Features

FS = 50.0
DEG = math.pi / 180


def _session(
    w: float = 2.6,
    stick_deg: float = 4.0,
    gain: float = 1.5,
    lag_deg: float = 175.0,
    onset_s: float = 30.0,
    duration_s: float = 80.0,
    seed: int = 1,
) -> tuple[SampledSignal, SampledSignal]:
    """Calm tracking noise, then from ``onset_s`` a sinusoidal oscillation with a known lag."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration_s, 1.0 / FS)
    on = np.clip((t - onset_s) / 2.0, 0.0, 1.0)  # 2 s ramp in
    noise = np.convolve(rng.normal(0, 1, t.size), np.ones(25) / 25, mode="same") * 0.3 * DEG
    stick = stick_deg * DEG * on * np.sin(w * t) + noise
    resp = gain * stick_deg * DEG * on * np.sin(w * t - lag_deg * DEG) + 0.5 * noise
    return SampledSignal(t, stick), SampledSignal(t, resp)


@pytest.mark.parametrize("detector", ["rover", "scalogram"])
def test_each_detector_finds_a_sustained_antiphase_oscillation(detector: str) -> None:
    stick, resp = _session()
    r = detect(stick, resp, detectors=(detector,))
    assert r.supported
    assert len(r.episodes) == 1
    e = r.episodes[0]
    assert e.detectors == (detector,)
    assert 28.0 <= e.start_s <= 36.0  # onset at 30 s; the scalogram window adds latency
    assert e.end_s >= 75.0
    assert e.frequency_rad_s == pytest.approx(2.6, rel=0.03)
    assert e.phase_deg == pytest.approx(-175.0, abs=5.0)


@pytest.mark.parametrize("detector", ["rover", "scalogram"])
@pytest.mark.parametrize(
    ("change", "why"),
    [
        ({"lag_deg": 10.0}, "response in phase with the stick"),
        ({"stick_deg": 0.15, "gain": 15.0}, "stick too small"),
        ({"gain": 0.15}, "response too small"),
        ({"w": 20.0}, "outside the PIO band"),
    ],
)
def test_each_rule_on_its_own_rejects(detector: str, change: dict[str, float], why: str) -> None:
    stick, resp = _session(**change)  # type: ignore[arg-type]
    r = detect(stick, resp, detectors=(detector,))
    assert r.episodes == (), why


def test_a_broadband_multisine_task_is_not_a_pio() -> None:
    # aggressive tracking of a 6-sine target: large, lagging, in band, but not one oscillation
    t = np.arange(0.0, 90.0, 1.0 / FS)
    freqs = np.array([1.1, 1.7, 2.6, 3.5, 4.9, 6.8])
    phases = np.array([0.3, 2.1, 4.0, 1.2, 5.5, 2.9])
    stick = sum(1.5 * DEG * np.sin(f * t + p) for f, p in zip(freqs, phases, strict=True))
    resp = sum(2.0 * DEG * np.sin(f * t + p - math.pi) for f, p in zip(freqs, phases, strict=True))
    r = detect(SampledSignal(t, stick), SampledSignal(t, resp), detectors=("scalogram",))
    assert r.episodes == ()
    r = detect(SampledSignal(t, stick), SampledSignal(t, resp), detectors=("rover",))
    assert r.episodes == ()


def test_category_follows_the_saturation_flags() -> None:
    stick, resp = _session()
    t = stick.time_s
    sat_all = t > 30.0
    r = detect(stick, resp, saturated_time_s=t, saturated=sat_all)
    assert r.episodes[0].category == "II"
    assert r.episodes[0].rate_saturated_fraction > 0.9
    r = detect(stick, resp, saturated_time_s=t, saturated=np.zeros(t.size, dtype=bool))
    assert r.episodes[0].category == "I"
    assert r.episodes[0].rate_saturated_fraction == 0.0
    r = detect(stick, resp)
    assert r.episodes[0].category is None
    assert math.isnan(r.episodes[0].rate_saturated_fraction)


def test_severity_and_amplitude_follow_the_attitude() -> None:
    cfg = DetectConfig()
    for gain, expected in ((0.6, "mild"), (1.5, "moderate"), (3.0, "severe")):
        stick, resp = _session(gain=gain)
        e = detect(stick, resp, cfg).episodes[0]
        # attitude amplitude 4 deg * gain, seen through the band-pass's gain at 2.6 rad/s (~1)
        assert e.amplitude_deg == pytest.approx(4.0 * gain, rel=0.08)
        assert e.severity == expected


def test_unsupported_result_says_why() -> None:
    t = np.arange(0.0, 100.0, 1.0)
    r = detect(SampledSignal(t, np.sin(t)), SampledSignal(t, np.sin(t)))
    assert not r.supported
    assert "Nyquist" in r.reason
    assert r.to_dict()["episodes"] == []


def test_unknown_detector_name_is_refused() -> None:
    stick, resp = _session()
    with pytest.raises(ValueError, match="unknown detectors"):
        detect(stick, resp, detectors=("nope",))


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(0.0, 70.0), st.floats(0.1, 15.0), st.sampled_from(["rover", "scalogram"])),
        min_size=1,
        max_size=12,
    ),
    st.floats(0.0, 5.0),
)
def test_merged_episodes_never_overlap_and_cover_every_detection(
    raw: list[tuple[float, float, str]], gap: float
) -> None:
    stick, resp = _session(duration_s=90.0)
    cfg = DetectConfig(merge_gap_s=gap)
    f = compute_features(stick, resp, cfg)
    assert isinstance(f, Features)
    dets = [Detection(s, s + d, 2.6, name) for s, d, name in raw]
    screen = build_episodes(dets, f, cfg)
    assert screen.episodes == merge_episodes(dets, f, cfg)
    spans = sorted(
        [(e.start_s, e.end_s, e.detectors) for e in screen.episodes]
        + [(r.start_s, r.end_s, None) for r in screen.rejected]
    )
    for a, b in itertools.pairwise(spans):
        assert a[1] + gap < b[0]
    for d in dets:
        assert any(a <= d.start_s and d.end_s <= b for a, b, _ in spans)
        owner = [names for a, b, names in spans if a <= d.start_s <= b]
        assert owner[0] is None or d.detector in owner[0]


_values = st.floats(allow_nan=True, allow_infinity=True, width=32)


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(0, 300),
    rate=st.floats(0.5, 200.0),
    data=st.data(),
)
def test_hostile_signals_never_raise(n: int, rate: float, data: st.DataObject) -> None:
    t = np.arange(n) / rate
    x = np.array(data.draw(st.lists(_values, min_size=n, max_size=n)), dtype=float)
    y = np.array(data.draw(st.lists(_values, min_size=n, max_size=n)), dtype=float)
    r = detect(SampledSignal(t, x), SampledSignal(t, y))
    assert r.supported or r.reason
    for e in r.episodes:
        assert e.start_s <= e.end_s


def test_backwards_time_is_refused_with_a_reason() -> None:
    t = np.arange(0.0, 60.0, 0.02)
    t[1000:1010] -= 5.0
    r = detect(SampledSignal(t, np.sin(3 * t)), SampledSignal(t, np.sin(3 * t)))
    assert not r.supported
    assert "backwards" in r.reason


@pytest.mark.parametrize("detector", ["rover", "scalogram"])
def test_each_detector_finds_a_slow_oscillation_in_the_low_channel(detector: str) -> None:
    # 0.7 rad/s (a 9 s period), below the 1-10 rad/s channel: the low channel's own filter and
    # its 16 s scalogram window find it, at its frequency and lag
    stick, resp = _session(w=0.7, stick_deg=6.0, gain=2.0, onset_s=40.0, duration_s=200.0)
    r = detect(stick, resp, detectors=(detector,))
    assert r.supported
    assert r.band_rad_s == (0.5, 10.0)
    assert len(r.episodes) == 1
    e = r.episodes[0]
    assert e.detectors == (detector,)
    assert 30.0 <= e.start_s <= 70.0  # onset at 40 s; the 16 s window sees it 8 s early
    assert e.end_s >= 170.0
    assert e.frequency_rad_s == pytest.approx(0.7, rel=0.03)
    assert e.phase_deg == pytest.approx(-175.0, abs=5.0)
    assert e.amplitude_deg == pytest.approx(12.0, rel=0.08)


def test_an_oscillation_in_the_upper_channel_is_not_repeated_by_the_low_one() -> None:
    stick, resp = _session(w=1.1, onset_s=30.0, duration_s=120.0)
    r = detect(stick, resp)
    assert len(r.episodes) == 1
    assert r.episodes[0].frequency_rad_s == pytest.approx(1.1, rel=0.05)


def test_a_short_window_says_the_low_edge_it_holds() -> None:
    stick, resp = _session(duration_s=30.0, onset_s=5.0)
    r = detect(stick, resp)
    assert r.supported
    assert r.band_rad_s is not None
    assert r.band_rad_s[0] == pytest.approx(0.63, abs=0.01)
    assert "holds three cycles only from 0.63 rad/s" in r.reason
