"""Variable stiffness joint (lever type, two motors in series), [ye_vsj] sec. 2.2, Table 1.

The link (inertia H) is driven by the angle motor (J_p) through an elastic transmission whose
stiffness the stiffness motor (J_s) sets by moving a lever pivot to δ = n θ_s along a chute of
length Ω:

    K(θ_s) = 2 k_s δ² Ω² / (Ω − δ)²,    φ = q − θ_p,
    T = ½ H q'² + ½ J_p θ_p'² + ½ J_s θ_s'²,    V = ½ K(θ_s) φ²,
    D = ½ C q'² + ½ C_p θ_p'² + ½ C_s θ_s'²,    Q = [τ_e, τ_p − τ_pf, τ_s − τ_sf].

Euler–Lagrange gives [ye_vsj] eq. (1): ∂V/∂q = Kφ = τ_k, ∂V/∂θ_p = −τ_k and
∂V/∂θ_s = ½ φ² dK/dθ_s = 2 k_s n² θ_s φ² Ω³ / (Ω − n θ_s)³ = τ_R (checked in the tests).
The friction torques τ_pf, τ_sf enter with the signs of eq. (1). Table 2's parameter
uncertainties ΔH, ΔC, … are the FMU's ``delta.<P>`` parameters (fmu_src.model.deviations).

Physical range: the pivot must stay inside the chute, 0 < n θ_s < Ω, checked as
0 ≤ θ_s ≤ Ω/n (an FMI error); the deflection |φ| ≤ 0.35 rad of [ye_vsj] is a logged warning
(no mechanical stop is modelled: the spring law continues past it).
"""

from __future__ import annotations

import casadi as ca

from fmu_src.model.geometry import rotate
from fmu_src.model.lagrange import PlantBuilder, PlantModel

DESCRIPTION = "Variable stiffness joint of a space manipulator (lever type), after Ye et al. [ye_vsj]"
PHI_MAX = 0.35  # rad, deflection range of [ye_vsj] sec. 2.2 / 4.1
THETA_S_0 = 1.75  # rad: δ = 0.7 Ω, K = 24.5 N.m/rad, the offset of k_d in [ye_vsj] eq. (69)
DRAWN_LINK = 10  # the model has no link length: the drawing's link is DRAWN_LINK Ω long
SPRING_POINTS = 9  # the drawn spring: an arc of radius Ω from the lever's end to the link


def stiffness(theta_s, k_s, Omega, n):
    """Joint stiffness K(θ_s) [N.m/rad], [ye_vsj] eq. (1)–(2)."""
    delta = n * theta_s
    return 2 * k_s * delta**2 * Omega**2 / (Omega - delta) ** 2


def build(**options) -> PlantModel:
    """Derive the plant. No build options."""
    if options:
        raise TypeError(f"variable_stiffness_joint takes no build options, got {sorted(options)}")
    b = PlantBuilder("variable_stiffness_joint", DESCRIPTION)
    H = b.parameter("H", 0.09, "kg.m2", "equivalent link inertia", positive=True)
    C = b.parameter("C", 0.2, "N.m.s/rad", "equivalent link viscous damping", lower=0.0)
    J_p = b.parameter("J_p", 0.105, "kg.m2", "angle motor equivalent inertia", positive=True)
    J_s = b.parameter("J_s", 0.00082, "kg.m2", "stiffness motor equivalent inertia",
                      positive=True)
    C_p = b.parameter("C_p", 10.255, "N.m.s/rad", "angle motor viscous damping", lower=0.0)
    C_s = b.parameter("C_s", 0.158, "N.m.s/rad", "stiffness motor viscous damping", lower=0.0)
    k_s = b.parameter("k_s", 10000.0, "N/m", "stiffness of the joint's internal spring",
                      positive=True)
    Omega = b.parameter("Omega", 0.015, "m", "length of the lever chute", positive=True)
    n = b.parameter("n", 0.006, "m", "rack-and-pinion ratio, m of pivot travel per rad of "
                    "theta_s", positive=True)
    q = b.coordinate("q", "rad", "joint output (link) angle")
    theta_p = b.coordinate("theta_p", "rad", "angle motor angle")
    theta_s = b.coordinate("theta_s", "rad", "stiffness motor angle")
    tau_p = b.input("tau_p", "N.m", "angle motor torque")
    tau_s = b.input("tau_s", "N.m", "stiffness motor torque")
    tau_e = b.disturbance("tau_e", "N.m", "external torque on the link")
    tau_pf = b.disturbance("tau_pf", "N.m", "friction torque of the angle motor")
    tau_sf = b.disturbance("tau_sf", "N.m", "friction torque of the stiffness motor")

    K = stiffness(theta_s.pos, k_s, Omega, n)
    phi = q.pos - theta_p.pos
    b.T = 0.5 * (H * q.vel**2 + J_p * theta_p.vel**2 + J_s * theta_s.vel**2)
    b.V = 0.5 * K * phi**2
    b.D = 0.5 * (C * q.vel**2 + C_p * theta_p.vel**2 + C_s * theta_s.vel**2)
    b.Q = ca.vertcat(tau_e, tau_p - tau_pf, tau_s - tau_sf)

    b.output("q", q.pos, "rad", "joint output angle")
    b.output("K", K, "N.m/rad", "joint stiffness K(theta_s)")
    b.output("phi", phi, "rad", "deflection of the elastic transmission q - theta_p")
    b.output("theta_p", theta_p.pos, "rad", "angle motor angle")
    b.output("theta_s", theta_s.pos, "rad", "stiffness motor angle")
    b.output("q_dot", q.vel, "rad/s", "joint output angular velocity")
    b.output("theta_p_dot", theta_p.vel, "rad/s", "angle motor angular velocity")
    b.output("theta_s_dot", theta_s.vel, "rad/s", "stiffness motor angular velocity")
    b.controlled_outputs = ["q", "K"]
    b.limit("theta_s", theta_s.pos, 0.0, Omega / n, "error",
            "the lever pivot n*theta_s must stay inside the chute, 0 < n*theta_s < Omega")
    b.limit("phi", phi, -PHI_MAX, PHI_MAX, "warning",
            "deflection range of [ye_vsj]; no mechanical stop is modelled")
    b.solver = {"method": "rk4", "step": 2.5e-4}  # 8e-9 relative vs Radau over 5 s
    _geometry(b, q.pos, theta_p.pos, n * theta_s.pos, Omega)
    return b.derive(initial_state={"theta_s": THETA_S_0})


def _geometry(b: PlantBuilder, q, theta_p, delta, Omega) -> None:
    """A schematic in the plane of the joint (angles from x): the lever chute (length Ω)
    turned by the angle motor, the pivot at δ = n θ_s on it, the link at q (DRAWN_LINK Ω long)
    and the elastic transmission as an arc of radius Ω over the deflection φ = q − θ_p."""
    b.polyline("lever", [(0, 0), rotate(theta_p, (Omega, 0))],
               "the lever chute, length Omega, at the angle motor's angle theta_p")
    b.points("pivot", [rotate(theta_p, (delta, 0))], "the lever pivot at delta = n theta_s")
    b.polyline("spring", [rotate(theta_p + (q - theta_p) * k / (SPRING_POINTS - 1),
                                 (Omega, 0)) for k in range(SPRING_POINTS)],
               "the elastic transmission: an arc over the deflection phi = q - theta_p")
    b.polyline("link_undeflected", [(0, 0), rotate(theta_p, (DRAWN_LINK * Omega, 0))],
               "the link without deflection: at theta_p")
    b.polyline("link", [(0, 0), rotate(q, (DRAWN_LINK * Omega, 0))], "the link at q",
               undeflected="link_undeflected")
