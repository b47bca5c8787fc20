"""benchmarks/eval_criteria_flown.py on one aircraft and actuator (c172p, 20 deg/s), flown in JSBSim.

What is independent here: the vehicle the criteria judge is identified from a flight whose physics
pio-inspect did not write, so its criteria must not depend on which stretch of calm flying it was
identified from; and the flown-PIO column comes from the flight's own truth (the tracking error's
oscillation), which the detector, reading only the log, must agree with on a PIO the JSBSim
session is known to develop (docs/fly.md: c172p, Kp 4, 20 deg/s).
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import pytest

pytest.importorskip("jsbsim")

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import eval_criteria_flown as ecf

PAIR = ecf.Pair("c172p", 100.0, 1.0, 20.0)


@pytest.mark.slow
def test_one_pair_criteria_stable_and_flown_pio_matches_detector() -> None:
    row = ecf.run_pair(PAIR)
    c = row["criteria"]
    assert c is not None, "no vehicle identified from the calm c172p session"

    # the same aircraft identified from the first half of the calm flying only
    from pio_inspect.fly import fly

    short = ecf._analyse(fly(ecf.spec(replace(PAIR, duration_s=60.0), None))).to_dict()
    assert short["vehicle_model"] is not None
    c60 = ecf.criteria_of(short["vehicle_model"])
    assert abs(c60["sg_phase_deg"] - c["sg_phase_deg"]) < 5.0
    assert abs(c60["sg_frequency_rad_s"] - c["sg_frequency_rad_s"]) < 0.3
    assert c60["bw_rad_s"] == pytest.approx(c["bw_rad_s"], rel=0.1)

    # the flown truth: the high-gain window oscillates at several times the calm amplitude
    hg, calm = row["truth"]["high_gain"], row["truth"]["calm"]
    assert row["flown_pio"] is True
    assert hg["amplitude_deg"] > 2.0 * calm["amplitude_deg"]
    # and the detector, from the log alone, finds an episode in the high-gain window
    assert row["detected"] is True
    assert any(2.5 < (w or 0.0) < 4.5 for _, _, w in row["episodes"])

    text = ecf.table([row])
    assert "| c172p 100 kt | 20 |" in text
    assert "PIO (" in text
