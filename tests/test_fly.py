"""``pio-inspect fly``: sessions flown in JSBSim (physics we did not write) by the pilot model.

The independent numbers: the deflection range written in the aircraft's own XML (c172p's elevator
maps -1..1 to -28..23 deg), JSBSim's trim (a trimmed aircraft flown hands-off stays level), and the
surface position JSBSim itself computes from the command we send.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from pio_inspect.cli import main
from pio_inspect.config import ActuatorConfig, InputConfig, PCDConfig, PilotConfig
from pio_inspect.sim.tasks import GainSchedule, Remnant

jsbsim = pytest.importorskip("jsbsim")

from pio_inspect.fly import (  # noqa: E402
    FlightCondition,
    JSBSimMissingError,
    SessionSpec,
    TrimFailedError,
    UnknownAircraftError,
    fly,
    fly_open,
    open_aircraft,
)
from pio_inspect.fly.record import truth  # noqa: E402

D = math.pi / 180.0
C172 = FlightCondition(speed_m_s=100 * 1852 / 3600, altitude_m=1524.0)
SINES = InputConfig(
    kind="sines",
    amplitudes_rad=(2 * D, 1.2 * D, 0.6 * D),
    frequencies_rad_s=(0.31, 0.73, 1.57),
    duration_s=20.0,
)
PILOT = PilotConfig(kp=1.0, tl_s=0.49, ti_s=0.6, tau_s=0.18)


def _spec(**kw: object) -> SessionSpec:
    base: dict[str, object] = {
        "aircraft": "c172p",
        "condition": C172,
        "pilot": PILOT,
        "task": SINES,
        "actuator": ActuatorConfig(time_constant_s=0.05, rate_limit_rad_s=20 * D),
        "remnant": Remnant(std_rad=0.3 * D, seed=1),
    }
    base.update(kw)
    return SessionSpec(**base)  # type: ignore[arg-type]


def test_surface_scale_is_the_range_in_the_aircraft_xml() -> None:
    ac = open_aircraft("c172p", C172)
    # c172p.xml: <aerosurface_scale> range -28 .. 23 deg (x 0.01745); JSBSim's negative command is
    # trailing edge up, nose up, which is pio-inspect's positive
    assert ac.scale.full_positive_rad / D == pytest.approx(28.0, rel=2e-3)
    assert ac.scale.full_negative_rad / D == pytest.approx(23.0, rel=2e-3)
    assert ac.trimmed


def test_trimmed_aircraft_flown_hands_off_stays_level() -> None:
    spec = _spec(
        pilot=PilotConfig(kp=1e-6, tl_s=0.0, ti_s=0.0, tau_s=0.0),
        task=InputConfig(kind="step", amplitude_rad=0.0, duration_s=10.0),
        remnant=None,
    )
    s = fly(spec)
    assert s.stop is None
    assert np.max(np.abs(s.attitude_rad - s.attitude_rad[0])) < 0.3 * D
    assert np.max(np.abs(s.airspeed_m_s - C172.speed_m_s)) < 0.5


def test_surface_sent_is_the_surface_jsbsim_computes() -> None:
    ac = open_aircraft("c172p", C172)
    s = fly_open(ac, _spec(task=SINES))
    jsb_surface = ac.axis.sign * float(ac.fdm["fcs/elevator-pos-rad"])
    assert jsb_surface == pytest.approx(s.trim_surface_rad + s.surface_rad[-1], abs=1e-6)


def test_rate_limit_holds_and_high_gain_saturates_it() -> None:
    calm = fly(_spec())
    sched = GainSchedule(times_s=(0.0, 5.0), kp_factor=(1.0, 5.0))
    tight = fly(_spec(gain_schedule=sched))
    for s in (calm, tight):
        assert np.max(np.abs(s.surface_rate_rad_s)) <= 20 * D * (1 + 1e-9)
    assert calm.rate_saturated.mean() < 0.01
    assert tight.rate_saturated.mean() > 0.3
    doc = truth(tight)
    assert doc["high_gain"]["amplitude_deg"] > 3 * truth(calm)["verdict"]["amplitude_deg"]


def test_pcd_output_is_k_times_the_stick_magnitude() -> None:
    s = fly(_spec(pcd=PCDConfig(t1_s=0.8, t2_s=0.35, k=1.0)))
    x = s.stick * s.full_scale_rad
    assert np.allclose(np.abs(s.command_rad), np.abs(x), atol=1e-12)
    assert np.mean(np.sign(s.command_rad) != np.sign(x)) > 0.01  # the phase channel acts


def test_same_seed_same_session_other_seed_differs() -> None:
    a = fly(_spec(task=SINES))
    b = fly(_spec(task=SINES))
    c = fly(_spec(remnant=Remnant(std_rad=0.3 * D, seed=2)))
    assert np.array_equal(a.attitude_rad, b.attitude_rad)
    assert not np.allclose(a.attitude_rad, c.attitude_rad)


def test_diverging_session_stops_at_the_attitude_limit() -> None:
    spec = _spec(
        task=InputConfig(kind="step", amplitude_rad=30 * D, duration_s=20.0),
        attitude_limit_rad=10 * D,
        remnant=None,
    )
    s = fly(spec)
    assert s.stop is not None
    assert s.stop.reason == "attitude_limit"
    assert abs(s.attitude_rad[-1] - s.attitude_rad[0]) > 10 * D
    assert s.time_s[-1] < 20.0
    doc = truth(s)
    assert doc["stopped"]["reason"] == "attitude_limit"
    assert doc["stopped"]["attitude_limit_deg"] == pytest.approx(10.0)


def test_unknown_aircraft_lists_close_matches() -> None:
    with pytest.raises(UnknownAircraftError) as err:
        open_aircraft("c17", C172)
    assert "c172p" in err.value.matches
    assert "close matches" in str(err.value)


def test_untrimmable_condition_says_so_and_flies_with_no_trim() -> None:
    slow = FlightCondition(speed_m_s=20 * 1852 / 3600, altitude_m=1524.0)
    with pytest.raises(TrimFailedError, match="--no-trim"):
        open_aircraft("c172p", slow)
    ac = open_aircraft("c172p", FlightCondition(slow.speed_m_s, slow.altitude_m, trim=False))
    assert not ac.trimmed


def test_without_jsbsim_the_error_says_how_to_get_it(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "jsbsim", None)
    with pytest.raises(JSBSimMissingError, match=r"pip install 'pio-inspect\[jsbsim\]'"):
        open_aircraft("c172p", C172)


def test_cli_writes_csv_and_truth_that_read_back(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from parsers import read_log

    out = tmp_path / "s.csv"
    status = main(
        ["fly", "c172p", "--rate-limit", "20", "--duration", "15", "--seed", "3", "--out", str(out)]
    )
    assert status == 0
    doc = json.loads((tmp_path / "s.truth.json").read_text())
    assert doc["aircraft"] == "c172p"
    assert doc["stopped"] is None
    assert doc["actuator"]["rate_limit_deg_s"] == pytest.approx(20.0)
    rec = read_log(out)
    pitch = rec.signals["pitch"]
    assert pitch.values[0] / D == pytest.approx(doc["condition"]["start_attitude_deg"], abs=1e-6)
    assert "wrote" in capsys.readouterr().out


def test_cli_unknown_aircraft_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["fly", "boeing-747"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith("pio-inspect: error: boeing-747: no such JSBSim aircraft")


def test_cli_bad_output_folder_fails_before_flying(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "missing" / "s.csv"
    assert main(["fly", "c172p", "--out", str(out)]) == 1
    cap = capsys.readouterr()
    assert cap.out == ""
    (line,) = cap.err.strip().splitlines()
    assert "does not exist" in line


def test_cli_writes_a_tlog_that_reads_back(tmp_path: Path) -> None:
    from parsers import read_log

    out = tmp_path / "s.tlog"
    assert main(["fly", "c172p", "--duration", "10", "--seed", "4", "--out", str(out)]) == 0
    doc = json.loads((tmp_path / "s.truth.json").read_text())
    rec = read_log(out)
    assert rec.format == "mavlink-tlog"
    pitch = rec.signals["pitch"].values
    assert pitch[0] / D == pytest.approx(doc["condition"]["start_attitude_deg"], abs=1e-3)
    assert rec.duration_s == pytest.approx(10.0, abs=0.05)


def test_a_departing_session_gets_the_loss_of_control_event(tmp_path: Path) -> None:
    from parsers import read_log
    from parsers.writers.csv import write_csv
    from pio_inspect.analysis import AnalyseOptions, analyse_record
    from pio_inspect.fly.record import history

    # the A-4 at 250 kt with a high-gain pilot and a 20 deg/s elevator dives into the ground
    a4 = FlightCondition(speed_m_s=250 * 1852 / 3600, altitude_m=1524.0)
    s = fly(
        _spec(
            aircraft="A4",
            condition=a4,
            pilot=PilotConfig(kp=2.4, tl_s=0.49, ti_s=0.6, tau_s=0.18),
            task=InputConfig(**{**SINES.__dict__, "duration_s": 60.0}),
        )
    )
    assert s.stop is not None
    assert s.stop.reason == "ground"
    path = tmp_path / "a4.csv"
    write_csv(path, history(s))
    res = analyse_record(read_log(path), AnalyseOptions(whatif=False))
    assert res.flight_events is not None
    kinds = [e.kind for e in res.flight_events.events]
    assert "loss_of_control" in kinds


def test_any_compensator_flies_its_own_step_a_command_gain_is_half_the_pilot_gain() -> None:
    # JSBSim's physics decide both sessions: a stick gain of 0.5 after the pilot is the pilot with
    # half the gain where the stick stays inside its travel (no remnant, so nothing else differs)
    from pio_inspect.loop import CommandGain

    quiet = {"remnant": None, "actuator": ActuatorConfig(time_constant_s=0.05)}
    a = fly(_spec(compensator=CommandGain(0.5), **quiet))
    half = PilotConfig(kp=0.5, tl_s=PILOT.tl_s, ti_s=PILOT.ti_s, tau_s=PILOT.tau_s)
    b = fly(_spec(pilot=half, **quiet))
    assert np.max(np.abs(a.stick)) < 1.0
    np.testing.assert_allclose(a.command_rad, b.command_rad, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(a.attitude_rad, b.attitude_rad, rtol=1e-7, atol=1e-9)
    assert truth(a)["compensator"]["name"] == "command_gain"


def test_the_pcd_by_its_compensator_name_is_the_pcd() -> None:
    a = fly(_spec(pcd=PCDConfig(0.8, 0.35)))
    b = fly(_spec(compensator=PCDConfig(0.8, 0.35)))
    assert np.array_equal(a.attitude_rad, b.attitude_rad)
    assert np.array_equal(a.command_rad, b.command_rad)


def test_the_rate_limiter_keeps_the_actuator_off_its_own_limit() -> None:
    # the phase-compensated limiter at 99.9% of the actuator's limit: the flown actuator, fed a
    # command whose rate is already within its limit, never reaches its own limiter
    from pio_inspect.loop import PhaseCompensatedRateLimiter

    gain = GainSchedule((0.0, 5.0), (1.0, 4.0))
    plain = fly(_spec(gain_schedule=gain))
    comp = fly(_spec(gain_schedule=gain, compensator=PhaseCompensatedRateLimiter.for_actuator(20 * D)))
    assert np.mean(plain.rate_saturated) > 0.05
    assert not np.any(comp.rate_saturated)
    assert np.max(np.abs(np.diff(comp.command_rad))) <= 0.999 * 20 * D * 0.01 + 1e-12


def test_cli_fly_compensator_option(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "truth.json"
    rc = main(
        ["fly", "c172p", "--duration", "5", "--compensator", "command_gain:gain=0.4", "--json", str(out)]
    )
    assert rc == 0
    doc = json.loads(out.read_text())
    assert doc["compensator"]["name"] == "command_gain"
    assert doc["compensator"]["params"]["gain"] == 0.4
    for bad, word in (
        ("command_gain", "gain"),
        ("command_gain:g=2", "g"),
        ("pcd:t1_s=0.8,t2_s=-1", "t2_s"),
        ("no_such", "no_such"),
    ):
        assert main(["fly", "c172p", "--duration", "5", "--compensator", bad]) == 2
        err = capsys.readouterr().err
        assert err.startswith("pio-inspect: error: --compensator")
        assert word in err
    assert main(["fly", "c172p", "--pcd", "0.8,0.35", "--compensator", "pcd:t1_s=1,t2_s=1"]) == 2
