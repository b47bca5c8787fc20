"""The paper's pseudo-linear corrector (Zaitceva 2021): ``y = k |x| sign(W x)``, ``W = (T1 s+1)/(T2 s+1)``.

The first compensator of :mod:`pio_inspect.loop`; its step is :func:`pcd_step` (the amplitude
channel ``|x|``, the phase channel ``sign(W x)`` with ``W`` discretised by first-order hold), its
describing function :func:`pio_inspect.freq.describing.pcd_df` (amplitude independent).

It registers two correctors: ``pcd`` (the paper's, T1 = 0.8 s, T2 = 0.35 s, k = 1, or the user's
``--pcd``) and ``pcd_optimised`` (eq. (5) with T1, T2 free for the loop, :func:`optimised_pcd`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, MutableSequence, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .compensator import StepFunction, check_positive
from .registry import LoopSetting, NotApplicableError, corrector, from_dataclass

if TYPE_CHECKING:
    from ..config import ModelConfig

__all__ = ["PAPER_PCD", "PCD", "optimised_pcd", "pcd_step"]


def pcd_step(c: Sequence[float], s: MutableSequence[float], x: float, x_prev: float, k: int) -> float:
    """The PCD's step: ``c = (k, W.r, W.phi, W.g0, W.g1)``, ``s[0]`` W's low-pass state.

    ``W x = r x + (1 - r) s`` with ``s`` the first-order-hold low pass of ``x``
    (:func:`pio_inspect.loop.discrete.lead_lag`); the output is ``k |x|`` with the sign of ``W x``
    (0 where ``W x`` is 0).
    """
    if k > 0:
        s[0] = c[2] * s[0] + c[3] * x_prev + c[4] * x
    wx = c[1] * x + (1.0 - c[1]) * s[0]
    if wx > 0.0:
        return c[0] * abs(x)
    if wx < 0.0:
        return -c[0] * abs(x)
    return 0.0


@dataclass(frozen=True)
class PCD:
    """Pseudo-linear corrector ``y = k |x| sign(W x)``, ``W = (T1 s + 1)/(T2 s + 1)``.

    Attributes
    ----------
    t1_s, t2_s
        Lead and lag time constants of W. [s]
    k
        Gain of the amplitude channel. [-]

    Raises
    ------
    CompensatorError
        For a time constant or gain that is not finite and above zero (it names the parameter).
    """

    t1_s: float
    t2_s: float
    k: float = 1.0

    def __post_init__(self) -> None:
        check_positive("pcd", "t1_s", self.t1_s)
        check_positive("pcd", "t2_s", self.t2_s)
        check_positive("pcd", "k", self.k)

    @property
    def name(self) -> str:
        return "pcd"

    @property
    def label(self) -> str:
        return f"PCD T1 {self.t1_s:.3g} s, T2 {self.t2_s:.3g} s, k {self.k:g}"

    @property
    def kernel_step(self) -> StepFunction:
        return pcd_step

    def params(self) -> dict[str, float | None]:
        return {"t1_s": self.t1_s, "t2_s": self.t2_s, "k": self.k}

    def kernel_params(self, dt_s: float) -> tuple[float, ...]:
        """``(k, W.r, W.phi, W.g0, W.g1)``: the gain and W's first-order-hold coefficients."""
        from .discrete import lead_lag

        w = lead_lag(self.t1_s, self.t2_s, dt_s)
        return (self.k, w.r, w.phi, w.g0, w.g1)

    def describing_function(
        self, omega_rad_s: ArrayLike, amplitude_rad: ArrayLike | None = None
    ) -> NDArray[np.complex128]:
        from ..freq.describing import pcd_df

        n = pcd_df(omega_rad_s, self.t1_s, self.t2_s, self.k)
        if amplitude_rad is not None:
            n = np.broadcast_arrays(n, np.asarray(amplitude_rad, dtype=float))[0]
        return np.asarray(n, dtype=complex)


#: The paper's corrector (Zaitceva 2021).
PAPER_PCD = PCD(t1_s=0.8, t2_s=0.35, k=1.0)

#: The optimiser's budget for ``pcd_optimised`` (seconds on a laptop; the search's answer on the
#: paper's loop and the sample's is the same as with the default budget).
_OPT_MAXITER, _OPT_POPSIZE, _OPT_GRID, _OPT_STARTS = 25, 8, 150, 1


def optimised_pcd(config: ModelConfig) -> PCD | None:
    """The PCD of eq. (5) with T1, T2 free (and the pilot) for the configuration's vehicle and
    actuator, or None where the optimiser finds no feasible loop.

    The pilot the optimiser finds is not kept: the replay keeps the identified pilot, with the
    optimised PCD in front of the vehicle.
    """
    from ..errors import AnalysisError
    from ..optimise import optimise_pilot

    try:
        result = optimise_pilot(
            dataclasses.replace(config, pcd=config.pcd or PAPER_PCD),
            free_pcd=True,
            maxiter=_OPT_MAXITER,
            popsize=_OPT_POPSIZE,
            grid_points=_OPT_GRID,
            polish_starts=_OPT_STARTS,
        )
    except (AnalysisError, ValueError):
        return None
    return result.pcd


def _build(params: Mapping[str, float], setting: LoopSetting) -> PCD:
    return from_dataclass(PCD, "pcd", params)


@corrector(
    "pcd",
    summary="the paper's PCD (T1 0.8 s, T2 0.35 s, k 1), or --pcd",
    build=_build,
    order=10,
    default=True,
)
def _setup_pcd(setting: LoopSetting) -> tuple[PCD, str]:
    if setting.pcd is not None:
        return setting.pcd, setting.pcd_note or "given (--pcd)"
    return PAPER_PCD, setting.pcd_note or "the paper's"


@corrector(
    "pcd_optimised",
    summary="the PCD of eq. (5) with T1, T2 free for this vehicle and actuator",
    build=_build,
    order=20,
    default=True,
)
def _setup_optimised(setting: LoopSetting) -> tuple[PCD, str]:
    config = setting.require_config("pcd_optimised")
    opt = setting.optimised if setting.optimised_searched else optimised_pcd(config)
    if opt is None:
        raise NotApplicableError("eq. (5) has no feasible loop for this vehicle")
    return opt, "T1, T2 from eq. (5) for this vehicle and actuator" + at_search_bounds(opt)


def at_search_bounds(pcd: PCD) -> str:
    """``"; T1 and T2 at the search's bounds ..."`` where the optimised PCD's time constants sit at
    the optimiser's bounds (:class:`pio_inspect.optimise.OptimiseBounds`: the optimum may lie
    beyond them, so the corrector is the search's edge, not shown to be the best); "" inside."""
    from ..optimise import OptimiseBounds

    bounds = OptimiseBounds()
    at = [
        name
        for name, value, edges in (("T1", pcd.t1_s, bounds.t1_s), ("T2", pcd.t2_s, bounds.t2_s))
        if any(abs(value - edge) <= 1e-3 * max(abs(edge), 1e-2) for edge in edges)
    ]
    if not at:
        return ""
    return (
        f"; {' and '.join(at)} at the search's bounds ({bounds.t1_s[0]:g}-{bounds.t1_s[1]:g} s): "
        "the best may lie beyond"
    )
