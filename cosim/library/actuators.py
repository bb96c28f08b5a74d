"""Actuator models between a controller and a plant input: saturation, rate limit, dead zone;
symbolic units (controllers.symbolic).

Each acts element-wise on its ``ports`` (inputs and outputs share the names; their FMUs name
the inputs ``in.<port>``); limits are one number for all ports or one per port. All are
feedthrough (the output at t uses the input at t).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from controllers.blocks import dead_zone, saturate
from controllers.compiled import SymbolicUnit
from cosim.core.params import REQUIRED, Param
from cosim.core.registry import register
from cosim.library.portwise import PORTS, check_ports, per_port


def _limits(values: dict, lower: str, upper: str, strict: bool, allow_inf: bool = True):
    """Both limits per port, ValueError unless lower < upper (``strict``) or <= everywhere."""
    n = len(check_ports(values["ports"]))
    lo = per_port(lower, values[lower], n, allow_inf=allow_inf)
    hi = per_port(upper, values[upper], n, allow_inf=allow_inf)
    if not np.all(lo < hi if strict else lo <= hi):
        raise ValueError(f"need {lower} {'<' if strict else '<='} {upper} for every port, got "
                         f"{values[lower]!r}, {values[upper]!r}")


@register("saturation", role="actuator", params=(
    PORTS,
    Param("lower", "float_or_floats", REQUIRED, "lower limit (one or one per port)",
          finite=False, example=-1.0),
    Param("upper", "float_or_floats", REQUIRED, "upper limit (one or one per port)",
          finite=False, example=1.0)))
class Saturation(SymbolicUnit):
    """y_i = clip(u_i, lower_i, upper_i); limits may be infinite, lower < upper."""

    def check(self, values: dict) -> None:
        _limits(values, "lower", "upper", strict=True)

    def define(self, b) -> None:
        ports = b.param("ports")
        lower, upper = b.param("lower", per=ports), b.param("upper", per=ports)
        for i, port in enumerate(ports):
            b.output(port, saturate(b.input(port, doc=f"{port} asked"), lower[i], upper[i]),
                     doc=f"{port} applied")


@register("dead_zone", role="actuator", params=(
    PORTS,
    Param("lower", "float_or_floats", None, "lower edge (one or one per port)", nullable=True),
    Param("upper", "float_or_floats", None, "upper edge (one or one per port)", nullable=True),
    Param("width", "float_or_floats", None, "shorthand for lower = -width/2, upper = width/2",
          lower=0.0, nullable=True)))
class DeadZone(SymbolicUnit):
    """y_i = u_i − upper_i for u_i > upper_i, u_i − lower_i for u_i < lower_i, else 0 (the
    Simulink Dead Zone convention: continuous, unit slope outside [lower, upper]);
    lower ≤ upper. ``width`` w is shorthand for lower = −w/2, upper = w/2; none of them: no
    dead zone."""

    def check(self, values: dict) -> None:
        given = [values[k] is not None for k in ("lower", "upper")]
        if values["width"] is not None:
            if any(given):
                raise ValueError("give either width or lower and upper, not both")
        elif any(given) and not all(given):
            raise ValueError("need width, or both lower and upper")
        elif all(given):
            _limits(values, "lower", "upper", strict=False, allow_inf=False)

    def define(self, b) -> None:
        ports = b.param("ports")
        if b.param("width") is not None:
            upper = b.param("width", per=ports) / 2.0
            lower = -upper
        elif b.param("lower") is not None:
            lower, upper = b.param("lower", per=ports), b.param("upper", per=ports)
        else:
            lower = upper = ca.SX.zeros(len(ports))
        for i, port in enumerate(ports):
            b.output(port, dead_zone(b.input(port, doc=f"{port} asked"), lower[i], upper[i]),
                     doc=f"{port} applied")


@register("rate_limit", role="actuator", params=(
    PORTS,
    Param("rising", "float_or_floats", REQUIRED, "largest rising rate (unit per s)",
          lower=0.0, lower_open=True, finite=False, example=1.0),
    Param("falling", "float_or_floats", None, "largest falling rate (default: rising)",
          lower=0.0, lower_open=True, finite=False, nullable=True),
    Param("initial", "float_or_floats", None, "output before the first sample (none: the "
          "first input)", nullable=True)))
class RateLimit(SymbolicUnit):
    """Slew-rate limiter, per sample h (the unit's sample period Ts, s)::

        y_k = y_{k−1} + clip(u_k − y_{k−1}, −falling_i·h, rising_i·h)

    ``rising``/``falling`` [unit/s] > 0 (``falling`` defaults to ``rising``); y_{−1} =
    ``initial`` (a number or one per port), or, with initial None, y_0 = u_0.
    """

    def check(self, values: dict) -> None:
        n = len(check_ports(values["ports"]))
        for name in ("rising", "falling", "initial"):
            if values[name] is not None:
                per_port(name, values[name], n, allow_inf=name != "initial")

    def define(self, b) -> None:
        ports = b.param("ports")
        rising = b.param("rising", per=ports)
        falling = rising if b.param("falling") is None else b.param("falling", per=ports)
        initial = b.param("initial")
        initial = None if initial is None else b.param("initial", per=ports)
        for i, port in enumerate(ports):
            u = b.input(port, doc=f"{port} asked")
            prev = b.state(f"{port}.previous", 0.0 if initial is None else initial[i],
                           doc=f"y_(k-1) of {port}")
            limited = prev + saturate(u - prev, -falling[i] * b.Ts, rising[i] * b.Ts)
            if initial is None:
                started = b.state(f"{port}.started", 0.0, doc="0 before the first sample")
                y = ca.if_else(started, limited, u)
                b.update(started, 1.0)
            else:
                y = limited
            b.output(port, y, doc=f"{port} applied")
            b.update(prev, y)
