"""Two-link serial flexible-joint arm: [pena_sfanfis] eq. (1)–(2) / (42) plus a torsional spring in
each joint, as on the Quanser 2 DOF serial flexible joint.

Links q1 (from the downward vertical) and q2 (relative to link 1) move in a vertical plane;
link i has mass m_i, length l_i, centre of mass at lc_i, inertia I_i about it, viscous friction
f_if. Motor i (rotor inertia reflected through its gear J_mi, viscous damping B_mi) turns θ_i
and drives link i through a spring of stiffness Ks_i. Rotor kinetic energy is that of its own
spin only (Spong's assumption), so the link angles have relative degree 4. T and V are formed
from the centre-of-mass kinematics:

    T = Σ_i ½ m_i |v_ci|² + ½ I_1 q1'² + ½ I_2 (q1' + q2')² + Σ_i ½ J_mi θ_i'²,
    V = g (m_1 y_c1 + m_2 y_c2) + Σ_i ½ Ks_i (q_i − θ_i)²,
    D = Σ_i ½ f_if q_i'² + ½ B_mi θ_i'²,    Q = [τ_d1, τ_d2, τ_1, τ_2].

Option ``joints="rigid"`` is the document's own setup, eq. (1)–(2) with the motors rigidly
coupled (θ_i ≡ q_i, the limit Ks → ∞): 4 states q1, q2, q1', q2', the motor inertias J_mi and
dampings B_mi acting on the joints (J_m1 adds to M11, J_m2 to M22), no spring outputs.

Option ``spring_damping=True`` adds a damper Ds_i across each spring, D += ½ Ds_i (q_i' − θ_i')²;
the link angles then have relative degree 3 (the damper couples θ_i' into q_i'').

Default parameters come from Quanser's 2 DOF serial flexible link setup (config_2dslf.m), whose
model is the same one: each flexible link a torsional spring between its harmonic drive and a
lumped end-effector (docs/plants/serial_flexible_joint.md gives each source).
"""

from __future__ import annotations

import math

import casadi as ca

from fmu_src.model.geometry import rotate
from fmu_src.model.lagrange import PlantBuilder, PlantModel

DESCRIPTION = "Two-link serial flexible-joint arm (Quanser class), after Peña et al. [pena_sfanfis]"
JOINT_RANGE = math.pi / 4  # rad, [pena_sfanfis]: q1, q2 in [-pi/4, pi/4]

# Defaults from Quanser's 2DSFL setup, config_2dslf.m (SI units; see the docs for each line).
_E_STEEL = 2.068427e11  # Pa, Young's modulus of the steel links
_IN = 0.0254            # m per inch


def _beam_stiffness(width_in: float, thickness_in: float, length: float) -> float:
    """Torsional stiffness E b t³ / (4 L) [N.m/rad] of a flexible link, as Quanser models it."""
    return _E_STEEL * width_in * _IN * (thickness_in * _IN) ** 3 / (4 * length)


KS1 = _beam_stiffness(3.0, 0.050, 0.202)     # ≈ 40.0 N.m/rad
KS2 = _beam_stiffness(1.5, 0.035, 0.20185)   # ≈ 6.86 N.m/rad
JM1 = 100**2 * 6.28e-6 + 0.00073616  # kg.m2, gear² × rotor inertia + motor fixture (drive 1)
JM2 = 50**2 * 1.03e-6 + 0.00044455   # kg.m2, same for drive 2
M1, M2 = 1.578, 0.157  # kg, end effectors of stage 1 (it carries stage 2) and stage 2
LINK = 0.202           # m, end effector distance from its axis, both stages
I2 = M2 * (44.5e-3**2 + 22.4e-3**2) / 12  # kg.m2, stage-2 end-effector block about its centre
J12 = 0.18028257 - M1 * 0.079**2  # kg.m2, stage 1 loaded with stage 2 about axis 1 (0.1704)
# I1 makes M11(q2 = 0) = m1 lc1² + m2 (l1 + lc2)² + I1 + I2 equal J12.
I1 = J12 - M1 * LINK**2 - M2 * (2 * LINK) ** 2 - I2


JOINTS = ("flexible", "rigid")


def build(spring_damping: bool = False, joints: str = "flexible") -> PlantModel:
    """Derive the plant; ``spring_damping`` adds dampers Ds1, Ds2 across the springs;
    ``joints="rigid"`` couples motor and link rigidly ([pena_sfanfis] eq. (1)–(2))."""
    if not isinstance(spring_damping, bool):
        raise TypeError(f"spring_damping must be true or false, got {spring_damping!r}")
    if joints not in JOINTS:
        raise ValueError(f"joints must be one of {list(JOINTS)}, got {joints!r}")
    rigid = joints == "rigid"
    if rigid and spring_damping:
        raise ValueError("spring_damping needs joints = \"flexible\" (rigid joints have no spring)")
    b = PlantBuilder("serial_flexible_joint", DESCRIPTION)
    m1 = b.parameter("m1", M1, "kg", "mass of link 1", positive=True)
    m2 = b.parameter("m2", M2, "kg", "mass of link 2", positive=True)
    l1 = b.parameter("l1", LINK, "m", "length of link 1 (axis 1 to axis 2)", positive=True)
    l2 = b.parameter("l2", LINK, "m", "length of link 2 (axis 2 to the tip)", positive=True)
    lc1 = b.parameter("lc1", LINK, "m", "axis 1 to the centre of mass of link 1", lower=0.0)
    lc2 = b.parameter("lc2", LINK, "m", "axis 2 to the centre of mass of link 2", lower=0.0)
    I1p = b.parameter("I1", I1, "kg.m2", "inertia of link 1 about its centre of mass",
                      lower=0.0)
    I2p = b.parameter("I2", I2, "kg.m2", "inertia of link 2 about its centre of mass",
                      lower=0.0)
    g = b.parameter("g", 9.81, "m/s2", "gravity (0: arm in a horizontal plane)", lower=0.0)
    f1 = b.parameter("f1f", 0.0, "N.m.s/rad", "viscous friction of joint 1 (link side)",
                     lower=0.0)
    f2 = b.parameter("f2f", 0.085608, "N.m.s/rad", "viscous friction of joint 2 (link side)",
                     lower=0.0)
    ks = [] if rigid else [b.parameter(f"Ks{i}", v, "N.m/rad", f"stiffness of the joint {i} "
                                       "spring", positive=True) for i, v in ((1, KS1), (2, KS2))]
    jm = [b.parameter(f"Jm{i}", v, "kg.m2", f"motor {i} inertia reflected to the joint",
                      positive=True) for i, v in ((1, JM1), (2, JM2))]
    bm = [b.parameter(f"Bm{i}", v, "N.m.s/rad", f"motor {i} viscous damping at the joint",
                      lower=0.0) for i, v in ((1, 4.0), (2, 1.5))]
    ds = [b.parameter(f"Ds{i}", v, "N.m.s/rad", f"damping across the joint {i} spring",
                      lower=0.0) for i, v in ((1, 0.1), (2, 0.01))] if spring_damping else []
    links = [b.coordinate(f"q{i}", "rad", f"link {i} angle") for i in (1, 2)]
    motors = links if rigid else [b.coordinate(f"theta{i}", "rad", f"motor {i} angle (joint "
                                               "side)") for i in (1, 2)]
    taus = [b.input(f"tau{i}", "N.m", f"motor {i} torque (joint side)") for i in (1, 2)]
    dist = [b.disturbance(f"tau_d{i}", "N.m", f"disturbance torque on link {i}")
            for i in (1, 2)]

    q = ca.vertcat(*[c.pos for c in links])
    qd = ca.vertcat(*[c.vel for c in links])
    a1, a12 = q[0], q[0] + q[1]
    centres = [ca.vertcat(lc1 * ca.sin(a1), -lc1 * ca.cos(a1)),
               ca.vertcat(l1 * ca.sin(a1) + lc2 * ca.sin(a12),
                          -l1 * ca.cos(a1) - lc2 * ca.cos(a12))]
    v1, v2 = (ca.jtimes(p, q, qd) for p in centres)
    phis = [] if rigid else [c.pos - m.pos for c, m in zip(links, motors)]
    b.T = (0.5 * m1 * ca.sumsqr(v1) + 0.5 * m2 * ca.sumsqr(v2) + 0.5 * I1p * qd[0] ** 2
           + 0.5 * I2p * (qd[0] + qd[1]) ** 2
           + sum(0.5 * j * m.vel**2 for j, m in zip(jm, motors)))
    b.V = (g * (m1 * centres[0][1] + m2 * centres[1][1])
           + sum(0.5 * k * phi**2 for k, phi in zip(ks, phis)))
    b.D = (0.5 * f1 * qd[0] ** 2 + 0.5 * f2 * qd[1] ** 2
           + sum(0.5 * bb * m.vel**2 for bb, m in zip(bm, motors))
           + sum(0.5 * d * (c.vel - m.vel) ** 2 for d, c, m in zip(ds, links, motors)))
    b.Q = ca.vertcat(*[d + t for d, t in zip(dist, taus)]) if rigid else ca.vertcat(*dist, *taus)

    coordinates = links if rigid else links + motors
    for c in coordinates:
        b.output(c.name, c.pos, "rad", c.description)
    for c in coordinates:
        b.output(f"{c.name}_dot", c.vel, "rad/s", f"{c.description} rate")
    for i, phi in enumerate(phis, 1):
        b.output(f"phi{i}", phi, "rad", f"spring {i} deflection q{i} - theta{i}")
    b.output("tip_x", l1 * ca.sin(a1) + l2 * ca.sin(a12), "m", "tip position, horizontal")
    b.output("tip_y", -l1 * ca.cos(a1) - l2 * ca.cos(a12), "m",
             "tip position, vertical (up; the base axis at 0)")
    b.controlled_outputs = ["q1", "q2"]
    for c in links:
        b.limit(c.name, c.pos, -JOINT_RANGE, JOINT_RANGE, "warning",
                "joint range of [pena_sfanfis], [-pi/4, pi/4]")
    # flexible: 4e-8 relative vs Radau over 5 s; rigid: fastest mode f2/M22 = 168 1/s
    b.solver = {"method": "rk4", "step": 5e-4 if rigid else 1.25e-4}
    _geometry(b, (l1, l2), (lc1, lc2), [c.pos for c in links], [m.pos for m in motors])
    return b.derive()


def _geometry(b: PlantBuilder, lengths, centres, q, theta) -> None:
    """Angles from the downward vertical, y up (the outputs tip_x, tip_y are the last point
    of ``links``); the undeflected arm has its links at the motor angles."""
    def chain(a1, a12):
        elbow = rotate(a1, (0, -lengths[0]))
        return [(0, 0), elbow, elbow + rotate(a12, (0, -lengths[1]))]

    b.polyline("links_undeflected", chain(theta[0], theta[0] + theta[1]),
               "the links of rigid joints: at the motor angles theta1, theta1 + theta2")
    links = chain(q[0], q[0] + q[1])
    b.polyline("links", links, "link 1 (axis 1 to axis 2) and link 2 (axis 2 to the tip)",
               undeflected="links_undeflected")
    b.points("motors", links[:2], "the joint axes with their motors")
    b.points("end_effectors", [rotate(q[0], (0, -centres[0])),
                               links[1] + rotate(q[0] + q[1], (0, -centres[1]))],
             "the lumped end-effector masses at lc1 and lc2")
