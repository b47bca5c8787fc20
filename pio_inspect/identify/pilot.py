"""The pilot in the crossover sense: fit ``Kp (TL s + 1)/(TI s + 1) exp(-tau s)`` from error to stick.

Two estimators, chosen by the data (``docs/identification.md``):

- **Frequency domain** when the target is a sum of sines: the pilot's response is estimated at the
  forcing frequencies as the ratio of the stick's and the error's Fourier coefficients (remnant is
  small there, so the closed-loop bias of a plain regression is avoided), then the model is fitted to
  those points in log-magnitude and phase.
- **Time domain** otherwise: an output-error fit of the stick from the error, with a delay search.
  ``Kp`` and a stick offset enter linearly and are solved exactly for every candidate
  ``(TL, TI, tau)``; those three are searched on a grid and refined with bounded least squares from
  the best starts (multistart).

Both report the parameters' covariance (from the Jacobian at the optimum; the time-domain one is
inflated for autocorrelated residuals), the VAF of the stick and the window used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
from scipy import optimize, signal

from parsers.record import FloatArray
from parsers.timed_text import TimedText

from ..loop.pilot import Pilot
from .lti import lstsq, residual_inflation, vaf

__all__ = [
    "PilotFitMethod",
    "PilotModelFit",
    "PilotParams",
    "find_forcing",
    "fit_pilot_frequency",
    "fit_pilot_regulation",
    "fit_pilot_time",
    "pilot_response",
    "regulation_error",
    "regulation_errors",
    "response_std",
    "simulate_pilot",
    "sine_coefficients",
]

PilotFitMethod = Literal["frequency-domain", "time-domain", "regulation-fallback"]
Confidence = Literal["high", "medium", "low"]

#: Parameter bounds of the fits: lead and lag [s] up to the top of McRuer's range (docs/sources.md:
#: TL up to about 1-2 s; corners below 0.5 rad/s lie under the usual forcing band, where the lead,
#: the lag and Kp trade off freely), delay [s] wider than McRuer's 0.1-0.4 s so that a bound hit
#: is visible rather than forced. A parameter at its bound is reported in the fit's notes.
TL_BOUNDS_S = (0.0, 2.0)
TI_BOUNDS_S = (0.001, 2.0)
TAU_BOUNDS_S = (0.0, 0.6)
#: Width of the prior on TL - TI in the frequency-domain fit. [s]
LEAD_LAG_PRIOR_S = 0.5


#: McRuer pilot parameters: the loop's one pilot type (:class:`pio_inspect.loop.pilot.Pilot`).
PilotParams = Pilot


def pilot_response(p: PilotParams, omega_rad_s: FloatArray) -> np.ndarray:
    """Frequency response of the pilot model at ``omega_rad_s`` (:meth:`Pilot.response`).
    [complex, stick unit / rad]"""
    return p.response(omega_rad_s)


def simulate_pilot(p: PilotParams, error: FloatArray, dt_s: float, offset: float = 0.0) -> FloatArray:
    """The model's stick for the sampled ``error`` [rad], plus ``offset`` (:meth:`Pilot.simulate`). [stick unit]"""
    return p.simulate(error, dt_s, offset)


def _shape(error: FloatArray, dt_s: float, tl: float, ti: float, tau: float) -> FloatArray:
    """Unit-gain lead-lag ``(TL s + 1)/(TI s + 1)`` of the delayed error, from steady state
    (:meth:`Pilot.simulate` with ``Kp = 1``)."""
    return Pilot(1.0, tl, ti, tau).simulate(error, dt_s)


@dataclass(frozen=True)
class PilotModelFit:
    """A fitted pilot model with its quality and uncertainty.

    Attributes
    ----------
    params
        The fitted parameters.
    std
        One-sigma uncertainty of ``kp``, ``tl_s``, ``ti_s``, ``tau_s`` (same units).
    covariance
        4 x 4 covariance of (kp, tl_s, ti_s, tau_s), row by row.
    vaf
        Variance of the stick accounted for by the model over the window. [-]
    window_s
        Start and end of the data used. [s]
    method
        Which estimator produced it.
    confidence
        ``"high"``, ``"medium"`` or ``"low"`` (rules in docs/identification.md).
    response_std_db, response_std_deg
        Largest one-sigma uncertainty of the fitted response's gain [dB] and phase [deg] over
        0.5-5 rad/s, propagated from the covariance.
    forcing_rad_s
        Forcing frequencies used (frequency-domain method). [rad/s]
    sample_rate_hz
        Rate of the data the fit used. [Hz]
    crossover_rad_s, phase_margin_deg
        Open-loop crossover and phase margin with the fitted vehicle (None until known). [rad/s], [deg]
    notes
        Caveats for the user (a :class:`~parsers.TimedText` where a caveat names times; the JSON
        carries its text on t = 0).
    alternatives
        The same fit about the other assumed references (regulation fallback: the slower and the
        faster one, :func:`fit_pilot_regulation`); what is derived from the parameters, such as the
        loop's margins, is only as sure as these agree. Empty for the other methods.
    """

    params: PilotParams
    std: PilotParams
    covariance: tuple[tuple[float, ...], ...]
    vaf: float
    window_s: tuple[float, float]
    method: PilotFitMethod
    confidence: Confidence
    response_std_db: float
    response_std_deg: float
    forcing_rad_s: tuple[float, ...] = ()
    sample_rate_hz: float = 0.0
    crossover_rad_s: float | None = None
    phase_margin_deg: float | None = None
    notes: tuple[str | TimedText, ...] = field(default=())
    alternatives: tuple[PilotParams, ...] = field(default=())

    def with_loop(self, crossover_rad_s: float | None, phase_margin_deg: float | None) -> PilotModelFit:
        """A copy with the open-loop crossover and phase margin filled in."""
        return replace(self, crossover_rad_s=crossover_rad_s, phase_margin_deg=phase_margin_deg)

    def to_dict(self) -> dict[str, object]:
        """The ``pilot_model`` object of ``analyse --json`` (the stable names first, docs/json.md)."""
        p, s = self.params, self.std
        return {
            "kp": p.kp,
            "tl_s": p.tl_s,
            "ti_s": p.ti_s,
            "tau_s": p.tau_s,
            "vaf": self.vaf,
            "crossover_rad_s": self.crossover_rad_s,
            "phase_margin_deg": self.phase_margin_deg,
            "window_s": list(self.window_s),
            "method": self.method,
            "confidence": self.confidence,
            "response_std_db": self.response_std_db,
            "response_std_deg": self.response_std_deg,
            "std": {"kp": s.kp, "tl_s": s.tl_s, "ti_s": s.ti_s, "tau_s": s.tau_s},
            "covariance": [list(r) for r in self.covariance],
            "forcing_rad_s": list(self.forcing_rad_s),
            "sample_rate_hz": self.sample_rate_hz,
            "notes": [str(n) for n in self.notes],
            "alternatives": [
                {"kp": a.kp, "tl_s": a.tl_s, "ti_s": a.ti_s, "tau_s": a.tau_s} for a in self.alternatives
            ],
        }


# ----------------------------------------------------------------------------- forcing detection


def sine_coefficients(x: FloatArray, dt_s: float, omega: FloatArray) -> np.ndarray:
    """Complex amplitudes of ``x`` at the frequencies ``omega``, fitted jointly by least squares.

    ``x`` is regressed on a constant, a linear trend and a cosine and a sine per frequency, so that
    lines closer than a DFT bin do not leak into each other; what is left (remnant, noise) is the
    regression residual. ``x(t) ~ Re(X_k exp(j w_k t))``. [complex, unit of x]
    """
    t = np.arange(x.size) * dt_s
    phase = np.outer(t, omega)
    basis = np.column_stack((np.ones_like(t), t - t.mean(), np.cos(phase), np.sin(phase)))
    coef = lstsq(basis, x)
    k = omega.size
    return np.asarray(coef[2 : 2 + k] - 1j * coef[2 + k :])


def _refine_lines(target: FloatArray, dt_s: float, omega0: FloatArray) -> FloatArray:
    """Refine line frequencies by a nonlinear least-squares sum-of-sines fit to the target.

    The target is smooth, so the fit runs on every ``stride``-th sample (at least eight samples per
    period of the fastest line), which keeps it cheap on fast logs.
    """
    stride = max(int(2 * np.pi / (dt_s * float(omega0.max()) * 8.0)), 1)
    x = target[::stride]
    t = np.arange(x.size) * dt_s * stride

    def resid(w: FloatArray) -> FloatArray:
        phase = np.outer(t, w)
        basis = np.column_stack((np.ones_like(t), t - t.mean(), np.cos(phase), np.sin(phase)))
        coef = lstsq(basis, x)
        return np.asarray(x - basis @ coef)

    span = 2 * np.pi / (t[-1] if t[-1] > 0 else 1.0)
    res = optimize.least_squares(
        resid,
        omega0,
        bounds=(omega0 - span, omega0 + span),
        x_scale=span * 0.1,
        max_nfev=30,
        tr_solver="lsmr",
    )
    return np.asarray(res.x, dtype=float)


def find_forcing(
    target: FloatArray,
    dt_s: float,
    *,
    max_rad_s: float = 30.0,
    min_lines: int = 3,
    max_lines: int = 40,
    power_share: float = 0.9,
    line_contrast: float = 100.0,
    max_residual: float = 0.05,
) -> tuple[float, ...]:
    """Forcing frequencies of a sum-of-sines target, or ``()`` when the target is not one.

    A target counts as a sum of sines when at least ``min_lines`` spectral lines (local maxima of the
    Hann periodogram, each at least 1e-3 of the strongest and with two or more cycles in the window)
    hold ``power_share`` of its variance, each standing ``line_contrast`` times above the median of
    the periodogram up to 14 bins either side outside every candidate's main lobe (a broadband target, such as random steps, has bumps but
    no such lines), and there are at most ``max_lines`` of them, their main lobes covering at most
    half of the band, and the sines at the refined frequencies leave less than ``max_residual`` of
    the target's variance unexplained. Each line's frequency is refined by parabolic interpolation
    of the log periodogram. [rad/s]
    """
    n = target.size
    x = signal.detrend(target)
    if n < 64 or float(np.std(x)) < 1e-6:
        return ()
    spec = np.fft.rfft(x * np.hanning(n))
    power = np.abs(spec) ** 2
    omega = 2 * np.pi * np.fft.rfftfreq(n, dt_s)
    d_omega = omega[1]
    total = float(power[1:].sum())
    if total <= 0:
        return ()
    peaks, _ = signal.find_peaks(power, height=1e-3 * float(power.max()))
    if peaks.size > 4 * max_lines:
        return ()
    lobe = np.zeros(power.size, dtype=bool)  # bins within the Hann main lobe of any candidate line
    for k in peaks:
        lobe[max(k - 2, 0) : k + 3] = True
    # where lines sit closer than the lobes, the floor is that of all the band's other bins
    top = int(np.searchsorted(omega, max_rad_s)) + 1
    if float(np.mean(lobe[1:top])) > 0.5:
        return ()  # candidate lines everywhere: a broadband spectrum (random steps), not a comb
    band = np.flatnonzero(~lobe[:top])
    band = band[band >= 1]
    global_floor = float(np.median(power[band])) if band.size >= 2 else math.nan
    lines: list[float] = []
    held_mask = np.zeros(power.size, dtype=bool)
    for k in peaks:
        if k < 2 or k >= power.size - 2 or omega[k] > max_rad_s:
            continue
        near = np.arange(max(k - 14, 1), min(k + 15, power.size))
        near = near[~lobe[near]]
        floor = float(np.median(power[near])) if near.size >= 2 else global_floor
        if not math.isfinite(floor) or power[k] < line_contrast * floor:
            continue  # a bump of a broadband spectrum, not a designed line
        held_mask[max(k - 2, 1) : k + 3] = True
        la, lb, lc = np.log(power[k - 1 : k + 2] + 1e-300)
        denom = la - 2 * lb + lc
        frac = 0.5 * (la - lc) / denom if denom < 0 else 0.0
        lines.append(float(omega[k] + frac * d_omega))
    held = float(power[held_mask].sum())
    if not min_lines <= len(lines) <= max_lines or held / total < power_share:
        return ()
    refined = np.sort(_refine_lines(x, dt_s, np.asarray(lines)))
    # a designed sum of sines is reproduced by its lines; a broadband target leaves a residual
    t = np.arange(n) * dt_s
    phase = np.outer(t, refined)
    basis = np.column_stack((np.ones_like(t), t - t.mean(), np.cos(phase), np.sin(phase)))
    resid = x - basis @ lstsq(basis, x)
    if float(np.var(resid)) > max_residual * float(np.var(x)):
        return ()
    return tuple(float(w) for w in refined)


# ----------------------------------------------------------------------------- frequency domain


@dataclass(frozen=True)
class _LineData:
    """What the frequency-domain fits compare the model with, at the forcing frequencies."""

    omega: FloatArray
    h_meas: np.ndarray  # stick / error (direct estimate)
    weight: FloatArray  # per line, for the direct estimate
    tu: np.ndarray | None = None  # stick / target (closed-loop estimate)
    te: np.ndarray | None = None  # error / target
    wu: FloatArray | None = None
    we: FloatArray | None = None
    plant: np.ndarray | None = None  # attitude / stick of the identified vehicle


def _params(theta: FloatArray) -> PilotParams:
    if theta.size == 2:
        return PilotParams(math.exp(theta[0]), 0.0, 0.0, float(theta[1]))
    return PilotParams(math.exp(theta[0]), float(theta[1]), float(theta[2]), float(theta[3]))


def _log_ratio(model: np.ndarray, meas: np.ndarray, w: FloatArray) -> FloatArray:
    ratio = model / meas
    return np.concatenate((np.log(np.abs(ratio)) * w, np.angle(ratio) * w))


def _fd_residual(theta: FloatArray, d: _LineData) -> FloatArray:
    p = _params(np.asarray(theta))
    h = pilot_response(p, d.omega)
    if (
        d.plant is not None
        and d.tu is not None
        and d.te is not None
        and d.wu is not None
        and d.we is not None
    ):
        sens = 1.0 / (1.0 + h * d.plant)
        parts = [_log_ratio(h * sens, d.tu, d.wu), _log_ratio(sens, d.te, d.we)]
    else:
        parts = [_log_ratio(h, d.h_meas, d.weight)]
    if theta.size == 4:
        # a weak prior that the lead and the lag cancel (TL = TI, a pure gain and delay): decisive
        # only where the data cannot tell a lead-lag pair from noise (corners below the band)
        parts.append(np.array([(theta[1] - theta[2]) / LEAD_LAG_PRIOR_S]))
    return np.concatenate(parts)


def _fit_gain_delay(d: _LineData, kp0: float) -> optimize.OptimizeResult:
    """The frequency-domain fit of ``Kp exp(-tau s)`` alone (multistart over tau)."""
    best: optimize.OptimizeResult | None = None
    for tau0 in (0.05, 0.15, 0.3, 0.45):
        res = optimize.least_squares(
            _fd_residual,
            [math.log(max(kp0, 1e-5)), tau0],
            bounds=([math.log(1e-6), TAU_BOUNDS_S[0]], [math.log(1e6), TAU_BOUNDS_S[1]]),
            args=(d,),
            tr_solver="lsmr",
        )
        if best is None or res.cost < best.cost:
            best = res
    assert best is not None
    return best


def _line_noise(x: FloatArray, dt_s: float, omega: FloatArray, coef: np.ndarray) -> FloatArray:
    """Noise variance of each line's coefficient: the residual's power at nearby unforced frequencies."""
    t = np.arange(x.size) * dt_s
    resid = x - x.mean() - np.real(np.exp(1j * np.outer(t, omega)) @ coef)
    resid = resid - resid.mean()
    d_omega = 2 * np.pi / (x.size * dt_s)
    offsets = np.array([-4.0, -3.0, -2.0, 2.0, 3.0, 4.0]) * d_omega
    out = np.empty(omega.size)
    for k, w in enumerate(omega):
        probe = w + offsets
        probe = probe[probe > 0]
        c = 2.0 / x.size * (np.exp(-1j * np.outer(probe, t)) @ resid)
        out[k] = float(np.mean(np.abs(c) ** 2))
    return out


def response_std(
    p: PilotParams, covariance: FloatArray, omega_rad_s: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """One-sigma uncertainty of the model's gain [dB] and phase [deg] at ``omega_rad_s``, from the covariance."""
    jw = 1j * np.asarray(omega_rad_s, dtype=float)
    jac = np.column_stack(
        (
            np.full(jw.shape, 1.0 / p.kp if p.kp else 0.0),
            jw / (1 + jw * p.tl_s),
            -jw / (1 + jw * p.ti_s),
            -jw,
        )
    )
    c = np.asarray(covariance, dtype=float)
    var_mag = np.einsum("ij,jk,ik->i", jac.real, c, jac.real)
    var_ph = np.einsum("ij,jk,ik->i", jac.imag, c, jac.imag)
    return (
        20.0 / math.log(10.0) * np.sqrt(np.maximum(var_mag, 0.0)),
        np.degrees(np.sqrt(np.maximum(var_ph, 0.0))),
    )


def _covariance_from_jac(
    jac: FloatArray, resid: FloatArray, scale: FloatArray, inflation: float, floor: float = 0.0
) -> FloatArray:
    dof = max(resid.size - jac.shape[1], 1)
    s2 = max(float(resid @ resid) / dof, floor) * inflation
    cov = np.linalg.pinv(jac.T @ jac) * s2
    return np.asarray(cov * np.outer(scale, scale))


def _as_tuple(cov: FloatArray) -> tuple[tuple[float, ...], ...]:
    return tuple(tuple(float(v) for v in row) for row in cov)


#: The band over which the fitted response's uncertainty is judged. [rad/s]
CONFIDENCE_BAND_RAD_S = (0.5, 5.0)


def _confidence(
    method: PilotFitMethod, fit_vaf: float, p: PilotParams, cov: FloatArray
) -> tuple[Confidence, float, float]:
    """Confidence class and the largest gain [dB] and phase [deg] one-sigma over the band."""
    omega = np.geomspace(*CONFIDENCE_BAND_RAD_S, 25)
    sd_db, sd_deg = response_std(p, cov, omega)
    db, deg = float(sd_db.max()), float(sd_deg.max())
    if method == "regulation-fallback" or not math.isfinite(fit_vaf) or fit_vaf < 0.3:
        return "low", db, deg
    if method == "frequency-domain" and fit_vaf >= 0.5 and db <= 0.5 and deg <= 5.0:
        return "high", db, deg
    if db <= 1.0 and deg <= 10.0:
        return "medium", db, deg
    return "low", db, deg


def _bound_notes(p: PilotParams) -> tuple[str, ...]:
    notes = []
    for name, v, (lo, hi) in (
        ("TL", p.tl_s, TL_BOUNDS_S),
        ("TI", p.ti_s, TI_BOUNDS_S),
        ("tau", p.tau_s, TAU_BOUNDS_S),
    ):
        if v <= lo + 1e-4 or v >= hi - 1e-4:
            notes.append(f"{name} sits at its bound ({v:.3g} s): the data do not pin it down.")
    return tuple(notes)


def fit_pilot_frequency(
    error: FloatArray,
    stick: FloatArray,
    dt_s: float,
    forcing_rad_s: tuple[float, ...],
    *,
    t0_s: float = 0.0,
    target: FloatArray | None = None,
    plant_response: np.ndarray | None = None,
) -> PilotModelFit:
    """Fit the pilot model at the forcing frequencies of a sum-of-sines task.

    With ``target`` and ``plant_response`` (the identified vehicle from stick to attitude at the
    forcing frequencies), the fit is *closed-loop*: the model's stick-to-target and error-to-target
    responses ``Wp S`` and ``S = 1/(1 + Wp P)`` are matched to the measured ones. The target is
    noise-free, so remnant fed back through the loop does not bias the estimate the way it biases
    the direct ratio of stick to error at lines where the error is small. Without them the fit
    uses that direct ratio.

    Parameters
    ----------
    error
        Tracking error, target minus attitude, on a uniform grid. [rad]
    stick
        The pilot's output on the same grid. [stick unit]
    dt_s
        Grid step. [s]
    forcing_rad_s
        Forcing frequencies (from :func:`find_forcing`). [rad/s]
    t0_s
        Time of the first sample, for ``window_s``. [s]
    target
        The target on the same grid. [rad]
    plant_response
        Vehicle from stick to attitude at ``forcing_rad_s``. [complex, rad per stick unit]
    """
    omega = np.asarray(forcing_rad_s, dtype=float)
    u_k = sine_coefficients(stick, dt_s, omega)
    e_k = sine_coefficients(error, dt_s, omega)
    h_meas = u_k / e_k
    rel_var = (
        _line_noise(stick, dt_s, omega, u_k) / np.abs(u_k) ** 2
        + _line_noise(error, dt_s, omega, e_k) / np.abs(e_k) ** 2
    )
    # ln|H| and arg H each carry about half the relative variance of H
    weight = 1.0 / np.sqrt(np.maximum(rel_var, 1e-4) / 2.0)
    data = _LineData(omega, h_meas, weight)
    if target is not None and plant_response is not None:
        r_k = sine_coefficients(target, dt_s, omega)
        rel_u = _line_noise(stick, dt_s, omega, u_k) / np.abs(u_k) ** 2
        rel_e = _line_noise(error, dt_s, omega, e_k) / np.abs(e_k) ** 2
        data = _LineData(
            omega,
            h_meas,
            weight,
            tu=u_k / r_k,
            te=e_k / r_k,
            wu=1.0 / np.sqrt(np.maximum(rel_u, 1e-4) / 2.0),
            we=1.0 / np.sqrt(np.maximum(rel_e, 1e-4) / 2.0),
            plant=np.asarray(plant_response, dtype=complex),
        )
    kp0 = float(np.median(np.abs(h_meas)))
    best: optimize.OptimizeResult | None = None
    lo = [math.log(1e-6), TL_BOUNDS_S[0], TI_BOUNDS_S[0], TAU_BOUNDS_S[0]]
    hi = [math.log(1e6), TL_BOUNDS_S[1], TI_BOUNDS_S[1], TAU_BOUNDS_S[1]]
    for tl0 in (0.05, 0.4, 1.5):
        for ti0 in (0.05, 0.4, 1.5):
            for tau0 in (0.1, 0.25, 0.4):
                x0 = [math.log(max(kp0, 1e-5)), tl0, ti0, tau0]
                res = optimize.least_squares(
                    _fd_residual,
                    x0,
                    bounds=(lo, hi),
                    args=(data,),
                    method="trf",
                    tr_solver="lsmr",
                )
                if best is None or res.cost < best.cost:
                    best = res
    assert best is not None
    th = best.x
    p = PilotParams(math.exp(th[0]), float(th[1]), float(th[2]), float(th[3]))
    cov = _covariance_from_jac(best.jac, best.fun, np.array([p.kp, 1.0, 1.0, 1.0]), 1.0, floor=1.0)
    notes = _bound_notes(p)
    # the nested gain-and-delay model (TL = TI = 0) wins where the lines cannot support a lead-lag
    # pair (Akaike's criterion on the weighted residuals, which are about unit variance)
    simple = _fit_gain_delay(data, kp0)
    if 2.0 * simple.cost + 2 * 2 <= 2.0 * best.cost + 2 * 4:
        p = PilotParams(math.exp(simple.x[0]), 0.0, 0.0, float(simple.x[1]))
        cov2 = _covariance_from_jac(simple.jac, simple.fun, np.array([p.kp, 1.0]), 1.0, floor=1.0)
        cov = np.zeros((4, 4))
        cov[np.ix_([0, 3], [0, 3])] = cov2
        notes = (
            f"the {omega.size} forcing lines ({omega.min():.2g}-{omega.max():.2g} rad/s) do not "
            "support a lead-lag pair: gain and delay only (TL = TI = 0).",
        )
    sd = PilotParams(*(float(math.sqrt(max(c, 0.0))) for c in np.diag(cov)))
    model = simulate_pilot(p, error - error.mean(), dt_s)
    offset = float(np.mean(stick - model))
    fit_vaf = vaf(stick, model + offset)
    conf, sd_db, sd_deg = _confidence("frequency-domain", fit_vaf, p, cov)
    return PilotModelFit(
        params=p,
        std=sd,
        covariance=_as_tuple(cov),
        vaf=fit_vaf,
        window_s=(t0_s, t0_s + (error.size - 1) * dt_s),
        method="frequency-domain",
        confidence=conf,
        response_std_db=sd_db,
        response_std_deg=sd_deg,
        forcing_rad_s=tuple(float(w) for w in omega),
        sample_rate_hz=1.0 / dt_s,
        notes=notes,
    )


# ----------------------------------------------------------------------------- time domain


def _td_project(
    error: FloatArray, stick: FloatArray, dt_s: float, tl: float, ti: float, tau: float
) -> tuple[FloatArray, float, float]:
    """Residual and the linear parameters (kp, offset) for fixed (TL, TI, tau)."""
    x = _shape(error, dt_s, tl, ti, tau)
    a = np.column_stack((x, np.ones_like(x)))
    coef = lstsq(a, stick)
    return stick - a @ coef, float(coef[0]), float(coef[1])


def fit_pilot_time(
    error: FloatArray,
    stick: FloatArray,
    dt_s: float,
    *,
    t0_s: float = 0.0,
    method: PilotFitMethod = "time-domain",
) -> PilotModelFit:
    """Output-error fit of the pilot model with a delay search (multistart, bounded).

    Parameters
    ----------
    error
        Tracking error (or, for the regulation fallback, reference minus attitude). [rad]
    stick
        The pilot's output. [stick unit]
    dt_s
        Grid step. [s]
    t0_s
        Time of the first sample, for ``window_s``. [s]
    method
        Recorded in the result (``"time-domain"`` or ``"regulation-fallback"``).
    """
    tau_grid = np.arange(0.0, TAU_BOUNDS_S[1] + 1e-9, 0.04)
    lead_lag = [(0.0, 0.001), (0.2, 0.1), (0.5, 0.5), (1.0, 0.2), (0.2, 1.0), (1.5, 1.5), (0.05, 0.5)]
    scored: list[tuple[float, tuple[float, float, float]]] = []
    for tau in tau_grid:
        for tl, ti in lead_lag:
            r, kp, _ = _td_project(error, stick, dt_s, tl, ti, float(tau))
            if kp > 0:
                scored.append((float(r @ r), (tl, ti, float(tau))))
    scored.sort(key=lambda s: s[0])
    lo = [TL_BOUNDS_S[0], TI_BOUNDS_S[0], TAU_BOUNDS_S[0]]
    hi = [TL_BOUNDS_S[1], TI_BOUNDS_S[1], TAU_BOUNDS_S[1]]

    def resid(th: FloatArray) -> FloatArray:
        return _td_project(error, stick, dt_s, float(th[0]), float(th[1]), float(th[2]))[0]

    best: optimize.OptimizeResult | None = None
    for _, x0 in scored[:4] or [(0.0, (0.3, 0.3, 0.2))]:
        res = optimize.least_squares(
            resid, x0, bounds=(lo, hi), diff_step=1e-3, x_scale=[0.3, 0.3, 0.05], tr_solver="lsmr"
        )
        if best is None or res.cost < best.cost:
            best = res
    assert best is not None
    tl, ti, tau = (float(v) for v in best.x)
    r, kp, offset = _td_project(error, stick, dt_s, tl, ti, tau)
    p = PilotParams(kp, tl, ti, tau)
    # covariance of all five parameters (kp, TL, TI, tau, offset) from a finite-difference Jacobian
    theta = np.array([kp, tl, ti, tau, offset])
    steps = np.array([max(1e-4 * abs(kp), 1e-9), 1e-3, 1e-3, 1e-3, 1e-6 + 1e-4 * abs(offset)])

    def full(th: FloatArray) -> FloatArray:
        q = PilotParams(
            float(th[0]),
            max(float(th[1]), 0.0),
            max(float(th[2]), TI_BOUNDS_S[0]),
            max(float(th[3]), 0.0),
        )
        return np.asarray(stick - simulate_pilot(q, error, dt_s, float(th[4])))

    jac = np.empty((r.size, 5))
    for i in range(5):
        d = np.zeros(5)
        d[i] = steps[i]
        jac[:, i] = (full(theta + d) - full(theta - d)) / (2 * steps[i])
    cov5 = _covariance_from_jac(jac, r, np.ones(5), residual_inflation(r))
    cov = cov5[:4, :4]
    sd = PilotParams(*(float(math.sqrt(max(c, 0.0))) for c in np.diag(cov)))
    fit_vaf = vaf(stick, stick - r)
    conf, sd_db, sd_deg = _confidence(method, fit_vaf, p, cov)
    notes = _bound_notes(p)
    return PilotModelFit(
        params=p,
        std=sd,
        covariance=_as_tuple(cov),
        vaf=fit_vaf,
        window_s=(t0_s, t0_s + (error.size - 1) * dt_s),
        method=method,
        confidence=conf,
        response_std_db=sd_db,
        response_std_deg=sd_deg,
        sample_rate_hz=1.0 / dt_s,
        notes=notes,
    )


#: The regulation fallback's reference: the attitude below this cutoff. [rad/s]
REGULATION_CUTOFF_RAD_S = 0.6
#: The factor on the cutoff taken as the assumption's one-sigma range (the fallback refits at the
#: cutoff divided and multiplied by it, :func:`fit_pilot_regulation`). [-]
REGULATION_CUTOFF_FACTOR = 2.0


def regulation_errors(attitude: FloatArray, dt_s: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The fallback's errors about the nominal reference, then the slower and the faster one. [rad]

    The cutoffs are :data:`REGULATION_CUTOFF_RAD_S` and it divided and multiplied by
    :data:`REGULATION_CUTOFF_FACTOR` (:func:`regulation_error`); the input of
    :func:`fit_pilot_regulation`.
    """
    c, f = REGULATION_CUTOFF_RAD_S, REGULATION_CUTOFF_FACTOR
    return (
        regulation_error(attitude, dt_s, c),
        regulation_error(attitude, dt_s, c / f),
        regulation_error(attitude, dt_s, c * f),
    )


def _theta(p: PilotParams) -> FloatArray:
    return np.array([p.kp, p.tl_s, p.ti_s, p.tau_s])


def _gain_phase(p: PilotParams, omega_rad_s: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The model's gain [dB] and its phase [deg], continuous in frequency (no wrapping)."""
    w = np.asarray(omega_rad_s, dtype=float)
    gain = np.abs(p.response(w))
    phase = np.arctan(p.tl_s * w) - np.arctan(p.ti_s * w) - p.tau_s * w
    return 20.0 * np.log10(np.maximum(gain, 1e-300)), np.degrees(phase)


def fit_pilot_regulation(
    errors: tuple[FloatArray, FloatArray, FloatArray],
    stick: FloatArray,
    dt_s: float,
    *,
    t0_s: float = 0.0,
) -> PilotModelFit:
    """The regulation fallback, its uncertainty including the assumed reference's.

    Without a target the error is an assumption: the attitude about a reference slower than
    :data:`REGULATION_CUTOFF_RAD_S`. A pilot who tracks a task the log does not hold moves the
    attitude above that cutoff too, and the fit then depends on it (on the sample PIO flight without
    its target: tau 0.60, 0.52 and 0.06 s at 0.3, 0.6 and 1.2 rad/s, truth 0.18 s), which the
    residuals of one fit cannot show. So the fit is repeated about the slower and the faster
    reference (a factor :data:`REGULATION_CUTOFF_FACTOR` either way, taken as one sigma of the
    assumption) and their deviations ``d1``, ``d2`` from the nominal fit add
    ``(d1 d1' + d2 d2') / 2`` to its covariance; a note gives the range.

    Parameters
    ----------
    errors
        From :func:`regulation_errors` (nominal, slower, faster reference). [rad]
    stick
        The pilot's output on the same grid. [stick unit]
    dt_s
        Grid step. [s]
    t0_s
        Time of the first sample, for ``window_s``. [s]
    """
    nominal, *others = (
        fit_pilot_time(e, stick, dt_s, t0_s=t0_s, method="regulation-fallback") for e in errors
    )
    th = _theta(nominal.params)
    dev = [_theta(o.params) - th for o in others]
    cov0 = np.asarray(nominal.covariance, dtype=float)
    cov = cov0 + sum(np.outer(d, d) for d in dev) / len(dev)
    sd = PilotParams(*(float(math.sqrt(max(c, 0.0))) for c in np.diag(cov)))
    # the response's spread from the alternatives' own responses (exact: far too large a spread
    # for the covariance's linear propagation), with the nominal fit's noise
    omega = np.geomspace(*CONFIDENCE_BAND_RAD_S, 25)
    noise_db, noise_deg = response_std(nominal.params, cov0, omega)
    db0, deg0 = _gain_phase(nominal.params, omega)
    each = [_gain_phase(o.params, omega) for o in others]
    sys_db = np.mean([(db - db0) ** 2 for db, _ in each], axis=0)
    sys_deg = np.mean([(deg - deg0) ** 2 for _, deg in each], axis=0)
    sd_db = float(np.sqrt(noise_db**2 + sys_db).max())
    sd_deg = float(np.sqrt(noise_deg**2 + sys_deg).max())
    kps = [f.params.kp for f in (nominal, *others)]
    taus = [f.params.tau_s for f in (nominal, *others)]
    c, f = REGULATION_CUTOFF_RAD_S, REGULATION_CUTOFF_FACTOR
    note = (
        f"no target, so the reference is assumed (the attitude below {c:.2g} rad/s); about "
        f"references below {c / f:.2g}, {c:.2g} and {c * f:.2g} rad/s the fit gives Kp "
        f"{min(kps):.3g}-{max(kps):.3g}, tau {min(taus):.2f}-{max(taus):.2f} s: that spread is "
        "in its std."
    )
    return replace(
        nominal,
        std=sd,
        covariance=_as_tuple(cov),
        response_std_db=sd_db,
        response_std_deg=sd_deg,
        notes=(*nominal.notes, note),
        alternatives=tuple(o.params for o in others),
    )


def regulation_error(
    attitude: FloatArray, dt_s: float, cutoff_rad_s: float = REGULATION_CUTOFF_RAD_S
) -> FloatArray:
    """The fallback error where a log has no target: a zero-phase low-pass of the attitude minus the attitude. [rad]

    The pilot is assumed to regulate about a reference that moves slower than ``cutoff_rad_s``
    (second-order Butterworth, applied forwards and backwards).
    """
    nyq = math.pi / dt_s
    wn = min(cutoff_rad_s / nyq, 0.99)
    sos = signal.butter(2, wn, output="sos")
    ref = signal.sosfiltfilt(sos, attitude)
    return np.asarray(ref - attitude, dtype=float)
