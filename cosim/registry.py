"""Python unit types by registered name, and construction of a unit from its parameters."""

from __future__ import annotations

import importlib
import inspect

from controllers.feedback_linearization import FeedbackLinearization
from controllers.pid import PID
from cosim.actuators import DeadZone, RateLimit, Saturation
from cosim.disturbances import OrnsteinUhlenbeck, Pulse, SineDisturbance
from cosim.randomness import RandomUnit
from cosim.references import REFERENCES
from cosim.sensors import Delay, Encoder, GaussianNoise
from cosim.unit import Unit

UNIT_TYPES: dict[str, type[Unit]] = {
    **REFERENCES,
    "sine_disturbance": SineDisturbance, "pulse": Pulse, "ornstein_uhlenbeck": OrnsteinUhlenbeck,
    "gaussian_noise": GaussianNoise, "encoder": Encoder, "delay": Delay,
    "saturation": Saturation, "rate_limit": RateLimit, "dead_zone": DeadZone,
    "pid": PID, "feedback_linearization": FeedbackLinearization,
}


def unit_class(type_name: str) -> type[Unit]:
    """The class registered as ``type_name``, or imported from ``"module:Class"``."""
    if ":" in type_name:
        module_name, _, cls_name = type_name.partition(":")
        try:
            cls = getattr(importlib.import_module(module_name), cls_name)
        except (ImportError, AttributeError) as exc:
            raise LookupError(f"cannot import unit class {type_name!r}: {exc}") from None
        if not (isinstance(cls, type) and issubclass(cls, Unit)):
            raise LookupError(f"{type_name!r} is not a cosim.unit.Unit subclass")
        return cls
    if type_name not in UNIT_TYPES:
        raise LookupError(f"unknown unit type {type_name!r}; expected one of "
                          f"{sorted(UNIT_TYPES)} or 'module:Class'")
    return UNIT_TYPES[type_name]


def is_random(cls: type[Unit]) -> bool:
    """Whether units of ``cls`` draw random numbers (and so take a ``seed``)."""
    return issubclass(cls, RandomUnit)


def parameter_names(cls: type[Unit]) -> list[str]:
    """Keyword parameters of the unit class's constructor (after ``name``)."""
    params = list(inspect.signature(cls.__init__).parameters.values())[2:]
    return [p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]


def make_unit(type_name: str, name: str, parameters: dict) -> Unit:
    """Construct a unit; unknown or missing parameters raise TypeError naming them."""
    cls = unit_class(type_name)
    valid = parameter_names(cls)
    unknown = sorted(set(parameters) - set(valid))
    if unknown:
        raise TypeError(f"unknown parameter {unknown[0]!r} for unit type {type_name!r}; "
                        f"expected one of {valid}")
    sig = inspect.signature(cls.__init__)
    missing = [p.name for p in list(sig.parameters.values())[2:]
               if p.default is p.empty and p.name not in parameters
               and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]
    if missing:
        raise TypeError(f"unit type {type_name!r} needs parameter {missing[0]!r}")
    return cls(name, **parameters)
