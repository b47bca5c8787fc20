"""The report's input: one typed record of everything a report may show.

The renderer draws only what is here. The identified models are the analysis's own fits
(:class:`~pio_inspect.identify.pilot.PilotModelFit`,
:class:`~pio_inspect.identify.vehicle.VehicleModelFit`: the loop's pilot and vehicle with their
quality figures), not copies of them. Every optional part is either present or ``None`` with a reason
in :attr:`ReportInput.missing` (shown as "not available: <reason>"), so a report can be made from a
bare :class:`parsers.LogRecord` and grows as the analysis fills in more.

All strings that come from a log (file name, parameter names, event texts, sources) are untrusted;
the renderer escapes and length-caps them. Units follow the analysis: SI inside (rad, rad/s, s), the
renderer converts to degrees for display.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

from parsers import LogRecord
from parsers.record import FloatArray
from parsers.timed_text import TimedText

from ..clock import Clock
from ..events.headline import Headline
from ..events.model import FlightEvent
from ..identify.pilot import PilotModelFit
from ..identify.vehicle import VehicleModelFit

__all__ = [
    "BandwidthChart",
    "CorrectorRow",
    "Curve",
    "EpisodeRow",
    "FrequencyCurve",
    "PilotFit",
    "RateSaturationSummary",
    "ReportInput",
    "Section",
    "WhatIfReplay",
    "WhatIfSummary",
    "task_span",
]

ComplexArray = npt.NDArray[np.complex128]

#: The report's optional sections, each either drawn or shown as "not available: <reason>".
Section = Literal[
    "episodes",
    "pilot_model",
    "vehicle_model",
    "rate_saturation",
    "whatif",
    "pilot_fit",
    "bode",
    "nyquist",
    "whatif_replay",
    "bandwidth",
]


@dataclass(frozen=True)
class EpisodeRow:
    """One detected PIO episode.

    Attributes
    ----------
    start_s, end_s
        Bounds on the log's time axis. [s]
    frequency_rad_s
        Oscillation frequency. [rad/s]
    amplitude_rad
        Attitude amplitude (half peak-to-peak). [rad]
    phase_rad
        Stick-to-response phase (negative: the response lags). [rad]
    rate_saturated_fraction
        Fraction of the episode with the actuator at its rate limit. [1]
    severity
        The detector's word for it (``"mild"``, ``"moderate"``, ``"severe"``...).
    category
        PIO category (``"I"``, ``"II"``, ``"III"``) or "" when not given.
    detectors
        Which detectors fired.
    mode
        The flight mode the episode fell in ("" when the log names none).
    notes
        The detector's caveats (e.g. a mode where the stick does not command the attitude).
    """

    start_s: float
    end_s: float
    frequency_rad_s: float
    amplitude_rad: float
    phase_rad: float = float("nan")
    rate_saturated_fraction: float = float("nan")
    severity: str = ""
    category: str = ""
    detectors: tuple[str, ...] = ()
    mode: str = ""
    notes: tuple[str, ...] = ()


@dataclass(frozen=True)
class SetAsideInterval:
    """An interval a detector fired in that was set aside, and why.

    Attributes
    ----------
    start_s, end_s
        Bounds on the log's time axis. [s]
    frequency_rad_s
        The frequency it was seen at. [rad/s]
    reason
        Why it is not an episode.
    """

    start_s: float
    end_s: float
    frequency_rad_s: float
    reason: str


def kp_unit_text(unit: str) -> str:
    """The pilot gain's unit as the text and the report write it: ``"1/rad"`` -> ``"/rad"``
    (normalised stick per rad of error), ``"rad/rad"`` kept, anything else ""."""
    return {"1/rad": "/rad", "rad/rad": "rad/rad"}.get(unit, "")


#: The stretch of the log a what-if task names (``"regulation reference 29-78 s ..."``).
_TASK_SPAN = re.compile(r"(\d+(?:\.\d+)?)-(\d+(?:\.\d+)?) s\b")


def task_span(task: str) -> tuple[float, float, int, int] | None:
    """The stretch of the log a what-if task names, and where it is in the text.

    Returns ``(start_s, end_s, first, last)``: the stretch as written (from t = 0, to the
    second) and the slice ``task[first:last]`` that writes it (``"29-78 s"``); None for a task
    that names no stretch (a step input). [s]
    """
    m = _TASK_SPAN.search(task)
    if m is None:
        return None
    return float(m.group(1)), float(m.group(2)), m.start(), m.end()


@dataclass(frozen=True)
class RateSaturationSummary:
    """The actuator's rate saturation.

    Attributes
    ----------
    rate_limit_rad_s
        The rate limit, given or estimated; NaN when unknown. [rad/s]
    estimated
        True when the limit was estimated from the log.
    saturated_fraction
        Fraction of the analysed time at the limit. [1]
    intervals_s
        Saturated intervals (start, end). [s]
    rate_limit_per_s
        The limit in the surface signal's own unit per second (normalised travel when the
        surface is logged as a servo value); NaN when unknown. [unit/s]
    unit
        The surface signal's unit (``"rad"`` or ``"1"``).
    """

    rate_limit_rad_s: float
    estimated: bool
    saturated_fraction: float
    intervals_s: tuple[tuple[float, float], ...] = ()
    rate_limit_per_s: float = float("nan")
    unit: str = "rad"


@dataclass(frozen=True)
class WhatIfSummary:
    """The what-if prediction: the identified loop replayed with and without the PCD.

    Attributes
    ----------
    t1_s, t2_s, k
        The PCD's parameters. [s, s, 1]
    pio_without, pio_with
        Whether each replay oscillates.
    amplitude_without_rad, amplitude_with_rad
        Oscillation amplitude of each replay. [rad]
    suppression_ratio
        Amplitude with the PCD over amplitude without. [1]
    pcd_source
        Where the PCD's parameters came from (``"option"``, ``"optimiser"``, ``"paper"``) or "".
    task
        The replayed tracking task (``"log target"``, ``"step 1 deg"``) or "".
    task_timed
        The task with its stretch as data, where the typed analysis is at hand (None for a report
        from a JSON document, whose task names its stretch on t = 0 only).
    notes
        The replay's caveats.
    correctors
        One row per corrector replayed.
    best, best_reason
        The corrector recommended ("" for none) and why.
    """

    t1_s: float
    t2_s: float
    k: float
    pio_without: bool | None
    pio_with: bool | None
    amplitude_without_rad: float
    amplitude_with_rad: float
    suppression_ratio: float
    pcd_source: str = ""
    task: str = ""
    notes: tuple[str, ...] = ()
    correctors: tuple[CorrectorRow, ...] = ()
    task_timed: TimedText | None = None
    best: str = ""
    best_reason: str = ""


@dataclass(frozen=True)
class CorrectorRow:
    """One corrector of the what-if.

    Attributes
    ----------
    name, label
        Its what-if name (``"command_gain"``) and its parameters in words.
    pio, diverged
        The replay's verdict with it, and whether the run diverged.
    amplitude_rad, frequency_rad_s
        The replayed oscillation with it. [rad], [rad/s]
    suppression_ratio, tracking_error_ratio
        Amplitude and tracking error with it over those without it (NaN where undefined). [1]
    note
        How it was set up.
    """

    name: str
    label: str
    pio: bool
    diverged: bool
    amplitude_rad: float
    frequency_rad_s: float
    suppression_ratio: float
    tracking_error_ratio: float
    note: str = ""


@dataclass(frozen=True)
class Curve:
    """One labelled x-y curve (a time history, a Nyquist locus)."""

    label: str
    x: FloatArray
    y: FloatArray


@dataclass(frozen=True)
class FrequencyCurve:
    """One frequency response for a Bode plot.

    Attributes
    ----------
    label
        Legend text.
    omega_rad_s
        Frequencies. [rad/s]
    response
        Complex response at each frequency (magnitude in the system's own units). [1]
    phase_deg
        The phase to draw, on a chosen branch (an attitude response's lags, as the bandwidth
        criterion's text gives it); None: ``response``'s phase unwrapped from the lowest
        frequency, starting in (-180, 180]. [deg]
    """

    label: str
    omega_rad_s: FloatArray
    response: ComplexArray
    phase_deg: FloatArray | None = None


@dataclass(frozen=True)
class PilotFit:
    """The pilot model's output against the measured stick on the fit window.

    Attributes
    ----------
    time_s
        Sample times. [s]
    measured
        The logged stick. [stick unit]
    model
        The model's stick for the same error signal. [stick unit]
    unit
        The stick's unit (``"1"`` normalised or ``"rad"``).
    """

    time_s: FloatArray
    measured: FloatArray
    model: FloatArray
    unit: str = "1"


@dataclass(frozen=True)
class WhatIfReplay:
    """Time histories of the what-if replay.

    Attributes
    ----------
    time_s
        Sample times. [s]
    target_rad
        The tracking target. [rad]
    without_pcd_rad, with_pcd_rad
        Pitch (or roll) attitude of each replay. [rad]
    correctors
        ``(name, attitude [rad])`` of every corrector's replay but the PCD's (the PCD is
        ``with_pcd_rad``).
    log_start_s
        The log time of the replay's ``time_s = 0`` (the chart then plots on the log's time
        axis), or None where the replay is not a stretch of the log (a step input). [s]
    """

    time_s: FloatArray
    target_rad: FloatArray
    without_pcd_rad: FloatArray
    with_pcd_rad: FloatArray
    log_start_s: float | None = None
    correctors: tuple[tuple[str, FloatArray], ...] = ()


@dataclass(frozen=True)
class BandwidthChart:
    """The bandwidth criterion: the vehicle's point and, where given, the Level boundaries.

    Attributes
    ----------
    applicable
        False when the criterion cannot be applied (``reason`` says why).
    w_bw_rad_s
        Bandwidth frequency. [rad/s]
    tau_p_s
        Phase delay. [s]
    level
        The Level the point falls in ("1", "2", "3") or "".
    boundaries
        Level boundaries as curves (x: bandwidth [rad/s], y: phase delay [s]).
    reason
        Why the criterion is not applicable, or a note.
    """

    applicable: bool
    w_bw_rad_s: float = float("nan")
    tau_p_s: float = float("nan")
    level: str = ""
    boundaries: tuple[Curve, ...] = ()
    reason: str = ""


@dataclass(frozen=True)
class ReportInput:
    """Everything one report shows.

    Attributes
    ----------
    record
        The log as read (signals, events, parameters, the damage ledger).
    axis
        The analysed axis.
    episodes
        Detected episodes; an empty tuple means "looked, found none"; None means "not available".
    set_aside
        Intervals a detector fired in that were set aside, with the reason.
    pilot_model, vehicle_model, rate_saturation, whatif
        Findings, or None when not available (the pilot and vehicle are the analysis's fits).
    airspeed_m_s
        The log's airspeed over the window (``analyse --json`` ``airspeed_m_s``), for the PIO
        criteria's normal acceleration; None without one. [m/s]
    pilot_windows
        Sliding-window pilot fits (how the pilot's gain moved), possibly empty.
    kp_unit
        Unit of the pilot's ``Kp``: ``"1/rad"`` (normalised stick per rad of error), ``"rad/rad"``,
        or "" when not known.
    kp_deg_per_deg
        The pilot model's ``Kp`` in the paper's units (deg of stick per deg of error), NaN when not
        known. [deg/deg]
    pilot_fit, bode, nyquist, whatif_replay, bandwidth
        Evidence plots' data, or None when not available.
    missing
        Reason per section that is None (defaults to a generic reason).
    notes
        Analysis diagnostics to list beside the log's own (messages).
    tool_version
        The pio-inspect version that made the report.
    flight_events
        Loss of control, control saturation, attitude tracking, log end; None when not searched.
    flight_events_not_examined
        ``(kind, why)`` of the kinds that were not looked for (the analysis's
        ``flight_events_not_examined``): their absence from ``flight_events`` says nothing.
    headline
        The verdict, most serious first (a loss of control outranks a PIO), where known.
    clock
        How times are shown (from t = 0 with the log's clock beside them, or on the log's clock).
    """

    record: LogRecord
    axis: Literal["pitch", "roll"] = "pitch"
    episodes: tuple[EpisodeRow, ...] | None = None
    set_aside: tuple[SetAsideInterval, ...] = ()
    pilot_model: PilotModelFit | None = None
    pilot_windows: tuple[PilotModelFit, ...] = ()
    vehicle_model: VehicleModelFit | None = None
    rate_saturation: RateSaturationSummary | None = None
    whatif: WhatIfSummary | None = None
    airspeed_m_s: float | None = None
    pilot_fit: PilotFit | None = None
    bode: tuple[FrequencyCurve, ...] | None = None
    nyquist: tuple[Curve, ...] | None = None
    whatif_replay: WhatIfReplay | None = None
    bandwidth: BandwidthChart | None = None
    missing: dict[Section, str] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    tool_version: str = ""
    flight_events: tuple[FlightEvent, ...] | None = None
    flight_events_not_examined: tuple[tuple[str, str], ...] = ()
    headline: Headline | None = None
    clock: Clock = field(default_factory=Clock)
    kp_unit: str = ""
    kp_deg_per_deg: float = float("nan")

    def reason(self, section: Section) -> str:
        """Why ``section`` is not available."""
        return self.missing.get(section, "the analysis did not produce it for this log")
