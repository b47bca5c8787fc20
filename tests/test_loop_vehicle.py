"""The loop's one vehicle type: its responses against python-control, and the types that wrap it."""

from __future__ import annotations

import math
from pathlib import Path

import control
import numpy as np
import pytest

from pio_inspect.config import VehicleConfig, load_model_config
from pio_inspect.hq.transient import transient_criterion
from pio_inspect.identify.vehicle import VehicleModelFit
from pio_inspect.loop import Vehicle

ROOT = Path(__file__).resolve().parents[1]
W = np.geomspace(0.05, 50.0, 200)
CASES = [
    ((29.1, 126.585), (1.0, 7.3, 25.6), 0.17),
    ((2.0,), (1.0, 0.8), 0.05),
    ((1.0, 2.0), (1.0, 3.0, 3.0, 1.0), 0.0),
]


def _control(
    num: tuple[float, ...], den: tuple[float, ...], tau_a: float | None
) -> control.TransferFunction:
    sys = control.tf(list(num), list(den))
    return sys if tau_a is None else sys * control.tf([1.0], [tau_a, 1.0])


@pytest.mark.parametrize(("num", "den", "delay"), CASES)
@pytest.mark.parametrize("tau_a", [None, 0.076])
def test_responses_match_python_control(
    num: tuple[float, ...], den: tuple[float, ...], delay: float, tau_a: float | None
) -> None:
    v = Vehicle(num, den, delay)
    rate = _control(num, den, tau_a)
    ref = np.asarray(control.frequency_response(rate, W).complex).reshape(-1) * np.exp(-1j * W * delay)
    np.testing.assert_allclose(v.response(W, tau_a), ref, rtol=1e-10)
    att = rate * control.tf([1.0], [1.0, 0.0])
    ref_att = np.asarray(control.frequency_response(att, W).complex).reshape(-1) * np.exp(
        -1j * W * delay
    )
    np.testing.assert_allclose(v.attitude_response(W, tau_a), ref_att, rtol=1e-10)
    np.testing.assert_allclose(v.attitude_function(tau_a)(W), ref_att, rtol=1e-10)
    _, d = v.rate_tf(tau_a)
    np.testing.assert_allclose(np.asarray(rate.den[0][0]) / rate.den[0][0][0], np.asarray(d) / d[0])


def test_the_configuration_and_the_fit_hold_one_vehicle() -> None:
    """``[vehicle]`` is the loop's Vehicle; a fit wraps one and reads its coefficients through."""
    cfg = load_model_config(ROOT / "docs" / "examples" / "paper_uav.toml")
    assert VehicleConfig is Vehicle
    assert isinstance(cfg.vehicle, Vehicle)
    fit = VehicleModelFit(
        vehicle=cfg.vehicle,
        vaf=0.9,
        order="second-order",
        input_signal="stick_pitch",
        window_s=(0.0, 10.0),
        used_fraction=1.0,
        sample_rate_hz=50.0,
    )
    assert (fit.num, fit.den, fit.delay_s) == (cfg.vehicle.num, cfg.vehicle.den, cfg.vehicle.delay_s)
    np.testing.assert_array_equal(fit.response(W), cfg.vehicle.response(W))
    assert fit.actuator_time_constant_s is None
    doc = fit.to_dict()
    assert doc["num"] == list(cfg.vehicle.num)
    assert doc["delay_s"] == cfg.vehicle.delay_s


@pytest.mark.parametrize("name", ["paper_uav.toml", "generic_transport.toml"])
def test_transient_matches_a_python_control_step(name: str) -> None:
    """The transient criterion's step (scipy on the one vehicle transfer function) against
    python-control's step response of the same loop, shifted by the delay."""
    cfg = load_model_config(ROOT / "docs" / "examples" / name)
    r = transient_criterion(cfg, dt_s=1e-3)
    assert r.applicable
    sys = _control(cfg.vehicle.num, cfg.vehicle.den, cfg.actuator.time_constant_s)
    gain = float(np.real(control.dcgain(sys)))
    poles = np.asarray(sys.poles())
    duration = min(max(10.0 / float(np.min(np.abs(poles.real))), 5.0), 120.0)
    t = np.arange(0.0, duration + cfg.vehicle.delay_s + 1e-3, 1e-3)
    y = np.asarray(control.step_response(sys, T=t).outputs, dtype=float).reshape(-1)
    q = np.interp(t - cfg.vehicle.delay_s, t, y, left=0.0) * math.copysign(1.0, gain)
    assert r.omega_ss_rad_s == pytest.approx(abs(gain), rel=1e-12)
    assert r.d_omega1_rad_s == pytest.approx(float(q.max()) - abs(gain), rel=1e-9, abs=1e-12)
    slope = np.gradient(q, t)
    i = int(np.argmax(slope))
    assert r.tau0_s == pytest.approx(float(t[i] - q[i] / slope[i]), rel=1e-9)
