"""The Compensator protocol and its implementations (pio_inspect.loop)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pio_inspect.config import PCDConfig, load_model_config
from pio_inspect.freq.describing import actuator_df, pcd_df, rate_limiter_df_triangle
from pio_inspect.freq.loop import analyse_loop
from pio_inspect.loop import (
    PCD,
    CommandGain,
    Compensator,
    CompensatorError,
    PhaseCompensatedRateLimiter,
    gain_for_resonance_bound,
    pcrl_df,
    plain_rate_limiter_df,
)
from pio_inspect.loop.rate_limiter import COMPENSATION_ONSET, TRIANGLE_ONSET, pcrl_series
from pio_inspect.sim import simulate


@pytest.fixture(scope="module")
def paper():  # type: ignore[no-untyped-def]
    return load_model_config("docs/examples/paper_uav.toml")


def test_every_compensator_meets_the_protocol() -> None:
    for c in (PCD(0.8, 0.35), CommandGain(0.5), PhaseCompensatedRateLimiter(0.1)):
        assert isinstance(c, Compensator)
        assert c.name
        assert c.label
        assert isinstance(c.params(), dict)
        assert len(c.kernel_params(0.001)) <= 5


def test_the_config_pcd_is_the_compensator() -> None:
    assert PCDConfig is PCD


@pytest.mark.parametrize(
    ("build", "parameter"),
    [
        (lambda: PCD(0.0, 0.35), "t1_s"),
        (lambda: PCD(0.8, -1.0), "t2_s"),
        (lambda: PCD(0.8, 0.35, 0.0), "k"),
        (lambda: PCD(0.8, math.nan), "t2_s"),
        (lambda: CommandGain(0.0), "gain"),
        (lambda: PhaseCompensatedRateLimiter(-2.0), "rate_limit_per_s"),
    ],
)
def test_invalid_parameters_name_the_parameter(build, parameter: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(CompensatorError) as err:
        build()
    assert err.value.parameter == parameter
    assert parameter in str(err.value)


def test_pcd_describing_function_is_the_papers(paper) -> None:  # type: ignore[no-untyped-def]
    w = np.geomspace(0.1, 20, 50)
    assert np.array_equal(PCD(0.8, 0.35).describing_function(w), pcd_df(w, 0.8, 0.35))


def test_pcd_through_the_protocol_runs_the_same_numbers(paper) -> None:  # type: ignore[no-untyped-def]
    a = simulate(paper, use_pcd=True, duration_s=20.0)
    b = simulate(paper, compensator=PCD(0.8, 0.35, 1.0), duration_s=20.0)
    assert np.array_equal(a.pitch_rad, b.pitch_rad)


def test_command_gain_is_a_gain_in_the_loop(paper) -> None:  # type: ignore[no-untyped-def]
    # halving the stick gain is the pilot with half the Kp (the gain sits after the pilot's delay)
    import dataclasses

    half = dataclasses.replace(paper, pilot=dataclasses.replace(paper.pilot, kp=0.3))
    a = simulate(paper, compensator=CommandGain(0.5), duration_s=20.0)
    b = simulate(half, use_pcd=False, duration_s=20.0)
    np.testing.assert_allclose(a.pitch_rad, b.pitch_rad, rtol=0, atol=1e-12)


def test_command_gain_brings_the_loop_to_the_resonance_bound(paper) -> None:  # type: ignore[no-untyped-def]
    g = gain_for_resonance_bound(paper)
    assert 0 < g.gain < 1  # the paper's pilot at Kp 0.6 sits above the bound without its PCD
    import dataclasses

    pilot = dataclasses.replace(paper.pilot, kp=paper.pilot.kp * g.gain)
    loop = analyse_loop(paper, use_pcd=False, pilot=pilot)
    assert loop.stable
    assert loop.resonance_peak == pytest.approx(1.25, abs=2e-3)


def test_plain_rate_limiter_df_agrees_with_the_actuator_df_of_a_fast_actuator() -> None:
    # an independent path: the RK4 periodic steady state of x' = clip((u - x)/T, -R, R), T -> 0
    for r in (1.2, 1.5, 1.8, 2.5, 5.0):
        a = plain_rate_limiter_df(r, 1.0, 1.0)
        b = actuator_df(r, 1.0, 1e-4, 1.0)
        assert abs(a - b) < 2e-3, r
    t = rate_limiter_df_triangle(3.0, 1.0, 1.0)
    assert abs(plain_rate_limiter_df(3.0, 1.0, 1.0) - t) < 1e-12


@pytest.mark.parametrize("r", [0.8, 1.2, 1.45, 1.55, 1.7, 2.4, 4.0, 10.0])
def test_pcrl_describing_function_matches_its_simulation(r: float) -> None:
    amp, w, rate, dt = 1.0, 2.0, 2.0 / r, 1e-4
    t = np.arange(0.0, 120.0, dt)
    x = amp * np.clip(t / 80.0, 0.0, 1.0) * np.sin(w * t)
    y = pcrl_series(x, dt, rate)
    n = round(2 * math.pi / w / dt)
    th = w * t[-n:]
    sim = (2 / n * np.sum(y[-n:] * np.sin(th)) + 2j / n * np.sum(y[-n:] * np.cos(th))) / amp
    assert abs(sim - pcrl_df(amp, w, rate)) < 2e-3


def test_pcrl_removes_the_plain_limiters_lag_in_the_triangle_regime() -> None:
    for r in (TRIANGLE_ONSET, 3.0, 8.0):
        n = pcrl_df(r, 1.0, 1.0)
        plain = plain_rate_limiter_df(r, 1.0, 1.0)
        assert abs(n) == pytest.approx(abs(plain), rel=1e-9)  # same gain 4/(pi r)
        assert np.angle(n) == 0.0
        assert np.angle(plain) < -0.5
    assert 1.0 < COMPENSATION_ONSET < math.pi / 2
    from pio_inspect.loop.rate_limiter import compensated_onset

    assert compensated_onset() == pytest.approx(COMPENSATION_ONSET, abs=1e-12)


def test_pcrl_keeps_the_physical_actuator_off_its_limit(paper) -> None:  # type: ignore[no-untyped-def]
    import dataclasses

    big = dataclasses.replace(
        paper, input=dataclasses.replace(paper.input, amplitude_rad=math.radians(10))
    )
    plain = simulate(big, use_pcd=False, duration_s=40.0)
    comp = PhaseCompensatedRateLimiter.for_actuator(paper.actuator.rate_limit_rad_s)
    run = simulate(big, compensator=comp, duration_s=40.0)
    assert plain.verdict.rate_saturated_fraction > 0.05
    assert run.verdict.rate_saturated_fraction == 0.0
    assert float(np.nanmax(np.abs(run.surface_rate_rad_s))) <= paper.actuator.rate_limit_rad_s


def test_pcrl_limit_cycle_matches_the_simulated_one(paper) -> None:  # type: ignore[no-untyped-def]
    # the paper's loop without its PCD is linearly unstable at its phase crossover; the limiter
    # bounds the oscillation where its describing function balances the loop
    import dataclasses

    from pio_inspect.loop.rate_limiter import pcrl_limit_cycle

    comp = PhaseCompensatedRateLimiter.for_actuator(paper.actuator.rate_limit_rad_s)
    cycle = pcrl_limit_cycle(paper, comp)
    assert cycle is not None
    big = dataclasses.replace(
        paper, input=dataclasses.replace(paper.input, amplitude_rad=math.radians(5))
    )
    run = simulate(big, compensator=comp, duration_s=60.0)
    tail = run.pitch_rad[run.time_s >= 40.0]
    amp = 0.5 * float(np.ptp(tail - tail.mean()))
    assert amp == pytest.approx(cycle.pitch_amplitude_rad, rel=0.25)
    assert run.verdict.frequency_rad_s == pytest.approx(cycle.frequency_rad_s, rel=0.05)


def test_kernel_agrees_with_a_second_simulation_path(paper) -> None:  # type: ignore[no-untyped-def]
    # benchmarks/eval_correctors.py's second path: python-control's zero-order-hold blocks at
    # 0.5 ms, whole-step delays (the kernel: first-order hold at 1 ms, interpolated delays)
    import dataclasses
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    from eval_correctors import measure, second_path

    cfg = dataclasses.replace(
        paper, input=dataclasses.replace(paper.input, amplitude_rad=math.radians(3), duration_s=60.0)
    )
    for comp in (
        PCD(0.8, 0.35),
        CommandGain(0.5),
        PhaseCompensatedRateLimiter.for_actuator(paper.actuator.rate_limit_rad_s),
    ):
        run = simulate(cfg, compensator=comp)
        t2 = np.arange(round(60.0 / 0.0005) + 1) * 0.0005
        a1, f1 = measure(run.time_s, run.pitch_rad)
        a2, f2 = measure(t2, second_path(cfg, comp))
        assert a1 == pytest.approx(a2, rel=0.1, abs=0.02), comp.label
        if a1 > 0.1:
            assert f1 == pytest.approx(f2, rel=0.03), comp.label


def test_the_frequency_domain_loop_takes_a_compensators_describing_function(paper) -> None:  # type: ignore[no-untyped-def]
    import dataclasses

    from pio_inspect.freq.loop import open_loop_function

    w = np.geomspace(0.1, 10.0, 50)
    with_pcd = open_loop_function(paper, use_pcd=True)(w)
    via = open_loop_function(paper, use_pcd=False, compensator=PCD(0.8, 0.35))(w)
    np.testing.assert_allclose(via, with_pcd, rtol=1e-14)
    half = open_loop_function(paper, use_pcd=False, compensator=CommandGain(0.5))(w)
    slow = dataclasses.replace(paper.pilot, kp=0.5 * paper.pilot.kp)
    np.testing.assert_allclose(half, open_loop_function(paper, use_pcd=False, pilot=slow)(w), rtol=1e-14)


def test_an_optimised_pcd_at_the_search_bounds_says_so() -> None:
    """The paper's PCD lies inside the optimiser's 0.01-2 s; one at both edges (the sample's
    answer, T1 2 s and T2 0.01 s) is the search's edge, and the corrector's note says it."""
    from pio_inspect.loop.pcd import PAPER_PCD, PCD, at_search_bounds

    assert at_search_bounds(PAPER_PCD) == ""
    edge = at_search_bounds(PCD(t1_s=2.0, t2_s=0.01, k=1.0))
    assert "T1 and T2 at the search's bounds (0.01-2 s)" in edge
    assert at_search_bounds(PCD(t1_s=2.0, t2_s=0.35, k=1.0)).startswith("; T1 at")
