"""A stick-gain reduction ``y = g x``: the cheapest fix a test pilot tries first.

:func:`gain_for_resonance_bound` finds the largest ``g <= 1`` that brings the loop's resonance peak
``M = max |L/(1+L)|`` (the quasi-linear loop of :mod:`pio_inspect.freq.loop`) to the bound of the
paper's eq. (5), ``M <= 1.25``, with the closed loop stable.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, MutableSequence, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .compensator import StepFunction, check_positive
from .registry import LoopSetting, NotApplicableError, corrector, from_dataclass

if TYPE_CHECKING:
    from ..config import ModelConfig

__all__ = ["CommandGain", "gain_for_resonance_bound", "gain_step"]

#: The resonance bound of eq. (5). [-]
RESONANCE_BOUND = 1.25


def gain_step(c: Sequence[float], s: MutableSequence[float], x: float, x_prev: float, k: int) -> float:
    """The command gain's step: ``y = c[0] x``."""
    return c[0] * x


@dataclass(frozen=True)
class CommandGain:
    """``y = g x`` in the command path.

    Attributes
    ----------
    gain
        ``g``. [-]
    resonance_peak
        The loop's M with this gain, where it was computed (None otherwise). [-]

    Raises
    ------
    CompensatorError
        For a gain that is not finite and above zero.
    """

    gain: float
    resonance_peak: float | None = None

    def __post_init__(self) -> None:
        check_positive("command_gain", "gain", self.gain)

    @property
    def name(self) -> str:
        return "command_gain"

    @property
    def label(self) -> str:
        return f"stick gain x{self.gain:.3g}"

    @property
    def kernel_step(self) -> StepFunction:
        return gain_step

    def params(self) -> dict[str, float | None]:
        return {"gain": self.gain, "resonance_peak": self.resonance_peak}

    def kernel_params(self, dt_s: float) -> tuple[float, ...]:
        return (self.gain,)

    def describing_function(
        self, omega_rad_s: ArrayLike, amplitude_rad: ArrayLike | None = None
    ) -> NDArray[np.complex128]:
        w = np.asarray(omega_rad_s, dtype=float)
        if amplitude_rad is not None:
            w = np.broadcast_arrays(w, np.asarray(amplitude_rad, dtype=float))[0]
        return np.full(w.shape, complex(self.gain))


def gain_for_resonance_bound(config: ModelConfig, bound: float = RESONANCE_BOUND) -> CommandGain:
    """The largest stick gain ``g <= 1`` with the loop stable and ``M <= bound``.

    The loop is ``config``'s without its PCD (linear actuator). The open loop scales with the
    gain, ``L_g = g L``, so ``L`` is evaluated once on a dense grid (delays exact) and the
    stability (Nyquist: the winding of ``1 + g L``) and the peak ``max |g L / (1 + g L)|`` of
    each candidate come from it; bisection on ``log g`` down to ``1e-3``; the answer's ``M`` is
    then evaluated exactly (:func:`pio_inspect.freq.loop.analyse_loop`). ``g = 1`` where the loop
    already meets the bound.

    Raises
    ------
    ValueError
        Where no gain down to ``1e-3`` meets the bound.
    """
    from ..freq.loop import analyse_loop, integrator_count, open_loop_function

    w = np.logspace(-4.0, 3.0, 20000)
    loop = open_loop_function(config, use_pcd=False)(w)
    den = np.trim_zeros(np.asarray(config.vehicle.den, dtype=float), "b")
    rhp = int(np.sum(np.roots(den).real > 1e-12)) if den.size > 1 else 0
    k = integrator_count(config.vehicle)

    def meets(g: float) -> bool:
        f = 1.0 + g * loop
        winding = 2.0 * float(np.sum(np.angle(f[1:] / f[:-1]))) - k * math.pi
        unstable = rhp - round(winding / (2.0 * math.pi))
        return unstable == 0 and float(np.max(np.abs(g * loop / f))) <= bound

    def exact(g: float) -> float:
        pilot = dataclasses.replace(config.pilot, kp=config.pilot.kp * g)
        return analyse_loop(config, use_pcd=False, pilot=pilot).resonance_peak

    if meets(1.0):
        return CommandGain(1.0, exact(1.0))
    lo, hi = math.log(1e-3), 0.0
    if not meets(math.exp(lo)):
        raise ValueError(f"no stick gain down to 1e-3 brings the loop's resonance peak to {bound:g}")
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if meets(math.exp(mid)):
            lo = mid
        else:
            hi = mid
    g = math.exp(lo)
    return CommandGain(g, exact(g))


def _build(params: Mapping[str, float], setting: LoopSetting) -> CommandGain:
    return from_dataclass(CommandGain, "command_gain", params)


@corrector(
    "command_gain",
    summary="the stick gain that brings the loop to M = 1.25",
    build=_build,
    order=40,
    default=True,
)
def _setup(setting: LoopSetting) -> tuple[CommandGain, str]:
    try:
        g = gain_for_resonance_bound(setting.require_config("command_gain"))
    except ValueError as exc:
        raise NotApplicableError(str(exc)) from exc
    why = (
        "the loop already meets M <= 1.25: no reduction"
        if g.gain == 1.0
        else f"brings the loop's resonance peak to M = {g.resonance_peak:.3g} (bound 1.25)"
    )
    return g, why
