"""Scores agree with their own ratings, rest on a stated basis, and are null when nothing was measured."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from parsers import read_log
from pio_inspect.analysis import AnalyseOptions, analyse_record
from pio_inspect.commands.score import format_sessions, format_standings
from pio_inspect.score import (
    SUBSCORE_NAMES,
    SessionScore,
    SubScore,
    composite,
    rank_pilots,
    score_session,
)
from pio_inspect.score.model import COMPOSITE_CAP_BY_RATING, PIO_TENDENCY_CAP_BY_RATING
from pio_inspect.score.ranking import common_basis
from pio_inspect.score.session import cap_by_rating
from tests.score_sessions import linear_gain_margin, session_record

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "sample_logs"
REAL = ROOT.parent / "shared" / "real_logs"
_OPTIONS = AnalyseOptions(whatif=False, sliding_window_s=0.0)


def _score(path: Path) -> SessionScore:
    record = read_log(path)
    return score_session(record, analyse_record(record, _OPTIONS), pilot="p")


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(0.0, 100.0), min_size=5, max_size=5),
    st.integers(1, 6),
)
def test_a_rating_of_4_or_worse_caps_the_composite(values: list[float], rating: int) -> None:
    subs = tuple(SubScore(n, v) for n, v in zip(SUBSCORE_NAMES, values, strict=True))
    raw = composite(subs)
    capped, note = cap_by_rating(raw, rating)
    if rating >= 4:
        assert capped <= COMPOSITE_CAP_BY_RATING[rating]
        assert (note != "") == (raw > COMPOSITE_CAP_BY_RATING[rating])
    else:
        assert (capped, note) == (raw, "")


def test_a_pilot_past_the_stability_boundary_scores_low() -> None:
    """Kp 1.3 x the linear boundary (python-control's gain margin) must oscillate: low scores."""
    kp = 1.3 * linear_gain_margin(0.3)
    s = score_session(
        record := session_record(kp, 0.3, 0.3, seed=5),
        analyse_record(record, _OPTIONS),
        pilot="D",
    )
    assert s.pio_rating is not None
    assert s.pio_rating >= 4
    tendency = s.subscore("pio_tendency")
    assert tendency.value is not None
    assert tendency.value <= PIO_TENDENCY_CAP_BY_RATING[s.pio_rating]
    assert s.score <= COMPOSITE_CAP_BY_RATING[s.pio_rating]
    assert "tracking" in s.score_basis
    assert "pio_tendency" in s.score_basis


@pytest.mark.skipif(not (SAMPLES / "pio_flight.csv").exists(), reason="sample logs absent")
def test_the_same_flight_ranks_alike_in_three_formats() -> None:
    """pio_flight.csv, .tlog and .bin are one simulated flight; only the CSV has a target."""
    scores = {ext: _score(SAMPLES / f"pio_flight.{ext}") for ext in ("csv", "tlog", "bin")}
    assert "tracking" in scores["csv"].score_basis
    for ext in ("tlog", "bin"):
        assert "tracking" not in scores[ext].score_basis
        assert scores[ext].subscore("tracking").value is None
    docs = {ext: s.to_dict() for ext, s in scores.items()}
    for ext, d in docs.items():
        assert d["score_basis"] == list(scores[ext].score_basis)
    subs = [{k: v.value for k, v in ((x.name, x) for x in s.subscores)} for s in scores.values()]
    basis = common_basis(subs)
    assert "tracking" not in basis
    assert "pio_tendency" in basis
    # on the common basis, the same flight gets (nearly) the same composite in every format
    on_basis = [composite(s.subscores, basis=basis) for s in scores.values()]
    assert max(on_basis) - min(on_basis) < 3.0
    standings = rank_pilots([(ext, s.score, s.pio_rating) for ext, s in scores.items()], subs)
    assert all(p.score_basis == basis for p in standings)
    means = [p.mean_score for p in standings]
    assert max(means) - min(means) < 3.0


def test_ranking_compares_on_the_sub_scores_every_session_has() -> None:
    full = {
        "tracking": 20.0,
        "pilot_model": 80.0,
        "pio_tendency": 90.0,
        "aggressiveness": 70.0,
        "rate_saturation": 60.0,
    }
    no_tracking = {**full, "tracking": None}
    unscored = dict.fromkeys(full)
    standings = rank_pilots(
        [("csv", 50.0, 2), ("tlog", 70.0, 2), ("none", math.nan, None)],
        [full, no_tracking, unscored],
    )
    by = {p.pilot: p for p in standings}
    # the comparison is on the common basis; each pilot's own mean stays their own scores
    assert by["csv"].common_score == pytest.approx(by["tlog"].common_score)
    w = {"pilot_model": 0.10, "pio_tendency": 0.35, "aggressiveness": 0.15, "rate_saturation": 0.10}
    expected = sum(w[k] * float(full[k] or 0.0) for k in w) / sum(w.values())
    assert by["csv"].common_score == pytest.approx(expected)
    assert (by["csv"].mean_score, by["tlog"].mean_score) == (50.0, 70.0)
    assert by["none"].scored_sessions == 0
    assert math.isnan(by["none"].mean_score)
    text = format_standings(standings)
    assert "nan" not in text.lower()
    assert "None" not in text
    assert "pilot_model, pio_tendency, aggressiveness, rate_saturation" in text


def test_text_never_prints_python_values() -> None:
    doc = {
        "file": "short.bin",
        "score": None,
        "score_reason": "not scored: PIO detection was not possible: the log lasts 0.9 s",
        "pio_rating": None,
        "pio_rating_reason": "not rated: the log cannot show oscillations: the log lasts 0.9 s",
        "subscores": {"tracking": None, "pio_tendency": None},
        "evidence": {},
    }
    text = format_sessions([doc])
    assert "None" not in text
    assert "nan" not in text.lower()
    assert "not scored, not rated (PIO detection was not possible" in text
    rated = {**doc, "pio_rating": 1, "pio_rating_reason": "no tendency to oscillate"}
    rated["score_reason"] = "not scored: nothing the pilot did could be measured"
    text = format_sessions([rated])
    assert "score: not scored (nothing the pilot did could be measured); PIO rating 1" in text
    unrated = {**doc, "score": 40.0, "score_reason": "", "score_basis": ["pio_tendency"]}
    text = format_sessions([unrated])
    assert "score 40.0 on pio_tendency; PIO rating: not rated (the log cannot show" in text


@pytest.mark.skipif(not REAL.is_dir(), reason="shared/real_logs absent")
def test_an_autopilot_log_gets_no_score() -> None:
    """vtol.tlog: the stick only jitters (about 0.0004 of full scale), no target, no pilot fit."""
    s = _score(REAL / "mavlink-tlog" / "vtol.tlog")
    assert math.isnan(s.score)
    d = s.to_dict()
    assert d["score"] is None
    assert d["score_basis"] == []
    assert "nothing the pilot did could be measured" in s.score_reason
    assert "hardly moved" in s.subscore("aggressiveness").explanation


@pytest.mark.skipif(not REAL.is_dir(), reason="shared/real_logs absent")
def test_a_short_log_says_why_the_stick_was_not_scored() -> None:
    """test.BIN has RCIN.C2 (the pitch stick) for 0.9 s only: the reason is the length, not absence."""
    s = _score(REAL / "ardupilot-bin" / "test.BIN")
    text = s.subscore("aggressiveness").explanation
    assert "no stick signal" not in text
    assert "0.9 s" in text
    assert s.to_dict()["score"] is None
    assert s.pio_rating is None


def test_a_pilots_mean_never_moves_when_another_pilot_is_added() -> None:
    """Another pilot's sessions (with fewer sub-scores) change the common basis, never a mean."""
    full = {"tracking": 80.0, "pilot_model": 60.0, "pio_tendency": 90.0, "aggressiveness": 70.0,
            "rate_saturation": 50.0}  # fmt: skip
    alone = rank_pilots([("A", 72.5, 2), ("A", 61.0, 2)], [full, full])
    sparse = {**full, "tracking": None, "rate_saturation": None}
    both = rank_pilots([("A", 72.5, 2), ("A", 61.0, 2), ("B", 40.0, 3)], [full, full, sparse])
    a_alone = next(p for p in alone if p.pilot == "A")
    a_both = next(p for p in both if p.pilot == "A")
    assert a_alone.mean_score == a_both.mean_score == pytest.approx((72.5 + 61.0) / 2)
    # the comparable score did move (its basis lost tracking and rate saturation)
    assert a_both.score_basis == ("pilot_model", "pio_tendency", "aggressiveness")
    assert a_alone.common_score != pytest.approx(a_both.common_score)


def test_a_loss_of_control_ranks_below_every_pilot_without_one() -> None:
    subs = {"tracking": None, "pilot_model": None, "pio_tendency": 98.0, "aggressiveness": 100.0,
            "rate_saturation": None}  # fmt: skip
    poor = {**subs, "pio_tendency": 10.0, "aggressiveness": 12.0}
    standings = rank_pilots([("crashed", 98.4, 3), ("poor", 10.6, 5)], [subs, poor], [227.6, None])
    assert [p.pilot for p in standings] == ["poor", "crashed"]
    crashed = standings[1]
    assert crashed.losses_of_control == 1
    assert crashed.common_score == pytest.approx(20.0)  # held at the loss-of-control cap
    assert crashed.rank == 2
