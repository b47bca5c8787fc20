"""The what-if's replay against sessions flown in JSBSim (physics pio-inspect did not write).

A Piper Cub (full elevator 8 deg) flown by a pilot whose gain rises fourfold through a 20 deg/s
elevator swings the stick to its stop for a fifth of the session. Its replay without the stick's
travel limit oscillated at twice the flown frequency (6.97 against 3.41 rad/s); with the stop the
log shows, and the pilot's own gain from the samples off it, within a few percent. The reference
is the episode JSBSim flew, as the detector measures it: nothing here is a number of our own.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from pio_inspect.identify.travel import travel_limit

D = math.pi / 180.0


def test_travel_limit_finds_a_clipped_stick_and_not_a_sine() -> None:
    t = np.arange(0.0, 60.0, 0.01)
    sine = 1.3 * np.sin(2.0 * t)
    clipped = travel_limit(np.clip(sine, -1.0, 1.0))
    assert clipped is not None
    assert (clipped.low, clipped.high) == (-1.0, 1.0)
    # a 1.3 sine clipped at 1 sits at the stop for 1 - (2/pi) asin(1/1.3) of the time
    assert clipped.held_share == pytest.approx(1 - 2 / math.pi * math.asin(1 / 1.3), abs=0.01)
    assert clipped.half_travel == pytest.approx(1.0, abs=1e-3)
    # an unclipped sine, even rounded to six digits as a CSV writer does, is not held
    assert travel_limit(np.round(sine, 6)) is None
    # a stick quantised in PWM steps (1 us of a 400 us half-range) repeats its peak, not a stop
    pwm = np.round(0.5 * np.sin(2.0 * t) * 400.0) / 400.0
    assert travel_limit(pwm) is None
    assert travel_limit(np.clip(np.round(1.3 * np.sin(2.0 * t) * 400.0) / 400.0, -1, 1)) is not None
    # one side held only
    one = travel_limit(np.minimum(sine, 1.0))
    assert one is not None
    assert one.low is None
    assert one.high == 1.0


def test_off_stops_and_clip() -> None:
    t = np.arange(0.0, 30.0, 0.01)
    stick = np.clip(1.5 * np.sin(t), -1.0, 1.0)
    stops = travel_limit(stick)
    assert stops is not None
    free = stops.off_stops(stick)
    assert not np.any(np.abs(stick[free]) >= 0.999)
    assert np.array_equal(stops.clip(1.5 * np.sin(t)), stick)


@pytest.mark.slow
def test_replayed_frequency_of_a_flown_cub_pio_is_within_30_percent(tmp_path: Path) -> None:
    pytest.importorskip("jsbsim")
    from parsers import read_log
    from parsers.writers.csv import write_csv
    from pio_inspect.analysis import AnalyseOptions, analyse_record
    from pio_inspect.config import ActuatorConfig, InputConfig, PilotConfig
    from pio_inspect.fly import FlightCondition, SessionSpec, fly
    from pio_inspect.fly.record import history
    from pio_inspect.sim.tasks import GainSchedule, Remnant

    spec = SessionSpec(
        aircraft="J3Cub",
        condition=FlightCondition(60 * 1852 / 3600, 1524.0),
        pilot=PilotConfig(kp=1.0, tl_s=0.49, ti_s=0.6, tau_s=0.18),
        task=InputConfig(
            kind="sines",
            amplitudes_rad=(2 * D, 1.2 * D, 0.6 * D),
            frequencies_rad_s=(0.31, 0.73, 1.57),
            duration_s=120.0,
        ),
        actuator=ActuatorConfig(time_constant_s=0.05, rate_limit_rad_s=20 * D),
        # seed 13: neither the session the cause was found on (11) nor the one reported (12)
        remnant=Remnant(std_rad=0.3 * D, seed=13),
        gain_schedule=GainSchedule((0.0, 40.0, 50.0, 85.0, 90.0), (1.0, 1.0, 4.0, 4.0, 1.0)),
    )
    session = fly(spec)
    assert session.stop is None
    path = tmp_path / "cub.csv"
    write_csv(path, history(session))
    res = analyse_record(read_log(path), AnalyseOptions(compensators=()))
    wi = res.whatif
    assert wi is not None
    ep = wi.episode
    assert ep is not None, wi
    assert ep.observed_frequency_rad_s == pytest.approx(3.4, rel=0.1)  # what JSBSim flew
    assert abs(ep.frequency_ratio - 1.0) <= 0.3, ep
    assert 0.5 <= ep.amplitude_ratio <= 2.0, ep
    assert wi.run, wi.reason
    assert any("stop" in n for n in wi.notes)
