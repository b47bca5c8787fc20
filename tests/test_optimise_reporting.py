"""What optimise says about its search: convergence, a flat optimum, and which loop the config's pilot is in.

The flat-optimum claim is checked independently: along each reported range, with Kp re-trimmed
to M = 1.25 by a bisection on a dense grid (numpy only), the crossover stays within 2% of the
answer's; at a distinct optimum it falls by more at the ends of the search box.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from pio_inspect.cli import main
from pio_inspect.commands.optimise import format_optimise
from pio_inspect.config import ModelConfig, PCDConfig, load_model_config
from pio_inspect.freq.loop import analyse_loop
from pio_inspect.optimise import FLAT_TOLERANCE, OptimiseBounds, OptimiseResult, optimise_pilot

PAPER = Path(__file__).resolve().parents[1] / "docs" / "examples" / "paper_uav.toml"
W = np.linspace(0.05, 30.0, 60001)


@pytest.fixture(scope="module")
def paper() -> ModelConfig:
    return load_model_config(PAPER)


@pytest.fixture(scope="module")
def free(paper: ModelConfig) -> OptimiseResult:
    return optimise_pilot(paper, free_pcd=True, seed=0)


def _loop(config: ModelConfig, p: dict[str, float], pcd: PCDConfig | None) -> np.ndarray:
    s = 1j * W
    v, a = config.vehicle, config.actuator
    loop = (
        p["kp"]
        * (p["tl_s"] * s + 1)
        / (p["ti_s"] * s + 1)
        * np.exp(-s * (p["tau_s"] + v.delay_s))
        * np.polyval(v.num, s)
        / np.polyval(v.den, s)
        / (a.time_constant_s * s + 1)
        / s
    )
    if pcd is not None:
        phi = np.arctan(W * pcd.t1_s) - np.arctan(W * pcd.t2_s)
        a_ = np.abs(phi)
        loop = (
            loop
            * pcd.k
            * (
                1
                - (2 * a_ - np.sin(2 * a_)) / math.pi
                + 1j * np.sign(phi) * 2 / math.pi * np.sin(phi) ** 2
            )
        )
    return np.asarray(loop)


def _trimmed_crossover(config: ModelConfig, p: dict[str, float], pcd: PCDConfig | None) -> float:
    """The crossover with the largest Kp (from below) that keeps max |L/(1+L)| <= 1.25."""
    lo, hi = math.log(1e-3), math.log(1e2)
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        loop = _loop(config, dict(p, kp=math.exp(mid)), pcd)
        if float(np.max(np.abs(loop / (1 + loop)))) <= 1.25:
            lo = mid
        else:
            hi = mid
    mag = np.abs(_loop(config, dict(p, kp=math.exp(lo)), pcd))
    i = np.flatnonzero((mag[:-1] >= 1) & (mag[1:] < 1))
    return float(W[i[0]]) if i.size else 0.0


def _params(r: OptimiseResult) -> dict[str, float]:
    p = r.pilot
    out = {"kp": p.kp, "tl_s": p.tl_s, "ti_s": p.ti_s, "tau_s": p.tau_s}
    if r.pcd is not None:
        out.update(t1_s=r.pcd.t1_s, t2_s=r.pcd.t2_s)
    return out


def _with(r: OptimiseResult, name: str, value: float) -> tuple[dict[str, float], PCDConfig | None]:
    p = _params(r)
    p[name] = value
    pcd = r.pcd
    if pcd is not None and name in ("t1_s", "t2_s"):
        pcd = PCDConfig(t1_s=p["t1_s"], t2_s=p["t2_s"], k=pcd.k)
    return p, pcd


def test_free_pcd_optimum_is_reported_flat_and_is(paper: ModelConfig, free: OptimiseResult) -> None:
    assert not free.unique
    wc = free.loop.crossover_rad_s
    assert wc is not None
    names = {n for n, _, _ in free.flat}
    assert "tl_s" in names  # the lead and the gain trade against each other
    grid_slack = 2 * (W[1] - W[0]) / wc
    for name, lo, hi in free.flat:
        for value in (lo, hi):
            p, pcd = _with(free, name, value)
            other = _trimmed_crossover(paper, p, pcd)
            assert other >= (1 - FLAT_TOLERANCE - grid_slack - 0.005) * wc, (name, value, other, wc)


def test_free_pcd_seeds_reach_the_same_crossover(paper: ModelConfig, free: OptimiseResult) -> None:
    other = optimise_pilot(paper, free_pcd=True, seed=3)
    assert free.loop.crossover_rad_s is not None
    assert other.loop.crossover_rad_s == pytest.approx(free.loop.crossover_rad_s, rel=1e-3)


def test_a_distinct_optimum_is_reported_unique(paper: ModelConfig) -> None:
    r = optimise_pilot(paper, use_pcd=False, seed=3)
    assert r.unique
    wc = r.loop.crossover_rad_s
    assert wc is not None
    # moving the lead to either end of its range (Kp re-trimmed) costs more than the tolerance
    b = OptimiseBounds()
    for value in b.tl_s:
        p, pcd = _with(r, "tl_s", value)
        assert _trimmed_crossover(paper, p, pcd) < (1 - FLAT_TOLERANCE) * wc


def test_text_names_the_loop_and_the_search_state(
    paper: ModelConfig, free: OptimiseResult, capsys: pytest.CaptureFixture[str]
) -> None:
    doc = {"file": "paper.toml", **free.to_dict(), "limit_cycles": {}, "whatif": None}
    doc["config_pilot"] = {"loop": analyse_loop(paper, use_pcd=True).to_dict()}
    text = format_optimise(doc)
    assert "config's pilot (with the config's PCD)" in text
    assert doc["unique"] is False
    assert "not unique" in text
    assert "TL " in text.split("not unique", 1)[1]
    state = (
        "converged" if doc["converged"] else f"stopped at its limit of {doc['generations']} generations"
    )
    assert state in text
    # the command: the same pilot without the PCD is another loop, and says so
    assert main(["optimise", str(PAPER), "--no-pcd", "--no-replay"]) == 0
    text = capsys.readouterr().out
    line = text.split("config's pilot", 1)[1].splitlines()[0]
    assert line.startswith(" (without a PCD)")
    # ... an unstable one: its loop (numpy, dense grid) has a resonance peak far above 1.25
    p = paper.pilot
    loop = _loop(paper, {"kp": p.kp, "tl_s": p.tl_s, "ti_s": p.ti_s, "tau_s": p.tau_s}, None)
    assert float(np.max(np.abs(loop / (1 + loop)))) > 20.0
    assert "UNSTABLE" in line


def test_an_iteration_limit_is_not_called_convergence(paper: ModelConfig) -> None:
    r = optimise_pilot(paper, use_pcd=False, seed=1, maxiter=3)
    assert r.generations <= 3
    assert not r.converged
    assert r.to_dict()["converged"] is False


def test_round_off_amplitudes_read_none_with_the_floor(paper: ModelConfig, free: OptimiseResult) -> None:
    """A settled replay of the paper's config printed 'amplitude 5.19e-13 deg' (issue 17)."""
    doc = {"file": "paper.toml", **free.to_dict()}
    doc["config_pilot"] = {"loop": analyse_loop(paper, use_pcd=True).to_dict()}
    doc["limit_cycles"] = {
        "with_pcd": [{"frequency_rad_s": 2.0, "pitch_amplitude_deg": 3e-9, "stable": True}]
    }
    doc["whatif"] = {
        "without_pcd": {"pio": False, "amplitude_deg": 5.19e-13, "rate_saturated_fraction": 0.0},
        "with_pcd": {"pio": True, "amplitude_deg": 2.5, "rate_saturated_fraction": 0.4},
    }
    text = format_optimise(doc)
    assert "e-13" not in text
    assert "e-09" not in text
    assert "replay without pcd: no PIO, amplitude none (under 0.001 deg), rate-saturated 0%" in text
    assert "replay with pcd: PIO, amplitude 2.5 deg, rate-saturated 40%" in text
    assert "pitch none (under 0.001 deg) (stable)" in text


def test_a_better_point_on_the_ridge_check_is_not_called_convergence(
    paper: ModelConfig, free: OptimiseResult
) -> None:
    # the text follows the fields: converged only with both the tolerance met and no better point
    doc = {"file": "paper.toml", **free.to_dict(), "limit_cycles": {}, "whatif": None}
    doc["config_pilot"] = {"loop": analyse_loop(paper, use_pcd=True).to_dict()}
    if doc["converged"]:
        assert doc["global_converged"]
        assert doc["ridge_gain"] <= 1e-3
    doc.update(converged=False, global_converged=True, ridge_gain=0.05)
    line = next(x for x in format_optimise(doc).splitlines() if x.startswith("search"))
    assert "NOT converged" in line
    assert "5% higher" in line
    doc.update(ridge_gain=0.0)  # converged false on the exact re-evaluation's disagreement
    line = next(x for x in format_optimise(doc).splitlines() if x.startswith("search"))
    assert "NOT converged" in line
    assert "exact re-evaluation" in line
