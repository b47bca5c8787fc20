"""The PIO-prediction criteria of an identified vehicle, with what the fit lets them say.

Neal-Smith, Smith-Geddes and CAP (:mod:`.prediction`) judge the stick-to-attitude response of the
vehicle fitted from the log (:class:`~pio_inspect.identify.vehicle.VehicleModelFit`). The figures
are exact for that model; whether they say anything about the aircraft depends on the fit: on a
fit the tool calls indicative (:attr:`VehicleModelFit.indicative`, VAF under 60 %) they are no
prediction, and :class:`IdentifiedCriteria` says so. ``analyse --json``'s ``pio_criteria`` and the
report's criteria card are this one result.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from ..freq.loop import integrator_count
from ..identify.vehicle import VehicleModelFit
from ..loop.vehicle import Vehicle
from .bandwidth import low_frequency_sign
from .prediction import PioCriteria, response_pio_criteria
from .short_period import short_period

__all__ = ["NO_LOG_AIRSPEED", "IdentifiedCriteria", "identified_criteria", "vehicle_criteria"]

#: What CAP and the Smith-Geddes phase parameter say for an identified vehicle without airspeed.
NO_LOG_AIRSPEED = "not judged: no airspeed in the log"


@dataclass(frozen=True)
class IdentifiedCriteria:
    """The criteria of an identified vehicle and how far its fit carries them.

    Attributes
    ----------
    criteria
        Neal-Smith, Smith-Geddes and CAP of the fitted model.
    indicative
        True where the fit is indicative only (:attr:`VehicleModelFit.indicative`): the figures
        describe the model, not the aircraft, and predict nothing.
    caveat
        Why, in one sentence ("" where the fit carries them).
    """

    criteria: PioCriteria
    indicative: bool
    caveat: str = ""

    def to_dict(self) -> dict[str, object]:
        """``analyse --json``'s ``pio_criteria``: the three criteria, ``indicative``, ``caveat``."""
        return {**self.criteria.to_dict(), "indicative": self.indicative, "caveat": self.caveat}

    @property
    def prone(self) -> bool:
        """True where the model is PIO-prone by these criteria (Smith-Geddes predicts an
        attitude PIO, or Neal-Smith gives Level 3); on an indicative fit, of the model only."""
        return bool(self.criteria.smith_geddes.attitude_pio or self.criteria.neal_smith.level == 3)

    def rows(self) -> tuple[tuple[str, str], ...]:
        """``(criterion, what it says)`` for Neal-Smith, Smith-Geddes and CAP, as the text and the
        report show them (degrees at this edge); on an indicative fit a prediction reads "would be
        predicted"."""
        ns, sg, cap = self.criteria.neal_smith, self.criteria.smith_geddes, self.criteria.cap
        would = "would be " if self.indicative else ""

        def level(v: int | None) -> str:
            return "not judged" if v is None else f"Level {v}"

        if ns.applicable and ns.compensation_deg is not None and ns.resonance_peak_db is not None:
            ns_text = (
                f"pilot compensation {ns.compensation_deg:+.0f}°, resonance peak "
                f"{ns.resonance_peak_db:.1f} dB at {ns.bandwidth_rad_s:g} rad/s bandwidth: "
                f"{level(ns.level)}"
            )
        else:
            ns_text = ns.reason
        sg_text = (
            f"phase {sg.phase_deg:.0f}° at {sg.criterion_frequency_rad_s:.2f} rad/s: "
            + ("" if sg.attitude_pio else "no ")
            + f"attitude PIO {would}predicted, {level(sg.level)}; phase parameter "
            + (
                f"{sg.phase_parameter_deg:.0f}°"
                if sg.phase_parameter_deg is not None
                else sg.phase_parameter_reason
            )
        )
        cap_text = (
            f"CAP {cap.cap:.2f} at {cap.airspeed_m_s or math.nan:.0f} m/s: {level(cap.level)}"
            if cap.applicable and cap.cap is not None
            else cap.reason
        )
        return (("Neal-Smith", ns_text), ("Smith-Geddes", sg_text), ("CAP", cap_text))


def vehicle_criteria(
    vehicle: Vehicle, actuator_time_constant_s: float | None = None, airspeed_m_s: float | None = None
) -> PioCriteria:
    """Neal-Smith, Smith-Geddes and CAP of a rate model ``vehicle`` (with its fitted actuator).

    The judged response is the stick-to-attitude one (:meth:`Vehicle.attitude_response`, the
    bandwidth chart's), its sign made positive at low frequency. ``airspeed_m_s`` is the log's
    [m/s]: CAP and the Smith-Geddes phase parameter need it for the normal acceleration, and
    without it say :data:`NO_LOG_AIRSPEED`.
    """
    rate = replace(vehicle, airspeed_m_s=None)
    sign = low_frequency_sign(rate.num, rate.den)

    def theta(w: npt.NDArray[np.float64]) -> npt.NDArray[np.complex128]:
        om = np.asarray(w, dtype=float)
        return np.asarray(sign * vehicle.attitude_response(om, actuator_time_constant_s))

    return response_pio_criteria(
        theta,
        integrators=integrator_count(rate),
        period=short_period(rate),
        airspeed_m_s=airspeed_m_s,
        vehicle=rate,
        no_airspeed_reason=NO_LOG_AIRSPEED,
    )


def identified_criteria(fit: VehicleModelFit, airspeed_m_s: float | None = None) -> IdentifiedCriteria:
    """The criteria of the vehicle fitted from a log, with the fit's caveat where it is indicative.

    Parameters
    ----------
    fit
        The vehicle fit (its actuator, where fitted, joins it).
    airspeed_m_s
        The log's airspeed (:func:`pio_inspect.analysis.log_airspeed`), None without one. [m/s]
    """
    criteria = vehicle_criteria(fit.vehicle, fit.actuator_time_constant_s, airspeed_m_s)
    if not fit.indicative:
        return IdentifiedCriteria(criteria, False)
    zeros = fit.right_half_plane_zeros
    rhp = (
        f", and its numerator has a zero in the right half plane (at +{zeros[0]:.2g} rad/s: a "
        "non-minimum-phase model, whose zero alone adds up to 180 deg of phase lag)"
        if zeros
        else ""
    )
    caveat = (
        f"computed on a vehicle fit that explains only {100 * fit.vaf:.0f}% of the rate's variance "
        f"(the tool calls it indicative){rhp}: these figures describe that model, not the "
        "aircraft, and predict nothing here"
    )
    return IdentifiedCriteria(criteria, True, caveat)
