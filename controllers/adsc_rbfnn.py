"""Adaptive dynamic surface control with two RBF networks, [zhang_adsc] eq. (11)–(28); a symbolic
unit (controllers.symbolic). Reading, errata and checks: docs/controllers/adsc_rbfnn.md.

Plant [zhang_adsc] eq. (2), x = [x1, x2, x3, x4] = [q, q', qm, qm'] (the flexible_joint outputs
``q``, ``q_dot``, ``qm``, ``qm_dot``); reference x1d, x1d' (``r``, ``r_d1`` of a reference unit)::

    S1 = x1 − x1d,  x̄2 = −c1 S1 + x1d',          τ2 x2d' + x2d = x̄2              (11)–(14)
    S2 = x2 − x2d,  φ1 = [h1(x1); δ1² S2/(2ε) − x2d' + c2 S2],  x̄3 = −Θ̂1ᵀ φ1        (15)–(19)
    Θ̂1' = Γ1 (φ1 S2 − η1 Θ̂1),                     τ3 x3d' + x3d = x̄3              (20)–(21)
    S3 = x3 − x3d,  x̄4 = −c3 S3 + x3d',          τ4 x4d' + x4d = x̄4              (22)–(25)
    S4 = x4 − x4d,  φ2 = [h2(x1, x3); δ2² S4/(2ε) − x4d' + c4 S4],  u = −Θ̂2ᵀ φ2     (26)–(27)
    Θ̂2' = Γ2 (φ2 S4 − η2 Θ̂2)                                                      (28)

h1, h2: Gaussian RBFs exp(−‖z − d_j‖²/(2b²)), eq. (4); x_id' = (x̄_i − x_id)/τ_i. The last
entries of Θ̂1, Θ̂2 estimate 1/a1, 1/a2. State: x2d, x3d, x4d, Θ̂1 (n1 + 1), Θ̂2 (n2 + 1) and the
flag ``started``: at the first sample the filters start at their inputs, x_id(0) = x̄_i(0)
(computed in the order x2d, x3d, x4d).

Discretization: the inputs are held over the sample, u_k is computed from them (direct
feedthrough), and the whole internal system (filters and adaptation laws, block-triangular,
eigenvalues −1/τ and −Γη) is advanced by ``substeps`` classical RK4 steps of Ts/n.
"""

from __future__ import annotations

import casadi as ca

from controllers.blocks import rbf
from controllers.compiled import SymbolicUnit
from cosim.core.params import Param
from cosim.core.registry import register

#: Table 1 of [zhang_adsc]: centres of h1 on x1, and of h2 on (x1, x3) (two equal rows).
CENTRES1 = (-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0)
CENTRES2 = (-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5)


def _positive(name, default, doc, unit=""):
    return Param(name, "float", default, doc, unit, lower=0.0, lower_open=True)


@register("adsc_rbfnn", role="controller", params=(
    _positive("c1", 5.0, "gain c1 of the virtual control x̄2 = −c1 S1 + x1d'", "1/s"),
    _positive("c2", 6.0, "gain c2 in the last regressor entry of φ1 (Table 1: 6; the "
              "stability condition (56) needs c2 ≥ 60.5 + r)", "1/s"),
    _positive("c3", 25.0, "gain c3 of the virtual control x̄4 = −c3 S3 + x3d'", "1/s"),
    _positive("c4", 5.0, "gain c4 in the last regressor entry of φ2", "1/s"),
    _positive("tau2", 0.01, "time constant τ2 of the x2d filter", "s"),
    _positive("tau3", 0.01, "time constant τ3 of the x3d filter", "s"),
    _positive("tau4", 0.01, "time constant τ4 of the x4d filter", "s"),
    _positive("eps", 0.01, "ε of the nonlinear damping δ² S/(2ε)"),
    Param("delta1", "float", 0.1, "bound δ1 of the link disturbance Δ1", "rad/s^2", lower=0.0),
    Param("delta2", "float", 0.1, "bound δ2 of the rotor disturbance Δ2", "rad/s^2", lower=0.0),
    _positive("width", 10.0, "width b of every Gaussian basis function", "rad"),
    Param("centres1", "floats", CENTRES1, "centres of h1 on x1", "rad"),
    Param("centres2_x1", "floats", CENTRES2, "x1 coordinates of the centres of h2", "rad"),
    Param("centres2_x3", "floats", CENTRES2, "x3 coordinates of the centres of h2", "rad"),
    Param("gamma1", "floats", (3.0,) * 7 + (0.001,),
          "diagonal of Γ1: one gain per weight of h1, then that of the 1/a1 estimate", lower=0.0),
    Param("gamma2", "floats", (10.0,) * 7 + (0.4,),
          "diagonal of Γ2: one gain per weight of h2, then that of the 1/a2 estimate", lower=0.0),
    Param("eta1", "float", 1e-3, "σ-modification η1 of the Θ̂1 law (not stated: ours)",
          lower=0.0),
    Param("eta2", "float", 1e-3, "σ-modification η2 of the Θ̂2 law (not stated: ours)",
          lower=0.0),
    Param("inv_a1_0", "float", 0.0, "initial estimate of 1/a1 = I/K (stated: 0)", "s^2"),
    Param("inv_a2_0", "float", 0.0, "initial estimate of 1/a2 = J (stated: 0)", "kg.m^2"),
    Param("substeps", "int", 1, "RK4 steps per sample for the filters and adaptation laws",
          lower=1)))
class AdscRbfnn(SymbolicUnit):
    """ADSC-RBFNN: adaptive dynamic surface control with RBF networks, [zhang_adsc] eq. (11)–(28).

    Surfaces S1…S4, filters τ x_id' + x_id = x̄_i (x_id(0) = x̄_i(0)), RBF networks h1(x1), h2(x1, x3) whose weights and
    1/a estimates Θ̂1, Θ̂2 adapt by Θ̂' = Γ (φ S − η Θ̂), nonlinear damping δ²S/(2ε), and
    u = −Θ̂2ᵀφ2. Inputs ``q``, ``q_dot``, ``qm``, ``qm_dot`` (x1…x4) and ``r``, ``r_d1`` (x1d,
    x1d'); the filters and adaptation laws advance by ``substeps`` RK4 steps per sample."""

    def check(self, values: dict) -> None:
        n1, n2 = len(values["centres1"]), len(values["centres2_x1"])
        if len(values["centres2_x3"]) != n2:
            raise ValueError(f"centres2_x1 and centres2_x3 must have equal lengths, got {n2} "
                             f"and {len(values['centres2_x3'])}")
        for name, n in (("gamma1", n1 + 1), ("gamma2", n2 + 1)):
            if len(values[name]) != n:
                raise ValueError(f"{name} needs {n} entries (one per centre, then the 1/a "
                                 f"estimate's gain), got {len(values[name])}")

    def define(self, b) -> None:
        x1, x2 = b.input("q", "rad", "x1, link angle"), b.input("q_dot", "rad/s", "x2")
        x3, x4 = b.input("qm", "rad", "x3, rotor angle"), b.input("qm_dot", "rad/s", "x4")
        x1d, dx1d = b.input("r", "rad", "x1d"), b.input("r_d1", "rad/s", "x1d'")
        c1, c2, c3, c4 = (b.param(n) for n in ("c1", "c2", "c3", "c4"))
        tau2, tau3, tau4 = (b.param(n) for n in ("tau2", "tau3", "tau4"))
        eps, width = b.param("eps"), b.param("width")
        damp1 = b.param("delta1") ** 2 / (2 * eps)
        damp2 = b.param("delta2") ** 2 / (2 * eps)
        h1 = rbf(x1, ca.transpose(b.param("centres1")), width)
        h2 = rbf(ca.vertcat(x1, x3), ca.transpose(ca.horzcat(b.param("centres2_x1"),
                                                             b.param("centres2_x3"))), width)
        n1, n2 = h1.numel(), h2.numel()
        filters = ca.vertcat(b.state("x2d", unit="rad/s", doc="filtered virtual control x2d"),
                             b.state("x3d", unit="rad", doc="filtered virtual control x3d"),
                             b.state("x4d", unit="rad/s", doc="filtered virtual control x4d"))
        th1 = b.states("theta1", n1 + 1, [0.0] * n1 + [b.param("inv_a1_0")],
                       doc="Θ̂1: weights of h1, then the 1/a1 estimate")
        th2 = b.states("theta2", n2 + 1, [0.0] * n2 + [b.param("inv_a2_0")],
                       doc="Θ̂2: weights of h2, then the 1/a2 estimate")
        started = b.state("started", doc="0 until the first sample, then 1")

        def law(x2d, x3d, x4d):
            """Surfaces, virtual controls, filter rates, regressors and u for filter states."""
            S1 = x1 - x1d
            xbar2 = -c1 * S1 + dx1d
            dx2d = (xbar2 - x2d) / tau2
            S2 = x2 - x2d
            phi1 = ca.vertcat(h1, damp1 * S2 - dx2d + c2 * S2)
            xbar3 = -ca.dot(th1, phi1)
            dx3d = (xbar3 - x3d) / tau3
            S3 = x3 - x3d
            xbar4 = -c3 * S3 + dx3d
            dx4d = (xbar4 - x4d) / tau4
            S4 = x4 - x4d
            phi2 = ca.vertcat(h2, damp2 * S4 - dx4d + c4 * S4)
            return dict(S=(S1, S2, S3, S4), xbar=(xbar2, xbar3, xbar4),
                        rates=ca.vertcat(dx2d, dx3d, dx4d), phi1=phi1, phi2=phi2,
                        u=-ca.dot(th2, phi2))

        # first sample: x2d = x̄2, then x3d = x̄3 (with that x2d), then x4d = x̄4 (with that x3d)
        x2d = ca.if_else(started, filters[0], law(filters[0], 0, 0)["xbar"][0])
        x3d = ca.if_else(started, filters[1], law(x2d, filters[1], 0)["xbar"][1])
        x4d = ca.if_else(started, filters[2], law(x2d, x3d, filters[2])["xbar"][2])
        start = ca.vertcat(x2d, x3d, x4d)
        raw = law(filters[0], filters[1], filters[2])
        S2, S4 = raw["S"][1], raw["S"][3]
        rates = ca.vertcat(raw["rates"],
                           b.param("gamma1") * (raw["phi1"] * S2 - b.param("eta1") * th1),
                           b.param("gamma2") * (raw["phi2"] * S4 - b.param("eta2") * th2))
        internal = ca.vertcat(filters, th1, th2)
        b.continuous(internal, rates, method="rk4", substeps=b.param("substeps"),
                     why="filters and σ-modified adaptation laws: nonlinear (bilinear in Θ̂ "
                         "and φ) and coupled, so integrated together with the inputs held",
                     start=ca.vertcat(start, th1, th2))
        b.update(started, 1.0)

        now = law(x2d, x3d, x4d)
        b.output("u", now["u"], "N.m", "control torque u = −Θ̂2ᵀφ2, eq. (27)")
        for i, S in enumerate(now["S"]):
            b.output(f"S{i + 1}", S, ("rad", "rad/s")[i % 2], f"dynamic surface S{i + 1}")
        for name, value in zip(("x2d", "x3d", "x4d"), (x2d, x3d, x4d)):
            b.output(name, value, doc=f"filter state {name}")
        b.output("theta1_norm", ca.norm_2(th1[:n1]), doc="‖W1‖, the weights of h1")
        b.output("theta2_norm", ca.norm_2(th2[:n2]), doc="‖W2‖, the weights of h2")
        b.output("inv_a1_hat", th1[n1], "s^2", "estimate of 1/a1 = I/K (true 1/40)")
        b.output("inv_a2_hat", th2[n2], "kg.m^2", "estimate of 1/a2 = J (true 1)")
        b.output("f1_hat", ca.dot(th1[:n1], h1), "rad",
                 "W1ᵀh1(x1), the network's estimate of (1/a1) f1(x1)")
        b.output("f2_hat", ca.dot(th2[:n2], h2), "N.m",
                 "W2ᵀh2(x1, x3), the network's estimate of (1/a2) f2(x1, x3)")
