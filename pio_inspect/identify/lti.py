"""Small LTI helpers shared by the fits: fractional delays, filtering, frequency responses, VAF.

The fits simulate candidate models many times; these helpers keep that cheap and uniform: a
continuous transfer function is discretised with the bilinear (Tustin) rule through
:func:`scipy.signal.cont2discrete` and run with :func:`scipy.signal.lfilter`, started at the steady
state of the first input sample; a pure delay is a fractional shift by linear interpolation.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy import signal

from parsers.record import FloatArray

from ..loop.discrete import fractional_delay

__all__ = ["bilinear", "delay", "freqresp", "lsim_tf", "lstsq", "residual_inflation", "vaf"]

ComplexArray = np.ndarray


#: ``x`` delayed by ``delay_s`` (fractional, linear interpolation; the first value is held):
#: :func:`pio_inspect.loop.discrete.fractional_delay`.
delay = fractional_delay


def bilinear(num: Sequence[float], den: Sequence[float], dt_s: float) -> tuple[FloatArray, FloatArray]:
    """Tustin discretisation of ``num(s)/den(s)``: coefficients in powers of ``z^-1`` (``a[0] = 1``).

    The same result as ``scipy.signal.cont2discrete(..., method="bilinear")`` (the tests compare
    them), written out because the fits call it thousands of times.
    """
    n = len(den) - 1
    c = 2.0 / dt_s
    numc = np.concatenate((np.zeros(len(den) - len(num)), np.asarray(num, dtype=float)))
    b = np.zeros(n + 1)
    a = np.zeros(n + 1)
    for k in range(n + 1):  # coefficient of s^k is at index n - k
        term = np.array([1.0])
        for _ in range(k):
            term = np.convolve(term, [1.0, -1.0])
        for _ in range(n - k):
            term = np.convolve(term, [1.0, 1.0])
        b += numc[n - k] * c**k * term
        a += float(den[n - k]) * c**k * term
    return b / a[0], a / a[0]


def lsim_tf(num: Sequence[float], den: Sequence[float], x: FloatArray, dt_s: float) -> FloatArray:
    """Response of ``num(s)/den(s)`` to the sampled input ``x``, from steady state at ``x[0]``."""
    b, a = bilinear(num, den, dt_s)
    if a.size == 1:
        return np.asarray(b[0] * x, dtype=float)
    y, _ = signal.lfilter(b, a, x, zi=signal.lfilter_zi(b, a) * x[0])
    return np.asarray(y, dtype=float)


def freqresp(
    num: Sequence[float], den: Sequence[float], delay_s: float, omega_rad_s: FloatArray
) -> ComplexArray:
    """Frequency response of ``num/den * exp(-delay s)`` at ``omega_rad_s``
    (:func:`pio_inspect.loop.response.rational_response`). [complex]"""
    from ..loop.response import rational_response

    return rational_response(num, den, delay_s, omega_rad_s)


def lstsq(a: FloatArray, b: FloatArray) -> FloatArray:
    """Least-squares solution of ``a x = b`` for tall, narrow ``a`` (a few dozen columns).

    Solved through the column-equilibrated normal equations: the fits call this thousands of times
    on well-conditioned bases, and LAPACK's ``gelsd`` (``numpy.linalg.lstsq``) is far slower on a
    loaded machine with a multithreaded BLAS. The tests compare it with ``numpy.linalg.lstsq``.
    """
    scale = np.sqrt(np.einsum("ij,ij->j", a, a))
    scale[scale == 0] = 1.0
    an = a / scale
    gram = an.T @ an
    rhs = an.T @ b
    try:
        x = np.linalg.solve(gram, rhs)
    except np.linalg.LinAlgError:
        x = np.linalg.pinv(gram) @ rhs
    return np.asarray(x / scale, dtype=float)


def vaf(measured: FloatArray, model: FloatArray) -> float:
    """Variance accounted for, ``1 - var(measured - model) / var(measured)``. [-]"""
    v = float(np.var(measured))
    if v <= 0.0:
        return float("nan")
    return 1.0 - float(np.var(measured - model)) / v


def residual_inflation(residual: FloatArray, max_lag: int = 400) -> float:
    """Variance inflation for autocorrelated residuals: ``1 + 2 sum(rho_k)`` until rho first drops below 0.05.

    Least-squares covariances assume white residuals; output-error residuals of a pilot fit are
    coloured (remnant, unmodelled dynamics), so the plain covariance is too optimistic by about this
    factor (the ratio of samples to independent samples).
    """
    r = residual - residual.mean()
    var = float(np.dot(r, r))
    if var <= 0.0:
        return 1.0
    total = 1.0
    for k in range(1, min(max_lag, r.size // 4)):
        rho = float(np.dot(r[:-k], r[k:])) / var
        if rho < 0.05:
            break
        total += 2.0 * rho
    return total
