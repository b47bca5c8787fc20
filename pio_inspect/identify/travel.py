"""The stick's travel limit: an extreme of the logged stick that the stick is held at.

A stick clipped at its stop repeats its extreme value exactly, sample after sample, while an
unclipped stick touches its extreme once per swing. A side of the stick is *held* when at least
:data:`MIN_HELD_SHARE` of the samples sit within a relative :data:`HELD_TOLERANCE` of that extreme
(a sampled sine, even rounded to six digits, sits there for well under 0.1% of its samples) and at
least :data:`HELD_OVER_NEIGHBOURS` times as many as in the band just inside it (the
:data:`NEIGHBOUR_BAND` of the stick's range below the extreme): a quantised stick (PWM in 1 us
steps) repeats its peak value too, but no more often than the values next to it.

The what-if (:mod:`pio_inspect.whatif.replay`) replays the travel limit: a pilot whose output is
clipped by the stick's stop is a different loop from the same pilot without it (on a JSBSim Piper
Cub whose stick sat at its stop a fifth of the session, the replay without the stop oscillated at
twice the flown frequency, with it within 2%: docs/fly.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from parsers.record import FloatArray

BoolArray = npt.NDArray[np.bool_]

__all__ = [
    "HELD_OVER_NEIGHBOURS",
    "HELD_TOLERANCE",
    "MIN_HELD_SHARE",
    "NEIGHBOUR_BAND",
    "TravelLimit",
    "travel_limit",
]

#: A side is held when at least this share of the samples sit at its extreme. [-]
MIN_HELD_SHARE = 0.01
#: ... within this share of the stick's largest absolute value. [-]
HELD_TOLERANCE = 1e-6
#: ... and at least this many times the share in the band just inside the extreme. [-]
HELD_OVER_NEIGHBOURS = 3.0
#: That band, as a share of the stick's range. [-]
NEIGHBOUR_BAND = 0.02


@dataclass(frozen=True)
class TravelLimit:
    """The stick's stops as the log shows them.

    Attributes
    ----------
    low, high
        The held extremes (None for a side that is not held). [stick unit]
    centre
        The stick's median, from which the travel is counted. [stick unit]
    held_share
        Share of the samples at either held extreme. [-]
    """

    low: float | None
    high: float | None
    centre: float
    held_share: float

    @property
    def half_travel(self) -> float:
        """The symmetric travel from ``centre`` that stands for the held side(s): the mean of
        their distances from it. [stick unit]"""
        sides = [abs(v - self.centre) for v in (self.low, self.high) if v is not None]
        return float(np.mean(sides))

    def off_stops(self, values: FloatArray, tolerance: float = 1e-3) -> BoolArray:
        """True for the samples of ``values`` that are not at a held stop (within ``tolerance``
        of the travel from the centre). [stick unit]"""
        v = np.asarray(values, dtype=float)
        tol = tolerance * max(self.half_travel, 1e-12)
        free = np.isfinite(v)
        if self.low is not None:
            free &= v > self.low + tol
        if self.high is not None:
            free &= v < self.high - tol
        return np.asarray(free, dtype=np.bool_)

    def clip(self, values: FloatArray) -> FloatArray:
        """``values`` clipped to the held stops. [stick unit]"""
        lo = -np.inf if self.low is None else self.low
        hi = np.inf if self.high is None else self.high
        return np.asarray(np.clip(np.asarray(values, dtype=float), lo, hi), dtype=np.float64)


def travel_limit(values: FloatArray) -> TravelLimit | None:
    """The stick's held extremes, or None when neither side is held (module docstring).

    Parameters
    ----------
    values
        The stick's samples (NaN ignored). [stick unit]
    """
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size < 100:
        return None
    lo, hi = float(np.min(v)), float(np.max(v))
    centre = float(np.median(v))
    scale = max(abs(lo), abs(hi))
    if not (hi > lo and scale > 0 and math.isfinite(scale)):
        return None
    tol = HELD_TOLERANCE * scale
    band = NEIGHBOUR_BAND * (hi - lo)
    at_lo = np.abs(v - lo) <= tol
    at_hi = np.abs(v - hi) <= tol
    near_lo = float(np.mean((v > lo + tol) & (v <= lo + band)))
    near_hi = float(np.mean((v < hi - tol) & (v >= hi - band)))
    share_lo, share_hi = float(np.mean(at_lo)), float(np.mean(at_hi))
    held_lo = share_lo >= MIN_HELD_SHARE and share_lo >= HELD_OVER_NEIGHBOURS * near_lo
    held_hi = share_hi >= MIN_HELD_SHARE and share_hi >= HELD_OVER_NEIGHBOURS * near_hi
    held_lo = held_lo and lo < centre
    held_hi = held_hi and hi > centre
    if not (held_lo or held_hi):
        return None
    share = float(np.mean((at_lo & held_lo) | (at_hi & held_hi)))
    return TravelLimit(lo if held_lo else None, hi if held_hi else None, centre, share)
