"""The paper's optimisation, eq. (5): the pilot's (and optionally the PCD's) parameters that maximise
the loop's crossover frequency under a resonance bound.

Maximise ``J = omega_c`` over ``Kp, TL, TI, tau_p`` (and ``T1, T2`` with ``free_pcd``) within
:class:`OptimiseBounds` (docs/method.md section 4: ``Kp > 0.001``, ``0.001 < TL, TI < 1``,
``0.1 < tau_p < 0.3``; ``1.1 < M < 1.25``; all closed-loop poles in the left half plane). The loop is
the quasi-linear one of :mod:`pio_inspect.freq.loop` (linear actuator, the PCD as its describing
function). The paper's tracking-accuracy bound ``Delta < 0.05`` is met by every stable loop here:
the attitude integrator leaves no steady-state error on a step.

Method: scipy's differential evolution (seeded, vectorised over the population on one frequency
grid) on a penalised objective, then an SLSQP polish with the constraints explicit, then an exact
re-evaluation (:func:`pio_inspect.freq.loop.analyse_loop`) of the answer; if the re-evaluated peak
overshoots the bound by the grid's error, ``Kp`` is trimmed until it holds. Between the polish and
the re-evaluation a ridge scan moves each parameter but ``Kp`` across its range with ``Kp``
re-trimmed to the resonance bound: a better point there is polished and taken, and where the
crossover stays within ``FLAT_TOLERANCE`` over a wide range the optimum is reported as not unique
(``OptimiseResult.flat``): with ``--free-pcd`` the lead ``TL`` and the gain trade against each
other at nearly the same crossover.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq, differential_evolution, minimize

from .config import ModelConfig, PCDConfig, PilotConfig
from .errors import AnalysisError
from .freq.describing import pcd_df
from .freq.loop import (
    LoopAnalysis,
    analyse_loop,
    integrator_count,
    pilot_response_fast,
    vehicle_attitude_function,
)

__all__ = ["FLAT_SHARE", "FLAT_TOLERANCE", "OptimiseBounds", "OptimiseResult", "optimise_pilot"]


@dataclass(frozen=True)
class OptimiseBounds:
    """Bounds of the optimisation (docs/method.md section 4; the PCD's are ours, the paper gives none).

    Attributes
    ----------
    kp
        Pilot gain. [-]
    tl_s, ti_s
        Pilot lead and lag. [s]
    tau_s
        Pilot delay. [s]
    t1_s, t2_s
        PCD lead and lag (only with ``free_pcd``). [s]
    resonance
        The resonance-peak band ``(M_min, M_max)``. [-]
    """

    kp: tuple[float, float] = (0.001, 10.0)
    tl_s: tuple[float, float] = (0.001, 1.0)
    ti_s: tuple[float, float] = (0.001, 1.0)
    tau_s: tuple[float, float] = (0.1, 0.3)
    t1_s: tuple[float, float] = (0.01, 2.0)
    t2_s: tuple[float, float] = (0.01, 2.0)
    resonance: tuple[float, float] = (1.1, 1.25)


@dataclass(frozen=True)
class OptimiseResult:
    """The optimum of eq. (5).

    Attributes
    ----------
    pilot
        The optimal pilot.
    pcd
        The PCD in the loop (optimised with ``free_pcd``), or None.
    loop
        The exact re-evaluation of the loop at the optimum.
    active_constraints
        Constraints met with equality, as text (``"tau_s >= 0.1"``, ``"M <= 1.25"``).
    feasible
        All constraints hold at the answer.
    seed
        The seed of the differential evolution.
    generations
        Differential-evolution generations run.
    message
        What the optimiser said.
    converged
        The differential evolution met its tolerance (False: it stopped at its generation limit
        and the answer rests on the local polish and the ridge scan).
    flat
        Parameters along which the optimum is not unique: ``(name, low, high)`` where, with
        ``Kp`` re-trimmed to the resonance bound, the crossover stays within
        ``FLAT_TOLERANCE`` of the answer's from ``low`` to ``high`` (a range over
        ``FLAT_SHARE`` of the search box). Empty: a distinct optimum. [s]
    """

    pilot: PilotConfig
    pcd: PCDConfig | None
    loop: LoopAnalysis
    active_constraints: tuple[str, ...]
    feasible: bool
    seed: int
    generations: int
    message: str
    converged: bool = False
    flat: tuple[tuple[str, float, float], ...] = ()

    @property
    def unique(self) -> bool:
        """No parameter range gives the same crossover (within ``FLAT_TOLERANCE``)."""
        return not self.flat

    def to_dict(self) -> dict[str, object]:
        """The ``optimise --json`` document's core (docs/json.md)."""
        return {
            "pilot": {
                "kp": self.pilot.kp,
                "tl_s": self.pilot.tl_s,
                "ti_s": self.pilot.ti_s,
                "tau_s": self.pilot.tau_s,
            },
            "pcd": None
            if self.pcd is None
            else {"t1_s": self.pcd.t1_s, "t2_s": self.pcd.t2_s, "k": self.pcd.k},
            "crossover_rad_s": self.loop.crossover_rad_s,
            "phase_margin_deg": self.loop.phase_margin_deg,
            "resonance_peak": self.loop.resonance_peak,
            "stable": self.loop.stable,
            "active_constraints": list(self.active_constraints),
            "feasible": self.feasible,
            "seed": self.seed,
            "generations": self.generations,
            "message": self.message,
            "converged": self.converged,
            "unique": self.unique,
            "flat": [{"parameter": n, "low": lo, "high": hi} for n, lo, hi in self.flat],
        }


#: A crossover within this fraction of the answer's counts as the same optimum. [1]
FLAT_TOLERANCE = 0.02
#: A parameter range over this share of its search box with such crossovers: not unique. [1]
FLAT_SHARE = 0.25
_NAMES = ("kp", "tl_s", "ti_s", "tau_s", "t1_s", "t2_s")
_SCAN_POINTS = 9


class _Evaluator:
    """Vectorised crossover, resonance peak and Nyquist count on one grid (the fast path)."""

    def __init__(self, config: ModelConfig, pcd: PCDConfig | None, free_pcd: bool, points: int) -> None:
        self.w = np.logspace(-3.0, 2.0, points)
        self.lw = np.log(self.w)
        self.vehicle = vehicle_attitude_function(config.vehicle, config.actuator)(self.w)
        self.k = integrator_count(config.vehicle)
        self.pcd = pcd
        self.free_pcd = free_pcd
        self.pcd_fixed = (
            pcd_df(self.w, pcd.t1_s, pcd.t2_s, pcd.k) if pcd is not None and not free_pcd else None
        )

    def loop(self, x: NDArray[np.float64]) -> NDArray[np.complex128]:
        """``L`` for parameter columns ``x`` (shape ``(D, S)``): rows per candidate."""
        kp = 10.0 ** x[0][:, None]
        out = pilot_response_fast(kp, x[1][:, None], x[2][:, None], x[3][:, None], self.w)
        out = out * self.vehicle
        if self.free_pcd:
            k = self.pcd.k if self.pcd is not None else 1.0
            t1 = x[4][:, None]
            t2 = x[5][:, None]
            phi = np.arctan(self.w * t1) - np.arctan(self.w * t2)
            a = np.abs(phi)
            out = (
                out
                * k
                * (
                    1.0
                    - (2 * a - np.sin(2 * a)) / math.pi
                    + 1j * np.sign(phi) * 2 / math.pi * np.sin(phi) ** 2
                )
            )
        elif self.pcd_fixed is not None:
            out = out * self.pcd_fixed
        return np.asarray(out, dtype=complex)

    def metrics(
        self, x: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
        """``(omega_c, M, Z)`` per candidate; ``omega_c`` is 0 where there is no crossover."""
        L = self.loop(x)
        s = L.shape[0]
        m = np.log(np.abs(L))
        cross = (m[:, :-1] >= 0.0) & (m[:, 1:] < 0.0)
        has = cross.any(axis=1)
        i = np.argmax(cross, axis=1)
        r = np.arange(s)
        t = m[r, i] / np.where(has, m[r, i] - m[r, i + 1], 1.0)
        wc = np.where(has, np.exp(self.lw[i] + t * (self.lw[i + 1] - self.lw[i])), 0.0)
        tt = np.abs(L / (1.0 + L))
        j = np.clip(np.argmax(tt, axis=1), 1, self.w.size - 2)
        y0, y1, y2 = tt[r, j - 1], tt[r, j], tt[r, j + 1]
        den = y0 - 2.0 * y1 + y2
        peak = np.where(den < 0, y1 - 0.125 * (y2 - y0) ** 2 / np.where(den < 0, den, -1.0), y1)
        peak = np.maximum(peak, tt.max(axis=1))
        f = 1.0 + L
        total = 2.0 * np.sum(np.angle(f[:, 1:] / f[:, :-1]), axis=1) - self.k * math.pi
        z = -np.rint(total / (2.0 * math.pi)).astype(np.int64)
        return wc, peak, z


def _ridge_scan(
    ev: _Evaluator, x_best: NDArray[np.float64], vb: list[tuple[float, float]], m_hi: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Each parameter but ``Kp`` over its range, ``Kp`` re-trimmed to the largest meeting the bound.

    For every parameter ``d >= 1`` and ``_SCAN_POINTS`` values across its search range (the
    others held at ``x_best``), the largest ``log10 Kp`` giving a stable loop with ``M <= m_hi``
    is found by bisection (all columns at once on the fast path), and its crossover taken.

    Returns
    -------
    (candidates, wc, values)
        Parameter columns ``(D, N)``, their crossovers ``(N,)`` (0 where none is feasible) and the
        scanned values ``(D - 1, _SCAN_POINTS)``.
    """
    dims = x_best.size
    values = np.array([np.linspace(vb[d][0], vb[d][1], _SCAN_POINTS) for d in range(1, dims)])
    cols = np.repeat(x_best[:, None], (dims - 1) * _SCAN_POINTS, axis=1)
    for d in range(1, dims):
        cols[d, (d - 1) * _SCAN_POINTS : d * _SCAN_POINTS] = values[d - 1]

    def ok(log_kp: NDArray[np.float64]) -> NDArray[np.bool_]:
        c = cols.copy()
        c[0] = log_kp
        wc, m, z = ev.metrics(c)
        return np.asarray((z == 0) & (m <= m_hi) & (wc > 0), dtype=bool)

    lo = np.full(cols.shape[1], vb[0][0])
    hi = np.full(cols.shape[1], vb[0][1])
    good_lo, good_hi = ok(lo), ok(hi)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        g = ok(mid)
        lo = np.where(g, mid, lo)
        hi = np.where(g, hi, mid)
    cols[0] = np.where(good_hi, vb[0][1], lo)
    wc, m, z = ev.metrics(cols)
    feasible = (good_lo | good_hi) & (z == 0) & (m <= m_hi * (1 + 1e-9))
    return cols, np.where(feasible, wc, 0.0), values


def _flat_ranges(
    wc: NDArray[np.float64],
    values: NDArray[np.float64],
    vb: list[tuple[float, float]],
    wc_best: float,
) -> tuple[tuple[str, float, float], ...]:
    out = []
    for d in range(1, len(vb)):
        sel = values[d - 1][
            wc[(d - 1) * _SCAN_POINTS : d * _SCAN_POINTS] >= (1 - FLAT_TOLERANCE) * wc_best
        ]
        if sel.size and (sel.max() - sel.min()) > FLAT_SHARE * (vb[d][1] - vb[d][0]):
            out.append((_NAMES[d], float(sel.min()), float(sel.max())))
    return tuple(out)


def _vector_bounds(bounds: OptimiseBounds, free_pcd: bool) -> list[tuple[float, float]]:
    b = [
        (math.log10(bounds.kp[0]), math.log10(bounds.kp[1])),
        bounds.tl_s,
        bounds.ti_s,
        bounds.tau_s,
    ]
    if free_pcd:
        b += [bounds.t1_s, bounds.t2_s]
    return b


def optimise_pilot(
    config: ModelConfig,
    *,
    free_pcd: bool = False,
    use_pcd: bool | None = None,
    seed: int = 0,
    bounds: OptimiseBounds = OptimiseBounds(),
    maxiter: int | None = None,
    popsize: int = 15,
    grid_points: int = 300,
    polish_starts: int = 3,
) -> OptimiseResult:
    """Solve eq. (5) for a configuration.

    Parameters
    ----------
    config
        Vehicle and actuator (the pilot's values are not used; the PCD's are, unless ``free_pcd``).
    free_pcd
        Also optimise the PCD's ``T1, T2`` (its ``k`` stays the configuration's, or 1).
    use_pcd
        None: the PCD is in the loop where the configuration has one (or ``free_pcd``); False: never.
    seed
        Seed of the differential evolution; the answer is deterministic for a seed.
    bounds
        The search box and the resonance band.
    maxiter, popsize, grid_points
        Differential-evolution generations (default 300, or 120 with ``free_pcd``: there the
        multistart polish does better with the time), population factor, the fast path's grid.
    polish_starts
        Distinct population members polished locally.

    Raises
    ------
    AnalysisError
        Where no candidate satisfies the constraints.
    """
    if free_pcd and use_pcd is False:
        raise ValueError("free_pcd needs the PCD in the loop (use_pcd must not be False)")
    with_pcd = free_pcd or (config.pcd is not None if use_pcd is None else use_pcd)
    if with_pcd and not free_pcd and config.pcd is None:
        raise AnalysisError(
            f"{config.path or 'the configuration'}: a PCD was asked for but it has no [pcd] "
            "table; add one or use --free-pcd."
        )
    pcd0 = config.pcd if with_pcd else None
    m_lo, m_hi = bounds.resonance
    ev = _Evaluator(config, pcd0, free_pcd, grid_points)
    vb = _vector_bounds(bounds, free_pcd)

    def penalised(x: NDArray[np.float64]) -> NDArray[np.float64]:
        xx = x if x.ndim == 2 else x[:, None]
        wc, m, z = ev.metrics(xx)
        f = -wc + 100.0 * (np.maximum(m - m_hi, 0.0) + np.maximum(m_lo - m, 0.0))
        f = f + 50.0 * (z != 0) + 50.0 * (wc <= 0.0)
        return np.asarray(f if x.ndim == 2 else f[:1], dtype=float)

    de = differential_evolution(
        penalised,
        vb,
        seed=seed,
        maxiter=(120 if free_pcd else 300) if maxiter is None else maxiter,
        popsize=popsize,
        tol=1e-4,
        polish=False,
        vectorized=True,
        updating="deferred",
        init="sobol",
        strategy="best1bin" if free_pcd else "rand1bin",
    )
    x_best = np.asarray(de.x, dtype=float)
    wc0, m0, z0 = ev.metrics(x_best[:, None])
    if not (wc0[0] > 0 and z0[0] == 0 and m_lo <= m0[0] <= m_hi):
        raise AnalysisError(
            f"{config.path or 'the configuration'}: no pilot within the bounds gives a stable loop "
            f"with {m_lo} <= M <= {m_hi} (best found: M = {m0[0]:.3g}, "
            f"{int(z0[0])} unstable closed-loop poles)."
        )

    fine = _Evaluator(config, pcd0, free_pcd, 3 * grid_points)

    memo: dict[bytes, tuple[float, float, int]] = {}

    def one(x: NDArray[np.float64]) -> tuple[float, float, int]:
        # SLSQP asks for the objective and each constraint at the same point: compute once
        key = np.asarray(x, dtype=float).tobytes()
        if key not in memo:
            if len(memo) > 4096:
                memo.clear()
            wc, m, z = fine.metrics(np.asarray(x, dtype=float)[:, None])
            memo[key] = (float(wc[0]), float(m[0]), int(z[0]))
        return memo[key]

    def feasible_wc(x: NDArray[np.float64]) -> float:
        wc, m, z = one(x)
        return wc if (z == 0 and m_lo - 1e-6 <= m <= m_hi + 1e-6) else -math.inf

    # Polish from the best few distinct members of the final population (the landscape has
    # several basins; SLSQP finds the top of each, differential evolution picks the basin).
    lower = np.array([b[0] for b in vb])
    upper = np.array([b[1] for b in vb])
    order = np.argsort(de.population_energies)
    starts: list[NDArray[np.float64]] = []
    for i in order:
        cand = lower + np.asarray(de.population[i]) * (upper - lower)
        if all(np.max(np.abs(cand - s) / (upper - lower)) > 0.05 for s in starts):
            starts.append(cand)
        if len(starts) == polish_starts:
            break
    if not starts or np.max(np.abs(starts[0] - x_best)) > 0:
        starts.insert(0, x_best)
    best_wc = feasible_wc(x_best)
    message = str(de.message)
    for x0 in starts:
        res = minimize(
            lambda x: -one(x)[0],
            x0,
            method="SLSQP",
            bounds=vb,
            constraints=[
                {"type": "ineq", "fun": lambda x: m_hi - one(x)[1]},
                {"type": "ineq", "fun": lambda x: one(x)[1] - m_lo},
            ],
            options={"maxiter": 60, "ftol": 1e-10},
        )
        xr = np.clip(np.asarray(res.x, dtype=float), lower, upper)
        wr = feasible_wc(xr)
        if wr > best_wc:
            best_wc, x_best = wr, xr
    message += f" Polished with SLSQP from {len(starts)} starts."
    # the ridge: each parameter across its range with Kp re-trimmed to the bound; a better point
    # there (another basin the population missed) is polished too, then the ridge is re-scanned
    # to tell a distinct optimum from a flat one
    cols, wcs, values = _ridge_scan(fine, x_best, vb, m_hi)
    k = int(np.argmax(wcs))
    if wcs[k] > best_wc * (1 + 1e-3):
        res = minimize(
            lambda x: -one(x)[0],
            cols[:, k],
            method="SLSQP",
            bounds=vb,
            constraints=[
                {"type": "ineq", "fun": lambda x: m_hi - one(x)[1]},
                {"type": "ineq", "fun": lambda x: one(x)[1] - m_lo},
            ],
            options={"maxiter": 60, "ftol": 1e-10},
        )
        for cand in (np.clip(np.asarray(res.x, dtype=float), lower, upper), cols[:, k]):
            wr = feasible_wc(cand)
            if wr > best_wc:
                best_wc, x_best = wr, cand
        message += " A better point on the ridge scan was polished."
        cols, wcs, values = _ridge_scan(fine, x_best, vb, m_hi)
    flat = _flat_ranges(wcs, values, vb, best_wc)

    pilot, pcd = _decode(x_best, config, pcd0, free_pcd)
    loop = analyse_loop(config, use_pcd=pcd is not None, pilot=pilot, pcd=pcd)
    if loop.resonance_peak > m_hi:
        pilot, loop = _trim_gain(config, pilot, pcd, m_hi)
    feasible = loop.stable and loop.crossover_rad_s is not None and m_lo <= loop.resonance_peak <= m_hi
    return OptimiseResult(
        pilot=pilot,
        pcd=pcd,
        loop=loop,
        active_constraints=_active(pilot, pcd, loop, bounds, free_pcd),
        feasible=bool(feasible),
        seed=seed,
        generations=int(de.nit),
        message=message,
        converged=bool(de.success),
        flat=flat,
    )


def _decode(
    x: NDArray[np.float64], config: ModelConfig, pcd0: PCDConfig | None, free_pcd: bool
) -> tuple[PilotConfig, PCDConfig | None]:
    pilot = PilotConfig(kp=float(10.0 ** x[0]), tl_s=float(x[1]), ti_s=float(x[2]), tau_s=float(x[3]))
    pcd = pcd0
    if free_pcd:
        k = pcd0.k if pcd0 is not None else 1.0
        pcd = PCDConfig(t1_s=float(x[4]), t2_s=float(x[5]), k=k)
    return pilot, pcd


def _trim_gain(
    config: ModelConfig, pilot: PilotConfig, pcd: PCDConfig | None, m_hi: float
) -> tuple[PilotConfig, LoopAnalysis]:
    """Lower ``Kp`` just enough that the exactly evaluated peak meets the bound."""

    def excess(log_kp: float) -> float:
        p = dataclasses.replace(pilot, kp=math.exp(log_kp))
        return analyse_loop(config, use_pcd=pcd is not None, pilot=p, pcd=pcd).resonance_peak - m_hi

    hi = math.log(pilot.kp)
    lo = hi - 0.05
    while excess(lo) > 0 and lo > hi - 2.0:
        lo -= 0.05
    if excess(lo) > 0:
        p = dataclasses.replace(pilot, kp=math.exp(lo))
        return p, analyse_loop(config, use_pcd=pcd is not None, pilot=p, pcd=pcd)
    root = brentq(lambda v: excess(v) + 1e-6, lo, hi, xtol=1e-10)
    p = dataclasses.replace(pilot, kp=math.exp(root))
    return p, analyse_loop(config, use_pcd=pcd is not None, pilot=p, pcd=pcd)


def _active(
    pilot: PilotConfig,
    pcd: PCDConfig | None,
    loop: LoopAnalysis,
    bounds: OptimiseBounds,
    free_pcd: bool,
) -> tuple[str, ...]:
    out: list[str] = []
    values: list[tuple[str, float, tuple[float, float]]] = [
        ("kp", pilot.kp, bounds.kp),
        ("tl_s", pilot.tl_s, bounds.tl_s),
        ("ti_s", pilot.ti_s, bounds.ti_s),
        ("tau_s", pilot.tau_s, bounds.tau_s),
    ]
    if free_pcd and pcd is not None:
        values += [("t1_s", pcd.t1_s, bounds.t1_s), ("t2_s", pcd.t2_s, bounds.t2_s)]
    for name, v, (lo, hi) in values:
        tol = 1e-3 * (hi - lo)
        if v <= lo + tol:
            out.append(f"{name} >= {lo:g}")
        if v >= hi - tol:
            out.append(f"{name} <= {hi:g}")
    m_lo, m_hi = bounds.resonance
    if abs(loop.resonance_peak - m_hi) <= 2e-3:
        out.append(f"M <= {m_hi:g}")
    if abs(loop.resonance_peak - m_lo) <= 2e-3:
        out.append(f"M >= {m_lo:g}")
    return tuple(out)
