"""Level boundaries of the PIO-prediction criteria (Neal-Smith, Smith-Geddes, CAP).

They are tables of the same levels file as the bandwidth and transient boundaries
(``pio_inspect/data/hq_levels_v1.toml``), each with its ``source`` and a ``verified`` flag. The
packaged values come from a secondary source whose own author marks them unchecked, so they ship as
``verified = false`` and every result repeats that. A user's file (``hq --levels``) may hold any of
these tables; a table it lacks is taken from the packaged file, and the result names which file
each boundary came from.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ..errors import ConfigError
from ._toml import number, provenance, table

__all__ = [
    "CapCategory",
    "CapLevels",
    "NealSmithLevels",
    "SmithGeddesLevels",
    "parse_cap",
    "parse_neal_smith",
    "parse_smith_geddes",
]

CapCategory = Literal["A", "B", "C"]


@dataclass(frozen=True)
class Provenance:
    """Where a table of boundaries comes from.

    Attributes
    ----------
    verified
        Whether the values were checked against the published figure.
    source, note
        The source and its caveats.
    file
        The levels file read ("" for the packaged default).
    """

    verified: bool
    source: str
    note: str
    file: str = ""

    def to_dict(self) -> dict[str, object]:
        """The ``level_boundaries`` object of the JSON documents."""
        return {
            "verified": self.verified,
            "source": self.source,
            "note": self.note,
            "file": self.file or None,
        }


def _line(value: Any, key: str, path: str) -> tuple[tuple[float, float], ...]:
    if not isinstance(value, list) or len(value) < 2:
        raise ConfigError(path, key, "must be a list of at least 2 [x, y] vertices.")
    pts: list[tuple[float, float]] = []
    for i, v in enumerate(value):
        if not isinstance(v, list) or len(v) != 2:
            raise ConfigError(path, f"{key}[{i}]", f"must be a pair [x, y], got {v!r}.")
        pts.append((number(v[0], f"{key}[{i}]", path), number(v[1], f"{key}[{i}]", path)))
    if any(b[0] <= a[0] for a, b in itertools.pairwise(pts)):
        raise ConfigError(path, key, "its x values (compensation, deg) must increase strictly.")
    return tuple(pts)


@dataclass(frozen=True)
class NealSmithLevels:
    """Neal-Smith boundaries: resonance-peak limits against pilot compensation, and the task.

    Attributes
    ----------
    level1_upper, level2_upper
        ``(compensation [deg], resonance peak [dB])`` vertices of each Level's upper limit.
    bandwidth_rad_s
        The closed-loop bandwidth frequency the pilot is assumed to achieve. [rad/s]
    pilot_delay_s
        The pilot's delay in the criterion's pilot model. [s]
    droop_db
        The lowest closed-loop gain allowed below the bandwidth frequency. [dB]
    provenance
        Source, verified flag, file.
    """

    level1_upper: tuple[tuple[float, float], ...]
    level2_upper: tuple[tuple[float, float], ...]
    bandwidth_rad_s: float
    pilot_delay_s: float
    droop_db: float
    provenance: Provenance

    def compensation_range_deg(self) -> tuple[float, float]:
        """The compensation angles both lines cover. [deg]"""
        lo = max(self.level1_upper[0][0], self.level2_upper[0][0])
        hi = min(self.level1_upper[-1][0], self.level2_upper[-1][0])
        return lo, hi

    def level(self, compensation_deg: float, peak_db: float) -> int | None:
        """Level 1, 2 or 3 of a point; None outside the lines' compensation range."""
        lo, hi = self.compensation_range_deg()
        if not lo <= compensation_deg <= hi:
            return None
        for n, line in ((1, self.level1_upper), (2, self.level2_upper)):
            xs, ys = zip(*line, strict=True)
            if peak_db <= float(np.interp(compensation_deg, xs, ys)):
                return n
        return 3


@dataclass(frozen=True)
class SmithGeddesLevels:
    """Smith-Geddes boundaries and the criterion frequency's rule.

    Attributes
    ----------
    level1_phase_min_deg, level2_phase_min_deg
        The lowest phase of pitch attitude to stick at the criterion frequency for each Level,
        ``(below the break, at or above it)`` of the phase parameter. [deg]
    level1_break_deg, level2_break_deg
        The phase parameter where each Level's limit changes. [deg]
    frequency_offset_rad_s, frequency_slope
        ``omega_c = offset + slope * S`` with ``S`` the gain slope [dB/octave]. [rad/s], [rad/s per dB/octave]
    slope_range_rad_s
        The frequencies over which ``S`` is fitted. [rad/s]
    pio_phase_deg
        An attitude PIO is predicted where the phase at ``omega_c`` is below this. [deg]
    provenance
        Source, verified flag, file.
    """

    level1_phase_min_deg: tuple[float, float]
    level1_break_deg: float
    level2_phase_min_deg: tuple[float, float]
    level2_break_deg: float
    frequency_offset_rad_s: float
    frequency_slope: float
    slope_range_rad_s: tuple[float, float]
    pio_phase_deg: float
    provenance: Provenance

    def level(self, phase_deg: float, phase_parameter_deg: float | None) -> int | None:
        """Level 1, 2 or 3; without the phase parameter, the Level both branches agree on (else None)."""

        def on(param: float) -> int:
            for n, mins, brk in (
                (1, self.level1_phase_min_deg, self.level1_break_deg),
                (2, self.level2_phase_min_deg, self.level2_break_deg),
            ):
                limit = mins[0] if param < brk else mins[1]
                if phase_deg >= limit:
                    return n
            return 3

        if phase_parameter_deg is not None:
            return on(phase_parameter_deg)
        low = on(min(self.level1_break_deg, self.level2_break_deg) - 1.0)
        high = on(max(self.level1_break_deg, self.level2_break_deg) + 1.0)
        return low if low == high else None


@dataclass(frozen=True)
class CapRegion:
    """One category's CAP rectangles.

    Attributes
    ----------
    level1, level2
        ``(damping_min, damping_max, cap_min, cap_max)``. [-], [1/(g s^2)]
    level3_damping_min
        Level 3's lowest damping ratio. [-]
    """

    level1: tuple[float, float, float, float]
    level2: tuple[float, float, float, float]
    level3_damping_min: float

    def level(self, damping: float, cap: float) -> int | None:
        """Level 1, 2 or 3; None below Level 3's damping."""
        for n, (z0, z1, c0, c1) in ((1, self.level1), (2, self.level2)):
            if z0 <= damping <= z1 and c0 <= cap <= c1:
                return n
        return 3 if damping >= self.level3_damping_min else None


@dataclass(frozen=True)
class CapLevels:
    """CAP boundaries of Categories A, B and C, with their provenance."""

    regions: Mapping[str, CapRegion]
    provenance: Provenance


def parse_neal_smith(data: Mapping[str, Any], path: str) -> NealSmithLevels:
    """Validate the ``[neal_smith]`` table of a levels document."""
    allowed = {
        "verified",
        "source",
        "note",
        "level1_upper",
        "level2_upper",
        "bandwidth_rad_s",
        "pilot_delay_s",
        "droop_db",
    }
    t = table(data, "neal_smith", allowed, path)
    verified, source, note = provenance(t, "neal_smith", path)
    l1 = _line(t.get("level1_upper"), "neal_smith.level1_upper", path)
    l2 = _line(t.get("level2_upper"), "neal_smith.level2_upper", path)
    values = {}
    for key in ("bandwidth_rad_s", "pilot_delay_s", "droop_db"):
        if key not in t:
            raise ConfigError(path, f"neal_smith.{key}", "missing; it is required.")
        values[key] = number(t[key], f"neal_smith.{key}", path)
    if values["bandwidth_rad_s"] <= 0.0:
        raise ConfigError(path, "neal_smith.bandwidth_rad_s", "must be positive.")
    if values["pilot_delay_s"] < 0.0:
        raise ConfigError(path, "neal_smith.pilot_delay_s", "cannot be negative.")
    if values["droop_db"] >= 0.0:
        raise ConfigError(path, "neal_smith.droop_db", "must be negative (a gain below 0 dB).")
    return NealSmithLevels(
        l1,
        l2,
        values["bandwidth_rad_s"],
        values["pilot_delay_s"],
        values["droop_db"],
        Provenance(verified, source, note, path),
    )


def _pair(value: Any, key: str, path: str) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise ConfigError(path, key, f"must be a pair of numbers, got {value!r}.")
    return number(value[0], f"{key}[0]", path), number(value[1], f"{key}[1]", path)


def parse_smith_geddes(data: Mapping[str, Any], path: str) -> SmithGeddesLevels:
    """Validate the ``[smith_geddes]`` table of a levels document."""
    scalars = (
        "level1_break_deg",
        "level2_break_deg",
        "frequency_offset_rad_s",
        "frequency_slope",
        "pio_phase_deg",
    )
    pairs = ("level1_phase_min_deg", "level2_phase_min_deg", "slope_range_rad_s")
    t = table(data, "smith_geddes", {"verified", "source", "note", *scalars, *pairs}, path)
    verified, source, note = provenance(t, "smith_geddes", path)
    for key in (*scalars, *pairs):
        if key not in t:
            raise ConfigError(path, f"smith_geddes.{key}", "missing; it is required.")
    s = {k: number(t[k], f"smith_geddes.{k}", path) for k in scalars}
    p = {k: _pair(t[k], f"smith_geddes.{k}", path) for k in pairs}
    lo, hi = p["slope_range_rad_s"]
    if not 0.0 < lo < hi:
        raise ConfigError(
            path, "smith_geddes.slope_range_rad_s", f"must be 0 < low < high, got {[lo, hi]}."
        )
    for b in (0, 1):
        if p["level2_phase_min_deg"][b] > p["level1_phase_min_deg"][b]:
            raise ConfigError(
                path,
                "smith_geddes.level2_phase_min_deg",
                "must not exceed Level 1's limits (Level 1 is nested in Level 2).",
            )
    return SmithGeddesLevels(
        level1_phase_min_deg=p["level1_phase_min_deg"],
        level1_break_deg=s["level1_break_deg"],
        level2_phase_min_deg=p["level2_phase_min_deg"],
        level2_break_deg=s["level2_break_deg"],
        frequency_offset_rad_s=s["frequency_offset_rad_s"],
        frequency_slope=s["frequency_slope"],
        slope_range_rad_s=(lo, hi),
        pio_phase_deg=s["pio_phase_deg"],
        provenance=Provenance(verified, source, note, path),
    )


def _rect(value: Any, key: str, path: str) -> tuple[float, float, float, float]:
    if not isinstance(value, list) or len(value) != 4:
        raise ConfigError(path, key, "must be [damping_min, damping_max, cap_min, cap_max].")
    z0, z1, c0, c1 = (number(v, f"{key}[{i}]", path) for i, v in enumerate(value))
    if not (0.0 <= z0 < z1 and 0.0 <= c0 < c1):
        raise ConfigError(path, key, f"must have 0 <= min < max for damping and CAP, got {value!r}.")
    return z0, z1, c0, c1


def parse_cap(data: Mapping[str, Any], path: str) -> CapLevels:
    """Validate the ``[cap]`` table of a levels document."""
    t = table(data, "cap", {"verified", "source", "note", "A", "B", "C"}, path)
    verified, source, note = provenance(t, "cap", path)
    regions: dict[str, CapRegion] = {}
    for cat in ("A", "B", "C"):
        r = table(t, f"cap.{cat}", {"level1", "level2", "level3_damping_min"}, path)
        l1 = _rect(r.get("level1"), f"cap.{cat}.level1", path)
        l2 = _rect(r.get("level2"), f"cap.{cat}.level2", path)
        if not (l2[0] <= l1[0] and l1[1] <= l2[1] and l2[2] <= l1[2] and l1[3] <= l2[3]):
            raise ConfigError(path, f"cap.{cat}.level1", "must lie inside Level 2's rectangle.")
        if "level3_damping_min" not in r:
            raise ConfigError(path, f"cap.{cat}.level3_damping_min", "missing; it is required.")
        z3 = number(r["level3_damping_min"], f"cap.{cat}.level3_damping_min", path)
        if not 0.0 <= z3 <= l2[0]:
            raise ConfigError(
                path,
                f"cap.{cat}.level3_damping_min",
                "must lie between 0 and Level 2's damping minimum.",
            )
        regions[cat] = CapRegion(l1, l2, z3)
    return CapLevels(regions, Provenance(verified, source, note, path))
