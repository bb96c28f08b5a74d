"""Discrete PID controller, a symbolic unit sampled at Ts (the communication step × period).

At sample k (time t_k), with setpoint r_k, measurement y_k and error e_k = r_k - y_k::

    P_k = kp * (b * r_k - y_k)                         (b = setpoint_weight_b)
    I_k = ki * sum_{j<k} Ts * e_j                      (forward Euler)
    D_k = kd * d_k,  d_k = (Tf * d_{k-1} + (v_k - v_{k-1})) / (Tf + Ts),  d_0 = 0,
                     v_k = c * r_k - y_k                (c = setpoint_weight_c)
    u_k = clip(P_k + I_k + D_k, u_min, u_max)

With c = 0 (the default) D acts on the measurement only (no derivative kick on setpoint
steps); c = 1 differentiates the error (the kick of a textbook or Simulink parallel PID). d_k
is the backward difference (v_k - v_{k-1}) / Ts passed through the backward-Euler
discretisation of the first-order filter Tf * d' + d = v' (Tf = derivative_filter [s]; Tf = 0:
no filter; Simulink's filter coefficient N is 1/Tf).

Anti-windup by conditional integration: the integral is not updated at step k when the
unsaturated output is at or beyond a limit and ki * e_k would drive it further beyond.
"""

from __future__ import annotations

import math

import casadi as ca

from controllers.blocks import saturate
from controllers.compiled import SymbolicUnit
from cosim.core.params import REQUIRED, Param
from cosim.core.registry import register


@register("pid", role="controller", params=(
    Param("kp", "float", REQUIRED, "proportional gain (u per unit of measurement)", example=1.0),
    Param("ki", "float", 0.0, "integral gain (u per unit of measurement and s)"),
    Param("kd", "float", 0.0, "derivative gain (u·s per unit of measurement)"),
    Param("u_min", "float", -math.inf, "lower output limit", finite=False),
    Param("u_max", "float", math.inf, "upper output limit", finite=False),
    Param("derivative_filter", "float", 0.0, "time constant Tf of the derivative filter", "s",
          lower=0.0),
    Param("setpoint_weight_b", "float", 1.0, "weight b of the setpoint in the P term"),
    Param("setpoint_weight_c", "float", 0.0, "weight c of the setpoint in the D term "
          "(0: D on the measurement, 1: D on the error)")))
class PID(SymbolicUnit):
    """PID u_k = clip(kp (b r_k - y_k) + I_k + kd d_k, u_min, u_max), inputs ``setpoint``
    r and ``measurement`` y (same unit), output ``u``.

    I_k = ki Σ_{j<k} Ts e_j (forward Euler) with conditional integration: I does not move
    when the unclipped output is at or beyond a limit and ki e_k Ts pushes it further.
    d_k = (Tf d_{k-1} + (v_k - v_{k-1})) / (Tf + Ts), d_0 = 0, v = c r - y: the backward
    difference of v through the backward-Euler first-order filter Tf d' + d = v' (c = 0: no
    derivative kick on setpoint steps; Tf = 0: no filter). Ts is the sample period.
    """

    def check(self, values: dict) -> None:
        if not values["u_min"] < values["u_max"]:
            raise ValueError(f"u_min must be less than u_max, got u_min={values['u_min']!r}, "
                             f"u_max={values['u_max']!r}")

    def define(self, b) -> None:
        r = b.input("setpoint", doc="setpoint r_k")
        y = b.input("measurement", doc="measurement y_k (unit of r)")
        kp, ki, kd = b.param("kp"), b.param("ki"), b.param("kd")
        u_min, u_max = b.param("u_min"), b.param("u_max")
        tf, weight = b.param("derivative_filter"), b.param("setpoint_weight_b")
        weight_d = b.param("setpoint_weight_c")
        integral = b.state("integral", doc="I_k, the integral term (already times ki)")
        d_prev = b.state("d", doc="d_{k-1}, the filtered measurement derivative")
        v_prev = b.state("v_prev", doc="v_{k-1} = c r_{k-1} - y_{k-1}, the D term's input")
        started = b.state("started", doc="0 at the first sample, then 1")
        v_d = weight_d * r - y
        d = ca.if_else(started, (tf * d_prev + (v_d - v_prev)) / (tf + b.Ts), 0.0)
        v = kp * (weight * r - y) + integral + kd * d
        b.output("u", saturate(v, u_min, u_max), doc="control u_k")
        di = ki * (r - y) * b.Ts
        winding = ca.logic_or(ca.logic_and(v >= u_max, di > 0), ca.logic_and(v <= u_min, di < 0))
        b.update(integral, integral + ca.if_else(winding, 0.0, di))
        b.update(d_prev, d)
        b.update(v_prev, v_d)
        b.update(started, 1.0)
