"""Single-neuron adaptive PID with supervised Hebbian learning ([hayta_thesis] chapter 7, its
Appendix B code, M = 3), a symbolic unit. Discrete as written: no Ts in the law.

At sample k, e_k = s·(r_k − y_k) (s = ``error_scale``), x_k = (e_k − e_{k−1}, e_k,
e_k − 2e_{k−1} + e_{k−2}) (the P, I, D inputs)::

    w_k = w_{k−1} + η ⊙ (e_k u_{k−1} x_{k−1})          (η = η_P, η_I, η_D; x_{−1} = 0)
    u_k = clip(u_{k−1} + K (w_k / Σ|w_k|) · x_k, −u_max, u_max)

with w_{−1} = (w_P0, w_I0, w_D0), u_{−1} = 0, e_{−1} = e_{−2} = e_{−3} = 0. The weights learn
from the previous sample's inputs x_{k−1} (the code updates them before recomputing x), the
printed eq. (7.7)–(7.9) differ (docs/controllers/hebbian_pid.md §1).
"""

from __future__ import annotations

import casadi as ca

from controllers.blocks import saturate
from controllers.compiled import SymbolicUnit
from cosim.core.params import Param
from cosim.core.registry import register

#: Σ|w| is kept away from 0 by this much (the quotient stays finite).
WEIGHT_FLOOR = 1e-300


@register("hebbian_pid", role="controller", params=(
    Param("eta_p", "float", 9.0, "learning rate η_P of the P weight (Appendix B xiteP)"),
    Param("eta_i", "float", 0.0, "learning rate η_I of the I weight (xiteI)"),
    Param("eta_d", "float", 1.0, "learning rate η_D of the D weight (xiteD)"),
    Param("w_p0", "float", 100.0, "initial P weight (wkp_1)"),
    Param("w_i0", "float", 7.0, "initial I weight (wki_1)"),
    Param("w_d0", "float", 1.0, "initial D weight (wkd_1)"),
    Param("gain_k", "float", 1000.0, "neuron gain K (M = 3)", "unit of u per unit of e"),
    Param("u_max", "float", 150.0, "output limit |u| ≤ u_max", "N.m", lower=0.0,
          lower_open=True),
    Param("error_scale", "float", 1.0, "factor s on the error (1/6.625 gives [hayta_thesis]'s "
          "modal units from a tip deflection in metres)")))
class HebbianPID(SymbolicUnit):
    """Adaptive single-neuron PID (module docstring): inputs ``setpoint`` r and
    ``measurement`` y, output ``u`` and the unnormalised weights ``w_p``, ``w_i``, ``w_d``
    after this sample's update. Feedthrough: u_k depends on y_k."""

    def define(self, b) -> None:
        r, y = b.input("setpoint", doc="reference r_k"), b.input("measurement", doc="y_k")
        e = b.param("error_scale") * (r - y)
        e1, e2, e3 = (b.state(f"e_{i}", doc=f"e_{{k-{i}}}") for i in (1, 2, 3))
        u_prev = b.state("u_prev", doc="u_{k-1}")
        names = ("p", "i", "d")
        w_prev = [b.state(f"w_{n}", initial=b.param(f"w_{n}0"), doc=f"w_{n}, the {n.upper()} "
                          "weight before this sample") for n in names]
        x_prev = (e1 - e2, e1, e1 - 2 * e2 + e3)
        x = (e - e1, e, e - 2 * e1 + e2)
        w = [wj + b.param(f"eta_{n}") * e * u_prev * xj
             for wj, n, xj in zip(w_prev, names, x_prev)]
        norm = ca.fabs(w[0]) + ca.fabs(w[1]) + ca.fabs(w[2]) + WEIGHT_FLOOR
        u_max = b.param("u_max")
        u = saturate(u_prev + b.param("gain_k") * sum(wj * xj for wj, xj in zip(w, x)) / norm,
                     -u_max, u_max)
        b.output("u", u, "N.m", "control u_k")
        for n, wj in zip(names, w):
            b.output(f"w_{n}", wj, doc=f"{n.upper()} weight w_{n},k (unnormalised)")
        for state, value in zip((e1, e2, e3, u_prev, *w_prev), (e, e1, e2, u, *w)):
            b.update(state, value)
