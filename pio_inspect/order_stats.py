"""The median, a quantile and the mean of one 1-D float sample, value for value as numpy gives them.

:func:`numpy.median`, :func:`numpy.percentile` and :func:`numpy.mean` handle any axis, dtype and
output; on the short 1-D samples the detector measures (a half-cycle run's frequencies, an
episode's envelope, a window's sample intervals) that generality costs more than the work. These
do the same arithmetic on one 1-D float64 sample: the same selection (:func:`numpy.partition`;
an order statistic does not depend on how it is found), the same mean of the two middle values,
the same linear interpolation (numpy's ``_lerp``, its default ``"linear"`` method), and a NaN
anywhere gives NaN, as numpy's does. ``tests/test_order_stats.py`` holds them equal to numpy,
bit for bit, on random, tied, signed-zero, infinite and NaN samples.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

__all__ = ["mean_1d", "median_1d", "quantile_1d"]

FloatArray = npt.NDArray[np.float64]


def median_1d(values: FloatArray | list[float]) -> float:
    """``float(np.median(values))`` of a 1-D float sample (NaN when empty or any value is NaN)."""
    x = np.asarray(values, dtype=np.float64)
    n = x.size
    if n == 0:
        return math.nan
    half = n // 2
    kth = [half, n - 1] if n % 2 else [half - 1, half, n - 1]
    part = np.partition(x, kth)
    if math.isnan(part[-1]):
        return math.nan
    # numpy's mean of the middle value(s): their sum (an add reduction, which turns -0.0 into
    # 0.0), over their count
    if n % 2:
        return float(np.add.reduce(part[half : half + 1]) / 1)
    return float(np.add.reduce(part[half - 1 : half + 1]) / 2)


def quantile_1d(values: FloatArray, q: float) -> float:
    """``float(np.quantile(values, q))`` (the default linear method) of a 1-D float sample,
    ``q`` in [0, 1] (``np.percentile(values, p)`` is ``q = p / 100``); NaN when any value is."""
    x = np.asarray(values, dtype=np.float64)
    n = x.size
    if n == 0:
        raise IndexError("quantile of an empty sample")
    virtual = (n - 1) * q
    prev = math.floor(virtual)
    nxt = prev + 1
    if virtual >= n - 1:
        prev = nxt = n - 1
    part = np.partition(x, sorted({prev, nxt, n - 1}))
    if math.isnan(part[-1]):
        return math.nan
    a, b = part[prev], part[nxt]
    # numpy's gamma is measured from its previous index, which is -1 (the last) past the end
    gamma = virtual - (-1 if virtual >= n - 1 else prev)
    diff = b - a
    if gamma >= 0.5:
        return float(b - diff * (1 - gamma))
    return float(a + diff * gamma)


def mean_1d(values: FloatArray) -> float:
    """``float(np.mean(values))`` of a 1-D float64 sample: numpy's sum (an add reduction) over
    the count (NaN when empty)."""
    x = np.asarray(values, dtype=np.float64)
    if x.size == 0:
        return math.nan
    return float(np.add.reduce(x) / x.size)
