"""The window's newest edge, predicted: features whose last seconds the filter's edge does not distort.

The watcher band-passes each window with a zero-phase filter and takes its analytic signal
(:func:`pio_inspect.detect.features.channel_features`). Both need data after the sample they
estimate: at the window's newest edge the filter runs into its padding (an odd extension), so
a zero crossing of the newest half-cycle is placed late and its amplitude reads wrong, in either
direction (docs/watch.md, "The window's newest edge"). Real-time phase estimation meets the same
problem and solves it by forward prediction: the signal is extended by an autoregressive
model's forecast before the zero-phase filter, so that the filter's edge falls on the forecast,
seconds after the newest sample, and the newest samples are filtered as if the data after them
were known (to the extent an oscillation is predictable from its past).

:func:`forecast` fits that model (least squares on the signal subsampled to
:data:`AR_RATE_HZ`, with a constant) and runs it forward with :func:`scipy.signal.lfilter`;
:func:`predicted_edge` recomputes a window's features up to a time with the stick and attitude
so extended, every other feature kept from the window's own analysis.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import scipy.signal as sps
from numpy.lib.stride_tricks import sliding_window_view

from ..detect import Features
from ..detect.features import FloatArray, analytic_rows, half_cycles, wrap_lag_deg
from ..detect.features import _bandpass as bandpass

__all__ = ["AR_ORDER", "AR_RATE_HZ", "FIT_S", "HORIZON_S", "forecast", "predicted_edge"]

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
