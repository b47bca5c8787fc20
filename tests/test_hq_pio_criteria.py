"""PIO-prediction criteria (Neal-Smith, Smith-Geddes, CAP) against analytic results and their definitions.

The reference values are computed here by other means than the implementation: closed-form slopes
and phases of pure integrators with delay, the short-period formulas on the paper's vehicle, and
python-control's frequency response of the criterion pilot's closed loop.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import control
import numpy as np
import pytest

from pio_inspect.cli import main
from pio_inspect.config import ActuatorConfig, VehicleConfig, load_model_config
from pio_inspect.errors import ConfigError
from pio_inspect.hq.cap import cap_criterion
from pio_inspect.hq.levels import (
    cap_levels,
    default_levels,
    load_levels,
    neal_smith_levels,
    smith_geddes_levels,
)
from pio_inspect.hq.neal_smith import neal_smith_criterion
from pio_inspect.hq.prediction import vehicle_pio_criteria
from pio_inspect.hq.smith_geddes import smith_geddes_criterion

REPO = Path(__file__).resolve().parents[1]
PAPER = REPO / "docs" / "examples" / "paper_uav.toml"


@pytest.mark.parametrize(("order", "tau"), [(1, 0.1), (1, 0.5), (2, 0.05)])
def test_smith_geddes_on_integrators_with_delay(order: int, tau: float) -> None:
    # |K/s^n| falls by exactly 20 n log10(2) dB per octave; the phase is -90 n - tau w (deg)
    def fn(w: np.ndarray) -> np.ndarray:
        return np.asarray(2.0 * np.exp(-1j * w * tau) / (1j * w) ** order, dtype=complex)

    r = smith_geddes_criterion(fn)
    slope = -20.0 * order * math.log10(2.0)
    w_c = 6.0 + 0.24 * slope
    assert r.gain_slope_db_oct == pytest.approx(slope, abs=1e-9)
    assert r.criterion_frequency_rad_s == pytest.approx(w_c, abs=1e-9)
    assert r.phase_deg == pytest.approx(-90.0 * order - math.degrees(tau * w_c), abs=1e-6)
    assert r.attitude_pio == (r.phase_deg < -180.0)
    assert r.phase_parameter_deg is None
    assert "no normal-acceleration" in r.phase_parameter_reason


def test_smith_geddes_levels_follow_the_lines() -> None:
    lv = smith_geddes_levels()
    # below the break (phase parameter -200 deg): Level 1 from -123 deg, Level 2 from -148 deg
    assert lv.level(-120.0, -200.0) == 1
    assert lv.level(-125.0, -200.0) == 2
    assert lv.level(-150.0, -250.0) == 3
    # without the phase parameter: stated only where both branches agree
    assert lv.level(-110.0, None) == 1
    assert lv.level(-126.0, None) is None  # Level 1 above the break, Level 2 below it
    assert lv.level(-170.0, None) == 3


def test_smith_geddes_phase_parameter_from_the_short_period() -> None:
    # q/stick = K (s + 1/T)/(s^2 + 2 z w s + w^2); nz/theta = (V/g) s/(T s + 1) at the c.g.
    v = 40.0
    t_theta2 = 29.1 / 126.585
    veh = VehicleConfig(num=(29.1, 126.585), den=(1.0, 7.3, 25.6), delay_s=0.17, airspeed_m_s=v)
    crit = vehicle_pio_criteria(veh, ActuatorConfig(time_constant_s=0.076))
    sg = crit.smith_geddes
    w_c = sg.criterion_frequency_rad_s
    expected = sg.phase_deg + 90.0 - math.degrees(math.atan(w_c * t_theta2)) - 14.3 * w_c
    assert sg.phase_parameter_deg == pytest.approx(expected, abs=1e-6)
    assert sg.nz_pio == (expected < -180.0)


def _closed_loop_db_and_phase(
    g: control.TransferFunction,
    tau_v: float,
    kp: float,
    t1: float,
    t2: float,
    tau_p: float,
    w: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    pilot = control.tf([kp * t1, kp], [t2, 1.0])
    loop = np.asarray((pilot * g)(1j * w), dtype=complex) * np.exp(-1j * w * (tau_v + tau_p))
    t = loop / (1.0 + loop)
    return 20.0 * np.log10(np.abs(t)), np.degrees(np.angle(t))


_S = control.tf([1.0, 0.0], [1.0])


@pytest.mark.parametrize(
    ("g", "tau_v"),
    [
        # the paper's UAV: actuator, vehicle and the attitude integral
        (control.tf([29.1, 126.585], [1.0, 7.3, 25.6]) / ((0.076 * _S + 1) * _S), 0.17),
        (control.tf([4.0], [1.0, 0.0]), 0.05),  # K/s with a small delay
        (control.tf([10.0, 20.0], [1.0, 4.0, 16.0, 0.0]), 0.1),  # short period, well damped
    ],
    ids=["paper-uav", "integrator", "short-period"],
)
def test_neal_smith_pilot_meets_the_task_and_minimises_the_peak(
    g: control.TransferFunction, tau_v: float
) -> None:

    def fn(w: np.ndarray) -> np.ndarray:
        return np.asarray(g(1j * np.asarray(w)) * np.exp(-1j * np.asarray(w) * tau_v), dtype=complex)

    lv = neal_smith_levels()
    r = neal_smith_criterion(fn)
    assert r.applicable, r.reason
    assert r.kp is not None
    assert r.t1_s is not None
    assert r.t2_s is not None
    w_bw = lv.bandwidth_rad_s
    # the closed loop's phase is -90 deg at the bandwidth frequency (python-control, delays exact)
    _, ph = _closed_loop_db_and_phase(g, tau_v, r.kp, r.t1_s, r.t2_s, lv.pilot_delay_s, np.array([w_bw]))
    assert ph[0] == pytest.approx(-90.0, abs=1e-6)
    # the droop below it is within the limit
    w = np.logspace(math.log10(w_bw) - 2.5, math.log10(w_bw), 3000)
    db, _ = _closed_loop_db_and_phase(g, tau_v, r.kp, r.t1_s, r.t2_s, lv.pilot_delay_s, w)
    assert db.min() >= lv.droop_db - 1e-3
    # the compensation angle is the lead-lag's phase at the bandwidth frequency
    lead = math.degrees(math.atan(w_bw * r.t1_s) - math.atan(w_bw * r.t2_s))
    assert r.compensation_deg == pytest.approx(lead, abs=1e-6)
    # no other centred lead-lag that meets the droop and keeps the loop stable has a lower peak
    wide = np.logspace(math.log10(w_bw) - 2.5, 2.0, 3000)
    for phi in np.radians(np.linspace(-85.0, 85.0, 69)):
        a = math.tan(math.pi / 4 + phi / 2)
        t1, t2 = a / w_bw, 1.0 / (a * w_bw)
        c = control.tf([t1, 1.0], [t2, 1.0])
        l1 = complex((c * g)(1j * w_bw)) * np.exp(-1j * w_bw * (tau_v + lv.pilot_delay_s))
        if not (l1.real < 0 and l1.imag < 0):
            continue
        kp = -math.cos(np.angle(l1)) / abs(l1)
        cl_db, _ = _closed_loop_db_and_phase(g, tau_v, kp, t1, t2, lv.pilot_delay_s, wide)
        below = wide <= w_bw
        i = int(np.argmin(np.where(below, cl_db, np.inf)))
        if cl_db[i] < lv.droop_db:
            continue
        closed = control.feedback(kp * c * g * control.tf(*control.pade(tau_v + lv.pilot_delay_s, 8)))
        if np.max(np.real(control.poles(closed))) > 0:
            continue
        assert cl_db[i:].max() >= r.resonance_peak_db - 1e-6


def test_neal_smith_judges_a_fast_vehicle_level_1_and_the_paper_uav_level_3() -> None:
    fast = neal_smith_criterion(lambda w: np.asarray(4.0 * np.exp(-0.02j * w) / (1j * w)))
    assert fast.level == 1, fast
    paper = load_model_config(PAPER)
    crit = vehicle_pio_criteria(paper.vehicle, paper.actuator)
    # the paper's UAV flew into a PIO (Mandal & Gu): a large lead and a high peak
    assert crit.neal_smith.level == 3
    assert crit.neal_smith.resonance_peak_db is not None
    assert crit.neal_smith.resonance_peak_db > 8.0
    assert crit.smith_geddes.attitude_pio


def test_neal_smith_chart_lines() -> None:
    lv = neal_smith_levels()
    assert lv.level(0.0, 2.9) == 1
    assert lv.level(0.0, 3.1) == 2
    assert lv.level(0.0, 12.0) == 3
    assert lv.level(95.0, 0.0) is None  # off the chart


def test_cap_of_the_short_period_formula() -> None:
    v = 30.0
    veh = VehicleConfig(num=(29.1, 126.585), den=(1.0, 7.3, 25.6), airspeed_m_s=v)
    r = cap_criterion(veh, v, category="A")
    w2 = 25.6
    zeta = 7.3 / (2.0 * math.sqrt(w2))
    t_theta2 = 29.1 / 126.585
    cap = w2 / (v / (9.80665 * t_theta2))
    assert r.applicable
    assert r.cap == pytest.approx(cap, rel=1e-12)
    assert r.damping == pytest.approx(zeta, rel=1e-12)
    assert r.level == 1  # zeta 0.72, CAP 1.92: inside Category A's Level 1 rectangle
    slow = cap_criterion(veh, 300.0, category="A")
    assert slow.cap == pytest.approx(cap / 10.0)
    assert slow.level == 2


def test_cap_declines_without_the_form_or_an_airspeed() -> None:
    third = VehicleConfig(num=(1.0, 2.0), den=(1.0, 3.0, 3.0, 1.0), airspeed_m_s=50.0)
    assert "not of the short-period form" in cap_criterion(third, 50.0).reason
    veh = VehicleConfig(num=(29.1, 126.585), den=(1.0, 7.3, 25.6))
    r = cap_criterion(veh, None)
    assert not r.applicable
    assert "airspeed" in r.reason
    assert r.cap is None


def test_cap_rectangles_by_category() -> None:
    lv = cap_levels()
    assert lv.regions["B"].level(0.5, 0.1) == 1  # Category B allows CAP down to 0.085
    assert lv.regions["A"].level(0.5, 0.1) == 3
    assert lv.regions["A"].level(0.1, 1.0) is None  # below Level 3's damping


def test_packaged_boundaries_are_unverified_and_name_their_secondary_source() -> None:
    for lv in (neal_smith_levels(), smith_geddes_levels(), cap_levels()):
        assert lv.provenance.verified is False
        assert "OpenFlightAnalysis" in lv.provenance.source
        assert "TODO" in lv.provenance.source


_USER = """
version = 1
[bandwidth]
verified = false
source = "mine"
[bandwidth.A]
level1 = [[6.5, 0.0], [6.5, 0.12], [100.0, 0.12], [100.0, 0.0]]
level2 = [[4.0, 0.0], [4.0, 0.20], [100.0, 0.20], [100.0, 0.0]]
[bandwidth.C]
level1 = [[2.5, 0.0], [2.5, 0.12], [100.0, 0.12], [100.0, 0.0]]
level2 = [[1.5, 0.0], [1.5, 0.20], [100.0, 0.20], [100.0, 0.0]]
[transient]
verified = false
source = "mine"
max_div = [0.3, 0.6, 0.85]
max_tau0_s = [0.12, 0.17, 0.21]
[neal_smith]
verified = true
source = "my digitisation of Neal and Smith's figure"
level1_upper = [[-30.0, 20.0], [90.0, 20.0]]
level2_upper = [[-30.0, 30.0], [90.0, 30.0]]
bandwidth_rad_s = 3.5
pilot_delay_s = 0.25
droop_db = -3.0
"""


def test_a_user_file_replaces_a_table_and_the_rest_stay_packaged(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "mine.toml"
    path.write_text(_USER)
    table = load_levels(path)
    ns = neal_smith_levels(table)
    assert ns.bandwidth_rad_s == 3.5
    assert ns.provenance.file == str(path)
    assert ns.provenance.verified
    assert smith_geddes_levels(table) is default_levels().smith_geddes
    assert main(["hq", str(PAPER), "--levels", str(path), "--json", "-"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["neal_smith"]["bandwidth_rad_s"] == 3.5
    assert doc["neal_smith"]["level"] == 1  # the paper UAV's peak is under this file's 20 dB
    assert doc["neal_smith"]["level_boundaries"]["file"] == str(path)
    assert doc["smith_geddes"]["level_boundaries"]["file"] is None


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        ("droop_db = -3.0", "neal_smith.droop_db"),
        ("level1_upper = [[-30.0, 20.0], [90.0, 20.0]]", "neal_smith.level1_upper"),
    ],
)
def test_bad_pio_tables_name_the_key(tmp_path: Path, edit: str, key: str) -> None:
    bad = {
        "droop_db = -3.0": "droop_db = 3.0",
        "level1_upper = [[-30.0, 20.0], [90.0, 20.0]]": "level1_upper = [[90.0, 20.0], [-30.0, 20.0]]",
    }
    path = tmp_path / "bad.toml"
    path.write_text(_USER.replace(edit, bad[edit]))
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        load_levels(path)


def test_hq_text_shows_the_three_criteria_with_their_provenance(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["hq", str(PAPER)]) == 0
    out = capsys.readouterr().out
    assert "Neal-Smith" in out
    assert "Smith-Geddes" in out
    assert "CAP" in out
    assert out.count("UNVERIFIED") >= 4
    assert "attitude PIO predicted" in out


def test_the_report_path_judges_an_identified_vehicle_as_hq_judges_its_config() -> None:
    from pio_inspect.report.derive import pio_criteria
    from tests.report_corpus import vehicle_fit

    paper = load_model_config(PAPER)
    summary = vehicle_fit(
        paper.vehicle.num,
        paper.vehicle.den,
        paper.vehicle.delay_s,
        actuator_time_constant_s=paper.actuator.time_constant_s,
    )
    a = pio_criteria(summary)
    b = vehicle_pio_criteria(paper.vehicle, paper.actuator)
    assert a.neal_smith.compensation_deg == pytest.approx(b.neal_smith.compensation_deg, abs=1e-6)
    assert a.neal_smith.resonance_peak_db == pytest.approx(b.neal_smith.resonance_peak_db, abs=1e-6)
    assert a.smith_geddes.phase_deg == pytest.approx(b.smith_geddes.phase_deg, abs=1e-6)
    assert a.cap.applicable is False  # an identified model carries no airspeed


@pytest.mark.slow
def test_the_report_shows_the_criteria_of_the_identified_vehicle(tmp_path: Path) -> None:
    out = tmp_path / "r.html"
    sample = REPO / "sample_logs" / "pio_flight.csv"
    assert (
        main(
            [
                "analyse",
                str(sample),
                "--no-whatif",
                "--report",
                str(out),
                "--json",
                str(tmp_path / "a.json"),
            ]
        )
        == 0
    )
    html = out.read_text(encoding="utf-8")
    card = html.split("PIO-prediction criteria (identified vehicle)", 1)[1].split("</section>", 1)[0]
    assert "UNVERIFIED" in card
    assert "Neal-Smith" in card
    assert "Smith-Geddes" in card
    from pio_inspect.loop import Vehicle
    from pio_inspect.report.derive import pio_criteria

    vm = json.loads((tmp_path / "a.json").read_text(encoding="utf-8"))["vehicle_model"]
    summary = Vehicle(num=tuple(vm["num"]), den=tuple(vm["den"]), delay_s=vm["delay_s"])
    c = pio_criteria(summary)
    assert f"phase {c.smith_geddes.phase_deg:.0f}°" in card
