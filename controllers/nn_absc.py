"""Neural-network adaptive backstepping, the comparison controller of [zhang_adsc] eq. (61)–(64);
a symbolic unit (controllers.symbolic). The document gives only V_ABSC and the last control law;
the rest is our design, documented in docs/controllers/nn_absc.md.

Plant eq. (2), x = [q, q', qm, qm']; the link side from a nominal model a1n = K/I,
f1n(x1) = −(MgL/I)_n sin x1 − a1n x1; the rotor side (f2, a2) unknown::

    e1 = x1 − x1d,   α1 = x1d' − λ1 e1
    e2 = x2 − α1,    α2 = [−f1n(x1) + α1' − λ2 e2 − e1] / a1n
    e3 = x3 − α2,    α3 = α2' − λ3 e3 − a1n e2                 (x4d of eq. 64)
    e4 = x4 − α3
    u  = [−Ŵᵀh(x2, x3) − (η + δ2) sat(e4/ϕ) + α3' − k3 e4 − e3] / max(φ̂3, φmin)   (64)
    Ŵ' = κ1 Γw (h e4 − σ Ŵ),   φ̂3' = κ1 γφ u e4  (0 at the floor φmin when negative)

α1', α2', α3' are exact time derivatives along the nominal model (x2' = a1n x3 + f1n, Δ1 left
out) and the reference's derivatives (``r_d1`` … ``r_d4``), by CasADi's symbolic
differentiation. The true Δ2 of eq. (64) is replaced by its bound δ2 inside the switching term,
sgn by sat(e4/ϕ). Inputs held over the sample; Ŵ and φ̂3 advance by ``substeps`` RK4 steps.
"""

from __future__ import annotations

import casadi as ca

from controllers.blocks import rbf, sign_boundary_layer
from controllers.compiled import SymbolicUnit
from cosim.core.params import Param
from cosim.core.registry import register

#: ξ_ABSC of [zhang_adsc] Table 1: two equal rows, 5 centres on the diagonal of (x2, x3).
CENTRES = (-1.0, -0.5, 0.0, 0.5, 1.0)


def _positive(name, default, doc, unit=""):
    return Param(name, "float", default, doc, unit, lower=0.0, lower_open=True)


@register("nn_absc", role="controller", params=(
    _positive("lambda1", 5.0, "gain λ1 of α1 (not stated: the ADSC's c1)", "1/s"),
    _positive("lambda2", 6.0, "gain λ2 of α2 (not stated: the ADSC's c2)", "1/s"),
    _positive("lambda3", 25.0, "gain λ3 of α3 (not stated: the ADSC's c3)", "1/s"),
    Param("k3", "float", 0.2, "gain k3 on e4 in eq. (64)", "1/s", lower=0.0),
    Param("eta", "float", 0.1, "switching gain η of eq. (64)", "rad/s^2", lower=0.0),
    Param("delta2", "float", 0.1, "bound δ2 of Δ2, which replaces the true Δ2 of eq. (64)",
          "rad/s^2", lower=0.0),
    _positive("boundary", 0.01, "boundary layer ϕ of sat(e4/ϕ) replacing sgn e4", "rad/s"),
    _positive("kappa1", 1.0, "adaptation gain κ1 of V_ABSC, eq. (61)"),
    _positive("width", 10.0, "width b of the Gaussian basis functions"),
    Param("centres_x2", "floats", CENTRES, "x2 coordinates of the centres of h", "rad/s"),
    Param("centres_x3", "floats", CENTRES, "x3 coordinates of the centres of h", "rad"),
    Param("gamma_w", "float", 3.0, "gain of each network weight (Γ_ABSC's first entries)",
          lower=0.0),
    Param("gamma_phi", "float", 0.001, "gain of the φ̂3 estimate (Γ_ABSC's last entry)",
          lower=0.0),
    Param("sigma", "float", 1e-3, "σ-modification of the weight law (not stated: ours)",
          lower=0.0),
    _positive("phi3_0", 1.0, "initial estimate φ̂3(0) of the input gain a2 = 1/J", "1/(kg.m^2)"),
    _positive("phi3_min", 0.1, "floor of the φ̂3 estimate (projection)", "1/(kg.m^2)"),
    _positive("a1n", 40.0, "nominal a1 = K/I of the link model", "1/s^2"),
    Param("mgl_n", "float", 5.0, "nominal MgL/I of the link model", "1/s^2"),
    Param("substeps", "int", 1, "RK4 steps per sample for the adaptation laws", lower=1)))
class NnAbsc(SymbolicUnit):
    """NN-ABSC: neural-network adaptive backstepping after [zhang_adsc] eq. (61)–(64).

    Errors e1…e4 against the virtual controls α1…α3 of the nominal link model (exact derivatives by CasADi), then
    u = [−Ŵᵀh(x2, x3) − (η + δ2) sat(e4/ϕ) + α3' − k3 e4 − e3] / φ̂3 with the RBF weights Ŵ and
    the input-gain estimate φ̂3 adapted from V_ABSC. Inputs ``q``, ``q_dot``, ``qm``,
    ``qm_dot`` and ``r``, ``r_d1`` … ``r_d4``."""

    def check(self, values: dict) -> None:
        if len(values["centres_x2"]) != len(values["centres_x3"]):
            raise ValueError("centres_x2 and centres_x3 must have equal lengths, got "
                             f"{len(values['centres_x2'])} and {len(values['centres_x3'])}")
        if values["phi3_0"] < values["phi3_min"]:
            raise ValueError(f"phi3_0 ({values['phi3_0']!r}) must not be below phi3_min "
                             f"({values['phi3_min']!r})")

    def define(self, b) -> None:
        x = ca.vertcat(b.input("q", "rad", "x1"), b.input("q_dot", "rad/s", "x2"),
                       b.input("qm", "rad", "x3"), b.input("qm_dot", "rad/s", "x4"))
        r = ca.vertcat(b.input("r", "rad", "x1d"),
                       *[b.input(f"r_d{k}", f"rad/s^{k}" if k > 1 else "rad/s",
                                 f"d^{k}/dt^{k} of x1d") for k in range(1, 5)])
        l1, l2, l3 = b.param("lambda1"), b.param("lambda2"), b.param("lambda3")
        a1n, mgl = b.param("a1n"), b.param("mgl_n")
        f1n = -mgl * ca.sin(x[0]) - a1n * x[0]
        x_rate = ca.vertcat(x[1], a1n * x[2] + f1n, x[3], 0)   # nominal model; x4' unused
        r_rate = ca.vertcat(r[1:], 0)

        def ddt(expr):
            """Time derivative along the nominal model and the reference."""
            return (ca.mtimes(ca.jacobian(expr, x), x_rate)
                    + ca.mtimes(ca.jacobian(expr, r), r_rate))

        e1 = x[0] - r[0]
        alpha1 = r[1] - l1 * e1
        e2 = x[1] - alpha1
        alpha2 = (-f1n + ddt(alpha1) - l2 * e2 - e1) / a1n
        e3 = x[2] - alpha2
        alpha3 = ddt(alpha2) - l3 * e3 - a1n * e2
        e4 = x[3] - alpha3
        h = rbf(x[1:3], ca.transpose(ca.horzcat(b.param("centres_x2"),
                                                b.param("centres_x3"))), b.param("width"))
        w = b.states("w", h.numel(), doc="Ŵ, the weights of h(x2, x3)")
        phi3 = b.state("phi3", initial=b.param("phi3_0"), unit="1/(kg.m^2)",
                       doc="φ̂3, the estimate of the input gain a2 = 1/J")
        phi_min = b.param("phi3_min")
        f3_hat = ca.dot(w, h)
        switch = (b.param("eta") + b.param("delta2")) * sign_boundary_layer(
            e4, b.param("boundary"))
        u = (-f3_hat - switch + ddt(alpha3) - b.param("k3") * e4 - e3) / ca.fmax(
            phi3, phi_min)
        kappa = b.param("kappa1")
        dphi = kappa * b.param("gamma_phi") * u * e4
        rates = ca.vertcat(kappa * b.param("gamma_w") * (h * e4 - b.param("sigma") * w),
                           ca.if_else(ca.logic_and(phi3 <= phi_min, dphi < 0), 0, dphi))
        b.continuous(ca.vertcat(w, phi3), rates, method="rk4", substeps=b.param("substeps"),
                     why="adaptation laws: bilinear in the estimates and the errors, coupled "
                         "through u")
        b.output("u", u, "N.m", "control torque, eq. (64)")
        for i, e in enumerate((e1, e2, e3, e4)):
            b.output(f"e{i + 1}", e, doc=f"backstepping error e{i + 1}")
        b.output("x4d", alpha3, "rad/s", "virtual control α3 of x4 (x4d of eq. 64)")
        b.output("w_norm", ca.norm_2(w), doc="‖Ŵ‖")
        b.output("phi3_hat", phi3, "1/(kg.m^2)", "estimate φ̂3 of a2 = 1/J")
        b.output("f3_hat", f3_hat, "rad/s^2", "Ŵᵀh(x2, x3), the network's estimate of f2")
