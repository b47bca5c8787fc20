"""The identified pilot and vehicle in one loop: open-loop crossover frequency and phase margin.

The open loop of attitude tracking is ``L(jw) = Wp(jw) G(jw) / (jw)``: the pilot, the vehicle from
stick to pitch rate (delay included) and the integration to attitude. The crossover is the lowest
frequency where ``|L|`` falls through 1; the phase margin is ``180 deg + arg L`` there, with the
phase unwrapped continuously from low frequency. Delays are kept exact (no Pade approximation).
"""

from __future__ import annotations

import numpy as np

from ..loop.vehicle import Vehicle
from .pilot import PilotModelFit, PilotParams
from .vehicle import VehicleModelFit

__all__ = ["MARGIN_SPREAD_DEG", "fit_margins", "loop_margins", "open_loop"]

#: The phase margin is not stated where the fit's alternatives (its other assumed references) move
#: it by more than this: the phase tolerance of a ``medium`` confidence response. [deg]
MARGIN_SPREAD_DEG = 10.0


def open_loop(
    pilot: PilotParams, vehicle: Vehicle | VehicleModelFit, omega_rad_s: np.ndarray
) -> np.ndarray:
    """``Wp G / (j w)`` at ``omega_rad_s`` (the vehicle a :class:`Vehicle` or a fit of one). [complex, -]"""
    w = np.asarray(omega_rad_s, dtype=float)
    v = vehicle.vehicle if isinstance(vehicle, VehicleModelFit) else vehicle
    return np.asarray(pilot.response(w) * v.response(w) / (1j * w))


def loop_margins(
    pilot: PilotParams,
    vehicle: Vehicle | VehicleModelFit,
    *,
    band_rad_s: tuple[float, float] = (0.01, 100.0),
) -> tuple[float | None, float | None]:
    """Crossover frequency [rad/s] and phase margin [deg], or (None, None) without a crossover in
    the band (:func:`pio_inspect.loop.margins.crossover_and_margin` on 4000 points)."""
    from ..loop.margins import crossover_and_margin

    def fn(w: np.ndarray) -> np.ndarray:
        return open_loop(pilot, vehicle, w)

    return crossover_and_margin(fn, np.geomspace(*band_rad_s, 4000))


def fit_margins(
    fit: PilotModelFit, vehicle: Vehicle | VehicleModelFit
) -> tuple[float | None, float | None, str | None]:
    """The margins of ``fit``'s loop, declined where its alternatives disagree.

    Returns crossover [rad/s], phase margin [deg] and None, or (None, None, why) where a fit with
    ``alternatives`` (:attr:`PilotModelFit.alternatives`) gives phase margins more than
    :data:`MARGIN_SPREAD_DEG` apart, or a crossover in one and not another.
    """
    wc, pm = loop_margins(fit.params, vehicle)
    if not fit.alternatives:
        return wc, pm, None
    each = [(wc, pm), *(loop_margins(p, vehicle) for p in fit.alternatives)]
    pms = [m for _, m in each if m is not None]
    wcs = [w for w, _ in each if w is not None]
    if len(pms) == len(each) and max(pms) - min(pms) <= MARGIN_SPREAD_DEG:
        return wc, pm, None
    found = (
        f"crossover {min(wcs):.2f}-{max(wcs):.2f} rad/s, phase margin {min(pms):.0f}-{max(pms):.0f} deg"
        if len(pms) == len(each)
        else "a crossover in some and none in others"
    )
    return (
        None,
        None,
        f"crossover and phase margin not stated: the fits about the assumed references give {found}.",
    )
