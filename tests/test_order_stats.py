"""The 1-D median, quantile and mean against numpy's own, bit for bit (:mod:`pio_inspect.order_stats`)."""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np
import pytest

from pio_inspect.order_stats import mean_1d, median_1d, quantile_1d


def _same(a: float, b: float) -> bool:
    """Equal bit for bit (NaN equal to NaN, -0.0 not equal to 0.0)."""
    return bool(np.array(a, dtype=np.float64).tobytes() == np.array(b, dtype=np.float64).tobytes()) or (
        math.isnan(a) and math.isnan(b)
    )


def _samples() -> list[np.ndarray]:
    rng = np.random.default_rng(7)
    out: list[np.ndarray] = [rng.normal(size=n) for n in (1, 2, 3, 4, 5, 8, 9, 31, 1500, 1501)]
    out += [np.round(rng.normal(size=n), 1) for n in (6, 7, 40, 41)]  # ties
    out += [rng.integers(0, 3, size=n).astype(float) * 0.02 for n in (10, 11)]  # many ties
    out += [np.array([-0.0, -0.0]), np.array([0.0, -0.0]), np.array([-0.0]), np.array([-0.0, -0.0, 1.0])]
    out += [np.array([1.0, np.inf]), np.array([-np.inf, np.inf]), np.array([np.inf, np.inf, 1.0])]
    out += [np.array([1.0, np.nan, 2.0]), np.array([np.nan]), np.array([np.nan, 1.0])]
    out += [1e300 * rng.normal(size=12), 1e-300 * rng.normal(size=13)]
    return out


@pytest.mark.parametrize("x", _samples(), ids=lambda x: f"n{x.size}")
@pytest.mark.parametrize(
    ("ours", "numpys"), [(median_1d, np.median), (mean_1d, np.mean)], ids=["median", "mean"]
)
def test_median_and_mean_equal_numpy(x: np.ndarray, ours: Any, numpys: Any) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = float(numpys(x))
        assert _same(ours(x), ref)
        assert _same(ours(list(x)), ref)


@pytest.mark.parametrize("x", _samples(), ids=lambda x: f"n{x.size}")
@pytest.mark.parametrize("q", [0.0, 0.1, 0.25, 0.5, 0.9, 0.99, 1.0])
def test_quantile_equals_numpy(x: np.ndarray, q: float) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = float(np.quantile(x, q))
        ref_p = float(np.percentile(x, 100 * q)) if q in (0.9, 0.5) else ref
        assert _same(quantile_1d(x, q), ref)
        if q == 0.9:
            assert _same(quantile_1d(x, 90 / 100), ref_p)


def test_empty() -> None:
    assert math.isnan(median_1d(np.zeros(0)))
    assert math.isnan(mean_1d(np.zeros(0)))
    with pytest.raises(IndexError):
        quantile_1d(np.zeros(0), 0.5)


def test_input_untouched() -> None:
    x = np.array([3.0, 1.0, 2.0, 0.5])
    median_1d(x)
    quantile_1d(x, 0.9)
    assert list(x) == [3.0, 1.0, 2.0, 0.5]
