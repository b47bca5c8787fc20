"""log171.bin's flight events against dronekit-la's findings on the same log (its expected JSON).

dronekit-la is an independent tool (C++, its own DataFlash reader); its ``log171.bin-expected-json``
lists, on the log's boot clock in microseconds, the attitude-control WARN/FAIL windows, the motors
it saw clipping in them, a crash and a truncated log. The windows are converted to t = 0 with the
record's ``time_origin_s`` and compared one by one. Where we disagree, the test says why and checks
our side against the raw ATT/RCOU values (docs/events.md lists the same disagreements):

- its "Max-Delta" of 348.5 and 336.3 deg in the tumble is a roll angle compared across +-180 deg
  without wrapping (-173.96 deg achieved against 174.56 deg desired is 11.5 deg apart);
- its Crash Test fires at 229.0 s and 238.8 s of the boot clock on attitudes past ANGLE_MAX that
  were commanded (desired within 5 deg): a commanded large attitude is not a crash; our loss of
  control starts at 239.08 s, where the achieved attitude leaves the desired one;
- its motor clipping marks more motors than ours: its own bands (it calls a motor high within 5 %
  of RCn_MAX, 1805 us; we use the mixer's top, MOT_THST_MAX 0.94 of RC3's range, 1846 us, and its
  floor THR_MIN, 1117 us, for low).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from parsers import LogRecord, read_log
from pio_inspect.events import FlightEvent, FlightEvents, find_flight_events

LOG171 = Path(__file__).resolve().parents[2] / "shared" / "real_logs" / "ardupilot-bin" / "log171.bin"
EXPECTED = LOG171.with_name("log171.bin-expected-json")
#: One ATT sample (10 Hz): dronekit-la's windows open and close on ATT samples as ours do. [s]
ONE_SAMPLE_S = 0.101


def _need() -> None:
    if not (LOG171.is_file() and EXPECTED.is_file()):
        pytest.skip("the shared real logs are not available")


@pytest.fixture(scope="module")
def record() -> LogRecord:
    _need()
    return read_log(LOG171)


@pytest.fixture(scope="module")
def events(record: LogRecord) -> FlightEvents:
    return find_flight_events(record)


@pytest.fixture(scope="module")
def expected() -> dict[str, object]:
    _need()
    doc = json.loads(EXPECTED.read_text(encoding="utf-8"))
    assert isinstance(doc, dict)
    return doc


def _windows(expected: dict[str, object], origin: float) -> list[dict[str, object]]:
    tests = expected["tests"]
    assert isinstance(tests, dict)
    out = []
    for r in tests["Attitude Control"]["results"]:
        ev = r["evidence"]
        delta = float(
            next(re.findall(r"Max-Delta=([\d.]+)", e)[0] for e in ev if e.startswith("Max-Delta"))
        )
        motors = {
            (int(m.group(1)), m.group(2))
            for e in ev
            if (m := re.match(r"Motor (\d) clipping (low|high)", e))
        }
        out.append(
            {
                "start": r["timestamp_start"] * 1e-6 - origin,
                "end": r["timestamp_stop"] * 1e-6 - origin,
                "severity": r["status"].lower(),
                "delta": delta,
                "motors": motors,
            }
        )
    return out


def _motors(e: FlightEvent) -> set[tuple[int, str]]:
    names = e.evidence.get("motors_clipping", [])
    assert isinstance(names, list)
    out = set()
    for n in names:
        m = re.match(r"motor (\d) (low|high)", str(n))
        assert m, n
        out.add((int(m.group(1)), m.group(2)))
    return out


def test_the_log_clock(record: LogRecord) -> None:
    # the first ATT/RATE/RCIN/RCOU record is at TimeMS 11459 (SOURCES: ATT runs from 11.5 s)
    assert record.time_origin_s == pytest.approx(11.459, abs=1e-9)


def test_attitude_tracking_windows_match_dronekit_la_one_by_one(
    record: LogRecord, events: FlightEvents, expected: dict[str, object]
) -> None:
    assert record.time_origin_s is not None
    theirs = _windows(expected, record.time_origin_s)
    ours = list(events.of_kind("attitude_tracking"))
    assert len(theirs) == 34
    assert len(ours) == len(theirs)
    for dk, e in zip(theirs, ours, strict=True):
        assert e.start_s == pytest.approx(dk["start"], abs=ONE_SAMPLE_S / 2)
        if dk is theirs[-1]:
            # open at the end of the log: dronekit-la closes it at the log's last record (RCOU,
            # 254.071 s), we at the last attitude sample (ATT, 253.981 s)
            assert dk["end"] == pytest.approx(record.duration_s, abs=0.02)
            assert e.end_s == pytest.approx(float(record.signals["pitch"].time_s[-1]))
        else:
            assert e.end_s == pytest.approx(dk["end"], abs=ONE_SAMPLE_S / 2)
        assert e.severity == dk["severity"]
        ours_delta = e.evidence["max_error_deg"]
        assert isinstance(ours_delta, float)
        if dk["delta"] < 180.0:
            assert ours_delta == pytest.approx(dk["delta"], abs=0.02)
        else:
            # disagreement: dronekit-la compares roll across +-180 deg without wrapping
            assert ours_delta < 45.0
        dk_motors = dk["motors"]
        assert isinstance(dk_motors, set)
        mine = _motors(e)
        # every motor we call clipping, dronekit-la names too (it names more: wider bands)
        assert {n for n, _ in mine} <= {n for n, _ in dk_motors}
        assert {n for n, w in mine if w == "high"} <= {n for n, w in dk_motors if w == "high"}


def test_the_wrapped_roll_of_the_tumble(record: LogRecord) -> None:
    """At 239.18 s of the boot clock roll is -173.96 deg and desired roll 174.56 deg: 11.5 deg apart."""
    assert record.time_origin_s is not None
    roll, des = record.signals["roll"], record.signals["roll_desired"]
    i = int(np.argmin(np.abs(roll.time_s - (239.18 - record.time_origin_s))))
    a, d = math.degrees(roll.values[i]), math.degrees(des.values[i])
    assert (a, d) == (pytest.approx(-173.96, abs=0.01), pytest.approx(174.56, abs=0.01))
    assert abs((a - d + 180.0) % 360.0 - 180.0) == pytest.approx(11.48, abs=0.01)


def test_commanded_large_attitudes_are_not_a_loss_of_control(
    record: LogRecord, events: FlightEvents, expected: dict[str, object]
) -> None:
    """dronekit-la's Crash Test fires where the vehicle flew the large attitude it was asked for."""
    origin = record.time_origin_s
    assert origin is not None
    crash = expected["tests"]["Crash Test"]["results"]  # type: ignore[index]
    times = [r["timestamp"] * 1e-6 for r in crash]
    assert times == [pytest.approx(229.004), pytest.approx(238.777)]
    att = {n: record.signals[n] for n in ("pitch", "roll", "pitch_desired", "roll_desired")}
    for t_boot in (*times, 127.33):  # 127.3 s: the 41 deg nose-down pitch, commanded at -35 deg
        i = int(np.argmin(np.abs(att["pitch"].time_s - (t_boot - origin))))
        p, r = (math.degrees(att[n].values[i]) for n in ("pitch", "roll"))
        pd, rd = (math.degrees(att[n].values[i]) for n in ("pitch_desired", "roll_desired"))
        assert max(abs(p), abs(r)) > 35.0  # past ANGLE_MAX 3500 cdeg
        assert abs(p - pd) < 7.0
        assert abs(r - rd) < 7.0
    loc = events.loss_of_control
    assert loc is not None
    assert loc.start_s + origin > max(times)


def test_the_loss_of_control_starts_where_achieved_leaves_desired(
    record: LogRecord, events: FlightEvents, expected: dict[str, object]
) -> None:
    origin = record.time_origin_s
    assert origin is not None
    loc = events.loss_of_control
    assert loc is not None
    assert loc.severity == "fail"
    # dronekit-la's last FAIL windows open at 239.079 s of the boot clock
    assert loc.start_s + origin == pytest.approx(239.079, abs=ONE_SAMPLE_S)
    assert loc.evidence["recovered"] is False
    assert loc.end_s == pytest.approx(record.signals["pitch"].time_s[-1])
    assert loc.evidence["angle_max_source"] == "ANGLE_MAX 3500 cdeg"
    assert len(events.of_kind("loss_of_control")) == 1


def test_the_log_ends_in_flight_as_dronekit_la_says(events: FlightEvents) -> None:
    """dronekit-la: "Log ended while craft still flying" (Truncated Log FAIL)."""
    (end,) = events.of_kind("log_ends_in_flight")
    assert end.severity == "fail"
    assert end.evidence["armed_at_end"] is True
    assert end.evidence["landed_at_end"] is False


def test_motor_clipping_and_the_pinned_rate_controller(record: LogRecord, events: FlightEvents) -> None:
    origin = record.time_origin_s
    assert origin is not None
    sat = events.of_kind("control_saturation")
    motors = [e for e in sat if e.evidence.get("source") == "motors"]
    # the mixer's floor from the log's own parameters: RC3_MIN 1000 + THR_MIN 130/1000 of 900 us
    assert all(e.evidence["low_limit_us"] == pytest.approx(1117.0) for e in motors)
    # all four motors at the floor as the tumble begins (dronekit-la: motors 1-4 clipping low)
    tumble = [e for e in motors if abs(e.start_s + origin - 239.1) < 0.2]
    assert tumble
    assert set(tumble[0].evidence["clipping_low"]) == {f"motor {n}" for n in range(1, 5)}
    rcou = record.signals["motor_1"]
    i = (rcou.time_s > 239.1 - origin) & (rcou.time_s < 239.5 - origin)
    assert np.min(rcou.values[i]) == 1117.0
    pinned = [e for e in sat if str(e.evidence.get("source", "")).endswith("rate controller")]
    assert pinned
    assert all(e.start_s + origin > 239.0 for e in pinned)
    pout = record.signals["pitch_rate_out"]
    assert np.max(np.abs(pout.values)) == pytest.approx(1.0)  # RATE.POut at its +-5000 limit


def test_nothing_counts_before_the_vehicle_flies(record: LogRecord, events: FlightEvents) -> None:
    armed = record.signals["armed"]
    took_off = float(record.signals["landed"].time_s[-1])  # NOT_LANDED
    assert armed.values[-1] == 1.0
    assert took_off > float(armed.time_s[-1])
    assert all(e.start_s >= took_off for e in events.events)


def test_the_tumble_is_also_beyond_the_rate_envelope_and_still_starts_at_239_08(
    record: LogRecord,
) -> None:
    """Through the analysis (the detector's episodes given, every trigger on): one loss of
    control, still from 239.08 s of the boot clock. Its rates pass the envelope later: ACRO_RP_P 8
    is 8 x 45 = 360 deg/s at full stick (ArduCopter 3.3's ACRO), and RATE.P reads 1528.9 deg/s at
    239.181 s, the first sample past 1.5 x 360 deg/s."""
    from pio_inspect.analysis import AnalyseOptions, analyse_record

    origin = record.time_origin_s
    assert origin is not None
    res = analyse_record(record, AnalyseOptions(whatif=False))
    fe = res.flight_events
    assert fe is not None
    assert res.detection is not None
    assert res.detection.supported
    assert len(fe.of_kind("loss_of_control")) == 1
    loc = fe.loss_of_control
    assert loc is not None
    assert loc.start_s + origin == pytest.approx(239.079, abs=0.001)
    assert loc.evidence["triggers"] == ["attitude", "rates"]
    assert loc.evidence["rate_envelope_source"] == "ACRO_RP_P 8 (360 deg/s)"
    q = record.signals["pitch_rate"]
    i = int(np.argmin(np.abs(q.time_s - (239.181 - origin))))
    assert math.degrees(q.values[i]) == pytest.approx(1528.9, abs=0.05)
    assert loc.evidence["max_pitch_rate_deg_s"] == pytest.approx(1528.89, abs=0.01)
    # before the tumble no rate comes near 1.5 x 360 deg/s: the fastest, 281 deg/s at 238.98 s,
    # is the pitch-up the pilot commanded (desired 85.6 deg, achieved 85.8 deg)
    before = q.time_s < 239.0 - origin
    assert math.degrees(float(np.max(np.abs(q.values[before])))) < 300.0
