"""Write a :class:`FlightHistory` as a CSV that :func:`parsers.csv_log.read_csv` reads back.

The header follows ``docs/reader-csv.md``: ``time_s`` first, then the history's signals
in :data:`COLUMN_ORDER`, angles and rates in degrees (``pitch_deg``, ``pitch_rate_deg_s``) or, with
``degrees=False``, radians (``pitch_rad``, ``pitch_rate_rad_s``). Sticks and surfaces are normalised
values in [-1, 1] and carry no suffix. NaN is written as an empty cell. Parameters, texts and modes
have no place in a CSV and are not written.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from . import FlightHistory

__all__ = ["COLUMN_ORDER", "column_name", "write_csv"]

#: The order of the signal columns (those the history has), after ``time_s``.
COLUMN_ORDER: tuple[str, ...] = (
    "stick_pitch",
    "pitch",
    "pitch_rate",
    "pitch_target",
    "elevator_cmd",
    "elevator",
    "stick_roll",
    "roll",
    "roll_rate",
    "roll_target",
    "aileron_cmd",
    "aileron",
    "airspeed",
)

_ANGLES = frozenset({"pitch", "roll", "pitch_target", "roll_target"})
_RATES = frozenset({"pitch_rate", "roll_rate"})
#: Significant digits written: float64 values survive to about 1e-10 relative.
_FLOAT_FORMAT = "%.10g"


def column_name(signal: str, *, degrees: bool = True) -> str:
    """The CSV column of a canonical signal (``"pitch_rate"`` -> ``"pitch_rate_deg_s"``)."""
    if signal in _ANGLES:
        return f"{signal}_deg" if degrees else f"{signal}_rad"
    if signal in _RATES:
        return f"{signal}_deg_s" if degrees else f"{signal}_rad_s"
    if signal == "airspeed":
        return "airspeed_m_s"
    if signal in COLUMN_ORDER:
        return signal
    raise ValueError(f"{signal!r} is not a canonical signal; expected one of {list(COLUMN_ORDER)}")


def write_csv(path: str | Path, history: FlightHistory, *, degrees: bool = True) -> None:
    """Write ``history`` to ``path`` as CSV.

    Parameters
    ----------
    path
        The file to write (replaced if it exists).
    history
        The flight: SI values on one time grid (angles [rad], rates [rad/s], sticks and surfaces
        normalised).
    degrees
        Write angles [deg] and rates [deg/s] (the default, as docs/reader-csv.md shows) instead of
        [rad] and [rad/s].

    Raises
    ------
    ValueError
        The history holds a signal that is not canonical.
    """
    unknown = sorted(set(history.signals) - set(COLUMN_ORDER))
    if unknown:
        raise ValueError(f"cannot write non-canonical signals {unknown} to CSV")
    factor = 180.0 / math.pi if degrees else 1.0
    columns: dict[str, np.ndarray] = {"time_s": np.asarray(history.time_s, dtype=np.float64)}
    for name in COLUMN_ORDER:
        if name not in history.signals:
            continue
        values = np.asarray(history.signals[name], dtype=np.float64)
        if name in _ANGLES or name in _RATES:
            values = values * factor
        columns[column_name(name, degrees=degrees)] = values
    pd.DataFrame(columns).to_csv(
        path, index=False, float_format=_FLOAT_FORMAT, na_rep="", lineterminator="\n"
    )
