"""The detector's band reaches 0.5 rad/s: a violent rate-limited PIO flown in JSBSim below 1 rad/s.

The physics is JSBSim's (the J3Cub's own aerodynamics), not ours: a Piper Cub at 60 kt, its elevator
rate-limited to 2.5 deg/s, the pilot's gain rising tenfold at 40-50 s. The flight's truth (the
band-passed tracking error in the high-gain window, from the truth file) is a 19 deg limit cycle at
0.55 rad/s with the stick at full travel most of the time and pitch swinging beyond +-40 deg: the
issue's missed PIO. With the band starting at 1 rad/s it is not found; with the 0.5-1 rad/s channel
it is, at the flown frequency.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from parsers import read_log
from parsers.writers.csv import write_csv
from pio_inspect.config import ActuatorConfig, InputConfig, PilotConfig
from pio_inspect.detect import DetectConfig, detect_in_record
from pio_inspect.sim.tasks import GainSchedule, Remnant

pytest.importorskip("jsbsim")

from pio_inspect.fly import FlightCondition, SessionSpec, fly
from pio_inspect.fly.record import history, truth

D = math.pi / 180.0


@pytest.fixture(scope="module", params=[0, 22])
def cub_pio(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> tuple[Path, dict[str, object], float]:
    # seed 22: the upper channel also sees the limit cycle's faster onset (1.5 rad/s, 5 s); the
    # longer low-channel episode replaces it
    spec = SessionSpec(
        aircraft="J3Cub",
        condition=FlightCondition(speed_m_s=60 * 1852 / 3600, altitude_m=1524.0),
        pilot=PilotConfig(kp=1.0, tl_s=0.49, ti_s=0.6, tau_s=0.18),
        task=InputConfig(
            kind="sines",
            amplitudes_rad=(2 * D, 1.2 * D, 0.6 * D),
            frequencies_rad_s=(0.31, 0.73, 1.57),
            duration_s=120.0,
        ),
        actuator=ActuatorConfig(time_constant_s=0.05, rate_limit_rad_s=2.5 * D),
        remnant=Remnant(std_rad=0.3 * D, seed=request.param),
        gain_schedule=GainSchedule((0.0, 40.0, 50.0), (1.0, 1.0, 10.0)),
    )
    session = fly(spec)
    path = tmp_path_factory.mktemp("cub") / "cub.csv"
    write_csv(path, history(session))
    full_travel = float(np.mean(np.abs(session.stick[session.time_s > 60.0]) > 0.99))
    return path, truth(session), full_travel


def test_the_flown_session_is_the_violent_slow_pio(
    cub_pio: tuple[Path, dict[str, object], float],
) -> None:
    path, doc, full_travel = cub_pio
    hg = doc["high_gain"]
    assert isinstance(hg, dict)
    assert 0.5 <= hg["frequency_rad_s"] < 1.0
    assert hg["amplitude_deg"] > 10.0
    assert full_travel > 0.5
    pitch = read_log(path).signals["pitch"].values
    assert np.max(np.abs(np.degrees(pitch))) > 40.0


def test_the_low_channel_finds_it_at_the_flown_frequency(
    cub_pio: tuple[Path, dict[str, object], float],
) -> None:
    path, doc, _ = cub_pio
    hg = doc["high_gain"]
    assert isinstance(hg, dict)
    r = detect_in_record(read_log(path))
    hits = [e for e in r.episodes if e.start_s < 110.0 and e.end_s > 60.0]
    assert len(hits) == 1
    e = hits[0]
    assert e.frequency_rad_s == pytest.approx(hg["frequency_rad_s"], rel=0.1)
    assert e.severity == "severe"
    assert e.detectors == ("rover", "scalogram")  # the low channel needs both
    assert e.phase_deg == pytest.approx(-180.0, abs=40.0)
    # nothing in the calm first 40 s
    assert all(ep.start_s > 38.0 for ep in r.episodes)


def test_a_band_from_1_rad_s_misses_it(cub_pio: tuple[Path, dict[str, object], float]) -> None:
    path, _, _ = cub_pio
    r = detect_in_record(read_log(path), config=DetectConfig(band_rad_s=(1.0, 10.0)))
    assert not [e for e in r.episodes if e.start_s < 110.0 and e.end_s > 60.0]
