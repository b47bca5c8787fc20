"""A time-frequency detector: sliding DFT of stick and attitude (the scalogram-metric idea).

Klyde et al. (2020) plot the time-varying peak pilot-input power against the controlled element's
phase at the peak-power frequency. Here, in each Hann window of ``window_s`` (a
:class:`scipy.signal.ShortTimeFFT` layout, windows lying wholly inside the data, evaluated as a
direct DFT at the band's bins only of an ``mfft``-point zero-padded transform), at the frequency in the
band where the stick's power peaks: the stick's and the attitude's sinusoid-equivalent amplitudes
(``2 |X| / sum(w)``), the attitude's lag behind the stick (cross-spectral phase), how much of the
stick's band power sits in that peak, and (where the target is logged) the target's amplitude there. A window passes when all reach their thresholds; a detection is
declared over ``min_frames`` consecutive passing windows; a window whose target carries the
oscillation (``task_ratio_max``) is the task, not a PIO. Thresholds are ours (see :mod:`.config`).

The window is ``window_s`` in the band's upper channel and longer in its low channel
(:meth:`.config.DetectConfig.scalogram_window_s`: 16 s for 0.5-1 rad/s), where 8 s would hold
less than 1.3 cycles and its DFT could not resolve the peak.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt
from scipy import signal as sps

from ..order_stats import median_1d
from .config import DetectConfig
from .episodes import Detection
from .features import BoolArray, Features, FloatArray, TargetLines, wrap_lag_deg

__all__ = ["Scalogram", "scalogram", "scalogram_detect", "scalogram_pass"]


@dataclass(frozen=True)
class Scalogram:
    """Per-window metrics.

    Attributes
    ----------
    time_s
        Window centres. [s]
    peak_frequency_rad_s
        Frequency of the stick's peak power in the band. [rad/s]
    stick_amplitude_rad, response_amplitude_rad
        Sinusoid-equivalent amplitudes at that frequency. [rad]
    lag_deg
        Attitude's lag behind the stick at that frequency. [deg]
    target_amplitude_rad
        The tracking target's amplitude at that frequency (NaN without a target). [rad]
    peak_fraction
        Share of the stick's band power within one native DFT bin (``fs / window``) of the
        peak. [-]
    passed
        All thresholds met.
    target_lines
        The target's spectral lines (windows at a line within a tracking gain are the task).
    """

    time_s: FloatArray
    peak_frequency_rad_s: FloatArray
    stick_amplitude_rad: FloatArray
    response_amplitude_rad: FloatArray
    lag_deg: FloatArray
    peak_fraction: FloatArray
    passed: BoolArray
    target_amplitude_rad: FloatArray | None = None
    target_lines: TargetLines | None = None


@functools.lru_cache(maxsize=16)
def _dft_basis(m: int, mfft: int, k0: int, k1: int) -> FloatArray:
    """``[cos | sin](2 pi n k / mfft)`` for ``n < m`` (rows) and bins ``k0 <= k < k1`` (columns).

    Real, so that a frame matrix times it is one real matrix product; the DFT at bin k is
    ``cos part - 1j * sin part``.
    """
    n = np.arange(m)[:, None]
    k = np.arange(k0, k1)[None, :]
    angle = 2.0 * math.pi * (n * k % mfft) / mfft
    basis = np.ascontiguousarray(np.hstack([np.cos(angle), np.sin(angle)]))
    basis.setflags(write=False)
    return basis


@functools.lru_cache(maxsize=16)
def _hann(m: int) -> FloatArray:
    """The periodic Hann window of ``m`` samples (cached, read-only)."""
    win = np.asarray(sps.windows.hann(m, sym=False), dtype=float)
    win.setflags(write=False)
    return win


def scalogram(features: Features, config: DetectConfig) -> Scalogram:
    """Compute the per-window metrics on the features' grid (band-passed signals)."""
    sc = config.scalogram
    fs = features.rate_hz
    n = features.time_s.size
    m = round(config.scalogram_window_s(features.band_rad_s) * fs)
    hop = max(1, round(sc.hop_s * fs))
    empty = np.zeros(0)
    if m < 8 or n < m:
        return Scalogram(empty, empty, empty, empty, empty, empty, np.zeros(0, dtype=bool))
    win = _hann(m)
    mfft = max(2048, 1 << math.ceil(math.log2(4 * m)))
    mid = m // 2
    p0 = math.ceil(mid / hop)
    p1 = math.floor((n - m + mid) / hop) + 1
    if p1 <= p0:
        return Scalogram(empty, empty, empty, empty, empty, empty, np.zeros(0, dtype=bool))
    lo, hi = features.band_rad_s
    bins = np.arange(mfft // 2 + 1)
    w_all = 2.0 * math.pi * fs * bins / mfft
    band = bins[(w_all >= lo) & (w_all <= hi)]
    basis = _dft_basis(m, mfft, int(band[0]), int(band[-1]) + 1) if band.size else None
    if basis is None:
        return Scalogram(empty, empty, empty, empty, empty, empty, np.zeros(0, dtype=bool))
    first = p0 * hop - mid  # the first frame's first sample; then one frame every hop
    count = p1 - p0

    def spectrum(x: FloatArray) -> npt.NDArray[np.complex128]:
        # the frames as a read-only strided view of x (each frame the m samples from its start)
        step = x.strides[-1]
        frames = np.lib.stride_tricks.as_strided(
            x[first:], shape=(count, m), strides=(hop * step, step), writeable=False
        )
        frames = frames * win
        prod = frames @ basis
        nb = prod.shape[1] // 2
        return np.asarray(prod[:, :nb] - 1j * prod[:, nb:], dtype=np.complex128).T

    X = spectrum(features.stick_bp)
    Y = spectrum(features.response_bp)
    w_rad = w_all[band]
    power = np.abs(X) ** 2
    k = np.argmax(power, axis=0)
    cols = np.arange(power.shape[1])
    total = np.sum(power, axis=0)
    # the peak's neighbourhood: within one native DFT bin (fs / window length) either side
    half_width = max(1, round(mfft / m))
    offsets = np.arange(band.size)[:, None] - k[None, :]
    near = np.sum(np.where(np.abs(offsets) <= half_width, power, 0.0), axis=0)
    frac = np.divide(near, total, out=np.zeros_like(total), where=total > 0)
    xs = X[k, cols]
    ys = Y[k, cols]
    scale = 2.0 / float(np.sum(win))
    amp_x = np.abs(xs) * scale
    amp_y = np.abs(ys) * scale
    lag = wrap_lag_deg(np.degrees(np.angle(xs * np.conj(ys))))
    amp_t: FloatArray | None = None
    if features.target_bp is not None:
        Z = spectrum(features.target_bp)
        amp_t = np.asarray(np.abs(Z[k, cols]) * scale, dtype=float)
    t = features.time_s[0] + np.arange(p0, p1) * hop / fs
    metrics = Scalogram(
        time_s=np.asarray(t, dtype=float),
        peak_frequency_rad_s=np.asarray(w_rad[k], dtype=float),
        stick_amplitude_rad=np.asarray(amp_x, dtype=float),
        response_amplitude_rad=np.asarray(amp_y, dtype=float),
        lag_deg=lag,
        peak_fraction=np.asarray(frac, dtype=float),
        passed=np.zeros(amp_x.shape, dtype=bool),
        target_amplitude_rad=amp_t,
        target_lines=features.target_lines,
    )
    return replace(metrics, passed=scalogram_pass(metrics, config))


def scalogram_pass(sg: Scalogram, config: DetectConfig) -> BoolArray:
    """Which windows pass every threshold (the metrics do not depend on the thresholds)."""
    sc = config.scalogram
    task = np.zeros(sg.time_s.shape, dtype=bool)
    if sg.target_amplitude_rad is not None:
        task = sg.target_amplitude_rad >= config.task_ratio_max * sg.response_amplitude_rad
    if sg.target_lines is not None:
        task |= sg.target_lines.forced(sg.peak_frequency_rad_s, sg.response_amplitude_rad, config)
    passed: BoolArray = (
        (sg.stick_amplitude_rad >= sc.stick_amplitude_min_rad)
        & (sg.response_amplitude_rad >= sc.response_amplitude_min_rad)
        & (sg.lag_deg >= sc.phase_lag_min_deg)
        & (sg.lag_deg <= sc.phase_lag_max_deg)
        & (sg.peak_fraction >= sc.peak_fraction_min)
        & ~task
    )
    return passed


def scalogram_detect(
    features: Features, config: DetectConfig, metrics: Scalogram | None = None
) -> list[Detection]:
    """Runs of ``min_frames`` consecutive passing windows, as detections.

    A run's interval spans its windows' centres, widened by half a hop at each end. ``metrics``
    may be given (computed with the same window and hop) to re-threshold without recomputing.
    """
    sg = scalogram(features, config) if metrics is None else metrics
    need = config.scalogram.min_frames
    half_hop = 0.5 * config.scalogram.hop_s
    out: list[Detection] = []
    p = scalogram_pass(sg, config)
    k = 0
    while k < p.size:
        if not p[k]:
            k += 1
            continue
        j = k
        while j + 1 < p.size and p[j + 1]:
            j += 1
        if j - k + 1 >= need:
            out.append(
                Detection(
                    start_s=float(sg.time_s[k]) - half_hop,
                    end_s=float(sg.time_s[j]) + half_hop,
                    frequency_rad_s=median_1d(sg.peak_frequency_rad_s[k : j + 1]),
                    detector="scalogram",
                )
            )
        k = j + 1
    return out
