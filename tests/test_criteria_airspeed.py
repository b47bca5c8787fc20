"""CAP and the Smith-Geddes phase parameter on identified vehicles, with the log's airspeed.

The closed forms: for ``q/stick = K (s + 1/T)/(s^2 + 2 zeta w s + w^2)`` at true airspeed ``V``,
``n/alpha = V/(g T)``, ``CAP = w^2 g T / V``, and ``nz/theta = (V/g) s/(T s + 1)`` at the centre of
gravity, so the phase parameter is ``arg(theta/stick) + 90 - atan(w_c T) - 14.3 w_c`` [deg]. An
overdamped pair (``zeta > 1``) is the same form.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from parsers import read_log
from pio_inspect.analysis import log_airspeed
from pio_inspect.loop import Vehicle
from pio_inspect.report.derive import NO_LOG_AIRSPEED, pio_criteria

G = 9.80665
KT = 1852.0 / 3600.0


def _vehicle(omega: float, zeta: float, t_theta2: float, k: float = 5.0) -> Vehicle:
    return Vehicle(num=(k, k / t_theta2), den=(1.0, 2.0 * zeta * omega, omega**2), delay_s=0.05)


@pytest.mark.parametrize(("omega", "zeta", "t_theta2"), [(4.0, 0.7, 0.8), (2.7, 1.27, 1.49)])
def test_cap_and_phase_parameter_with_the_log_airspeed_match_the_closed_forms(
    omega: float, zeta: float, t_theta2: float
) -> None:
    v = 154.0
    c = pio_criteria(_vehicle(omega, zeta, t_theta2), v)
    assert c.cap.applicable, c.cap.reason
    assert c.cap.damping == pytest.approx(zeta, rel=1e-12)
    assert c.cap.cap == pytest.approx(omega**2 * G * t_theta2 / v, rel=1e-12)
    assert c.cap.n_alpha_g_rad == pytest.approx(v / (G * t_theta2), rel=1e-12)
    sg = c.smith_geddes
    w_c = sg.criterion_frequency_rad_s
    expected = sg.phase_deg + 90.0 - math.degrees(math.atan(w_c * t_theta2)) - 14.3 * w_c
    assert sg.phase_parameter_deg == pytest.approx(expected, abs=1e-6)
    # with the phase parameter the Level is always stated
    assert sg.level in (1, 2, 3)


def test_without_airspeed_cap_and_the_phase_parameter_say_not_judged() -> None:
    c = pio_criteria(_vehicle(4.0, 0.7, 0.8))
    assert NO_LOG_AIRSPEED == "not judged: no airspeed in the log"
    assert not c.cap.applicable
    assert c.cap.reason == NO_LOG_AIRSPEED
    assert c.smith_geddes.phase_parameter_deg is None
    assert c.smith_geddes.phase_parameter_reason == NO_LOG_AIRSPEED


def test_an_overdamped_f4n_like_fit_gets_a_smith_geddes_level_only_with_airspeed() -> None:
    # the F-4N at 300 kt as analyse identified it from a JSBSim session (zeta 1.27, T 1.49 s):
    # its phase at the criterion frequency lies where the two branches of the Level lines
    # disagree, so only the phase parameter (which needs nz, so the airspeed) decides the Level
    veh = Vehicle(num=(3.436, 2.310), den=(1.0, 6.886, 7.347), delay_s=0.0)
    without = pio_criteria(veh).smith_geddes
    with_v = pio_criteria(veh, 154.3).smith_geddes
    assert with_v.phase_parameter_deg is not None
    assert with_v.level is not None
    assert with_v.phase_deg == pytest.approx(without.phase_deg)


def test_csv_airspeed_columns_read_in_m_s(tmp_path: Path) -> None:
    t = np.arange(0.0, 5.0, 0.1)
    rows = ["time_s,pitch_deg,airspeed_kt"] + [f"{x:.1f},{np.sin(x):.5f},{100 + x:.3f}" for x in t]
    path = tmp_path / "a.csv"
    path.write_text("\n".join(rows) + "\n")
    rec = read_log(path)
    sig = rec.signals["airspeed"]
    assert sig.unit == "m/s"
    assert np.allclose(sig.values, (100 + t) * KT, atol=1e-6)
    assert log_airspeed(rec, (0.0, 5.0)) == pytest.approx(float(np.median((100 + t) * KT)))
    assert log_airspeed(rec, (10.0, 20.0)) is None  # no sample in the window
    ms = tmp_path / "b.csv"
    ms.write_text("time_s,pitch_deg\n" + "".join(f"{x:.1f},0\n" for x in t))
    assert log_airspeed(read_log(ms), (0.0, 5.0)) is None


def test_jsbsim_csv_true_airspeed_in_ft_s(tmp_path: Path) -> None:
    # JSBSim's <velocities> group writes V_{Total} (ft/s), the true airspeed
    t = np.arange(0.0, 3.0, 0.05)
    head = "Time,Theta (deg),Q (deg/s),Elevator Command (norm),V_{Total} (ft/s)"
    rows = [head] + [f"{x:.2f},1.0,0.0,0.0,{300.0 + x:.4f}" for x in t]
    path = tmp_path / "jsb.csv"
    path.write_text("\n".join(rows) + "\n")
    sig = read_log(path).signals["airspeed"]
    assert np.allclose(sig.values, (300.0 + t) * 0.3048, atol=1e-6)


@pytest.mark.slow
def test_a_flown_session_carries_its_airspeed_to_the_criteria(tmp_path: Path) -> None:
    pytest.importorskip("jsbsim")
    from parsers.writers.csv import write_csv
    from pio_inspect.analysis import AnalyseOptions, analyse_record
    from pio_inspect.config import ActuatorConfig, InputConfig, PilotConfig
    from pio_inspect.fly import FlightCondition, SessionSpec, fly
    from pio_inspect.fly.record import history
    from pio_inspect.sim.tasks import Remnant

    d = math.pi / 180.0
    speed = 300 * KT
    session = fly(
        SessionSpec(
            aircraft="F4N",
            condition=FlightCondition(speed, 1524.0),
            pilot=PilotConfig(kp=1.0, tl_s=0.49, ti_s=0.6, tau_s=0.18),
            task=InputConfig(
                kind="sines",
                amplitudes_rad=(2 * d, 1.2 * d, 0.6 * d),
                frequencies_rad_s=(0.31, 0.73, 1.57),
                duration_s=60.0,
            ),
            actuator=ActuatorConfig(time_constant_s=0.05, rate_limit_rad_s=80 * d),
            remnant=Remnant(std_rad=0.3 * d, seed=21),
        )
    )
    path = tmp_path / "f4n.csv"
    write_csv(path, history(session))
    res = analyse_record(read_log(path), AnalyseOptions(whatif=False))
    assert res.airspeed_m_s == pytest.approx(speed, rel=0.02)  # JSBSim's calibrated airspeed
    assert res.to_dict()["airspeed_m_s"] == res.airspeed_m_s
    vm = res.vehicle_model
    assert vm is not None
    c = pio_criteria(vm, res.airspeed_m_s)
    assert c.smith_geddes.phase_parameter_deg is not None
    assert c.smith_geddes.level is not None


@pytest.mark.real_logs
def test_tlog_airspeed_is_vfr_hud_as_pymavlink_decodes_it() -> None:
    from pymavlink import mavutil
    from tlog_helpers import REAL_TLOG

    path = REAL_TLOG / "vtol.tlog"
    if not path.is_file():
        pytest.skip(f"{path} is absent")
    sig = read_log(path).signals["airspeed"]
    assert sig.unit == "m/s"
    assert sig.source == "VFR_HUD.airspeed"
    conn = mavutil.mavlink_connection(str(path))
    by_system: dict[int, list[float]] = {}
    while (msg := conn.recv_match(type="VFR_HUD")) is not None:
        by_system.setdefault(msg.get_srcSystem(), []).append(float(msg.airspeed))
    # the reader keeps the vehicle's messages (one system) in order
    ref = max(by_system.values(), key=len)
    assert sig.values.size == len(ref)
    assert np.allclose(sig.values, ref, rtol=0, atol=1e-6)


def test_the_report_card_judges_cap_at_the_log_airspeed_or_says_why_not() -> None:
    from parsers import LogRecord
    from pio_inspect.identify.vehicle import VehicleModelFit
    from pio_inspect.report.content import _criteria_finding
    from pio_inspect.report.model import ReportInput

    rec = LogRecord(file="x.csv", format="csv", signals={})
    veh = VehicleModelFit(
        vehicle=_vehicle(4.0, 0.7, 0.8),
        vaf=0.9,
        order="second-order",
        input_signal="stick_pitch",
        window_s=(0.0, 60.0),
        used_fraction=1.0,
        sample_rate_hz=50.0,
    )
    without = dict(_criteria_finding(ReportInput(record=rec, vehicle_model=veh)).rows)
    assert without["CAP"] == NO_LOG_AIRSPEED
    assert without["Smith-Geddes"].endswith(f"phase parameter {NO_LOG_AIRSPEED}")
    with_v = dict(_criteria_finding(ReportInput(record=rec, vehicle_model=veh, airspeed_m_s=154.0)).rows)
    cap = 16.0 * G * 0.8 / 154.0
    assert with_v["CAP"].startswith(f"CAP {cap:.2f} at 154 m/s: Level")
    assert "phase parameter -" in with_v["Smith-Geddes"]
