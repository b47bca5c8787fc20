"""A fifth corrector, defined here and nowhere else: a first-order lag prefilter ``1/(T s + 1)``.

It exists to prove the corrector seam: this one module (its dataclass, its step, its registration)
is all it takes for ``analyse --compensators lag_prefilter`` and ``whatif --compensator
lag_prefilter`` to replay it (tests/test_fifth_corrector.py). It is not a good corrector: a lag
in the command path adds phase lag.
"""

from __future__ import annotations

from collections.abc import Mapping, MutableSequence, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pio_inspect.loop.compensator import StepFunction, check_positive
from pio_inspect.loop.discrete import low_pass
from pio_inspect.loop.registry import LoopSetting, corrector, from_dataclass

NAME = "lag_prefilter"


def lag_step(c: Sequence[float], s: MutableSequence[float], x: float, x_prev: float, k: int) -> float:
    """``y = s``, the first-order-hold low pass of ``x``: ``c = (phi, g0, g1)``, from rest."""
    if k > 0:
        s[0] = c[0] * s[0] + c[1] * x_prev + c[2] * x
    return s[0]


@dataclass(frozen=True)
class LagPrefilter:
    """``1/(T s + 1)`` in the command path. ``time_constant_s``: T. [s]"""

    time_constant_s: float = 0.1

    def __post_init__(self) -> None:
        check_positive(NAME, "time_constant_s", self.time_constant_s)

    @property
    def name(self) -> str:
        return NAME

    @property
    def label(self) -> str:
        return f"lag prefilter T {self.time_constant_s:.3g} s"

    @property
    def kernel_step(self) -> StepFunction:
        return lag_step

    def params(self) -> dict[str, float | None]:
        return {"time_constant_s": self.time_constant_s}

    def kernel_params(self, dt_s: float) -> tuple[float, ...]:
        return low_pass(self.time_constant_s, dt_s)

    def describing_function(
        self, omega_rad_s: ArrayLike, amplitude_rad: ArrayLike | None = None
    ) -> NDArray[np.complex128]:
        w = np.asarray(omega_rad_s, dtype=float)
        return np.asarray(1.0 / (1j * w * self.time_constant_s + 1.0), dtype=complex)


def _build(params: Mapping[str, float], setting: LoopSetting) -> LagPrefilter:
    return from_dataclass(LagPrefilter, NAME, params)


@corrector(NAME, summary="a first-order lag prefilter (a test's corrector)", build=_build, order=50)
def _setup(setting: LoopSetting) -> tuple[LagPrefilter, str]:
    return LagPrefilter(0.1), "a 0.1 s lag ahead of the actuator"
