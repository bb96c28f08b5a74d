"""Sugeno PI-type fuzzy control of a flexible link's hub and tip ([hayta_thesis] chapter 6,
Fig. 6.4, Table 6.1), a symbolic unit: two fuzzy controllers summed, each integrated.

FLC_j, j ∈ {hub, tip}, with e_hub = r − θ and e_tip = 0 − s·w_tip (s = ``tip_scale``)::

    F_j = F(clip(K1_j e_j), clip(K2_j ė_j)),   ė_j,k = (e_j,k − e_j,k−1)/Ts  (0 at the first sample)
    u = K3_hub I_hub + K3_tip I_tip,           I_j,k+1 = I_j,k + Ts F_j,k   (forward Euler)

F: zero-order Sugeno, inputs e and ė each with three triangles N, Z, P centred on −1, 0, 1 of
half width h (``mf_half_width``) on [−1, 1], the nine rules of Table 6.1 with the output
singletons NB = −1, NS = −0.8, Z = 0, PS = 0.8, PB = 1, AND by product (or min), weighted-
average defuzzification. The integrals stop where the output is limited and F would drive it
further (conditional integration, as ``pid``). No direct feedthrough: u_k uses the integrals
up to sample k − 1.
"""

from __future__ import annotations

import math

import casadi as ca

from controllers.blocks import rule_strengths, sat, saturate, triangular, weighted_average
from controllers.compiled import SymbolicUnit
from cosim.core.params import REQUIRED, Param
from cosim.core.registry import register

#: Table 6.1, rows ė = N, Z, P, columns e = N, Z, P (row major).
TABLE_6_1 = (-1.0, -0.8, 0.0,
             -0.8, 0.0, 0.8,
             0.0, 0.8, 1.0)
AND_OPERATORS = {"prod": "product", "min": "min"}


def sugeno(e, de, half_width, and_operator: str = "prod"):
    """F(e, ė) of Table 6.1 for scaled inputs e, ė (clipped to [−1, 1]): SX or float."""
    def sets(x):
        x = sat(x)
        return [triangular(x, c - half_width, c, c + half_width) for c in (-1.0, 0.0, 1.0)]
    w = rule_strengths(sets(de), sets(e), AND_OPERATORS[and_operator])
    return weighted_average(w, list(TABLE_6_1), epsilon=0.0)


def _gains(side: str) -> tuple[Param, ...]:
    what = "hub error [1/rad]" if side == "hub" else "tip error [1/unit of tip·tip_scale]"
    return (Param(f"k1_{side}", "float", REQUIRED, f"K1: scale of the {what}", example=10.0),
            Param(f"k2_{side}", "float", REQUIRED, f"K2: scale of the {side} error's rate "
                  "(per unit·s⁻¹ of the error)", example=0.1),
            Param(f"k3_{side}", "float", REQUIRED, f"K3: gain of the integrated {side} FLC "
                  "output", "V/s", example=0.01))


@register("fuzzy_pi", role="controller", params=(
    *_gains("hub"), *_gains("tip"),
    Param("tip_scale", "float", 1.0, "factor s on the tip input (1/6.625 gives [hayta_thesis]'s "
          "modal units from metres)"),
    Param("mf_half_width", "float", 0.8, "half width h of the triangles (0.8: MATLAB's default "
          "FIS partition scaled to [−1, 1]; 1: a unit partition)", lower=0.0, lower_open=True),
    Param("and_operator", "str", "prod", "AND of the two antecedents: prod or min"),
    Param("u_min", "float", -math.inf, "lower output limit", "V", finite=False),
    Param("u_max", "float", math.inf, "upper output limit", "V", finite=False)))
class FuzzyPI(SymbolicUnit):
    """Two PI-type Sugeno FLCs summed (Fig. 6.4): inputs ``setpoint`` r and ``theta`` θ [rad],
    ``tip`` (tip deflection); output ``u`` = K3_hub ∫F_hub + K3_tip ∫F_tip (V), and the parts
    ``v_hub``, ``v_tip``, the FLC outputs ``f_hub``, ``f_tip`` (in [−1, 1]). See the module
    docstring for the law; Ts is the sample period."""

    def check(self, values: dict) -> None:
        if values["and_operator"] not in AND_OPERATORS:
            raise ValueError(f"and_operator must be one of {list(AND_OPERATORS)}, got "
                             f"{values['and_operator']!r}")
        if not values["u_min"] < values["u_max"]:
            raise ValueError(f"u_min must be less than u_max, got {values['u_min']!r}, "
                             f"{values['u_max']!r}")

    def define(self, b) -> None:
        r = b.input("setpoint", "rad", "hub reference r")
        theta = b.input("theta", "rad", "hub angle θ")
        tip = b.input("tip", doc="tip deflection (e.g. m)")
        h, op = b.param("mf_half_width"), b.param("and_operator")
        u_min, u_max = b.param("u_min"), b.param("u_max")
        started = b.state("started", doc="0 at the first sample, then 1")
        parts = []
        for side, e in (("hub", r - theta), ("tip", -b.param("tip_scale") * tip)):
            e_prev = b.state(f"e_{side}_prev", doc=f"e_{side} at the previous sample")
            integral = b.state(f"i_{side}", doc=f"I_{side} = ∫F_{side} dt [s]")
            de = ca.if_else(started, (e - e_prev) / b.Ts, 0.0)
            f = sugeno(b.param(f"k1_{side}") * e, b.param(f"k2_{side}") * de, h, op)
            k3 = b.param(f"k3_{side}")
            b.update(e_prev, e)
            b.output(f"f_{side}", f, doc=f"FLC output F_{side}")
            b.output(f"v_{side}", k3 * integral, "V", f"K3_{side} I_{side}")
            parts.append((integral, k3, f))
        v = sum(k3 * integral for integral, k3, _ in parts)
        b.output("u", saturate(v, u_min, u_max), "V", "control voltage")
        for integral, k3, f in parts:
            push = k3 * f
            winding = ca.logic_or(ca.logic_and(v >= u_max, push > 0),
                                  ca.logic_and(v <= u_min, push < 0))
            b.update(integral, integral + ca.if_else(winding, 0.0, b.Ts * f))
        b.update(started, 1.0)
