"""Runs of a boolean mask on sample times, split where samples are missing."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from parsers import Signal
from parsers.record import FloatArray

__all__ = [
    "BoolArray",
    "Departure",
    "at_times",
    "departures",
    "finite_values",
    "flying_at",
    "flying_by_search",
    "gaps",
    "run_end",
    "runs",
    "step_at",
    "wrap",
]

BoolArray = npt.NDArray[np.bool_]


def wrap(angle_rad: FloatArray) -> FloatArray:
    """Angles folded into [-pi, pi); a non-finite angle (missing, or an infinity in a damaged
    record) has no fold and is NaN. [rad]"""
    a = np.asarray(angle_rad, dtype=np.float64)
    out: FloatArray = np.full(a.shape, np.nan)
    ok = np.isfinite(a)
    out[ok] = (a[ok] + np.pi) % (2.0 * np.pi) - np.pi
    return out


def finite_values(sig: Signal) -> FloatArray:
    """A signal's values, NaN where a sample is not finite (an infinity in a damaged or hostile
    record is a missing sample, not a huge one)."""
    v = sig.values.astype(np.float64)
    v[~np.isfinite(v)] = np.nan
    return v


def gaps(time_s: FloatArray, max_gap_s: float) -> BoolArray:
    """True at sample i when the time to sample i + 1 exceeds ``max_gap_s`` (missing data)."""
    out: BoolArray = np.zeros(time_s.size, dtype=bool)
    if time_s.size > 1:
        out[:-1] = np.diff(time_s) > max_gap_s
    return out


def runs(mask: BoolArray, broken: BoolArray | None = None) -> list[tuple[int, int]]:
    """Index ranges ``[a, b]`` (inclusive) where ``mask`` holds; a run ends at a broken sample."""
    m = np.asarray(mask, dtype=bool)
    if m.size == 0:
        return []
    out: list[tuple[int, int]] = []
    d = np.diff(np.concatenate(([0], m.astype(np.int8), [0])))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1) - 1
    for a, b in zip(starts.tolist(), ends.tolist(), strict=True):
        if broken is None:
            out.append((a, b))
            continue
        cut = np.flatnonzero(broken[a:b])
        lo = a
        for c in cut.tolist():
            out.append((lo, a + c))
            lo = a + c + 1
        if lo <= b:
            out.append((lo, b))
    return out


def run_end(time_s: FloatArray, b: int, broken: BoolArray | None) -> float:
    """When a run whose last sample is ``b`` ends: at the next sample (the first one back outside,
    dronekit-la's stop time), but at ``b`` itself where missing data follows it. [s]"""
    if b + 1 >= time_s.size or (broken is not None and bool(broken[b])):
        return float(time_s[b])
    return float(time_s[b + 1])


def step_at(sig: Signal, time_s: FloatArray) -> FloatArray:
    """A step signal's value in force at each time (its first value before its first sample)."""
    idx = np.searchsorted(sig.time_s, time_s, side="right") - 1
    out: FloatArray = sig.values[np.clip(idx, 0, sig.values.size - 1)]
    return out


def at_times(sig: Signal, time_s: FloatArray, *, angle: bool = False) -> FloatArray:
    """A signal at other sample times: itself where the times are its own, else interpolated.

    Times outside the signal's span, or farther than 0.5 s from its samples, are NaN. Angles are
    interpolated unwrapped and wrapped again.
    """
    if sig.time_s.size == time_s.size and np.array_equal(sig.time_s, time_s):
        return finite_values(sig)
    ok = np.isfinite(sig.values)
    t, v = sig.time_s[ok], sig.values[ok]
    if t.size < 2:
        return np.full(time_s.size, np.nan)
    vv = np.unwrap(v) if angle else v
    out: FloatArray = np.interp(time_s, t, vv)
    if angle:
        out = wrap(out)
    j = np.clip(np.searchsorted(t, time_s), 1, t.size - 1)
    near = np.minimum(np.abs(time_s - t[j - 1]), np.abs(t[j] - time_s))
    out[(time_s < t[0]) | (time_s > t[-1]) | (near > 0.5)] = np.nan
    return out


def flying_at(time_s: FloatArray, flying_t: FloatArray, flying: BoolArray) -> BoolArray:
    """The flying mask (given on ``flying_t``) at other times: the state in force at each, False
    outside the span of ``flying_t``."""
    if flying_t.size == 0:
        return np.zeros(time_s.size, dtype=bool)
    if (
        flying.size == flying_t.size
        and (time_s is flying_t or np.array_equal(time_s, flying_t))
        and bool(np.all(np.diff(flying_t) > 0))
    ):
        # its own strictly increasing times (the attitude's, which the mask is made on): each
        # sample's state is its own, and every sample lies inside the span
        return np.array(flying, dtype=bool)
    return flying_by_search(time_s, flying_t, flying)


def flying_by_search(time_s: FloatArray, flying_t: FloatArray, flying: BoolArray) -> BoolArray:
    """:func:`flying_at`'s general path and the reference of its shortcut: the state in force
    at each time, searched on ``flying_t`` (non-empty), False outside its span."""
    idx = np.clip(np.searchsorted(flying_t, time_s, side="right") - 1, 0, flying_t.size - 1)
    out: BoolArray = flying[idx] & (time_s >= flying_t[0]) & (time_s <= flying_t[-1])
    return out


@dataclass(frozen=True)
class Departure:
    """One stretch of a loss-of-control trigger, as :func:`departures` finds it.

    Attributes
    ----------
    first, last
        The trigger's run (sample indices, inclusive).
    start
        Where control was lost: the first sample of the unbroken stretch of ``back`` that leads
        into the run.
    run_s
        How long the trigger held. [s]
    settle
        The first sample after the run from which ``inside`` holds for the hold time (the
        recovery), or None (not recovered before the data ends).
    """

    first: int
    last: int
    start: int
    run_s: float
    settle: int | None


def departures(
    time_s: FloatArray,
    trigger: BoolArray,
    back: BoolArray,
    inside: BoolArray,
    broken: BoolArray,
    min_s: float,
    *,
    hold_s: float = 1.0,
    starts_within_s: tuple[float, float] | None = None,
) -> list[Departure]:
    """The runs of ``trigger`` lasting at least ``min_s``, each walked back through ``back`` to
    where control was lost and forward to where ``inside`` holds for ``hold_s``; a run before
    that recovery belongs to the same departure. No stretch crosses a ``broken`` sample.

    Parameters
    ----------
    time_s
        Sample times. [s]
    trigger, back, inside
        Masks on ``time_s``: the trigger itself, the condition that leads into it (the error
        beyond the warning threshold, the rate beyond the envelope), the recovered state.
    broken
        :func:`gaps` of ``time_s``.
    min_s, hold_s
        Shortest trigger run that counts, and how long ``inside`` must hold to recover. [s]
    starts_within_s
        Only runs starting inside this span count (None: any). [s]
    """
    out: list[Departure] = []
    resume = -1
    for a, b in runs(trigger, broken):
        if a <= resume:
            continue
        if starts_within_s is not None and not (
            starts_within_s[0] <= float(time_s[a]) <= starts_within_s[1]
        ):
            continue
        run_s = run_end(time_s, b, broken) - float(time_s[a])
        if run_s < min_s:
            continue
        start = a
        while start > 0 and back[start - 1] and not broken[start - 1]:
            start -= 1
        settle = None
        for a2, b2 in runs(inside[b + 1 :]):
            if float(time_s[b + 1 + b2]) - float(time_s[b + 1 + a2]) >= hold_s:
                settle = b + 1 + a2
                break
        resume = settle if settle is not None else time_s.size
        out.append(Departure(a, b, start, run_s, settle))
    return out
