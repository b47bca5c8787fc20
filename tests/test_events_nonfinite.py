"""Infinite attitudes (a hostile or damaged record) are missing samples to the flight events:
the same events as with NaN there, and no numpy warning on stderr."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest
from test_events_units import T, _record

from parsers import Signal
from pio_inspect.events import find_flight_events
from pio_inspect.events.runs import at_times, finite_values, wrap
from pio_inspect.jsondoc import json_text

ROOT = Path(__file__).resolve().parents[1]


def _attitudes(bad: float) -> tuple[np.ndarray, np.ndarray]:
    """A pitch departing past 60 deg at 30 s and its (level) target, ``bad`` in both at places."""
    pitch = 3.0 * np.sin(T) + np.where(T > 30.0, 70.0, 0.0)
    desired = np.zeros_like(T)
    pitch[[100, 200, 300, 450]] = [bad, -bad, bad, bad]
    desired[[300, 350]] = [bad, -bad]
    return pitch, desired


def test_wrap_and_the_values_treat_non_finite_as_missing() -> None:
    sig = Signal("pitch", np.arange(4.0), np.array([np.inf, -np.inf, np.nan, 0.5]), "rad", "x")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        w = wrap(np.array([np.inf, -np.inf, np.nan, 3.5 * np.pi, -np.pi]))
        v = at_times(sig, sig.time_s)
    np.testing.assert_array_equal(np.isnan(w), [True, True, True, False, False])
    np.testing.assert_allclose(w[3:], [-0.5 * np.pi, -np.pi])
    np.testing.assert_array_equal(v, finite_values(sig))
    np.testing.assert_array_equal(np.isnan(v), [True, True, True, False])
    assert sig.values[0] == np.inf  # the record itself is left as it is


def test_infinite_attitudes_give_the_events_of_missing_ones() -> None:
    params = {"ANGLE_MAX": 3000.0}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        inf = find_flight_events(
            _record(
                T,
                *_attitudes(np.inf),
                params=params,
                roll_deg=np.zeros_like(T) + np.inf,
                roll_desired_deg=np.zeros_like(T),
            )
        )
    nan = find_flight_events(
        _record(
            T,
            *_attitudes(np.nan),
            params=params,
            roll_deg=np.zeros_like(T) + np.nan,
            roll_desired_deg=np.zeros_like(T),
        )
    )
    # compared as the JSON document writes them (NaN is null there, and equal to itself)
    assert json_text([e.to_dict() for e in inf.events]) == json_text([e.to_dict() for e in nan.events])
    lost = inf.of_kind("loss_of_control")
    assert lost  # the departure is still found
    assert lost[0].start_s == pytest.approx(30.1, abs=0.2)


def test_no_warning_reaches_stderr_from_the_analysis() -> None:
    """The whole analysis of such a record, in a fresh interpreter with every warning shown."""
    script = textwrap.dedent(
        """
        import numpy as np
        import pio_inspect
        from test_events_nonfinite import _attitudes
        from test_events_units import T, _record
        pitch, desired = _attitudes(np.inf)
        pio_inspect.analyse(_record(T, pitch, desired, roll_deg=pitch.copy(),
                                    roll_desired_deg=desired.copy()), whatif=False)
        """
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(ROOT / "tests")])}
    done = subprocess.run(
        [sys.executable, "-W", "always", "-c", script],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert "Warning" not in done.stderr, done.stderr
