"""Exact discretisation of the loop's linear blocks for a fixed step (first-order hold).

Every linear block is discretised assuming its input varies linearly between samples
(first-order hold, as :func:`control.forced_response` assumes), which makes the fixed-step loop
second-order accurate in the step:

- a first-order low-pass ``1/(b s + 1)`` and a lead-lag ``(a s + 1)/(b s + 1)``: the loop's one
  discretisation of them, :mod:`pio_inspect.loop.discrete` (re-exported here);
- the vehicle (any proper transfer function to pitch rate) with an integrator appended for pitch:
  ``x[k] = Phi x[k-1] + G0 u[k-1] + G1 u[k]``, ``q = Cq x + Dq u``, ``theta = Ct x``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.linalg
import scipy.signal

from parsers.record import FloatArray

from ..loop.discrete import LeadLag, lead_lag, low_pass

__all__ = ["LeadLag", "VehicleFOH", "lead_lag", "low_pass", "vehicle_foh"]


@dataclass(frozen=True)
class VehicleFOH:
    """The vehicle plus a pitch integrator, discretised with a first-order hold.

    Attributes
    ----------
    phi
        State transition, flattened row-major, ``nx * nx``. [-]
    g0, g1
        Input vectors of ``u[k-1]`` and ``u[k]``, length ``nx``.
    cq, dq
        Pitch-rate output ``q = cq . x + dq u``. [rad/s per rad]
    ct
        Pitch output ``theta = ct . x``. [-]
    nx
        State dimension (vehicle order + 1).
    """

    phi: FloatArray
    g0: FloatArray
    g1: FloatArray
    cq: FloatArray
    dq: float
    ct: FloatArray
    nx: int


def vehicle_foh(num: tuple[float, ...], den: tuple[float, ...], dt_s: float) -> VehicleFOH:
    """Discretise ``num/den`` (to pitch rate) with an integrator appended (to pitch).

    Uses the block matrix exponential of Franklin, Powell & Workman (first-order hold).
    """
    return _vehicle_foh_cached(tuple(float(c) for c in num), tuple(float(c) for c in den), dt_s)


@lru_cache(maxsize=64)
def _vehicle_foh_cached(num: tuple[float, ...], den: tuple[float, ...], dt_s: float) -> VehicleFOH:
    a, b, c, d = scipy.signal.tf2ss(np.asarray(num), np.asarray(den))
    n = a.shape[0]
    nx = n + 1
    A = np.zeros((nx, nx))
    B = np.zeros((nx, 1))
    A[:n, :n] = a
    A[n, :n] = c[0, :n] if n else 0.0
    B[:n, 0] = b[:, 0] if n else 0.0
    B[n, 0] = d[0, 0]
    m = np.zeros((nx + 2, nx + 2))
    m[:nx, :nx] = A * dt_s
    m[:nx, nx : nx + 1] = B * dt_s
    m[nx, nx + 1] = 1.0
    e = scipy.linalg.expm(m)
    phi = e[:nx, :nx]
    lam1 = e[:nx, nx]
    lam2 = e[:nx, nx + 1]
    cq = np.zeros(nx)
    cq[:n] = c[0, :n] if n else 0.0
    ct = np.zeros(nx)
    ct[n] = 1.0
    return VehicleFOH(
        phi=np.ascontiguousarray(phi).ravel(),
        g0=lam1 - lam2,
        g1=lam2.copy(),
        cq=cq,
        dq=float(d[0, 0]),
        ct=ct,
        nx=nx,
    )
