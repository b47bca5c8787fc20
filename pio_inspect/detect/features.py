"""The feature layer every detector shares.

From a stick and an attitude time series (any sample rates) it builds, on one uniform grid:
the band-passed stick and response (zero-phase Butterworth over the PIO band), their instantaneous
amplitude and phase (analytic signal, :func:`scipy.signal.hilbert`), the attitude's lag behind the
stick, the stick-rate "aggression" (sliding RMS of the stick's rate), and half-cycle statistics
(between successive zero crossings of the band-passed stick: frequency, stick peak, response
amplitude, mean lag).

Phase convention: ``lag_deg`` is how far the response lags the stick, wrapped to [-60, 300) deg; a
PIO's attitude lags by close to 180 deg. ``phase_deg = -lag_deg`` elsewhere (docs/json.md).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.fft as sp_fft
from scipy import signal as sps

from ..order_stats import median_1d

try:  # the compiled core of scipy.signal.sosfilt (see sosfilt_rows)
    from scipy.signal._sosfilt import _sosfilt as _sosfilt_core
except ImportError:  # pragma: no cover - another scipy layout: its public function then
    _sosfilt_core = None
from .config import DetectConfig
from .stick import stick_noise_rad

__all__ = [
    "Features",
    "HalfCycles",
    "SampledSignal",
    "SharedInputs",
    "TargetLines",
    "band_for_duration",
    "band_for_rate",
    "channel_features",
    "circular_mean_deg",
    "compute_features",
    "half_cycles",
    "target_lines",
    "wrap_lag_deg",
]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

_AGGRESSION_WINDOW_S = 2.0


@dataclass(frozen=True)
class SampledSignal:
    """A time series as a log gives it.

    Attributes
    ----------
    time_s
        Sample times, non-decreasing. [s]
    values
        Values (stick in rad-equivalent, attitude in rad).
    """

    time_s: FloatArray
    values: FloatArray

    @functools.cached_property
    def rate_hz(self) -> float:
        """Median sample rate. [Hz] (0.0 when it cannot be told)."""
        dt = np.diff(self.time_s)
        dt = dt[dt > 0]
        return 1.0 / median_1d(dt) if dt.size else 0.0


@dataclass(frozen=True)
class HalfCycles:
    """Per half-cycle statistics (one entry per half-cycle of the band-passed stick).

    Attributes
    ----------
    start_s, end_s
        Zero crossings that bound the half-cycle. [s]
    frequency_rad_s
        ``pi / (end - start)``. [rad/s]
    stick_peak_rad
        Largest ``|band-passed stick|`` inside. [rad]
    response_amplitude_rad
        Mean instantaneous amplitude of the band-passed response inside. [rad]
    lag_deg
        Circular mean of the response's lag behind the stick inside. [deg]
    target_amplitude_rad
        Mean instantaneous amplitude of the band-passed tracking target inside (NaN without a
        target). [rad]
    """

    start_s: FloatArray
    end_s: FloatArray
    frequency_rad_s: FloatArray
    stick_peak_rad: FloatArray
    response_amplitude_rad: FloatArray
    lag_deg: FloatArray
    target_amplitude_rad: FloatArray

    @property
    def count(self) -> int:
        return int(self.start_s.size)


@dataclass(frozen=True)
class Features:
    """The shared features on one uniform grid.

    Attributes
    ----------
    time_s
        Uniform grid. [s]
    rate_hz
        Grid rate. [Hz]
    source_rate_hz
        The slower of the two inputs' median rates (what the data supports). [Hz]
    band_rad_s
        The PIO band the detectors test against (lowered at its top for a slow log, raised at
        its bottom for a short one). [rad/s]
    filter_band_rad_s
        The band-pass filter's band: ``band_rad_s`` widened by ``filter_margin`` each side (so an
        oscillation near a band edge keeps its frequency), within the log's limit. [rad/s]
    stick, response
        Inputs on the grid (stick rad-equivalent, attitude rad).
    stick_bp, response_bp
        Band-passed inputs.
    stick_amplitude_rad, response_amplitude_rad
        Instantaneous amplitude (analytic-signal magnitude). [rad]
    lag_deg
        Instantaneous lag of the response behind the stick. [deg]
    stick_rate_rms_rad_s
        Sliding RMS of the stick's rate over 2 s (aggression). [rad/s]
    half_cycles
        Half-cycle statistics.
    target_bp, target_amplitude_rad
        Band-passed tracking target and its instantaneous amplitude, when a target is given.
    stick_noise_rad
        The stick's sample noise, from its raw samples (:func:`.stick.stick_noise_rad`); NaN when
        unknown. [rad]
    target_lines
        The target's spectral lines (:func:`target_lines`): where the task itself forces the loop.
    """

    time_s: FloatArray
    rate_hz: float
    source_rate_hz: float
    band_rad_s: tuple[float, float]
    filter_band_rad_s: tuple[float, float]
    stick: FloatArray
    response: FloatArray
    stick_bp: FloatArray
    response_bp: FloatArray
    stick_amplitude_rad: FloatArray
    response_amplitude_rad: FloatArray
    lag_deg: FloatArray
    stick_rate_rms_rad_s: FloatArray
    half_cycles: HalfCycles
    target_bp: FloatArray | None = None
    target_amplitude_rad: FloatArray | None = None
    stick_noise_rad: float = math.nan
    target_lines: TargetLines | None = None


@dataclass(frozen=True)
class TargetLines:
    """The tracking target's spectral lines: the frequencies at which the task forces the loop.

    Attributes
    ----------
    frequency_rad_s
        Line frequencies (local maxima of the target's Hann-windowed spectrum holding at least
        :data:`LINE_POWER_MIN` of its largest line's power, inside the filter band). [rad/s]
    amplitude_rad
        The sinusoid-equivalent amplitude of each line. [rad]
    resolution_rad_s
        The spectrum's resolution, ``2 pi / duration``. [rad/s]
    """

    frequency_rad_s: FloatArray
    amplitude_rad: FloatArray
    resolution_rad_s: float

    def forced(
        self, frequency_rad_s: FloatArray, response_amplitude_rad: FloatArray, config: DetectConfig
    ) -> BoolArray:
        """Where an oscillation at ``frequency_rad_s`` with that response amplitude is the task's
        forced response: within ``task_line_tolerance`` (relative) of a line, and no larger than
        ``task_line_gain_max`` times that line's amplitude."""
        f = np.asarray(frequency_rad_s, dtype=float)
        a = np.asarray(response_amplitude_rad, dtype=float)
        out = np.zeros(f.shape, dtype=bool)
        for w, amp in zip(self.frequency_rad_s, self.amplitude_rad, strict=True):
            tol = max(config.task_line_tolerance * w, self.resolution_rad_s)
            out |= (np.abs(f - w) <= tol) & (a <= config.task_line_gain_max * amp)
        return out


#: A spectral peak of the target is a line when it holds this share of the largest one's power.
LINE_POWER_MIN = 0.01


def target_lines(
    target: FloatArray, rate_hz: float, band_rad_s: tuple[float, float]
) -> TargetLines | None:
    """The spectral lines of a target sampled at ``rate_hz`` (None for a target without any: a
    hold, a step).

    Parameters
    ----------
    target
        The target on the uniform grid. [rad]
    rate_hz
        Grid rate. [Hz]
    band_rad_s
        Only lines inside this band count. [rad/s]
    """
    x = np.asarray(target, dtype=float)
    n = x.size
    if n < 16:
        return None
    win = sps.windows.hann(n, sym=False)
    nfft = 1 << math.ceil(math.log2(4 * n))
    spec = np.fft.rfft((x - np.mean(x)) * win, nfft)
    amp = np.abs(spec) * 2.0 / float(np.sum(win))
    w = 2.0 * math.pi * np.fft.rfftfreq(nfft, 1.0 / rate_hz)
    inside = (w >= band_rad_s[0]) & (w <= band_rad_s[1])
    peaks, _ = sps.find_peaks(amp)
    peaks = peaks[inside[peaks]]
    if peaks.size == 0:
        return None
    power = amp[peaks] ** 2
    keep = peaks[power >= LINE_POWER_MIN * float(np.max(power))]
    # a line must stand out of the spectrum around it (a step's spectrum decays smoothly)
    floor = float(np.median(amp[inside])) if np.any(inside) else 0.0
    keep = keep[amp[keep] > 10.0 * floor]
    if keep.size == 0:
        return None
    return TargetLines(
        frequency_rad_s=np.asarray(w[keep], dtype=float),
        amplitude_rad=np.asarray(amp[keep], dtype=float),
        resolution_rad_s=2.0 * math.pi * rate_hz / n,
    )


def wrap_lag_deg(lag_deg: FloatArray | float) -> FloatArray:
    """Wrap a lag to [-60, 300) deg, the range in which a PIO's ~180 deg sits in the middle."""
    return np.asarray((np.asarray(lag_deg, dtype=float) + 60.0) % 360.0 - 60.0, dtype=float)


def circular_mean_deg(angles_deg: FloatArray, weights: FloatArray | None = None) -> float:
    """Circular (vector) mean of angles, wrapped like :func:`wrap_lag_deg`. [deg]"""
    a = np.deg2rad(angles_deg)
    w = np.ones_like(a) if weights is None else weights
    z = np.sum(w * np.exp(1j * a))
    if abs(z) == 0:
        return math.nan
    return float(wrap_lag_deg(math.degrees(float(np.angle(z)))))


def band_for_rate(
    source_rate_hz: float, config: DetectConfig, band_rad_s: tuple[float, float] | None = None
) -> tuple[float, float] | None:
    """The part of the PIO band (or of ``band_rad_s``, one of its channels) a log sampled at
    ``source_rate_hz`` supports, or None.

    The upper edge is at most ``2 pi fs / min_samples_per_cycle`` (so each cycle has that many
    samples); when that is below the band's lower edge the data cannot support detection.
    """
    lo, hi = config.band_rad_s if band_rad_s is None else band_rad_s
    if source_rate_hz <= 0:
        return None
    top = 2.0 * math.pi * source_rate_hz / config.min_samples_per_cycle
    hi = min(hi, top)
    if hi <= lo * 1.5:
        return None
    return (lo, hi)


def band_for_duration(duration_s: float, band_rad_s: tuple[float, float]) -> tuple[float, float] | None:
    """The part of ``band_rad_s`` a log of ``duration_s`` holds three cycles of, or None.

    The lower edge is raised to ``3 * 2 pi / duration_s`` where the log is shorter than three
    cycles at it; None when that leaves less than the band's factor 1.5.
    """
    lo, hi = band_rad_s
    if duration_s <= 0:
        return None
    lo = max(lo, 3.0 * 2.0 * math.pi / duration_s)
    if hi <= lo * 1.5:
        return None
    return (lo, hi)


def _on_grid(sig: SampledSignal, grid: FloatArray) -> FloatArray:
    ok = np.isfinite(sig.values) & np.isfinite(sig.time_s)
    t = sig.time_s[ok]
    v = sig.values[ok]
    return np.asarray(np.interp(grid, t, v), dtype=float)


@functools.lru_cache(maxsize=32)
def _bandpass_design(band_rad_s: tuple[float, float], fs_hz: float) -> tuple[FloatArray, FloatArray]:
    """The band-pass's second-order sections and their step-response initial state (cached)."""
    lo_hz, hi_hz = (w / (2.0 * math.pi) for w in band_rad_s)
    sos = np.asarray(sps.butter(2, [lo_hz, hi_hz], btype="bandpass", fs=fs_hz, output="sos"))
    zi = np.asarray(sps.sosfilt_zi(sos))
    sos.setflags(write=False)
    zi.setflags(write=False)
    return sos, zi


def sosfilt_rows(sos: FloatArray, x: FloatArray, zi: FloatArray) -> FloatArray:
    """``scipy.signal.sosfilt(sos, x, axis=-1, zi=zi)[0]``, value for value, through scipy's
    compiled core: the wrapper's checks, axis moves and copies cost four times the filtering on
    the watcher's 1500-sample rows. ``sos`` writable, float64 throughout, ``zi`` shaped
    ``(sections, *x.shape[:-1], 2)`` as scipy takes it; scipy's own function where its core
    cannot be imported or the inputs are not float64 (``tests/test_detect_fast_paths.py``
    holds the two equal)."""
    if _sosfilt_core is None or x.dtype != np.float64 or zi.dtype != np.float64:
        return np.asarray(sps.sosfilt(sos, x, axis=-1, zi=zi)[0], dtype=float)
    shape = x.shape
    y = np.array(x.reshape(-1, shape[-1]), dtype=np.float64, order="C")  # filtered in place
    z = np.array(np.moveaxis(zi, 0, -2).reshape(-1, sos.shape[0], 2), order="C")  # a copy: updated
    _sosfilt_core(sos, y, z)
    return y.reshape(shape)


def analytic_rows(x: FloatArray) -> npt.NDArray[np.complex128]:
    """``scipy.signal.hilbert(x, axis=-1)``, value for value: the same transforms and the same
    in-place weighting of the spectrum (scipy 1.17's), without its per-call checks (``tests/
    test_detect_fast_paths.py`` holds the two equal)."""
    n = x.shape[-1]
    spec = sp_fft.fft(x, n, axis=-1)
    if n % 2 == 0:
        spec[..., 1 : n // 2] *= 2.0
        spec[..., n // 2 + 1 : n] = 0.0
    else:
        spec[..., 1 : (n + 1) // 2] *= 2.0
        spec[..., (n + 1) // 2 : n] = 0.0
    return np.asarray(sp_fft.ifft(spec, axis=-1), dtype=np.complex128)


def _bandpass(x: FloatArray, band_rad_s: tuple[float, float], fs_hz: float) -> FloatArray:
    """Zero-phase band-pass: :func:`scipy.signal.sosfiltfilt` with its defaults (odd extension of
    three times the filter's taps), its initial state designed once per band and rate. ``x`` is
    one signal or several of the same length as rows (filtered along the last axis, each row as
    it would be alone, in one call)."""
    sos_ro, zi = _bandpass_design(band_rad_s, fs_hz)
    sos = np.array(sos_ro)  # scipy's sosfilt needs a writable array
    x = x - np.mean(x, axis=-1, keepdims=True)
    taps = 2 * sos.shape[0] + 1 - min(int(np.sum(sos[:, 2] == 0)), int(np.sum(sos[:, 5] == 0)))
    edge = 3 * taps
    if x.shape[-1] <= edge:
        return np.asarray(sps.sosfiltfilt(sos, x, axis=-1), dtype=float)
    first, last = x[..., :1], x[..., -1:]
    ext = np.concatenate(
        (2 * first - x[..., edge:0:-1], x, 2 * last - x[..., -2 : -(edge + 2) : -1]), axis=-1
    )
    # the state for each row: zi scaled by the row's first value (zi's rows are the sections)
    zi_rows = zi.reshape(zi.shape[0], *([1] * (ext.ndim - 1)), 2)
    y = sosfilt_rows(sos, ext, zi_rows * ext[..., :1][None])
    y = y[..., ::-1]
    y = sosfilt_rows(sos, y, zi_rows * y[..., :1][None])
    return np.asarray(y[..., ::-1][..., edge:-edge], dtype=float)


def half_cycles(
    time_s: FloatArray,
    stick_bp: FloatArray,
    response_amplitude_rad: FloatArray,
    lag_deg: FloatArray,
    target_amplitude_rad: FloatArray | None = None,
) -> HalfCycles:
    """Split the band-passed stick at its zero crossings and summarise each half-cycle.

    Crossing times are linearly interpolated between samples.
    """
    s = np.sign(stick_bp)
    idx = np.flatnonzero((s[:-1] * s[1:]) < 0)
    if idx.size < 2:
        empty = np.zeros(0)
        return HalfCycles(empty, empty, empty, empty, empty, empty, empty)
    x0, x1 = stick_bp[idx], stick_bp[idx + 1]
    frac = x0 / (x0 - x1)
    tc = time_s[idx] + frac * (time_s[idx + 1] - time_s[idx])
    starts, ends = tc[:-1], tc[1:]
    # half-cycle k holds samples idx[k] + 1 .. idx[k + 1] (never empty: crossings are distinct)
    bounds = idx + 1
    counts = np.diff(bounds).astype(float)
    peak = np.maximum.reduceat(np.abs(stick_bp), bounds)[:-1]
    resp = np.add.reduceat(response_amplitude_rad, bounds)[:-1] / counts
    z = np.add.reduceat(np.exp(1j * np.deg2rad(lag_deg)), bounds)[:-1]
    lag = np.where(np.abs(z) > 0, wrap_lag_deg(np.degrees(np.angle(z))), math.nan)
    tgt = np.full(starts.size, np.nan)
    if target_amplitude_rad is not None:
        tgt = np.add.reduceat(target_amplitude_rad, bounds)[:-1] / counts
    freq = math.pi / np.maximum(ends - starts, 1e-9)
    return HalfCycles(starts, ends, freq, peak, resp, lag, tgt)


@dataclass(frozen=True)
class _Grid:
    """What every channel of the band shares: the inputs on the uniform grid, the stick's rate
    RMS and its sample noise (none of them depends on the channel)."""

    grid: FloatArray
    x: FloatArray
    y: FloatArray
    target: FloatArray | None
    aggression: FloatArray
    stick_noise_rad: float


class SharedInputs:
    """One stick, attitude and target, checked and put on the grid once for every channel of the
    band (:func:`channel_features`): the features of each channel are those
    :func:`compute_features` gives for it alone, bit for bit."""

    def __init__(
        self,
        stick: SampledSignal,
        response: SampledSignal,
        config: DetectConfig,
        target: SampledSignal | None = None,
    ) -> None:
        self.stick, self.response, self.config, self.target = stick, response, config, target
        self.problem = _input_problem(stick, response)
        self.source_rate_hz = min(stick.rate_hz, response.rate_hz) if not self.problem else math.nan
        self._grid: _Grid | None = None
        self._span: tuple[float, float] | None = None

    def span_s(self) -> tuple[float, float]:
        """Where stick and attitude overlap. [s]"""
        if self._span is None:
            t0 = max(float(np.nanmin(self.stick.time_s)), float(np.nanmin(self.response.time_s)))
            t1 = min(float(np.nanmax(self.stick.time_s)), float(np.nanmax(self.response.time_s)))
            self._span = (t0, t1)
        return self._span

    def on_grid(self) -> _Grid:
        """The inputs on the uniform grid over their overlap, with what depends on them alone."""
        if self._grid is None:
            t0, t1 = self.span_s()
            fs = self.config.grid_rate_hz
            grid = t0 + np.arange(math.floor((t1 - t0) * fs) + 1) / fs
            x = _on_grid(self.stick, grid)
            tg = None
            if self.target is not None and self.target.time_s.size >= 4:
                tg = _on_grid(self.target, grid)
            rate = np.gradient(x, 1.0 / fs)
            n_win = max(1, round(_AGGRESSION_WINDOW_S * fs))
            kernel = np.ones(n_win) / n_win
            self._grid = _Grid(
                grid=grid,
                x=x,
                y=_on_grid(self.response, grid),
                target=tg,
                aggression=np.sqrt(np.convolve(rate * rate, kernel, mode="same")),
                stick_noise_rad=stick_noise_rad(self.stick.values),
            )
        return self._grid


def _input_problem(stick: SampledSignal, response: SampledSignal) -> str:
    """Why the inputs cannot be put on a grid at all ("" when they can)."""
    for name, sig in (("stick", stick), ("attitude", response)):
        ok = np.isfinite(sig.values) & np.isfinite(sig.time_s)
        if np.count_nonzero(ok) < 4:
            return f"fewer than 4 finite samples of the {name}"
        if np.any(np.diff(sig.time_s[ok]) < 0):
            return f"the {name}'s time stamps go backwards; split the log into segments first"
    return ""


def compute_features(
    stick: SampledSignal,
    response: SampledSignal,
    config: DetectConfig,
    target: SampledSignal | None = None,
    band_rad_s: tuple[float, float] | None = None,
) -> Features | str:
    """Build the shared features of one channel of the band, or return the reason the data
    cannot support them.

    Parameters
    ----------
    stick
        The pilot's input, in rad-equivalent (convert a normalised stick first).
    response
        The attitude on the same axis. [rad]
    config
        Band, grid rate and the sample-rate rule.
    target
        The tracking task's target on the same axis, where the log has one (simulators, trainers).
        [rad]
    band_rad_s
        The channel (one of :meth:`DetectConfig.channels`); by default the first, upper one
        (1-10 rad/s with the defaults). [rad/s]

    Returns
    -------
    Features, or a sentence saying why detection is not possible (too short, too slow, no overlap).
    """
    return channel_features(SharedInputs(stick, response, config, target), band_rad_s)


def channel_features(
    inputs: SharedInputs, band_rad_s: tuple[float, float] | None = None
) -> Features | str:
    """:func:`compute_features` for one channel of inputs already checked and put on the grid
    (what the channels share is computed once; the stick, attitude and target band-passed
    together, each as it would be alone)."""
    config = inputs.config
    if inputs.problem:
        return inputs.problem
    source_rate = inputs.source_rate_hz
    channel = config.channels()[0] if band_rad_s is None else band_rad_s
    band = band_for_rate(source_rate, config, channel)
    if band is None:
        nyq = math.pi * source_rate
        return (
            f"the log is sampled at {source_rate:.2g} Hz (Nyquist {nyq:.2g} rad/s), too slow for the "
            f"PIO band {channel[0]:g}-{channel[1]:g} rad/s"
        )
    t0, t1 = inputs.span_s()
    fs = config.grid_rate_hz
    floor = max(band[0], config.short_log_low_rad_s)
    shortest = 3.0 * 2.0 * math.pi / floor
    if t1 - t0 < shortest:
        return (
            f"stick and attitude overlap for {max(t1 - t0, 0.0):.1f} s; at least {shortest:.0f} s "
            f"(three cycles at {floor:g} rad/s) is needed"
        )
    held = band_for_duration(t1 - t0, band)
    if held is None:
        return (
            f"stick and attitude overlap for {t1 - t0:.1f} s, too short for three cycles in "
            f"{band[0]:g}-{band[1]:.3g} rad/s"
        )
    band = held
    g = inputs.on_grid()
    nyq_top = 2.0 * math.pi * source_rate / config.min_samples_per_cycle
    fband = (band[0] / config.filter_margin, min(band[1] * config.filter_margin, nyq_top))
    fband = (fband[0], max(fband[1], band[1]))
    rows = [g.x, g.y] if g.target is None else [g.x, g.y, g.target]
    filtered = _bandpass(np.stack(rows), fband, fs)
    analytic = analytic_rows(filtered)
    xb, yb = filtered[0], filtered[1]
    za, zb = analytic[0], analytic[1]
    tb: FloatArray | None = None
    amp_t: FloatArray | None = None
    lines: TargetLines | None = None
    if g.target is not None:
        tb = filtered[2]
        amp_t = np.abs(analytic[2]).astype(float)
        lines = target_lines(g.target, fs, fband)
    lag = wrap_lag_deg(np.degrees(np.angle(za * np.conj(zb))))
    amp_x = np.abs(za).astype(float)
    amp_y = np.abs(zb).astype(float)
    return Features(
        time_s=g.grid,
        rate_hz=fs,
        source_rate_hz=source_rate,
        band_rad_s=band,
        filter_band_rad_s=fband,
        stick=g.x,
        response=g.y,
        stick_bp=xb,
        response_bp=yb,
        stick_amplitude_rad=amp_x,
        response_amplitude_rad=amp_y,
        lag_deg=lag,
        stick_rate_rms_rad_s=g.aggression,
        half_cycles=half_cycles(g.grid, xb, amp_y, lag, amp_t),
        target_bp=tb,
        target_amplitude_rad=amp_t,
        stick_noise_rad=g.stick_noise_rad,
        target_lines=lines,
    )
