"""The loop's one actuator type: the configuration's ``[actuator]`` and a fitted actuator hold it."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import control
import numpy as np
import pytest
from scipy import signal

from pio_inspect.config import ActuatorConfig, load_model_config
from pio_inspect.identify import fit_actuator
from pio_inspect.identify.vehicle import ActuatorFit, VehicleModelFit
from pio_inspect.loop import Actuator

ROOT = Path(__file__).resolve().parents[1]
PAPER_TAU_S = 0.076  # the paper's 1/(0.076 s + 1)


def _fitted_paper_actuator() -> ActuatorFit:
    """:func:`fit_actuator` on the paper's actuator, its position from python-control."""
    dt = 0.01
    t = np.arange(0.0, 30.0, dt)
    b, a = signal.butter(2, 2.0 * 2 * dt)
    cmd = np.asarray(signal.lfilter(b, a, np.random.default_rng(7).standard_normal(t.size))) * 0.2
    sys = control.tf([1.0], [PAPER_TAU_S, 1.0])
    pos = np.asarray(control.forced_response(sys, t, cmd).outputs)
    return fit_actuator(cmd, pos, dt)


def test_the_configuration_and_the_fit_hold_one_actuator() -> None:
    """``[actuator]`` is the loop's Actuator; the fit wraps one and reads its time constant through,
    and with the saturation check's rate limit it is the configuration's actuator."""
    cfg = load_model_config(ROOT / "docs" / "examples" / "paper_uav.toml")
    assert ActuatorConfig is Actuator
    assert type(cfg.actuator) is Actuator
    assert cfg.actuator.time_constant_s == PAPER_TAU_S
    assert cfg.actuator.rate_limit_rad_s == pytest.approx(math.radians(6.0))

    fit = _fitted_paper_actuator()
    assert type(fit.actuator) is Actuator
    assert fit.actuator.rate_limit_rad_s is None  # a command-to-position fit sees no limit
    assert fit.time_constant_s == fit.actuator.time_constant_s
    assert fit.time_constant_s == pytest.approx(PAPER_TAU_S, rel=0.03)
    assert fit.delay_s == pytest.approx(0.0, abs=0.01)
    assert fit.gain == pytest.approx(1.0, rel=0.01)

    limited = fit.actuator.with_rate_limit(cfg.actuator.rate_limit_rad_s)
    assert type(limited) is type(cfg.actuator)
    assert limited.rate_limit_rad_s == cfg.actuator.rate_limit_rad_s
    assert limited.time_constant_s == pytest.approx(cfg.actuator.time_constant_s, rel=0.03)
    assert dataclasses.replace(limited, time_constant_s=PAPER_TAU_S) == cfg.actuator


def test_the_vehicle_fit_document_keeps_its_actuator_keys() -> None:
    """``vehicle_model.actuator`` of ``analyse --json`` keeps its keys, read through the wrapper."""
    cfg = load_model_config(ROOT / "docs" / "examples" / "paper_uav.toml")
    act = ActuatorFit(Actuator(0.05), delay_s=0.02, gain=0.9, vaf=0.97)
    fit = VehicleModelFit(
        vehicle=cfg.vehicle,
        vaf=0.9,
        order="second-order",
        input_signal="stick_pitch",
        window_s=(0.0, 10.0),
        used_fraction=1.0,
        sample_rate_hz=50.0,
        actuator=act,
    )
    doc = fit.to_dict()
    assert doc["actuator_time_constant_s"] == 0.05
    assert doc["actuator"] == {"time_constant_s": 0.05, "delay_s": 0.02, "gain": 0.9, "vaf": 0.97}
    assert fit.actuator_time_constant_s == 0.05
