"""The shared feature layer on synthetic signals with known frequency, amplitude and phase.

Expected amplitudes account for the zero-phase band-pass through the filter's own frequency
response (scipy.signal.sosfreqz), computed independently of the feature code.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal as sps

from pio_inspect.detect import DetectConfig, SampledSignal, compute_features
from pio_inspect.detect.features import Features, circular_mean_deg, wrap_lag_deg

FS = 50.0


def _filter_gain(w_rad_s: float, f: Features) -> float:
    """|H(jw)|^2 of the forward-backward Butterworth band-pass over the features' filter band."""
    lo, hi = (b / (2 * math.pi) for b in f.filter_band_rad_s)
    sos = sps.butter(2, [lo, hi], btype="bandpass", fs=FS, output="sos")
    _, h = sps.sosfreqz(sos, worN=[w_rad_s / (2 * math.pi)], fs=FS)
    return float(abs(h[0]) ** 2)


def _features(
    w: float, a: float, b: float, lag_deg: float, duration: float = 60.0
) -> tuple[Features, DetectConfig]:
    cfg = DetectConfig()
    t = np.arange(0.0, duration, 1.0 / FS)
    stick = SampledSignal(t, a * np.sin(w * t))
    resp = SampledSignal(t, b * np.sin(w * t - math.radians(lag_deg)))
    f = compute_features(stick, resp, cfg)
    assert isinstance(f, Features), f
    return f, cfg


@settings(max_examples=25, deadline=None)
@given(
    w=st.floats(1.5, 8.0),
    a=st.floats(0.005, 0.2),
    ratio=st.floats(0.2, 5.0),
    lag=st.floats(-50.0, 290.0),
)
def test_half_cycles_recover_frequency_amplitude_and_lag(
    w: float, a: float, ratio: float, lag: float
) -> None:
    f, _ = _features(w, a, a * ratio, lag)
    hc = f.half_cycles
    mid = 0.5 * (hc.start_s + hc.end_s)
    inner = (mid > 15.0) & (mid < 45.0)  # away from the filter's edge transients
    assert np.count_nonzero(inner) >= 6
    g = _filter_gain(w, f)
    np.testing.assert_allclose(hc.frequency_rad_s[inner], w, rtol=0.02)
    np.testing.assert_allclose(hc.stick_peak_rad[inner], a * g, rtol=0.03)
    np.testing.assert_allclose(hc.response_amplitude_rad[inner], a * ratio * g, rtol=0.03)
    err = wrap_lag_deg(hc.lag_deg[inner] - lag + 180.0) - 180.0
    assert np.max(np.abs(err)) < 2.0


def test_instantaneous_amplitude_follows_an_amplitude_step() -> None:
    cfg = DetectConfig()
    t = np.arange(0.0, 80.0, 1.0 / FS)
    a = np.where(t < 40.0, 0.01, 0.05)
    f = compute_features(SampledSignal(t, a * np.sin(3 * t)), SampledSignal(t, np.sin(3 * t)), cfg)
    assert isinstance(f, Features)
    g = _filter_gain(3.0, f)
    early = (f.time_s > 15) & (f.time_s < 32)
    late = (f.time_s > 48) & (f.time_s < 65)
    np.testing.assert_allclose(f.stick_amplitude_rad[early], 0.01 * g, rtol=0.03)
    np.testing.assert_allclose(f.stick_amplitude_rad[late], 0.05 * g, rtol=0.03)


def test_aggression_is_the_rms_of_the_stick_rate() -> None:
    # d/dt (A sin wt) has RMS A w / sqrt(2); w = pi puts whole periods in the 2 s window
    a, w = 0.1, math.pi
    f, _ = _features(w, a, a, 180.0)
    inner = (f.time_s > 5) & (f.time_s < 55)
    np.testing.assert_allclose(f.stick_rate_rms_rad_s[inner], a * w / math.sqrt(2), rtol=0.03)


def test_different_sample_rates_keep_the_phase() -> None:
    cfg = DetectConfig()
    w, lag = 2.5, 165.0
    ts = np.arange(0.0, 40.0, 0.1)  # 10 Hz stick
    tr = np.arange(0.013, 40.0, 0.004)  # 250 Hz attitude, offset clock
    f = compute_features(
        SampledSignal(ts, 0.05 * np.sin(w * ts)),
        SampledSignal(tr, 0.05 * np.sin(w * tr - math.radians(lag))),
        cfg,
    )
    assert isinstance(f, Features)
    assert f.source_rate_hz == pytest.approx(10.0)
    inner = (f.time_s > 8) & (f.time_s < 32)
    assert circular_mean_deg(f.lag_deg[inner]) == pytest.approx(lag, abs=3.0)


def test_slow_log_is_refused_with_the_nyquist_reason() -> None:
    t = np.arange(0.0, 120.0, 1.0)  # 1 Hz telemetry: Nyquist pi rad/s
    out = compute_features(SampledSignal(t, np.sin(t)), SampledSignal(t, np.sin(t)), DetectConfig())
    assert isinstance(out, str)
    assert "Nyquist" in out
    assert "1 Hz" in out


def test_filter_band_is_the_channel_widened_by_the_margin() -> None:
    f, cfg = _features(3.0, 0.1, 0.1, 180.0)
    # the band is 0.5-10 rad/s in two channels, each with its own filter: 1-10 and 0.5-1
    assert cfg.band_rad_s == (0.5, 10.0)
    assert cfg.channels() == ((1.0, 10.0), (0.5, 1.0))
    lo, hi = cfg.channels()[0]
    assert f.filter_band_rad_s == pytest.approx((lo / cfg.filter_margin, hi * cfg.filter_margin))
    t = np.arange(0.0, 60.0, 1.0 / FS)
    low = compute_features(
        SampledSignal(t, np.sin(0.7 * t)), SampledSignal(t, np.sin(0.7 * t)), cfg, band_rad_s=(0.5, 1.0)
    )
    assert isinstance(low, Features)
    assert low.filter_band_rad_s == pytest.approx((0.5 / 1.5, 1.5))


def _low_features(w: float, a: float, b: float, lag_deg: float, duration: float) -> Features:
    t = np.arange(0.0, duration, 1.0 / FS)
    f = compute_features(
        SampledSignal(t, a * np.sin(w * t)),
        SampledSignal(t, b * np.sin(w * t - math.radians(lag_deg))),
        DetectConfig(),
        band_rad_s=(0.5, 1.0),
    )
    assert isinstance(f, Features), f
    return f


@settings(max_examples=15, deadline=None)
@given(w=st.floats(0.55, 0.95), ratio=st.floats(0.2, 5.0), lag=st.floats(-50.0, 290.0))
def test_low_channel_recovers_frequency_amplitude_and_lag(w: float, ratio: float, lag: float) -> None:
    # the low channel's filter (0.33-1.5 rad/s) settles within about one period of its lower
    # edge (19 s) of the log's ends: measured inside that, to the upper channel's tolerances
    a = 0.05
    f = _low_features(w, a, a * ratio, lag, 160.0)
    hc = f.half_cycles
    mid = 0.5 * (hc.start_s + hc.end_s)
    settle = 2 * math.pi / f.filter_band_rad_s[0]
    inner = (mid > settle + 5.0) & (mid < 160.0 - settle - 5.0)
    assert np.count_nonzero(inner) >= 6
    g = _filter_gain(w, f)
    np.testing.assert_allclose(hc.frequency_rad_s[inner], w, rtol=0.02)
    np.testing.assert_allclose(hc.stick_peak_rad[inner], a * g, rtol=0.03)
    np.testing.assert_allclose(hc.response_amplitude_rad[inner], a * ratio * g, rtol=0.03)
    err = wrap_lag_deg(hc.lag_deg[inner] - lag + 180.0) - 180.0
    assert np.max(np.abs(err)) < 2.0


def test_a_short_log_raises_the_low_channel_edge_to_three_cycles() -> None:
    # 30 s holds three cycles from 2 pi 3 / 30 = 0.63 rad/s; 20 s not even at 0.75 (refused)
    f = _low_features(0.8, 0.05, 0.05, 180.0, 30.0)
    assert f.band_rad_s[0] == pytest.approx(2 * math.pi * 3 / (30.0 - 1 / FS), rel=1e-3)
    t = np.arange(0.0, 20.0, 1.0 / FS)
    out = compute_features(
        SampledSignal(t, np.sin(3 * t)),
        SampledSignal(t, np.sin(3 * t)),
        DetectConfig(),
        band_rad_s=(0.5, 1.0),
    )
    assert isinstance(out, str)
    assert "three cycles" in out


def test_moderately_slow_log_gets_a_reduced_band() -> None:
    cfg = DetectConfig()
    t = np.arange(0.0, 60.0, 0.25)  # 4 Hz: top of the band 2 pi 4 / 5 = 5.03 rad/s
    f = compute_features(SampledSignal(t, np.sin(2 * t)), SampledSignal(t, np.sin(2 * t)), cfg)
    assert isinstance(f, Features)
    assert f.band_rad_s[1] == pytest.approx(2 * math.pi * 4 / cfg.min_samples_per_cycle)


def test_too_short_overlap_is_refused() -> None:
    t = np.arange(0.0, 5.0, 0.02)
    out = compute_features(
        SampledSignal(t, np.sin(3 * t)), SampledSignal(t, np.sin(3 * t)), DetectConfig()
    )
    assert isinstance(out, str)
    assert "overlap" in out


def test_nan_samples_are_skipped_not_propagated() -> None:
    t = np.arange(0.0, 40.0, 0.02)
    x = 0.05 * np.sin(3 * t)
    x[500:510] = np.nan
    f = compute_features(SampledSignal(t, x), SampledSignal(t, x), DetectConfig())
    assert isinstance(f, Features)
    assert np.all(np.isfinite(f.stick_bp))


def test_wrap_and_circular_mean() -> None:
    assert float(wrap_lag_deg(-90.0)) == pytest.approx(270.0)
    assert float(wrap_lag_deg(-30.0)) == pytest.approx(-30.0)
    assert float(wrap_lag_deg(420.0)) == pytest.approx(60.0)
    # the mean of 170 and -170 (= 190) is 180, not 0
    assert circular_mean_deg(np.array([170.0, 190.0])) == pytest.approx(180.0)
