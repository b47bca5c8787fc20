"""The what-if of ``analyse``: replay the identified pilot and vehicle without and with each corrector.

The loop (docs/simulation.md) is rebuilt from what the log gave, then simulated on the same
inputs (:mod:`pio_inspect.sim`) without a corrector and with each of the correctors asked for
(:mod:`pio_inspect.whatif.correctors`: the paper's PCD or ``--pcd``, the PCD optimised for this
loop, the phase-compensated rate limiter, the command-gain reduction).

**Evidence first.** The what-if refuses to speak (``run`` false, with the reason) when the pilot
fit was refused, when the pilot replayed is of low confidence with a VAF under
:data:`MIN_PILOT_VAF`, when its delay sits at a bound of the fit, or when the replay without a
corrector does not reproduce the observed episode (amplitude off by more than a factor
:data:`MAX_AMPLITUDE_FACTOR`, or frequency by more than :data:`MAX_FREQUENCY_ERROR`).

**With an episode** (docs/identification.md, "The what-if replay"), the replay re-flies the worst
episode:

- *Vehicle*: where the stick-to-rate path splits cleanly at the logged surface
  (:class:`~pio_inspect.identify.vehicle.SurfacePath`), the actuator (its lag and delay) and the
  airframe are replayed separately and the rate limit acts on the actuator's output, where the
  surface shows it; otherwise the stick-to-rate model with a fast actuator carrying the limit
  ahead of it (a note says so).
- *Pilot*: the fit's lead-lag pair with the gain and delay that reproduce the pilot's describing
  function measured at the episode's own frequency (:mod:`pio_inspect.identify.episode`). The
  forcing lines of a tracking task say little about the pilot inside a PIO (they are swamped by
  the oscillation), this point says a lot; where it cannot be measured, the sliding-window fits
  are tried as before and the one whose replay comes closest to the episode is kept (a note).
- *Task and initial state*: the log's own target (the regulation reference, the attitude
  low-passed at 0.6 rad/s, where the log has none) from ``_LEAD_IN_S`` before the episode to its
  end, offset so that the replay starts at the logged attitude.
- *Remnant*: the log's own, ``n = u - Wp(e)`` (the logged stick minus the pilot model's response
  to the logged error, mean removed), added to the pilot's output in both runs. The PIO of our
  sample is a remnant-driven oscillation of a loop at its stability boundary riding the rate
  limit: replayed without a remnant, even the true pilot and vehicle give a third of the
  observed amplitude; with a synthetic remnant of the right size the outcome spreads from a
  quarter to seven times it between seeds. With ``n`` the replay of an exact model is the flight
  itself, so the run without the PCD checks the loop model (an unstable model departs from the
  log; a stable one follows it) more than the pilot's gain; the pilot model is pinned by the
  measured point and the counterfactual with the PCD is where it matters.
- *Verdict*: the run without the PCD gets the simulator's verdict, on two windows inside the
  episode (not the lead-in), with notches at the task's forcing lines. The run with the PCD is a
  PIO when its band-passed error reaches the verdict's 1 deg, unless the episode it flies is at
  most ``PCD_PIO_SHARE`` (half) of the one without the PCD (both measured as the detector measures episodes: 90th percentile of the band-passed
  attitude's amplitude, median half-cycle frequency; :class:`ReplayedEpisode`): the log's
  remnant keeps any replay busy, and the growth ratio of such a run sits near the verdict's 0.8
  by chance (on one of our sessions the true and the identified loops flew the same 4.2 deg with
  the PCD, at growth ratios of 0.71 and 0.98). On 15 simulated sessions (4-12 deg/s, Kp 0.5-0.6,
  seeds 1-3) this call agreed with the true loop's in 14, the growth-based one in 12.

**Without an episode** (or where the episode's stretch cannot be put on one grid), the log's
target (the whole window; from ``_LEAD_IN_S`` before the episode to its end) from rest, without
remnant, else a step as large as the worst episode (1 deg without one), with the whole-window
pilot fit.

Where the log had an episode but the replay without the PCD shows no PIO, the replay did not
reproduce what happened and a note says its prediction is not to be trusted.

Units: the loop runs in the surface's units where the path is split (the pilot's gain and the
remnant scaled by the actuator's gain), else in the units of the vehicle fit's input; the rate
limit is taken in the same units (converted with the stick's full scale where needed).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np

from parsers import LogRecord, TimedText, TimeMark, timed
from parsers.record import FloatArray

from ..config import ActuatorConfig, InputConfig, ModelConfig, PCDConfig, PilotConfig, VehicleConfig
from ..detect import DetectConfig, DetectionResult, Episode, detect_in_record
from ..detect.features import SampledSignal, compute_features
from ..errors import AnalysisError, ConfigError
from ..identify.episode import EpisodeResponse, episode_response, pin_pilot
from ..identify.grid import Grid, GridError, common_grid
from ..identify.loop import loop_margins
from ..identify.lti import vaf
from ..identify.pilot import (
    TAU_BOUNDS_S,
    PilotModelFit,
    PilotParams,
    regulation_error,
    simulate_pilot,
)
from ..identify.saturation import SaturationReport
from ..identify.travel import TravelLimit, travel_limit
from ..identify.vehicle import VehicleModelFit
from ..loop.compensator import Compensator
from ..sim import SimulationResult, VerdictOptions
from ..sim.simulate import prepare, run_prepared
from .correctors import CORRECTOR_NAMES, PAPER_PCD, Corrector, build_correctors
from .result import (
    CompensatorRun,
    WhatIfResult,
    choose_best,
    suppression_ratio,
    tracking_error_ratio,
)
from .run import whatif

__all__ = [
    "MAX_AMPLITUDE_FACTOR",
    "MAX_FREQUENCY_ERROR",
    "MIN_PILOT_VAF",
    "PAPER_PCD",
    "PCDSource",
    "PilotSource",
    "ReplayedEpisode",
    "WhatIfPrediction",
    "choose_pilot",
    "detect_and_replay",
    "episode_pilot",
    "measure_replayed_episode",
    "predict_whatif",
    "refusal_before_replay",
]

#: A low-confidence pilot fit below this VAF is not replayed. [-]
MIN_PILOT_VAF = 0.5
#: The replay without a corrector must fly the observed episode within this factor. [-]
MAX_AMPLITUDE_FACTOR = 2.0
#: ... and at its frequency within this share. [-]
MAX_FREQUENCY_ERROR = 0.3

PCDSource = Literal["option", "optimiser", "paper"]
PilotSource = Literal["episode", "fit"]

_DT_S = 0.002
_STEP_DURATION_S = 60.0
_TRANSPARENT_ACTUATOR_S = 0.01
#: Replayed time before the worst episode. [s]
_LEAD_IN_S = 20.0
#: Data after the episode's end given to the describing function's filter (edge effects). [s]
_DF_MARGIN_S = 5.0
_GRID_RATE_HZ = 50.0
#: In a re-flown episode the run with the PCD is called a PIO only above this share of the run
#: without it (and above the verdict's 1 deg): the log's remnant keeps both runs busy. [-]
PCD_PIO_SHARE = 0.5


@dataclass(frozen=True)
class ReplayedEpisode:
    """The worst episode beside its replay, both measured as the detector measures episodes.

    Attributes
    ----------
    window_s
        The episode on the log's time axis. [s]
    observed_amplitude_deg, observed_frequency_rad_s
        The detector's episode: 90th percentile of the band-passed attitude's instantaneous
        amplitude, median half-cycle frequency. [deg], [rad/s]
    without_pcd_amplitude_deg, without_pcd_frequency_rad_s
        The same numbers from the replay without the PCD over the same span (infinite amplitude
        for a diverged run; NaN where they cannot be measured). [deg], [rad/s]
    with_pcd_amplitude_deg, with_pcd_frequency_rad_s
        The same with the PCD (None without a PCD run). [deg], [rad/s]
    """

    window_s: tuple[float, float]
    observed_amplitude_deg: float
    observed_frequency_rad_s: float
    without_pcd_amplitude_deg: float
    without_pcd_frequency_rad_s: float
    with_pcd_amplitude_deg: float | None = None
    with_pcd_frequency_rad_s: float | None = None

    @property
    def amplitude_ratio(self) -> float:
        """Replayed (without the PCD) over observed amplitude. [-]"""
        return self.without_pcd_amplitude_deg / self.observed_amplitude_deg

    @property
    def frequency_ratio(self) -> float:
        """Replayed (without the PCD) over observed frequency. [-]"""
        return self.without_pcd_frequency_rad_s / self.observed_frequency_rad_s

    def to_dict(self) -> dict[str, object]:
        """JSON fields."""
        return {
            "window_s": list(self.window_s),
            "observed_amplitude_deg": self.observed_amplitude_deg,
            "observed_frequency_rad_s": self.observed_frequency_rad_s,
            "without_pcd_amplitude_deg": self.without_pcd_amplitude_deg,
            "without_pcd_frequency_rad_s": self.without_pcd_frequency_rad_s,
            "with_pcd_amplitude_deg": self.with_pcd_amplitude_deg,
            "with_pcd_frequency_rad_s": self.with_pcd_frequency_rad_s,
            "amplitude_ratio": self.amplitude_ratio,
            "frequency_ratio": self.frequency_ratio,
        }


@dataclass(frozen=True)
class WhatIfPrediction:
    """The replay's outcome.

    Attributes
    ----------
    pcd
        The corrector replayed.
    pcd_source
        ``"option"`` (``--pcd``), ``"optimiser"`` or ``"paper"``.
    rate_limit_per_s
        The rate limit replayed, in the loop's units per second; None for none.
    loop_unit
        The loop's unit (``"1"`` normalised, or ``"rad"``).
    task
        ``"log target <a>-<b> s"``, ``"regulation reference <a>-<b> s"`` or ``"step <a> deg"``.
    task_timed
        ``task`` with its stretch as data (``task`` is its text on t = 0), for the text output and
        the report to show on their clock; not in the JSON.
    pilot_window_s
        The window of the pilot fit replayed (the episode, for a pilot pinned there). [s]
    result
        The simulator's two runs.
    notes
        Caveats (unit conversions, fall-backs).
    pilot
        The pilot parameters replayed (in the pilot fit's units). [stick unit / rad], [s]
    pilot_source
        ``"episode"`` (gain and delay from the episode's describing function) or ``"fit"``.
    pilot_point
        The describing function measured in the episode, where it was.
    episode
        The worst episode beside its replay (None without an episode).
    split_at_surface
        True when the actuator and the airframe were replayed separately.
    remnant_std
        Standard deviation of the log's remnant injected, in the loop's units (0 for none).
    log_start_s
        The log time at which the replayed runs start (their t = 0), or None for a replay that is
        not a stretch of the log (a step). [s]
    """

    pcd: PCDConfig
    pcd_source: PCDSource
    rate_limit_per_s: float | None = None
    loop_unit: str = ""
    task: str = ""
    pilot_window_s: tuple[float, float] | None = None
    result: WhatIfResult | None = None
    task_timed: TimedText | None = field(default=None, compare=False, repr=False)
    notes: tuple[str, ...] = ()
    pilot: PilotParams | None = None
    pilot_source: PilotSource = "fit"
    pilot_point: EpisodeResponse | None = None
    episode: ReplayedEpisode | None = None
    split_at_surface: bool = False
    remnant_std: float = 0.0
    log_start_s: float | None = None
    run: bool = True
    reason: str = ""

    @property
    def prevented(self) -> bool | None:
        """True when the replay has a PIO without the PCD and none with it."""
        if self.result is None or not self.run:
            return None
        w = self.result.with_pcd
        if w is None:
            return None
        return bool(self.result.without_pcd.verdict.pio and not w.verdict.pio)

    def refuse(self, reason: str) -> WhatIfPrediction:
        """This prediction, refused: ``run`` false with ``reason``; the runs are kept out of it
        (the baseline's episode, the evidence of the refusal, stays)."""
        return replace(self, run=False, reason=reason, result=None)

    def to_dict(self) -> dict[str, object]:
        """The ``whatif`` object of ``analyse --json`` (docs/json.md), with provenance."""
        doc: dict[str, object] = {
            "run": self.run,
            "reason": self.reason or None,
            "pcd": {"t1_s": self.pcd.t1_s, "t2_s": self.pcd.t2_s, "k": self.pcd.k},
            "pcd_source": self.pcd_source,
        }
        if self.result is not None:
            doc.update(self.result.to_dict())
        else:
            doc.update(
                {
                    "without_pcd": None,
                    "with_pcd": None,
                    "suppression_ratio": None,
                    "compensators": [],
                    "best": None,
                    "best_reason": None,
                }
            )
        p = self.pilot
        doc.update(
            {
                "prevented": self.prevented,
                "rate_limit_per_s": self.rate_limit_per_s,
                "loop_unit": self.loop_unit,
                "task": self.task,
                "pilot_window_s": None if self.pilot_window_s is None else list(self.pilot_window_s),
                "pilot": None
                if p is None
                else {"kp": p.kp, "tl_s": p.tl_s, "ti_s": p.ti_s, "tau_s": p.tau_s},
                "pilot_source": self.pilot_source,
                "pilot_point": None if self.pilot_point is None else self.pilot_point.to_dict(),
                "episode": None if self.episode is None else self.episode.to_dict(),
                "split_at_surface": self.split_at_surface,
                "remnant_std": self.remnant_std,
                "log_start_s": self.log_start_s,
                "notes": list(self.notes),
            }
        )
        return doc


def choose_pilot(
    overall: PilotModelFit | None,
    windows: tuple[PilotModelFit, ...],
    episodes: tuple[Episode, ...],
) -> list[PilotModelFit]:
    """Candidate pilot fits to replay, best first.

    The sliding-window fits that overlap the worst episode (most overlap first, usable VAF), then
    the whole-window fit; only the whole-window fit without episodes.
    """
    out: list[PilotModelFit] = []
    if episodes and windows:
        worst = max(episodes, key=lambda e: e.overall_amplitude_deg)

        def overlap(w: PilotModelFit) -> float:
            a, b = w.window_s
            return max(0.0, min(b, worst.end_s) - max(a, worst.start_s))

        ranked = sorted(windows, key=lambda w: (overlap(w), w.vaf), reverse=True)
        out = [w for w in ranked if overlap(w) > 0 and math.isfinite(w.vaf) and w.vaf >= 0.2]
    if overall is not None:
        out.append(overall)
    return out


def _mismatch(prediction: WhatIfPrediction, episode: Episode) -> float:
    """How far the replay without the PCD is from the observed episode (log amplitude and frequency)."""
    if prediction.result is None:
        return math.inf
    v = prediction.result.without_pcd.verdict
    if not v.pio:
        return math.inf
    rep = prediction.episode
    if rep is not None:
        amp, f = rep.without_pcd_amplitude_deg, rep.without_pcd_frequency_rad_s
    else:
        amp, f = v.amplitude_deg, v.frequency_rad_s
    if not (amp > 0 and math.isfinite(amp)):
        return math.inf
    f = f if math.isfinite(f) and f > 0 else episode.overall_frequency_rad_s
    return abs(math.log(amp / episode.overall_amplitude_deg)) + abs(
        math.log(f / episode.overall_frequency_rad_s)
    )


def _rate_limit(
    saturation: SaturationReport | None,
    loop_unit: str,
    stick_full_scale_rad: float,
    notes: list[str],
) -> float | None:
    if saturation is None or saturation.rate_limit_per_s is None:
        notes.append("no rate limit was found or given: the replay has none.")
        return None
    rate = saturation.rate_limit_per_s
    if saturation.unit == loop_unit:
        return rate
    if saturation.unit == "rad" and loop_unit == "1":
        notes.append(
            f"the rate limit (rad/s) was converted to the normalised stick with a full scale of "
            f"{math.degrees(stick_full_scale_rad):g} deg."
        )
        return rate / stick_full_scale_rad
    notes.append(
        f"the rate limit (normalised/s) was converted to rad/s with a full scale of "
        f"{math.degrees(stick_full_scale_rad):g} deg."
    )
    return rate * stick_full_scale_rad


@dataclass(frozen=True)
class _Loop:
    """The replayed vehicle side of the loop, in the loop's units."""

    vehicle: VehicleConfig
    actuator: ActuatorConfig
    unit: str
    #: loop units per pilot-fit stick unit (the actuator's gain where split, else 1)
    scale: float
    split: bool


def _loop(
    record: LogRecord,
    vehicle: VehicleModelFit,
    saturation: SaturationReport | None,
    stick_sign: float,
    stick_full_scale_rad: float,
    notes: list[str],
) -> _Loop:
    path = vehicle.surface_path
    if path is not None and (saturation is None or saturation.signal == path.surface_signal):
        gain = path.actuator.gain * stick_sign
        sig = record.signals.get(path.surface_signal)
        unit = saturation.unit if saturation is not None else (sig.unit if sig is not None else "1")
        rate = None if saturation is None else saturation.rate_limit_per_s
        if rate is None:
            notes.append("no rate limit was found or given: the replay has none.")
        sign = 1.0 if gain > 0 else -1.0
        return _Loop(
            vehicle=replace(
                path.airframe.vehicle.scaled(sign),
                delay_s=max(path.actuator.delay_s, 0.0) + max(path.airframe.delay_s, 0.0),
            ),
            actuator=ActuatorConfig(
                time_constant_s=max(path.actuator.time_constant_s, _TRANSPARENT_ACTUATOR_S / 10),
                rate_limit_rad_s=rate,
            ),
            unit=unit,
            scale=abs(gain),
            split=True,
        )
    unit = "1" if vehicle.input_signal.startswith("stick") or "cmd" in vehicle.input_signal else "rad"
    sig = record.signals.get(vehicle.input_signal)
    if sig is not None:
        unit = sig.unit
    rate = _rate_limit(saturation, unit, stick_full_scale_rad, notes)
    tau_act = vehicle.actuator.time_constant_s if vehicle.actuator is not None else None
    if tau_act is None or not (math.isfinite(tau_act) and tau_act > 0):
        tau_act = _TRANSPARENT_ACTUATOR_S
        notes.append(
            "no separate actuator fit: the vehicle fit holds the actuator's lag; a fast first-order "
            f"actuator ({_TRANSPARENT_ACTUATOR_S * 1000:.0f} ms) only carries the rate limit."
        )
    return _Loop(
        vehicle=replace(vehicle.vehicle.scaled(stick_sign), delay_s=max(vehicle.delay_s, 0.0)),
        actuator=ActuatorConfig(time_constant_s=tau_act, rate_limit_rad_s=rate),
        unit=unit,
        scale=1.0,
        split=False,
    )


def _with_travel_limit(
    loop: _Loop,
    record: LogRecord,
    stick_name: str,
    window_s: tuple[float, float],
    notes: list[str],
) -> _Loop:
    """``loop`` with the stick's travel limit, where the log shows the stick held at a stop
    (:mod:`pio_inspect.identify.travel`), as a position limit of the replayed surface."""
    stick = record.signals.get(stick_name)
    if stick is None:
        return loop
    sel = (stick.time_s >= window_s[0]) & (stick.time_s <= window_s[1])
    stops = travel_limit(stick.values[sel])
    if stops is None:
        return loop
    limit = stops.half_travel * loop.scale
    if not (math.isfinite(limit) and limit > 0):
        return loop
    where = " and ".join(f"{v:.3g}" for v in (stops.low, stops.high) if v is not None)
    notes.append(
        f"the stick sat at its stop ({where}) {100 * stops.held_share:.0f}% of the window: the "
        f"replay limits the surface to +-{limit:.3g} ({loop.unit}) from its centre, the stop's "
        "travel through the actuator."
    )
    act = loop.actuator
    if act.position_limit_rad is not None:
        limit = min(limit, act.position_limit_rad)
    return replace(loop, actuator=replace(act, position_limit_rad=limit))


def _axis_names(target_name: str) -> tuple[str, str]:
    """Stick and attitude names of the axis whose target is ``target_name``."""
    axis = target_name.removesuffix("_target")
    return f"stick_{axis}", axis


@dataclass(frozen=True)
class _Flown:
    """The log over a stretch, as the pilot saw it: error and stick on one grid."""

    grid: Grid
    error: FloatArray
    reference: FloatArray
    stick: FloatArray
    attitude: FloatArray
    regulation: bool


def _flown(
    record: LogRecord, target_name: str, start_s: float, end_s: float, stick_sign: float
) -> _Flown | None:
    """Error (target or regulation reference minus attitude) and the signed stick, or None."""
    stick_name, att_name = _axis_names(target_name)
    if stick_name not in record.signals or att_name not in record.signals:
        return None
    names = [stick_name, att_name]
    target = record.signals.get(target_name)
    use_target = False
    if target is not None:
        sel = (target.time_s >= start_s) & (target.time_s <= end_s) & np.isfinite(target.values)
        use_target = bool(np.count_nonzero(sel) >= 10 and float(np.ptp(target.values[sel])) > 1e-4)
    if use_target:
        names.append(target_name)
    try:
        grid = common_grid(
            {n: record.signals[n] for n in names},
            start_s=start_s,
            end_s=end_s,
            max_rate_hz=_GRID_RATE_HZ,
            min_duration_s=10.0,
        )
    except GridError:
        return None
    att = grid.values[att_name]
    if use_target:
        ref = grid.values[target_name]
        err = ref - att
    else:
        err = regulation_error(att, grid.dt_s)
        ref = att + err
    return _Flown(grid, err, ref, stick_sign * grid.values[stick_name], att, not use_target)


def episode_pilot(
    record: LogRecord,
    *,
    base: PilotModelFit,
    episode: Episode,
    window_s: tuple[float, float],
    target_name: str,
    stick_sign: float,
    vehicle: VehicleModelFit | None = None,
) -> tuple[PilotModelFit, EpisodeResponse] | None:
    """``base`` with gain and delay pinned to the describing function measured in ``episode``.

    The point is taken from the stick and the error (target, else the regulation reference, minus
    attitude) over the episode; the pinned model keeps ``base``'s lead-lag pair. Its ``std`` and
    ``covariance`` carry the point's uncertainty (gain and delay only), its VAF is over the
    episode. None where the point cannot be measured to 20% or no delay in the fits' bounds
    reproduces it.
    """
    a = max(window_s[0], episode.start_s - _LEAD_IN_S)
    b = min(window_s[1], episode.end_s + _DF_MARGIN_S)
    flown = _flown(record, target_name, a, b, stick_sign)
    if flown is None:
        return None
    t = flown.grid.time_s
    span = (max(episode.start_s, float(t[0])), min(episode.end_s, float(t[-1])))
    try:
        point = episode_response(t, flown.error, flown.stick, episode.overall_frequency_rad_s, span)
    except ValueError:
        return None
    params = pin_pilot(base.params, point)
    if params is None:
        return None
    w = point.frequency_rad_s
    rel = point.gain_std / point.gain
    kp_sd = rel * params.kp
    tau_sd = math.radians(point.phase_std_deg) / w
    cov = np.zeros((4, 4))
    cov[0, 0], cov[3, 3] = kp_sd**2, tau_sd**2
    sel = (t >= span[0]) & (t <= span[1])
    centred = flown.error - flown.error.mean()
    stops = travel_limit(flown.stick[sel])
    gain_note = ""
    if stops is not None:
        # the describing function is the clipped pilot's; the replay has the stop, so it needs the
        # pilot's own gain: the least-squares gain over the samples off the stop
        params, gain_note = _gain_off_stops(params, stops, centred, flown.stick, sel, flown.grid.dt_s)
        kp_sd = rel * params.kp
        cov[0, 0] = kp_sd**2
    model = simulate_pilot(params, centred, flown.grid.dt_s)
    offset = float(np.mean(flown.stick[sel] - model[sel]))
    flown_model = model[sel] + offset
    if stops is not None:
        flown_model = stops.clip(flown_model)
    fit = replace(
        base,
        params=params,
        std=PilotParams(kp_sd, 0.0, 0.0, tau_sd),
        covariance=tuple(tuple(float(v) for v in row) for row in cov),
        vaf=vaf(flown.stick[sel], flown_model),
        window_s=span,
        notes=(
            *base.notes,
            timed(
                f"gain and delay pinned to the describing function measured in the episode at "
                f"{w:.2f} rad/s: |Wp| {point.gain:.3g} ± {point.gain_std:.2g}, phase "
                f"{point.phase_deg:.0f} ± {point.phase_std_deg:.1f} deg (lead-lag pair of the ",
                TimeMark(*base.window_s, digits=0),
                f" fit kept){gain_note}.",
            ),
        ),
    )
    if vehicle is not None:
        fit = fit.with_loop(*loop_margins(params, vehicle.vehicle.scaled(stick_sign)))
    return fit, point


#: The gain off the stops is taken only where at least this share of the episode is off them. [-]
_MIN_OFF_STOP_SHARE = 0.2


def _gain_off_stops(
    params: PilotParams,
    stops: TravelLimit,
    error: FloatArray,
    stick: FloatArray,
    sel: np.ndarray,
    dt_s: float,
) -> tuple[PilotParams, str]:
    """``params`` with the gain that fits the stick where it is off its stops (least squares with
    an offset, the pinned lead-lag and delay), and a note; ``params`` unchanged where too few
    samples are off the stops or the gain is not positive."""
    free = sel & stops.off_stops(stick)
    n_sel = int(np.count_nonzero(sel))
    if n_sel == 0 or np.count_nonzero(free) < _MIN_OFF_STOP_SHARE * n_sel:
        return params, ""
    shape = simulate_pilot(replace(params, kp=1.0), error, dt_s)
    design = np.column_stack([shape[free], np.ones(int(np.count_nonzero(free)))])
    kp = float(np.linalg.lstsq(design, stick[free], rcond=None)[0][0])
    if not (math.isfinite(kp) and kp > 0):
        return params, ""
    share = 100 * (1 - np.count_nonzero(free) / n_sel)
    note = (
        f"; the stick sat at its stop {share:.0f}% of the episode, so the gain, {params.kp:.3g} "
        f"from the describing function of the clipped stick, is the {kp:.3g} that fits the "
        "samples off the stop (the replay has the stop)"
    )
    return replace(params, kp=kp), note


def measure_replayed_episode(
    run: SimulationResult,
    start_s: float,
    end_s: float,
    stick_full_scale: float,
    config: DetectConfig | None = None,
) -> tuple[float, float]:
    """Amplitude [deg] and frequency [rad/s] of a replayed span, measured as episodes are.

    The run's stick (times ``stick_full_scale``, to rad-equivalent) and pitch are measured by
    :func:`measure_span`. A diverged run gives an infinite amplitude.
    """
    if run.verdict.diverged:
        return math.inf, math.nan
    return measure_span(
        run.time_s, run.pilot_out_rad * stick_full_scale, run.pitch_rad, start_s, end_s, config
    )


def measure_span(
    time_s: FloatArray,
    stick_rad: FloatArray,
    attitude_rad: FloatArray,
    start_s: float,
    end_s: float,
    config: DetectConfig | None = None,
) -> tuple[float, float]:
    """Amplitude [deg] and frequency [rad/s] of ``start_s``-``end_s``, measured as episodes are.

    The stick (rad-equivalent) and the attitude, on a uniform grid ``time_s``, go through the
    detector's feature layer (:func:`pio_inspect.detect.features.compute_features`) at its grid
    rate; the amplitude is the 90th percentile of the band-passed attitude's instantaneous
    amplitude over the span, the frequency the median frequency of the half-cycles whose middle
    lies in it. NaN where they cannot be measured. (Used for the replays, and for sessions flown
    in JSBSim to compare with them.)
    """
    cfg = config or DetectConfig()
    if time_s.size < 2:
        return math.nan, math.nan
    stride = max(round(1.0 / (cfg.grid_rate_hz * float(time_s[1] - time_s[0]))), 1)
    t = time_s[::stride]
    feats = compute_features(
        SampledSignal(t, stick_rad[::stride]), SampledSignal(t, attitude_rad[::stride]), cfg
    )
    if isinstance(feats, str):
        return math.nan, math.nan
    sel = (feats.time_s >= start_s) & (feats.time_s <= end_s)
    if not np.any(sel):
        return math.nan, math.nan
    amp = math.degrees(float(np.percentile(feats.response_amplitude_rad[sel], 90)))
    hc = feats.half_cycles
    mid = 0.5 * (hc.start_s + hc.end_s)
    hs = (mid >= start_s) & (mid <= end_s)
    freq = float(np.median(hc.frequency_rad_s[hs])) if np.any(hs) else math.nan
    return amp, freq


def _judged(
    compensator: Compensator,
    run: SimulationResult,
    without: SimulationResult,
    t_ep: float,
    total: float,
    scale: float,
    a0: float,
    options: VerdictOptions,
    note: str,
    entry: str,
) -> CompensatorRun:
    """One corrector's run in a re-flown episode: measured as the detector measures, and judged
    by the episode rule (module docstring); the tracking error ratio is over the lead-in."""
    a1, f1 = measure_replayed_episode(run, t_ep, total, scale)
    # a PIO unless the episode it flies is at most half the one without a corrector; the growth
    # ratio of a remnant-driven run is left out of it
    if math.isfinite(a0) and a0 > 0 and not math.isnan(a1):
        big = run.verdict.amplitude_deg >= options.amplitude_threshold_deg
        pio = big and not (a1 <= PCD_PIO_SHARE * a0)
        run = replace(run, verdict=replace(run.verdict, pio=bool(pio or run.verdict.diverged)))
    if math.isfinite(a1) and math.isfinite(f1):
        run = replace(run, verdict=replace(run.verdict, amplitude_deg=a1, frequency_rad_s=f1))
    return CompensatorRun(
        compensator=compensator,
        run=run,
        amplitude_deg=a1,
        frequency_rad_s=f1,
        suppression_ratio=suppression_ratio(a0, a1),
        tracking_error_ratio=tracking_error_ratio(without, run, (0.0, t_ep)),
        note=note,
        entry=entry,
    )


def _replay_episode(
    record: LogRecord,
    loop: _Loop,
    p: PilotParams,
    correctors: tuple[Corrector, ...],
    worst: Episode,
    window_s: tuple[float, float],
    target_name: str,
    stick_sign: float,
    forcing_rad_s: tuple[float, ...],
    stick_full_scale: float,
) -> tuple[TimedText, WhatIfResult, ReplayedEpisode, float, float] | None:
    """Re-fly the worst episode with the log's remnant (module docstring), or None.

    Returns the task, the runs, the replayed episode, the remnant's standard deviation and the log
    time of the runs' start. [-, -, -, loop units, s]
    """
    a = max(window_s[0], worst.start_s - _LEAD_IN_S)
    b = min(window_s[1], worst.end_s)
    flown = _flown(record, target_name, a, b, stick_sign)
    if flown is None:
        return None
    t = flown.grid.time_s
    if t[0] > worst.start_s - 2 * 2 * math.pi / worst.overall_frequency_rad_s or t[-1] < b - 1.0:
        return None  # the stretch the grid found does not hold the lead-in and the episode
    rel = t - t[0]
    t_ep = float(worst.start_s - t[0])
    remnant = flown.stick - simulate_pilot(p, flown.error, flown.grid.dt_s)
    remnant = remnant - float(np.mean(remnant))
    sim_t = np.arange(0.0, float(t[-1] - t[0]), _DT_S)
    target = np.interp(sim_t, rel, flown.reference) - float(flown.attitude[0])
    injected = np.ascontiguousarray(loop.scale * np.interp(sim_t, rel, remnant))
    total = float(sim_t[-1])
    final = min(0.5, max(0.5 * (total - t_ep) / total, 0.05))
    options = VerdictOptions(
        final_fraction=final,
        notch_rad_s=tuple(w for w in forcing_rad_s if 0 < w < 0.5 * math.pi / _DT_S),
    )
    config = _config(loop, p, total)

    def run(compensator: Compensator | None) -> SimulationResult:
        inputs = prepare(
            config,
            compensator=compensator,
            use_pcd=False,
            dt_s=_DT_S,
            target_rad=target,
            verdict_options=options,
        )
        return run_prepared(replace(inputs, remnant=injected))

    without = run(None)
    scale = stick_full_scale / loop.scale if loop.unit == "1" else 1.0 / loop.scale
    a0, f0 = measure_replayed_episode(without, t_ep, total, scale)
    runs = tuple(
        _judged(
            c.compensator, run(c.compensator), without, t_ep, total, scale, a0, options, c.note, c.name
        )
        for c in correctors
    )
    # the amplitudes and frequencies reported (and their ratio) are the replayed episode's, measured
    # as the detector measured the observed one, so that they compare with it
    if math.isfinite(a0) and a0 > 0:
        without = replace(
            without, verdict=replace(without.verdict, amplitude_deg=a0, frequency_rad_s=f0)
        )
    pcd_run = next((r for r in runs if r.name == "pcd"), None)
    replayed = ReplayedEpisode(
        window_s=(worst.start_s, worst.end_s),
        observed_amplitude_deg=worst.overall_amplitude_deg,
        observed_frequency_rad_s=worst.overall_frequency_rad_s,
        without_pcd_amplitude_deg=a0,
        without_pcd_frequency_rad_s=f0,
        with_pcd_amplitude_deg=None if pcd_run is None else pcd_run.amplitude_deg,
        with_pcd_frequency_rad_s=None if pcd_run is None else pcd_run.frequency_rad_s,
    )
    kind = "regulation reference" if flown.regulation else "log target"
    task = timed(f"{kind} ", TimeMark(float(t[0]), float(t[-1]), 0), " with the log's remnant")
    # the episode was observed: the replay flies it (its reproduction is checked by the caller)
    best, why = choose_best(runs, bool(without.verdict.pio) or math.isfinite(a0))
    result = WhatIfResult(
        without_pcd=without,
        runs=runs,
        baseline_amplitude_deg=a0,
        baseline_frequency_rad_s=f0,
        best=best,
        best_reason=why,
    )
    return task, result, replayed, float(np.std(injected)), float(t[0])


def _config(loop: _Loop, p: PilotParams, duration_s: float) -> ModelConfig:
    """The replayed loop as a model configuration (pilot gain in the loop's units)."""
    return ModelConfig(
        vehicle=loop.vehicle,
        actuator=loop.actuator,
        pilot=PilotConfig(kp=loop.scale * p.kp, tl_s=p.tl_s, ti_s=p.ti_s, tau_s=p.tau_s),
        input=InputConfig(duration_s=duration_s),
    )


def _task(
    record: LogRecord, target_name: str, window_s: tuple[float, float], episodes: tuple[Episode, ...]
) -> tuple[TimedText, dict[str, Any], float | None]:
    """The replay from rest, without remnant: the log's target (from ``_LEAD_IN_S`` before the
    worst episode to its end; the whole window without episodes), else a step as large as the
    worst episode (1 deg without episodes). The third item is the log time of the replay's start
    (None for the step). [s]"""
    target = record.signals.get(target_name)
    a, b = window_s
    if episodes:
        worst = max(episodes, key=lambda e: e.overall_amplitude_deg)
        a, b = max(a, worst.start_s - _LEAD_IN_S), min(b, worst.end_s)
    if target is not None:
        sel = (target.time_s >= a) & (target.time_s <= b)
        t = target.time_s[sel]
        v = target.values[sel]
        ok = np.isfinite(v)
        if np.count_nonzero(ok) >= 10 and float(np.ptp(v[ok])) > 1e-4 and t[-1] - t[0] >= 10.0:
            grid = np.arange(0.0, t[-1] - t[0], _DT_S)
            series = np.interp(grid + t[0], t[ok], v[ok])
            task = timed("log target ", TimeMark(a, b, 0))
            return task, {"target_rad": series - series[0]}, float(t[0])
    amp_deg = max((e.overall_amplitude_deg for e in episodes), default=1.0)
    amp_deg = min(max(amp_deg, 0.5), 20.0)
    step = {"target_rad": np.full(round(_STEP_DURATION_S / _DT_S) + 1, math.radians(amp_deg))}
    return timed(f"step {amp_deg:.2g} deg"), step, None


def predict_whatif(
    record: LogRecord,
    *,
    pilot: PilotModelFit | None,
    vehicle: VehicleModelFit | None,
    saturation: SaturationReport | None,
    episodes: tuple[Episode, ...],
    window_s: tuple[float, float],
    target_name: str,
    stick_full_scale_rad: float,
    pcd: PCDConfig | Literal["optimise"] | None = None,
    pcd_source: PCDSource = "option",
    stick_sign: float = 1.0,
    pilot_source: PilotSource = "fit",
    pilot_point: EpisodeResponse | None = None,
    correctors: Sequence[str] = CORRECTOR_NAMES,
) -> WhatIfPrediction:
    """Replay the identified loop without and with each of ``correctors`` (module docstring).

    ``pcd`` is the ``pcd`` entry's corrector (None: the paper's; ``"optimise"``: the
    ``pcd_optimised`` one, found once for both entries).

    Raises
    ------
    AnalysisError
        When the pilot or vehicle model is missing (the message says which), or the replayed
        configuration is invalid.
    """
    if pilot is None or vehicle is None:
        which = " and ".join(
            n for n, m in (("pilot model", pilot), ("vehicle model", vehicle)) if m is None
        )
        raise AnalysisError(f"no what-if: the log gave no {which} to replay.")
    notes: list[str] = []
    loop = _loop(record, vehicle, saturation, stick_sign, stick_full_scale_rad, notes)
    loop = _with_travel_limit(loop, record, _axis_names(target_name)[0], window_s, notes)
    if loop.split:
        where = ", the rate limit on the actuator's output" if loop.actuator.rate_limit_rad_s else ""
        notes.append(
            "the actuator (stick to surface: lag and delay) and the airframe (surface to rate) "
            f"are replayed separately{where}."
        )
    p = pilot.params
    loop_config = _config(loop, p, 60.0)
    names = tuple(correctors)
    optimised: PCDConfig | None = None
    if pcd == "optimise" or (pcd_source == "optimiser" and pcd is None):
        names = names if "pcd" in names else ("pcd", *names)
    if pcd == "optimise" or "pcd_optimised" in names:
        optimised = optimised_pcd(loop_config)
    if pcd == "optimise":
        if optimised is None:
            notes.append("the optimiser found no PCD; the paper's is replayed.")
            pcd, pcd_source = PAPER_PCD, "paper"
        else:
            pcd, pcd_source = optimised, "optimiser"
    elif pcd is None:
        pcd, pcd_source = PAPER_PCD, "paper"
    try:
        pcd_note = {"paper": "the paper's", "optimiser": "eq. (5)'s (--pcd optimise)"}.get(
            pcd_source, "given (--pcd)"
        )
        built, corrector_notes = build_correctors(
            names, loop_config, pcd=pcd, optimised=optimised, pcd_note=pcd_note
        )
    except ValueError as exc:
        raise AnalysisError(f"no what-if: the correctors cannot be set up ({exc}).") from exc
    notes.extend(corrector_notes)
    worst = max(episodes, key=lambda e: e.overall_amplitude_deg) if episodes else None
    replayed: ReplayedEpisode | None = None
    remnant_std = 0.0
    log_start: float | None = None
    try:
        flown = None
        if worst is not None:
            flown = _replay_episode(
                record,
                loop,
                p,
                built,
                worst,
                window_s,
                target_name,
                stick_sign,
                pilot.forcing_rad_s,
                stick_full_scale_rad,
            )
        if flown is not None:
            task, result, replayed, remnant_std, log_start = flown
        else:
            if worst is not None:
                notes.append(
                    "the episode's stretch of the log could not be put on one grid: the replay "
                    "runs the whole window from rest, without remnant."
                )
            task, options, log_start = _task(record, target_name, window_s, episodes)
            config = _config(loop, p, (options["target_rad"].size - 1) * _DT_S)
            result = whatif(config, compensators=built, dt_s=_DT_S, **options)
    except (ValueError, ConfigError) as exc:
        raise AnalysisError(f"no what-if: the identified loop cannot be simulated ({exc}).") from exc
    if pilot_source == "episode" and pilot_point is not None:
        pt = pilot_point
        notes.insert(
            0,
            f"pilot replayed: Kp {p.kp:.3g} /rad, TL {p.tl_s:.2f} s, TI {p.ti_s:.2f} s, tau {p.tau_s:.3f} s; "
            f"gain and delay from its describing function in the episode at "
            f"{pt.frequency_rad_s:.2f} rad/s (|Wp| {pt.gain:.3g} ± {pt.gain_std:.2g}, phase "
            f"{pt.phase_deg:.0f} ± {pt.phase_std_deg:.1f} deg), which the forcing lines cannot "
            "give inside a PIO.",
        )
    if replayed is not None:
        notes.append(
            "the amplitudes and frequencies above are those of the replayed episode, measured as the "
            f"detector measured the observed one ({replayed.observed_amplitude_deg:.2g} deg at "
            f"{replayed.observed_frequency_rad_s:.2f} rad/s), so they compare with it."
        )
    if episodes and not result.without_pcd.verdict.pio:
        notes.append(
            "the replay without the PCD shows no PIO although the log has one: the identified "
            "pilot or vehicle does not reproduce the flight, so the predicted suppression is not "
            "to be trusted."
        )
    assert not isinstance(pcd, str)
    return WhatIfPrediction(
        pcd=pcd,
        pcd_source=pcd_source,
        rate_limit_per_s=loop.actuator.rate_limit_rad_s,
        loop_unit=loop.unit,
        task=str(task),
        task_timed=task,
        pilot_window_s=pilot.window_s,
        result=result,
        notes=tuple(notes),
        pilot=p,
        pilot_source=pilot_source,
        pilot_point=pilot_point,
        episode=replayed,
        split_at_surface=loop.split,
        remnant_std=remnant_std,
        log_start_s=log_start,
    )


def optimised_pcd(config: ModelConfig) -> PCDConfig | None:
    """The PCD of eq. (5) with T1, T2 free for the replayed loop's vehicle and actuator (its rate
    limit included), or None (:func:`pio_inspect.whatif.correctors.optimised_pcd`)."""
    from .correctors import optimised_pcd as _optimised

    return _optimised(config)


def refusal_before_replay(pilot: PilotModelFit | None, overall: PilotModelFit | None) -> str | None:
    """Why the what-if must not speak from this pilot fit, or None (module docstring).

    ``pilot`` is the fit to be replayed, ``overall`` the whole-window fit (None: refused).
    """
    if overall is None or pilot is None:
        return "the pilot fit was refused (see the pilot model's note), so there is no pilot to replay"
    fit = pilot
    if fit.confidence == "low" and not (math.isfinite(fit.vaf) and fit.vaf >= MIN_PILOT_VAF):
        return (
            f"the pilot fit replayed is of low confidence and explains only {100 * fit.vaf:.0f}% of "
            f"the stick (VAF under {100 * MIN_PILOT_VAF:.0f}%): a replay of it would not be evidence"
        )
    lo, hi = TAU_BOUNDS_S
    tau = fit.params.tau_s
    if tau <= lo + 1e-4 or tau >= hi - 1e-4:
        return (
            f"the pilot's fitted delay sits at a bound of the fit ({tau:.3g} s in {lo:g}-{hi:g} s): "
            "the data do not pin down the loop's phase, so a replay would not be evidence"
        )
    return None


def reproduction_refusal(prediction: WhatIfPrediction, episode: Episode) -> str | None:
    """Why a replay that does not fly the observed episode must not speak, or None.

    The replay without a corrector must give the episode's amplitude within a factor
    :data:`MAX_AMPLITUDE_FACTOR` and its frequency within :data:`MAX_FREQUENCY_ERROR`.
    """
    res = prediction.result
    if res is None:
        return None
    rep = prediction.episode
    v = res.without_pcd.verdict
    if rep is not None:
        amp, freq = rep.without_pcd_amplitude_deg, rep.without_pcd_frequency_rad_s
    else:
        amp, freq = v.amplitude_deg, v.frequency_rad_s
    # the whole episode's measures (the replay is measured over the episode), where it has them
    obs_a = float(getattr(episode, "overall_amplitude_deg", episode.amplitude_deg))
    obs_f = float(getattr(episode, "overall_frequency_rad_s", episode.frequency_rad_s))
    head = f"the replay without a corrector does not reproduce the observed episode ({obs_a:.2g} deg at {obs_f:.2f} rad/s)"
    if v.diverged or math.isinf(amp):
        return f"{head}: it diverges"
    if not (math.isfinite(amp) and amp > 0):
        return f"{head}: it flies no measurable oscillation"
    ratio = amp / obs_a
    if not (1 / MAX_AMPLITUDE_FACTOR <= ratio <= MAX_AMPLITUDE_FACTOR):
        return (
            f"{head}: it flies {amp:.2g} deg, {ratio:.2g} times the observed amplitude (beyond "
            f"a factor {MAX_AMPLITUDE_FACTOR:g})"
        )
    if not (math.isfinite(freq) and abs(freq / obs_f - 1) <= MAX_FREQUENCY_ERROR):
        return (
            f"{head}: it oscillates at {freq:.2f} rad/s, off by more than "
            f"{100 * MAX_FREQUENCY_ERROR:.0f}%"
        )
    return None


def detect_and_replay(
    record: LogRecord,
    *,
    axis: str,
    window_s: tuple[float, float],
    config: DetectConfig,
    pilot: PilotModelFit | None,
    pilot_windows: tuple[PilotModelFit, ...],
    vehicle: VehicleModelFit | None,
    saturation: SaturationReport | None,
    pcd: PCDConfig | Literal["optimise"] | None,
    replay: bool = True,
    correctors: Sequence[str] = CORRECTOR_NAMES,
) -> tuple[DetectionResult, WhatIfPrediction | None, tuple[str, ...]]:
    """The detection stage of ``analyse`` and its what-if replay (refused, ``run`` false, where
    the evidence does not carry it: module docstring).

    Returns
    -------
    (detection, what-if or None, notes for the diagnostics)
    """
    notes: list[str] = []
    sign: float | None = None
    if vehicle is not None and vehicle.input_signal == f"stick_{axis}" and vehicle.den[-1]:
        dc = vehicle.num[-1] / vehicle.den[-1]
        sign = -1.0 if dc < 0 else 1.0
    detection = detect_in_record(
        record,
        axis=axis,
        config=config,
        start_s=window_s[0],
        end_s=window_s[1],
        saturation_intervals_s=None if saturation is None else saturation.intervals_s,
        stick_sign=sign,
    )
    if not detection.supported:
        notes.append(f"detection: not possible, {detection.reason}.")
    elif detection.reason:
        notes.append(f"detection: {detection.reason}.")
    if not replay:
        return detection, None, tuple(notes)
    candidates = choose_pilot(pilot, pilot_windows, detection.episodes)
    worst = (
        max(detection.episodes, key=lambda e: e.overall_amplitude_deg) if detection.episodes else None
    )
    point: EpisodeResponse | None = None
    pilot_source: PilotSource = "fit"
    stick_sign = 1.0 if sign is None else sign
    if worst is not None and candidates:
        # the lead-lag pair of the whole-window fit (most data), else of the best window
        base = pilot if pilot is not None else candidates[0]
        pinned = episode_pilot(
            record,
            base=base,
            episode=worst,
            window_s=window_s,
            target_name=f"{axis}_target",
            stick_sign=stick_sign,
            vehicle=vehicle,
        )
        if pinned is not None:
            candidates, point, pilot_source = [pinned[0]], pinned[1], "episode"
        else:
            notes.append(
                "what-if: the pilot's describing function could not be measured in the episode "
                "(too short, or too weak against the remnant); the sliding-window fits are replayed."
            )
    source: PCDSource = "option"
    paper_or_given: PCDConfig = PAPER_PCD if not isinstance(pcd, PCDConfig) else pcd
    if pcd is None:
        source = "paper"
    early = refusal_before_replay(candidates[0] if candidates else None, pilot)
    if early is None and vehicle is None:
        early = "the log gave no vehicle model to replay"
    if early is not None:
        notes.append(f"what-if: not run, {early}.")
        return (
            detection,
            WhatIfPrediction(pcd=paper_or_given, pcd_source=source, run=False, reason=early),
            tuple(notes),
        )
    common: dict[str, Any] = {
        "vehicle": vehicle,
        "saturation": saturation,
        "episodes": detection.episodes,
        "window_s": window_s,
        "target_name": f"{axis}_target",
        "stick_full_scale_rad": config.stick_full_scale_rad,
        "stick_sign": stick_sign,
        "pilot_source": pilot_source,
        "pilot_point": point,
    }
    best_fit: PilotModelFit | None = None
    best: WhatIfPrediction | None = None
    best_score = math.inf
    failure = ""
    if len(candidates) > 1 and worst is not None:
        # choose the pilot fit by the baseline alone (no corrector runs), then replay the correctors
        for cand in candidates:
            try:
                prediction = predict_whatif(
                    record, pilot=cand, pcd=paper_or_given, correctors=(), **common
                )
            except AnalysisError as exc:
                failure = str(exc)
                continue
            score = _mismatch(prediction, worst)
            if best is None or score < best_score:
                best, best_score, best_fit = prediction, score, cand
        if best is not None:
            notes.append(
                f"what-if: of {len(candidates)} pilot fits, the one whose replay without the PCD comes "
                "closest to the observed episode (amplitude and frequency) was replayed."
            )
    else:
        best_fit = candidates[0]
    if best_fit is not None:
        try:
            best = predict_whatif(
                record, pilot=best_fit, pcd=pcd, pcd_source=source, correctors=correctors, **common
            )
        except AnalysisError as exc:
            failure, best = str(exc), None
    if best is None:
        # the failure reads "no what-if: <why>"; the note says "what-if: not run, <why>"
        why = failure.removeprefix("no what-if: ").rstrip(".")
        notes.append(f"what-if: not run, {why}.")
        return (
            detection,
            WhatIfPrediction(pcd=paper_or_given, pcd_source=source, run=False, reason=why),
            tuple(notes),
        )
    if worst is not None:
        late = reproduction_refusal(best, worst)
        if late is not None:
            notes.append(f"what-if: not run, {late}.")
            return detection, best.refuse(late), tuple(notes)
    return detection, best, tuple(notes)
