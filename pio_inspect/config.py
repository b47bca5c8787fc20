"""The model configuration of ``whatif``, ``optimise`` and ``hq`` (TOML, see docs/configuration.md).

Units at this edge are the ones the file names (``_s``, ``_deg``, ``_deg_s``, ``_rad_s``); the
dataclasses below hold SI (seconds, radians, rad/s), converted once here.

Every table and key is checked: an unknown key is an error (a typo must not be silently ignored),
and each message names the key.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .errors import ConfigError
from .loop.pcd import PCD
from .loop.pilot import Pilot
from .loop.vehicle import Vehicle

__all__ = [
    "ActuatorConfig",
    "InputConfig",
    "ModelConfig",
    "PCDConfig",
    "PilotConfig",
    "VehicleConfig",
    "load_model_config",
    "parse_model_config",
    "read_toml_file",
]

_DEG = math.pi / 180.0


#: The configuration's ``[vehicle]`` is the loop's one vehicle type (stick to body rate).
VehicleConfig = Vehicle


@dataclass(frozen=True)
class ActuatorConfig:
    """First-order actuator ``1/(T s + 1)`` with an optional rate and position limit.

    Attributes
    ----------
    time_constant_s
        T. [s]
    rate_limit_rad_s
        Output rate limit, or None for none. [rad/s]
    position_limit_rad
        Output position limit (symmetric), or None for none. [rad]
    """

    time_constant_s: float
    rate_limit_rad_s: float | None = None
    position_limit_rad: float | None = None


#: The configuration's ``[pilot]`` is the loop's one pilot type (McRuer's model).
PilotConfig = Pilot


#: The PCD of a configuration's ``[pcd]`` table is the loop's PCD compensator (one type).
PCDConfig = PCD


@dataclass(frozen=True)
class InputConfig:
    """The tracking task.

    Attributes
    ----------
    kind
        ``"step"`` (a pitch-attitude step at t = 0) or ``"sines"`` (a sum of sines).
    amplitude_rad
        Step size. [rad]
    amplitudes_rad, frequencies_rad_s
        Sum-of-sines amplitudes [rad] and frequencies [rad/s].
    duration_s
        Length of the run. [s]
    """

    kind: Literal["step", "sines"] = "step"
    amplitude_rad: float = 1.0 * _DEG
    amplitudes_rad: tuple[float, ...] = ()
    frequencies_rad_s: tuple[float, ...] = ()
    duration_s: float = 60.0


@dataclass(frozen=True)
class ModelConfig:
    """A whole loop: vehicle, actuator, pilot, optional PCD, and the task."""

    vehicle: VehicleConfig
    actuator: ActuatorConfig
    pilot: PilotConfig
    pcd: PCDConfig | None = None
    input: InputConfig = InputConfig()
    path: str = ""


_SCHEMA: dict[str, dict[str, str]] = {
    "vehicle": {"num": "list", "den": "list", "delay_s": "nonneg", "airspeed_m_s": "pos"},
    "actuator": {"time_constant_s": "pos", "rate_limit_deg_s": "pos", "position_limit_deg": "pos"},
    "pilot": {"kp": "pos", "tl_s": "nonneg", "ti_s": "nonneg", "tau_s": "nonneg"},
    "pcd": {"t1_s": "pos", "t2_s": "pos", "k": "pos"},
    "input": {
        "kind": "str",
        "amplitude_deg": "num",
        "amplitudes_deg": "list",
        "frequencies_rad_s": "list",
        "duration_s": "pos",
    },
}
_REQUIRED: dict[str, tuple[str, ...]] = {
    "vehicle": ("num", "den"),
    "actuator": ("time_constant_s",),
    "pilot": ("kp", "tl_s", "ti_s", "tau_s"),
    "pcd": ("t1_s", "t2_s"),
    "input": (),
}


def _number(path: str, key: str, value: Any, rule: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(path, key, f"must be a number, got {value!r}.")
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(path, key, f"must be finite, got {value!r}.")
    if rule == "pos" and v <= 0:
        raise ConfigError(path, key, f"must be greater than zero, got {value!r}.")
    if rule == "nonneg" and v < 0:
        raise ConfigError(path, key, f"must not be negative, got {value!r}.")
    return v


def _numbers(path: str, key: str, value: Any) -> tuple[float, ...]:
    if not isinstance(value, list) or not value:
        raise ConfigError(path, key, f"must be a non-empty list of numbers, got {value!r}.")
    return tuple(_number(path, f"{key}[{i}]", v, "num") for i, v in enumerate(value))


def _check_tables(path: str, data: Mapping[str, Any]) -> None:
    unknown = set(data) - set(_SCHEMA)
    if unknown:
        name = sorted(unknown)[0]
        raise ConfigError(path, name, f"unknown table; expected some of {sorted(_SCHEMA)}.")
    for table in ("vehicle", "actuator", "pilot"):
        if table not in data:
            raise ConfigError(path, table, "missing table; it is required.")
    for table, body in data.items():
        if not isinstance(body, dict):
            raise ConfigError(path, table, "must be a table ([name] with keys).")
        for key in body:
            if key not in _SCHEMA[table]:
                raise ConfigError(
                    path,
                    f"{table}.{key}",
                    f"unknown key; allowed in [{table}]: {', '.join(sorted(_SCHEMA[table]))}.",
                )
        for key in _REQUIRED[table]:
            if key not in body:
                raise ConfigError(path, f"{table}.{key}", "missing; it is required.")


def _vehicle(path: str, body: Mapping[str, Any]) -> VehicleConfig:
    num = _numbers(path, "vehicle.num", body["num"])
    den = _numbers(path, "vehicle.den", body["den"])
    if den[0] == 0:
        raise ConfigError(path, "vehicle.den", "the leading coefficient must not be zero.")
    if all(c == 0 for c in num):
        raise ConfigError(path, "vehicle.num", "is all zeros: the vehicle would not respond.")
    if len(num) > len(den):
        raise ConfigError(
            path,
            "vehicle.num",
            f"the transfer function is improper (numerator degree "
            f"{len(num) - 1} > denominator degree {len(den) - 1}).",
        )
    poles = np.roots(np.asarray(den, dtype=float))
    if poles.size and np.max(poles.real) > 1e-9:
        worst = poles[np.argmax(poles.real)]
        raise ConfigError(
            path,
            "vehicle.den",
            f"the vehicle is unstable (pole at {worst:.4g}); "
            "pio-inspect models a stable (augmented) vehicle.",
        )
    delay = _number(path, "vehicle.delay_s", body.get("delay_s", 0.0), "nonneg")
    airspeed = (
        _number(path, "vehicle.airspeed_m_s", body["airspeed_m_s"], "pos")
        if "airspeed_m_s" in body
        else None
    )
    return VehicleConfig(num=num, den=den, delay_s=delay, airspeed_m_s=airspeed)


def parse_model_config(data: Mapping[str, Any], path: str = "") -> ModelConfig:
    """Validate a configuration mapping (as TOML gives it) into a :class:`ModelConfig`.

    Raises
    ------
    ConfigError
        On a missing, unknown, non-numeric or out-of-range key (the message names it).
    """
    _check_tables(path, data)
    vehicle = _vehicle(path, data["vehicle"])
    a = data["actuator"]
    rate = a.get("rate_limit_deg_s")
    pos = a.get("position_limit_deg")
    actuator = ActuatorConfig(
        time_constant_s=_number(path, "actuator.time_constant_s", a["time_constant_s"], "pos"),
        rate_limit_rad_s=None
        if rate is None
        else _number(path, "actuator.rate_limit_deg_s", rate, "pos") * _DEG,
        position_limit_rad=None
        if pos is None
        else _number(path, "actuator.position_limit_deg", pos, "pos") * _DEG,
    )
    p = data["pilot"]
    pilot = PilotConfig(
        kp=_number(path, "pilot.kp", p["kp"], "pos"),
        tl_s=_number(path, "pilot.tl_s", p["tl_s"], "nonneg"),
        ti_s=_number(path, "pilot.ti_s", p["ti_s"], "nonneg"),
        tau_s=_number(path, "pilot.tau_s", p["tau_s"], "nonneg"),
    )
    pcd: PCDConfig | None = None
    if "pcd" in data:
        c = data["pcd"]
        pcd = PCDConfig(
            t1_s=_number(path, "pcd.t1_s", c["t1_s"], "pos"),
            t2_s=_number(path, "pcd.t2_s", c["t2_s"], "pos"),
            k=_number(path, "pcd.k", c.get("k", 1.0), "pos"),
        )
    inp = data.get("input", {})
    kind = inp.get("kind", "step")
    if kind not in ("step", "sines"):
        raise ConfigError(path, "input.kind", f'must be "step" or "sines", got {kind!r}.')
    duration = _number(path, "input.duration_s", inp.get("duration_s", 60.0), "pos")
    if kind == "step":
        for key in ("amplitudes_deg", "frequencies_rad_s"):
            if key in inp:
                raise ConfigError(path, f"input.{key}", 'only applies to kind = "sines".')
        amp = _number(path, "input.amplitude_deg", inp.get("amplitude_deg", 1.0), "num")
        task = InputConfig(kind="step", amplitude_rad=amp * _DEG, duration_s=duration)
    else:
        if "amplitude_deg" in inp:
            raise ConfigError(path, "input.amplitude_deg", 'only applies to kind = "step".')
        for key in ("amplitudes_deg", "frequencies_rad_s"):
            if key not in inp:
                raise ConfigError(path, f"input.{key}", 'missing; required for kind = "sines".')
        amps = _numbers(path, "input.amplitudes_deg", inp["amplitudes_deg"])
        freqs = _numbers(path, "input.frequencies_rad_s", inp["frequencies_rad_s"])
        if len(amps) != len(freqs):
            raise ConfigError(
                path,
                "input.frequencies_rad_s",
                f"has {len(freqs)} entries but amplitudes_deg has {len(amps)}; give one per sine.",
            )
        if any(f <= 0 for f in freqs):
            raise ConfigError(path, "input.frequencies_rad_s", "must all be greater than zero.")
        task = InputConfig(
            kind="sines",
            amplitudes_rad=tuple(x * _DEG for x in amps),
            frequencies_rad_s=freqs,
            duration_s=duration,
        )
    return ModelConfig(vehicle=vehicle, actuator=actuator, pilot=pilot, pcd=pcd, input=task, path=path)


def read_toml_file(path: str | Path) -> dict[str, Any]:
    """A TOML file's contents; :class:`ConfigError` naming the file (and the TOML line) otherwise."""
    p = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise ConfigError(p, "", "no such file; check the path.") from exc
    except IsADirectoryError as exc:
        raise ConfigError(p, "", "is a directory; give a .toml file.") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(p, "", f"cannot be read ({exc}).") from exc
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(p, "", f"is not valid TOML: {exc}.") from exc


def load_model_config(path: str | Path) -> ModelConfig:
    """Read and validate a model configuration file (see :func:`parse_model_config`)."""
    return parse_model_config(read_toml_file(path), str(path))
