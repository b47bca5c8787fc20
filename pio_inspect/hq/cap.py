"""The control anticipation parameter (CAP) of a short-period vehicle.

``CAP = omega_sp^2 / (n/alpha)`` [1/(g s^2)], the initial pitch acceleration per steady load factor:
how much the nose's first response tells the pilot about the load factor that follows. With the
short-period parameters of :mod:`.short_period` and the true airspeed, ``n/alpha = V/(g T_theta2)``.
It is judged with the short-period damping ratio against rectangles per flight-phase category
(:mod:`.pio_levels`; the packaged ones are from a secondary source and unverified).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..config import VehicleConfig
from .levels import LevelsTable, cap_levels
from .pio_levels import CapCategory, CapLevels
from .short_period import ShortPeriod, short_period

__all__ = ["CapResult", "cap_criterion"]


@dataclass(frozen=True)
class CapResult:
    """The CAP criterion.

    Attributes
    ----------
    applicable, reason
        False, with the reason, without a short-period form or an airspeed.
    omega_sp_rad_s, damping, t_theta2_s
        Short-period parameters. [rad/s], [-], [s]
    airspeed_m_s
        The true airspeed used. [m/s]
    n_alpha_g_rad
        Load factor per angle of attack. [g/rad]
    cap
        ``omega_sp^2 / (n/alpha)``. [1/(g s^2)]
    category, level
        Flight-phase category and Level (None where not applicable or below Level 3's damping).
    boundaries
        The boundaries used, with their provenance.
    """

    applicable: bool
    reason: str
    omega_sp_rad_s: float | None
    damping: float | None
    t_theta2_s: float | None
    airspeed_m_s: float | None
    n_alpha_g_rad: float | None
    cap: float | None
    category: CapCategory
    level: int | None
    boundaries: CapLevels

    def to_dict(self) -> dict[str, object]:
        """The ``hq --json`` ``cap`` object."""
        return {
            "applicable": self.applicable,
            "reason": self.reason,
            "omega_sp_rad_s": self.omega_sp_rad_s,
            "damping": self.damping,
            "t_theta2_s": self.t_theta2_s,
            "airspeed_m_s": self.airspeed_m_s,
            "n_alpha_g_rad": self.n_alpha_g_rad,
            "cap": self.cap,
            "category": self.category,
            "level": self.level,
            "level_boundaries": self.boundaries.provenance.to_dict(),
        }


def cap_criterion(
    vehicle: VehicleConfig,
    airspeed_m_s: float | None,
    *,
    category: CapCategory = "A",
    levels_table: LevelsTable | None = None,
    no_airspeed_reason: str | None = None,
) -> CapResult:
    """The CAP criterion of a vehicle at ``airspeed_m_s`` [m/s] (None: not applicable).

    ``no_airspeed_reason`` replaces the reason given without an airspeed (for a vehicle identified
    from a log: ``"not judged: no airspeed in the log"``).
    """
    levels = cap_levels(levels_table)
    sp = short_period(vehicle)
    if isinstance(sp, str) or airspeed_m_s is None:
        why = (
            f"not applicable: {sp}"
            if isinstance(sp, str)
            else no_airspeed_reason
            or "not applicable: no airspeed is given ([vehicle] airspeed_m_s), so n/alpha is unknown"
        )
        partial = sp if isinstance(sp, ShortPeriod) else None
        return CapResult(
            False,
            why,
            partial.omega_rad_s if partial else None,
            partial.damping if partial else None,
            partial.t_theta2_s if partial else None,
            airspeed_m_s,
            None,
            None,
            category,
            None,
            levels,
        )
    n_alpha = sp.n_alpha_g_rad(airspeed_m_s)
    cap = sp.cap(airspeed_m_s)
    return CapResult(
        True,
        "",
        sp.omega_rad_s,
        sp.damping,
        sp.t_theta2_s,
        airspeed_m_s,
        n_alpha,
        cap,
        category,
        levels.regions[category].level(sp.damping, cap),
        levels,
    )
