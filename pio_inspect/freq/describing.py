"""Describing functions (first-harmonic gains) of the loop's nonlinear elements.

A describing function ``N`` maps an input ``A sin(w t)`` to the complex ratio of the output's first
harmonic to the input: ``N = (b1 + j a1) / A`` with ``b1``, ``a1`` the output's sine and cosine
Fourier coefficients over one period of the periodic steady state.

* :func:`pcd_df`: the paper's corrector ``y = k |x| sign(W x)``, ``W = (T1 s + 1)/(T2 s + 1)``. With
  ``phi = arg W(jw)`` the first harmonic has the closed form (derived in docs/frequency-domain.md)::

      N(w) = k [ 1 - (2|phi| - sin 2|phi|)/pi  +  j sign(phi) (2/pi) sin^2 phi ]

  It does not depend on the amplitude, and its phase lead is far smaller than ``phi``.
  The ``"envelope"`` variant (the amplitude channel carries the input's amplitude, not ``|x|``)
  gives a square wave of height ``k A`` in phase with ``W x``: ``N = (4 k / pi) exp(j phi)``.
* :func:`actuator_df`: the first-order actuator ``x' = clip((u - x)/T, -R, R)`` (a rate limit on the
  output rate). No closed form: the periodic steady state is integrated (RK4, vectorised over any
  number of amplitude/frequency pairs) and its first harmonic taken.
* :func:`rate_limiter_df_triangle`: the pure rate limiter's closed form in its triangle regime
  (``r = A w / R >= sqrt(1 + pi^2/4)``), gain ``4/(pi r)``, lag ``arccos(pi/(2 r))``.
"""

from __future__ import annotations

import functools
import math
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "TRIANGLE_ONSET",
    "PCDVariant",
    "actuator_df",
    "first_harmonic",
    "lead_lag_phase_rad",
    "pcd_df",
    "pcd_df_from_phase",
    "rate_limiter_df_triangle",
]

PCDVariant = Literal["abs", "envelope"]

#: ``A w / R`` above which a pure rate limiter's output is a full triangle wave.
TRIANGLE_ONSET = math.sqrt(1.0 + math.pi**2 / 4.0)


def lead_lag_phase_rad(omega_rad_s: ArrayLike, t1_s: float, t2_s: float) -> NDArray[np.float64]:
    """Phase of ``W(jw) = (T1 jw + 1)/(T2 jw + 1)``. [rad]"""
    w = np.asarray(omega_rad_s, dtype=float)
    return np.asarray(np.arctan(w * t1_s) - np.arctan(w * t2_s), dtype=float)


def pcd_df_from_phase(
    phi_rad: ArrayLike, k: float = 1.0, variant: PCDVariant = "abs"
) -> NDArray[np.complex128]:
    """The PCD's describing function for a phase ``phi`` of its phase channel W (|phi| <= pi/2).

    Parameters
    ----------
    phi_rad
        ``arg W(jw)``. [rad]
    k
        Amplitude-channel gain. [-]
    variant
        ``"abs"`` (the paper's ``k |x| sign(W x)``) or ``"envelope"`` (``k A sign(W x)``).
    """
    phi = np.asarray(phi_rad, dtype=float)
    if variant == "envelope":
        return np.asarray(4.0 * k / math.pi * np.exp(1j * phi), dtype=complex)
    if variant != "abs":
        raise ValueError(f"variant must be 'abs' or 'envelope', got {variant!r}")
    a = np.abs(phi)
    real = 1.0 - (2.0 * a - np.sin(2.0 * a)) / math.pi
    imag = np.sign(phi) * (2.0 / math.pi) * np.sin(phi) ** 2
    return np.asarray(k * (real + 1j * imag), dtype=complex)


def pcd_df(
    omega_rad_s: ArrayLike,
    t1_s: float,
    t2_s: float,
    k: float = 1.0,
    variant: PCDVariant = "abs",
) -> NDArray[np.complex128]:
    """The PCD's describing function at the frequencies ``omega_rad_s`` (amplitude independent).

    Parameters
    ----------
    omega_rad_s
        Frequencies. [rad/s]
    t1_s, t2_s
        W's lead and lag time constants. [s]
    k
        Amplitude-channel gain. [-]
    variant
        See :func:`pcd_df_from_phase`.
    """
    return pcd_df_from_phase(lead_lag_phase_rad(omega_rad_s, t1_s, t2_s), k, variant)


def first_harmonic(
    y: NDArray[np.float64], amplitude: ArrayLike, axis: int = -1
) -> NDArray[np.complex128]:
    """``(b1 + j a1)/A`` of samples ``y`` covering exactly one period, uniformly, endpoint excluded.

    The input is taken as ``A sin(theta)`` with ``theta = 2 pi i / n``.
    """
    n = y.shape[axis]
    theta = 2.0 * math.pi * np.arange(n) / n
    shape = [1] * y.ndim
    shape[axis] = n
    s = np.sin(theta).reshape(shape)
    c = np.cos(theta).reshape(shape)
    b1 = 2.0 / n * np.sum(y * s, axis=axis)
    a1 = 2.0 / n * np.sum(y * c, axis=axis)
    return np.asarray((b1 + 1j * a1) / np.asarray(amplitude, dtype=float), dtype=complex)


def actuator_df(
    amplitude_rad: ArrayLike,
    omega_rad_s: ArrayLike,
    time_constant_s: float,
    rate_limit_rad_s: float | None,
    *,
    periods: int = 8,
    steps_per_period: int = 512,
    engine: Literal["numba", "numpy"] = "numba",
    pcd_phase_rad: ArrayLike | None = None,
    pcd_gain: float = 1.0,
) -> NDArray[np.complex128]:
    """Describing function of the rate-limited first-order actuator ``x' = clip((u - x)/T, -R, R)``.

    Amplitude and frequency broadcast against each other. Without a rate limit (``None``) this is
    the linear ``1/(T jw + 1)``.

    With ``pcd_phase_rad`` it is the describing function of the PCD and the actuator in series,
    from the PCD's input ``A sin(w t)``: the command is the PCD's actual output
    ``u = k A |sin(w t)| sign(sin(w t + phi))`` (``phi = arg W(jw)``, ``k = pcd_gain``), jumps
    included, not its first harmonic. (A pure delay between the two changes nothing: it commutes
    with a time-invariant element.)

    Parameters
    ----------
    amplitude_rad
        Amplitude of the actuator command ``u = A sin(w t)``. [rad]
    omega_rad_s
        Its frequency. [rad/s]
    time_constant_s
        T. [s]
    rate_limit_rad_s
        R, or None. [rad/s]
    periods
        Half the cap on Newton iterations for the periodic steady state (each one integrates half
        a period); a handful suffice.
    steps_per_period
        RK4 steps per period (raised automatically where ``w T`` is small, for stability).
    engine
        ``"numba"`` (compiled, one pair at a time) or ``"numpy"`` (vectorised over pairs, the
        reference); both run the same scheme.
    pcd_phase_rad
        ``arg W(jw)`` of a PCD ahead of the actuator (broadcasts with the others), or None. [rad]
    pcd_gain
        The PCD's ``k``. [-]

    Notes
    -----
    In the phase variable ``theta = w t`` the element reads
    ``dx/dtheta = clip((A sin theta - x)/(w T), -R/w, R/w)``, so every pair shares one grid.
    The periodic solution is found directly (half-wave symmetry, Newton on the start value), not by
    waiting for transients: in the triangle regime they decay very slowly.
    """
    use_pcd = pcd_phase_rad is not None
    A, w, phi = np.broadcast_arrays(
        np.asarray(amplitude_rad, dtype=float),
        np.asarray(omega_rad_s, dtype=float),
        np.asarray(0.0 if pcd_phase_rad is None else pcd_phase_rad, dtype=float),
    )
    if np.any(A <= 0) or np.any(w <= 0):
        raise ValueError("amplitude_rad and omega_rad_s must be greater than zero")
    T = float(time_constant_s)
    k = float(pcd_gain)
    linear = 1.0 / (1.0 + 1j * w * T)
    if use_pcd:
        linear = linear * pcd_df_from_phase(phi, k)  # the command's first harmonic, linear actuator
    if rate_limit_rad_s is None:
        return np.asarray(linear, dtype=complex)
    R = float(rate_limit_rad_s)
    wt = w * T
    n = max(int(steps_per_period), math.ceil(4.0 * math.pi / max(float(np.min(wt)), 1e-9)))
    n += n % 2
    n = min(n, 200_000)
    if engine == "numba":
        out = _df_kernel(
            np.ascontiguousarray(A, dtype=float).reshape(-1),
            np.ascontiguousarray(w, dtype=float).reshape(-1),
            np.ascontiguousarray(phi, dtype=float).reshape(-1),
            T,
            R,
            k,
            use_pcd,
            int(n),
            max(int(periods), 1) * 2,
        )
        return np.asarray(out.reshape(A.shape), dtype=complex)
    if engine != "numpy":
        raise ValueError(f"engine must be 'numba' or 'numpy', got {engine!r}")
    h = 2.0 * math.pi / n
    inv_wt = 1.0 / wt
    lim = R / w

    def command(theta: float) -> NDArray[np.float64]:
        if use_pcd:
            return np.asarray(k * A * abs(math.sin(theta)) * np.sign(np.sin(theta + phi)), dtype=float)
        return np.asarray(A * math.sin(theta), dtype=float)

    def f(theta: float, x: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        v = (command(theta) - x) * inv_wt
        free = np.abs(v) < lim
        return np.clip(v, -lim, lim), np.where(free, -inv_wt, 0.0)

    def half_period(
        x: NDArray[np.float64], keep: NDArray[np.float64] | None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        # RK4 over theta in [0, pi) on the state and its sensitivity d = dx/dx0.
        d = np.ones_like(x)
        for i in range(n // 2):
            theta = i * h
            if keep is not None:
                keep[i] = x
            k1, j1 = f(theta, x)
            k2, j2 = f(theta + 0.5 * h, x + 0.5 * h * k1)
            k3, j3 = f(theta + 0.5 * h, x + 0.5 * h * k2)
            k4, j4 = f(theta + h, x + h * k3)
            m1 = j1 * d
            m2 = j2 * (d + 0.5 * h * m1)
            m3 = j3 * (d + 0.5 * h * m2)
            m4 = j4 * (d + h * m3)
            x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            d = d + h / 6.0 * (m1 + 2.0 * m2 + 2.0 * m3 + m4)
        return x, d

    # The periodic steady state is half-wave antisymmetric: x(pi) = -x(0). g(x0) = x(pi) + x0 is
    # increasing with slope 1 + dx(pi)/dx0 >= 1 (the element is monotone), and g(-A) <= 0 <= g(A):
    # Newton steps, kept inside the bracket.
    peak = k * A if use_pcd else A
    lo, hi = -peak.copy(), peak.copy()
    x0 = np.clip(A * np.abs(linear) * np.sin(np.angle(linear)), lo, hi)
    for _ in range(max(int(periods), 1) * 2):
        xe, d = half_period(x0, None)
        g = xe + x0
        lo = np.where(g < 0, x0, lo)
        hi = np.where(g > 0, x0, hi)
        if float(np.max(np.abs(g) / A)) < 1e-12:
            break
        step = x0 - g / (1.0 + d)
        x0 = np.where((step > lo) & (step < hi), step, 0.5 * (lo + hi))
    half = np.empty((n // 2, *A.shape))
    half_period(x0, half)
    return first_harmonic(np.concatenate([half, -half], axis=0), A, axis=0)


def _command(a: float, th: float, phi: float, k: float, use_pcd: bool) -> float:
    """The actuator command at phase ``th``: ``a sin th``, or the PCD's output for it."""
    if use_pcd:
        s = math.sin(th + phi)
        sg = 1.0 if s > 0 else (-1.0 if s < 0 else 0.0)
        return k * a * abs(math.sin(th)) * sg
    return a * math.sin(th)


def _df_pair(
    a: float,
    w: float,
    phi: float,
    tc: float,
    rate: float,
    k: float,
    use_pcd: bool,
    n: int,
    iterations: int,
) -> complex:
    """One pair of :func:`actuator_df` in scalar code (compiled by numba): the same RK4 scheme,
    the same Newton search for the half-wave-antisymmetric start, the same harmonic sums."""
    h = 2.0 * math.pi / n
    inv_wt = 1.0 / (w * tc)
    lim = rate / w
    half = n // 2
    lin_re = 1.0 / (1.0 + (w * tc) ** 2)
    lin_im = -w * tc / (1.0 + (w * tc) ** 2)
    if use_pcd:
        ab = abs(phi)
        n_re = k * (1.0 - (2.0 * ab - math.sin(2.0 * ab)) / math.pi)
        n_im = k * (1.0 if phi > 0 else (-1.0 if phi < 0 else 0.0)) * 2.0 / math.pi * math.sin(phi) ** 2
        lin_re, lin_im = lin_re * n_re - lin_im * n_im, lin_re * n_im + lin_im * n_re
    x0 = a * lin_im  # a |H| sin(arg H): the linear steady state at theta = 0
    peak = k * a if use_pcd else a
    lo = -peak
    hi = peak
    x0 = min(max(x0, lo), hi)
    for _ in range(iterations):
        x = x0
        d = 1.0
        for i in range(half):
            th = i * h
            v1 = (_command(a, th, phi, k, use_pcd) - x) * inv_wt
            k1 = min(max(v1, -lim), lim)
            j1 = -inv_wt if abs(v1) < lim else 0.0
            xa = x + 0.5 * h * k1
            v2 = (_command(a, th + 0.5 * h, phi, k, use_pcd) - xa) * inv_wt
            k2 = min(max(v2, -lim), lim)
            j2 = -inv_wt if abs(v2) < lim else 0.0
            xb = x + 0.5 * h * k2
            v3 = (_command(a, th + 0.5 * h, phi, k, use_pcd) - xb) * inv_wt
            k3 = min(max(v3, -lim), lim)
            j3 = -inv_wt if abs(v3) < lim else 0.0
            xc = x + h * k3
            v4 = (_command(a, th + h, phi, k, use_pcd) - xc) * inv_wt
            k4 = min(max(v4, -lim), lim)
            j4 = -inv_wt if abs(v4) < lim else 0.0
            m1 = j1 * d
            m2 = j2 * (d + 0.5 * h * m1)
            m3 = j3 * (d + 0.5 * h * m2)
            m4 = j4 * (d + h * m3)
            x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            d = d + h / 6.0 * (m1 + 2.0 * m2 + 2.0 * m3 + m4)
        g = x + x0
        if g < 0:
            lo = x0
        if g > 0:
            hi = x0
        if abs(g) / a < 1e-12:
            break
        step = x0 - g / (1.0 + d)
        x0 = step if lo < step < hi else 0.5 * (lo + hi)
    # the final half period, accumulating the harmonic sums (the second half is -x(theta - pi))
    x = x0
    b1 = 0.0
    a1 = 0.0
    for i in range(half):
        th = i * h
        b1 += x * math.sin(th)
        a1 += x * math.cos(th)
        v1 = (_command(a, th, phi, k, use_pcd) - x) * inv_wt
        k1 = min(max(v1, -lim), lim)
        v2 = (_command(a, th + 0.5 * h, phi, k, use_pcd) - (x + 0.5 * h * k1)) * inv_wt
        k2 = min(max(v2, -lim), lim)
        v3 = (_command(a, th + 0.5 * h, phi, k, use_pcd) - (x + 0.5 * h * k2)) * inv_wt
        k3 = min(max(v3, -lim), lim)
        v4 = (_command(a, th + h, phi, k, use_pcd) - (x + h * k3)) * inv_wt
        k4 = min(max(v4, -lim), lim)
        x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    # x(theta + pi) = -x(theta) and sin, cos flip sign too: the second half doubles the sums
    return complex(4.0 / n * b1, 4.0 / n * a1) / a


@functools.cache
def _compiled_kernel() -> Any:
    """The compiled kernel (numba, imported and compiled on first use, cached on disk).

    numba is imported here, not at the module's top, so that commands which never compute a
    rate-limited describing function do not pay for importing it.
    """
    global _command
    import numba

    _command = numba.njit(cache=True)(_command)
    pair = numba.njit(cache=True)(_df_pair)

    def kernel(
        a: NDArray[np.float64],
        w: NDArray[np.float64],
        phi: NDArray[np.float64],
        tc: float,
        rate: float,
        k: float,
        use_pcd: bool,
        n: int,
        iterations: int,
    ) -> NDArray[np.complex128]:  # pragma: no cover - compiled
        out = np.empty(a.size, dtype=np.complex128)
        for i in range(a.size):
            out[i] = pair(a[i], w[i], phi[i], tc, rate, k, use_pcd, n, iterations)
        return out

    return numba.njit(cache=True)(kernel)


def _df_kernel(
    a: NDArray[np.float64],
    w: NDArray[np.float64],
    phi: NDArray[np.float64],
    tc: float,
    rate: float,
    k: float,
    use_pcd: bool,
    n: int,
    iterations: int,
) -> NDArray[np.complex128]:
    out = _compiled_kernel()(a, w, phi, tc, rate, k, use_pcd, n, iterations)
    return np.asarray(out, dtype=complex)


def rate_limiter_df_triangle(
    amplitude_rad: ArrayLike, omega_rad_s: ArrayLike, rate_limit_rad_s: float
) -> NDArray[np.complex128]:
    """Closed-form describing function of a pure rate limiter in its triangle regime.

    Valid where ``r = A w / R >= TRIANGLE_ONSET``; NaN elsewhere. Gain ``4/(pi r)``, phase
    ``-arccos(pi / (2 r))``.
    """
    r = np.asarray(amplitude_rad, dtype=float) * np.asarray(omega_rad_s, dtype=float)
    r = r / float(rate_limit_rad_s)
    with np.errstate(invalid="ignore", divide="ignore"):
        n = 4.0 / (math.pi * r) * np.exp(-1j * np.arccos(np.clip(math.pi / (2.0 * r), -1, 1)))
    return np.asarray(np.where(r >= TRIANGLE_ONSET, n, np.nan + 0j), dtype=complex)
