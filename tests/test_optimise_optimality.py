"""The optimiser's optimum against a dense scan of the feasible set, on several vehicles.

The reference (tests/optimise_reference.py) shares no code with the optimiser's search: a grid
over ``TL, TI, tau_p`` with ``Kp`` found by a log scan and bisection to the resonance bound,
python-control's frequency response for the vehicle and its closed-loop poles (Pade delay) for
stability. The optimiser must land within 1% of the reference's crossover, at a point the
reference itself finds feasible, and say ``converged`` only where it did.

The vehicles: the paper's UAV; a lightly damped second-order with a zero above its poles (before
the fix the ridge scan was dead there: at ``Kp = 0.001`` the crossover fell below the grid, so
every ridge candidate was dropped; the answer was 24% below the reference); a short-period-like
vehicle, its zero ``1/T_theta2`` well below the short-period frequency (before, 36% below); the
paper's vehicle with 0.4 s of link delay; a very lightly damped one with delay, whose optimum has
the pilot's delay inside its range; and the docs' generic transport, whose optimum sits where a
plateau of ``|L|`` between its zero and its short period just clears 1 (before, 1.28 rad/s in the
TI = 1 basin, reported converged and unique; the reference finds 3.5 rad/s past the plateau).
The paper's UAV also with its PCD held, and with ``T1, T2`` free (``optimise_pcd``).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from pio_inspect.config import ActuatorConfig, ModelConfig, PilotConfig, VehicleConfig, load_model_config
from pio_inspect.optimise import (
    OptimiseBounds,
    OptimiseResult,
    gain_at_resonance_bound,
    optimise_pcd,
    optimise_pilot,
)
from tests.optimise_reference import (
    OMEGA,
    closed_loop_stable,
    crossover,
    dense_optimum,
    peak,
    unit_gain_loops,
    vehicle_response,
)

PAPER = load_model_config(Path(__file__).resolve().parents[1] / "docs" / "examples" / "paper_uav.toml")


def _vehicle(num: list[float], den: list[float], delay_s: float) -> ModelConfig:
    return dataclasses.replace(
        PAPER,
        vehicle=VehicleConfig(num=tuple(num), den=tuple(den), delay_s=delay_s),
        actuator=ActuatorConfig(time_constant_s=0.076),
        pcd=None,
        path="",
    )


VEHICLES = {
    "paper_uav": PAPER,
    "second_order_zero": _vehicle([1.82, 5.79], [1.0, 1.056, 6.97], 0.218),
    "short_period": _vehicle([12.7, 5.85], [1.0, 7.81, 23.2], 0.057),
    "long_delay": dataclasses.replace(PAPER, vehicle=dataclasses.replace(PAPER.vehicle, delay_s=0.4)),
    "light_damping_delay": _vehicle([8.71, 29.3], [1.0, 0.414, 3.53], 0.251),
    "generic_transport": dataclasses.replace(
        load_model_config(Path(__file__).resolve().parents[1] / "docs/examples/generic_transport.toml"),
        pcd=None,
    ),
}
B = OptimiseBounds()
AXES = [np.linspace(*B.tl_s, 26), np.linspace(*B.ti_s, 26), np.linspace(*B.tau_s, 5)]


def _independent(config: ModelConfig, p: PilotConfig) -> tuple[float, float, bool]:
    """The reference's own view of one pilot: (omega_c, M, stable)."""
    loop = p.kp * unit_gain_loops(vehicle_response(config), np.array([[p.tl_s, p.ti_s, p.tau_s]]), None)
    return (
        float(crossover(loop)[0]),
        float(peak(loop)[0]),
        closed_loop_stable(config, p.kp, p.tl_s, p.ti_s, p.tau_s),
    )


@pytest.mark.slow
@pytest.mark.parametrize("name", list(VEHICLES))
def test_optimum_is_within_one_percent_of_a_dense_scan(name: str) -> None:
    config = VEHICLES[name]
    ref = dense_optimum(config, AXES, [B.tl_s, B.ti_s, B.tau_s])
    assert ref.crossover_rad_s > 0
    assert closed_loop_stable(config, ref.kp, ref.tl_s, ref.ti_s, ref.tau_s)
    r: OptimiseResult = optimise_pilot(config, use_pcd=False)
    wc = r.loop.crossover_rad_s
    assert wc is not None
    # the optimiser's point, seen by the reference: feasible, the same crossover
    wc_ref_view, m, stable = _independent(config, r.pilot)
    assert stable
    assert r.loop.stable
    assert r.feasible
    assert 1.1 <= m <= 1.25 * (1 + 1e-3)
    assert wc_ref_view == pytest.approx(wc, rel=3e-3)
    # ... and not worse than the dense scan by more than 1%; converged means it
    assert wc >= 0.99 * ref.crossover_rad_s, (name, wc, ref)
    assert r.converged
    assert r.ridge_gain <= 1e-3
    # fragile where, by the reference's own evaluation, 1% less gain loses over 10% of the crossover
    lower = dataclasses.replace(r.pilot, kp=0.99 * r.pilot.kp)
    assert r.fragile == (_independent(config, lower)[0] < 0.9 * wc)
    assert r.fragile == (name == "generic_transport")


def test_gain_at_the_bound_puts_the_peak_on_it() -> None:
    # three loops of the reference's own making; the gain found by bisection on the same grid
    g = vehicle_response(VEHICLES["short_period"])
    shapes = np.array([[0.15, 0.001, 0.1], [0.3, 0.6, 0.1], [1.0, 0.001, 0.3]])
    l0 = unit_gain_loops(g, shapes, None)
    k = gain_at_resonance_bound(l0, 1.25)
    assert np.all(np.isfinite(k))
    assert peak(k[:, None] * l0) == pytest.approx(np.full(3, 1.25), rel=1e-9)
    # the first gain reaching the bound: just below it every frequency is under the bound
    for row, kk in zip(l0, k, strict=True):
        gains = np.geomspace(1e-3, kk * (1 - 1e-6), 200)
        assert np.all(peak(gains[:, None] * row[None, :]) < 1.25)
    # a loop whose gain can never reach the bound (|T| <= 1 where Re L >= 0)
    assert gain_at_resonance_bound(np.array([[1.0 + 1.0j, 2.0 + 0.0j]]), 1.25)[0] == math.inf
    with pytest.raises(ValueError, match="exceed 1"):
        gain_at_resonance_bound(l0, 1.0)
    assert OMEGA.size > 1000


@pytest.mark.slow
def test_free_pcd_optimum_against_a_scan_of_all_six_parameters() -> None:
    # optimise_pcd (the what-if's pcd_optimised) on the paper's vehicle: a coarser grid over the
    # five shape parameters (bounds included), Kp again by scan and bisection
    axes = [
        np.linspace(*B.tl_s, 6),
        np.array([B.ti_s[0], 0.5, B.ti_s[1]]),
        np.array([B.tau_s[0], 0.2]),
        np.linspace(*B.t1_s, 9),
        np.linspace(*B.t2_s, 9),
    ]
    ref = dense_optimum(PAPER, axes, [B.tl_s, B.ti_s, B.tau_s, B.t1_s, B.t2_s], pcd_k=1.0, refine=2)
    assert ref.crossover_rad_s > 0
    r = optimise_pcd(PAPER.vehicle, PAPER.actuator)
    assert r.pcd is not None
    assert r.feasible
    wc = r.loop.crossover_rad_s
    assert wc is not None
    p, c = r.pilot, r.pcd
    loop = p.kp * unit_gain_loops(
        vehicle_response(PAPER), np.array([[p.tl_s, p.ti_s, p.tau_s, c.t1_s, c.t2_s]]), c.k
    )
    assert float(peak(loop)[0]) <= 1.25 * (1 + 1e-3)
    assert float(crossover(loop)[0]) == pytest.approx(wc, rel=3e-3)
    assert wc >= 0.99 * ref.crossover_rad_s, (wc, ref)


@pytest.mark.slow
def test_optimum_with_the_papers_pcd_against_a_dense_scan() -> None:
    # the configuration's PCD held in the loop (its describing function, the reference's own numpy)
    pcd = PAPER.pcd
    assert pcd is not None
    axes = [*AXES, np.array([pcd.t1_s]), np.array([pcd.t2_s])]
    bounds = [B.tl_s, B.ti_s, B.tau_s, (pcd.t1_s, pcd.t1_s), (pcd.t2_s, pcd.t2_s)]
    ref = dense_optimum(PAPER, axes, bounds, pcd_k=pcd.k)
    r = optimise_pilot(PAPER)
    assert r.pcd == pcd
    wc = r.loop.crossover_rad_s
    assert wc is not None
    p = r.pilot
    loop = p.kp * unit_gain_loops(
        vehicle_response(PAPER), np.array([[p.tl_s, p.ti_s, p.tau_s, pcd.t1_s, pcd.t2_s]]), pcd.k
    )
    assert 1.1 <= float(peak(loop)[0]) <= 1.25 * (1 + 1e-3)
    assert float(crossover(loop)[0]) == pytest.approx(wc, rel=3e-3)
    assert wc >= 0.99 * ref.crossover_rad_s, (wc, ref)
    assert r.converged
