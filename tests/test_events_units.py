"""Flight events on hand-made records: the rules one at a time, with numbers known by construction."""

from __future__ import annotations

import math

import numpy as np
import pytest

from parsers import LogRecord, Signal
from pio_inspect.clock import Clock
from pio_inspect.events import EventsConfig, find_flight_events
from pio_inspect.report import render_report
from pio_inspect.report.from_result import report_input_from_result

DEG = math.pi / 180.0


def _record(
    t: np.ndarray,
    pitch_deg: np.ndarray,
    desired_deg: np.ndarray,
    *,
    params: dict[str, float] | None = None,
    armed: tuple[tuple[float, float], ...] = ((0.0, 1.0),),
    fmt: str = "ardupilot-bin",
    roll_deg: np.ndarray | None = None,
    roll_desired_deg: np.ndarray | None = None,
    source: str = "ATT.Pitch",
) -> LogRecord:
    sigs = {
        "pitch": Signal("pitch", t, pitch_deg * DEG, "rad", source),
        "pitch_desired": Signal("pitch_desired", t, desired_deg * DEG, "rad", "ATT.DesPitch"),
    }
    if roll_deg is not None and roll_desired_deg is not None:
        sigs["roll"] = Signal("roll", t, roll_deg * DEG, "rad", "ATT.Roll")
        sigs["roll_desired"] = Signal("roll_desired", t, roll_desired_deg * DEG, "rad", "ATT.DesRoll")
    at, av = zip(*armed, strict=True)
    sigs["armed"] = Signal(
        "armed", np.asarray(at, dtype=float), np.asarray(av, dtype=float), "1", "EV.Id"
    )
    return LogRecord("x.bin", fmt, sigs, parameters=params or {}, duration_s=float(t[-1]))  # type: ignore[arg-type]


T = np.arange(0.0, 60.0, 0.1)


def _step(a: float, b: float, value: float) -> np.ndarray:
    return np.where((a <= T) & (b > T), value, 0.0)


def test_tracking_thresholds_and_the_minimum_time() -> None:
    # 7 deg off for 0.5 s: a warning; 12 deg for 0.5 s: a failure; 12 deg for 0.2 s: nothing
    desired = _step(10.0, 10.5, 7.0) + _step(20.0, 20.5, 12.0) + _step(30.0, 30.2, 12.0)
    fe = find_flight_events(_record(T, np.zeros_like(T) + 0.3 * np.sin(T), desired))
    track = fe.of_kind("attitude_tracking")
    assert [(round(e.start_s, 1), e.severity) for e in track] == [(10.0, "warn"), (20.0, "fail")]
    assert track[1].evidence["max_error_deg"] == pytest.approx(12.0, abs=0.35)


def test_disarmed_stretches_never_count() -> None:
    desired = _step(10.0, 12.0, 15.0) + _step(40.0, 42.0, 15.0)
    rec = _record(T, 0.3 * np.sin(T), desired, armed=((0.0, 0.0), (30.0, 1.0)))
    track = find_flight_events(rec).of_kind("attitude_tracking")
    assert [round(e.start_s, 1) for e in track] == [40.0]


def test_an_autopilot_log_without_arming_has_no_events() -> None:
    rec = _record(T, 0.3 * np.sin(T), _step(10.0, 12.0, 15.0))
    rec = LogRecord(rec.file, rec.format, {k: v for k, v in rec.signals.items() if k != "armed"})
    fe = find_flight_events(rec)
    assert fe.events == ()
    assert any("no armed state" in n for n in fe.notes)


def test_the_error_is_wrapped_at_180_deg() -> None:
    roll = np.where(T > 30.0, -178.0, 0.0)
    des = np.where(T > 30.0, 179.0, 0.0)
    fe = find_flight_events(
        _record(T, 0.3 * np.sin(T), np.zeros_like(T), roll_deg=roll, roll_desired_deg=des)
    )
    assert fe.of_kind("attitude_tracking") == ()  # 3 deg apart, not 357
    # armed to its last sample, nothing says it landed: the log ends in flight
    assert [e.kind for e in fe.events] == ["log_ends_in_flight"]


def test_a_commanded_large_attitude_is_not_a_loss_of_control() -> None:
    desired = _step(20.0, 25.0, 45.0)  # beyond ANGLE_MAX 35 deg, commanded
    pitch = np.convolve(desired, np.ones(3) / 3, mode="same")  # followed a sample late
    fe = find_flight_events(_record(T, pitch, desired, params={"ANGLE_MAX": 3500.0}))
    assert fe.loss_of_control is None
    assert fe.angle_max_source == "ANGLE_MAX 3500 cdeg"


def test_beyond_the_limit_while_commanded_inside_is_a_loss_of_control() -> None:
    # the command stays at 10 deg; the attitude runs away past 35 + 15 deg from 40 s
    desired = np.full_like(T, 10.0)
    pitch = np.where(T < 40.0, 10.0, 10.0 + 30.0 * (T - 40.0))
    pitch = np.clip(pitch, -170.0, 170.0)
    fe = find_flight_events(_record(T, pitch, desired, params={"ANGLE_MAX": 3500.0}))
    loc = fe.loss_of_control
    assert loc is not None
    # control was lost where the error first rose through 5 deg: 40.2 s (10 + 30 * 0.2 = 16 deg)
    assert loc.start_s == pytest.approx(40.2, abs=0.05)
    assert loc.evidence["recovered"] is False


def test_a_missing_angle_max_falls_back_to_the_stated_default() -> None:
    fe = find_flight_events(_record(T, np.zeros_like(T), np.zeros_like(T)))
    assert fe.angle_max_rad == pytest.approx(30.0 * DEG)
    assert any("default 30 deg (the log has no ANGLE_MAX)" in n for n in fe.notes)


def test_no_event_spans_missing_samples() -> None:
    """The reader left out damaged samples (a 3 s hole): an error on both sides is two stretches,
    and a departure cannot be made of samples on either side of the hole."""
    keep = (T < 20.0) | (T >= 23.0)
    t = T[keep]
    desired = np.where((t > 19.45) & (t < 23.35), 30.0, 0.0)
    fe = find_flight_events(_record(t, np.sin(t), desired), config=EventsConfig())
    assert fe.loss_of_control is None
    track = fe.of_kind("attitude_tracking")
    assert len(track) == 2
    assert all(not (e.start_s < 20.0 < 23.0 < e.end_s) for e in track)
    assert any("gap(s) longer than 0.5 s" in n for n in fe.notes)


def test_the_clock() -> None:
    c = Clock(11.459, "boot clock (TimeMS)")
    assert c.at(82.7) == "82.7 s (log 94.2 s)"
    assert c.span(1.0, 2.0) == "1.0-2.0 s (log 12.5-13.5 s)"
    log = Clock(11.459, "boot clock (TimeMS)", "log")
    assert log.at(82.7) == "94.2 s"
    assert log.value(0.0) == pytest.approx(11.459)
    assert Clock(0.0).at(5.0) == "5.0 s"  # the log's clock is t itself
    assert Clock(None).header() == ""


def test_evidence_from_the_log_reaches_the_report_escaped() -> None:
    desired = _step(20.0, 20.5, 12.0)
    rec = _record(T, 0.3 * np.sin(T), desired, source="<script>alert(1)</script>")
    fe = find_flight_events(rec)
    assert fe.events
    doc = {"axis": "pitch", "flight_events": [e.to_dict() for e in fe.events], "time_origin_s": 5.0}
    html = render_report(report_input_from_result(rec, doc))
    assert "<script>alert(1)</script>" not in html
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in html
    assert 'id="flight-events"' in html


def test_a_recovered_departure_and_a_second_one() -> None:
    desired = np.zeros_like(T)
    pitch = np.sin(T) + _step(20.0, 22.0, 40.0) + _step(40.0, 43.0, -40.0)
    fe = find_flight_events(_record(T, pitch, desired, params={"ANGLE_MAX": 3000.0}))
    locs = fe.of_kind("loss_of_control")
    assert [round(e.start_s, 1) for e in locs] == [20.0, 40.0]
    assert locs[0].evidence["recovered"] is True
    assert locs[0].end_s == pytest.approx(22.0, abs=0.15)


@pytest.mark.parametrize("kind", ["same", "equal copy", "duplicates", "nan", "other"])
def test_flying_at_on_its_own_times_equals_the_search(kind: str) -> None:
    """flying_at's shortcut (the mask's own strictly increasing times: the mask itself) gives
    what the search, its reference, gives; repeated or NaN times, or other times, take the search."""
    from pio_inspect.events.runs import flying_at, flying_by_search

    rng = np.random.default_rng(5)
    ft = np.cumsum(rng.uniform(0.01, 0.03, 500))
    if kind == "duplicates":
        ft[100:104] = ft[100]
    if kind == "nan":
        ft[7] = np.nan
    fly = rng.uniform(size=ft.size) > 0.3
    t = {"same": ft, "other": ft[::2] + 0.005}.get(kind, ft.copy())
    got = flying_at(t, ft, fly)
    assert got.dtype == bool
    assert got is not fly
    assert np.array_equal(got, flying_by_search(t, ft, fly))
