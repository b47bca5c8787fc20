"""What the window's newest edge costs the early warning: the tuning screen with a perfect edge
and with a predicted one.

    python benchmarks/screen_watch_edge.py --sessions 80 --tune-even 20 --save edge.pkl
    python benchmarks/screen_watch_edge.py --load edge.pkl --rules 3,1,1 2,1,1 1,1,1

The watcher band-passes each 30 s window with a zero-phase filter and takes its analytic signal,
so at the window's newest edge a zero crossing is placed late and a half-cycle's amplitude reads
wrong (docs/watch.md, "The window's newest edge"). Each session of the tuning set of
``screen_watch_early.py`` (seed 2025 indices 0..N-1 and the even indices of seed 2026; never the
held-out odd ones) is replayed once through the watcher with its defaults, and in every window
three records are kept of the early runs (before the rule's size conditions):

- the window's own (``screen_watch_early``'s record);
- **a perfect edge**: the runs as they would be read at an earlier time T with :data:`FUTURE_S`
  of the data after T already filtered (the window's features cut at T and the half-cycles found
  again on the cut, :func:`cut_at`): what no estimate of the edge can beat;
- **the predicted edge**: the runs read at T with the stick and attitude up to T extended by an
  autoregressive forecast before the band-pass (:func:`forecast`, :func:`predicted_edge`), the
  way real-time phase estimation meets the same problem.

T is the window's end (less :data:`FUTURE_S` for the perfect edge) at the watcher's 0.5 s hop
and, for a finer hop, less 0.1-0.4 s more, so that the cuts of consecutive windows fall on a
0.1 s grid. Each rule is then scored on each record as ``screen_watch_early`` scores one (the
windows' offline-rule episodes, at the windows' own times, are in every record). The result,
and why the predicted edge was not adopted: docs/watch.md.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import scipy.signal as sps
from numpy.lib.stride_tricks import sliding_window_view

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import screen_watch_early as screen  # noqa: E402

from parsers import read_log  # noqa: E402
from pio_inspect.detect import DetectConfig, Features, detect_in_record  # noqa: E402
from pio_inspect.detect.features import FloatArray, analytic_rows, half_cycles, wrap_lag_deg  # noqa: E402
from pio_inspect.detect.features import _bandpass as bandpass  # noqa: E402
from pio_inspect.watch import LiveConfig, ReplayLink, WatchOptions, WatchSession  # noqa: E402
from pio_inspect.watch import live as live_module  # noqa: E402
from pio_inspect.watch.early import EarlyRule  # noqa: E402

#: The rate the model is fitted at: the PIO band ends at 10 rad/s (1.6 Hz), so 10 Hz holds it
#: with a Nyquist frequency three times the band's top. [Hz]
AR_RATE_HZ = 10.0
#: The model's order: 2 s of past at :data:`AR_RATE_HZ`, a cycle at the band's 3 rad/s. [-]
AR_ORDER = 20
#: How much of the window's past the model is fitted on. [s]
FIT_S = 20.0
#: How far ahead the signal is extended: about four time constants of the band-pass's lower
#: edge (0.67 rad/s with its margin). [s]
HORIZON_S = 8.0


def forecast(
    x: FloatArray,
    fs_hz: float,
    horizon_s: float = HORIZON_S,
    *,
    rate_hz: float = AR_RATE_HZ,
    order: int = AR_ORDER,
    fit_s: float = FIT_S,
) -> FloatArray | None:
    """``x`` (uniformly sampled at ``fs_hz``) continued by ``horizon_s`` of its autoregressive
    forecast, on the same grid; None where the model cannot be fitted or its forecast grows
    beyond the fitted past (an unstable fit).

    Parameters
    ----------
    x
        The signal, the newest sample last.
    fs_hz
        Its sample rate. [Hz]
    horizon_s
        How far to forecast. [s]
    rate_hz, order, fit_s
        The model's rate [Hz], order [-] and fitting span [s].
    """
    q = max(1, round(fs_hz / rate_hz))
    keep = int(fit_s * fs_hz / q)
    y = x[::-1][::q][::-1][-keep:]  # subsampled so that it ends on the newest sample
    if y.size < 3 * order or not np.all(np.isfinite(y)):
        return None
    mean = float(np.mean(y))
    z = y - mean
    past = sliding_window_view(z[:-1], order)[:, ::-1]  # each row: z[k-1], ..., z[k-order]
    design = np.column_stack((past, np.ones(past.shape[0])))
    coef, *_ = np.linalg.lstsq(design, z[order:], rcond=None)
    a, c = coef[:order], float(coef[order])
    steps = math.ceil(horizon_s * fs_hz / q)
    den = np.concatenate(([1.0], -a))
    zi = sps.lfiltic([1.0], den, z[::-1][:order])
    ahead, _ = sps.lfilter([1.0], den, np.full(steps, c), zi=zi)
    if not np.all(np.isfinite(ahead)) or float(np.max(np.abs(ahead))) > 2.0 * float(np.max(np.abs(z))):
        return None
    coarse = np.concatenate((z[-2:], ahead)) + mean
    t_coarse = np.arange(-1, steps + 1) * q  # in samples of fs_hz, 0 at the newest sample
    fine = np.arange(1, steps * q + 1)
    return np.concatenate((x, np.interp(fine, t_coarse, coarse)))


def predicted_edge(features: Features, end_s: float, horizon_s: float = HORIZON_S) -> Features | None:
    """A window's features up to ``end_s``, the stick and attitude band-passed and made analytic
    with their :func:`forecast` after ``end_s`` (the filter band and every other feature the
    window's own); None where either cannot be forecast or a target is logged (its forecast is
    not made).

    Parameters
    ----------
    features
        The window's features (:func:`pio_inspect.detect.features.channel_features`).
    end_s
        The newest sample to keep. [s]
    horizon_s
        How far the forecast extends the signals. [s]
    """
    if features.target_bp is not None:
        return None
    n = int(np.searchsorted(features.time_s, end_s, side="right"))
    fs = features.rate_hz
    rows = []
    for raw in (features.stick[:n], features.response[:n]):
        ext = forecast(raw, fs, horizon_s)
        if ext is None:
            return None
        rows.append(ext)
    filtered = bandpass(np.stack(rows), features.filter_band_rad_s, fs)
    analytic = analytic_rows(filtered)[:, :n]
    xb, yb = filtered[0, :n], filtered[1, :n]
    za, zb = analytic[0], analytic[1]
    lag = wrap_lag_deg(np.degrees(np.angle(za * np.conj(zb))))
    amp_y = np.abs(zb).astype(float)
    time_s = features.time_s[:n]
    return replace(
        features,
        time_s=time_s,
        stick=features.stick[:n],
        response=features.response[:n],
        stick_bp=xb,
        response_bp=yb,
        stick_amplitude_rad=np.abs(za).astype(float),
        response_amplitude_rad=amp_y,
        lag_deg=lag,
        stick_rate_rms_rad_s=features.stick_rate_rms_rad_s[:n],
        half_cycles=half_cycles(time_s, xb, amp_y, lag, None),
    )


#: How much data after the cut the filter has seen (the band-pass's memory at the band's lower
#: edge is a few seconds; the analytic signal's edge effect is a fraction of a cycle). [s]
FUTURE_S = 8.0
#: The cuts' offsets before ``window end - FUTURE_S``: 0 is the watcher's hop, all of them a
#: 0.1 s hop. [s]
STEPS_S = (0.0, 0.1, 0.2, 0.3, 0.4)

_SERIES = (
    "stick",
    "response",
    "stick_bp",
    "response_bp",
    "stick_amplitude_rad",
    "response_amplitude_rad",
    "lag_deg",
    "stick_rate_rms_rad_s",
)


def cut_at(features: Features, end_s: float) -> Features:
    """The features up to ``end_s``, the half-cycles found again on what is left (the band-pass
    and the analytic signal were computed on the whole window, so the cut's edge is read as if
    the data after it were known)."""
    n = int(np.searchsorted(features.time_s, end_s, side="right"))
    cut: dict[str, Any] = {name: getattr(features, name)[:n] for name in _SERIES}
    target_bp = None if features.target_bp is None else features.target_bp[:n]
    target_amp = None if features.target_amplitude_rad is None else features.target_amplitude_rad[:n]
    time_s = features.time_s[:n]
    hc = half_cycles(time_s, cut["stick_bp"], cut["response_amplitude_rad"], cut["lag_deg"], target_amp)
    return replace(
        features,
        time_s=time_s,
        half_cycles=hc,
        target_bp=target_bp,
        target_amplitude_rad=target_amp,
        **cut,
    )


Cuts = dict[float, list[screen.Run]]
Session = tuple[list[tuple[float, float, float]], list[screen.Run], Cuts, Cuts]


def record_session(tlog: Path) -> Session:
    """The offline episodes of ``tlog``, every window's runs and offline-rule episodes, and the
    early runs of each cut (keyed by its offset in :data:`STEPS_S`)."""
    runs: list[screen.Run] = []
    cuts: dict[float, list[screen.Run]] = {s: [] for s in STEPS_S}
    predicted: dict[float, list[screen.Run]] = {s: [] for s in STEPS_S}
    early, track = live_module.early_episodes, live_module.LiveDetector._track

    def spy_early(
        features: Features, config: DetectConfig, rule: EarlyRule, now_s: float, known_s: Any = ()
    ) -> Any:
        runs.extend(screen._runs(features, config, now_s))
        if float(features.time_s[-1] - features.time_s[0]) > 2 * FUTURE_S:
            for step in STEPS_S:
                t = now_s - FUTURE_S - step
                cuts[step].extend(screen._runs(cut_at(features, t), config, t))
                ahead = predicted_edge(features, now_s - step)
                if ahead is not None:
                    predicted[step].extend(screen._runs(ahead, config, now_s - step))
        return early(features, config, rule, now_s, known_s)

    def spy_track(self: Any, now: float, window_start: float, found: Any) -> Any:
        runs.extend(screen.Run(False, now, e.start_s, e.end_s) for e in found)
        return track(self, now, window_start, found)

    live_module.early_episodes = spy_early  # type: ignore[assignment]
    live_module.LiveDetector._track = spy_track  # type: ignore[method-assign]
    try:
        link = ReplayLink(tlog, speed=0)
        WatchSession(link, WatchOptions(live=LiveConfig()), on_event=lambda e: None).run()
        link.close()
    finally:
        live_module.early_episodes = early
        live_module.LiveDetector._track = track  # type: ignore[method-assign]
    offline = detect_in_record(read_log(tlog)).episodes
    return [(e.start_s, e.end_s, e.frequency_rad_s) for e in offline], runs, cuts, predicted


def views(sessions: list[Session]) -> dict[str, list[Any]]:
    """The five records as ``screen_watch_early`` scores them."""
    out: dict[str, list[Any]] = {"the window's own edge (the watcher)": [(s[0], s[1]) for s in sessions]}
    rules = [[r for r in s[1] if not r.early] for s in sessions]
    for k, name in ((2, "a perfect edge"), (3, "the predicted edge")):
        for hop, steps in (("0.5 s", (0.0,)), ("0.1 s", STEPS_S)):
            out[f"{name}, {hop} hop"] = [
                (s[0], rule + [r for step in steps for r in s[k][step]])  # type: ignore[index]
                for s, rule in zip(sessions, rules, strict=True)
            ]
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    screen.tuning_arguments(ap, ["3,1,1"], "AMPLITUDE,OPEN_PREV,STICK_GROWTH")
    args = ap.parse_args(argv)
    sessions = screen.recorded(args, record_session)
    print(
        "| rule | edge | offline episodes warned | median latency [cycles] | 10 % | 90 % | "
        "false warnings (clusters) | calm sessions with a warning |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for spec in args.rules:
        rule = screen.rule_of(spec)
        for name, record in views(sessions).items():
            n, q50, q10, q90, false, calm_warned, calm = screen._scored(record, rule)
            print(
                f"| x{rule.amplitude_factor:g} | {name} | {n} | {q50:.2f} | {q10:.2f} | {q90:.2f} | "
                f"{false} | {calm_warned} of {calm} |"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
