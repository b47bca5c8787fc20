"""Actuator rate saturation: the limit from plateaus of |d delta/dt|, the saturated share and intervals.

A rate-limited actuator moves at exactly its limit while the command runs away from it, so the
histogram of the surface's absolute rate grows a spike at its upper end: a *plateau*. The estimate
(:func:`estimate_rate_limit`) looks for a narrow band of rates that

- holds at least ``min_share`` of the samples,
- holds at least ``min_contrast`` times as many samples as the equally wide band just below it
  (a sinusoid's rate, which also piles up near its peak, gives about 2.4), and
- has few samples above it (a ceiling, not a bump).

Samples whose rate is within ``tolerance`` of the limit are saturated; runs closer than ``merge_s``
are merged into intervals. Rates are finite differences of consecutive samples of the signal's own
stream (no resampling); differences across a gap are skipped.

The autopilot's own evidence is read where the record has it: ArduPilot ``PIDP``/``PIDR`` ``Flags``
(bit 0: output limit reached; bit 1: P+D sum limit) and ``Dmod`` (below 1 while the slew-rate
limiter scales the gains down).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from parsers import Signal
from parsers.record import FloatArray

from ..order_stats import median_1d, quantile_1d

__all__ = [
    "AutopilotEvidence",
    "SaturationReport",
    "autopilot_evidence",
    "estimate_rate_limit",
    "finite_rates",
    "rate_quantum",
    "saturation_report",
    "sorted_quantiles",
]

_DEG = math.pi / 180.0
#: Longest baseline (in sample intervals) of the rates of a quantised signal.
MAX_RATE_LAG = 10


@dataclass(frozen=True)
class AutopilotEvidence:
    """What an autopilot logged about its own limits.

    Attributes
    ----------
    source
        Message name (``"PIDP"``).
    limit_fraction
        Share of samples with the output-limit flag set, or None when Flags is absent. [-]
    pd_limit_fraction
        Share of samples with the P+D limit flag set, or None. [-]
    dmod_reduced_fraction
        Share of samples with Dmod below 0.99 (slew limiter active), or None. [-]
    min_dmod
        Smallest Dmod, or None. [-]
    """

    source: str
    limit_fraction: float | None
    pd_limit_fraction: float | None
    dmod_reduced_fraction: float | None
    min_dmod: float | None

    def to_dict(self) -> dict[str, object]:
        return {
            "source": self.source,
            "limit_fraction": self.limit_fraction,
            "pd_limit_fraction": self.pd_limit_fraction,
            "dmod_reduced_fraction": self.dmod_reduced_fraction,
            "min_dmod": self.min_dmod,
        }


@dataclass(frozen=True)
class SaturationReport:
    """Rate saturation of one surface.

    Attributes
    ----------
    signal
        Canonical signal analysed (``"elevator"`` position, else ``"elevator_cmd"``).
    unit
        Its unit (``"rad"`` or ``"1"``).
    rate_limit_per_s
        The limit in the signal's unit per second, or None when none was found or given.
    estimated
        True when estimated from the data, False when given (``--rate-limit``).
    saturated_fraction
        Share of rate samples at the limit. [-]
    intervals_s
        Saturated intervals (runs merged across short gaps). [s]
    peak_rate_per_s
        Largest absolute rate of the signal. [unit/s]
    commanded_peak_rate_per_s
        Largest absolute rate of the command, where a position was analysed and the command is logged.
    commanded_beyond_fraction
        Share of command rate samples beyond the limit (what was asked but could not be achieved). [-]
    autopilot
        The autopilot's own evidence, where logged.
    notes
        Caveats for the user.
    """

    signal: str
    unit: str
    rate_limit_per_s: float | None
    estimated: bool
    saturated_fraction: float
    intervals_s: tuple[tuple[float, float], ...]
    peak_rate_per_s: float
    commanded_peak_rate_per_s: float | None = None
    commanded_beyond_fraction: float | None = None
    autopilot: AutopilotEvidence | None = None
    notes: tuple[str, ...] = ()

    @property
    def rate_limit_rad_s(self) -> float | None:
        """The limit in rad/s, where the signal is an angle. [rad/s]"""
        return self.rate_limit_per_s if self.unit == "rad" else None

    def to_dict(self) -> dict[str, object]:
        """The ``rate_saturation`` object of ``analyse --json``."""
        deg = self.rate_limit_rad_s
        return {
            "rate_limit_deg_s": None if deg is None else deg / _DEG,
            "estimated": self.estimated,
            "saturated_fraction": self.saturated_fraction,
            "intervals_s": [list(iv) for iv in self.intervals_s],
            "signal": self.signal,
            "unit": self.unit,
            "rate_limit_per_s": self.rate_limit_per_s,
            "peak_rate_per_s": self.peak_rate_per_s,
            "commanded_peak_rate_per_s": self.commanded_peak_rate_per_s,
            "commanded_beyond_fraction": self.commanded_beyond_fraction,
            "autopilot": None if self.autopilot is None else self.autopilot.to_dict(),
            "notes": list(self.notes),
        }


def finite_rates(
    sig: Signal, start_s: float = -math.inf, end_s: float = math.inf, lag: int = 1
) -> tuple[FloatArray, FloatArray]:
    """Midpoint times [s] and rates [unit/s] over ``lag`` sample intervals of valid samples, gaps skipped."""
    t = np.asarray(sig.time_s, dtype=float)
    v = np.asarray(sig.values, dtype=float)
    ok = np.isfinite(t) & np.isfinite(v) & (t >= start_s) & (t <= end_s)
    t, v = t[ok], v[ok]
    if t.size < 3:
        return np.empty(0), np.empty(0)
    dt = np.diff(t)
    pos = dt > 0
    if not pos.any():
        return np.empty(0), np.empty(0)
    med = median_1d(dt[pos])
    if t.size <= lag:
        return np.empty(0), np.empty(0)
    span = t[lag:] - t[:-lag]
    use = (span > 0) & (span <= 2.5 * lag * med)
    mid = 0.5 * (t[lag:] + t[:-lag])
    rate = (v[lag:] - v[:-lag]) / np.where(span > 0, span, 1.0)
    return mid[use], rate[use]


def rate_quantum(sig: Signal, start_s: float = -math.inf, end_s: float = math.inf) -> float:
    """The rate step a quantised signal can resolve: its smallest value step over the median interval. [unit/s]

    Servo outputs are whole microseconds of PWM (1/400 of the normalised range for 1100-1900 us):
    their finite-difference rates come in steps of that quantum over the sample interval. Zero for
    an unquantised signal (no repeated step size).
    """
    v = np.asarray(sig.values, dtype=float)
    keep = np.isfinite(v) & (sig.time_s >= start_s) & (sig.time_s <= end_s)
    v, t = v[keep], np.asarray(sig.time_s, dtype=float)[keep]
    if v.size < 3:
        return 0.0
    steps = np.abs(np.diff(v))
    steps = steps[steps > 1e-12]
    dt = np.diff(t)
    dt = dt[dt > 0]
    if steps.size < 10 or dt.size == 0:
        return 0.0
    smallest = float(np.min(steps))
    # quantised: most steps are whole multiples of the smallest one
    ratio = steps / smallest
    if float(np.mean(np.abs(ratio - np.round(ratio)) < 0.02)) < 0.9:
        return 0.0
    return smallest / median_1d(dt)


def sorted_quantiles(sorted_values: FloatArray, q: FloatArray) -> FloatArray:
    """``np.quantile(sorted_values, q)`` (its default, linear method), value for value, on values
    already sorted: no partition (numpy's costs one selection per quantile).

    Parameters
    ----------
    sorted_values
        Values in ascending order, none NaN. [any unit]
    q
        Probabilities in [0, 1]. [-]
    """
    n = sorted_values.size
    virtual = (n - 1) * np.asarray(q, dtype=float)
    prev = np.floor(virtual).astype(np.intp)
    nxt = prev + 1
    top = virtual >= n - 1
    prev[top] = nxt[top] = n - 1
    gamma = virtual - prev
    a, b = sorted_values[prev], sorted_values[nxt]
    diff = b - a
    out = a + diff * gamma
    high = gamma >= 0.5
    out[high] = (b - diff * (1 - gamma))[high]
    return np.asarray(out, dtype=np.float64)


def estimate_rate_limit(
    abs_rate: FloatArray,
    *,
    tolerance: float = 0.02,
    min_share: float = 0.01,
    min_contrast: float = 4.0,
    max_above: float = 0.25,
) -> float | None:
    """The rate limit from the plateau of ``abs_rate`` (absolute rates), or None without one. [unit/s]

    Parameters
    ----------
    abs_rate
        Absolute rates of the surface (or command). [unit/s]
    tolerance
        Relative half-width of the plateau band. [-]
    min_share
        Least share of all samples in the band. [-]
    min_contrast
        Least ratio of samples in the band to samples in the equally wide band below it. [-]
    max_above
        Most samples above the band, relative to the samples in it. [-]
    """
    a = np.sort(abs_rate[np.isfinite(abs_rate)])
    n = a.size
    if n < 50 or a[-1] <= 0:
        return None
    upper = a[a > 0.2 * a[-1]]
    cands = np.unique(sorted_quantiles(upper, np.linspace(0.0, 1.0, 400)))
    cands = cands[cands > 0]
    # every candidate at once (the work of one sort, not of a loop over 400 candidates)
    lo = np.searchsorted(a, cands * (1 - tolerance), side="left")
    hi = np.searchsorted(a, cands * (1 + tolerance), side="right")
    n_in = hi - lo
    below = lo - np.searchsorted(a, cands * (1 - 3 * tolerance), side="left")
    above = n - hi
    ok = (n_in >= max(10, min_share * n)) & (n_in >= min_contrast * below) & (above <= max_above * n_in)
    if not ok.any():
        return None
    best = int(np.argmax(np.where(ok, n_in, -1)))  # the fullest band; the lowest such on a tie
    return median_1d(a[lo[best] : hi[best]])


def _intervals(
    time_s: FloatArray, saturated: np.ndarray, merge_s: float
) -> tuple[tuple[float, float], ...]:
    """Runs of saturated samples, merged across gaps of at most ``merge_s`` [s]; a run of a
    single sample is left out."""
    t = time_s[np.flatnonzero(saturated)]
    if t.size == 0:
        return ()
    cut = np.flatnonzero(np.diff(t) > merge_s) + 1
    first = np.concatenate(([0], cut))
    last = np.concatenate((cut - 1, [t.size - 1]))
    keep = last > first
    return tuple((float(t[a]), float(t[b])) for a, b in zip(first[keep], last[keep], strict=True))


def autopilot_evidence(
    signals: dict[str, Signal], axis_msg: str, start_s: float = -math.inf, end_s: float = math.inf
) -> AutopilotEvidence | None:
    """Flags/Dmod evidence from ``raw:<axis_msg>.Flags`` and ``raw:<axis_msg>.Dmod``, where present."""
    flags = signals.get(f"raw:{axis_msg}.Flags")
    dmod = signals.get(f"raw:{axis_msg}.Dmod")
    if flags is None and dmod is None:
        return None

    def window(sig: Signal) -> FloatArray:
        v = np.asarray(sig.values, dtype=float)
        keep = np.isfinite(v) & (sig.time_s >= start_s) & (sig.time_s <= end_s)
        return np.asarray(v[keep], dtype=np.float64)

    limit = pd_limit = reduced = low = None
    if flags is not None:
        f = window(flags).astype(np.int64)
        if f.size:
            limit = float(np.mean((f & 1) != 0))
            pd_limit = float(np.mean((f & 2) != 0))
    if dmod is not None:
        d = window(dmod)
        if d.size:
            reduced = float(np.mean(d < 0.99))
            low = float(d.min())
    return AutopilotEvidence(axis_msg, limit, pd_limit, reduced, low)


def saturation_report(
    surface: Signal,
    *,
    command: Signal | None = None,
    rate_limit_per_s: float | None = None,
    start_s: float = -math.inf,
    end_s: float = math.inf,
    tolerance: float = 0.03,
    merge_s: float = 1.0,
    autopilot: AutopilotEvidence | None = None,
) -> SaturationReport:
    """Rate saturation of ``surface`` (position, or the command where no position is logged).

    Parameters
    ----------
    surface
        The signal whose rate is limited.
    command
        The command driving it, where ``surface`` is a position and the command is logged.
    rate_limit_per_s
        A known limit (``--rate-limit``), in the signal's unit per second; None to estimate it.
    start_s, end_s
        Analysis window. [s]
    tolerance
        A sample is saturated when its rate is within this share of the limit (widened to one
        rate quantum for a quantised signal such as servo PWM). An estimated limit of a
        quantised signal at or below one quantum (one step per sample interval, widened by this
        share) is refused: it cannot be told from the quantisation. [-]
    merge_s
        Saturated runs closer than this are one interval. [s]
    autopilot
        The autopilot's evidence, passed through to the report.
    """
    t, r = finite_rates(surface, start_s, end_s)
    a = np.abs(r)
    notes: list[str] = []
    quantum = rate_quantum(surface, start_s, end_s)
    scale = quantile_1d(a, 0.99) if a.size else 0.0
    quantised = quantum > 0 and scale > 0 and quantum > 0.5 * tolerance * scale
    estimated = rate_limit_per_s is None
    if rate_limit_per_s is not None:
        limit: float | None = rate_limit_per_s
    elif quantised:
        # a quantised signal (servo PWM): rates over a longer baseline resolve the plateau
        lag = min(math.ceil(quantum / (0.5 * tolerance * scale)), MAX_RATE_LAG)
        limit = estimate_rate_limit(np.abs(finite_rates(surface, start_s, end_s, lag=lag)[1]))
        notes.append(
            f"{surface.name} is quantised (rate steps of {quantum:.3g} /s): the limit is estimated "
            f"from rates over {lag} sample intervals, saturation counted within one step of it."
        )
    else:
        limit = estimate_rate_limit(a)
    if limit is not None and quantised and estimated and limit <= (1 + tolerance) * quantum:
        # a "plateau" at or below one step per sample interval is the quantisation itself (a
        # surface that barely moves, dithering by single steps): within one step of the limit
        # every sample, motionless ones included, would count as saturated
        notes.append(
            f"{surface.name} shows a rate plateau at {limit:.3g} /s, not above one quantisation "
            f"step per sample interval ({quantum:.3g} /s): that is the signal's resolution, not "
            "an actuator limit; no limit is reported (pass --rate-limit if it is known)."
        )
        limit = None
    elif limit is None:
        notes.append(
            "no rate plateau in the surface motion: the actuator did not visibly reach a rate limit "
            "(pass --rate-limit if it is known)."
        )
    peak = float(a.max()) if a.size else 0.0
    intervals: tuple[tuple[float, float], ...] = ()
    if a.size == 0:
        fraction, intervals = 0.0, ()
        notes.append("too few valid samples to differentiate the surface signal.")
    elif limit is None:
        fraction, intervals = 0.0, ()
    else:
        sat = a >= limit * (1 - tolerance) - (1.01 * quantum if quantised else 0.0)
        fraction = float(np.mean(sat))
        intervals = _intervals(t, sat, merge_s)
    cmd_peak = cmd_beyond = None
    if command is not None and command is not surface:
        _, rc = finite_rates(command, start_s, end_s)
        if rc.size:
            cmd_peak = float(np.max(np.abs(rc)))
            if limit is not None:
                cmd_beyond = float(np.mean(np.abs(rc) > limit * (1 + tolerance)))
    rate_hz = surface.rate_hz  # computed on each access: once
    if rate_hz and rate_hz < 5.0:
        notes.append(
            f"the surface is logged at {rate_hz:.1f} Hz: finite differences at that rate "
            "understate the actuator's rate, so saturation is undercounted."
        )
    return SaturationReport(
        signal=surface.name,
        unit=surface.unit,
        rate_limit_per_s=limit,
        estimated=estimated,
        saturated_fraction=fraction,
        intervals_s=intervals,
        peak_rate_per_s=peak,
        commanded_peak_rate_per_s=cmd_peak,
        commanded_beyond_fraction=cmd_beyond,
        autopilot=autopilot,
        notes=tuple(notes),
    )
