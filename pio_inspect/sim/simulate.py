"""Single and batched closed-loop runs: typed results over the numba kernel."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from parsers.record import FloatArray

from ..config import ModelConfig
from ..errors import ConfigError
from ..loop.compensator import STATE_SLOTS, Compensator, StepFunction, identity_step
from ..loop.pcd import PCD
from . import kernel as _k
from .discrete import VehicleFOH, lead_lag, low_pass, vehicle_foh
from .tasks import GainSchedule, Remnant, gain_series, remnant_series, target_series, time_grid
from .verdict import (
    PIOVerdict,
    VerdictOptions,
    band_pass_sos,
    verdict_from_stats,
    verdict_windows,
)

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "BatchResult",
    "LoopInputs",
    "SimulationResult",
    "pack_parameters",
    "prepare",
    "run_prepared",
    "simulate",
    "simulate_batch",
    "task_verdict_options",
    "wrap_result",
]

_MAX_DT_S = 0.05
_MAX_SAMPLES = 4_000_000  # nine float64 histories: about 290 MB per run at the cap
_MAX_DELAY_S = 10.0


@dataclass(frozen=True)
class SimulationResult:
    """Time histories of one closed-loop run, on the grid ``time_s`` (SI units).

    Attributes
    ----------
    time_s
        Sample times ``k dt``. [s]
    target_rad
        Pitch-attitude target. [rad]
    pitch_rad, pitch_rate_rad_s
        Vehicle pitch attitude [rad] and pitch rate [rad/s].
    error_rad
        Tracking error, target minus pitch. [rad]
    pilot_out_rad
        Pilot output after its delay, remnant included. [rad of stick]
    pcd_out_rad
        The compensator's output (equal to ``pilot_out_rad`` without one). [rad]
    actuator_cmd_rad
        Actuator command, after the vehicle delay. [rad]
    surface_rad
        Actuator output. [rad]
    surface_rate_rad_s
        Actuator output rate over the step ending at each sample. [rad/s]
    rate_saturated
        True where that rate was at the limit.
    verdict
        The run's :class:`PIOVerdict`.
    dt_s
        Step. [s]
    use_pcd
        Whether the PCD was in the loop.
    kp_factor
        The pilot-gain multiplier on the grid. [-]
    compensator
        The compensator in the loop (the PCD included), or None.
    """

    time_s: FloatArray
    target_rad: FloatArray
    pitch_rad: FloatArray
    pitch_rate_rad_s: FloatArray
    error_rad: FloatArray
    pilot_out_rad: FloatArray
    pcd_out_rad: FloatArray
    actuator_cmd_rad: FloatArray
    surface_rad: FloatArray
    surface_rate_rad_s: FloatArray
    rate_saturated: np.ndarray[Any, np.dtype[np.bool_]]
    verdict: PIOVerdict
    dt_s: float
    use_pcd: bool
    kp_factor: FloatArray
    compensator: Compensator | None = None

    def to_pandas(self) -> pd.DataFrame:
        """The histories as a DataFrame, one column per signal (names carry the unit)."""
        import pandas as pd

        return pd.DataFrame(
            {
                "time_s": self.time_s,
                "target_rad": self.target_rad,
                "pitch_rad": self.pitch_rad,
                "pitch_rate_rad_s": self.pitch_rate_rad_s,
                "error_rad": self.error_rad,
                "pilot_out_rad": self.pilot_out_rad,
                "pcd_out_rad": self.pcd_out_rad,
                "actuator_cmd_rad": self.actuator_cmd_rad,
                "surface_rad": self.surface_rad,
                "surface_rate_rad_s": self.surface_rate_rad_s,
                "rate_saturated": self.rate_saturated,
                "kp_factor": self.kp_factor,
            }
        )


@dataclass(frozen=True)
class LoopInputs:
    """Everything the kernel needs for one run (packed parameters and sampled inputs).

    Built by :func:`prepare`; exposed so the reference loop and benchmarks run the exact same
    inputs as :func:`simulate`.
    """

    n: int
    dt_s: float
    p: FloatArray
    ip: np.ndarray[Any, np.dtype[np.int64]]
    step: StepFunction
    cp: FloatArray
    vehicle: VehicleFOH
    time_s: FloatArray
    target: FloatArray
    kpfac: FloatArray
    remnant: FloatArray
    sos: FloatArray
    i_a: int
    i_b: int
    use_pcd: bool
    verdict_options: VerdictOptions
    compensator: Compensator | None = None


def _check_dt(dt_s: float) -> None:
    if not (isinstance(dt_s, int | float) and math.isfinite(dt_s) and 0 < dt_s <= _MAX_DT_S):
        raise ValueError(f"dt_s must be a step in (0, {_MAX_DT_S}] s, got {dt_s!r}")


def _samples(config: ModelConfig, dt_s: float, duration_s: float | None, target: Any) -> int:
    if target is not None:
        n = int(np.asarray(target).size)
        if duration_s is not None and abs((n - 1) * dt_s - duration_s) > dt_s:
            raise ValueError(
                f"target_rad has {n} samples ({(n - 1) * dt_s:g} s at dt_s={dt_s:g}) but "
                f"duration_s={duration_s:g}; give one or make them agree"
            )
        if n < 2:
            raise ValueError("target_rad needs at least 2 samples")
        return n
    dur = config.input.duration_s if duration_s is None else duration_s
    if not (math.isfinite(dur) and dur > 0):
        raise ValueError(f"duration_s must be > 0, got {dur!r}")
    n = round(dur / dt_s) + 1
    if n > _MAX_SAMPLES:
        raise ValueError(
            f"{dur:g} s at dt_s={dt_s:g} is {n} steps, more than {_MAX_SAMPLES}; "
            "use a larger step or a shorter run"
        )
    return n


def _split_delay(delay_s: float, dt_s: float) -> tuple[int, float]:
    steps = delay_s / dt_s
    whole = math.floor(steps + 1e-9)
    frac = steps - whole
    return whole, (0.0 if abs(frac) < 1e-9 else frac)


def _resolve_pcd(config: ModelConfig, use_pcd: bool | None) -> bool:
    if use_pcd is None:
        return config.pcd is not None
    if use_pcd and config.pcd is None:
        raise ConfigError(config.path, "pcd", "use_pcd=True needs a [pcd] table in the config.")
    return bool(use_pcd)


def _compensator(
    config: ModelConfig, use_pcd: bool | None, compensator: Compensator | None
) -> Compensator | None:
    """The compensator in the loop: ``compensator`` where given, else the PCD per ``use_pcd``."""
    if compensator is not None:
        return compensator
    return config.pcd if _resolve_pcd(config, use_pcd) else None


def pack_parameters(
    config: ModelConfig, dt_s: float
) -> tuple[FloatArray, np.ndarray[Any, np.dtype[np.int64]], VehicleFOH]:
    """The kernel's parameter arrays (``kernel.P_*``, ``kernel.IP_*``) and the vehicle.

    The compensator's step and its floats are :func:`compensator_step`.
    """
    pilot = config.pilot
    try:
        ll = lead_lag(pilot.tl_s, pilot.ti_s, dt_s)
    except ValueError as exc:
        raise ConfigError(config.path, "pilot.ti_s", f"must be > 0 when tl_s > 0 ({exc}).") from exc
    act = config.actuator
    a_phi, a_g0, a_g1 = low_pass(act.time_constant_s, dt_s)
    for key, delay in (("pilot.tau_s", pilot.tau_s), ("vehicle.delay_s", config.vehicle.delay_s)):
        if delay > _MAX_DELAY_S:
            raise ConfigError(
                config.path, key, f"a delay of {delay:g} s is beyond the simulator's {_MAX_DELAY_S:g} s."
            )
    tau_n, tau_f = _split_delay(pilot.tau_s, dt_s)
    vd_n, vd_f = _split_delay(config.vehicle.delay_s, dt_s)
    p = np.zeros(_k.P_LEN)
    p[_k.P_DT] = dt_s
    p[_k.P_KP] = pilot.kp
    p[_k.P_LL_R], p[_k.P_LL_PHI], p[_k.P_LL_G0], p[_k.P_LL_G1] = ll.r, ll.phi, ll.g0, ll.g1
    p[_k.P_TAU_FRAC] = tau_f
    p[_k.P_VD_FRAC] = vd_f
    p[_k.P_ACT_PHI], p[_k.P_ACT_G0], p[_k.P_ACT_G1] = a_phi, a_g0, a_g1
    p[_k.P_RATE] = math.inf if act.rate_limit_rad_s is None else act.rate_limit_rad_s
    p[_k.P_POS] = math.inf if act.position_limit_rad is None else act.position_limit_rad
    veh = vehicle_foh(config.vehicle.num, config.vehicle.den, dt_s)
    p[_k.P_DQ] = veh.dq
    ip = np.zeros(_k.IP_LEN, dtype=np.int64)
    ip[_k.IP_TAU_N] = tau_n
    ip[_k.IP_VD_N] = vd_n
    ip[_k.IP_NX] = veh.nx
    return p, ip, veh


def compensator_step(
    config: ModelConfig, use_pcd: bool | Compensator | None, dt_s: float
) -> tuple[StepFunction, FloatArray]:
    """The compensator's step and its floats for the kernel.

    ``use_pcd`` is a compensator to put in the loop, True for the configuration's PCD, or
    False/None for none (:func:`~pio_inspect.loop.compensator.identity_step`).
    """
    comp: Compensator | None
    if use_pcd is True:
        comp = config.pcd
    elif use_pcd is False or use_pcd is None:
        comp = None
    else:
        comp = use_pcd
    if comp is None:
        return identity_step, np.zeros(1)
    cp = np.asarray(comp.kernel_params(dt_s), dtype=float).ravel()
    return comp.kernel_step, np.ascontiguousarray(cp if cp.size else np.zeros(1))


def _series(values: Any, n: int, name: str) -> FloatArray:
    arr = np.ascontiguousarray(np.asarray(values, dtype=float).ravel())
    if arr.size != n:
        raise ValueError(f"{name} has {arr.size} samples, expected {n}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return arr


def task_verdict_options(
    config: ModelConfig, target_rad: FloatArray | None, options: VerdictOptions | None
) -> VerdictOptions:
    """``options`` (or the defaults) with notches at a configured sum-of-sines task's frequencies.

    A recorded ``target_rad`` replaces the task and adds no notch (give ``notch_rad_s`` for it).
    """
    opts = options or VerdictOptions()
    if target_rad is None and config.input.kind == "sines":
        notches = tuple(dict.fromkeys(opts.notch_rad_s + config.input.frequencies_rad_s))
        opts = dataclasses.replace(opts, notch_rad_s=notches)
    return opts


def prepare(
    config: ModelConfig,
    *,
    use_pcd: bool | None = None,
    dt_s: float = 0.001,
    duration_s: float | None = None,
    target_rad: FloatArray | None = None,
    remnant: Remnant | None = None,
    gain_schedule: GainSchedule | None = None,
    verdict_options: VerdictOptions | None = None,
    compensator: Compensator | None = None,
) -> LoopInputs:
    """Validate the options and sample the inputs for one run (see :func:`simulate`)."""
    _check_dt(dt_s)
    comp = _compensator(config, use_pcd, compensator)
    pcd_on = isinstance(comp, PCD)
    n = _samples(config, dt_s, duration_s, target_rad)
    t = time_grid(n, dt_s)
    target = (
        target_series(config.input, t) if target_rad is None else _series(target_rad, n, "target_rad")
    )
    p, ip, veh = pack_parameters(config, dt_s)
    step, cp = compensator_step(config, comp, dt_s)
    opts = task_verdict_options(config, target_rad, verdict_options)
    sos = band_pass_sos(dt_s, opts)
    i_a, i_b = verdict_windows(n, opts)
    return LoopInputs(
        n=n,
        dt_s=dt_s,
        p=p,
        ip=ip,
        step=step,
        cp=cp,
        vehicle=veh,
        time_s=t,
        target=target,
        kpfac=gain_series(gain_schedule, t),
        remnant=remnant_series(remnant, n, dt_s),
        sos=np.ascontiguousarray(sos.ravel()),
        i_a=i_a,
        i_b=i_b,
        use_pcd=pcd_on,
        verdict_options=opts,
        compensator=comp,
    )


def run_prepared(inputs: LoopInputs, options: VerdictOptions | None = None) -> SimulationResult:
    """Run the compiled kernel on prepared inputs and wrap the result.

    ``options`` None decides the verdict with the options :func:`prepare` resolved (its
    ``verdict_options`` with the task's notches), as :func:`simulate` does.
    """
    n = inputs.n
    outs = [np.zeros(n) for _ in range(9)]
    stats = np.zeros(_k.S_LEN)
    veh = inputs.vehicle
    _k.compiled_loop()(
        n,
        inputs.p,
        inputs.ip,
        _k.compiled_step(inputs.step),
        inputs.cp,
        np.zeros(STATE_SLOTS),
        veh.phi,
        veh.g0,
        veh.g1,
        veh.cq,
        veh.ct,
        inputs.target,
        inputs.kpfac,
        inputs.remnant,
        inputs.sos,
        inputs.sos.size // 6,
        inputs.i_a,
        inputs.i_b,
        2,
        *outs,
        np.zeros(int(inputs.ip[_k.IP_TAU_N]) + 2),
        np.zeros(int(inputs.ip[_k.IP_VD_N]) + 2),
        np.zeros(veh.nx),
        np.zeros(veh.nx),
        np.zeros(inputs.sos.size // 3),
        stats,
    )
    return wrap_result(inputs, outs, stats, options)


def wrap_result(
    inputs: LoopInputs,
    outs: Sequence[FloatArray],
    stats: FloatArray,
    options: VerdictOptions | None = None,
) -> SimulationResult:
    """Build a :class:`SimulationResult` from kernel outputs (theta, q, err, pilot, pcd, cmd,
    surf, rate, sat) and statistics; samples after a divergence are NaN.

    ``options`` None uses ``inputs.verdict_options``.
    """
    n = inputs.n
    done = int(stats[_k.S_NDONE])
    theta, q, err, pilot, pcd, cmd, surf, rate, sat = (np.asarray(o, dtype=float) for o in outs)
    if done < n:
        for arr in (theta, q, err, pilot, pcd, cmd, surf, rate):
            arr[done:] = np.nan
    opts = inputs.verdict_options if options is None else options
    verdict = verdict_from_stats(stats, n, inputs.dt_s, inputs.i_a, inputs.i_b, opts)
    return SimulationResult(
        time_s=inputs.time_s,
        target_rad=inputs.target,
        pitch_rad=theta,
        pitch_rate_rad_s=q,
        error_rad=err,
        pilot_out_rad=pilot,
        pcd_out_rad=pcd,
        actuator_cmd_rad=cmd,
        surface_rad=surf,
        surface_rate_rad_s=rate,
        rate_saturated=sat > 0.5,
        verdict=verdict,
        dt_s=inputs.dt_s,
        use_pcd=inputs.use_pcd,
        kp_factor=inputs.kpfac,
        compensator=inputs.compensator,
    )


def simulate(
    config: ModelConfig,
    *,
    use_pcd: bool | None = None,
    dt_s: float = 0.001,
    duration_s: float | None = None,
    target_rad: FloatArray | None = None,
    remnant: Remnant | None = None,
    gain_schedule: GainSchedule | None = None,
    verdict_options: VerdictOptions | None = None,
    compensator: Compensator | None = None,
) -> SimulationResult:
    """Simulate the closed loop of docs/how-it-works.md section 2 at a fixed step.

    Parameters
    ----------
    config
        Vehicle, actuator, pilot, optional PCD and the task (:mod:`pio_inspect.config`).
    use_pcd
        Put the PCD in the loop; None uses it when ``config.pcd`` is set.
    dt_s
        Step (at most 0.05 s). [s]
    duration_s
        Length of the run; None uses ``config.input.duration_s`` (or the target's length). [s]
    target_rad
        A recorded pitch target sampled on the grid ``k dt_s`` (replaces the configured task). [rad]
    remnant
        Pilot remnant added to the pilot's output, or None.
    gain_schedule
        Kp multiplier over time, or None for a constant Kp.
    verdict_options
        How the ``pio`` verdict is decided (defaults: :class:`VerdictOptions`).
    compensator
        A compensator (:mod:`pio_inspect.loop`) in place of the PCD; None: ``use_pcd`` decides.

    Returns
    -------
    SimulationResult

    Raises
    ------
    ConfigError
        If the configuration cannot be simulated (an improper pilot, ``use_pcd=True`` without a PCD).
    ValueError
        On a bad step, duration or input array.
    """
    inputs = prepare(
        config,
        use_pcd=use_pcd,
        dt_s=dt_s,
        duration_s=duration_s,
        target_rad=target_rad,
        remnant=remnant,
        gain_schedule=gain_schedule,
        verdict_options=verdict_options,
        compensator=compensator,
    )
    return run_prepared(inputs)


@dataclass(frozen=True)
class BatchResult:
    """Verdicts (and optionally pitch histories) of many runs on one time grid.

    Attributes
    ----------
    verdicts
        One :class:`PIOVerdict` per parameter set, in order.
    time_s
        The common grid. [s]
    pitch_rad
        ``(runs, samples)`` pitch histories when asked for (``keep_pitch=True``), else None. [rad]
    """

    verdicts: tuple[PIOVerdict, ...]
    time_s: FloatArray
    pitch_rad: FloatArray | None = None

    @property
    def pio(self) -> np.ndarray[Any, np.dtype[np.bool_]]:
        """The ``pio`` verdicts as an array."""
        return np.array([v.pio for v in self.verdicts], dtype=bool)

    @property
    def amplitude_deg(self) -> FloatArray:
        """Final-window amplitudes. [deg]"""
        return np.array([v.amplitude_deg for v in self.verdicts], dtype=float)

    @property
    def growth_ratio(self) -> FloatArray:
        """Growth ratios. [-]"""
        return np.array([v.growth_ratio for v in self.verdicts], dtype=float)

    @property
    def rate_saturated_fraction(self) -> FloatArray:
        """Rate-saturated fractions. [-]"""
        return np.array([v.rate_saturated_fraction for v in self.verdicts], dtype=float)


def simulate_batch(
    configs: Sequence[ModelConfig],
    *,
    use_pcd: bool | None = None,
    dt_s: float = 0.001,
    duration_s: float | None = None,
    target_rad: FloatArray | None = None,
    remnant: Remnant | None = None,
    gain_schedule: GainSchedule | None = None,
    keep_pitch: bool = False,
    verdict_options: VerdictOptions | None = None,
) -> BatchResult:
    """Run many parameter sets in parallel with the same options as :func:`simulate`.

    Every run uses the same grid, remnant and gain schedule; each uses its own configured task
    unless ``target_rad`` is given. ``use_pcd=None`` decides per configuration. Verdicts are
    identical to :func:`simulate`'s for the same configuration.

    Raises
    ------
    ValueError
        If the configurations' durations differ (give ``duration_s``) or on a bad option.
    """
    _check_dt(dt_s)
    if not configs:
        return BatchResult(verdicts=(), time_s=np.zeros(0))
    if duration_s is None and target_rad is None:
        durations = {c.input.duration_s for c in configs}
        if len(durations) > 1:
            raise ValueError(
                f"the configurations' durations differ ({sorted(durations)}); give duration_s"
            )
    n = _samples(configs[0], dt_s, duration_s, target_rad)
    t = time_grid(n, dt_s)
    runs = len(configs)
    packed = [pack_parameters(c, dt_s) for c in configs]
    steps = [compensator_step(c, _resolve_pcd(c, use_pcd), dt_s) for c in configs]
    nx_max = max(v.nx for _, _, v in packed)
    ncp = max(cp.size for _, cp in steps)
    p = np.zeros((runs, _k.P_LEN))
    ip = np.zeros((runs, _k.IP_LEN), dtype=np.int64)
    cps = np.zeros((runs, ncp))
    vphi = np.zeros((runs, nx_max * nx_max))
    vg0 = np.zeros((runs, nx_max))
    vg1 = np.zeros((runs, nx_max))
    vcq = np.zeros((runs, nx_max))
    vct = np.zeros((runs, nx_max))
    for r, ((pr, ipr, veh), (_, cp)) in enumerate(zip(packed, steps, strict=True)):
        p[r] = pr
        ip[r] = ipr
        ip[r, _k.IP_NX] = nx_max
        cps[r, : cp.size] = cp
        m = veh.nx
        block = np.zeros((nx_max, nx_max))
        block[:m, :m] = veh.phi.reshape(m, m)
        vphi[r] = block.ravel()
        vg0[r, :m] = veh.g0
        vg1[r, :m] = veh.g1
        vcq[r, :m] = veh.cq
        vct[r, :m] = veh.ct
    if target_rad is not None:
        targets = _series(target_rad, n, "target_rad")[None, :]
        index = np.zeros(runs, dtype=np.int64)
        task_opts = [task_verdict_options(configs[0], target_rad, verdict_options)]
    else:
        tasks = list(dict.fromkeys(c.input for c in configs))
        targets = np.stack([target_series(task, t) for task in tasks])
        where = {task: i for i, task in enumerate(tasks)}
        index = np.array([where[c.input] for c in configs], dtype=np.int64)
        first = {task: next(c for c in configs if c.input == task) for task in tasks}
        task_opts = [task_verdict_options(first[task], None, verdict_options) for task in tasks]
    filters = [band_pass_sos(dt_s, o) for o in task_opts]
    nsec = max(f.shape[0] for f in filters)
    sos = np.zeros((len(filters), nsec, 6))
    sos[:, :, 0] = 1.0  # identity sections pad the shorter filters (exactly, y = x)
    sos[:, :, 3] = 1.0
    for i, f in enumerate(filters):
        sos[i, : f.shape[0]] = f
    sos = np.ascontiguousarray(sos.reshape(len(filters), nsec * 6))
    opts = verdict_options or VerdictOptions()
    i_a, i_b = verdict_windows(n, opts)
    theta = np.zeros((runs, n if keep_pitch else 1))
    stats = np.zeros((runs, _k.S_LEN))
    kpfac = gain_series(gain_schedule, t)
    rem = remnant_series(remnant, n, dt_s)
    batch = _k.compiled_batch()
    # one batch per compensator step (each run's floats in its row of ``cps``)
    groups: dict[StepFunction, list[int]] = {}
    for r, (fn, _) in enumerate(steps):
        groups.setdefault(fn, []).append(r)
    for fn, rows in groups.items():
        sel = np.asarray(rows, dtype=np.int64)
        whole = sel.size == runs
        g_theta = theta if whole else np.ascontiguousarray(theta[sel])
        g_stats = stats if whole else np.ascontiguousarray(stats[sel])
        batch(
            n,
            p if whole else np.ascontiguousarray(p[sel]),
            ip if whole else np.ascontiguousarray(ip[sel]),
            _k.compiled_step(fn),
            cps if whole else np.ascontiguousarray(cps[sel]),
            *(a if whole else np.ascontiguousarray(a[sel]) for a in (vphi, vg0, vg1, vcq, vct)),
            targets,
            index if whole else np.ascontiguousarray(index[sel]),
            kpfac,
            rem,
            sos,
            nsec,
            i_a,
            i_b,
            keep_pitch,
            g_theta,
            g_stats,
        )
        if not whole:
            theta[sel] = g_theta
            stats[sel] = g_stats
    verdicts = tuple(
        verdict_from_stats(stats[r], n, dt_s, i_a, i_b, task_opts[index[r]]) for r in range(runs)
    )
    if keep_pitch:
        for r in range(runs):
            done = int(stats[r, _k.S_NDONE])
            theta[r, done:] = np.nan
    return BatchResult(verdicts=verdicts, time_s=t, pitch_rad=theta if keep_pitch else None)
