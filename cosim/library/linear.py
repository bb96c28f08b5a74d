"""Linear signal blocks: a static gain and a discrete transfer function; symbolic units
(controllers.symbolic).

``gain`` scales signals (a change of units between a document's and the plant's, a torque
τ = J·a from an acceleration profile); ``discrete_transfer_function`` is a linear
difference equation in z, e.g. a document's discretized plant run as a unit.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from controllers.compiled import SymbolicUnit
from cosim.core.params import REQUIRED, Param
from cosim.core.registry import register
from cosim.library.portwise import PORTS, check_ports, per_port


@register("gain", role="other", params=(
    PORTS,
    Param("k", "float_or_floats", REQUIRED, "gain (one or one per port)", example=2.0),
    Param("offset", "float_or_floats", 0.0, "added after the gain (one or one per port)")))
class Gain(SymbolicUnit):
    """y_i = k_i u_i + offset_i for every port (feedthrough, no state)."""

    def check(self, values: dict) -> None:
        n = len(check_ports(values["ports"]))
        per_port("k", values["k"], n)
        per_port("offset", values["offset"], n)

    def define(self, b) -> None:
        ports = b.param("ports")
        k, offset = b.param("k", per=ports), b.param("offset", per=ports)
        for i, port in enumerate(ports):
            b.output(port, k[i] * b.input(port, doc=f"{port} in") + offset[i],
                     doc=f"k·{port} + offset")


@register("discrete_transfer_function", role="other", params=(
    Param("num", "floats", REQUIRED, "numerator coefficients b in descending powers of z",
          example=(0.5,)),
    Param("den", "floats", REQUIRED, "denominator coefficients a in descending powers of z "
          "(a_0 ≠ 0)", example=(1.0, -0.5)),
    Param("y_past", "floats", (), "outputs y_{-1}, y_{-2}, … before the first sample "
          "(most recent first; missing ones 0)"),
    Param("u_past", "floats", (), "inputs u_{-1}, u_{-2}, … before the first sample "
          "(most recent first; missing ones 0)")))
class DiscreteTransferFunction(SymbolicUnit):
    """Y(z)/U(z) = (b_0 z^m + … + b_m) / (a_0 z^n + … + a_n), m ≤ n, sampled at the unit's Ts,
    as the difference equation (MATLAB's ``filter``/``tfdata`` convention)::

        a_0 y_k = −a_1 y_{k−1} − … − a_n y_{k−n} + b_0 u_{k−n+m} + … + b_m u_{k−n}

    Input ``u``, output ``y``. A strictly proper one (fewer numerator than denominator
    coefficients) has no direct feedthrough: y_k depends on inputs up to u_{k−1} only — the
    sampled output of a zero-order-hold discretized plant; equal lengths: b_0 u_k feeds
    through. The state holds the last n outputs and n inputs, started from ``y_past``,
    ``u_past`` (e.g. an initial condition of the document's recursion)."""

    def check(self, values: dict) -> None:
        num, den = np.asarray(values["num"], float), np.asarray(values["den"], float)
        if den.size == 0 or den[0] == 0.0:
            raise ValueError(f"den needs a non-zero leading coefficient, got {list(den)!r}")
        if num.size == 0 or num.size > den.size:
            raise ValueError(f"num needs 1 to {den.size} coefficients (m ≤ n), got {num.size}")
        for name in ("y_past", "u_past"):
            if len(values[name]) > den.size - 1:
                raise ValueError(f"{name} holds at most {den.size - 1} values (the order n), "
                                 f"got {len(values[name])}")

    def define(self, b) -> None:
        num, den = ca.vertsplit(b.param("num")), ca.vertsplit(b.param("den"))
        n, lag = len(den) - 1, len(den) - len(num)       # lag: samples before b_0 acts
        u = b.input("u", doc="input u_k")
        if n == 0:
            b.output("y", num[0] * u / den[0], doc="y_k")
            return
        y_past = b.states("y_past", n, _history(b.param("y_past"), n),
                          doc="y_{k-1} … y_{k-n}, most recent first")
        u_past = b.states("u_past", n, _history(b.param("u_past"), n),
                          doc="u_{k-1} … u_{k-n}, most recent first")
        ys, us = ca.vertsplit(y_past), [u] + ca.vertsplit(u_past)
        acc = sum(-den[j] * ys[j - 1] for j in range(1, n + 1))
        acc += sum(num[i] * us[i + lag] for i in range(len(num)))
        y = acc / den[0]
        b.output("y", y, doc="y_k")
        b.update(y_past, ca.vertcat(y, *ys[:-1]))
        b.update(u_past, ca.vertcat(u, *us[1:n]))



def _history(given, n: int) -> list:
    """The given past values (SX parameters, possibly none), padded with zeros to n entries."""
    values = ca.vertsplit(given) if given.numel() else []
    return values + [0.0] * (n - len(values))
