"""Disturbance units: signals d(t) for an FMU's disturbance inputs (torques, forces), symbolic
units (controllers.symbolic).

Every disturbance has the single output ``d`` (in ``unit``), shape (1,), and no inputs unless
stated. Deterministic ones are functions of t; the Ornstein–Uhlenbeck process is a random unit
(cosim.library.randomness) whose value at sample k is its state x_k.
"""

from __future__ import annotations

import casadi as ca

from controllers.compiled import SymbolicUnit
from cosim.core.params import Param
from cosim.core.registry import register
from cosim.library.randomness import SEED

#: The physical unit of a disturbance signal d.
UNIT = Param("unit", "str", "", "physical unit of d, e.g. N.m")


@register("sine_disturbance", role="disturbance", params=(
    Param("amplitude", "float", 1.0, "amplitude (unit of d)"),
    Param("omega", "float", 1.0, "angular frequency", "rad/s"),
    Param("phase", "float", 0.0, "phase", "rad"),
    Param("offset", "float", 0.0, "offset (unit of d)"),
    UNIT))
class SineDisturbance(SymbolicUnit):
    """d(t) = offset + amplitude·sin(omega·t + phase); ``omega`` [rad/s], ``phase`` [rad]
    ([zhang_adsc]: Δ1 = 0.1 sin 2t, Δ2 = 0.1 cos 2t is phase = π/2)."""

    def define(self, b) -> None:
        d = b.param("offset") + b.param("amplitude") * ca.sin(b.param("omega") * b.t
                                                             + b.param("phase"))
        b.output("d", d, b.param("unit"), "disturbance")


@register("pulse", role="disturbance", params=(
    Param("amplitude", "float", 1.0, "height of the pulse above the base (unit of d)"),
    Param("start", "float", 0.0, "start of the first pulse", "s"),
    Param("width", "float", 1.0, "pulse width", "s", lower=0.0, lower_open=True),
    Param("repeat", "float", None, "period of a pulse train (none: a single pulse)", "s",
          lower=0.0, lower_open=True, nullable=True),
    Param("base", "float", 0.0, "value outside the pulses (unit of d)"),
    UNIT))
class Pulse(SymbolicUnit):
    """d(t) = base + amplitude while start + n·repeat ≤ t < start + n·repeat + width for some
    n = 0, 1, … (n = 0 only when ``repeat`` is None: a single pulse), else ``base``. Times in s
    (``repeat`` is the pulse train's period; the unit's sample ``period`` is another thing)."""

    def check(self, values: dict) -> None:
        if values["repeat"] is not None and values["repeat"] < values["width"]:
            raise ValueError(f"need repeat >= width (or no repeat), got width="
                             f"{values['width']!r}, repeat={values['repeat']!r}")

    def define(self, b) -> None:
        x = b.t - b.param("start")
        repeat = b.param("repeat")
        if repeat is not None:
            x = ca.if_else(x >= 0, ca.fmod(x, repeat), x)
        on = ca.logic_and(x >= 0, x < b.param("width"))
        b.output("d", b.param("base") + ca.if_else(on, b.param("amplitude"), 0.0),
                 b.param("unit"), "disturbance")


@register("ornstein_uhlenbeck", role="disturbance", params=(
    Param("theta", "float", 1.0, "reversion rate", "1/s", lower=0.0),
    Param("mean", "float", 0.0, "level the process reverts to (unit of d)"),
    Param("sigma", "float", 1.0, "amplitude (unit of d per sqrt(s))", lower=0.0),
    Param("x0", "float", 0.0, "initial value (unit of d)"),
    Param("gate_threshold", "float", None, "with a value: input gate, output on only while "
          "|gate| >= this", nullable=True),
    SEED, UNIT))
class OrnsteinUhlenbeck(SymbolicUnit):
    """Seeded mean-reverting process, [pena_sfanfis] eq. (11) (its Euler–Maruyama form)::

        x_{k+1} = x_k + theta·(mean − x_k)·Δ + sigma·√Δ·n_k,     n_k ~ N(0, 1),  x_0 = ``x0``

    with Δ the unit's sample period Ts [s] (step × period), ``theta`` [1/s] the reversion rate
    (θ_l), ``mean`` the level it reverts to (the set point SP_l) and ``sigma`` [unit/√s] the
    amplitude (σ_l). Stable for theta·Δ < 2. Output ``d`` = x_k. The recursion is the law
    itself (the paper's discrete process), not a discretization of the SDE.

    [pena_sfanfis] eq. (10), (12) switch the process on only at the operating points with change of
    direction: with ``gate_threshold`` set, the unit has the input ``gate`` and outputs
    f·x_k with f = 1 when |gate| ≥ gate_threshold, else 0 (the process runs on regardless).
    """

    def define(self, b) -> None:
        x = b.state("x", b.param("x0"), b.param("unit"), "the process x_k")
        n = b.normal("n", "n_k of eq. (11)")
        theta, mean, sigma = b.param("theta"), b.param("mean"), b.param("sigma")
        b.update(x, x + theta * (mean - x) * b.Ts + sigma * ca.sqrt(b.Ts) * n)
        threshold = b.param("gate_threshold")
        if threshold is None:
            b.output("d", x, b.param("unit"), "disturbance x_k")
        else:
            gate = b.input("gate", doc="the process is output while |gate| >= gate_threshold")
            b.output("d", ca.if_else(ca.fabs(gate) >= threshold, x, 0.0), b.param("unit"),
                     "disturbance f·x_k")
