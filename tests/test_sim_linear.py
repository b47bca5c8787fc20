"""The simulator against independent computation: python-control, step halving, the reference loop."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import control as ct
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pio_inspect.config import ModelConfig, load_model_config
from pio_inspect.sim import GainSchedule, Remnant, simulate
from pio_inspect.sim import kernel as sim_kernel
from pio_inspect.sim.simulate import prepare, run_prepared
from pio_inspect.sim.verdict import VerdictOptions, verdict_from_stats

PAPER = Path(__file__).resolve().parents[1] / "docs" / "examples" / "paper_uav.toml"


def _paper() -> ModelConfig:
    return load_model_config(PAPER)


def _linear(c: ModelConfig) -> ModelConfig:
    """The paper's loop without rate limit and without the PCD."""
    return dataclasses.replace(
        c, actuator=dataclasses.replace(c.actuator, rate_limit_rad_s=None), pcd=None
    )


def _rms_rel(a: np.ndarray, ref: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - ref) ** 2)) / np.sqrt(np.mean(ref**2)))


def _control_closed_loop(c: ModelConfig, pade_order: int = 6) -> ct.StateSpace:
    s = ct.tf("s")
    p = c.pilot
    pilot = p.kp * (p.tl_s * s + 1) / (p.ti_s * s + 1) * ct.tf(*ct.pade(p.tau_s, pade_order))
    vehicle = (
        ct.tf(*ct.pade(c.vehicle.delay_s, pade_order))
        / (c.actuator.time_constant_s * s + 1)
        * ct.tf(list(c.vehicle.num), list(c.vehicle.den))
    )
    return ct.ss(ct.feedback(pilot * vehicle / s, 1))


@pytest.mark.parametrize(("task", "third_order"), [("step", False), ("sines", False), ("step", True)])
def test_linear_loop_matches_python_control_forced_response(task: str, third_order: bool) -> None:
    c = _linear(_paper())
    if third_order:  # a vehicle of another order takes the kernel's general state update
        den = tuple(np.polymul(c.vehicle.den, [0.05, 1.0]))
        c = dataclasses.replace(c, vehicle=dataclasses.replace(c.vehicle, den=den))
    if task == "sines":
        c = dataclasses.replace(
            c,
            input=dataclasses.replace(
                c.input,
                kind="sines",
                amplitudes_rad=(0.02, 0.01, 0.005),
                frequencies_rad_s=(0.5, 1.3, 3.7),
            ),
        )
    r = simulate(c, duration_s=20.0)
    ref = ct.forced_response(_control_closed_loop(c), r.time_s, r.target_rad)
    assert _rms_rel(r.pitch_rad, np.asarray(ref.outputs)) < 0.01


def test_halving_the_step_changes_histories_by_under_one_percent() -> None:
    c = _paper()
    for use_pcd in (False, True):
        coarse = simulate(c, use_pcd=use_pcd, dt_s=0.001, duration_s=30.0)
        fine = simulate(c, use_pcd=use_pcd, dt_s=0.0005, duration_s=30.0)
        for name in ("pitch_rad", "pitch_rate_rad_s", "surface_rad"):
            a = getattr(coarse, name)
            b = getattr(fine, name)[::2]
            assert _rms_rel(a, b) < 0.01, (use_pcd, name)


def test_fractional_delays_interpolate_between_whole_steps() -> None:
    # a delay of 0.1705 s at 1 ms lies between the runs with 0.170 s and 0.171 s
    c = _linear(_paper())
    runs = [
        simulate(
            dataclasses.replace(c, vehicle=dataclasses.replace(c.vehicle, delay_s=d)),
            duration_s=5.0,
        ).pitch_rad
        for d in (0.170, 0.1705, 0.171)
    ]
    assert _rms_rel(runs[1], 0.5 * (runs[0] + runs[2])) < 1e-3
    assert _rms_rel(runs[0], runs[2]) > 1e-3  # the check above is not trivially true


def test_numba_kernel_is_bit_identical_to_the_plain_python_loop() -> None:
    c = _paper()
    inputs = prepare(
        c,
        duration_s=3.0,
        remnant=Remnant(std_rad=0.002, bandwidth_rad_s=4.0, seed=3),
        gain_schedule=GainSchedule((0.0, 3.0), (1.0, 2.0)),
    )
    fast = run_prepared(inputs)
    v = inputs.vehicle
    hist, stats = sim_kernel.run_loop_python(
        inputs.n, inputs.p, inputs.ip, v.phi, v.g0, v.g1, v.cq, v.ct, inputs.target,
        inputs.kpfac, inputs.remnant, inputs.sos, inputs.sos.size // 6, inputs.i_a, inputs.i_b,
        step=inputs.step, cp=inputs.cp,
    )  # fmt: skip
    assert np.array_equal(hist["theta"], fast.pitch_rad)
    assert np.array_equal(hist["surf"], fast.surface_rad)
    assert np.array_equal(hist["pcd"], fast.pcd_out_rad)
    assert np.array_equal(hist["sat"] > 0.5, fast.rate_saturated)
    ref_verdict = verdict_from_stats(
        stats, inputs.n, inputs.dt_s, inputs.i_a, inputs.i_b, VerdictOptions()
    )
    assert ref_verdict == fast.verdict


def test_constant_gain_schedule_equals_scaled_kp() -> None:
    c = _paper()
    half = dataclasses.replace(c, pilot=dataclasses.replace(c.pilot, kp=c.pilot.kp / 2))
    a = simulate(c, duration_s=10.0)
    b = simulate(half, duration_s=10.0, gain_schedule=GainSchedule((0.0,), (2.0,)))
    np.testing.assert_allclose(b.pitch_rad, a.pitch_rad, rtol=1e-9, atol=1e-12)


@settings(max_examples=8, deadline=None)
@given(scale=st.floats(min_value=0.1, max_value=20.0), pcd=st.booleans())
def test_loop_without_rate_limit_is_homogeneous(scale: float, pcd: bool) -> None:
    # every block, the PCD k|x|sign(Wx) included, is positively homogeneous of degree 1
    c = _paper()
    c = dataclasses.replace(c, actuator=dataclasses.replace(c.actuator, rate_limit_rad_s=None))
    base = simulate(c, use_pcd=pcd, dt_s=0.002, duration_s=4.0)
    big = dataclasses.replace(
        c, input=dataclasses.replace(c.input, amplitude_rad=c.input.amplitude_rad * scale)
    )
    scaled = simulate(big, use_pcd=pcd, dt_s=0.002, duration_s=4.0)
    np.testing.assert_allclose(scaled.pitch_rad, scale * base.pitch_rad, rtol=1e-7, atol=1e-12)


def test_recorded_target_replaces_the_task() -> None:
    c = _paper()
    a = simulate(c, duration_s=5.0)
    b = simulate(c, target_rad=a.target_rad.copy())
    np.testing.assert_array_equal(a.pitch_rad, b.pitch_rad)
    with pytest.raises(ValueError, match="duration_s"):
        simulate(c, target_rad=a.target_rad, duration_s=9.0)
    with pytest.raises(ValueError, match="dt_s"):
        simulate(c, dt_s=0.0)


def test_verdict_growth_and_frequency_match_the_dominant_closed_loop_pole() -> None:
    # a growing linear oscillation exp(sigma t) sin(w t): RMS over consecutive 20 s windows grows
    # by exp(20 sigma); sigma + jw is the closed loop's dominant pole (python-control, Pade)
    c = _linear(_paper())
    poles = ct.poles(_control_closed_loop(c))
    dominant = poles[np.argmax(poles.real)]
    assert dominant.real > 0  # the paper's pilot: just unstable
    v = simulate(c, duration_s=60.0).verdict
    assert v.growth_ratio == pytest.approx(np.exp(20.0 * dominant.real), rel=0.01)
    assert v.frequency_rad_s == pytest.approx(dominant.imag, rel=0.005)
    assert v.pio


def test_pcd_with_equal_time_constants_and_unit_gain_is_transparent() -> None:
    # T1 = T2: W = 1, so k|x| sign(Wx) = x exactly for k = 1
    c = _paper()
    assert c.pcd is not None
    flat = dataclasses.replace(c, pcd=dataclasses.replace(c.pcd, t1_s=0.5, t2_s=0.5, k=1.0))
    a = simulate(flat, use_pcd=True, duration_s=10.0)
    b = simulate(flat, use_pcd=False, duration_s=10.0)
    np.testing.assert_array_equal(a.pitch_rad, b.pitch_rad)


def test_to_pandas_carries_every_history_with_its_unit() -> None:
    r = simulate(_paper(), duration_s=2.0)
    df = r.to_pandas()
    assert len(df) == r.time_s.size == 2001
    np.testing.assert_array_equal(df["pitch_rad"].to_numpy(), r.pitch_rad)
    assert df["rate_saturated"].dtype == bool
    assert {"surface_rate_rad_s", "actuator_cmd_rad", "pcd_out_rad", "kp_factor"} <= set(df.columns)
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.dt_s = 1.0  # type: ignore[misc]


@settings(max_examples=15, deadline=None)
@given(
    kp=st.floats(0.05, 2.0),
    tl=st.floats(0.0, 1.0),
    ti=st.floats(0.01, 1.0),
    tau=st.floats(0.0, 0.3),
    delay=st.floats(0.0, 0.3),
    rate_deg_s=st.one_of(st.none(), st.floats(1.0, 50.0)),
    pos_deg=st.one_of(st.none(), st.floats(0.5, 20.0)),
    pcd=st.booleans(),
    dt=st.sampled_from([0.001, 0.0013, 0.004]),
)
def test_kernel_equals_reference_loop_for_any_parameters(
    kp: float,
    tl: float,
    ti: float,
    tau: float,
    delay: float,
    rate_deg_s: float | None,
    pos_deg: float | None,
    pcd: bool,
    dt: float,
) -> None:
    c = _paper()
    c = dataclasses.replace(
        c,
        pilot=dataclasses.replace(c.pilot, kp=kp, tl_s=tl, ti_s=ti, tau_s=tau),
        vehicle=dataclasses.replace(c.vehicle, delay_s=delay),
        actuator=dataclasses.replace(
            c.actuator,
            rate_limit_rad_s=None if rate_deg_s is None else np.radians(rate_deg_s),
            position_limit_rad=None if pos_deg is None else np.radians(pos_deg),
        ),
    )
    inputs = prepare(c, use_pcd=pcd, dt_s=dt, duration_s=1.5, remnant=Remnant(0.01, 5.0, 2))
    fast = run_prepared(inputs)
    v = inputs.vehicle
    hist, _ = sim_kernel.run_loop_python(
        inputs.n, inputs.p, inputs.ip, v.phi, v.g0, v.g1, v.cq, v.ct, inputs.target,
        inputs.kpfac, inputs.remnant, inputs.sos, inputs.sos.size // 6, inputs.i_a, inputs.i_b,
        step=inputs.step, cp=inputs.cp,
    )  # fmt: skip
    np.testing.assert_array_equal(hist["theta"], fast.pitch_rad)
    np.testing.assert_array_equal(hist["cmd"], fast.actuator_cmd_rad)
    if pos_deg is not None:
        assert np.max(np.abs(fast.surface_rad)) <= np.radians(pos_deg)


@pytest.mark.parametrize(
    ("options", "pio"),
    [
        (VerdictOptions(amplitude_threshold_deg=0.0, growth_threshold=0.0), True),
        (VerdictOptions(amplitude_threshold_deg=math.inf), False),
    ],
)
def test_prepared_run_keeps_the_verdict_options_given_to_prepare(
    options: VerdictOptions, pio: bool
) -> None:
    # thresholds every finite run meets (or none can): the verdict is known without simulating
    c = _paper()
    inputs = prepare(c, duration_s=3.0, verdict_options=options)
    prepared = run_prepared(inputs)
    assert prepared.verdict.pio is pio
    assert prepared.verdict == simulate(c, duration_s=3.0, verdict_options=options).verdict
