"""The predicted newest edge of benchmarks/screen_watch_edge.py: the forecast, and the crossings
it places (the screen's third record rests on them; docs/watch.md, "The window's newest edge").

The checks are against what is known without the code: a sinusoid's continuation is itself, and
its zero crossings lie at multiples of pi / w.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from pio_inspect.detect import DetectConfig
from pio_inspect.detect.features import SampledSignal, SharedInputs, channel_features

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from screen_watch_edge import forecast, predicted_edge

FS = 50.0
W = 2.5  # rad/s


def _sine(t: np.ndarray, noise: float = 0.0, seed: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return 0.2 + np.sin(W * t) + noise * rng.standard_normal(t.size)


def test_a_sinusoid_is_forecast_as_itself() -> None:
    t = np.arange(0, 30, 1 / FS)
    n = 1200
    ext = forecast(_sine(t[:n]), FS, 4.0)
    assert ext is not None
    assert ext.size == n + 200
    assert np.array_equal(ext[:n], _sine(t[:n]))
    err = ext[n:] - _sine(t[n : n + 200])
    assert float(np.max(np.abs(err))) < 0.02  # 2 % of its amplitude over 4 s (1.6 cycles)


def test_a_noisy_sinusoid_is_forecast_within_its_noise() -> None:
    t = np.arange(0, 30, 1 / FS)
    n = 1200
    ext = forecast(_sine(t[:n], noise=0.05), FS, 2.0)
    assert ext is not None
    err = ext[n:] - _sine(t[n : n + 100])
    assert float(np.max(np.abs(err))) < 0.1


def test_no_forecast_without_enough_finite_past() -> None:
    assert forecast(np.full(2000, np.nan), FS, 4.0) is None
    assert forecast(np.sin(np.arange(40) / FS), FS, 4.0) is None  # 8 samples at 10 Hz


def _features(t: np.ndarray, stick: np.ndarray, attitude: np.ndarray):  # type: ignore[no-untyped-def]
    inputs = SharedInputs(SampledSignal(t, stick), SampledSignal(t, attitude), DetectConfig())
    feats = channel_features(inputs)
    assert not isinstance(feats, str)
    return feats


def test_the_predicted_edge_places_the_newest_crossing_where_it_is() -> None:
    """A stick sinusoid with the attitude lagging it: the window ends 0.3 rad past a crossing
    of the stick (its true crossings at k pi / W). The window's own edge places the newest
    crossing late (the zero-phase filter's padding); the predicted edge places it within 0.02 s."""
    end = (11 * math.pi + 0.3) / W + 20.0 * math.pi / W  # 0.3 rad after the 31st crossing
    t = np.arange(0.0, end, 1 / FS)
    stick = np.sin(W * t)
    attitude = 0.5 * np.sin(W * t - 2.6)
    own = _features(t, stick, attitude)
    newest_true = 31 * math.pi / W
    ahead = predicted_edge(own, float(t[-1]))
    assert ahead is not None
    assert ahead.half_cycles.count >= 20
    got = float(ahead.half_cycles.end_s[-1])
    assert abs(got - newest_true) < 0.02
    # the features before the edge are the window's own, to the filter's precision
    mid = slice(200, 800)
    assert np.allclose(ahead.stick_bp[mid], own.stick_bp[mid], atol=1e-3)
    # the window's own edge: the newest crossing late or missing
    own_last = float(own.half_cycles.end_s[-1])
    assert abs(own_last - newest_true) > 0.05 or own_last < newest_true - 1.0
