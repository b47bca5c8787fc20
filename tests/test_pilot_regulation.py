"""The regulation fallback (no target in the log) says how much its assumed reference moves it.

The sample flight (sample_logs/pio_flight.*, truth beside it: tau 0.18 s) is one simulated
session in three formats; only the CSV holds the task's target. The .tlog and .bin are fitted
about an assumed reference, and on this flight that fit depends strongly on the assumption, so
their stated intervals must be wide enough to cover the truth and the CSV's estimate. A pilot who
really regulates (no task hidden from the log) keeps a tight interval.
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import control
import numpy as np
import pytest
from scipy import signal

from parsers import read_log
from pio_inspect.analysis import AnalyseOptions, AnalysisResult, analyse_record
from pio_inspect.identify import (
    PilotParams,
    fit_pilot_regulation,
    fit_pilot_time,
    regulation_errors,
)

LOGS = Path(__file__).resolve().parents[1] / "sample_logs"
FORMATS = ("csv", "tlog", "bin")


@pytest.fixture(scope="module")
def results() -> dict[str, AnalysisResult]:
    out = {}
    for ext in FORMATS:
        path = LOGS / f"pio_flight.{ext}"
        if not path.exists():
            pytest.skip(f"{path.name} not generated")
        out[ext] = analyse_record(read_log(path), AnalyseOptions(whatif=False, sliding_window_s=0.0))
    return out


def _truth_tau_s() -> float:
    doc = json.loads((LOGS / "pio_flight.truth.json").read_text(encoding="utf-8"))
    return float(doc["pilot"]["tau_s"])


def test_each_format_states_an_interval_that_covers_the_true_delay(
    results: dict[str, AnalysisResult],
) -> None:
    truth = _truth_tau_s()
    for ext, res in results.items():
        p = res.pilot_model
        assert p is not None, ext
        assert abs(p.params.tau_s - truth) <= 2.0 * p.std.tau_s, (ext, p.params, p.std)


def test_the_three_formats_agree_on_the_delay_within_their_uncertainty(
    results: dict[str, AnalysisResult],
) -> None:
    for a, b in itertools.combinations(FORMATS, 2):
        pa, pb = results[a].pilot_model, results[b].pilot_model
        assert pa is not None
        assert pb is not None
        sd = math.hypot(pa.std.tau_s, pb.std.tau_s)
        assert abs(pa.params.tau_s - pb.params.tau_s) <= 2.0 * sd, (a, b)


def test_without_the_target_the_fit_says_what_it_assumed(results: dict[str, AnalysisResult]) -> None:
    assert results["csv"].pilot_model is not None
    assert results["csv"].pilot_model.method == "frequency-domain"
    for ext in ("tlog", "bin"):
        p = results[ext].pilot_model
        assert p is not None
        assert p.method == "regulation-fallback"
        assert p.confidence == "low"
        assert len(p.alternatives) == 2
        assert any("assumed" in n and "tau" in n for n in p.notes)
        # the loop's margins move by far more than 10 deg with the reference: not stated
        assert p.crossover_rad_s is None
        assert p.phase_margin_deg is None
        assert any("phase margin not stated" in n for n in p.notes)
        doc = results[ext].to_dict()["pilot_model"]
        assert isinstance(doc, dict)
        assert [a["tau_s"] for a in doc["alternatives"]] == [a.tau_s for a in p.alternatives]
    # with the target, the margins are stated: the true calm pilot (Kp 0.25 deg/deg = 1.43 /rad
    # of a 10 deg full scale) with the vehicle fitted gives about 1.2 rad/s and 51 deg
    csv = results["csv"].pilot_model
    assert csv.crossover_rad_s == pytest.approx(1.2, rel=0.15)
    assert csv.phase_margin_deg == pytest.approx(51.0, abs=10.0)


def _pilot_output(p: PilotParams, t: np.ndarray, e: np.ndarray) -> np.ndarray:
    """The pilot's stick for the error ``e`` by python-control (delay as a 10th-order Pade)."""
    num, den = control.pade(p.tau_s, 10)
    sys = control.tf([p.kp * p.tl_s, p.kp], [p.ti_s, 1.0]) * control.tf(num, den)
    return np.asarray(control.forced_response(sys, t, e).outputs)


def test_a_regulating_pilot_keeps_a_tight_interval() -> None:
    """A pilot regulating against 2-8 rad/s motion about a slowly drifting attitude."""
    dt = 0.02
    t = np.arange(0.0, 120.0, dt)
    rng = np.random.default_rng(3)
    sos = signal.butter(2, [2.0 * dt / np.pi, 8.0 * dt / np.pi], btype="band", output="sos")
    fast = signal.sosfilt(sos, rng.standard_normal(t.size))
    fast *= 0.01 / np.std(fast)
    attitude = 0.05 * np.sin(0.05 * t) - fast  # error = reference - attitude = fast
    truth = PilotParams(1.4, 0.49, 0.6, 0.18)
    clean = _pilot_output(truth, t, fast)
    stick = clean + 0.05 * np.std(clean) * rng.standard_normal(t.size)
    errors = regulation_errors(attitude, dt)
    fit = fit_pilot_regulation(errors, stick, dt)
    single = fit_pilot_time(errors[0], stick, dt, method="regulation-fallback")
    assert fit.params == single.params
    assert fit.params.tau_s == pytest.approx(truth.tau_s, abs=0.01)
    assert fit.std.tau_s < 0.01
    assert fit.std.tau_s >= single.std.tau_s
    assert fit.params.kp == pytest.approx(truth.kp, rel=0.1)
    assert fit.std.kp < 0.1 * fit.params.kp
    assert fit.vaf > 0.95


def test_the_calm_flight_without_its_target_covers_the_true_pilot() -> None:
    """A session the fallback's factor was not set on: calm_flight.csv (Kp 0.25 deg/deg throughout).

    Without its target the single fit stated Kp 2.93 ± 0.7 /rad (truth 1.43: 2.1 sigma off) and a
    20.7 deg phase margin (the true pilot's is about 50 deg, as the fit with the target finds).
    """
    path = LOGS / "calm_flight.csv"
    if not path.exists():
        pytest.skip("calm_flight.csv not generated")
    doc = json.loads((LOGS / "calm_flight.truth.json").read_text(encoding="utf-8"))
    kp_true = float(doc["pilot"]["kp"]) / math.radians(float(doc["full_scale_deg"]))  # [1/rad]
    tau_true = float(doc["pilot"]["tau_s"])
    record = read_log(path)
    signals = {k: v for k, v in record.signals.items() if k != "pitch_target"}
    blind = type(record)(record.file, record.format, signals, duration_s=record.duration_s)
    opts = AnalyseOptions(whatif=False, sliding_window_s=0.0)
    with_target = analyse_record(record, opts).pilot_model
    p = analyse_record(blind, opts).pilot_model
    assert with_target is not None
    assert p is not None
    assert p.method == "regulation-fallback"
    assert abs(p.params.kp - kp_true) <= 2.0 * p.std.kp
    assert abs(p.params.tau_s - tau_true) <= 2.0 * p.std.tau_s
    assert p.phase_margin_deg is None
    assert with_target.phase_margin_deg == pytest.approx(51.0, abs=10.0)
