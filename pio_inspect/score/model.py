"""Typed results of the scoring: one sub-score with its evidence, one session, one pilot's standing."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = [
    "COMPOSITE_CAP_BY_RATING",
    "LOSS_OF_CONTROL_CAP",
    "PILOT_SUBSCORES",
    "PIO_TENDENCY_CAP_BY_RATING",
    "SUBSCORE_NAMES",
    "WEIGHTS",
    "PilotStanding",
    "SessionScore",
    "SubScore",
]

#: The sub-scores, in the order reports list them.
SUBSCORE_NAMES: tuple[str, ...] = (
    "tracking",
    "pilot_model",
    "pio_tendency",
    "aggressiveness",
    "rate_saturation",
)

#: Weights of the composite (they sum to 1; a sub-score the log cannot support is left out and the
#: others are renormalised; ``score_basis`` names the ones a score rests on, and rankings compare
#: pilots on the sub-scores every ranked session has, docs/scoring.md). PIO tendency and tracking carry most: they are what an instructor
#: grades; the pilot-model fit is the least certain evidence (fits on free flying are weak).
WEIGHTS: dict[str, float] = {
    "tracking": 0.30,
    "pilot_model": 0.10,
    "pio_tendency": 0.35,
    "aggressiveness": 0.15,
    "rate_saturation": 0.10,
}

#: The sub-scores that measure the pilot (not the vehicle): without one of them a session has no
#: composite score.
PILOT_SUBSCORES: tuple[str, ...] = ("tracking", "pilot_model", "aggressiveness")

#: Highest composite a session may have at a PIO rating (4 and worse): an oscillation the pilot had
#: to fly with reduced gain, or open the loop against, is never a good session. [0-100]
COMPOSITE_CAP_BY_RATING: dict[int, float] = {4: 50.0, 5: 35.0, 6: 20.0}
#: Highest composite of a session in which control was lost (a crash is never a good session;
#: as low as PIO rating 6, divergent in normal control). [0-100]
LOSS_OF_CONTROL_CAP = 20.0
#: Highest PIO-tendency sub-score at a PIO rating (a short severe episode in a long log must not
#: leave the tendency near 100). [0-100]
PIO_TENDENCY_CAP_BY_RATING: dict[int, float] = {4: 50.0, 5: 30.0, 6: 10.0}


@dataclass(frozen=True)
class SubScore:
    """One sub-score of a session.

    Attributes
    ----------
    name
        One of :data:`SUBSCORE_NAMES`.
    value
        0-100, higher is better; None when the log cannot support it (``explanation`` says why).
    evidence
        The numbers behind the value, with units in the keys (``rms_error_deg``).
    explanation
        One or two sentences a pilot understands.
    """

    name: str
    value: float | None
    evidence: dict[str, float | int | str | None] = field(default_factory=dict)
    explanation: str = ""

    def to_dict(self) -> dict[str, object]:
        return {
            "value": self.value,
            "evidence": dict(self.evidence),
            "explanation": self.explanation,
        }


@dataclass(frozen=True)
class SessionScore:
    """The score of one session (one log, one pilot).

    Attributes
    ----------
    file
        The log.
    pilot
        The pilot's name.
    content_hash
        SHA-256 of the log's bytes (hex).
    duration_s
        Length of the log. [s]
    score
        Composite 0-100 (higher is better); NaN when the session cannot be scored (``score_reason``
        says why).
    pio_rating
        Estimate on the PIO rating scale, 1 (no tendency) to 6 (divergent in normal control);
        None when the log cannot show oscillations (the composite is then NaN too).
    pio_rating_reason
        Why that rating, in words.
    subscores
        The sub-scores, in :data:`SUBSCORE_NAMES` order.
    score_basis
        The sub-scores the composite rests on (those with a value), in :data:`SUBSCORE_NAMES` order;
        empty when there is no composite.
    score_reason
        Why the score is null, or how it was capped by the PIO rating or a loss of control
        ("" otherwise).
    loss_of_control_s
        When control was lost (the ``loss_of_control`` flight event's start), or None. [s]
    """

    file: str
    pilot: str
    content_hash: str
    duration_s: float
    score: float
    pio_rating: int | None
    pio_rating_reason: str
    subscores: tuple[SubScore, ...]
    score_basis: tuple[str, ...] = ()
    score_reason: str = ""
    loss_of_control_s: float | None = None

    def subscore(self, name: str) -> SubScore:
        """The sub-score called ``name``."""
        for s in self.subscores:
            if s.name == name:
                return s
        raise KeyError(name)

    def to_dict(self) -> dict[str, object]:
        """The session's entry of ``score --json`` (docs/json.md), with the evidence beside it."""
        return {
            "file": self.file,
            "pilot": self.pilot,
            "content_hash": self.content_hash,
            "duration_s": self.duration_s,
            "score": None if not math.isfinite(self.score) else round(self.score, 2),
            "score_basis": list(self.score_basis),
            "score_reason": self.score_reason,
            "pio_rating": self.pio_rating,
            "pio_rating_reason": self.pio_rating_reason,
            "subscores": {
                s.name: None if s.value is None else round(s.value, 2) for s in self.subscores
            },
            "evidence": {s.name: s.to_dict() for s in self.subscores},
            "loss_of_control": None
            if self.loss_of_control_s is None
            else {"start_s": round(self.loss_of_control_s, 3), "cap": LOSS_OF_CONTROL_CAP},
        }


@dataclass(frozen=True)
class PilotStanding:
    """One pilot across sessions.

    Attributes
    ----------
    pilot
        Name.
    sessions
        Number of scored sessions.
    mean_score
        Mean of the pilot's own session scores (each as it was scored); other pilots' sessions
        never change it. NaN when none was scored. [0-100]
    rank
        1 for the best; pilots with a session in which control was lost rank below every pilot
        without one, then by ``common_score``.
    trend_per_session
        Least-squares slope of the score against session order (positive: improving); None with
        fewer than two sessions. [points/session]
    worst_pio_rating
        The highest PIO rating of the pilot's sessions (None when none was rated).
    scored_sessions
        Sessions with a score (the mean's count; ``sessions`` counts all).
    score_basis
        The sub-scores the ranking compared (the ones every scored session in it has).
    common_score
        The mean on ``score_basis`` (every scored session recomputed on the sub-scores all of them
        have, capped as scored): what the ranking compares. NaN when none was scored. [0-100]
    losses_of_control
        The pilot's sessions in which control was lost.
    """

    pilot: str
    sessions: int
    mean_score: float
    rank: int
    trend_per_session: float | None = None
    worst_pio_rating: int | None = None
    scored_sessions: int = 0
    score_basis: tuple[str, ...] = ()
    common_score: float = math.nan
    losses_of_control: int = 0

    def to_dict(self) -> dict[str, object]:
        return {
            "pilot": self.pilot,
            "sessions": self.sessions,
            "mean_score": round(self.mean_score, 2) if math.isfinite(self.mean_score) else None,
            "rank": self.rank,
            "trend_per_session": None
            if self.trend_per_session is None
            else round(self.trend_per_session, 3),
            "worst_pio_rating": self.worst_pio_rating,
            "scored_sessions": self.scored_sessions,
            "score_basis": list(self.score_basis),
            "common_score": round(self.common_score, 2) if math.isfinite(self.common_score) else None,
            "losses_of_control": self.losses_of_control,
        }
