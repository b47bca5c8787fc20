"""Standings across pilots: mean score, rank, trend over sessions."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from .model import SUBSCORE_NAMES, PilotStanding, SubScore
from .session import cap_by_loss_of_control, cap_by_rating, composite

__all__ = ["common_basis", "rank_pilots", "trend_per_session"]


def common_basis(subscores: Sequence[Mapping[str, float | None]]) -> tuple[str, ...]:
    """The sub-scores every one of ``subscores`` has a value for, in :data:`SUBSCORE_NAMES` order."""
    if not subscores:
        return ()
    return tuple(n for n in SUBSCORE_NAMES if all(s.get(n) is not None for s in subscores))


def _rescored(
    subs: Mapping[str, float | None], rating: int | None, basis: tuple[str, ...], lost_at: float | None
) -> float:
    values = tuple(SubScore(n, None if v is None else float(v)) for n, v in subs.items())
    return cap_by_loss_of_control(cap_by_rating(composite(values, basis=basis), rating)[0], lost_at)[0]


def trend_per_session(scores: Sequence[float]) -> float | None:
    """Least-squares slope of ``scores`` against session order; None with fewer than two. [points/session]"""
    y = np.asarray([s for s in scores if math.isfinite(s)], dtype=float)
    if y.size < 2:
        return None
    slope = np.polyfit(np.arange(y.size, dtype=float), y, 1)[0]
    return float(slope)


def rank_pilots(
    sessions: Sequence[tuple[str, float, int | None]],
    subscores: Sequence[Mapping[str, float | None] | None] | None = None,
    lost_at_s: Sequence[float | None] | None = None,
) -> tuple[PilotStanding, ...]:
    """Rank pilots (best first; ties share the better rank).

    Each pilot's ``mean_score`` is the mean of their own sessions' scores as they were scored:
    adding another pilot's sessions never changes it. The ranking compares ``common_score``
    instead: with ``subscores``, every scored session's composite recomputed on the sub-scores all
    scored sessions have (:func:`common_basis`, reported as ``score_basis``) and capped as
    :func:`score_session` caps (PIO rating, loss of control), so a log format that lacks a
    sub-score neither helps nor hurts; without them, the mean itself. A pilot with a session in
    which control was lost ranks below every pilot without one. Sessions without a score (NaN)
    are counted but left out of the means.

    Parameters
    ----------
    sessions
        ``(pilot, score, pio_rating)`` in chronological order.
    subscores
        Each session's sub-score values (name -> value or None), parallel to ``sessions``.
    lost_at_s
        When each session lost control (None: it did not), parallel to ``sessions``.
    """
    rows_in = list(sessions)
    lost = list(lost_at_s) if lost_at_s is not None else [None] * len(rows_in)
    if len(lost) != len(rows_in):
        raise ValueError("lost_at_s must be parallel to sessions")
    common = [score for _, score, _ in rows_in]
    basis: tuple[str, ...] = ()
    if subscores is not None:
        subs_list = list(subscores)
        if len(subs_list) != len(rows_in):
            raise ValueError("subscores must be parallel to sessions")
        scored = [
            s
            for (_, score, _), s in zip(rows_in, subs_list, strict=True)
            if s is not None and math.isfinite(score)
        ]
        basis = common_basis(scored)
        common = [
            _rescored(s, rating, basis, t) if s is not None and math.isfinite(score) else math.nan
            for (_, score, rating), s, t in zip(rows_in, subs_list, lost, strict=True)
        ]
    by_pilot: dict[str, list[tuple[float, float, int | None, bool]]] = {}
    for (pilot, score, rating), c, t in zip(rows_in, common, lost, strict=True):
        by_pilot.setdefault(pilot, []).append((score, c, rating, t is not None))
    rows = []
    for pilot, items in by_pilot.items():
        own = [s for s, _, _, _ in items if math.isfinite(s)]
        comparable = [c for _, c, _, _ in items if math.isfinite(c)]
        rows.append(
            (
                pilot,
                len(items),
                float(np.mean(own)) if own else math.nan,
                float(np.mean(comparable)) if comparable else math.nan,
                trend_per_session([s for s, _, _, _ in items]),
                max((r for _, _, r, _ in items if r is not None), default=None),
                len(own),
                sum(1 for *_, lo in items if lo),
            )
        )
    rows.sort(key=lambda r: (r[7] > 0, -(r[3]) if math.isfinite(r[3]) else math.inf, r[0]))
    out: list[PilotStanding] = []
    for i, (pilot, n, mean, comp, trend, worst, n_scored, n_lost) in enumerate(rows):
        same = out and out[-1].common_score == comp and (out[-1].losses_of_control > 0) == (n_lost > 0)
        rank = out[-1].rank if same else i + 1
        out.append(PilotStanding(pilot, n, mean, rank, trend, worst, n_scored, basis, comp, n_lost))
    return tuple(out)
