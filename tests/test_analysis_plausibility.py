"""Physical-range checks before the analysis: a unit mistake refuses, isolated outliers are dropped."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from parsers import LogRecord, Signal
from pio_inspect.analysis import AnalyseOptions, analyse_record
from pio_inspect.cli import main
from pio_inspect.errors import AnalysisError
from pio_inspect.plausibility import ATTITUDE_LIMIT_RAD, RATE_LIMIT_RAD_S, check_plausible

DEG = math.pi / 180


def _record(pitch: np.ndarray, rate: np.ndarray | None = None) -> LogRecord:
    t = np.arange(pitch.size) * 0.02
    sigs = {
        "stick_pitch": Signal("stick_pitch", t, 0.3 * np.sin(2.7 * t), "1", "test"),
        "pitch": Signal("pitch", t, pitch, "rad", "test.pitch_rad"),
    }
    if rate is not None:
        sigs["pitch_rate"] = Signal("pitch_rate", t, rate, "rad/s", "test.q")
    return LogRecord(file="flight.csv", format="csv", signals=sigs, duration_s=float(t[-1]))


def test_degrees_under_a_radian_header_refuse_with_the_fix() -> None:
    t = np.arange(3000) * 0.02
    rec = _record(20.0 * np.sin(2.7 * t))  # 20 "rad": degrees written as radians
    with pytest.raises(AnalysisError) as info:
        analyse_record(rec, AnalyseOptions(whatif=False))
    msg = str(info.value)
    assert msg.startswith("flight.csv: pitch reaches 20 rad")
    assert "pitch_deg" in msg


def test_rate_in_degrees_per_second_refuses() -> None:
    t = np.arange(3000) * 0.02
    rate = 60.0 * np.cos(2.7 * t)  # deg/s read as rad/s
    with pytest.raises(AnalysisError, match="pitch_rate_deg_s"):
        check_plausible(_record(0.1 * np.sin(t), rate), ("pitch",), ("pitch_rate",))


def test_isolated_outliers_are_dropped_and_counted() -> None:
    t = np.arange(3000) * 0.02
    pitch = 0.1 * np.sin(t)
    pitch[[100, 2000]] = 40.0
    rec, diags = check_plausible(_record(pitch), ("pitch", "pitch_target"), ("pitch_rate",))
    assert [d.count for d in diags] == [2]
    assert diags[0].damage
    clean = rec.signals["pitch"].values
    assert np.isnan(clean[[100, 2000]]).all()
    assert np.count_nonzero(np.isnan(clean)) == 2


def test_plausible_signals_pass_untouched() -> None:
    t = np.arange(3000) * 0.02
    pitch = 0.99 * ATTITUDE_LIMIT_RAD * np.sin(t)
    rate = 0.99 * RATE_LIMIT_RAD_S * np.cos(t)
    rec = _record(pitch, rate)
    out, diags = check_plausible(rec, ("pitch",), ("pitch_rate",))
    assert out is rec
    assert diags == ()


def test_cli_refuses_a_degree_csv_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    t = np.arange(0, 60, 0.02)
    path = tmp_path / "deg.csv"
    rows = "\n".join(f"{a:.2f},{0.3 * math.sin(2.7 * a):.4f},{20 * math.sin(2.7 * a):.4f}" for a in t)
    path.write_text("time_s,stick_pitch,pitch_rad\n" + rows + "\n", encoding="utf-8")
    assert main(["analyse", str(path), "--no-whatif"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("pio-inspect: error: ")
    assert "deg.csv" in err
    assert "degrees" in err
    assert err.count("\n") == 1


def _heading(t: np.ndarray) -> np.ndarray:
    """A heading written from 0 to 2 pi, as turtlesim's theta: turning left 0.2 rad/s, wrapping."""
    return np.mod(0.2 * t + 0.3 * np.sin(2.7 * t), 2 * math.pi)


def test_a_zero_to_two_pi_angle_whose_unit_was_given_is_wrapped_not_refused() -> None:
    t = np.arange(3000) * 0.02
    theta = _heading(t)
    assert theta.max() > ATTITUDE_LIMIT_RAD  # beyond +-pi in far more than 1% of the samples
    rec, diags = check_plausible(_record(theta), ("pitch",), ("pitch_rate",), frozenset({"pitch"}))
    np.testing.assert_allclose(rec.signals["pitch"].values, np.angle(np.exp(1j * theta)))
    assert np.abs(rec.signals["pitch"].values).max() <= math.pi
    (note,) = diags
    assert not note.damage
    assert "wrapped to +-pi" in note.message
    # the same angle unwrapped is the heading itself (one motion, not jumps)
    np.testing.assert_allclose(np.unwrap(rec.signals["pitch"].values), np.unwrap(theta), atol=1e-9)


def test_the_same_angle_without_a_given_unit_still_refuses_and_says_how() -> None:
    t = np.arange(3000) * 0.02
    with pytest.raises(AnalysisError, match="give its unit in a --map file"):
        check_plausible(_record(_heading(t)), ("pitch",), ("pitch_rate",))


def test_degrees_refuse_even_when_the_unit_was_given() -> None:
    t = np.arange(3000) * 0.02
    degrees = 10.0 + 8.0 * np.sin(2.7 * t)  # 2..18 "rad": past 2 pi, so not a wrapped angle
    with pytest.raises(AnalysisError, match="look like degrees"):
        check_plausible(_record(degrees), ("pitch",), ("pitch_rate",), frozenset({"pitch"}))


@pytest.mark.real_logs
def test_turtlesim_theta_mapped_as_pitch_is_analysed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = (
        Path(__file__).resolve().parents[1].parent / "shared" / "real_logs" / "ros1-bag" / "example.bag"
    )
    if not bag.is_file():
        pytest.skip(f"{bag} is absent")
    mapping = tmp_path / "turtle.toml"
    mapping.write_text(
        '[signals.pitch]\nsource = "/turtle1/pose.theta"\nunit = "rad"\n'
        '[signals.stick_pitch]\nsource = "/turtle1/cmd_vel.angular.z"\nunit = "1"\n',
        encoding="utf-8",
    )
    rc = main(["analyse", str(bag), "--map", str(mapping), "--no-whatif"])
    out = capsys.readouterr()
    assert rc != 1, out.err  # before: refused, 'pitch reaches 4.512 rad ... look like degrees'
    assert "pitch (source /turtle1/pose.theta, unit given as an angle) lies within 0..2 pi" in out.out
