"""JSBSim at the edge: load an aircraft, set the flight condition, trim, and measure the surface scale.

Everything that talks to the ``jsbsim`` package (an optional dependency) is here. JSBSim writes its
own messages to the process's standard output from C++; :func:`quiet` sends them to the null device
while a model loads or trims, so library code stays silent.

Sign convention of pio-inspect (here and in every log ``fly`` writes): a positive stick, surface and
attitude are nose up (pitch) or right wing down (roll). JSBSim's elevator is positive trailing edge
down (nose down), so the pitch axis flips its sign; its aileron command is positive for a right roll.
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import os
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from .aircraft import available_aircraft, resolve_aircraft
from .errors import FlyError, JSBSimMissingError, TrimFailedError

__all__ = [
    "AXES",
    "AxisProperties",
    "FlightCondition",
    "OpenAircraft",
    "SurfaceScale",
    "jsbsim_root",
    "list_aircraft",
    "open_aircraft",
    "quiet",
]

_FT = 0.3048
_KT = 1852.0 / 3600.0


@dataclass(frozen=True)
class AxisProperties:
    """The JSBSim properties of one control axis.

    Attributes
    ----------
    command, trim, position
        Normalised command, trim command and surface position [rad] properties.
    attitude, rate
        Attitude [rad] and body rate [rad/s] properties.
    sign
        +1 or -1: pio-inspect's positive sense (nose up, right roll) times JSBSim's.
    """

    command: str
    trim: str
    position: str
    attitude: str
    rate: str
    sign: float


#: The two axes ``fly`` flies.
AXES: dict[str, AxisProperties] = {
    "pitch": AxisProperties(
        command="fcs/elevator-cmd-norm",
        trim="fcs/pitch-trim-cmd-norm",
        position="fcs/elevator-pos-rad",
        attitude="attitude/theta-rad",
        rate="velocities/q-rad_sec",
        sign=-1.0,
    ),
    "roll": AxisProperties(
        command="fcs/aileron-cmd-norm",
        trim="fcs/roll-trim-cmd-norm",
        position="fcs/left-aileron-pos-rad",
        attitude="attitude/phi-rad",
        rate="velocities/p-rad_sec",
        sign=1.0,
    ),
}


@dataclass(frozen=True)
class FlightCondition:
    """Where the session starts.

    Attributes
    ----------
    speed_m_s
        Calibrated airspeed. [m/s]
    altitude_m
        Altitude above sea level. [m]
    trim
        Trim the aircraft (level flight, JSBSim's longitudinal trim); False flies from the initial
        condition as it is.
    """

    speed_m_s: float
    altitude_m: float
    trim: bool = True

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speed_m_s) and 0 < self.speed_m_s < 1000):
            raise ValueError(f"speed must be in (0, 1000) m/s, got {self.speed_m_s!r}")
        if not (math.isfinite(self.altitude_m) and 0 < self.altitude_m < 30000):
            raise ValueError(f"altitude must be in (0, 30000) m, got {self.altitude_m!r}")


@dataclass(frozen=True)
class SurfaceScale:
    """How the aircraft's own flight-control system maps its normalised command to the surface.

    Measured by setting the command to -1, -0.5, 0, 0.5 and 1 and reading the surface position JSBSim
    computes (pio-inspect's sign). The map is linear on each side of zero.

    Attributes
    ----------
    full_positive_rad
        Deflection at full positive command (nose up / right roll). [rad]
    full_negative_rad
        Magnitude of the deflection at full negative command. [rad]
    """

    full_positive_rad: float
    full_negative_rad: float

    def normalised(self, surface_rad: float) -> float:
        """The normalised command (pio-inspect's sign) that gives ``surface_rad``. [-]"""
        if surface_rad >= 0.0:
            return surface_rad / self.full_positive_rad
        return surface_rad / self.full_negative_rad


@dataclass
class OpenAircraft:
    """A loaded, initialised (and maybe trimmed) JSBSim aircraft, ready to fly one axis.

    Attributes
    ----------
    fdm
        The ``jsbsim.FGFDMExec``.
    name
        The aircraft's JSBSim name.
    axis
        The flown axis's properties.
    scale
        The surface scale of that axis.
    trimmed
        Whether the trim succeeded (False with ``trim=False``).
    trim_attitude_rad
        Attitude at the start. [rad]
    trim_surface_rad
        Surface at the start (pio-inspect's sign). [rad]
    trim_input
        The axis's trim-command property, held through the session (JSBSim's sign). [-]
    dt_s
        JSBSim's step. [s]
    """

    fdm: Any
    name: str
    axis: AxisProperties
    scale: SurfaceScale
    trimmed: bool
    trim_attitude_rad: float
    trim_surface_rad: float
    trim_input: float
    dt_s: float


def _jsbsim() -> Any:
    try:
        import jsbsim
    except ImportError as exc:
        raise JSBSimMissingError() from exc
    return jsbsim


def jsbsim_root() -> Path:
    """JSBSim's root directory (holding ``aircraft/``)."""
    return Path(_jsbsim().get_default_root_dir())


def list_aircraft() -> tuple[str, ...]:
    """The aircraft the installed JSBSim ships, sorted."""
    return available_aircraft(jsbsim_root())


def _flush_c_streams() -> None:
    # no C library to reach (not POSIX): nothing is buffered there
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None).fflush(None)


@contextlib.contextmanager
def quiet() -> Iterator[None]:
    """Send what C++ writes to file descriptors 1 and 2 to the null device meanwhile."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        yield
    finally:
        _flush_c_streams()  # C++ writes sit in the C library's buffer until flushed
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, null):
            os.close(fd)


def _measure_scale(fdm: Any, axis: AxisProperties, name: str, axis_name: str) -> SurfaceScale:
    levels = (-1.0, -0.5, 0.0, 0.5, 1.0)
    pos: list[float] = []
    fdm[axis.trim] = 0.0
    for level in levels:
        fdm[axis.command] = level
        fdm.run_ic()
        pos.append(axis.sign * float(fdm[axis.position]))
    fdm[axis.command] = 0.0
    # pio-inspect's sign: command c (JSBSim) = sign * n, so n = +1 is c = sign
    at = dict(zip(levels, pos, strict=True))
    plus = at[axis.sign * 1.0]
    minus = at[-axis.sign * 1.0]
    half_plus = at[axis.sign * 0.5]
    half_minus = at[-axis.sign * 0.5]
    linear = (
        plus > 1e-4
        and minus < -1e-4
        and abs(at[0.0]) < 1e-6
        and abs(half_plus - 0.5 * plus) < 0.02 * plus
        and abs(half_minus - 0.5 * minus) < 0.02 * -minus
    )
    if not linear:
        raise FlyError(
            f"{name}: its {axis_name} channel does not map the command linearly to "
            f"{axis.position} (read {[round(p, 4) for p in pos]} rad at commands {list(levels)}: an "
            "actuator lag or a stability augmentation in its flight-control system); fly an "
            "aircraft with a direct surface channel (docs/fly.md lists those tried)"
        )
    return SurfaceScale(full_positive_rad=plus, full_negative_rad=-minus)


def open_aircraft(
    name: str,
    condition: FlightCondition,
    *,
    axis: Literal["pitch", "roll"] = "pitch",
    dt_s: float = 0.01,
    root: Path | None = None,
) -> OpenAircraft:
    """Load ``name``, set the condition, trim, and measure the axis's surface scale.

    Parameters
    ----------
    name
        A JSBSim aircraft (its folder name, e.g. ``c172p``; case-insensitive).
    condition
        Speed, altitude and whether to trim.
    axis
        The axis the pilot flies.
    dt_s
        JSBSim's step. [s]
    root
        JSBSim's root directory; None for the installed package's.

    Raises
    ------
    JSBSimMissingError
        The ``jsbsim`` package is not installed.
    UnknownAircraftError
        No such aircraft (with close matches).
    TrimFailedError
        The trim did not converge at the condition (fly untrimmed with ``trim=False``).
    FlyError
        The model does not load, or its channel is not a linear surface scale.
    """
    with quiet():
        jsbsim = _jsbsim()
    base = jsbsim_root() if root is None else root
    resolved = resolve_aircraft(name, available_aircraft(base))
    props = AXES[axis]
    with quiet():
        fdm = jsbsim.FGFDMExec(str(base), None)
        fdm.set_debug_level(0)
        try:
            loaded = bool(fdm.load_model(resolved))
        except Exception as exc:  # JSBSim raises its own BaseError for a broken model
            raise FlyError(f"{resolved}: JSBSim could not load this aircraft ({exc})") from exc
        if not loaded:
            raise FlyError(f"{resolved}: JSBSim could not load this aircraft")
        fdm.disable_output()
        fdm.set_dt(dt_s)
        for prop in (props.command, props.trim, props.position, props.attitude, props.rate):
            if not fdm.get_property_manager().hasNode(prop):
                raise FlyError(
                    f"{resolved}: the aircraft has no property {prop}; it cannot be flown here"
                )
        fdm["ic/h-sl-ft"] = condition.altitude_m / _FT
        fdm["ic/vc-kts"] = condition.speed_m_s / _KT
        fdm["ic/gamma-deg"] = 0.0
        try:
            scale = _measure_scale(fdm, props, resolved, axis)
            fdm["ic/h-sl-ft"] = condition.altitude_m / _FT
            fdm["ic/vc-kts"] = condition.speed_m_s / _KT
            fdm.run_ic()
            fdm["propulsion/set-running"] = -1
            trimmed = False
            if condition.trim:
                try:
                    fdm.do_trim(1)
                except jsbsim.TrimFailureError as exc:
                    raise TrimFailedError(
                        f"{resolved}: JSBSim cannot trim it in level flight at "
                        f"{condition.speed_m_s / _KT:.0f} kt, {condition.altitude_m / _FT:.0f} ft "
                        f"({exc}); try another speed or altitude, or fly untrimmed with --no-trim"
                    ) from exc
                trimmed = True
        except jsbsim.BaseError as exc:
            raise FlyError(f"{resolved}: JSBSim failed while setting up the flight ({exc})") from exc
    return OpenAircraft(
        fdm=fdm,
        name=resolved,
        axis=props,
        scale=scale,
        trimmed=trimmed,
        trim_attitude_rad=float(fdm[props.attitude]),
        trim_surface_rad=props.sign * float(fdm[props.position]),
        trim_input=float(fdm[props.trim]),
        dt_s=dt_s,
    )
