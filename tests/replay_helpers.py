"""PIO sessions with known parameters and their truth replay (for tests/test_replay_*.py).

A session is the sample log's scenario (scripts/make_sample_logs.py) with its knobs exposed: the
paper's UAV, a first-order actuator with a rate limit, a McRuer pilot on a sum-of-sines task who
tightens up from Kp = 0.25 to ``kp_pio`` over 40-50 s, holds it to 85 s and relaxes by 90 s, and
a remnant. The truth replay runs :func:`pio_inspect.replay.predict_whatif` with the simulation's
own pilot, vehicle, actuator and rate limit in place of the identified ones.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

from parsers import LogRecord
from pio_inspect.analysis import AnalyseOptions, AnalysisResult, analyse_record
from pio_inspect.config import load_model_config
from pio_inspect.identify.pilot import PilotModelFit, PilotParams
from pio_inspect.identify.synthetic import record_from_simulation
from pio_inspect.identify.vehicle import ActuatorFit, SurfacePath, VehicleModelFit
from pio_inspect.loop import Vehicle
from pio_inspect.replay import WhatIfPrediction, predict_whatif
from pio_inspect.sim import GainSchedule, Remnant, simulate

DEG = math.pi / 180.0
ROOT = Path(__file__).resolve().parents[1]
TL_S, TI_S, TAU_S = 0.49, 0.6, 0.18
KP_CALM = 0.25


@dataclass(frozen=True)
class Session:
    """One simulated PIO session and its analysis.

    Attributes
    ----------
    rate_limit_deg_s, kp_pio, seed
        The knobs. [deg/s], [-], [-]
    record
        The log (rad units, 50 Hz).
    analysis
        ``analyse_record`` of it (identified models, episodes, the what-if).
    """

    rate_limit_deg_s: float
    kp_pio: float
    seed: int
    record: LogRecord
    analysis: AnalysisResult


def simulate_session(
    rate_limit_deg_s: float = 6.0,
    kp_pio: float = 0.6,
    seed: int = 42,
    *,
    remnant_deg: float = 0.3,
    duration_s: float = 90.0,
    relax: bool = False,
    sliding_window_s: float = 0.0,
) -> Session:
    """Simulate the scenario and analyse its log with the default options.

    ``relax`` brings the gain back to calm over 85-90 s as the sample does; without it the pilot
    holds ``kp_pio`` to the end, so that the episode's pilot is the constant one the truth replay
    has. Sliding-window pilot fits are off by default (they only matter where the episode's
    describing function cannot be measured, and they take most of the analysis's time).
    """
    base = load_model_config(ROOT / "docs" / "examples" / "paper_uav.toml")
    config = dataclasses.replace(
        base,
        actuator=dataclasses.replace(base.actuator, rate_limit_rad_s=rate_limit_deg_s * DEG),
        pilot=dataclasses.replace(base.pilot, kp=KP_CALM),
        pcd=None,
        input=dataclasses.replace(
            base.input,
            kind="sines",
            amplitudes_rad=(2.0 * DEG, 1.2 * DEG, 0.6 * DEG),
            frequencies_rad_s=(0.31, 0.73, 1.57),
            duration_s=duration_s,
        ),
    )
    factor = kp_pio / KP_CALM
    if relax:
        schedule = GainSchedule((0.0, 40.0, 50.0, 85.0, 90.0), (1.0, 1.0, factor, factor, 1.0))
    else:
        schedule = GainSchedule((0.0, 40.0, 50.0), (1.0, 1.0, factor))
    run = simulate(
        config,
        dt_s=0.002,
        remnant=Remnant(remnant_deg * DEG, 5.0, seed),
        gain_schedule=schedule,
    )
    record = record_from_simulation(run, 50.0, file=f"rl{rate_limit_deg_s:g}-kp{kp_pio:g}-s{seed}")
    analysis = analyse_record(record, AnalyseOptions(sliding_window_s=sliding_window_s))
    return Session(rate_limit_deg_s, kp_pio, seed, record, analysis)


def truth_replay(session: Session, unit_rad: float = 1.0) -> WhatIfPrediction:
    """The what-if replay of ``session`` with the simulation's own parameters.

    ``unit_rad`` is the angle one unit of the log's stick and surface stands for (1 for a log in
    radians; 10 deg for the sample logs' normalised stick and surface).
    """
    res = session.analysis
    assert res.whatif is not None
    assert res.rate_saturation is not None
    base = load_model_config(ROOT / "docs" / "examples" / "paper_uav.toml")
    unit = "rad" if unit_rad == 1.0 else "1"
    airframe = VehicleModelFit(
        vehicle=Vehicle(tuple(c * unit_rad for c in base.vehicle.num), base.vehicle.den, 0.0),
        vaf=1.0,
        order="second-order",
        input_signal="elevator",
        window_s=res.window_s,
        used_fraction=1.0,
        sample_rate_hz=50.0,
    )
    path = SurfacePath(
        "elevator",
        ActuatorFit(base.actuator.time_constant_s, base.vehicle.delay_s, 1.0, 1.0),
        airframe,
    )
    vehicle = dataclasses.replace(airframe, input_signal="stick_pitch", surface_path=path)
    worst = max(res.episodes, key=lambda e: e.amplitude_deg)
    fit = PilotModelFit(
        params=PilotParams(session.kp_pio / unit_rad, TL_S, TI_S, TAU_S),
        std=PilotParams(0.0, 0.0, 0.0, 0.0),
        covariance=tuple(tuple(0.0 for _ in range(4)) for _ in range(4)),
        vaf=1.0,
        window_s=(worst.start_s, worst.end_s),
        method="frequency-domain",
        confidence="high",
        response_std_db=0.0,
        response_std_deg=0.0,
        forcing_rad_s=(0.31, 0.73, 1.57),
    )
    saturation = dataclasses.replace(
        res.rate_saturation,
        signal="elevator",
        unit=unit,
        rate_limit_per_s=session.rate_limit_deg_s * DEG / unit_rad,
    )
    return predict_whatif(
        session.record,
        pilot=fit,
        vehicle=vehicle,
        saturation=saturation,
        episodes=res.episodes,
        window_s=res.window_s,
        target_name="pitch_target",
        stick_full_scale_rad=10 * DEG,
        pcd=res.whatif.pcd,
    )
