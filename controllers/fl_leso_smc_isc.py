"""``fl_leso_smc_isc``: the comparison controller of [ye_vsj] sec. 4 (its ref. [37]), reconstructed
from the parameters of [ye_vsj] Table 3 — feedback linearization with the LESO, a sliding mode
with an exponential reaching law and an adaptive input-saturation compensation with
σ-modification. The reconstruction and its alternatives: docs/controllers/fl_leso_smc_isc.md.
"""

from __future__ import annotations

import casadi as ca

from controllers.blocks import sign_boundary_layer
from controllers.leso_linearization import FRAME_PARAMS, Channel, LesoLinearizingController
from cosim.core.params import Param
from cosim.core.registry import register


def _pair(name: str, default, doc: str, unit: str = "", **bounds) -> Param:
    return Param(name, "floats", default, doc, unit, length=2, **bounds)


@register("fl_leso_smc_isc", role="controller", params=(
    Param("c_q", "floats", (2000.0, 500.0, 40.0), "sliding-surface coefficients of q on "
          "(e, e', e'') ([ye_vsj] Table 3; surface (s + 10)^2 (s + 20))", lower=0.0, length=3),
    Param("c_K", "float", 50.0, "sliding-surface coefficient of K on e_K", "1/s", lower=0.0),
    *FRAME_PARAMS,
    _pair("r", (5.0, 5.0), "linear reaching rates (r_q, r_K)", "1/s", lower=0.0),
    _pair("rho", (50.0, 30.0), "switching gains (rho_q, rho_K)", lower=0.0),
    _pair("mu", (5.0, 5.0), "boundary layers (mu_q, mu_K) of sat(s/mu)", lower=0.0,
          lower_open=True),
    _pair("gamma", (150.0, 150.0), "adaptation rates of the saturation compensation", "1/s^2",
          lower=0.0),
    _pair("p", (1 / 15, 1 / 15), "sigma-modification (leakage) of the compensation law", "s",
          lower=0.0, lower_open=True),
    Param("isc", "bool", True, "with the input-saturation compensation (false: v_s stays 0)")))
class FlLesoSmcIsc(LesoLinearizingController):
    """FL-LESO-SMC-ISC as reconstructed (docs/controllers/fl_leso_smc_isc.md, variant B), per
    channel with the LESO estimates ẑ and the errors E (q: r = 4, K: r = 2):

        s    = E_r + Σ_{i<r} c_i E_i
        v    = y_d^(r) − Σ_{i<r} c_i E_{i+1} − ẑ_{r+1} − r s − ρ sat(s/μ) − v̂_s
        v̂_s' = γ (s − p v̂_s),   v̂_s(0) = 0

    the compensation state integrated exactly for s held over the sample,
    v̂_{k+1} = e^{−γpTs} v̂_k + (1 − e^{−γpTs}) s_k / p. Then u = G⁻¹ (v − b), τ = sat(u), and
    the LESO gets sat(v) = b + G τ. ``isc = false`` keeps v̂_s at 0 (SMC without compensation).
    """

    def virtual_inputs(self, b, q: Channel, K: Channel):
        coefficients = (b.param("c_q"), ca.vertcat(b.param("c_K")))
        rate, rho, mu = b.param("r"), b.param("rho"), b.param("mu")
        gamma, leak = b.param("gamma"), b.param("p")
        v, diagnostics = [], []
        for i, ch in enumerate((q, K)):
            c = coefficients[i]
            s = ch.E[ch.r - 1] + ca.dot(c, ch.E[:ch.r - 1])
            v_s = b.state(f"v_s_{ch.name}", doc=f"saturation-compensation estimate of {ch.name}")
            v.append(ch.ref[ch.r] - ca.dot(c, ch.E[1:]) - ch.disturbance - rate[i] * s
                     - rho[i] * sign_boundary_layer(s, mu[i]) - v_s)
            if b.param("isc"):
                decay = ca.exp(-gamma[i] * leak[i] * b.Ts)
                b.update(v_s, decay * v_s + (1.0 - decay) / leak[i] * s)
            else:
                b.update(v_s, v_s)
            unit = "rad/s^4" if ch.name == "q" else "N.m/rad/s^2"
            diagnostics += [(f"s_{ch.name}", s, "", f"sliding variable of {ch.name}"),
                            (f"v_s_{ch.name}", v_s, unit,
                             f"saturation-compensation term of v_{ch.name}")]
        return ca.vertcat(*v), diagnostics
