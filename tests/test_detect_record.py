"""Detection on log records (units, stick sense, refusals) and ``analyse`` end to end.

The simulated sessions come from the closed-loop simulator with known pilot gains: the paper's UAV
with its 6 deg/s rate limit, a pilot at the calm gain (stable loop) who tightens up to the paper's
gain (the loop oscillates: a PIO). The shipped sample logs carry their truth in JSON beside them.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import signal as sps

from parsers import LogRecord, Signal
from pio_inspect.cli import main
from pio_inspect.config import load_model_config
from pio_inspect.detect import DetectConfig, detect_in_record, estimate_stick_sign
from pio_inspect.detect.features import SampledSignal
from pio_inspect.sim import GainSchedule, Remnant, simulate

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "sample_logs"
REAL = ROOT.parent / "shared" / "real_logs"
DEG = math.pi / 180


def _record(full_scale_rad: float, sense: float, tighten: bool) -> LogRecord:
    cfg = load_model_config(ROOT / "docs" / "examples" / "paper_uav.toml")
    dt = 0.002
    t = np.arange(0.0, 90.0 + dt / 2, dt)
    target = 2 * DEG * np.sin(0.31 * t) + 1.2 * DEG * np.sin(0.73 * t)
    kp = cfg.pilot.kp
    schedule = GainSchedule((0.0, 30.0, 38.0), (0.25 / kp, 0.25 / kp, 1.0 if tighten else 0.25 / kp))
    r = simulate(
        cfg,
        use_pcd=False,
        dt_s=dt,
        target_rad=target,
        remnant=Remnant(0.2 * DEG, 5.0, seed=3),
        gain_schedule=schedule,
    )
    k = slice(None, None, 10)  # a 50 Hz log
    ts = r.time_s[k]
    return LogRecord(
        file="sim",
        format="csv",
        signals={
            "stick_pitch": Signal(
                "stick_pitch", ts, sense * r.pilot_out_rad[k] / full_scale_rad, "1", "sim"
            ),
            "pitch": Signal("pitch", ts, r.pitch_rad[k], "rad", "sim"),
        },
        duration_s=float(ts[-1]),
    )


@pytest.fixture(scope="module")
def pio_record() -> LogRecord:
    return _record(10 * DEG, 1.0, tighten=True)


def test_simulated_pio_is_found_after_the_pilot_tightens(pio_record: LogRecord) -> None:
    r = detect_in_record(pio_record)
    assert r.supported
    assert r.stick_sign == 1.0
    assert r.episodes
    assert all(e.start_s > 30.0 for e in r.episodes)  # nothing before the gain rose
    # the simulated oscillation waxes and wanes with the task; most of the high-gain part is found
    covered = sum(min(e.end_s, 90.0) - max(e.start_s, 38.0) for e in r.episodes)
    assert covered > 0.6 * (90.0 - 38.0)
    assert all(2.0 < e.frequency_rad_s < 3.5 for e in r.episodes)


def test_calm_pilot_gives_no_episode() -> None:
    assert detect_in_record(_record(10 * DEG, 1.0, tighten=False)).episodes == ()


def test_reversed_stick_sense_is_found_and_undone() -> None:
    rec = _record(10 * DEG, -1.0, tighten=True)
    r = detect_in_record(rec)
    assert r.stick_sign == -1.0
    assert r.episodes
    # forcing the wrong sense moves the lag by 180 deg: the phase test then rejects the episode
    wrong = detect_in_record(rec, stick_sign=1.0)
    assert all(e.duration_s < 10.0 for e in wrong.episodes)


def test_missing_signal_is_named() -> None:
    rec = LogRecord(file="x", format="csv", signals={})
    r = detect_in_record(rec)
    assert not r.supported
    assert "stick_pitch" in r.reason
    assert "pitch" in r.reason


def test_stick_that_never_moves_is_refused(pio_record: LogRecord) -> None:
    s = pio_record.signals["stick_pitch"]
    flat = Signal("stick_pitch", s.time_s, np.zeros_like(s.values), "1", "x")
    rec = LogRecord(file="x", format="csv", signals={**pio_record.signals, "stick_pitch": flat})
    r = detect_in_record(rec)
    assert not r.supported
    assert "never moves" in r.reason


def test_roll_through_180_deg_is_unwrapped(pio_record: LogRecord) -> None:
    p = pio_record.signals["pitch"]
    wrapped = (p.values + math.pi - 0.01) % (2 * math.pi) - math.pi  # sits right at the +-pi seam
    sig = {
        "stick_roll": pio_record.signals["stick_pitch"],
        "roll": Signal("roll", p.time_s, wrapped, "rad", "x"),
    }
    rec = LogRecord(file="x", format="csv", signals=sig)
    a = detect_in_record(rec, axis="roll")
    b = detect_in_record(pio_record)
    assert [round(e.start_s) for e in a.episodes] == [round(e.start_s) for e in b.episodes]


def test_default_full_scale_is_documented_in_the_config() -> None:
    assert DetectConfig().stick_full_scale_rad == pytest.approx(10 * DEG)


# ----------------------------------------------------------------------------- analyse end to end
def _truth(name: str) -> dict[str, object]:
    return json.loads((SAMPLES / f"{name}.truth.json").read_text(encoding="utf-8"))


@pytest.mark.skipif(not (SAMPLES / "pio_flight.csv").exists(), reason="sample logs absent")
def test_analyse_sample_pio_flight_end_to_end(tmp_path: Path) -> None:
    out = tmp_path / "a.json"
    status = main(["analyse", str(SAMPLES / "pio_flight.csv"), "--json", str(out), "--fail-on-pio"])
    assert status == 4
    doc = json.loads(out.read_text(encoding="utf-8"))
    truth = _truth("pio_flight")
    sched = truth["kp_schedule"]
    assert isinstance(sched, dict)
    # the pilot is at the high gain between the second and fourth break points
    hi_start, hi_end = sched["times_s"][2], sched["times_s"][3]
    main_eps = [e for e in doc["episodes"] if e["end_s"] > hi_start and e["start_s"] < hi_end]
    assert main_eps
    e = max(main_eps, key=lambda e: e["end_s"] - e["start_s"])
    assert e["end_s"] - e["start_s"] > 20.0
    assert e["category"] == "II"  # the simulator logged rate saturation during it
    for key in ("start_s", "end_s", "frequency_rad_s", "amplitude_deg", "phase_deg", "severity"):
        assert key in e
    w = doc["whatif"]
    assert w is not None
    assert set(w) >= {"pcd", "without_pcd", "with_pcd", "suppression_ratio"}
    assert w["pcd"] == {"t1_s": 0.8, "t2_s": 0.35, "k": 1.0}


@pytest.mark.skipif(not (SAMPLES / "calm_flight.csv").exists(), reason="sample logs absent")
def test_analyse_calm_flight_has_no_pio(capsys: pytest.CaptureFixture[str]) -> None:
    status = main(
        ["analyse", str(SAMPLES / "calm_flight.csv"), "--fail-on-pio", "--no-whatif", "--window", "0"]
    )
    assert status == 0
    assert "PIO       none found" in capsys.readouterr().out


@pytest.mark.parametrize("bad", ["0.8", "a,b", "0.8,-1", "1,2,3,4", "nan,1"])
def test_bad_pcd_option_is_one_line(bad: str, capsys: pytest.CaptureFixture[str]) -> None:
    status = main(["analyse", str(SAMPLES / "calm_flight.csv"), "--pcd", bad])
    assert status == 2  # a usage error (interfaces.md)
    err = capsys.readouterr().err
    assert err.startswith("pio-inspect: error: --pcd")
    assert err.count("\n") == 1


@pytest.mark.real_logs
def test_real_log171_is_analysed_without_a_traceback(capsys: pytest.CaptureFixture[str]) -> None:
    log = REAL / "ardupilot-bin" / "log171.bin"
    if not log.exists():
        pytest.skip("shared real logs absent")
    status = main(["analyse", str(log), "--json", "-", "--window", "0"])
    assert status in (0, 3)
    doc = json.loads(capsys.readouterr().out)
    det = doc["detection"]
    assert det["supported"]  # ~10 Hz attitude and stick: Nyquist 31 rad/s covers the band
    assert det["nyquist_rad_s"] == pytest.approx(math.pi * 9.9, rel=0.02)


@pytest.mark.real_logs
def test_real_slow_telemetry_says_it_cannot_tell(capsys: pytest.CaptureFixture[str]) -> None:
    log = REAL / "mavlink-tlog" / "fs-batt.log"
    if not log.exists():
        pytest.skip("shared real logs absent")
    status = main(["analyse", str(log), "--json", "-", "--window", "0"])
    assert status in (0, 3)
    det = json.loads(capsys.readouterr().out)["detection"]
    assert not det["supported"]


def _calm_then_diverging(sense: float, pio_s: float) -> tuple[SampledSignal, SampledSignal]:
    """60 s of quiet tracking, then a PIO growing to 20 deg that the log ends in the middle of.

    In the calm part the stick commands the attitude's rate (1 /s, in the stick's ``sense``);
    in the PIO the pilot pushes in anti-phase with the attitude (at 3 rad/s, 1/3 of its swing).
    """
    t = np.arange(0.0, 60.0 + pio_s, 0.02)
    cmd = 0.1 * DEG * (np.sin(0.31 * t) + 0.6 * np.sin(0.73 * t + 1.0) + 0.4 * np.sin(0.17 * t + 2))
    tp = np.clip(t - 60.0, 0.0, None)
    grow = np.where(t >= 60.0, 0.5 * DEG * np.exp(math.log(20.0 / 0.5) / pio_s * tp), 0.0)
    att = np.cumsum(cmd) * 0.02 + grow * np.cos(3.0 * tp)
    stick = sense * (cmd - grow / 3.0 * np.cos(3.0 * tp))
    return SampledSignal(t, stick), SampledSignal(t, att)


def _whole_log_correlation(stick: SampledSignal, att: SampledSignal) -> float:
    """The low-passed (1 rad/s) stick's correlation with the attitude's rate over the whole log."""
    t = np.arange(0.0, stick.time_s[-1], 0.05)
    x = np.interp(t, stick.time_s, stick.values)
    y = np.gradient(np.interp(t, att.time_s, att.values), t)
    sos = sps.butter(2, 1.0 / (2 * math.pi), fs=20.0, output="sos")
    xf = sps.sosfiltfilt(sos, x - x.mean())
    yf = sps.sosfiltfilt(sos, y - y.mean())
    return float(np.corrcoef(xf, yf)[0, 1])


@pytest.mark.parametrize("sense", [1.0, -1.0])
@pytest.mark.parametrize("pio_s", [20.0, 20.2, 21.0])
def test_stick_sense_survives_a_diverging_pio_at_the_end(sense: float, pio_s: float) -> None:
    stick, att = _calm_then_diverging(sense, pio_s)
    # the trap works: over the whole log the last swing outweighs the calm flight
    assert _whole_log_correlation(stick, att) * sense < 0
    assert estimate_stick_sign(stick, att) == sense
    rec = LogRecord(
        file="x",
        format="csv",
        signals={
            "stick_pitch": Signal("stick_pitch", stick.time_s, stick.values, "rad", "x"),
            "pitch": Signal("pitch", att.time_s, att.values, "rad", "x"),
        },
        duration_s=float(att.time_s[-1]),
    )
    assert detect_in_record(rec).stick_sign == sense


def test_stick_sense_of_a_tied_vote_is_not_told() -> None:
    # 30 s where positive stick raises the attitude, then 30 s where it lowers it: two votes each way
    t = np.arange(0.0, 70.0, 0.02)
    cmd = 2 * DEG * (np.sin(0.31 * t) + 0.6 * np.sin(0.73 * t + 1.0))
    sense = np.where(t < 35.0, 1.0, -1.0)
    att = np.cumsum(sense * cmd) * 0.02
    assert estimate_stick_sign(SampledSignal(t, cmd), SampledSignal(t, att)) is None
    first = t < 35.0
    assert (
        estimate_stick_sign(SampledSignal(t[first], cmd[first]), SampledSignal(t[first], att[first]))
        == 1.0
    )


def test_a_stick_with_no_valid_sample_is_no_stick_recorded(pio_record: LogRecord) -> None:
    """RC values of 0 or 'unused' throughout (the readers make them NaN): no stick was recorded,
    which is not a pilot who never moved it."""
    s = pio_record.signals["stick_pitch"]
    empty = Signal("stick_pitch", s.time_s, np.full_like(s.values, np.nan), "1", "x")
    rec = LogRecord(file="x", format="csv", signals={**pio_record.signals, "stick_pitch": empty})
    r = detect_in_record(rec)
    assert not r.supported
    assert "no stick was recorded" in r.reason
    assert "never moves" not in r.reason
