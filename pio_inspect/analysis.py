"""The pure analysis of one log: pilot model, vehicle model, actuator rate saturation.

:func:`analyse_record` takes a :class:`parsers.LogRecord` and :class:`AnalyseOptions` and returns an
:class:`AnalysisResult`, whose :meth:`~AnalysisResult.to_dict` is the ``analyse --json`` document of
docs/json.md. Nothing here reads files or prints; a fit the log cannot support is ``None`` with a
diagnostic saying why (too short, too slow a sample rate, no stick activity, missing signals).

Order of work: rate saturation first (its intervals are left out of the vehicle fit), then the
vehicle (stick to body rate), then the pilot (error to stick) and the loop's crossover and phase
margin, then sliding-window pilot fits. ``AnalysisResult`` is meant to grow (detection adds
``episodes`` and ``whatif``): add fields with defaults and extend ``to_dict``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from parsers import Diagnostic, LogRecord, Signal, TimedText, TimeMark, timed

from .config import PCDConfig
from .continuity import check_grid_span, continuous_window
from .detect import DetectConfig, DetectionResult, Episode
from .events import EVENT_KINDS, FlightEvents, find_flight_events
from .hq.identified import IdentifiedCriteria, identified_criteria
from .identify.grid import Grid, GridError, common_grid
from .identify.loop import fit_margins
from .identify.pilot import (
    PilotModelFit,
    find_forcing,
    fit_pilot_frequency,
    fit_pilot_regulation,
    fit_pilot_time,
    regulation_errors,
)
from .identify.saturation import SaturationReport, autopilot_evidence, saturation_report
from .identify.vehicle import SurfacePath, VehicleModelFit, fit_actuator, fit_surface_path, fit_vehicle
from .plausibility import check_plausible
from .whatif.correctors import CORRECTOR_NAMES
from .whatif.replay import WhatIfPrediction, detect_and_replay

__all__ = ["AXIS_SIGNALS", "AnalyseOptions", "AnalysisResult", "AxisSignals", "analyse_record"]

Axis = Literal["pitch", "roll"]


@dataclass(frozen=True)
class AxisSignals:
    """Canonical signal names of one axis."""

    stick: str
    attitude: str
    rate: str
    target: str
    command: str
    surface: str
    pid_message: str


AXIS_SIGNALS: dict[str, AxisSignals] = {
    "pitch": AxisSignals(
        "stick_pitch", "pitch", "pitch_rate", "pitch_target", "elevator_cmd", "elevator", "PIDP"
    ),
    "roll": AxisSignals(
        "stick_roll", "roll", "roll_rate", "roll_target", "aileron_cmd", "aileron", "PIDR"
    ),
}


@dataclass(frozen=True)
class AnalyseOptions:
    """Options of :func:`analyse_record`.

    Attributes
    ----------
    axis
        ``"pitch"`` or ``"roll"``.
    rate_limit_rad_s
        A known actuator rate limit (``--rate-limit``); None to estimate it. [rad/s]
    start_s, end_s
        Analysis window on the record's time axis; None for the whole log. [s]
    sliding_window_s
        Length of the sliding pilot fits (half-overlapping); 0 for none. [s]
    min_rate_hz
        Slowest sample rate a pilot or vehicle fit accepts: 8 Hz puts the Nyquist frequency at
        25 rad/s, 2.5 times the top of the pilot band (10 rad/s). [Hz]
    fit_rate_hz
        Rate the fits resample to (faster logs are interpolated down). [Hz]
    min_duration_s
        Shortest gap-free stretch a fit accepts. [s]
    detect
        Thresholds of the PIO detectors (:class:`pio_inspect.detect.DetectConfig`).
    pcd
        The corrector of the what-if (``--pcd``), ``"optimise"`` for the optimiser's, or None for
        the paper's (T1 = 0.8 s, T2 = 0.35 s).
    whatif
        Run the what-if replay.
    angles_given
        Canonical signals whose angle unit the user gave (a ``--map`` entry's ``unit = "rad"`` or
        ``"deg"``: ``parsers.ChannelMap.angles_given``): an attitude among them lying within
        0..2 pi is a wrapped angle (a heading such as turtlesim's ``theta``), wrapped to +-pi with
        a note rather than refused as degrees (:mod:`pio_inspect.plausibility`).
    compensators
        The correctors the what-if replays (``--compensators``; default all four,
        :data:`pio_inspect.whatif.correctors.CORRECTOR_NAMES`).
    """

    axis: Axis = "pitch"
    rate_limit_rad_s: float | None = None
    start_s: float | None = None
    end_s: float | None = None
    sliding_window_s: float = 30.0
    min_rate_hz: float = 8.0
    fit_rate_hz: float = 50.0
    min_duration_s: float = 10.0
    detect: DetectConfig = field(default_factory=DetectConfig)
    pcd: PCDConfig | Literal["optimise"] | None = None
    whatif: bool = True
    angles_given: frozenset[str] = frozenset()
    compensators: tuple[str, ...] = CORRECTOR_NAMES


@dataclass(frozen=True)
class AnalysisResult:
    """What ``analyse`` found in one log.

    Attributes
    ----------
    file, format
        The log, as the record names it.
    axis
        The axis analysed.
    duration_s
        The record's duration. [s]
    window_s
        The analysis window (after ``--start``/``--end``). [s]
    pilot_model
        The pilot fit over the window, or None (a diagnostic says why).
    vehicle_model
        The vehicle fit, or None (a diagnostic says why).
    rate_saturation
        The saturation report, or None without a surface signal.
    pilot_windows
        Sliding-window pilot fits, in time order.
    diagnostics
        The record's damage ledger followed by the analysis's own notes.
    detection
        The PIO detectors' result (episodes, the band the log supports), or None.
    whatif
        The replay of the identified loop with and without the PCD, or None (a note says why).
    stick_unit
        Unit of the axis's stick (``"1"`` normalised, ``"rad"``; "" when absent): the unit of
        ``Kp`` is that per rad of attitude error.
    stick_full_scale_rad
        The deflection a normalised stick of 1.0 stands for (``DetectConfig``), for ``Kp`` in the
        paper's units (deg of stick per deg of error). [rad]
    time_origin_s, time_origin_clock
        The log's own clock at t = 0 and its name (:class:`parsers.LogRecord`). [s]
    flight_events
        Loss of control, control saturation, attitude tracking, a log that ends in flight
        (:mod:`pio_inspect.events`), or None when not searched.
    airspeed_m_s
        The median of the log's ``airspeed`` signal over the window (true airspeed where the log
        gives it, else indicated), or None without one: the PIO criteria's normal acceleration
        (CAP, the Smith-Geddes phase parameter) needs it. [m/s]
    pio_criteria
        Neal-Smith, Smith-Geddes and CAP of the vehicle fit, with its caveat where the fit is
        indicative (:func:`pio_inspect.hq.identified.identified_criteria`); None without a fit.
    """

    file: str
    format: str
    axis: Axis
    duration_s: float
    window_s: tuple[float, float]
    pilot_model: PilotModelFit | None
    vehicle_model: VehicleModelFit | None
    rate_saturation: SaturationReport | None
    pilot_windows: tuple[PilotModelFit, ...] = ()
    diagnostics: tuple[Diagnostic, ...] = field(default=())
    detection: DetectionResult | None = None
    whatif: WhatIfPrediction | None = None
    stick_unit: str = ""
    stick_full_scale_rad: float = math.nan
    time_origin_s: float | None = None
    time_origin_clock: str = ""
    flight_events: FlightEvents | None = None
    airspeed_m_s: float | None = None
    pio_criteria: IdentifiedCriteria | None = None

    @property
    def flight_events_not_examined(self) -> tuple[tuple[str, str], ...]:
        """``(kind, why)`` of each kind of flight event that was not looked for: the search's own
        :attr:`~pio_inspect.events.FlightEvents.not_examined`, or every kind where the search did
        not run (an empty window). A kind listed here is not "none found"."""
        if self.flight_events is not None:
            return tuple(self.flight_events.not_examined)
        empty = self.window_s[1] <= self.window_s[0]
        why = "the analysis window is empty" if empty else "the analysis did not search for them"
        return tuple((k, why) for k in EVENT_KINDS)

    @property
    def kp_unit(self) -> str:
        """Unit of the pilot's ``Kp``: ``"1/rad"`` (normalised stick per rad of error) or ``"rad/rad"``."""
        return {"1": "1/rad", "rad": "rad/rad"}.get(self.stick_unit, "")

    def kp_deg_per_deg(self, kp: float) -> float | None:
        """``Kp`` in the paper's units (stick deflection in deg per deg of error), or None.

        For a stick in rad it is ``Kp`` itself; for a normalised stick, ``Kp`` times the full scale
        (an assumption of the tool unless the log's vehicle says otherwise); None otherwise.
        """
        if self.stick_unit == "rad":
            return kp
        if self.stick_unit == "1" and math.isfinite(self.stick_full_scale_rad):
            return kp * self.stick_full_scale_rad
        return None

    @property
    def episodes(self) -> tuple[Episode, ...]:
        """The PIO episodes found (empty when none, or when detection was not possible)."""
        return () if self.detection is None else self.detection.episodes

    @property
    def judged_episodes(self) -> tuple[Episode, ...] | None:
        """The PIO episodes found, or None when detection was not possible (no stick, too short
        a log): then there is no verdict on a PIO, not a "no PIO"."""
        if self.detection is None or not self.detection.supported:
            return None
        return self.detection.episodes

    @property
    def damaged(self) -> bool:
        """True when the input log was damaged."""
        return any(d.damage for d in self.diagnostics)

    def _pilot_dict(self, fit: PilotModelFit) -> dict[str, object]:
        doc = fit.to_dict()
        paper = self.kp_deg_per_deg(fit.params.kp)
        doc["kp_unit"] = self.kp_unit
        doc["kp_deg_per_deg"] = paper
        doc["stick_full_scale_deg"] = (
            math.degrees(self.stick_full_scale_rad) if self.stick_unit == "1" else None
        )
        return doc

    def to_dict(self) -> dict[str, object]:
        """The ``analyse --json`` document (docs/json.md).

        The command line writes ``pio_inspect.jsondoc.json_text(result.to_dict())``: this method is
        the one implementation of the document. Values may be numpy scalars or arrays and NaN;
        :func:`pio_inspect.jsondoc.to_jsonable` gives them as the JSON has them (numbers, null).
        """
        return {
            "file": self.file,
            "format": self.format,
            "axis": self.axis,
            "duration_s": self.duration_s,
            "time_origin_s": self.time_origin_s,
            "time_origin_clock": self.time_origin_clock,
            "window_s": list(self.window_s),
            "airspeed_m_s": self.airspeed_m_s,
            "pilot_model": None if self.pilot_model is None else self._pilot_dict(self.pilot_model),
            "vehicle_model": None if self.vehicle_model is None else self.vehicle_model.to_dict(),
            "rate_saturation": None if self.rate_saturation is None else self.rate_saturation.to_dict(),
            "pilot_windows": [
                {
                    "window_s": list(w.window_s),
                    "kp": w.params.kp,
                    "tl_s": w.params.tl_s,
                    "ti_s": w.params.ti_s,
                    "tau_s": w.params.tau_s,
                    "vaf": w.vaf,
                    "method": w.method,
                    "confidence": w.confidence,
                    "crossover_rad_s": w.crossover_rad_s,
                    "phase_margin_deg": w.phase_margin_deg,
                    "std": {
                        "kp": w.std.kp,
                        "tl_s": w.std.tl_s,
                        "ti_s": w.std.ti_s,
                        "tau_s": w.std.tau_s,
                    },
                }
                for w in self.pilot_windows
            ],
            "episodes": [e.to_dict() for e in self.episodes],
            "detection": None if self.detection is None else self.detection.to_dict(),
            "whatif": None if self.whatif is None else self.whatif.to_dict(),
            "pio_criteria": None if self.pio_criteria is None else self.pio_criteria.to_dict(),
            "flight_events": []
            if self.flight_events is None
            else [e.to_dict() for e in self.flight_events.events],
            "flight_events_not_examined": [
                {"kind": k, "reason": why} for k, why in self.flight_events_not_examined
            ],
            "diagnostics": [d.to_dict() for d in self.diagnostics],
        }


def _note(message: str | TimedText, kind: Literal["note", "no-signal"] = "note") -> Diagnostic:
    """A note of the analysis (a :class:`TimedText` where it names times)."""
    if isinstance(message, TimedText):
        return Diagnostic(kind=kind, timed=message, count=1, damage=False)
    return Diagnostic(kind=kind, message=message, count=1, damage=False)


def _window(record: LogRecord, options: AnalyseOptions) -> tuple[float, float]:
    start = 0.0 if options.start_s is None else options.start_s
    end = record.duration_s if options.end_s is None else options.end_s
    return start, end


def _grid(
    record: LogRecord,
    names: tuple[str, ...],
    options: AnalyseOptions,
    what: str,
    notes: list[Diagnostic],
) -> Grid | None:
    """The named signals on one grid, or None (with a note) when they cannot support a fit."""
    missing = [n for n in names if n not in record.signals]
    if missing:
        notes.append(_note(f"{what}: no fit, the log has no {', '.join(missing)} signal.", "no-signal"))
        return None
    start, end = _window(record, options)
    sigs = {n: record.signals[n] for n in names}
    slow = {n: s.rate_hz for n, s in sigs.items() if s.rate_hz < options.min_rate_hz}
    if slow:
        listed = ", ".join(f"{n} at {r:.1f} Hz" for n, r in slow.items())
        notes.append(
            _note(
                f"{what}: no fit, {listed} is too slow: the pilot band is 1-10 rad/s with delays "
                f"of about 0.2 s, which needs at least {options.min_rate_hz:.0f} Hz "
                "(Nyquist 2.5 times the band's top; telemetry at 1-4 Hz cannot support it)."
            )
        )
        return None
    try:
        grid = common_grid(
            sigs,
            start_s=start,
            end_s=end,
            max_rate_hz=options.fit_rate_hz,
            min_duration_s=options.min_duration_s,
        )
    except GridError as exc:
        notes.append(_note(timed(f"{what}: no fit, ", exc.timed or str(exc), ".")))
        return None
    if grid.rate_hz < options.min_rate_hz:
        notes.append(
            _note(
                f"{what}: no fit, the signals' common rate in the stretch is {grid.rate_hz:.1f} Hz, "
                f"below {options.min_rate_hz:.0f} Hz."
            )
        )
        return None
    dropped = sum(grid.dropped_samples.values())
    if dropped:
        notes.append(
            _note(
                f"{what}: {dropped} samples with non-finite values or non-increasing times were "
                "left out before resampling."
            )
        )
    return grid


def _moves(x: np.ndarray, threshold: float = 1e-3) -> bool:
    return bool(np.std(x) > threshold and np.unique(np.round(x, 9)).size > 3)


def _saturation(
    record: LogRecord, names: AxisSignals, options: AnalyseOptions, notes: list[Diagnostic]
) -> SaturationReport | None:
    surface: Signal | None = record.signals.get(names.surface)
    command = record.signals.get(names.command)
    if surface is None:
        surface, command = command, None
    if surface is None:
        notes.append(
            _note(
                f"rate saturation: not analysed, the log has neither {names.surface} nor {names.command}.",
                "no-signal",
            )
        )
        return None
    start, end = _window(record, options)
    limit = options.rate_limit_rad_s
    if limit is not None and surface.unit != "rad":
        notes.append(
            _note(
                f"rate saturation: --rate-limit is an angle rate but {surface.name} is normalised "
                f"(unit {surface.unit!r}); the limit is estimated instead (a --map giving the "
                "surface in degrees makes the given limit usable)."
            )
        )
        limit = None
    evidence = autopilot_evidence(record.signals, names.pid_message, start, end)
    return saturation_report(
        surface, command=command, rate_limit_per_s=limit, start_s=start, end_s=end, autopilot=evidence
    )


def _vehicle(
    record: LogRecord,
    names: AxisSignals,
    options: AnalyseOptions,
    saturation: SaturationReport | None,
    notes: list[Diagnostic],
) -> VehicleModelFit | None:
    inp = names.stick if names.stick in record.signals else names.command
    grid = _grid(record, (inp, names.rate), options, "vehicle model", notes)
    if grid is None:
        return None
    u, q = grid.values[inp], grid.values[names.rate]
    if not _moves(u):
        notes.append(_note(f"vehicle model: no fit, {inp} never moves in the window."))
        return None
    intervals = saturation.intervals_s if saturation is not None else ()
    fit = fit_vehicle(
        u, q, grid.dt_s, input_signal=inp, t0_s=float(grid.time_s[0]), saturated_s=intervals
    )
    if not (math.isfinite(fit.vaf) and fit.vaf >= 0.2):
        notes.append(
            _note(
                f"vehicle model: no fit, the best low-order model explains only {100 * fit.vaf:.0f}% "
                f"of the {names.rate} variance (VAF); the stick does not drive the rate linearly here."
            )
        )
        return None
    if fit.indicative:
        fit = replace(
            fit,
            notes=(
                *fit.notes,
                f"the model explains only {100 * fit.vaf:.0f}% of the rate's variance: the stick does "
                "not drive the rate directly here (an autopilot mode, gusts, or a nonlinear vehicle); "
                "treat it as indicative.",
            ),
        )
    act_fit = None
    if names.surface in record.signals and names.command in record.signals:
        su, cm = record.signals[names.surface], record.signals[names.command]
        same = su.samples == cm.samples and bool(np.allclose(su.values, cm.values, rtol=0, atol=1e-9))
        if same:
            notes.append(
                _note(
                    f"actuator: {names.command} and {names.surface} are the same series (the log's "
                    "surface position is its command), so the actuator's time constant is not "
                    "identifiable from the two; its lag is part of the vehicle fit (the stick to "
                    "surface path, where it fits, gives it: vehicle_model.surface_path)."
                )
            )
        elif su.unit == cm.unit:
            ag = _grid(record, (names.command, names.surface), options, "actuator", notes)
            if ag is not None and _moves(ag.values[names.command]):
                act_fit = fit_actuator(
                    ag.values[names.command],
                    ag.values[names.surface],
                    ag.dt_s,
                    t0_s=float(ag.time_s[0]),
                    saturated_s=intervals,
                )
    return fit.with_actuator(act_fit).with_surface_path(
        _surface_path(record, names, options, inp, intervals, notes)
    )


def _surface_path(
    record: LogRecord,
    names: AxisSignals,
    options: AnalyseOptions,
    inp: str,
    intervals: tuple[tuple[float, float], ...],
    notes: list[Diagnostic],
) -> SurfacePath | None:
    """The stick-to-rate path split at the logged surface (position, else the servo output)."""
    surface = names.surface if names.surface in record.signals else names.command
    if inp != names.stick or surface not in record.signals:
        return None
    quiet: list[Diagnostic] = []
    grid = _grid(record, (inp, surface, names.rate), options, "surface path", quiet)
    if grid is None or not _moves(grid.values[surface]):
        return None
    path = fit_surface_path(
        grid.values[inp],
        grid.values[surface],
        grid.values[names.rate],
        grid.dt_s,
        surface_signal=surface,
        t0_s=float(grid.time_s[0]),
        saturated_s=intervals,
    )
    if path is None:
        notes.append(
            _note(
                f"vehicle model: {inp} to {surface} is not a first-order actuator (or {surface} to "
                f"{names.rate} not a low-order airframe), so the what-if keeps the stick-to-rate "
                "model with the rate limit ahead of it."
            )
        )
    return path


def _fit_pilot_on(
    time: np.ndarray,
    error: np.ndarray,
    stick: np.ndarray,
    target: np.ndarray | None,
    dt: float,
    fallback: bool,
    plant: VehicleModelFit | None = None,
    forcing: tuple[float, ...] | None = None,
    alternatives: tuple[np.ndarray, np.ndarray] | None = None,
) -> PilotModelFit:
    """One pilot fit; ``plant`` (stick to rate, sign-corrected) makes the frequency fit closed-loop.

    ``forcing`` gives the target's lines (found on the whole window) instead of detecting them
    again: a sliding window keeps every line with at least one cycle in it. With ``fallback``,
    ``error`` is the nominal regulation error and ``alternatives`` the slower and the faster
    reference's (:func:`regulation_errors`).
    """
    t0 = float(time[0])
    if fallback:
        assert alternatives is not None
        return fit_pilot_regulation((error, *alternatives), stick, dt, t0_s=t0)
    if forcing is not None:
        span = (time.size - 1) * dt
        forcing = tuple(w for w in forcing if w * span >= 2 * math.pi)
        if len(forcing) < 3:
            forcing = ()
    elif target is not None:
        forcing = find_forcing(target, dt)
    else:
        forcing = ()
    if forcing:
        if plant is None:
            return fit_pilot_frequency(error, stick, dt, forcing, t0_s=t0)
        w = np.asarray(forcing)
        return fit_pilot_frequency(
            error,
            stick,
            dt,
            forcing,
            t0_s=t0,
            target=target,
            plant_response=plant.response(w) / (1j * w),
        )
    return fit_pilot_time(error, stick, dt, t0_s=t0)


def _pilot(
    record: LogRecord,
    names: AxisSignals,
    options: AnalyseOptions,
    vehicle: VehicleModelFit | None,
    saturation: SaturationReport | None,
    notes: list[Diagnostic],
) -> tuple[PilotModelFit | None, tuple[PilotModelFit, ...]]:
    has_target = names.target in record.signals
    wanted = (names.stick, names.attitude, names.target) if has_target else (names.stick, names.attitude)
    grid = _grid(record, wanted, options, "pilot model", notes)
    if grid is None:
        return None, ()
    stick = grid.values[names.stick]
    att = grid.values[names.attitude]
    if not _moves(stick):
        notes.append(
            _note(f"pilot model: no fit, {names.stick} never moves in the window (no pilot activity).")
        )
        return None, ()
    target = grid.values[names.target] if has_target else None
    fallback = target is None or not _moves(target, 1e-4)
    if fallback:
        why = "the log has no target" if target is None else "the target is constant"
        notes.append(
            _note(
                f"pilot model: {why}; fitted as regulation about a slowly varying reference "
                "(the attitude low-passed at 0.6 rad/s), lower confidence."
            )
        )
        error, *others = regulation_errors(att, grid.dt_s)
        alternatives: tuple[np.ndarray, np.ndarray] | None = (others[0], others[1])
    else:
        alternatives = None
        assert target is not None
        error = target - att
    sign = 1.0
    if vehicle is not None and vehicle.input_signal == names.stick:
        dc = vehicle.num[-1] / vehicle.den[-1] if vehicle.den[-1] else 0.0
        if dc < 0:
            sign = -1.0
            notes.append(
                _note(
                    f"pilot model: positive {names.stick} lowers the {names.rate}; the stick's sign "
                    "is reversed for the pilot fit so that Kp is positive."
                )
            )
    u = sign * stick
    plant = _closed_loop_plant(vehicle, names, sign, saturation)
    fit = _fit_pilot_on(
        grid.time_s, error, u, target, grid.dt_s, fallback, plant, alternatives=alternatives
    )
    if not (math.isfinite(fit.vaf) and fit.vaf >= 0.2):
        notes.append(
            _note(
                f"pilot model: no fit, the model explains only {100 * fit.vaf:.0f}% of the stick's "
                "variance (VAF): the pilot was not tracking in the compensatory sense here."
            )
        )
        return None, ()
    fit = _with_loop(fit, vehicle, names, sign)
    windows: list[PilotModelFit] = []
    w_len = options.sliding_window_s
    n_w = round(w_len / grid.dt_s) if w_len > 0 else 0
    if n_w and grid.time_s.size >= 2 * n_w:
        step = n_w // 2
        whole_lines = fit.forcing_rad_s if fit.method == "frequency-domain" else None
        for a in range(0, grid.time_s.size - n_w + 1, step):
            sl = slice(a, a + n_w)
            tw = target[sl] if target is not None else None
            alt = None if alternatives is None else (alternatives[0][sl], alternatives[1][sl])
            wf = _fit_pilot_on(
                grid.time_s[sl], error[sl], u[sl], tw, grid.dt_s, fallback, plant, whole_lines, alt
            )
            windows.append(_with_loop(wf, vehicle, names, sign))
    return fit, tuple(windows)


#: Above this saturated share the loop is not the linear one the closed-loop pilot fit assumes.
CLOSED_LOOP_MAX_SATURATION = 0.02


def _closed_loop_plant(
    vehicle: VehicleModelFit | None,
    names: AxisSignals,
    sign: float,
    saturation: SaturationReport | None,
) -> VehicleModelFit | None:
    """The vehicle for a closed-loop pilot fit, or None where the direct fit is the safer one."""
    if vehicle is None or vehicle.input_signal != names.stick or vehicle.vaf < 0.9:
        return None
    if saturation is not None and saturation.saturated_fraction > CLOSED_LOOP_MAX_SATURATION:
        return None
    return vehicle.with_vehicle(vehicle.vehicle.scaled(sign))


def _with_loop(
    fit: PilotModelFit, vehicle: VehicleModelFit | None, names: AxisSignals, sign: float
) -> PilotModelFit:
    if vehicle is None or vehicle.input_signal != names.stick:
        return fit
    wc, pm, why = fit_margins(fit, vehicle.vehicle.scaled(sign))
    if why is not None:
        fit = replace(fit, notes=(*fit.notes, why))
    return fit.with_loop(wc, pm)


def analyse_record(record: LogRecord, options: AnalyseOptions | None = None) -> AnalysisResult:
    """Identify the pilot, the vehicle and the actuator's rate saturation from one log.

    Parameters
    ----------
    record
        The log, as :func:`parsers.read_log` returns it.
    options
        Axis, window, known rate limit; defaults when None.

    Returns
    -------
    AnalysisResult
        Models that the log cannot support are None, with a diagnostic saying why.

    Raises
    ------
    AnalysisError
        When the window's uniform grid would hold far more points than the log has samples (a
        damaged clock, :mod:`pio_inspect.continuity`), or when the axis's attitude, target or
        rate is beyond its physical range in at least 1% of its samples (a unit mistake,
        :mod:`pio_inspect.plausibility`); fewer such samples are left out and counted as damage.
    """
    opts = options or AnalyseOptions()
    user_window = (opts.start_s, opts.end_s)  # the flight events honour the user's window only
    names = AXIS_SIGNALS[opts.axis]
    notes: list[Diagnostic] = []
    axis_signals = (names.stick, names.attitude, names.rate, names.target, names.command, names.surface)
    window, step_note = continuous_window(record, axis_signals, _window(record, opts))
    if step_note is not None:
        notes.append(step_note)
        opts = replace(opts, start_s=window[0], end_s=window[1])
    if window[1] <= window[0]:
        notes.append(_note(timed("the analysis window ", TimeMark(*window), " is empty.")))
        return AnalysisResult(
            record.file,
            record.format,
            opts.axis,
            record.duration_s,
            window,
            None,
            None,
            None,
            (),
            record.diagnostics + tuple(notes),
            time_origin_s=record.time_origin_s,
            time_origin_clock=record.time_origin_clock,
        )
    check_grid_span(
        record, (names.stick, names.attitude), window, max(opts.detect.grid_rate_hz, opts.fit_rate_hz)
    )
    record, implausible = check_plausible(
        record, (names.attitude, names.target), (names.rate,), opts.angles_given
    )
    stick = record.signals.get(names.stick)
    sat = _saturation(record, names, opts, notes)
    vehicle = _vehicle(record, names, opts, sat, notes)
    pilot, windows = _pilot(record, names, opts, vehicle, sat, notes)
    detection, prediction, stage_notes = detect_and_replay(
        record,
        axis=opts.axis,
        window_s=window,
        config=opts.detect,
        pilot=pilot,
        pilot_windows=windows,
        vehicle=vehicle,
        saturation=sat,
        pcd=opts.pcd,
        replay=opts.whatif,
        correctors=opts.compensators,
    )
    notes.extend(_note(n) for n in stage_notes)
    if not opts.whatif:
        notes.append(
            _note("what-if: not run (not requested: --no-whatif, or a command that does not replay)")
        )
    found = find_flight_events(
        record,
        surface=sat,
        episodes=detection.episodes if detection is not None and detection.supported else None,
        axis=opts.axis,
    )
    events = found.within(user_window[0], user_window[1])
    notes.extend(_note(timed("flight events: ", n)) for n in events.notes)
    airspeed = log_airspeed(record, window)
    return AnalysisResult(
        file=record.file,
        format=record.format,
        axis=opts.axis,
        duration_s=record.duration_s,
        window_s=window,
        pilot_model=pilot,
        vehicle_model=vehicle,
        rate_saturation=sat,
        pilot_windows=windows,
        diagnostics=record.diagnostics + implausible + tuple(notes),
        detection=detection,
        whatif=prediction,
        stick_unit="" if stick is None else stick.unit,
        stick_full_scale_rad=opts.detect.stick_full_scale_rad,
        time_origin_s=record.time_origin_s,
        time_origin_clock=record.time_origin_clock,
        flight_events=events,
        airspeed_m_s=airspeed,
        pio_criteria=None if vehicle is None else identified_criteria(vehicle, airspeed),
    )


#: The fewest airspeed samples in the window that give an airspeed. [-]
_MIN_AIRSPEED_SAMPLES = 10


def log_airspeed(record: LogRecord, window_s: tuple[float, float]) -> float | None:
    """The median of the record's ``airspeed`` [m/s] over ``window_s`` [s], or None without at least
    :data:`_MIN_AIRSPEED_SAMPLES` finite, positive samples there."""
    sig = record.signals.get("airspeed")
    if sig is None or sig.unit != "m/s":
        return None
    sel = (sig.time_s >= window_s[0]) & (sig.time_s <= window_s[1])
    v = sig.values[sel]
    v = v[np.isfinite(v) & (v > 0)]
    if v.size < _MIN_AIRSPEED_SAMPLES:
        return None
    return float(np.median(v))
