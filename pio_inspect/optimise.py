"""The paper's optimisation, eq. (5): the pilot's (and optionally the PCD's) parameters that maximise
the loop's crossover frequency under a resonance bound.

Maximise ``J = omega_c`` over ``Kp, TL, TI, tau_p`` (and ``T1, T2`` with ``free_pcd``) within
:class:`OptimiseBounds` (docs/how-it-works.md section 4: ``Kp > 0.001``, ``0.001 < TL, TI < 1``,
``0.1 < tau_p < 0.3``; ``1.1 < M < 1.25``; all closed-loop poles in the left half plane). The loop is
the quasi-linear one of :mod:`pio_inspect.freq.loop` (linear actuator, the PCD as its describing
function). The paper's tracking-accuracy bound ``Delta < 0.05`` is met by every stable loop here:
the attitude integrator leaves no steady-state error on a step.

Method. For given shape parameters (``TL, TI, tau_p`` and ``T1, T2``) the crossover grows with
``Kp`` (the band where ``|L| >= 1`` widens), so the best ``Kp`` is the largest below the first gain
at which the resonance peak reaches its bound; :func:`gain_at_resonance_bound` gives it in closed
form on a frequency grid (the M circle met along the ray ``Kp L``), and below it the closed loop
is as stable as at vanishing gain. The search therefore runs over the shape parameters only, ``Kp``
eliminated: scipy's differential evolution (seeded, vectorised over the population on one
frequency grid), a bounded Powell polish of the best few distinct members on a finer grid, then a
ridge check: each shape parameter across its range through the answer; a better point there is
polished and taken, until the check finds none (``OptimiseResult.converged``), and where the
crossover stays within ``FLAT_TOLERANCE`` over a wide range the optimum is reported as not unique
(``OptimiseResult.flat``). The answer is re-evaluated exactly
(:func:`pio_inspect.freq.loop.analyse_loop`) and ``Kp`` trimmed should the exact peak exceed the
bound by the grid's error.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq, differential_evolution, minimize

from .config import ActuatorConfig, ModelConfig, PCDConfig, PilotConfig, VehicleConfig
from .errors import AnalysisError
from .freq.describing import pcd_df, pcd_df_from_phase
from .freq.loop import (
    LoopAnalysis,
    analyse_loop,
    integrator_count,
    pilot_response_fast,
    vehicle_attitude_function,
)

__all__ = [
    "CONVERGENCE_TOLERANCE",
    "FLAT_SHARE",
    "FLAT_TOLERANCE",
    "FRAGILE_DROP",
    "FRAGILE_GAIN_STEP",
    "OptimiseBounds",
    "OptimiseResult",
    "gain_at_resonance_bound",
    "optimise_pcd",
    "optimise_pilot",
]


@dataclass(frozen=True)
class OptimiseBounds:
    """Bounds of the optimisation (docs/how-it-works.md section 4; the PCD's are ours, the paper gives none).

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
        The search is done: differential evolution met its tolerance, the final ridge check
        (each shape parameter across its range through the answer, ``Kp`` at the resonance
        bound) finds no feasible crossover more than ``CONVERGENCE_TOLERANCE`` above the answer's,
        and the exact re-evaluation's crossover agrees with the search's within 1%.
    flat
        Parameters along which the optimum is not unique: ``(name, low, high)`` where, with
        ``Kp`` at the resonance bound, the crossover stays within ``FLAT_TOLERANCE`` of the
        answer's from ``low`` to ``high`` (a range over ``FLAT_SHARE`` of the search box). Empty:
        no such range on the ridge check's lines. [s]
    crossover_at_lower_gain_rad_s
        The crossover with ``Kp`` ``FRAGILE_GAIN_STEP`` lower (exact evaluation), or None. [rad/s]
    global_converged
        Differential evolution met its tolerance (False: it stopped at its generation limit).
    ridge_gain
        How much higher, as a fraction of the answer's, the best crossover the final ridge check
        found is (0: none higher). [1]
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
    global_converged: bool = False
    ridge_gain: float = 0.0
    crossover_at_lower_gain_rad_s: float | None = None

    @property
    def fragile(self) -> bool:
        """A slightly lower gain loses much of the crossover: a plateau of ``|L|`` near 1.

        True where ``Kp`` lower by ``FRAGILE_GAIN_STEP`` gives a crossover more than
        ``FRAGILE_DROP`` below the answer's (or none).
        """
        wc = self.loop.crossover_rad_s
        low = self.crossover_at_lower_gain_rad_s
        return wc is not None and (low is None or low < (1.0 - FRAGILE_DROP) * wc)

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
            "global_converged": self.global_converged,
            "ridge_gain": self.ridge_gain,
            "unique": self.unique,
            "fragile": self.fragile,
            "crossover_at_lower_gain_rad_s": self.crossover_at_lower_gain_rad_s,
            "flat": [{"parameter": n, "low": lo, "high": hi} for n, lo, hi in self.flat],
        }


#: A crossover within this fraction of the answer's counts as the same optimum. [1]
FLAT_TOLERANCE = 0.02
#: A parameter range over this share of its search box with such crossovers: not unique. [1]
FLAT_SHARE = 0.25
#: The final ridge check may find a crossover at most this fraction above the answer's for the
#: search to count as converged (grid and polish noise). [1]
CONVERGENCE_TOLERANCE = 1e-3
#: The fragility check lowers ``Kp`` by this fraction ... [1]
FRAGILE_GAIN_STEP = 0.01
#: ... and calls the answer fragile where the crossover then falls by more than this fraction. [1]
FRAGILE_DROP = 0.1
#: ``Kp`` sits this fraction below the gain at which ``M`` reaches its bound (see
#: ``_Evaluator.trimmed``). [1]
GAIN_MARGIN = 1e-3
_NAMES = ("kp", "tl_s", "ti_s", "tau_s", "t1_s", "t2_s")
_SCAN_POINTS = 41
_RIDGE_ROUNDS = 6
#: The exact re-evaluation's crossover must agree with the search's within this fraction. [1]
_AGREEMENT = 0.01
#: The coarse grid over the shape box whose best points are polished too (TL, TI, tau[, T1, T2]).
_GRID_POINTS = (21, 21, 5)
_GRID_POINTS_FREE = (5, 3, 3, 7, 7)
_CHUNK = 2048


def gain_at_resonance_bound(loop: NDArray[np.complex128], m_max: float) -> NDArray[np.float64]:
    """The least gain ``K > 0`` at which ``max |K L / (1 + K L)|`` over the grid reaches ``m_max``.

    At one frequency ``K L`` runs along a ray from the origin as ``K`` grows; ``|T| = m_max`` is a
    circle (centre ``-m^2/(m^2 - 1)``, radius ``m/(m^2 - 1)``) the ray enters at
    ``K = 1 / (-Re L + sqrt(Re L^2 - |L|^2 (m^2 - 1)/m^2))`` where ``Re L < 0`` and the root is
    real, and never meets otherwise. The least such ``K`` over the grid is the answer. The circle
    encloses ``-1``, so no closed-loop pole crosses the imaginary axis below that gain: the loop's
    stability there is the one at vanishing gain.

    Parameters
    ----------
    loop
        ``L(j omega)`` at unit gain, rows per candidate (shape ``(S, n)``).
    m_max
        The resonance bound (> 1). [-]

    Returns
    -------
    numpy.ndarray
        Shape ``(S,)``; ``inf`` where no gain reaches the bound. [-]
    """
    if not m_max > 1.0:
        raise ValueError(f"the resonance bound must exceed 1, got {m_max}")
    c = loop.real
    disc = c * c - (loop.real**2 + loop.imag**2) * (m_max * m_max - 1.0) / (m_max * m_max)
    hit = (c < 0.0) & (disc >= 0.0)
    with np.errstate(divide="ignore"):
        k = np.where(hit, 1.0 / np.where(hit, -c + np.sqrt(np.where(hit, disc, 0.0)), 1.0), np.inf)
    return np.asarray(k.min(axis=-1), dtype=float)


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

    def shape_loop(self, xs: NDArray[np.float64]) -> NDArray[np.complex128]:
        """``L`` at unit pilot gain for shape columns ``xs`` (``TL, TI, tau[, T1, T2]``, ``(D-1, S)``)."""
        out = pilot_response_fast(1.0, xs[0][:, None], xs[1][:, None], xs[2][:, None], self.w)
        out = out * self.vehicle
        if self.free_pcd:
            k = self.pcd.k if self.pcd is not None else 1.0
            phi = np.arctan(self.w * xs[3][:, None]) - np.arctan(self.w * xs[4][:, None])
            out = out * pcd_df_from_phase(phi, k)
        elif self.pcd_fixed is not None:
            out = out * self.pcd_fixed
        return np.asarray(out, dtype=complex)

    def loop(self, x: NDArray[np.float64]) -> NDArray[np.complex128]:
        """``L`` for parameter columns ``x`` (``log10 Kp`` first, shape ``(D, S)``): rows per candidate."""
        return np.asarray((10.0 ** x[0][:, None]) * self.shape_loop(x[1:]), dtype=complex)

    def metrics(
        self, x: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
        """``(omega_c, M, Z)`` per candidate; ``omega_c`` is 0 where there is no crossover."""
        return self._metrics(self.loop(x))

    def trimmed(
        self, xs: NDArray[np.float64], log_kp: tuple[float, float], m_max: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
        """Shape columns with ``Kp`` at the resonance bound: ``(log10 Kp, omega_c, M, Z)``.

        ``Kp`` is :func:`gain_at_resonance_bound` on this grid less ``GAIN_MARGIN``, capped at the
        box's top; where it falls below the box's bottom the returned ``log10 Kp`` is below
        ``log_kp[0]`` (infeasible). The crossover grows with the gain (the band where ``|L| >= 1``
        widens), so for a given shape this is the best gain below the first at which ``M`` reaches
        the bound. The margin keeps the answer off a cliff: where ``|L|`` has a plateau near 1 the
        crossover jumps with the gain, and a point whose crossover holds only at the bound's exact
        gain would lose it to the grid's error.
        """
        l0 = self.shape_loop(xs)
        with np.errstate(divide="ignore"):
            lk = np.log10(gain_at_resonance_bound(l0, m_max) * (1.0 - GAIN_MARGIN))
        lk = np.minimum(lk, log_kp[1])
        wc, m, z = self._metrics((10.0 ** np.maximum(lk, log_kp[0] - 1.0))[:, None] * l0)
        return lk, wc, m, z

    def _metrics(
        self, L: NDArray[np.complex128]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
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


class _Problem:
    """Eq. (5) with ``Kp`` eliminated: the shape parameters, ``Kp`` at the resonance bound."""

    def __init__(self, ev: _Evaluator, vb: list[tuple[float, float]], resonance: tuple[float, float]):
        self.ev = ev
        self.log_kp = vb[0]
        self.vb = vb[1:]
        self.m_lo, self.m_hi = resonance

    def evaluate(
        self, xs: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """``(objective, log10 Kp, omega_c, feasible)`` per shape column (objective: minimise)."""
        lk, wc, m, z = self.ev.trimmed(xs, self.log_kp, self.m_hi)
        short = np.maximum(self.log_kp[0] - lk, 0.0)
        low_m = np.maximum(self.m_lo - m, 0.0)
        feasible = (short == 0.0) & (z == 0) & (wc > 0.0) & (low_m <= 1e-9)
        penalty = 50.0 + 50.0 * (z != 0) + 100.0 * low_m + np.minimum(short, 10.0)
        return np.where(feasible, -wc, penalty), lk, np.where(feasible, wc, 0.0), feasible

    def objective(self, xs: NDArray[np.float64]) -> NDArray[np.float64]:
        """The vectorised objective differential evolution calls (columns of shapes)."""
        xx = xs if xs.ndim == 2 else xs[:, None]
        f = np.concatenate(
            [self.evaluate(xx[:, i : i + _CHUNK])[0] for i in range(0, xx.shape[1], _CHUNK)]
        )
        return np.asarray(f if xs.ndim == 2 else f[:1], dtype=float)

    def scalar(self, xs: NDArray[np.float64]) -> float:
        return float(self.evaluate(np.asarray(xs, dtype=float)[:, None])[0][0])

    def crossover(self, xs: NDArray[np.float64]) -> float:
        """Crossover at the resonance bound (0 where infeasible). [rad/s]"""
        return float(self.evaluate(np.asarray(xs, dtype=float)[:, None])[2][0])

    def full(self, xs: NDArray[np.float64]) -> NDArray[np.float64]:
        """``[log10 Kp, *shape]`` with ``Kp`` at the bound."""
        lk = self.evaluate(np.asarray(xs, dtype=float)[:, None])[1][0]
        return np.concatenate([[max(float(lk), self.log_kp[0])], xs])

    def grid(self, points: tuple[int, ...]) -> NDArray[np.float64]:
        """Shape columns on a regular grid over the box, ``points[d]`` values along dimension ``d``."""
        axes = [np.linspace(lo, hi, n) for (lo, hi), n in zip(self.vb, points, strict=True)]
        return np.vstack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")])

    def polish(self, x0: NDArray[np.float64]) -> NDArray[np.float64]:
        """A local derivative-free ascent (Powell, bounded) from ``x0``; the better of the two."""
        lower = np.array([b[0] for b in self.vb])
        upper = np.array([b[1] for b in self.vb])
        start: NDArray[np.float64] = np.clip(np.asarray(x0, dtype=float), lower, upper)
        res = minimize(
            self.scalar,
            start,
            method="Powell",
            bounds=self.vb,
            options={"xtol": 1e-5, "ftol": 1e-9, "maxfev": 600},
        )
        xr: NDArray[np.float64] = np.clip(np.asarray(res.x, dtype=float), lower, upper)
        return xr if self.crossover(xr) > self.crossover(start) else start

    def ridge(
        self, xs: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Each shape parameter across its range (the others at ``xs``), ``Kp`` at the bound.

        Returns
        -------
        (candidates, wc, values)
            Shape columns ``(D - 1, N)``, their crossovers ``(N,)`` (0 where infeasible) and the
            scanned values ``(D - 1, _SCAN_POINTS)``.
        """
        dims = xs.size
        values = np.array([np.linspace(lo, hi, _SCAN_POINTS) for lo, hi in self.vb])
        cols = np.repeat(np.asarray(xs, dtype=float)[:, None], dims * _SCAN_POINTS, axis=1)
        for d in range(dims):
            cols[d, d * _SCAN_POINTS : (d + 1) * _SCAN_POINTS] = values[d]
        return cols, self.evaluate(cols)[2], values


def _flat_ranges(
    wc: NDArray[np.float64],
    values: NDArray[np.float64],
    vb: list[tuple[float, float]],
    wc_best: float,
) -> tuple[tuple[str, float, float], ...]:
    """Shape parameters whose scan stays within ``FLAT_TOLERANCE`` of the answer over a wide range."""
    out = []
    for d, (lo, hi) in enumerate(vb):
        sel = values[d][wc[d * _SCAN_POINTS : (d + 1) * _SCAN_POINTS] >= (1 - FLAT_TOLERANCE) * wc_best]
        if sel.size and (sel.max() - sel.min()) > FLAT_SHARE * (hi - lo):
            out.append((_NAMES[d + 1], float(sel.min()), float(sel.max())))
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
        The search box and the resonance band (its top above 1).
    maxiter, popsize, grid_points
        Differential-evolution generations (default 200), population factor, the fast path's grid
        (the polish and the ridge check use one three times as fine).
    polish_starts
        Distinct points (of the coarse grid and the final population) polished locally, besides
        the population's best.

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
    vb = _vector_bounds(bounds, free_pcd)
    coarse = _Problem(_Evaluator(config, pcd0, free_pcd, grid_points), vb, bounds.resonance)
    de = differential_evolution(
        coarse.objective,
        coarse.vb,
        seed=seed,
        maxiter=200 if maxiter is None else maxiter,
        popsize=popsize,
        tol=1e-3,
        polish=False,
        vectorized=True,
        updating="deferred",
        init="sobol",
    )
    fine = _Problem(_Evaluator(config, pcd0, free_pcd, 3 * grid_points), vb, bounds.resonance)
    lower = np.array([b[0] for b in fine.vb])
    upper = np.array([b[1] for b in fine.vb])
    # polish the best few distinct points of a coarse grid over the shape box and of the final
    # population (the grid and differential evolution pick the basins, the local search their tops)
    grid = coarse.grid(_GRID_POINTS_FREE if free_pcd else _GRID_POINTS)
    gf = coarse.objective(grid)
    pool = np.hstack([grid[:, np.argsort(gf)[: 4 * polish_starts]], np.asarray(de.population).T])
    pool_f = np.concatenate([np.sort(gf)[: 4 * polish_starts], np.asarray(de.population_energies)])
    starts: list[NDArray[np.float64]] = [np.asarray(de.x, dtype=float)]
    for i in np.argsort(pool_f, kind="stable"):
        if len(starts) >= 1 + polish_starts:
            break
        cand = pool[:, i]
        if pool_f[i] < 0 and all(np.max(np.abs(cand - s) / (upper - lower)) > 0.05 for s in starts):
            starts.append(cand)
    x_best = starts[0]
    best_wc = fine.crossover(x_best)
    for x0 in starts:
        if fine.crossover(x0) <= 0.0 and x0 is not starts[0]:
            continue
        xr = fine.polish(x0)
        wr = fine.crossover(xr)
        if wr > best_wc:
            best_wc, x_best = wr, xr
    if best_wc <= 0.0:
        _, m0, z0 = coarse.ev.metrics(coarse.full(x_best)[:, None])
        raise AnalysisError(
            f"{config.path or 'the configuration'}: no pilot within the bounds gives a stable loop "
            f"with {m_lo} <= M <= {m_hi} (best found: M = {m0[0]:.3g}, "
            f"{int(z0[0])} unstable closed-loop poles)."
        )
    message = f"{de.message} Polished (Powell, Kp at the M bound) from {len(starts)} starts."
    # the ridge: each shape parameter across its range, Kp at the bound; a better point there (a
    # basin the population missed) is polished and taken, until the scan through the answer finds
    # nothing better; that last scan also tells a distinct optimum from a flat one
    moved = 0
    for _ in range(_RIDGE_ROUNDS):
        cols, wcs, values = fine.ridge(x_best)
        k = int(np.argmax(wcs))
        if not wcs[k] > best_wc * (1 + 1e-4):
            break
        xr = fine.polish(cols[:, k])
        best_wc, x_best = fine.crossover(xr), xr
        moved += 1
    else:
        cols, wcs, values = fine.ridge(x_best)
    ridge_gain = max(float(wcs.max()) / best_wc - 1.0, 0.0)
    if moved:
        message += f" The ridge scan moved the answer {moved} time(s)."
    flat = _flat_ranges(wcs, values, fine.vb, best_wc)

    x_full = fine.full(x_best)
    # Kp set by the resonance bound (less GAIN_MARGIN), not by the box's top: M's bound is active
    m_bound_active = bool(x_full[0] < vb[0][1] - 1e-12)
    pilot, pcd = _decode(x_full, config, pcd0, free_pcd)
    loop = analyse_loop(config, use_pcd=pcd is not None, pilot=pilot, pcd=pcd)
    if loop.resonance_peak > m_hi:
        pilot, loop = _trim_gain(config, pilot, pcd, m_hi)
    feasible = loop.stable and loop.crossover_rad_s is not None and m_lo <= loop.resonance_peak <= m_hi
    lower_gain = dataclasses.replace(pilot, kp=pilot.kp * (1.0 - FRAGILE_GAIN_STEP))
    wc_lower = analyse_loop(config, use_pcd=pcd is not None, pilot=lower_gain, pcd=pcd).crossover_rad_s
    return OptimiseResult(
        pilot=pilot,
        pcd=pcd,
        loop=loop,
        active_constraints=_active(pilot, pcd, loop, bounds, free_pcd, m_bound_active),
        feasible=bool(feasible),
        seed=seed,
        generations=int(de.nit),
        message=message,
        converged=bool(de.success)
        and ridge_gain <= CONVERGENCE_TOLERANCE
        and loop.crossover_rad_s is not None
        and abs(loop.crossover_rad_s / best_wc - 1.0) <= _AGREEMENT,
        flat=flat,
        global_converged=bool(de.success),
        ridge_gain=ridge_gain,
        crossover_at_lower_gain_rad_s=wc_lower,
    )


def optimise_pcd(
    vehicle: VehicleConfig,
    actuator: ActuatorConfig,
    *,
    k: float = 1.0,
    seed: int = 0,
    bounds: OptimiseBounds = OptimiseBounds(),
) -> OptimiseResult:
    """Eq. (5) with the PCD's ``T1, T2`` free, for a vehicle and actuator (an identified one).

    The pilot ``Kp, TL, TI, tau_p`` and the PCD's ``T1, T2`` that maximise the crossover of the
    quasi-linear loop under the resonance band (:func:`optimise_pilot` with ``free_pcd``). The
    actuator's rate limit does not enter: the loop is the quasi-linear one (linear actuator, the
    PCD as its describing function); it is kept in the actuator for a replay of the answer.

    Parameters
    ----------
    vehicle
        Stick to pitch rate, with its delay.
    actuator
        The actuator (its time constant is in the loop). [s]
    k
        The PCD's amplitude-channel gain, held fixed. [-]
    seed
        Seed of the global search (the answer is deterministic for a seed).
    bounds
        The search box and the resonance band.

    Returns
    -------
    OptimiseResult
        ``.pcd`` the optimised PCD, ``.pilot`` the pilot it was optimised with; see its
        ``converged`` and ``flat`` for how far the answer can be trusted.

    Raises
    ------
    AnalysisError
        Where no pilot and PCD within the bounds meet the constraints.
    """
    if not k > 0.0:
        raise ValueError(f"the PCD's gain k must be positive, got {k}")
    config = ModelConfig(
        vehicle=vehicle,
        actuator=actuator,
        pilot=PilotConfig(kp=1.0, tl_s=0.5, ti_s=0.5, tau_s=0.2),  # not used by the search
        pcd=PCDConfig(t1_s=1.0, t2_s=1.0, k=k),  # only its k is used
    )
    return optimise_pilot(config, free_pcd=True, seed=seed, bounds=bounds)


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
    m_bound_active: bool = False,
) -> tuple[str, ...]:
    """The constraints met with equality; ``M <= M_max`` wherever ``Kp`` was set by it."""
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
    if m_bound_active or abs(loop.resonance_peak - m_hi) <= 2e-3:
        out.append(f"M <= {m_hi:g}")
    if abs(loop.resonance_peak - m_lo) <= 2e-3:
        out.append(f"M >= {m_lo:g}")
    return tuple(out)
