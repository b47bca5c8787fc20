"""benchmarks/watch_jsbsim.py: the scoring of the live watcher on flown sessions, on synthetic rows.

No JSBSim, no replay: the comparisons are built by hand, so every count and interval below is
known independently (the Clopper-Pearson interval of 1 in 2 is 1 - sqrt(0.975) .. sqrt(0.975)).
The tlog writer is checked on a small synthetic session: what the tlog reader gets back is the
CSV's attitude, and its stick to the 1 us of PWM it is quantised to.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import watch_jsbsim as wj
from eval_watch import Compared, LiveWarning, Match

from parsers import read_log
from parsers.writers import FlightHistory
from parsers.writers.csv import write_csv

TWO_PI = 2 * math.pi  # 1 cycle per second


def _warning(start: float, end: float, at: float, *, retracted: bool = False) -> LiveWarning:
    return LiveWarning(start, end, at, TWO_PI, 3.0, True, retracted)


def _compared(
    name: str,
    warnings: tuple[LiveWarning, ...],
    offline: tuple[tuple[float, float, float], ...],
    matches: tuple[Match, ...] = (),
) -> Compared:
    retracted = sum(w.retracted for w in warnings)
    outside = sum(not any(w.overlaps(a, b) for a, b, _ in offline) for w in warnings)
    return Compared(
        name,
        matches,
        0,
        0,
        len(offline),
        len(warnings),
        sum(m.matched and m.latency_s < 0 for m in matches),
        retracted,
        outside,
        warnings,
        offline,
    )


def _session(name: str, label: str, result: Compared, onset: float = math.nan) -> wj.JsbSession:
    return wj.JsbSession(name, label, (40.0, 95.0), onset, TWO_PI, 2.0, (result,))


def _rows() -> list[wj.JsbSession]:
    pio_warned = _compared(
        "pio warned",
        (_warning(45.0, 80.0, 47.0),),
        ((45.0, 80.0, TWO_PI),),
        (Match("pio warned", 45.0, TWO_PI, True, 2.0, 0.0, True),),
    )
    return [
        _session(
            "calm warned", "calm", _compared("calm warned", (_warning(60, 64, 63, retracted=True),), ())
        ),
        _session("calm quiet", "calm", _compared("calm quiet", (), ())),
        _session("pio warned", "pio", pio_warned, onset=40.0),
        # only a retracted warning: not a live warning of the PIO
        _session(
            "pio missed",
            "pio",
            _compared("pio missed", (_warning(50, 53, 52, retracted=True),), ()),
            40.0,
        ),
        # marginal: out of every rate, whatever it holds
        _session("marginal", "marginal", _compared("marginal", (_warning(10, 20, 15),), ())),
    ]


def test_rates_leave_marginal_out_and_count_retracted_warnings_on_calm_only() -> None:
    text = wj.table(_rows())
    first = text.splitlines()[2]
    cells = [c.strip() for c in first.strip("|").split("|")]
    # sessions, truth split, offline episodes, matched, PIO warned, calm warned, retracted, outside
    assert cells[:4] == ["5", "2 / 2 / 1", "1", "1"]
    # 1 of 2 both ways; 95% Clopper-Pearson of 1/2: 1.26% .. 98.74%
    assert cells[4] == cells[5] == "1/2 (50.0%; 95% CI 1.3-98.7%)"
    # before the truth onset, retracted, outside, before the offline start, ended earlier, splits,
    # found offline, calm with an offline episode
    assert cells[6:] == ["0", "2", "3", "0", "0", "0", "1/2", "0/2"]
    assert "calm session warned: calm warned" in text
    assert "offline rules, retracted" not in text  # the warning was the early rule's
    assert "early rule, retracted" in text
    assert "PIO not warned live: pio missed" in text
    assert "not found offline either" in text


def test_a_warning_on_the_calm_stretch_of_a_pio_session_is_counted() -> None:
    # warned at 30 s, before the gain starts rising at 40 s, and not inside the 40-95 s window
    early = _session("pio early", "pio", _compared("pio early", (_warning(28, 33, 30),), ()), 40.0)
    text = wj.table([*_rows(), early])
    cells = [c.strip() for c in text.splitlines()[2].strip("|").split("|")]
    assert cells[4].startswith("1/3 ")
    assert cells[6] == "1"
    assert "warned before the truth onset: pio early: at 30.0 s" in text


def test_latency_after_the_truth_onset_and_after_the_offline_start() -> None:
    lines = {
        ln.split("|")[1].strip(): ln for ln in wj.table(_rows()).splitlines() if ln.startswith("| ")
    }

    def median(key: str) -> float:
        return float(lines[key].split("|")[3])

    # warned at 47 s: 7 s after the gain starts rising at 40 s, 7 cycles at 1 cycle/s
    assert median("warning after the truth onset (gain starts rising) [s]") == pytest.approx(7.0)
    assert median("warning after the truth onset [cycles of the truth's frequency]") == pytest.approx(
        7.0
    )
    assert median("offline start after the truth onset [s]") == pytest.approx(5.0)
    assert median("warning after the offline start [cycles of the episode]") == pytest.approx(2.0)


def test_truth_onset_is_where_the_gain_starts_to_rise() -> None:
    doc = {"kp_schedule": {"times_s": [0.0, 40.0, 50.0, 85.0, 90.0], "kp": [1.0, 1.0, 4.0, 4.0, 1.0]}}
    assert wj.truth_onset_s(doc) == 40.0
    assert math.isnan(wj.truth_onset_s({"kp_schedule": None}))


def test_flown_csv_becomes_a_tlog_with_the_same_attitude_and_stick(tmp_path: Path) -> None:
    t = np.arange(0.0, 20.0, 0.01)
    pitch = 0.05 * np.sin(3.0 * t)
    stick = 0.8 * np.sin(3.0 * t - 1.0)
    csv = tmp_path / "s.csv"
    write_csv(csv, FlightHistory(t, {"pitch": pitch, "stick_pitch": stick, "elevator_cmd": stick}))
    rec = read_log(wj.jsbsim_tlog(csv, tmp_path / "s.tlog"))
    got = rec.signals["pitch"]
    assert got.time_s.size == t.size
    assert np.allclose(got.values, pitch, atol=1e-6)
    s = rec.signals["stick_pitch"]
    # 1 us of PWM over the 400 us from trim to full travel, half of it by rounding
    assert np.max(np.abs(np.interp(t, s.time_s, s.values) - stick)) <= 0.5 / 400 + 1e-9
