"""The detector's fast paths against their plain references, on the shipped samples.

The watcher analyses a 30 s window every 0.5 s, so the detector shares what its two channels
repeat and batches the signals through one filter call (:class:`SharedInputs`,
:func:`channel_features`), and the scalogram reads its frames as a strided view. Each is checked
here against the plain computation: scipy's own ``sosfiltfilt`` and ``hilbert`` signal by
signal, the channel computed alone, and a zero-padded FFT per frame (numpy's, not the DFT
basis the scalogram uses). The live watcher's ring views are checked to be read-only and to give
the detector exactly what copies give.
"""

from __future__ import annotations

import math
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
from scipy import signal as sps

from parsers import LogRecord, Signal, read_log
from pio_inspect.detect import DetectConfig, SampledSignal, compute_features, detect_in_record
from pio_inspect.detect.features import Features, SharedInputs, _bandpass, channel_features
from pio_inspect.detect.record import _window
from pio_inspect.detect.scalogram import scalogram

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ("pio_flight.csv", "calm_flight.csv")


def _inputs(
    name: str, start: float | None, end: float | None
) -> tuple[SampledSignal, SampledSignal, SampledSignal | None, DetectConfig]:
    cfg = DetectConfig()
    rec = read_log(ROOT / "sample_logs" / name)
    stick = _window(rec.signals["stick_pitch"], start, end)
    stick = SampledSignal(stick.time_s, stick.values * cfg.stick_full_scale_rad)
    att = _window(rec.signals["pitch"], start, end, unwrap=True)
    tsig = rec.signals.get("pitch_target")
    target = None if tsig is None else _window(tsig, start, end)
    return stick, att, target, cfg


SPANS = [(s, a, b) for s in SAMPLES for a, b in ((None, None), (40.0, 70.0), (20.0, 74.0))]


def _assert_same(a: Features, b: Features) -> None:
    for f in fields(Features):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name == "half_cycles":
            for g in fields(x):
                assert np.array_equal(getattr(x, g.name), getattr(y, g.name), equal_nan=True), g.name
        elif isinstance(x, np.ndarray):
            assert np.array_equal(x, y, equal_nan=True), f.name
        elif f.name == "target_lines":
            assert (x is None) == (y is None)
            if x is not None:
                assert np.array_equal(x.frequency_rad_s, y.frequency_rad_s)
                assert np.array_equal(x.amplitude_rad, y.amplitude_rad)
        elif isinstance(x, float) and math.isnan(x):
            assert math.isnan(y), f.name
        else:
            assert x == y, f.name


@pytest.mark.parametrize(("name", "start", "end"), SPANS)
def test_channels_sharing_their_inputs_give_each_channel_computed_alone(
    name: str, start: float | None, end: float | None
) -> None:
    stick, att, target, cfg = _inputs(name, start, end)
    shared = SharedInputs(stick, att, cfg, target)
    channels = cfg.channels()
    assert len(channels) == 2  # the band reaches below the low channel's edge
    for band in channels:
        alone = compute_features(stick, att, cfg, target, band)
        together = channel_features(shared, band)
        assert isinstance(alone, Features)
        assert isinstance(together, Features)
        _assert_same(together, alone)  # bit for bit


@pytest.mark.parametrize(("name", "start", "end"), SPANS)
def test_band_pass_and_analytic_signal_match_scipy_signal_by_signal(
    name: str, start: float | None, end: float | None
) -> None:
    """The batched filter is scipy's zero-phase ``sosfiltfilt`` (its default padding) and
    ``hilbert``, each signal on its own."""
    stick, att, target, cfg = _inputs(name, start, end)
    assert target is not None or name == "calm_flight.csv"
    for band in cfg.channels():
        f = compute_features(stick, att, cfg, target, band)
        assert isinstance(f, Features)
        lo, hi = (w / (2 * math.pi) for w in f.filter_band_rad_s)
        sos = sps.butter(2, [lo, hi], btype="bandpass", fs=f.rate_hz, output="sos")
        rows = [
            (f.stick, f.stick_bp, f.stick_amplitude_rad),
            (f.response, f.response_bp, f.response_amplitude_rad),
        ]
        if target is not None:
            assert f.target_bp is not None
            assert f.target_amplitude_rad is not None
            on_grid = np.interp(f.time_s, target.time_s, target.values)
            rows.append((on_grid, f.target_bp, f.target_amplitude_rad))
        for raw, bp, amp in rows:
            ref = sps.sosfiltfilt(sos, raw - np.mean(raw))
            scale = float(np.max(np.abs(ref)))
            assert np.max(np.abs(bp - ref)) <= 1e-9 * scale
            assert np.max(np.abs(amp - np.abs(sps.hilbert(ref)))) <= 1e-9 * scale


def test_several_rows_are_filtered_each_as_it_would_be_alone() -> None:
    rng = np.random.default_rng(3)
    x = np.cumsum(rng.standard_normal((3, 1501)), axis=1)
    both = _bandpass(x, (0.8, 12.5), 50.0)
    for k in range(3):
        assert np.array_equal(both[k], _bandpass(x[k], (0.8, 12.5), 50.0))


@pytest.mark.parametrize(("name", "start", "end"), SPANS)
def test_scalogram_frames_match_a_zero_padded_fft_of_each_frame(
    name: str, start: float | None, end: float | None
) -> None:
    """Every window's metrics from numpy's FFT of the Hann-windowed frame, zero padded to the
    scalogram's transform length, at the band's bins."""
    stick, att, target, cfg = _inputs(name, start, end)
    for band in cfg.channels():
        f = compute_features(stick, att, cfg, target, band)
        assert isinstance(f, Features)
        sg = scalogram(f, cfg)
        fs = f.rate_hz
        m = round(cfg.scalogram_window_s(f.band_rad_s) * fs)
        hop = round(cfg.scalogram.hop_s * fs)
        mfft = max(2048, 1 << math.ceil(math.log2(4 * m)))
        w = 2 * math.pi * fs * np.arange(mfft // 2 + 1) / mfft
        inside = (w >= f.band_rad_s[0]) & (w <= f.band_rad_s[1])
        win = np.hanning(m + 1)[:m]  # the periodic Hann window
        assert sg.time_s.size > 3
        for j, tc in enumerate(sg.time_s):
            c = round((tc - f.time_s[0]) * fs)
            assert c % hop == 0
            a = c - m // 2
            xs = np.fft.rfft(f.stick_bp[a : a + m] * win, mfft)[inside]
            ys = np.fft.rfft(f.response_bp[a : a + m] * win, mfft)[inside]
            k = int(np.argmax(np.abs(xs)))
            assert sg.peak_frequency_rad_s[j] == w[inside][k]
            scale = 2.0 / float(np.sum(win))
            assert sg.stick_amplitude_rad[j] == pytest.approx(abs(xs[k]) * scale, rel=1e-9)
            assert sg.response_amplitude_rad[j] == pytest.approx(abs(ys[k]) * scale, rel=1e-9)
            lag = (math.degrees(np.angle(xs[k] * np.conj(ys[k]))) + 60.0) % 360.0 - 60.0
            assert sg.lag_deg[j] == pytest.approx(lag, abs=1e-6)


def test_the_watchers_window_is_a_read_only_view_giving_what_a_copy_gives() -> None:
    from pio_inspect.watch.live import LiveDetector
    from pio_inspect.watch.vehicle import VehicleStream

    rec = read_log(ROOT / "sample_logs" / "pio_flight.csv")
    att, stick = rec.signals["pitch"], rec.signals["stick_pitch"]
    stream = VehicleStream("pitch")
    live = LiveDetector(stream)
    pwm = 1500.0 + 400.0 * stick.values  # ArduPilot's default RC range, 1100-1900 us
    live.push(
        list(zip(att.time_s.tolist(), att.values.tolist(), strict=True)),
        list(zip(stick.time_s.tolist(), pwm.tolist(), strict=True)),
    )
    window = live.window_record(60.0)
    a, s = window.signals["pitch"], window.signals["stick_pitch"]
    assert a.time_s.size
    assert not a.time_s.flags.writeable
    assert not a.values.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        a.values[0] = 0.0
    assert np.array_equal(a.time_s, att.time_s[att.time_s >= 60.0])
    assert np.allclose(s.values, stick.values[stick.time_s >= 60.0], atol=1e-12)
    copied = LogRecord(
        file=window.file,
        format=window.format,
        signals={
            n: Signal(n, sig.time_s.copy(), sig.values.copy(), sig.unit, sig.source)
            for n, sig in window.signals.items()
        },
        events=window.events,
        parameters=dict(window.parameters),
    )
    on_view = detect_in_record(window, stick_sign=1.0)
    on_copy = detect_in_record(copied, stick_sign=1.0)
    assert on_view.pio  # the sample's second PIO lies in the window
    assert on_view.to_dict() == on_copy.to_dict()


def test_the_filter_core_is_scipys_compiled_one_on_the_scipy_installed() -> None:
    """:func:`sosfilt_rows` reaches scipy's compiled core through a private name
    (``scipy.signal._sosfilt._sosfilt``) and falls back to the public ``sosfilt`` when that import
    fails. The results are equal either way (the test below), so only this one notices a scipy
    whose layout moved the name: the watcher would be on the slow path (benchmarks/bench_watch.py
    prints which), correct but slower. If this fails after a scipy upgrade, find the core's new
    name or drop the shortcut."""
    from pio_inspect.detect import features

    assert features._sosfilt_core is not None, (
        "scipy.signal._sosfilt._sosfilt is gone: sosfilt_rows is on its public-sosfilt fallback"
    )


@pytest.mark.parametrize("shape", [(1501,), (1, 1500), (2, 1499), (3, 1501), (2, 2, 700)])
def test_the_filter_core_equals_scipys_sosfilt(shape: tuple[int, ...]) -> None:
    """:func:`sosfilt_rows` (scipy's compiled core, called directly) against scipy's public
    ``sosfilt`` with the same initial state, bit for bit, and the analytic signal against
    ``scipy.signal.hilbert``, on odd and even lengths."""
    from pio_inspect.detect.features import analytic_rows, sosfilt_rows

    rng = np.random.default_rng(11)
    x = np.cumsum(rng.standard_normal(shape), axis=-1)
    sos = np.array(sps.butter(2, [0.1, 2.4], btype="bandpass", fs=50.0, output="sos"))
    zi = np.asarray(sps.sosfilt_zi(sos))
    zi_rows = zi.reshape(zi.shape[0], *([1] * (x.ndim - 1)), 2) * x[..., :1][None]
    before = zi_rows.copy()
    ours = sosfilt_rows(sos, x, zi_rows)
    assert zi_rows.tobytes() == before.tobytes()  # the caller's state is left alone
    ref, _ = sps.sosfilt(sos, x, axis=-1, zi=zi_rows)
    assert ours.shape == x.shape
    assert ours.tobytes() == np.ascontiguousarray(ref).tobytes()
    reversed_rows = ours[..., ::-1]  # a strided view, as the backward pass gives it
    again = sosfilt_rows(sos, reversed_rows, zi_rows * reversed_rows[..., :1][None])
    ref2, _ = sps.sosfilt(sos, reversed_rows, axis=-1, zi=zi_rows * reversed_rows[..., :1][None])
    assert again.tobytes() == np.ascontiguousarray(ref2).tobytes()
    a = analytic_rows(ours)
    # value for value (a scipy that weights the spectrum by multiplying, not in place, may give
    # a zero another sign)
    assert np.array_equal(a, sps.hilbert(ours, axis=-1))
