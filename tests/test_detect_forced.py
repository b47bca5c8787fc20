"""Forced or self-excited: where the log carries the target, the response at the target's own
frequencies is tracking, not a PIO (docs/detection.md, "Forced or self-excited").

Analytic signals: a sum-of-sines target (1 deg at 0.4 and 1.5 rad/s), a stick and an attitude that
lags it by 130 deg (a tracked sine's typical lag) at one frequency.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pio_inspect.detect import DetectConfig, SampledSignal, detect
from pio_inspect.detect.features import target_lines

D = math.pi / 180.0
T = np.arange(0.0, 120.0, 0.02)
TARGET = 1.0 * D * np.sin(0.4 * T) + 1.0 * D * np.sin(1.5 * T)


def _session(w: float, attitude_deg: float) -> tuple[SampledSignal, SampledSignal]:
    rng = np.random.default_rng(3)
    stick = 1.5 * D * np.sin(w * T) + 0.02 * D * rng.standard_normal(T.size)
    att = attitude_deg * D * np.sin(w * T - math.radians(130.0)) + 1.0 * D * np.sin(0.4 * T - 0.3)
    return SampledSignal(T, stick), SampledSignal(T, att)


def _episodes(w: float, attitude_deg: float, with_target: bool = True) -> int:
    stick, att = _session(w, attitude_deg)
    target = SampledSignal(T, TARGET) if with_target else None
    return len(detect(stick, att, DetectConfig(), target=target).episodes)


def test_target_lines_are_the_sines_of_the_task() -> None:
    lines = target_lines(TARGET, 50.0, (0.3, 15.0))
    assert lines is not None
    assert np.allclose(np.sort(lines.frequency_rad_s), [0.4, 1.5], atol=0.01)
    assert np.allclose(lines.amplitude_rad, 1.0 * D, rtol=0.02)
    assert target_lines(np.full(T.size, 2.0 * D), 50.0, (0.3, 15.0)) is None  # a hold has none


def test_forced_response_at_a_target_line_is_tracking() -> None:
    # 3 deg at 1.5 rad/s, 130 deg behind the stick: a PIO to a detector blind to the task
    assert _episodes(1.5, 3.0, with_target=False) >= 1
    assert _episodes(1.5, 3.0) == 0


def test_self_excited_oscillation_off_the_lines_is_a_pio() -> None:
    assert _episodes(2.3, 3.0) >= 1


@pytest.mark.parametrize("amplitude_deg", [6.0, 10.0])
def test_oscillation_at_a_line_beyond_a_tracking_gain_is_a_pio(amplitude_deg: float) -> None:
    assert _episodes(1.5, amplitude_deg) >= 1
