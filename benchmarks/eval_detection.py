"""Labelled detection benchmark: generate simulated sessions, label them from the simulation, score.

One command regenerates the table in docs/detection.md (between its ``eval-table`` markers)::

    python benchmarks/eval_detection.py --calibrate --write-docs

``--calibrate`` searches the thresholds on the calibration half (the shipped defaults are its
result); without it the defaults are scored. ``--cache PATH`` keeps the generated sessions.

Sessions (seeded, deterministic): random vehicles (the paper's UAV and second-order short-period
variants with their own delay), McRuer pilots across the crossover ranges, actuators with and
without a rate limit (and a position limit), remnant levels, tracking tasks (multi-sine, random
steps, hold) and log sample rates from 10 to 250 Hz, with a pilot gain that rises from a calm level
to a final level placed relative to the loop's critical gain (well below, just below, just above,
well above the linear stability boundary), some with the paper's PCD in the loop.

Truth comes from the simulator, never from a detector (docs/detection.md gives the details):
self-sustained PIO from frozen-task continuations at probe times (identical history, same remnant;
at least ``PIO_AMPLITUDE_DEG`` left after 20 s), and amplified oscillation where the clean pitch's
band-passed amplitude is at least ``PIO_AMPLITUDE_DEG`` and ``AMPLIFICATION`` times the target's.
Sessions between the calm and PIO levels are marginal; PIOs starting in the last ``LATE_S`` are
late; both are counted and left out of the rates.

Scoring: even session indices calibrate, odd ones are held out. A PIO session is detected when an
episode overlaps one of its PIO windows (+-5 s); a non-PIO session with any episode is a false
alarm. Latency is the first such episode's start minus its window's start; the frequency error
compares its frequency with the clean pitch's zero-crossing frequency over the same stretch.
"""

from __future__ import annotations

import argparse
import functools
import io
import itertools
import math
import pickle
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy import signal as sps

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pio_inspect.config import (  # noqa: E402
    ActuatorConfig,
    InputConfig,
    ModelConfig,
    PCDConfig,
    PilotConfig,
    VehicleConfig,
)
from pio_inspect.detect import (  # noqa: E402
    DetectConfig,
    SampledSignal,
    compute_features,
    detect_on_features,
)
from pio_inspect.detect.features import Features  # noqa: E402
from pio_inspect.detect.scalogram import Scalogram, scalogram  # noqa: E402
from pio_inspect.sim import GainSchedule, Remnant, simulate  # noqa: E402

DEG = math.pi / 180.0
DT_S = 0.002
PROBE_S = 20.0
PROBE_STEP_S = 4.0
PIO_AMPLITUDE_DEG = 2.0
CALM_AMPLITUDE_DEG = 1.0
AMPLIFICATION = 3.0
AMPLIFIED_WINDOW_S = 4.0
AMPLIFIED_MIN_S = 4.0
LATE_S = 10.0
LOG_RATES_HZ = (10.0, 20.0, 25.0, 50.0, 100.0, 250.0)


@dataclass(frozen=True)
class Session:
    index: int
    config: ModelConfig
    use_pcd: bool
    kind: str  # the final-gain class, for the table
    task: str
    kc: float
    calm_factor: float
    final_factor: float
    switch_s: float
    ramp_s: float
    cut_s: float
    remnant: Remnant
    log_rate_hz: float
    target: np.ndarray


@dataclass(frozen=True)
class Truth:
    pio: bool
    marginal: bool
    onset_s: float
    windows_s: tuple[tuple[float, float], ...]
    amplitude_deg: float
    frequency_rad_s: float  # of the self-sustained oscillation at its onset (NaN if none)


@dataclass(frozen=True)
class Prepared:
    session: Session
    truth: Truth
    features: Features | None
    features_no_target: Features | None
    scalogram: Scalogram | None
    scalogram_no_target: Scalogram | None
    low: Features | None
    low_no_target: Features | None
    low_scalogram: Scalogram | None
    low_scalogram_no_target: Scalogram | None
    clean_time_s: np.ndarray
    clean_pitch_bp: np.ndarray
    sat_time_s: np.ndarray
    saturated: np.ndarray


# ----------------------------------------------------------------------------- generation
def _open_loop_unit(cfg: ModelConfig, w: np.ndarray) -> np.ndarray:
    """L(jw) / Kp: pilot shape, both delays, actuator, vehicle, integrator (no rate limit)."""
    s = 1j * w
    p = cfg.pilot
    pil = (p.tl_s * s + 1) / (p.ti_s * s + 1) * np.exp(-p.tau_s * s)
    act = 1.0 / (cfg.actuator.time_constant_s * s + 1)
    veh = np.polyval(cfg.vehicle.num, s) / np.polyval(cfg.vehicle.den, s)
    return np.asarray(pil * np.exp(-cfg.vehicle.delay_s * s) * act * veh / s)


def critical_gain(cfg: ModelConfig) -> float:
    """Kp at which the linear loop reaches the stability boundary (first -180 deg crossing)."""
    w = np.linspace(0.2, 30.0, 6000)
    L = _open_loop_unit(cfg, w)
    ph = np.unwrap(np.angle(L))
    k = int(np.flatnonzero(ph <= -math.pi)[0])
    return float(1.0 / abs(L[k]))


def _task(rng: np.random.Generator, t: np.ndarray) -> tuple[str, np.ndarray]:
    kind = rng.choice(["sines", "sines", "steps", "hold"])
    if kind == "sines":
        m = int(rng.integers(3, 7))
        freqs = np.sort(rng.uniform(0.2, 3.0, m))
        amps = rng.uniform(0.3, 1.0, m) / (1 + freqs) ** 1.5
        amps *= rng.uniform(1.0, 5.0) * DEG / np.sum(amps)
        ph = rng.uniform(0, 2 * math.pi, m)
        x = sum(a * np.sin(f * t + p) for a, f, p in zip(amps, freqs, ph, strict=True))
        return "multi-sine", np.asarray(x)
    if kind == "steps":
        x = np.zeros_like(t)
        tt = rng.uniform(3, 10)
        while tt < t[-1]:
            x[t >= tt] = rng.uniform(-6, 6) * DEG
            tt += rng.uniform(5, 15)
        return "steps", x
    return "hold", np.zeros_like(t)


def make_session(index: int, seed: int) -> Session:
    rng = np.random.default_rng([seed, index])
    if rng.random() < 0.3:
        vehicle = VehicleConfig(num=(29.1, 126.585), den=(1.0, 7.3, 25.6), delay_s=0.17)
    else:
        wn = rng.uniform(3.0, 8.0)
        zeta = rng.uniform(0.4, 0.8)
        z = rng.uniform(1.5, 6.0)
        dc = rng.uniform(3.0, 8.0)
        k = dc * wn * wn / z
        vehicle = VehicleConfig(
            num=(k, k * z), den=(1.0, 2 * zeta * wn, wn * wn), delay_s=rng.uniform(0.03, 0.25)
        )
    rate = None if rng.random() < 0.2 else rng.uniform(5.0, 40.0) * DEG
    actuator = ActuatorConfig(
        time_constant_s=rng.uniform(0.03, 0.1),
        rate_limit_rad_s=rate,
        position_limit_rad=rng.uniform(20.0, 30.0) * DEG,
    )
    pilot = PilotConfig(
        kp=1.0, tl_s=rng.uniform(0.1, 1.0), ti_s=rng.uniform(0.1, 1.0), tau_s=rng.uniform(0.1, 0.3)
    )
    use_pcd = rng.random() < 0.15
    pcd = PCDConfig(t1_s=0.8, t2_s=0.35, k=1.0) if use_pcd else None
    probe = ModelConfig(vehicle=vehicle, actuator=actuator, pilot=pilot)
    kc = critical_gain(probe)
    kind = str(
        rng.choice(["well below", "just below", "just above", "well above"], p=[0.4, 0.3, 0.15, 0.15])
    )
    lo, hi = {
        "well below": (0.3, 0.8),
        "just below": (0.8, 0.97),
        "just above": (1.03, 1.2),
        "well above": (1.2, 1.8),
    }[kind]
    final = rng.uniform(lo, hi)
    calm = rng.uniform(0.25, min(0.6, final))
    cut = rng.uniform(60.0, 120.0)
    switch = rng.uniform(15.0, cut - 25.0)
    t = np.arange(round((cut + PROBE_S) / DT_S) + 1) * DT_S
    task, target = _task(rng, t)
    remnant = Remnant(
        std_rad=rng.uniform(0.02, 0.25) * DEG,
        bandwidth_rad_s=rng.uniform(5.0, 15.0),
        seed=int(rng.integers(1 << 30)),
    )
    config = ModelConfig(
        vehicle=vehicle,
        actuator=actuator,
        pilot=replace(pilot, kp=kc),
        pcd=pcd,
        input=InputConfig(duration_s=float(t[-1])),
    )
    return Session(
        index=index,
        config=config,
        use_pcd=use_pcd,
        kind=kind,
        task=task,
        kc=kc,
        calm_factor=calm,
        final_factor=final,
        switch_s=switch,
        ramp_s=rng.uniform(3.0, 10.0),
        cut_s=cut,
        remnant=remnant,
        log_rate_hz=float(rng.choice(LOG_RATES_HZ)),
        target=target,
    )


def _schedule(s: Session, freeze_s: float | None) -> GainSchedule:
    times = [0.0, s.switch_s, s.switch_s + s.ramp_s]
    facts = [s.calm_factor, s.calm_factor, s.final_factor]
    if freeze_s is not None:
        g = float(np.interp(freeze_s, times, facts))
        keep = [(a, b) for a, b in zip(times, facts, strict=True) if a < freeze_s]
        times = [a for a, _ in keep] + [freeze_s]
        facts = [b for _, b in keep] + [g]
    return GainSchedule(times_s=tuple(times), kp_factor=tuple(facts))


def _run(s: Session, freeze_s: float | None):  # type: ignore[no-untyped-def]
    target = s.target.copy()
    if freeze_s is not None:
        i = round(freeze_s / DT_S)
        target[i:] = target[i]
    return simulate(
        s.config,
        use_pcd=s.use_pcd,
        dt_s=DT_S,
        target_rad=target,
        remnant=s.remnant,
        gain_schedule=_schedule(s, freeze_s),
    )


_BP = sps.butter(2, [1.0 / (2 * math.pi), 10.0 / (2 * math.pi)], "bandpass", fs=1 / DT_S, output="sos")


def _probe(s: Session, t_p: float) -> tuple[bool, float, float]:
    """(in PIO, amplitude [deg], frequency [rad/s]) of the frozen-task continuation from t_p."""
    r = _run(s, t_p)
    a = round((t_p + PROBE_S - 10.0) / DT_S)
    b = round((t_p + PROBE_S) / DT_S)
    y = sps.sosfiltfilt(_BP, np.nan_to_num(r.pitch_rad[: b + 1]))[a:b]
    amp = math.sqrt(2.0) * float(np.sqrt(np.mean(y * y))) / DEG
    sgn = np.signbit(y)
    crossings = np.flatnonzero(sgn[1:] != sgn[:-1])
    freq = math.nan
    if crossings.size >= 3:
        freq = math.pi * (crossings.size - 1) / ((crossings[-1] - crossings[0]) * DT_S)
    return amp >= PIO_AMPLITUDE_DEG, amp, freq


def _sustained_onset(s: Session) -> tuple[float, float, float]:
    """(onset [s], frequency [rad/s], largest amplitude [deg]) of the self-sustained oscillation.

    Onset is NaN when no probe is in PIO.
    """
    probes = [*list(np.arange(10.0, s.cut_s, PROBE_STEP_S)), s.cut_s]
    results = [(t_p, *_probe(s, t_p)) for t_p in probes]
    hits = [r for r in results if r[1]]
    peak = max(r[2] for r in results)
    if not hits:
        return math.nan, math.nan, peak
    first = results.index(hits[0])
    lo = results[first - 1][0] if first > 0 else 0.0
    hi, freq = hits[0][0], hits[0][3]
    while hi - lo > 0.25:
        mid = 0.5 * (lo + hi)
        ok, _, f = _probe(s, mid)
        if ok:
            hi, freq = mid, f
        else:
            lo = mid
    return hi, freq, peak


def _runs(mask: np.ndarray, t: np.ndarray, min_s: float) -> list[tuple[float, float]]:
    edges = np.flatnonzero(np.diff(np.concatenate(([0], mask.astype(np.int8), [0]))))
    out = []
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        if t[b - 1] - t[a] >= min_s:
            out.append((float(t[a]), float(t[b - 1])))
    return out


def _envelope(x: np.ndarray) -> np.ndarray:
    n = round(AMPLIFIED_WINDOW_S / DT_S)
    return np.sqrt(2.0 * np.convolve(x * x, np.ones(n) / n, mode="same"))


def label(s: Session, time_s: np.ndarray, pitch_bp: np.ndarray, target_bp: np.ndarray) -> Truth:
    """PIO windows: self-sustained (frozen-task probes) or amplified (pitch far above the task)."""
    onset, freq, peak = _sustained_onset(s)
    env_p = _envelope(pitch_bp)
    env_t = _envelope(target_bp)
    amplified = (env_p >= PIO_AMPLITUDE_DEG * DEG) & (env_p >= AMPLIFICATION * env_t)
    near = (env_p >= CALM_AMPLITUDE_DEG * DEG) & (env_p >= 0.5 * AMPLIFICATION * env_t)
    windows = _runs(amplified, time_s, AMPLIFIED_MIN_S)
    if math.isfinite(onset):
        windows.append((onset, s.cut_s))
    windows.sort()
    merged: list[tuple[float, float]] = []
    for w in windows:
        if merged and w[0] <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(merged[-1][1], w[1]))
        else:
            merged.append(w)
    if merged:
        amp = float(np.max(env_p)) / DEG
        return Truth(True, False, merged[0][0], tuple(merged), amp, freq)
    marginal = peak >= CALM_AMPLITUDE_DEG or bool(_runs(near, time_s, AMPLIFIED_MIN_S))
    return Truth(False, marginal, math.nan, (), float(np.max(env_p)) / DEG, math.nan)


def _decimate(t: np.ndarray, x: np.ndarray, rate_hz: float, cut_s: float) -> SampledSignal:
    step = max(1, round(1.0 / (rate_hz * DT_S)))
    n = round(cut_s / DT_S)
    return SampledSignal(t[:n:step].copy(), x[:n:step].copy())


def prepare(s: Session, config: DetectConfig) -> Prepared:
    r = _run(s, None)
    n = round(s.cut_s / DT_S)
    clean_t = r.time_s[:n]
    pitch_bp = sps.sosfiltfilt(_BP, np.nan_to_num(r.pitch_rad))[:n]
    target_bp = sps.sosfiltfilt(_BP, r.target_rad)[:n]
    truth = label(s, clean_t, pitch_bp, target_bp)
    rng = np.random.default_rng(s.index + 7)
    pitch = np.nan_to_num(r.pitch_rad) + rng.normal(0, 0.05 * DEG, r.pitch_rad.size)
    stick = np.nan_to_num(r.pilot_out_rad)
    fs = config.stick_full_scale_rad
    stick = np.round(stick / fs * 500.0) / 500.0 * fs  # 1 us of a 1000-2000 us PWM channel
    st = _decimate(r.time_s, stick, s.log_rate_hz, s.cut_s)
    at = _decimate(r.time_s, pitch, s.log_rate_hz, s.cut_s)
    tt = _decimate(r.time_s, r.target_rad, s.log_rate_hz, s.cut_s)
    feats = compute_features(st, at, config, tt)
    bare = compute_features(st, at, config)
    channels = config.channels()
    low = compute_features(st, at, config, tt, channels[1]) if len(channels) > 1 else None
    low_bare = compute_features(st, at, config, None, channels[1]) if len(channels) > 1 else None
    low = low if isinstance(low, Features) else None
    low_bare = low_bare if isinstance(low_bare, Features) else None
    sat = _decimate(r.time_s, r.rate_saturated.astype(float), s.log_rate_hz, s.cut_s)
    return Prepared(
        session=s,
        truth=truth,
        features=feats if isinstance(feats, Features) else None,
        features_no_target=bare if isinstance(bare, Features) else None,
        scalogram=scalogram(feats, config) if isinstance(feats, Features) else None,
        scalogram_no_target=scalogram(bare, config) if isinstance(bare, Features) else None,
        low=low,
        low_no_target=low_bare,
        low_scalogram=None if low is None else scalogram(low, config),
        low_scalogram_no_target=None if low_bare is None else scalogram(low_bare, config),
        clean_time_s=clean_t[::10].copy(),
        clean_pitch_bp=pitch_bp[::10].copy(),
        sat_time_s=sat.time_s,
        saturated=sat.values > 0.5,
    )


# ----------------------------------------------------------------------------- scoring
@dataclass(frozen=True)
class Outcome:
    pio: bool
    detected: bool
    false_alarm: bool
    latency_s: float
    frequency_error: float
    category_ok: bool | None


def _frequency(t: np.ndarray, y: np.ndarray, a: float, b: float) -> float:
    """Zero-crossing frequency of the clean band-passed pitch over [a, b]. [rad/s]"""
    sel = (t >= a) & (t <= b)
    ys, ts = y[sel], t[sel]
    sgn = np.signbit(ys)
    c = np.flatnonzero(sgn[1:] != sgn[:-1])
    if c.size < 3:
        return math.nan
    return math.pi * (c.size - 1) / (ts[c[-1]] - ts[c[0]])


def episodes_of(p: Prepared, config: DetectConfig, with_target: bool = True) -> tuple:  # type: ignore[type-arg]
    f = p.features if with_target else p.features_no_target
    sg = p.scalogram if with_target else p.scalogram_no_target
    low = p.low if with_target else p.low_no_target
    low_sg = p.low_scalogram if with_target else p.low_scalogram_no_target
    if f is None:
        return ()
    screen, _ = detect_on_features(f, low, config, p.sat_time_s, p.saturated, scalograms=(sg, low_sg))
    return screen.episodes


def score_one(p: Prepared, config: DetectConfig, with_target: bool = True) -> Outcome:
    eps = episodes_of(p, config, with_target)
    tr = p.truth
    if not tr.pio:
        return Outcome(False, False, bool(eps), math.nan, math.nan, None)
    wins = tr.windows_s
    hits = [e for e in eps if any(e.end_s >= a - 5.0 and e.start_s <= b + 5.0 for a, b in wins)]
    if not hits:
        return Outcome(True, False, False, math.nan, math.nan, None)
    e = hits[0]
    owner = next(w for w in wins if e.end_s >= w[0] - 5.0 and e.start_s <= w[1] + 5.0)
    f_true = _frequency(
        p.clean_time_s, p.clean_pitch_bp, max(e.start_s, owner[0]), min(e.end_s, owner[1])
    )
    ferr = abs(e.frequency_rad_s - f_true) / f_true if math.isfinite(f_true) else math.nan
    sel = (p.sat_time_s >= e.start_s) & (p.sat_time_s <= e.end_s)
    sat_frac = float(np.mean(p.saturated[sel])) if np.any(sel) else 0.0
    truth_cat = "II" if sat_frac >= config.category_ii_saturated_fraction else "I"
    return Outcome(True, True, False, e.start_s - owner[0], ferr, e.category == truth_cat)


def summarise(outs: list[Outcome]) -> dict[str, float]:
    pio = [o for o in outs if o.pio]
    non = [o for o in outs if not o.pio]
    det = [o for o in pio if o.detected]
    lat = np.array([o.latency_s for o in det])
    fe = np.array([o.frequency_error for o in det if math.isfinite(o.frequency_error)])
    return {
        "sessions": len(outs),
        "pio": len(pio),
        "non_pio": len(non),
        "detected": len(det),
        "detection_rate": len(det) / len(pio) if pio else math.nan,
        "false_alarms": sum(o.false_alarm for o in non),
        "false_alarm_rate": sum(o.false_alarm for o in non) / len(non) if non else math.nan,
        "latency_median_s": float(np.median(lat)) if lat.size else math.nan,
        "latency_p90_s": float(np.percentile(lat, 90)) if lat.size else math.nan,
        "freq_err_median": float(np.median(fe)) if fe.size else math.nan,
        "freq_err_p90": float(np.percentile(fe, 90)) if fe.size else math.nan,
    }


CALIBRATION_GRID: tuple[tuple[float, ...], ...] = (
    (1.0, 1.5),  # ROVER attitude amplitude [deg]
    (0.5, 1.0),  # stick amplitude [deg] (ROVER; the scalogram uses 0.8 of it)
    (4, 5, 6),  # ROVER consecutive half-cycles
    (1.2, 1.6, 2.0),  # scalogram attitude amplitude [deg]
    (0.7, 0.8),  # scalogram peak fraction
    (100.0, 110.0),  # lower bound of the lag, both detectors [deg]
    (0.0, 3.0, 5.0),  # shortest single-detector episode [s]
)


def config_for(base: DetectConfig, combo: tuple[float, ...]) -> DetectConfig:
    ra, rs, rn, sa, pf, lag, md = combo
    return replace(
        base,
        min_episode_s=md,
        rover=replace(
            base.rover,
            response_amplitude_min_rad=ra * DEG,
            stick_amplitude_min_rad=rs * DEG,
            min_half_cycles=int(rn),
            phase_lag_min_deg=lag,
        ),
        scalogram=replace(
            base.scalogram,
            response_amplitude_min_rad=sa * DEG,
            stick_amplitude_min_rad=0.8 * rs * DEG,
            peak_fraction_min=pf,
            phase_lag_min_deg=lag,
        ),
    )


def calibrate(cal: list[Prepared], base: DetectConfig) -> DetectConfig:
    """Grid search on the calibration part.

    Objective: the detection rate, less a heavy penalty for false alarms above 1%; among equals,
    fewer false alarms, then the most conservative thresholds (highest in their grids), which
    leaves a margin for sessions not seen.
    """
    best: tuple[tuple[float, float, int], tuple[float, ...]] | None = None
    for combo in itertools.product(*CALIBRATION_GRID):
        m = summarise([score_one(p, config_for(base, combo)) for p in cal])
        rank = sum(g.index(v) for g, v in zip(CALIBRATION_GRID, combo, strict=True))
        key = (
            m["detection_rate"] - 10.0 * max(0.0, m["false_alarm_rate"] - 0.01),
            -m["false_alarm_rate"],
            rank,
        )
        if best is None or key > best[0]:
            best = (key, combo)
    assert best is not None
    print(f"calibrated grid point: {best[1]} (key {best[0]})", file=sys.stderr)
    return config_for(base, best[1])


def _pct(x: float) -> str:
    return "-" if math.isnan(x) else f"{100 * x:.1f}%"


def _num(x: float) -> str:
    return "-" if math.isnan(x) else f"{x:.1f}"


def _row(name: str, m: dict[str, float]) -> str:
    return (
        f"| {name} | {m['sessions']:.0f} | {m['pio']:.0f} | {m['detected']:.0f} "
        f"({_pct(m['detection_rate'])}) | {m['false_alarms']:.0f}/{m['non_pio']:.0f} "
        f"({_pct(m['false_alarm_rate'])}) | {_num(m['latency_median_s'])} / "
        f"{_num(m['latency_p90_s'])} | {_pct(m['freq_err_median'])} / "
        f"{_pct(m['freq_err_p90'])} |"
    )


def table(held: list[Prepared], config: DetectConfig) -> str:
    outs = [score_one(p, config) for p in held]
    lines = [
        "| sessions | n | PIO | detected | false alarms | latency median / p90 [s] "
        "| frequency error median / p90 |",
        "| --- | --- | --- | --- | --- | --- | --- |",
        _row("all", summarise(outs)),
    ]
    for key, values in (
        ("kind", ("well below", "just below", "just above", "well above")),
        ("task", ("multi-sine", "steps", "hold")),
    ):
        for v in values:
            sel = [o for o, p in zip(outs, held, strict=True) if getattr(p.session, key) == v]
            if sel:
                lines.append(_row(f"{key}: {v}", summarise(sel)))
    for rate in LOG_RATES_HZ:
        sel = [o for o, p in zip(outs, held, strict=True) if p.session.log_rate_hz == rate]
        if sel:
            lines.append(_row(f"log rate {rate:g} Hz", summarise(sel)))
    for name, pred in (
        ("with rate limit", lambda p: p.session.config.actuator.rate_limit_rad_s is not None),
        ("no rate limit", lambda p: p.session.config.actuator.rate_limit_rad_s is None),
        ("PCD in the loop", lambda p: p.session.use_pcd),
    ):
        sel = [o for o, p in zip(outs, held, strict=True) if pred(p)]
        if sel:
            lines.append(_row(name, summarise(sel)))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sessions", type=int, default=600)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--calibrate", action="store_true")
    ap.add_argument("--cache", type=Path, help="pickle of the generated sessions (reused if present)")
    ap.add_argument("--write-docs", action="store_true", help="put the table into docs/detection.md")
    args = ap.parse_args(argv)
    base = DetectConfig()
    t0 = time.perf_counter()
    if args.cache is not None and args.cache.exists():
        prepared = pickle.loads(args.cache.read_bytes())
    else:
        prepared = []
        for i in range(args.sessions):
            prepared.append(prepare(make_session(i, args.seed), base))
            if (i + 1) % 50 == 0:
                print(f"  {i + 1} sessions ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
        if args.cache is not None:
            args.cache.write_bytes(pickle.dumps(prepared))
    marginal = [p for p in prepared if p.truth.marginal]
    late = [p for p in prepared if p.truth.pio and p.truth.onset_s > p.session.cut_s - LATE_S]
    late_ids = {p.session.index for p in late}
    clear = [p for p in prepared if not p.truth.marginal and p.session.index not in late_ids]
    cal = [p for p in clear if p.session.index % 2 == 0]
    held = [p for p in clear if p.session.index % 2 == 1]
    config = calibrate(cal, base) if args.calibrate else base
    if args.calibrate:
        print(f"calibrated: {config}", file=sys.stderr)
    out = io.StringIO()
    print_ = functools.partial(print, file=out)
    print_("Calibration half (the thresholds were chosen on it):")
    print_()
    print_(table(cal, config).split("\n")[0])
    print_("| --- | --- | --- | --- | --- | --- | --- |")
    print_(_row("all", summarise([score_one(p, config) for p in cal])))
    print_()
    print_("Held-out half:")
    print_()
    print_(table(held, config))
    print_()
    print_("Held-out, the same sessions given stick and attitude only (no target logged):")
    print_()
    print_(table(cal, config).split("\n")[0])
    print_("| --- | --- | --- | --- | --- | --- | --- |")
    print_(_row("all", summarise([score_one(p, config, with_target=False) for p in held])))
    l_out = [score_one(p, config) for p in late]
    print_(
        f"\nLate sessions (first PIO window within {LATE_S:g} s of the log's end, left out): "
        f"{len(late)}, of which {sum(o.detected for o in l_out)} detected"
    )
    m_out = [score_one(p, config) for p in marginal]
    print_(
        f"\nMarginal sessions (largest frozen-task oscillation {CALM_AMPLITUDE_DEG:g}-"
        f"{PIO_AMPLITUDE_DEG:g} deg, left out of the rates): {len(marginal)}, of which "
        f"{sum(o.false_alarm for o in m_out)} had an episode"
    )
    print_(f"\n({len(prepared)} sessions generated, seed {args.seed}).")
    text = out.getvalue()
    sys.stdout.write(text)
    print(f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    if args.write_docs:
        doc = ROOT / "docs" / "detection.md"
        body = doc.read_text(encoding="utf-8")
        a, b = "<!-- eval-table:start -->", "<!-- eval-table:end -->"
        i, j = body.index(a) + len(a), body.index(b)
        doc.write_text(body[:i] + "\n" + text + body[j:], encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
