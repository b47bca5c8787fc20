"""The PIO-prediction criteria of one vehicle model together: Neal-Smith, Smith-Geddes and CAP.

The bandwidth criterion with Gibson's phase rate (:mod:`.bandwidth`) is the fourth; it is computed
on its own because the report and ``hq`` already show it separately.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..config import ActuatorConfig, VehicleConfig
from ..freq.loop import FrequencyFunction, integrator_count, vehicle_attitude_function
from .bandwidth import low_frequency_sign
from .cap import CapResult, cap_criterion
from .levels import LevelsTable
from .neal_smith import NealSmithResult, neal_smith_criterion
from .pio_levels import CapCategory
from .short_period import ShortPeriod, short_period
from .smith_geddes import SmithGeddesResult, smith_geddes_criterion

__all__ = ["PioCriteria", "response_pio_criteria", "vehicle_pio_criteria"]


@dataclass(frozen=True)
class PioCriteria:
    """Neal-Smith, Smith-Geddes and CAP of one vehicle (see each result's type)."""

    neal_smith: NealSmithResult
    smith_geddes: SmithGeddesResult
    cap: CapResult

    def to_dict(self) -> dict[str, object]:
        """The three criteria's JSON objects under their names."""
        return {
            "neal_smith": self.neal_smith.to_dict(),
            "smith_geddes": self.smith_geddes.to_dict(),
            "cap": self.cap.to_dict(),
        }


def response_pio_criteria(
    theta: FrequencyFunction,
    *,
    integrators: int,
    period: ShortPeriod | str,
    airspeed_m_s: float | None,
    vehicle: VehicleConfig,
    category: CapCategory = "A",
    levels_table: LevelsTable | None = None,
    no_airspeed_reason: str | None = None,
) -> PioCriteria:
    """The criteria of a stick-to-pitch-attitude response ``theta`` (low-frequency gain positive).

    ``period`` is the vehicle's short-period form (or why it has none), ``vehicle`` its rate model
    (for CAP) and ``integrators`` the poles of ``theta`` at the origin. ``no_airspeed_reason``
    replaces the reason CAP and the phase parameter give without an airspeed.
    """
    if isinstance(period, str):
        nz_fn, nz_reason = None, f"no normal acceleration: {period}"
    elif airspeed_m_s is None:
        nz_fn, nz_reason = (
            None,
            no_airspeed_reason
            or "no normal acceleration: no airspeed is given ([vehicle] airspeed_m_s)",
        )
    else:
        sp, v = period, airspeed_m_s

        def nz(w: NDArray[np.float64]) -> NDArray[np.complex128]:
            return np.asarray(theta(w) * sp.nz_per_theta(w, v), dtype=complex)

        nz_fn, nz_reason = nz, ""
    return PioCriteria(
        neal_smith=neal_smith_criterion(theta, integrators=integrators, levels_table=levels_table),
        smith_geddes=smith_geddes_criterion(
            theta, nz_fn=nz_fn, nz_reason=nz_reason, levels_table=levels_table
        ),
        cap=cap_criterion(
            vehicle,
            airspeed_m_s,
            category=category,
            levels_table=levels_table,
            no_airspeed_reason=no_airspeed_reason,
        ),
    )


def vehicle_pio_criteria(
    vehicle: VehicleConfig,
    actuator: ActuatorConfig | None,
    *,
    category: CapCategory = "A",
    levels_table: LevelsTable | None = None,
) -> PioCriteria:
    """The criteria of a stick-to-pitch-rate vehicle (its delay and the linear actuator included).

    A vehicle answering a positive stick with a negative pitch rate is judged as its mirror image.
    """
    raw = vehicle_attitude_function(vehicle, actuator)
    sign = low_frequency_sign(vehicle.num, vehicle.den)

    def theta(w: NDArray[np.float64]) -> NDArray[np.complex128]:
        return np.asarray(sign * raw(w), dtype=complex)

    return response_pio_criteria(
        theta,
        integrators=integrator_count(vehicle),
        period=short_period(vehicle),
        airspeed_m_s=vehicle.airspeed_m_s,
        vehicle=vehicle,
        category=category,
        levels_table=levels_table,
    )
