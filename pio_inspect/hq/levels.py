"""Level boundaries of the handling-qualities criteria, read from ``pio_inspect/data/hq_levels_v1.toml``.

The file carries its source and a ``verified`` flag per criterion; every result that uses a
boundary repeats both, so an unverified boundary is never presented as published.

A user who holds the published figures can supply a digitisation of their own in the same schema
(:func:`load_levels`, ``pio-inspect hq --levels FILE.toml``); it is validated as strictly as a model
configuration (:class:`~pio_inspect.errors.ConfigError` names the file and the key).
"""

from __future__ import annotations

import itertools
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ..config import read_toml_file
from ..errors import ConfigError
from ._toml import number as _number
from ._toml import provenance as _provenance
from ._toml import table as _table
from .pio_levels import (
    CapLevels,
    NealSmithLevels,
    SmithGeddesLevels,
    parse_cap,
    parse_neal_smith,
    parse_smith_geddes,
)

__all__ = [
    "LEVELS_FILE",
    "BandwidthLevels",
    "Category",
    "LevelsTable",
    "TransientLevels",
    "bandwidth_levels",
    "cap_levels",
    "default_levels",
    "load_levels",
    "neal_smith_levels",
    "parse_levels",
    "point_in_polygon",
    "smith_geddes_levels",
    "transient_levels",
]

Category = Literal["A", "C"]

#: The data file's name inside ``pio_inspect/data``.
LEVELS_FILE = "hq_levels_v1.toml"


@dataclass(frozen=True)
class BandwidthLevels:
    """Regions of the bandwidth criterion for one flight-phase category.

    Attributes
    ----------
    category
        ``"A"`` or ``"C"``.
    level1, level2
        Polygon vertices ``(omega_BW [rad/s], tau_p [s])`` of the Level 1 and Level 2 regions.
    verified
        Whether the polygons were checked against the published figure.
    source, note
        Where they come from.
    file
        The levels file they were read from ("" for the packaged default).
    """

    category: Category
    level1: tuple[tuple[float, float], ...]
    level2: tuple[tuple[float, float], ...]
    verified: bool
    source: str
    note: str
    file: str = ""

    def level(self, w_bw_rad_s: float, tau_p_s: float) -> int:
        """The Level (1, 2 or 3) of a point."""
        if point_in_polygon(w_bw_rad_s, tau_p_s, self.level1):
            return 1
        if point_in_polygon(w_bw_rad_s, tau_p_s, self.level2):
            return 2
        return 3


@dataclass(frozen=True)
class TransientLevels:
    """Upper limits of the transient (pitch-rate step) criterion per Level.

    Attributes
    ----------
    max_div
        Largest ``d_omega2 / d_omega1`` of Levels 1, 2, 3. [-]
    max_tau0_s
        Largest effective delay of Levels 1, 2, 3. [s]
    verified, source, note, file
        As in :class:`BandwidthLevels`.
    """

    max_div: tuple[float, ...]
    max_tau0_s: tuple[float, ...]
    verified: bool
    source: str
    note: str
    file: str = ""

    def level(self, div: float, tau0_s: float) -> int | None:
        """The Level (1, 2 or 3) of a point; None beyond Level 3's limits."""
        for i, (d, t) in enumerate(zip(self.max_div, self.max_tau0_s, strict=True)):
            if div <= d and tau0_s <= t:
                return i + 1
        return None


def point_in_polygon(x: float, y: float, vertices: tuple[tuple[float, float], ...]) -> bool:
    """Whether ``(x, y)`` lies inside or on the boundary of a simple polygon (ray casting)."""
    v = np.asarray(vertices, dtype=float)
    inside = False
    n = len(v)
    for i in range(n):
        x1, y1 = v[i]
        x2, y2 = v[(i + 1) % n]
        # on an edge
        cross = (x2 - x1) * (y - y1) - (y2 - y1) * (x - x1)
        if (
            abs(cross) <= 1e-12 * max(1.0, abs(x2 - x1) + abs(y2 - y1))
            and min(x1, x2) - 1e-12 <= x <= max(x1, x2) + 1e-12
            and min(y1, y2) - 1e-12 <= y <= max(y1, y2) + 1e-12
        ):
            return True
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
    return inside


@dataclass(frozen=True)
class LevelsTable:
    """One levels file: the bandwidth regions of both categories and the transient limits.

    Attributes
    ----------
    bandwidth
        Category ``"A"`` and ``"C"`` regions.
    transient
        The transient criterion's limits.
    path
        The file read ("" for the packaged default, whose name is :data:`LEVELS_FILE`).
    neal_smith, smith_geddes, cap
        The PIO-prediction criteria's boundaries (:mod:`.pio_levels`); None where the file has no
        such table (the packaged one is then used).
    """

    bandwidth: Mapping[str, BandwidthLevels]
    transient: TransientLevels
    path: str
    neal_smith: NealSmithLevels | None = None
    smith_geddes: SmithGeddesLevels | None = None
    cap: CapLevels | None = None


_TOP_KEYS = {"version", "bandwidth", "transient", "neal_smith", "smith_geddes", "cap"}
_BANDWIDTH_KEYS = {"verified", "source", "note", "A", "C"}
_REGION_KEYS = {"level1", "level2"}
_TRANSIENT_KEYS = {"verified", "source", "note", "max_div", "max_tau0_s"}


def _parse_polygon(raw: Any, key: str, path: str) -> tuple[tuple[float, float], ...]:
    if not isinstance(raw, list) or len(raw) < 3:
        raise ConfigError(path, key, "must be a list of at least 3 [omega_BW rad/s, tau_p s] vertices.")
    vertices = []
    for i, vertex in enumerate(raw):
        if not isinstance(vertex, list) or len(vertex) != 2:
            raise ConfigError(path, f"{key}[{i}]", f"must be a pair [omega_BW, tau_p], got {vertex!r}.")
        w = _number(vertex[0], f"{key}[{i}]", path)
        tau = _number(vertex[1], f"{key}[{i}]", path)
        if w < 0.0 or tau < 0.0:
            raise ConfigError(path, f"{key}[{i}]", f"omega_BW and tau_p cannot be negative: {vertex!r}.")
        vertices.append((w, tau))
    v = np.asarray(vertices)
    area = 0.5 * abs(
        float(np.dot(v[:, 0], np.roll(v[:, 1], -1)) - np.dot(v[:, 1], np.roll(v[:, 0], -1)))
    )
    if area <= 0.0:
        raise ConfigError(path, key, "encloses no area (collinear or repeated vertices).")
    return tuple(vertices)


def _parse_limits(raw: Any, key: str, path: str) -> tuple[float, ...]:
    if not isinstance(raw, list) or len(raw) != 3:
        raise ConfigError(path, key, "must list the upper limits of Levels 1, 2 and 3 (three numbers).")
    values = tuple(_number(x, f"{key}[{i}]", path) for i, x in enumerate(raw))
    if any(x < 0.0 for x in values) or any(b < a for a, b in itertools.pairwise(values)):
        raise ConfigError(
            path, key, f"must be non-negative and non-decreasing by Level, got {list(raw)}."
        )
    return values


def parse_levels(data: Mapping[str, Any], path: str = "") -> LevelsTable:
    """Validate a levels document (the parsed TOML) and build its :class:`LevelsTable`.

    Schema (all keys required except ``note``)::

        version = 1
        [bandwidth]            # verified (bool), source (str), note (str)
        [bandwidth.A]          # level1, level2: [[omega_BW rad/s, tau_p s], ...] polygons
        [bandwidth.C]
        [transient]            # verified, source, note, max_div = [L1, L2, L3], max_tau0_s = [...]
        [neal_smith]           # optional: see pio_levels.parse_neal_smith
        [smith_geddes]         # optional: see pio_levels.parse_smith_geddes
        [cap]                  # optional: see pio_levels.parse_cap

    Each Level 1 vertex must lie inside or on the Level 2 polygon (the regions are nested).

    Raises
    ------
    ConfigError
        Naming ``path`` and the offending key.
    """
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise ConfigError(
            path, unknown[0], f"is not a known key (allowed: {', '.join(sorted(_TOP_KEYS))})."
        )
    if data.get("version") != 1:
        raise ConfigError(
            path, "version", f"must be 1 (this is schema version 1), got {data.get('version')!r}."
        )
    bw = _table(data, "bandwidth", _BANDWIDTH_KEYS, path)
    verified, source, note = _provenance(bw, "bandwidth", path)
    regions: dict[str, BandwidthLevels] = {}
    for cat in ("A", "C"):
        t = _table(bw, f"bandwidth.{cat}", _REGION_KEYS, path)
        level1 = _parse_polygon(t.get("level1"), f"bandwidth.{cat}.level1", path)
        level2 = _parse_polygon(t.get("level2"), f"bandwidth.{cat}.level2", path)
        for i, (w, tau) in enumerate(level1):
            if not point_in_polygon(w, tau, level2):
                raise ConfigError(
                    path,
                    f"bandwidth.{cat}.level1[{i}]",
                    f"({w:g} rad/s, {tau:g} s) lies outside the Level 2 region: Level 1 must be nested in it.",
                )
        category: Category = "A" if cat == "A" else "C"
        regions[cat] = BandwidthLevels(category, level1, level2, verified, source, note, path)
    tr = _table(data, "transient", _TRANSIENT_KEYS, path)
    t_verified, t_source, t_note = _provenance(tr, "transient", path)
    transient = TransientLevels(
        max_div=_parse_limits(tr.get("max_div"), "transient.max_div", path),
        max_tau0_s=_parse_limits(tr.get("max_tau0_s"), "transient.max_tau0_s", path),
        verified=t_verified,
        source=t_source,
        note=t_note,
        file=path,
    )
    return LevelsTable(
        bandwidth=regions,
        transient=transient,
        path=path,
        neal_smith=parse_neal_smith(data, path) if "neal_smith" in data else None,
        smith_geddes=parse_smith_geddes(data, path) if "smith_geddes" in data else None,
        cap=parse_cap(data, path) if "cap" in data else None,
    )


@cache
def default_levels() -> LevelsTable:
    """The packaged table, ``pio_inspect/data/hq_levels_v1.toml``."""
    text = resources.files("pio_inspect").joinpath("data", LEVELS_FILE).read_text(encoding="utf-8")
    return parse_levels(tomllib.loads(text), "")


def load_levels(path: str | Path | None = None) -> LevelsTable:
    """Read and validate a levels file (``None``: the packaged default)."""
    if path is None:
        return default_levels()
    return parse_levels(read_toml_file(path), str(path))


def bandwidth_levels(category: Category, table: LevelsTable | None = None) -> BandwidthLevels:
    """The bandwidth criterion's regions for Category ``"A"`` or ``"C"`` (default table unless given)."""
    if category not in ("A", "C"):
        raise ValueError(f"category must be 'A' or 'C', got {category!r}")
    return (table or default_levels()).bandwidth[category]


def transient_levels(table: LevelsTable | None = None) -> TransientLevels:
    """The transient criterion's limits (default table unless given)."""
    return (table or default_levels()).transient


def neal_smith_levels(table: LevelsTable | None = None) -> NealSmithLevels:
    """The Neal-Smith boundaries (the table's, else the packaged ones)."""
    found = (table or default_levels()).neal_smith or default_levels().neal_smith
    assert found is not None, "the packaged levels file has a [neal_smith] table"
    return found


def smith_geddes_levels(table: LevelsTable | None = None) -> SmithGeddesLevels:
    """The Smith-Geddes boundaries (the table's, else the packaged ones)."""
    found = (table or default_levels()).smith_geddes or default_levels().smith_geddes
    assert found is not None, "the packaged levels file has a [smith_geddes] table"
    return found


def cap_levels(table: LevelsTable | None = None) -> CapLevels:
    """The CAP boundaries (the table's, else the packaged ones)."""
    found = (table or default_levels()).cap or default_levels().cap
    assert found is not None, "the packaged levels file has a [cap] table"
    return found
