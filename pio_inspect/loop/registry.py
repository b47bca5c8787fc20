"""The correctors by name: every corrector module registers itself here.

A corrector module of this package (or any module imported before the registry is read, or a
package's ``pio_inspect.correctors`` entry point) calls :func:`corrector` once per name it offers,
with two functions:

- ``setup(setting)``: the compensator for one loop (the what-if of ``analyse`` and ``whatif``),
  with a short note saying how it was chosen; it raises :class:`NotApplicableError` with the reason
  where it cannot be set up for that loop (the what-if then leaves it out with that note);
- ``build(params, setting)``: the compensator from explicit parameters (``fly --compensator
  NAME:KEY=VALUE,...``); :func:`from_dataclass` is the usual one.

:func:`entries` imports every module of :mod:`pio_inspect.loop` once (so a new module there needs no
other change) and loads the entry points; the order of the what-if's table is the entries' ``order``.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import pkgutil
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, TypeVar

from .compensator import Compensator, CompensatorError

if TYPE_CHECKING:
    from ..config import ModelConfig
    from .pcd import PCD

__all__ = [
    "ENTRY_POINT_GROUP",
    "CorrectorEntry",
    "LoopSetting",
    "NotApplicableError",
    "build_compensator",
    "corrector",
    "entries",
    "entry",
    "from_dataclass",
    "names",
    "parse_compensator_spec",
    "unregister",
]

#: Entry-point group through which an installed package adds its correctors.
ENTRY_POINT_GROUP = "pio_inspect.correctors"


class NotApplicableError(Exception):
    """A corrector cannot be set up for this loop; ``str(exc)`` says why (lower case, no full stop)."""


@dataclass(frozen=True)
class LoopSetting:
    """What a corrector may use to set itself up.

    Attributes
    ----------
    config
        The loop (vehicle, actuator, pilot) in the what-if; None where there is no model (``fly``).
    rate_limit_rad_s
        The physical actuator's rate limit, or None for none. [rad/s]
    pcd
        The user's PCD (``--pcd``, or a config's ``[pcd]``), or None.
    pcd_note
        How that PCD was chosen, for the note.
    optimised
        The PCD of eq. (5) already found for this loop, or None.
    optimised_searched
        True when ``optimised`` is the search's answer (None: it found none): no second search.
    """

    config: ModelConfig | None = None
    rate_limit_rad_s: float | None = None
    pcd: PCD | None = None
    pcd_note: str | None = None
    optimised: PCD | None = None
    optimised_searched: bool = False

    @classmethod
    def for_config(cls, config: ModelConfig, **kwargs: Any) -> LoopSetting:
        """The setting of a model configuration's loop."""
        return cls(config=config, rate_limit_rad_s=config.actuator.rate_limit_rad_s, **kwargs)

    def require_config(self, name: str) -> ModelConfig:
        """The loop's configuration, or :class:`NotApplicableError` for a corrector that needs one."""
        if self.config is None:
            raise NotApplicableError(
                f"{name} is set up from a model of the loop, and there is none here"
            )
        return self.config


SetupFunction = Callable[[LoopSetting], tuple[Compensator, str]]
BuildFunction = Callable[[Mapping[str, float], LoopSetting], Compensator]


@dataclass(frozen=True)
class CorrectorEntry:
    """One registered corrector.

    Attributes
    ----------
    name
        The what-if's and the JSON's key (``"command_gain"``).
    summary
        One line for the help and the docs.
    order
        Position in the what-if's table (lower first).
    setup, build
        See the module docstring.
    default
        Whether ``analyse`` replays it by default (the four built-in ones).
    """

    name: str
    summary: str
    order: int
    setup: SetupFunction
    build: BuildFunction
    default: bool = False


_REGISTRY: dict[str, CorrectorEntry] = {}
_DISCOVERED = False

F = TypeVar("F", bound=SetupFunction)


def corrector(
    name: str, *, summary: str, build: BuildFunction, order: int = 100, default: bool = False
) -> Callable[[F], F]:
    """Register the decorated ``setup`` function as the corrector ``name``.

    Registering a name again replaces the entry (a module imported twice, a test's own corrector).

    Raises
    ------
    ValueError
        For a name that is not a lower-case identifier.
    """
    if not (name.isidentifier() and name == name.lower()):
        raise ValueError(f"a corrector's name is a lower-case identifier, got {name!r}")

    def register(setup: F) -> F:
        _REGISTRY[name] = CorrectorEntry(name, summary, order, setup, build, default)
        return setup

    return register


def unregister(name: str) -> None:
    """Remove the corrector ``name`` (nothing where it is not registered): a test's own corrector."""
    _REGISTRY.pop(name, None)


def _discover() -> None:
    global _DISCOVERED
    if _DISCOVERED:
        return
    _DISCOVERED = True
    from importlib.metadata import entry_points

    package = importlib.import_module(__package__ or "pio_inspect.loop")
    for info in pkgutil.iter_modules(package.__path__):
        importlib.import_module(f"{package.__name__}.{info.name}")
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        ep.load()


def entries() -> tuple[CorrectorEntry, ...]:
    """Every registered corrector, in the what-if's order."""
    _discover()
    return tuple(sorted(_REGISTRY.values(), key=lambda e: (e.order, e.name)))


def names(*, default_only: bool = False) -> tuple[str, ...]:
    """The registered names (or only those replayed by default), in order."""
    return tuple(e.name for e in entries() if e.default or not default_only)


def entry(name: str) -> CorrectorEntry:
    """The entry ``name``.

    Raises
    ------
    ValueError
        For an unknown name (the message lists the known ones).
    """
    _discover()
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown corrector {name!r}; choose from {', '.join(names())}") from None


T = TypeVar("T")


def from_dataclass(cls: type[T], name: str, params: Mapping[str, float]) -> T:
    """``cls(**params)`` for a compensator dataclass, with errors naming the parameter.

    Raises
    ------
    CompensatorError
        For a key that is not one of the dataclass's fields, or a field without a default that is
        not given (and, from ``cls``, any invalid value).
    """
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    for key in params:
        if key not in fields:
            raise CompensatorError(name, key, f"is not one of its parameters ({', '.join(fields)}).")
    for f in fields.values():
        missing = f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        if missing and f.name not in params:
            raise CompensatorError(name, f.name, "must be given.")
    return cls(**params)


def parse_compensator_spec(text: str) -> tuple[str, dict[str, float]]:
    """``"NAME"`` or ``"NAME:KEY=VALUE,KEY=VALUE"`` to the name and its parameters.

    Raises
    ------
    ValueError
        For a malformed text or a value that is not a number (the message says which).
    """
    name, _, rest = text.strip().partition(":")
    name = name.strip()
    if not name:
        raise ValueError(f"no corrector named in {text!r}")
    params: dict[str, float] = {}
    for item in (s.strip() for s in rest.split(",")) if rest.strip() else ():
        key, eq, value = item.partition("=")
        key = key.strip()
        if not eq or not key:
            raise ValueError(f"{name}: parameters are KEY=VALUE, got {item!r}")
        try:
            number = float(value)
        except ValueError:
            raise ValueError(f"{name}: {key} takes a number, got {value.strip()!r}") from None
        if not math.isfinite(number):
            raise ValueError(f"{name}: {key} must be finite, got {value.strip()!r}")
        params[key] = number
    return name, params


def build_compensator(text: str, setting: LoopSetting) -> Compensator:
    """The compensator of ``fly --compensator NAME[:KEY=VALUE,...]`` (:func:`parse_compensator_spec`).

    Raises
    ------
    ValueError
        For an unknown name or a malformed text.
    CompensatorError
        For a parameter that is unknown, missing or invalid (it names the parameter).
    """
    name, params = parse_compensator_spec(text)
    return entry(name).build(params, setting)
