"""The what-if stage (pio_inspect.whatif): the four correctors, the ratios, ``best``, the refusals."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from pio_inspect.cli import main
from pio_inspect.config import load_model_config
from pio_inspect.identify.pilot import PilotModelFit, PilotParams
from pio_inspect.loop import CommandGain, PhaseCompensatedRateLimiter
from pio_inspect.sim import simulate
from pio_inspect.whatif import (
    CORRECTOR_NAMES,
    PAPER_PCD,
    CompensatorRun,
    WhatIfResult,
    build_correctors,
    choose_best,
    parse_corrector_names,
    suppression_ratio,
    tracking_error_ratio,
    whatif,
)
from pio_inspect.whatif.replay import (
    ReplayedEpisode,
    WhatIfPrediction,
    refusal_before_replay,
    reproduction_refusal,
)

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "docs" / "examples" / "paper_uav.toml"
LOG171 = ROOT.parent / "shared" / "real_logs" / "ardupilot-bin" / "log171.bin"


@pytest.fixture(scope="module")
def paper():  # type: ignore[no-untyped-def]
    return load_model_config(PAPER)


@pytest.fixture(scope="module")
def short_run(paper):  # type: ignore[no-untyped-def]
    return simulate(paper, use_pcd=False, duration_s=2.0)


def _entry(
    run, name: str, sup: float | None, cost: float | None, pio: bool = True, diverged: bool = False
):  # type: ignore[no-untyped-def]
    v = dataclasses.replace(run.verdict, pio=pio, diverged=diverged)
    return CompensatorRun(
        compensator=CommandGain(0.5),
        run=dataclasses.replace(run, verdict=v),
        amplitude_deg=1.0,
        frequency_rad_s=2.0,
        suppression_ratio=sup,
        tracking_error_ratio=cost,
        entry=name,
    )


def test_best_is_the_lowest_suppression_within_the_tracking_cost(short_run) -> None:  # type: ignore[no-untyped-def]
    runs = (
        _entry(short_run, "pcd", 0.9, 1.0),
        _entry(short_run, "cheap_but_costly", 0.1, 1.3, pio=False),  # over the 1.25 cost
        _entry(short_run, "diverges", 0.0, 1.0, diverged=True),
        _entry(short_run, "command_gain", 0.4, 1.1, pio=False),
    )
    best, why = choose_best(runs)
    assert best == "command_gain"
    assert "prevents the PIO" in why
    assert "1.25" in why


def test_ties_go_to_the_lower_tracking_cost_and_nothing_helps_is_none(short_run) -> None:  # type: ignore[no-untyped-def]
    tie = (_entry(short_run, "a", 0.50, 1.2), _entry(short_run, "b", 0.505, 1.0))
    assert choose_best(tie)[0] == "b"
    worse = (_entry(short_run, "a", 1.2, 1.0), _entry(short_run, "b", 1.0, 1.0))
    best, why = choose_best(worse)
    assert best is None
    assert "none of them reduces" in why
    assert choose_best(tie, baseline_pio=False)[0] is None


def test_suppression_ratio_edge_cases() -> None:
    assert suppression_ratio(2.0, 1.0) == 0.5
    assert suppression_ratio(0.0, 1.0) is None
    assert suppression_ratio(math.inf, 1.0) == 0.0
    assert suppression_ratio(math.inf, math.inf) is None
    assert suppression_ratio(1.0, math.inf) == math.inf
    assert suppression_ratio(math.nan, 1.0) is None


def test_tracking_error_ratio_is_rms_over_the_span(short_run) -> None:  # type: ignore[no-untyped-def]
    doubled = dataclasses.replace(short_run, error_rad=2.0 * short_run.error_rad)
    assert tracking_error_ratio(short_run, doubled, None) == pytest.approx(2.0)
    assert tracking_error_ratio(short_run, doubled, (0.5, 1.5)) == pytest.approx(2.0)
    broken = dataclasses.replace(short_run, error_rad=np.full_like(short_run.error_rad, np.nan))
    assert tracking_error_ratio(short_run, broken, None) == math.inf


def test_names_are_checked() -> None:
    assert parse_corrector_names(None) == CORRECTOR_NAMES
    assert parse_corrector_names("all") == CORRECTOR_NAMES
    assert parse_corrector_names("command_gain, pcd") == ("command_gain", "pcd")
    with pytest.raises(ValueError, match="unknown corrector 'pdc'"):
        parse_corrector_names("pcd,pdc")


def test_config_whatif_keeps_the_pcd_numbers_and_adds_the_others(paper) -> None:  # type: ignore[no-untyped-def]
    built, notes = build_correctors(CORRECTOR_NAMES, paper, pcd=paper.pcd)
    assert [c.name for c in built] == list(CORRECTOR_NAMES)
    res = whatif(paper, compensators=built, notes=notes, duration_s=40.0)
    doc = res.to_dict()
    without = simulate(paper, use_pcd=False, duration_s=40.0)
    with_pcd = simulate(paper, use_pcd=True, duration_s=40.0)
    assert doc["without_pcd"] == without.verdict.to_dict()
    assert doc["with_pcd"] == with_pcd.verdict.to_dict()
    assert doc["suppression_ratio"] == with_pcd.verdict.amplitude_deg / without.verdict.amplitude_deg
    names = [c["name"] for c in doc["compensators"]]
    assert names == list(CORRECTOR_NAMES)
    for c in doc["compensators"]:
        assert set(c) >= {
            "name",
            "params",
            "pio",
            "amplitude_deg",
            "frequency_rad_s",
            "suppression_ratio",
            "tracking_error_ratio",
        }
    gain = res.run_of("command_gain")
    assert gain is not None
    assert isinstance(gain.compensator, CommandGain)
    assert 0 < gain.compensator.gain < 1
    assert not gain.pio  # the loop brought to M = 1.25 does not oscillate
    rl = res.run_of("phase_compensated_rate_limiter")
    assert rl is not None
    assert isinstance(rl.compensator, PhaseCompensatedRateLimiter)
    assert rl.compensator.rate_limit_per_s == pytest.approx(0.999 * paper.actuator.rate_limit_rad_s)
    assert doc["best"] in CORRECTOR_NAMES


def _fit(vaf: float, confidence: str, tau: float) -> PilotModelFit:
    return PilotModelFit(
        params=PilotParams(1.0, 0.0, 0.0, tau),
        std=PilotParams(0.1, 0.0, 0.0, 0.01),
        covariance=tuple(tuple(0.0 for _ in range(4)) for _ in range(4)),
        vaf=vaf,
        window_s=(0.0, 60.0),
        method="frequency-domain",
        confidence=confidence,  # type: ignore[arg-type]
        response_std_db=0.5,
        response_std_deg=5.0,
    )


def test_the_whatif_refuses_a_weak_pilot_fit() -> None:
    good = _fit(0.8, "high", 0.2)
    assert refusal_before_replay(good, good) is None
    assert "refused" in (refusal_before_replay(good, None) or "")
    weak = _fit(0.3, "low", 0.2)
    assert "VAF under 50%" in (refusal_before_replay(weak, weak) or "")
    assert refusal_before_replay(_fit(0.6, "low", 0.2), good) is None  # low but VAF 60%
    at_bound = _fit(0.8, "high", 0.0)
    assert "bound" in (refusal_before_replay(at_bound, at_bound) or "")
    assert "bound" in (refusal_before_replay(_fit(0.8, "high", 0.6), good) or "")


@pytest.mark.parametrize(
    ("amp", "freq", "refused"),
    [
        (6.0, 2.8, False),
        (2.9, 2.8, True),
        (13.0, 2.8, True),
        (6.0, 3.9, True),
        (6.0, 1.8, True),
        (4.0, 3.5, False),
    ],
)
def test_the_whatif_refuses_a_replay_that_misses_the_episode(
    short_run, amp: float, freq: float, refused: bool
) -> None:  # type: ignore[no-untyped-def]
    observed = SimpleNamespace(amplitude_deg=6.0, frequency_rad_s=2.8)
    rep = ReplayedEpisode((0.0, 10.0), 6.0, 2.8, amp, freq)
    pred = WhatIfPrediction(
        pcd=PAPER_PCD, pcd_source="paper", result=WhatIfResult(short_run), episode=rep
    )
    reason = reproduction_refusal(pred, observed)  # type: ignore[arg-type]
    assert (reason is not None) == refused
    if refused:
        assert "does not reproduce the observed episode" in (reason or "")
        doc = pred.refuse(reason or "").to_dict()
        assert doc["run"] is False
        assert doc["reason"] == reason
        assert doc["compensators"] == []
        assert doc["episode"]["without_pcd_amplitude_deg"] == amp  # the evidence stays


def test_usage_errors_name_the_corrector(capsys: pytest.CaptureFixture[str]) -> None:
    assert (
        main(["analyse", str(ROOT / "sample_logs" / "pio_flight.csv"), "--compensators", "pcd,bogus"])
        == 2
    )
    assert "--compensators" in capsys.readouterr().err
    assert main(["whatif", str(PAPER), "--compensator", "bogus"]) == 2
    assert "--compensator takes" in capsys.readouterr().err


def test_whatif_command_reports_every_corrector(capsys: pytest.CaptureFixture[str]) -> None:
    assert (
        main(
            [
                "whatif",
                str(PAPER),
                "--compensator",
                "command_gain",
                "--compensator",
                "phase_compensated_rate_limiter",
                "--json",
                "-",
            ]
        )
        == 0
    )
    doc = json.loads(capsys.readouterr().out)
    assert [c["name"] for c in doc["compensators"]] == [
        "pcd",
        "command_gain",
        "phase_compensated_rate_limiter",
    ]
    assert doc["run"] is True
    assert doc["best"] in ("pcd", "command_gain")


@pytest.mark.skipif(not LOG171.exists(), reason="the real-log collection is not there")
def test_log171_whatif_refuses_its_weak_pilot_fit(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # the pilot fit of log171.bin up to 121 s explains 27% of the stick with its delay at 0
    out = tmp_path / "a.json"
    assert main(["analyse", str(LOG171), "--end", "121", "--json", str(out)]) in (0, 3)
    w = json.loads(out.read_text(encoding="utf-8"))["whatif"]
    assert w["run"] is False
    assert "VAF under 50%" in w["reason"] or "bound" in w["reason"]
    assert "what-if   not run: " in capsys.readouterr().out
