"""A dense scan of eq. (5)'s feasible set, written apart from the optimiser's search.

The reference for tests/test_optimise_optimality.py. The vehicle's rational part is python-control's
frequency response; the delays, the pilot and the PCD's describing function are plain numpy. For
every point of a grid over the shape parameters (``TL, TI, tau_p`` and, where given, the PCD's
``T1, T2``), ``Kp`` is found by a log scan from the box's bottom to the first gain whose resonance
peak ``max |L/(1+L)|`` exceeds the bound, then bisection inside that bracket (no closed form, no
Nyquist count: the optimiser uses both), and the crossover taken 0.1% below that gain. The best few grid points are refined on a finer grid
around them. Stability of a point is checked separately with python-control (closed-loop poles of
the loop with a high-order Pade delay).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import NDArray

from pio_inspect.config import ModelConfig

#: The reference's frequency grid. [rad/s]
OMEGA = np.logspace(-3.0, 2.0, 2000)
_KP = (1e-3, 10.0)
_M_MAX = 1.25
_M_MIN = 1.1
#: The crossover is taken at a gain this much below the bound's: where |L| has a plateau near 1
#: the crossover jumps with the gain, and one that holds only at the exact gain is a cliff edge
#: (the optimiser's definition too). [1]
_BELOW = 1e-3


@dataclass(frozen=True)
class Point:
    """One feasible point: pilot, PCD (or None), crossover [rad/s] and resonance peak [-]."""

    kp: float
    tl_s: float
    ti_s: float
    tau_s: float
    t1_s: float | None
    t2_s: float | None
    crossover_rad_s: float
    resonance_peak: float


def vehicle_response(config: ModelConfig, omega: NDArray[np.float64] = OMEGA) -> NDArray[np.complex128]:
    """Stick to pitch attitude with the actuator and the vehicle's delay (python-control)."""
    v, a = config.vehicle, config.actuator
    g = (
        control.tf(list(v.num), list(v.den))
        * control.tf([1.0], [a.time_constant_s, 1.0])
        * control.tf([1.0], [1.0, 0.0])
    )
    resp = control.frequency_response(g, omega)
    return np.asarray(resp.complex, dtype=complex).ravel() * np.exp(-1j * omega * v.delay_s)


def _pcd(
    omega: NDArray[np.float64], t1: NDArray[np.float64], t2: NDArray[np.float64], k: float
) -> NDArray[np.complex128]:
    """The paper's PCD describing function ``k (1 - (2|phi| - sin 2|phi|)/pi + j sgn(phi) 2/pi sin^2 phi)``."""
    phi = np.arctan(omega * t1) - np.arctan(omega * t2)
    a = np.abs(phi)
    return np.asarray(
        k
        * (
            1.0
            - (2.0 * a - np.sin(2.0 * a)) / math.pi
            + 1j * np.sign(phi) * 2.0 / math.pi * np.sin(phi) ** 2
        ),
        dtype=complex,
    )


def unit_gain_loops(
    g: NDArray[np.complex128],
    shapes: NDArray[np.float64],
    pcd_k: float | None,
    omega: NDArray[np.float64] = OMEGA,
) -> NDArray[np.complex128]:
    """Open loops at ``Kp = 1`` for shape rows ``(TL, TI, tau[, T1, T2])`` (shape ``(S, 3|5)``)."""
    s = 1j * omega
    tl, ti, tau = (shapes[:, i : i + 1] for i in range(3))
    loop = (tl * s + 1.0) / (ti * s + 1.0) * np.exp(-s * tau) * g
    if shapes.shape[1] == 5:
        loop = loop * _pcd(omega, shapes[:, 3:4], shapes[:, 4:5], 1.0 if pcd_k is None else pcd_k)
    elif pcd_k is not None:
        raise ValueError("a PCD gain without T1, T2 columns")
    return np.asarray(loop, dtype=complex)


def peak(loop: NDArray[np.complex128]) -> NDArray[np.float64]:
    """``max |L/(1+L)|`` per row."""
    return np.asarray(np.max(np.abs(loop / (1.0 + loop)), axis=1), dtype=float)


def crossover(loop: NDArray[np.complex128], omega: NDArray[np.float64] = OMEGA) -> NDArray[np.float64]:
    """Lowest frequency where ``|L|`` falls through 1 (log-interpolated), 0 where none. [rad/s]"""
    m = np.log(np.abs(loop))
    fall = (m[:, :-1] >= 0.0) & (m[:, 1:] < 0.0)
    has = fall.any(axis=1)
    i = np.argmax(fall, axis=1)
    r = np.arange(loop.shape[0])
    t = m[r, i] / np.where(has, m[r, i] - m[r, i + 1], 1.0)
    lw = np.log(omega)
    return np.where(has, np.exp(lw[i] + t * (lw[i + 1] - lw[i])), 0.0)


def bounded_gain(l0: NDArray[np.complex128]) -> NDArray[np.float64]:
    """Per row, the largest ``Kp`` in the box below the first one whose peak exceeds the bound."""
    ks = np.geomspace(_KP[0], _KP[1], 25)
    over = np.stack([peak(k * l0) > _M_MAX for k in ks], axis=1)  # (S, 25)
    first = np.where(over.any(axis=1), np.argmax(over, axis=1), ks.size)
    ok = first > 0  # the box's lowest gain already over the bound: nothing feasible
    lo = np.log(ks[np.clip(first - 1, 0, ks.size - 1)])
    hi = np.log(ks[np.clip(first, 0, ks.size - 1)])
    capped = first == ks.size
    for _ in range(24):
        mid = 0.5 * (lo + hi)
        good = peak(np.exp(mid)[:, None] * l0) <= _M_MAX
        lo = np.where(good, mid, lo)
        hi = np.where(good, hi, mid)
    return np.where(ok, np.where(capped, _KP[1], np.exp(lo)), 0.0)


def evaluate(
    config: ModelConfig, shapes: NDArray[np.float64], pcd_k: float | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``(Kp, omega_c, M)`` per shape row, ``omega_c = 0`` where infeasible."""
    g = vehicle_response(config)
    out = []
    for i in range(0, shapes.shape[0], 512):
        l0 = unit_gain_loops(g, shapes[i : i + 512], pcd_k)
        kp = bounded_gain(l0)
        kp = np.where(kp < _KP[1], kp * (1.0 - _BELOW), kp)
        loop = kp[:, None] * l0
        m = peak(loop)
        wc = np.where((kp > 0) & (m >= _M_MIN), crossover(loop), 0.0)
        out.append((kp, wc, m))
    return tuple(np.concatenate([o[j] for o in out]) for j in range(3))  # type: ignore[return-value]


def dense_optimum(
    config: ModelConfig,
    axes: list[NDArray[np.float64]],
    bounds: list[tuple[float, float]],
    pcd_k: float | None = None,
    refine: int = 3,
) -> Point:
    """The best feasible point of a grid over ``axes`` (3 or 5), refined around the best few."""
    grid = np.stack([a.ravel() for a in np.meshgrid(*axes, indexing="ij")], axis=1)
    kp, wc, m = evaluate(config, grid, pcd_k)
    steps = [(a[1] - a[0]) if a.size > 1 else 0.0 for a in axes]
    best = int(np.argmax(wc))
    cand = [(float(wc[best]), float(kp[best]), grid[best], float(m[best]))]
    for j in np.argsort(-wc)[:refine]:
        fine_axes = [
            np.unique(np.clip(np.linspace(grid[j, d] - steps[d], grid[j, d] + steps[d], 9), *bounds[d]))
            for d in range(grid.shape[1])
        ]
        fg = np.stack([a.ravel() for a in np.meshgrid(*fine_axes, indexing="ij")], axis=1)
        fk, fw, fm = evaluate(config, fg, pcd_k)
        i = int(np.argmax(fw))
        cand.append((float(fw[i]), float(fk[i]), fg[i], float(fm[i])))
    w, k, x, mm = max(cand, key=lambda c: c[0])
    return Point(
        kp=k,
        tl_s=float(x[0]),
        ti_s=float(x[1]),
        tau_s=float(x[2]),
        t1_s=float(x[3]) if x.size == 5 else None,
        t2_s=float(x[4]) if x.size == 5 else None,
        crossover_rad_s=w,
        resonance_peak=mm,
    )


def closed_loop_stable(config: ModelConfig, kp: float, tl_s: float, ti_s: float, tau_s: float) -> bool:
    """All closed-loop poles in the left half plane, delays as a 10th-order Pade (python-control)."""
    v, a = config.vehicle, config.actuator
    num, den = control.pade(tau_s + v.delay_s, 10)
    loop = (
        control.tf([kp * tl_s, kp], [ti_s, 1.0])
        * control.tf(num, den)
        * control.tf([1.0], [a.time_constant_s, 1.0])
        * control.tf(list(v.num), list(v.den))
        * control.tf([1.0], [1.0, 0.0])
    )
    return bool(np.all(control.feedback(loop, 1).poles().real < 0.0))
