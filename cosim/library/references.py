"""Reference-signal units: r(t) and its time derivatives up to order 4, symbolic units.

Every reference has no inputs and the outputs ``r, r_d1, r_d2, r_d3, r_d4`` (r and its k-th time
derivative, in units of r per s^k), shape (5,). A reference writes r(t) once, as an expression
of the sample time t (controllers.symbolic); the derivatives are CasADi's exact derivatives of
that expression (of the branch that holds at t where r is piecewise), so they are analytic.

A reference has no state: it may be asked for its outputs at any t (``output(t, u)``,
:meth:`Reference.derivatives`), and restarts there.
"""

from __future__ import annotations

import math

import casadi as ca

from controllers.compiled import SymbolicUnit
from cosim.core.params import Param
from cosim.core.registry import register

#: The physical unit of a reference's r, declared by every reference.
UNIT = Param("unit", "str", "", "physical unit of the signal, e.g. rad")
OUTPUTS = ("r", "r_d1", "r_d2", "r_d3", "r_d4")


class Reference(SymbolicUnit):
    """Base class: subclasses implement :meth:`signal` (r as an SX expression of t); the base
    declares r and its four derivatives as outputs, in units of ``unit`` per s^k."""

    def signal(self, b, t: ca.SX) -> ca.SX:
        """r(t), an SX expression of the sample time ``t`` and the unit's parameters."""
        raise NotImplementedError

    def define(self, b) -> None:
        unit = b.param("unit")
        per = unit or "1"
        r = ca.SX(self.signal(b, b.t))
        for k, name in enumerate(OUTPUTS):
            b.output(name, r, unit if k == 0 else f"{per}/s" if k == 1 else f"{per}/s^{k}",
                     "r" if k == 0 else f"d^{k}r/dt^{k}")
            r = ca.jacobian(r, b.t)

    def derivatives(self, t: float) -> tuple[float, float, float, float, float]:
        """(r, dr/dt, ..., d^4r/dt^4) at time ``t`` [s]."""
        return tuple(self.output(t, ()).tolist())


@register("sine", role="reference", params=(
    Param("amplitude", "float", 1.0, "amplitude (unit of r)"),
    Param("omega", "float", 1.0, "angular frequency", "rad/s"),
    Param("phase", "float", 0.0, "phase", "rad"),
    Param("offset", "float", 0.0, "offset (unit of r)"),
    UNIT))
class Sine(Reference):
    """r(t) = offset + amplitude * sin(omega * t + phase); ``omega`` [rad/s], ``phase`` [rad]."""

    def signal(self, b, t):
        return b.param("offset") + b.param("amplitude") * ca.sin(b.param("omega") * t
                                                                + b.param("phase"))


@register("step", role="reference", params=(
    Param("initial", "float", 0.0, "value before the step"),
    Param("final", "float", 1.0, "value from the step on"),
    Param("time", "float", 0.0, "step time", "s"),
    UNIT))
class Step(Reference):
    """r(t) = ``initial`` for t < ``time`` [s], else ``final``; derivatives are zero."""

    def signal(self, b, t):
        return ca.if_else(t >= b.param("time"), b.param("final"), b.param("initial"))

    def describe(self) -> dict:
        return {**super().describe(), "step": {"time": self.values["time"], "final": self.values["final"]}}


@register("polynomial", role="reference", params=(
    Param("coefficients", "floats", (0.0,), "coefficients in ascending powers of t [s]"),
    UNIT))
class Polynomial(Reference):
    """r(t) = sum_i coefficients[i] * t**i (ascending powers of t [s]); at least one coefficient."""

    def check(self, values: dict) -> None:
        if len(values["coefficients"]) == 0:
            raise ValueError("coefficients must contain at least one coefficient, got none")

    def signal(self, b, t):
        r = ca.SX(0)
        for c in reversed(ca.vertsplit(b.param("coefficients"))):  # Horner
            r = r * t + c
        return r


@register("ramp", role="reference", params=(
    Param("slope", "float", 1.0, "slope (unit of r per s)"),
    Param("initial", "float", 0.0, "value before the ramp starts"),
    Param("time", "float", 0.0, "start of the ramp", "s"),
    UNIT))
class Ramp(Reference):
    """r(t) = ``initial`` for t < ``time`` [s], else initial + slope·(t − time); ``slope`` in
    units of r per s. r_d1 = slope from ``time`` on (right derivative at the corner), higher
    derivatives zero."""

    def signal(self, b, t):
        start, initial = b.param("time"), b.param("initial")
        return ca.if_else(t >= start, initial + b.param("slope") * (t - start), initial)


@register("piecewise_linear", role="reference", params=(
    Param("times", "floats", (0.0,), "breakpoint times, strictly increasing", "s"),
    Param("values", "floats", (0.0,), "values at the breakpoints"),
    UNIT))
class PiecewiseLinear(Reference):
    """Linear interpolation through the points (``times[i]`` [s], ``values[i]``), times strictly
    increasing; r holds values[0] before times[0] and values[-1] after times[-1]. r_d1 is the
    slope of the segment containing t (the right derivative at a breakpoint), higher
    derivatives zero."""

    def check(self, values: dict) -> None:
        t, v = values["times"], values["values"]
        if not t:
            raise ValueError("times and values need at least one point, got none")
        if len(t) != len(v):
            raise ValueError(f"times and values need the same length, got {len(t)} and {len(v)}")
        if any(b <= a for a, b in zip(t, t[1:])):
            raise ValueError(f"times must be strictly increasing, got {list(t)!r}")

    def signal(self, b, t):
        times, values = ca.vertsplit(b.param("times")), ca.vertsplit(b.param("values"))
        r = values[0]
        for i in range(1, len(times)):  # from segment [t_{i-1}, t_i) on, the line through both
            slope = (values[i] - values[i - 1]) / (times[i] - times[i - 1])
            r = ca.if_else(t >= times[i - 1], values[i - 1] + slope * (t - times[i - 1]), r)
        return ca.if_else(t >= times[-1], values[-1], r)


def cycloid_coefficients(distance, travel_time, omega, zeta):
    """(τ, R, A, A1, A2, A3) of the [hayta_thesis] profile (floats or SX): τ = t_r/4,
    R = 2π/τ, A = 8 D / t_r², A1 = A R (R − 2ζω)/ω², A2 = A (1 − R²/ω²), A3 = 2 A ζ R/ω."""
    tau = travel_time / 4.0
    R = 2.0 * math.pi / tau
    A = 8.0 * distance / travel_time**2
    return (tau, R, A, A * R * (R - 2 * zeta * omega) / omega**2,
            A * (1 - R**2 / omega**2), 2 * A * zeta * R / omega)


@register("cycloid_versine", role="reference", params=(
    Param("distance", "float", 1.0, "distance of the move (unit of r)"),
    Param("travel_time", "float", 1.0, "travel time t_r", "s", lower=0.0, lower_open=True),
    Param("omega", "float", 21.0, "flexible mode the profile is shaped for", "rad/s",
          lower=0.0, lower_open=True),
    Param("zeta", "float", 0.0, "damping ratio of that mode", lower=0.0),
    Param("start", "float", 0.0, "start of the move", "s"),
    Param("initial", "float", 0.0, "value before the move"),
    UNIT))
class CycloidVersineProfile(Reference):
    """The shaped point-to-point command of [hayta_thesis] (chapter 5, eq. 5.1–5.2): a move by
    ``distance`` (units of r) from ``initial`` starting at ``start`` [s], lasting
    ``travel_time`` t_r [s], shaped for a flexible mode of ``omega`` ω [rad/s] and damping
    ratio ``zeta`` ζ.

    The acceleration is built in four sectors of τ = t_r/4 from the ramp + ramped cycloid +
    ramped versine pulse (R = 2π/τ, s the time into the sector)::

        f(s) = (A·R·s − A2·sin(R s) + A3·(1 − cos(R s))) / (2π),    f(0) = 0, f(τ) = A
        A1 = A·R·(R − 2ζω)/ω²,  A2 = A·(1 − R²/ω²),  A3 = 2·A·ζ·R/ω,  A1 + A2 + A3 = A
        a = f(s), A − f(s), −f(s), −A + f(s)     (acceleration rise/return, deceleration rise/return)

    Velocity and position are the closed-form integrals, so r, r_d1 … r_d4 are analytic
    (a = r_d2 is continuous; the jerk r_d3 jumps by a finite amount at the sector junctions).
    The peak acceleration A follows from the distance D: the velocity peaks at A·τ at t_r/2 and
    is antisymmetric about it, so D = A·τ·t_r/2, i.e. **A = 8 D / t_r²** (the thesis leaves A to
    be "calculable" from D and t_r; its MATLAB code names it ``delta``, with Y1 = A2, Y2 = A1
    and ζ = 0). Before ``start`` r = initial, after ``start + travel_time`` r = initial + D.
    """

    def _coefficients(self):
        v = self.values
        return cycloid_coefficients(v["distance"], v["travel_time"], v["omega"], v["zeta"])

    tau = property(lambda self: self._coefficients()[0])
    R = property(lambda self: self._coefficients()[1])
    A = property(lambda self: self._coefficients()[2])
    A1 = property(lambda self: self._coefficients()[3])
    A2 = property(lambda self: self._coefficients()[4])
    A3 = property(lambda self: self._coefficients()[5])

    def signal(self, b, t):
        distance, start, initial = b.param("distance"), b.param("start"), b.param("initial")
        tau, R, A, _, A2, A3 = cycloid_coefficients(distance, b.param("travel_time"),
                                                    b.param("omega"), b.param("zeta"))
        k = 1.0 / (2.0 * math.pi)

        def pulse_integrals(s):  # (∫∫f, ∫f) from 0 to s into a sector
            sn, cs = ca.sin(R * s), ca.cos(R * s)
            return (k * (A * R * s**3 / 6 - A2 * (s - sn / R) / R
                         + A3 * (s**2 / 2 - (1 - cs) / R**2)),
                    k * (A * R * s**2 / 2 - A2 * (1 - cs) / R + A3 * (s - sn / R)))

        x = t - start
        r, (p, v) = ca.SX(initial), (initial, ca.SX(0))
        f2_end, f1_end = pulse_integrals(tau)
        for i, (c, sigma) in enumerate(((0.0, 1.0), (A, -1.0), (0.0, -1.0), (-A, 1.0))):
            s = x - i * tau
            f2, f1 = pulse_integrals(s)
            r = ca.if_else(x >= i * tau, p + v * s + c * s**2 / 2 + sigma * f2, r)
            p, v = p + v * tau + c * tau**2 / 2 + sigma * f2_end, v + c * tau + sigma * f1_end
        r = ca.if_else(x >= 4 * tau, initial + distance, r)
        return ca.if_else(x < 0, initial, r)

    def describe(self) -> dict:
        return {**super().describe(), "peak_acceleration": self.A}
