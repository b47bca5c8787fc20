"""What the report says and draws, against independently known numbers."""

from __future__ import annotations

import html as html_lib
import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal

from parsers import Diagnostic, LogRecord
from pio_inspect.freq.describing import pcd_df
from pio_inspect.loop import Pilot
from pio_inspect.report import ReportInput, render_report, report_input_from_result
from pio_inspect.report.derive import pilot_response, vehicle_attitude_response
from pio_inspect.report.svg import reduce_minmax
from tests.report_corpus import (
    PIO_AMPLITUDE_DEG,
    PIO_END_S,
    PIO_OMEGA_RAD_S,
    PIO_START_S,
    analysis_doc,
    pio_history,
    record_from_history,
    vehicle_fit,
)


@pytest.fixture(scope="module")
def record() -> LogRecord:
    return record_from_history(pio_history(duration_s=120.0, rate_hz=25.0))


def _verdict(html: str) -> str:
    m = re.search(r'<p class="verdict [a-z]+" id="verdict">(.*?)</p>', html, re.S)
    assert m, "no verdict"
    return html_lib.unescape(m.group(1))


def test_verdict_states_the_episode_first(record: LogRecord) -> None:
    html = render_report(report_input_from_result(record, analysis_doc()))
    v = _verdict(html)
    assert v.startswith("Pilot-induced oscillation: 1 episode")
    assert f"from {PIO_START_S:.0f} s to {PIO_END_S:.0f} s" in v
    assert f"at {PIO_OMEGA_RAD_S:.1f} rad/s ({PIO_OMEGA_RAD_S / (2 * math.pi):.2f} Hz)" in v
    assert f"±{PIO_AMPLITUDE_DEG:.1f}°" in v
    assert "Category II" in v
    # findings come before the evidence
    assert html.index('id="verdict"') < html.index('id="episodes"') < html.index('id="evidence"')
    # each time-history panel shades the one episode; saturated intervals (2) are marked in each
    assert html.count('class="band-episode"') == 4
    assert html.count('class="band-sat"') == 4 * 2


def test_no_episode_and_no_detection_are_said_plainly(record: LogRecord) -> None:
    none = render_report(report_input_from_result(record, analysis_doc(episodes=[])))
    assert _verdict(none) == "No pilot-induced oscillation found in 120 s of pitch-axis data."
    doc = analysis_doc()
    del doc["episodes"]
    unknown = render_report(report_input_from_result(record, doc))
    assert _verdict(unknown).startswith("No PIO verdict: detection is not available")


def test_a_bare_record_renders_with_reasons_for_every_missing_section(record: LogRecord) -> None:
    html = render_report(ReportInput(record=record))
    assert html.count("not available:") >= 8
    assert "<svg" in html  # the time histories are drawn from the record alone
    assert 'id="data-quality"' not in html


def test_damage_banner_lists_the_ledger(record: LogRecord) -> None:
    damaged = LogRecord(
        file=record.file,
        format=record.format,
        signals=record.signals,
        duration_s=record.duration_s,
        diagnostics=(
            Diagnostic("bad-frames", "17 frames failed their checksum", 17, offset=4096),
            Diagnostic("note", "a note, not damage", damage=False),
        ),
    )
    html = render_report(report_input_from_result(damaged, analysis_doc()))
    banner = html[
        html.index('id="data-quality"') : html.index("</div>", html.index('id="data-quality"'))
    ]
    assert "17 frames failed their checksum" in banner
    assert "first at byte 4096" in banner
    assert "a note, not damage" not in banner


def test_roll_axis_uses_the_roll_signals() -> None:
    hist = pio_history(duration_s=30.0, rate_hz=20.0)
    sig = {k.replace("pitch", "roll").replace("elevator", "aileron"): v for k, v in hist.signals.items()}
    rec = record_from_history(type(hist)(time_s=hist.time_s, signals=sig))
    html = render_report(report_input_from_result(rec, analysis_doc(axis="roll")))
    assert "Roll attitude [deg]" in html
    assert "Pitch attitude" not in html


PILOT = Pilot(kp=0.6, tl_s=0.49, ti_s=0.6, tau_s=0.18)
VEHICLE = vehicle_fit((29.1, 126.585), (1.0, 7.3, 25.6), 0.17, actuator_time_constant_s=0.076)


def test_pilot_and_vehicle_responses_match_closed_forms() -> None:
    w = np.array([0.3, 1.0, 2.8, 10.0])
    s = 1j * w
    wp = 0.6 * (0.49 * s + 1) / (0.6 * s + 1) * np.exp(-0.18 * s)
    np.testing.assert_allclose(pilot_response(PILOT, w), wp, rtol=1e-10)
    wv = (
        np.exp(-0.17 * s)
        / (0.076 * s + 1)
        * np.polyval([29.1, 126.585], s)
        / np.polyval([1, 7.3, 25.6], s)
        / s
    )
    np.testing.assert_allclose(vehicle_attitude_response(VEHICLE, w), wv, rtol=1e-10)


def test_pcd_describing_function_matches_a_time_simulation() -> None:
    """First harmonic of k|x|sign(Wx) from a scipy simulation of W, against the DF the report draws."""
    t1, t2, w = 0.8, 0.35, 2.8
    period = 2 * math.pi / w
    t = np.linspace(0.0, 30 * period, 30 * 2000, endpoint=False)
    x = np.sin(w * t)
    _, wx, _ = signal.lsim(([t1, 1.0], [t2, 1.0]), x, t)
    y = np.abs(x) * np.sign(wx)
    last = t >= 20 * period  # steady state
    basis = np.column_stack([np.sin(w * t[last]), np.cos(w * t[last])])
    (b, a), *_ = np.linalg.lstsq(basis, y[last], rcond=None)
    n = pcd_df(np.array([w]), t1, t2, 1.0)[0]
    assert abs(n - (b + 1j * a)) < 5e-3
    # method.md section 5: gain about 0.98, phase lead about 5 deg near 2.8 rad/s
    assert abs(abs(n) - 0.98) < 0.02
    assert 3.0 < math.degrees(np.angle(n)) < 7.0


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=1, max_size=3000),
    st.integers(min_value=1, max_value=200),
)
def test_minmax_reduction_keeps_every_extreme(values: list[float], buckets: int) -> None:
    y = np.asarray(values)
    x = np.arange(y.size, dtype=float)
    xr, yr = reduce_minmax(x, y, buckets)
    assert yr.max() == y.max()
    assert yr.min() == y.min()
    assert np.all(np.diff(xr) >= 0)
    assert xr.size <= max(y.size, 2 * buckets)


def test_typical_report_size_is_modest(record: LogRecord) -> None:
    html = render_report(report_input_from_result(record, analysis_doc()))
    assert len(html.encode()) < 400_000


def test_pilot_fit_replays_a_known_pilot_on_the_logged_error() -> None:
    """Stick made by a discretised pilot (scipy cont2discrete + dlsim), then replayed by the report."""
    from parsers import Signal
    from pio_inspect.report.derive import pilot_fit

    dt = 0.02
    t = np.arange(0.0, 40.0, dt)
    target = np.deg2rad(3.0) * (np.sin(0.7 * t) + 0.5 * np.sin(1.9 * t + 1.0))
    pitch = 0.8 * target + np.deg2rad(0.5) * np.sin(3.1 * t)
    error = target - pitch
    num, den, _ = signal.cont2discrete(([0.6 * 0.49, 0.6], [0.6, 1.0]), dt, method="bilinear")
    _, lin = signal.dlsim((np.ravel(num), den, dt), error)
    delay = round(0.18 / dt)
    stick = np.concatenate([np.zeros(delay), np.ravel(lin)[:-delay]])
    rec = LogRecord(
        file="f.csv",
        format="csv",
        signals={
            "stick_pitch": Signal("stick_pitch", t, stick, "1", "s"),
            "pitch": Signal("pitch", t, pitch, "rad", "p"),
            "pitch_target": Signal("pitch_target", t, target, "rad", "t"),
        },
        duration_s=float(t[-1]),
    )
    fit, why = pilot_fit(rec, Pilot(0.6, 0.49, 0.6, 0.18), VEHICLE, window_s=(5.0, 35.0))
    assert fit is not None, why
    vaf = 1 - np.var(fit.measured - fit.model) / np.var(fit.measured)
    assert vaf > 0.99
    assert fit.time_s[0] >= 5.0
    assert fit.time_s[-1] <= 35.0


def test_whatif_replay_comes_from_the_simulator_runs(record: LogRecord) -> None:
    from pio_inspect.config import load_model_config
    from pio_inspect.report.from_result import replay_from_whatif
    from pio_inspect.sim import whatif

    cfg = load_model_config(Path(__file__).resolve().parents[1] / "docs" / "examples" / "paper_uav.toml")
    res = whatif(cfg, dt_s=0.005, duration_s=10.0)
    replay = replay_from_whatif(res)
    assert replay is not None
    assert res.with_pcd is not None
    np.testing.assert_array_equal(replay.without_pcd_rad, res.without_pcd.pitch_rad)
    np.testing.assert_array_equal(replay.with_pcd_rad, res.with_pcd.pitch_rad)
    html = render_report(report_input_from_result(record, analysis_doc(), whatif_result=res))
    assert 'id="whatif"' in html
    assert "What-if replay: pitch attitude with and without the PCD" in html


def test_unsupported_detection_is_not_reported_as_no_pio(record: LogRecord) -> None:
    reason = "the log's 4 Hz cannot resolve the 1-10 rad/s PIO band"
    doc = analysis_doc(episodes=[], detection={"supported": False, "reason": reason})
    html = render_report(report_input_from_result(record, doc))
    assert _verdict(html) == f"No PIO verdict: detection is not available ({reason})."


def test_whatif_that_does_not_reproduce_the_pio_says_so(record: LogRecord) -> None:
    doc = analysis_doc()
    doc["whatif"]["without_pcd"]["pio"] = False
    html = render_report(report_input_from_result(record, doc))
    assert "does not reproduce" in html
    assert "falls to" not in html
    doc["whatif"]["without_pcd"]["pio"] = True
    html = render_report(report_input_from_result(record, doc))
    assert "the amplitude falls to 30% of that without it" in html


def test_bandwidth_chart_of_a_delayed_integrator_matches_its_closed_form() -> None:
    """Rate = exp(-tau s): phase -90 - omega tau, so omega_180 = pi/(2 tau), omega_BW = pi/(4 tau)
    (the -135 deg and the +6 dB frequencies coincide) and tau_p = tau / 2."""
    from pio_inspect.report.derive import bandwidth_chart

    tau = 0.1
    chart = bandwidth_chart(vehicle_fit((1.0,), (1.0,), tau))
    assert chart.applicable
    assert chart.w_bw_rad_s == pytest.approx(math.pi / (4 * tau), rel=1e-4)
    assert chart.tau_p_s == pytest.approx(tau / 2, rel=1e-4)
    # and the report draws it with its Level boundaries
    html = render_report(
        ReportInput(
            record=record_from_history(pio_history(duration_s=20.0, rate_hz=10.0)),
            vehicle_model=vehicle_fit((1.0,), (1.0,), tau),
        )
    )
    assert 'id="bandwidth"' in html
    assert "Level 1 boundary" in html


def test_pilot_without_a_loop_says_the_crossover_is_unknown(record: LogRecord) -> None:
    doc = analysis_doc(vehicle_model=None)
    doc["pilot_model"] = dict(doc["pilot_model"], crossover_rad_s=None, phase_margin_deg=None)
    html = render_report(report_input_from_result(record, doc))
    assert "The loop&#39;s crossover is unknown" in html
    assert "n/a°" not in html


_json = st.recursive(
    st.none() | st.booleans() | st.floats() | st.integers(-(10**6), 10**6) | st.text(max_size=20),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=12), inner, max_size=4),
    max_leaves=12,
)
_KEYS = [
    "axis",
    "pilot_model",
    "vehicle_model",
    "rate_saturation",
    "episodes",
    "detection",
    "whatif",
    "diagnostics",
]


@settings(max_examples=40, deadline=None)
@given(st.dictionaries(st.sampled_from(_KEYS), _json, max_size=8), st.data())
def test_any_partial_or_malformed_document_renders(doc: dict[str, object], data: st.DataObject) -> None:
    """Whatever the analysis document holds, the report renders (missing parts: not available)."""
    base = analysis_doc()
    # mix valid sections with garbage ones
    for key in data.draw(st.lists(st.sampled_from(_KEYS[1:]), max_size=4, unique=True)):
        if key in base:
            doc.setdefault(key, base[key])
    # and break single fields of the valid sections
    for _ in range(data.draw(st.integers(0, 3))):
        sections = [k for k, v in doc.items() if isinstance(v, dict) and v]
        if not sections:
            break
        sec = data.draw(st.sampled_from(sections))
        field = data.draw(st.sampled_from(sorted(doc[sec])))
        doc[sec] = dict(doc[sec], **{field: data.draw(_json)})
    if (
        isinstance(doc.get("episodes"), list)
        and doc["episodes"]
        and isinstance(doc["episodes"][0], dict)
        and doc["episodes"][0]
    ):
        ep = doc["episodes"][0]
        doc["episodes"] = [dict(ep, **{data.draw(st.sampled_from(sorted(ep))): data.draw(_json)})]
    rec = record_from_history(pio_history(duration_s=12.0, rate_hz=10.0))
    html = render_report(report_input_from_result(rec, doc))
    assert html.startswith("<!DOCTYPE html>")
    assert 'id="verdict"' in html


def test_pilot_windows_are_drawn_one_dot_each(record: LogRecord) -> None:
    windows = [
        {"window_s": [a, a + 30.0], "kp": 0.5 + 0.01 * a, "confidence": c}
        for a, c in ((0.0, "high"), (15.0, "medium"), (30.0, "low"), (45.0, "low"))
    ]
    html = render_report(report_input_from_result(record, analysis_doc(pilot_windows=windows)))
    box = html[html.index('id="pilot-windows"') : html.index("</svg>", html.index('id="pilot-windows"'))]
    # 4 window dots plus 3 legend dots (high, medium, low)
    assert box.count("<circle") == 4 + 3
    assert "low confidence" in box


def test_pilot_fit_is_well_conditioned_when_the_lag_is_far_below_the_sample_interval() -> None:
    """TI = 1 ms at 50 Hz (an identification at its bound): compare with a 2 kHz discretised pilot."""
    import warnings

    from parsers import Signal
    from pio_inspect.report.derive import pilot_fit

    kp, tl, ti, tau = 1.7, 0.43, 0.001, 0.2
    fine = 0.0005
    tf_ = np.arange(0.0, 30.0, fine)
    target = np.deg2rad(3.0) * (np.sin(0.9 * tf_) + 0.4 * np.sin(2.3 * tf_))
    pitch = 0.7 * target
    num, den, _ = signal.cont2discrete(([kp * tl, kp], [ti, 1.0]), fine, method="bilinear")
    _, lin = signal.dlsim((np.ravel(num), den, fine), target - pitch)
    d = round(tau / fine)
    stick = np.concatenate([np.zeros(d), np.ravel(lin)[:-d]])
    step = 40  # log at 50 Hz
    t = tf_[::step]
    rec = LogRecord(
        file="f.csv",
        format="csv",
        signals={
            "stick_pitch": Signal("stick_pitch", t, stick[::step], "1", "s"),
            "pitch": Signal("pitch", t, pitch[::step], "rad", "p"),
            "pitch_target": Signal("pitch_target", t, target[::step], "rad", "t"),
        },
        duration_s=float(t[-1]),
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fit, why = pilot_fit(rec, Pilot(kp, tl, ti, tau), None, window_s=(5.0, 25.0))
    assert fit is not None, why
    assert 1 - np.var(fit.measured - fit.model) / np.var(fit.measured) > 0.98
