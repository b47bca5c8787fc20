"""Physical-range checks of the signals the analysis uses: a unit mistake refuses, a few outliers are dropped.

An attitude in radians lies within +-pi (Euler pitch within +-pi/2); a body rate within a MEMS
gyro's full scale, at most 2000 deg/s (35 rad/s) on the sensors flight controllers carry. A CSV whose
``pitch_rad`` column holds degrees breaks the first bound at once (a 20 deg attitude reads as
20 rad), and every number downstream would be wrong by a factor of 57.

:func:`check_plausible` looks at the axis's attitude, target and rate. Where at least
:data:`UNIT_MISTAKE_SHARE` of a signal's finite samples are beyond its bound, the analysis is refused
(:class:`~pio_inspect.errors.AnalysisError`, naming the file, the signal, its extreme value and the
likely fix). Where fewer are, they are isolated bad samples: they become NaN (left out by every
fit and by the detectors) and a damage diagnostic counts them.

One exception: an attitude whose angle unit the user gave (a ``--map`` entry with ``unit = "rad"``
or ``"deg"``) and whose values all lie within 0..2 pi is a wrapped angle written from 0 (a heading,
such as turtlesim's ``theta``), not degrees: it is wrapped to +-pi and a note says so. A degree
mistake still refuses: its values pass 2 pi (a 20 deg attitude), or its unit was not given (a CSV
header or a reader's default, where a 0..6 deg attitude read as rad is as likely).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from parsers import Diagnostic, LogRecord

from .errors import AnalysisError

__all__ = ["ATTITUDE_LIMIT_RAD", "RATE_LIMIT_RAD_S", "UNIT_MISTAKE_SHARE", "check_plausible"]

#: Largest plausible attitude: pi, with the DataFlash reader's 5% slack for filtered values. [rad]
ATTITUDE_LIMIT_RAD = 1.05 * math.pi
#: Largest plausible body rate: a 2000 deg/s gyro's full scale. [rad/s]
RATE_LIMIT_RAD_S = math.radians(2000.0)
#: Share of finite samples beyond the bound from which the column is taken to be in the wrong unit.
UNIT_MISTAKE_SHARE = 0.01


def _fix(name: str, unit: str, wrapped_range: bool = False) -> str:
    deg = "deg_s" if unit == "rad/s" else "deg"
    heading = (
        "; if it is an angle from 0 to 2 pi rad (a heading), give its unit in a --map file and it "
        "is wrapped to +-pi"
        if wrapped_range
        else ""
    )
    return (
        f"the values look like degrees{' per second' if unit == 'rad/s' else ''}: in a CSV name the "
        f"column {name}_{deg} (not {name}_{deg.replace('deg', 'rad')}), or give the unit in the "
        f"--map file{heading}"
    )


#: Slack of the 0..2 pi range of a wrapped angle (float round-off of the writer). [rad]
_WRAP_SLACK_RAD = 1e-6


def _zero_to_two_pi(v: np.ndarray) -> bool:
    """True when every finite value lies within 0..2 pi (the range of an angle written from 0)."""
    f = v[np.isfinite(v)]
    return (
        bool(f.size)
        and float(f.min()) >= -_WRAP_SLACK_RAD
        and float(f.max()) <= 2 * math.pi + _WRAP_SLACK_RAD
    )


def check_plausible(
    record: LogRecord,
    names: tuple[str, ...],
    rate_names: tuple[str, ...],
    angles_given: frozenset[str] = frozenset(),
) -> tuple[LogRecord, tuple[Diagnostic, ...]]:
    """Check attitude-like ``names`` against +-pi and ``rate_names`` against 35 rad/s.

    Parameters
    ----------
    record
        The log.
    names
        Signals in rad that are attitudes (attitude, target); absent ones are skipped.
    rate_names
        Signals in rad/s that are body rates.
    angles_given
        Signals whose angle unit the user gave (``ChannelMap.angles_given``): an attitude among
        them within 0..2 pi is wrapped to +-pi (with a note) instead of refused.

    Returns
    -------
    The record with isolated implausible samples set to NaN, and a diagnostic per signal touched.

    Raises
    ------
    AnalysisError
        When a signal is beyond its bound in at least 1% of its finite samples (a unit mistake).
    """
    signals = dict(record.signals)
    diags: list[Diagnostic] = []
    checks = [(n, ATTITUDE_LIMIT_RAD, "rad") for n in names] + [
        (n, RATE_LIMIT_RAD_S, "rad/s") for n in rate_names
    ]
    for name, bound, unit in checks:
        sig = signals.get(name)
        if sig is None or sig.unit != unit:
            continue
        v = np.asarray(sig.values, dtype=float)
        finite = np.isfinite(v)
        bad = finite & (np.abs(v) > bound)
        n_bad, n = int(np.count_nonzero(bad)), int(np.count_nonzero(finite))
        if n_bad == 0:
            continue
        peak = float(np.max(np.abs(v[bad])))
        what = (
            f"{name} reaches {peak:.4g} {unit} ({math.degrees(peak):.4g} deg"
            f"{'/s' if unit == 'rad/s' else ''}) in {n_bad} of {n} samples, beyond the physical "
            f"+-{bound:.3g} {unit}"
        )
        wrapped_range = unit == "rad" and _zero_to_two_pi(v)
        if wrapped_range and name in angles_given:
            signals[name] = replace(sig, values=np.angle(np.exp(1j * v)))
            diags.append(
                Diagnostic(
                    "note",
                    f"{name} (source {sig.source}, unit given as an angle) lies within 0..2 pi rad, "
                    f"up to {peak:.4g} rad: a wrapped angle written from 0 (a heading), so it is "
                    "wrapped to +-pi for the analysis.",
                    count=n_bad,
                    damage=False,
                )
            )
            continue
        if n_bad >= UNIT_MISTAKE_SHARE * n:
            raise AnalysisError(
                f"{record.file}: {what} (source {sig.source}); {_fix(name, unit, wrapped_range)}. "
                "Nothing was analysed."
            )
        clean = v.copy()
        clean[bad] = np.nan
        signals[name] = replace(sig, values=clean)
        diags.append(
            Diagnostic(
                "bad-cells" if record.format == "csv" else "bad-frames",
                f"{what}: isolated implausible samples (source {sig.source}), left out of the analysis.",
                count=n_bad,
            )
        )
    if not diags:
        return record, ()
    return replace(record, signals=signals), tuple(diags)
