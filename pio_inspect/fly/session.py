"""One tracking session flown by the pilot model in a JSBSim aircraft.

The loop, at JSBSim's step ``dt`` (step ``k`` at ``t_k = k dt``), in order:

1. read the flown axis's attitude and rate from JSBSim (the state at ``t_k``);
2. error ``e = target - (attitude - start attitude)``; the pilot ``Kp g(t) (TL s + 1)/(TI s + 1)``
   with its delay ``tau`` and remnant (the blocks of :mod:`pio_inspect.sim`: the same first-order
   hold discretisations, the same task, remnant and gain-schedule series), in rad of surface;
3. the stick: the pilot's output over the aircraft's full nose-up (or right-roll) deflection,
   clipped to its travel [-1, 1];
4. the compensator, when one is given (the PCD ``k |x| sign(W x)``, ``W = (T1 s + 1)/(T2 s + 1)``, or
   any compensator of :mod:`pio_inspect.loop`): its own step, the one the compiled loop of
   :mod:`pio_inspect.sim` calls, here called as plain Python each step;
5. the actuator: ``1/(T s + 1)`` (first-order hold of its command), its output rate clipped to the
   rate limit and the surface (trim plus deflection) to the aircraft's deflection range and an
   optional position limit;
6. the surface is turned into the normalised command that the aircraft's own flight-control
   system maps back to it (:class:`~.engine.SurfaceScale`), and JSBSim advances one step.

A session whose attitude leaves the start attitude by more than ``attitude_limit_rad`` (or that
comes within 30 m of the ground) is stopped there; :class:`FlownSession` says why and when.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from parsers.record import FloatArray

from ..config import ActuatorConfig, InputConfig, PCDConfig, PilotConfig
from ..loop.compensator import STATE_SLOTS, Compensator
from ..sim.discrete import lead_lag, low_pass
from ..sim.tasks import GainSchedule, Remnant, gain_series, remnant_series, target_series, time_grid
from .engine import FlightCondition, OpenAircraft, open_aircraft

if TYPE_CHECKING:
    from pathlib import Path

__all__ = ["FlownSession", "SessionSpec", "Stop", "fly", "fly_open"]

_GROUND_M = 30.0
_DEFAULT_ACTUATOR = ActuatorConfig(time_constant_s=0.05)
_FT = 0.3048
_KT = 1852.0 / 3600.0


@dataclass(frozen=True)
class SessionSpec:
    """What to fly.

    Attributes
    ----------
    aircraft
        JSBSim aircraft name (e.g. ``c172p``).
    condition
        Speed, altitude, trim.
    pilot
        McRuer pilot; ``kp`` in rad of surface per rad of error. [rad/rad, s]
    task
        The tracking task (its ``duration_s`` is the session's length); the target is relative to
        the start attitude.
    actuator
        Time constant, rate limit and optional position limit (of the deflection from trim). [s, rad/s, rad]
    axis
        ``"pitch"`` or ``"roll"``.
    pcd
        The PCD between stick and actuator, or None.
    remnant
        Pilot remnant (rad of surface), or None.
    gain_schedule
        Multiplier of Kp over time, or None.
    attitude_limit_rad
        The session stops when the attitude leaves the start attitude by more than this. [rad]
    dt_s
        JSBSim's step (and the log's sample interval). [s]
    compensator
        Any compensator (:mod:`pio_inspect.loop`) between stick and actuator, in rad of surface;
        give it or ``pcd``, not both.
    """

    aircraft: str
    condition: FlightCondition
    pilot: PilotConfig
    task: InputConfig
    actuator: ActuatorConfig = _DEFAULT_ACTUATOR
    axis: Literal["pitch", "roll"] = "pitch"
    pcd: PCDConfig | None = None
    remnant: Remnant | None = None
    gain_schedule: GainSchedule | None = None
    attitude_limit_rad: float = math.radians(60.0)
    dt_s: float = 0.01
    compensator: Compensator | None = None

    @property
    def corrector(self) -> Compensator | None:
        """The compensator that flies: ``compensator``, else ``pcd``, else None."""
        return self.compensator if self.compensator is not None else self.pcd

    def __post_init__(self) -> None:
        if self.compensator is not None and self.pcd is not None:
            raise ValueError("give a compensator or a PCD, not both")
        if not (math.isfinite(self.dt_s) and 0.001 <= self.dt_s <= 0.05):
            raise ValueError(f"dt_s must be in [0.001, 0.05] s, got {self.dt_s!r}")
        if not (math.isfinite(self.attitude_limit_rad) and 0 < self.attitude_limit_rad <= math.pi):
            raise ValueError(f"attitude_limit_rad must be in (0, pi], got {self.attitude_limit_rad!r}")
        if not (math.isfinite(self.task.duration_s) and 0 < self.task.duration_s <= 3600):
            raise ValueError(f"the duration must be in (0, 3600] s, got {self.task.duration_s!r}")
        if self.pilot.tl_s > 0 and self.pilot.ti_s <= 0:
            raise ValueError("the pilot's lag TI must be > 0 when its lead TL is")
        if self.pilot.tau_s > 5.0:
            raise ValueError(f"the pilot's delay must be at most 5 s, got {self.pilot.tau_s!r}")


@dataclass(frozen=True)
class Stop:
    """Why a session ended before its duration.

    Attributes
    ----------
    reason
        ``"attitude_limit"``, ``"ground"`` or ``"jsbsim"`` (JSBSim stopped the run).
    time_s
        When. [s]
    attitude_rad
        The attitude there (absolute). [rad]
    text
        One line for the user.
    """

    reason: Literal["attitude_limit", "ground", "jsbsim"]
    time_s: float
    attitude_rad: float
    text: str


@dataclass(frozen=True)
class FlownSession:
    """The histories of one flown session on the grid ``time_s`` (SI; pio-inspect's signs).

    Attributes
    ----------
    spec
        What was flown (the aircraft name as JSBSim spells it).
    time_s
        ``k dt``. [s]
    target_rad, attitude_rad
        Target and attitude, absolute (the target is the start attitude plus the task). [rad]
    rate_rad_s
        Body rate of the axis. [rad/s]
    pilot_rad
        Pilot output, remnant included, before the stick's travel limit. [rad of surface]
    stick
        Stick, normalised by ``full_scale_rad`` and clipped to [-1, 1]. [-]
    command_rad
        Actuator command: the stick, through the compensator when one flies. [rad of surface]
    surface_rad
        Actuator output, the deflection from the trim surface. [rad]
    surface_rate_rad_s
        Its rate over the step ending at each sample. [rad/s]
    rate_saturated
        True where that rate was at the limit.
    kp_factor
        The gain schedule on the grid. [-]
    airspeed_m_s, altitude_m
        Calibrated airspeed [m/s] and altitude above sea level [m].
    full_scale_rad
        Deflection at full stick (the aircraft's full nose-up / right-roll deflection). [rad]
    full_negative_rad
        The aircraft's full deflection the other way (magnitude). [rad]
    trimmed
        Whether the start was trimmed.
    trim_surface_rad
        Surface at the start. [rad]
    stop
        Why the session ended early, or None.
    """

    spec: SessionSpec
    time_s: FloatArray
    target_rad: FloatArray
    attitude_rad: FloatArray
    rate_rad_s: FloatArray
    pilot_rad: FloatArray
    stick: FloatArray
    command_rad: FloatArray
    surface_rad: FloatArray
    surface_rate_rad_s: FloatArray
    rate_saturated: np.ndarray[Any, np.dtype[np.bool_]]
    kp_factor: FloatArray
    airspeed_m_s: FloatArray
    altitude_m: FloatArray
    full_scale_rad: float
    full_negative_rad: float
    trimmed: bool
    trim_surface_rad: float
    stop: Stop | None = None
    notes: tuple[str, ...] = field(default=())

    @property
    def error_rad(self) -> FloatArray:
        """Tracking error, target minus attitude. [rad]"""
        out: FloatArray = self.target_rad - self.attitude_rad
        return out


def fly(spec: SessionSpec, *, root: Path | None = None) -> FlownSession:
    """Load, trim and fly ``spec`` (see the module docstring).

    Raises
    ------
    JSBSimMissingError, UnknownAircraftError, TrimFailedError, FlyError
        See :func:`~.engine.open_aircraft`.
    """
    opened = open_aircraft(spec.aircraft, spec.condition, axis=spec.axis, dt_s=spec.dt_s, root=root)
    return fly_open(opened, spec)


def fly_open(ac: OpenAircraft, spec: SessionSpec) -> FlownSession:
    """Fly ``spec`` in an aircraft already opened (and trimmed) by :func:`~.engine.open_aircraft`."""
    dt = ac.dt_s
    n = round(spec.task.duration_s / dt) + 1
    t = time_grid(n, dt)
    target = target_series(spec.task, t)
    kpfac = gain_series(spec.gain_schedule, t)
    rem = remnant_series(spec.remnant, n, dt)
    pilot = spec.pilot
    ll = lead_lag(pilot.tl_s, pilot.ti_s, dt)
    steps = pilot.tau_s / dt
    tau_n = math.floor(steps + 1e-9)
    tau_f = steps - tau_n
    if abs(tau_f) < 1e-9:
        tau_f = 0.0
    lp = tau_n + 2
    a_phi, a_g0, a_g1 = low_pass(spec.actuator.time_constant_s, dt)
    rate_lim = spec.actuator.rate_limit_rad_s
    rate_step = math.inf if rate_lim is None else rate_lim * dt
    pos_lim = spec.actuator.position_limit_rad
    fs = ac.scale.full_positive_rad
    s_trim = ac.trim_surface_rad
    hi = ac.scale.full_positive_rad - s_trim
    lo = -ac.scale.full_negative_rad - s_trim
    if pos_lim is not None:
        hi = min(hi, pos_lim)
        lo = max(lo, -pos_lim)
    comp = spec.corrector
    if comp is not None:
        comp_step = comp.kernel_step
        comp_c = [float(v) for v in comp.kernel_params(dt)]
        comp_s = [0.0] * STATE_SLOTS
    sign = ac.axis.sign
    full_pos = ac.scale.full_positive_rad
    full_neg = ac.scale.full_negative_rad
    trim_in = ac.trim_input

    fdm = ac.fdm
    pm = fdm.get_property_manager()
    n_att = pm.get_node(ac.axis.attitude)
    n_rate = pm.get_node(ac.axis.rate)
    n_cmd = pm.get_node(ac.axis.command)
    n_vc = pm.get_node("velocities/vc-kts")
    n_h = pm.get_node("position/h-sl-ft")
    n_agl = pm.get_node("position/h-agl-ft")
    get_att = n_att.get_double_value
    get_rate = n_rate.get_double_value
    set_cmd = n_cmd.set_double_value
    get_vc = n_vc.get_double_value
    get_h = n_h.get_double_value
    get_agl = n_agl.get_double_value
    run = fdm.run

    tgt = target.tolist()
    kpl = (pilot.kp * kpfac).tolist()
    reml = rem.tolist()
    o_att = [0.0] * n
    o_rate = [0.0] * n
    o_pilot = [0.0] * n
    o_stick = [0.0] * n
    o_cmd = [0.0] * n
    o_surf = [0.0] * n
    o_srate = [0.0] * n
    o_sat = [False] * n
    o_vc = [0.0] * n
    o_h = [0.0] * n
    pbuf = [0.0] * lp
    att0 = ac.trim_attitude_rad
    limit = spec.attitude_limit_rad
    ground_ft = _GROUND_M / _FT
    inv_dt = 1.0 / dt
    ll_r, ll_phi, ll_g0, ll_g1 = ll.r, ll.phi, ll.g0, ll.g1
    s_ll = 0.0
    e_prev = 0.0
    x_prev = 0.0
    y = 0.0
    c_prev = 0.0
    stop: Stop | None = None
    done = n
    for k in range(n):
        att = get_att()
        o_att[k] = att
        o_rate[k] = get_rate()
        o_vc[k] = get_vc()
        o_h[k] = get_h()
        rel = att - att0
        if not (abs(rel) <= limit):
            stop = Stop(
                "attitude_limit",
                k * dt,
                att,
                f"stopped at {k * dt:.2f} s: the {spec.axis} attitude left the start by "
                f"{math.degrees(rel):+.0f} deg, beyond the limit of {math.degrees(limit):.0f} deg",
            )
            done = k + 1
            break
        if get_agl() < ground_ft:
            stop = Stop(
                "ground",
                k * dt,
                att,
                f"stopped at {k * dt:.2f} s: within {_GROUND_M:.0f} m of the ground",
            )
            done = k + 1
            break
        e = tgt[k] - rel
        if k > 0:
            s_ll = ll_phi * s_ll + ll_g0 * e_prev + ll_g1 * e
        e_prev = e
        slot = k % lp
        pbuf[slot] = kpl[k] * (ll_r * e + (1.0 - ll_r) * s_ll)
        x = (1.0 - tau_f) * pbuf[(slot + 2) % lp] + tau_f * pbuf[(slot + 1) % lp] + reml[k]
        # slots not yet written hold the zero history before the start
        o_pilot[k] = x
        stick = x / fs
        if stick > 1.0:
            stick = 1.0
        elif stick < -1.0:
            stick = -1.0
        o_stick[k] = stick
        xs = stick * fs
        c = xs if comp is None else comp_step(comp_c, comp_s, xs, x_prev, k)
        x_prev = xs
        o_cmd[k] = c
        if k > 0:
            y_new = a_phi * y + a_g0 * c_prev + a_g1 * c
            dy = y_new - y
            if dy > rate_step:
                y_new = y + rate_step
                o_sat[k] = True
            elif dy < -rate_step:
                y_new = y - rate_step
                o_sat[k] = True
            if y_new > hi:
                y_new = hi
            elif y_new < lo:
                y_new = lo
            o_srate[k] = (y_new - y) * inv_dt
            y = y_new
        c_prev = c
        o_surf[k] = y
        s = s_trim + y
        norm = s / full_pos if s >= 0.0 else s / full_neg
        set_cmd(sign * norm - trim_in)
        if not run():
            stop = Stop(
                "jsbsim", (k + 1) * dt, att, f"stopped at {(k + 1) * dt:.2f} s: JSBSim ended the run"
            )
            done = k + 1
            break

    def arr(values: list[float]) -> FloatArray:
        return np.asarray(values[:done], dtype=float)

    return FlownSession(
        spec=_with_name(spec, ac.name),
        time_s=t[:done].copy(),
        target_rad=att0 + target[:done],
        attitude_rad=arr(o_att),
        rate_rad_s=arr(o_rate),
        pilot_rad=arr(o_pilot),
        stick=arr(o_stick),
        command_rad=arr(o_cmd),
        surface_rad=arr(o_surf),
        surface_rate_rad_s=arr(o_srate),
        rate_saturated=np.asarray(o_sat[:done], dtype=bool),
        kp_factor=kpfac[:done].copy(),
        airspeed_m_s=arr(o_vc) * _KT,
        altitude_m=arr(o_h) * _FT,
        full_scale_rad=fs,
        full_negative_rad=full_neg,
        trimmed=ac.trimmed,
        trim_surface_rad=s_trim,
        stop=stop,
    )


def _with_name(spec: SessionSpec, name: str) -> SessionSpec:
    if spec.aircraft == name:
        return spec
    import dataclasses

    return dataclasses.replace(spec, aircraft=name)
