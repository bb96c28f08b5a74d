"""Single-link flexible joint (Spong model), [zhang_adsc] eq. (1)–(2), section 4.

A link (inertia I, gravity torque MgL sin q) is driven by a rotor (inertia J) through a torsional
spring of stiffness K:

    T = ½ I q'² + ½ J qm'²,    V = ½ K (q − qm)² + MgL (1 − cos q),
    Q = [Δ1, u + Δ2].

With I = J = 1 the disturbance torques ``delta1``, ``delta2`` are the Δ1, Δ2 of [zhang_adsc], which enter
its eq. (2) as accelerations. Parameters and x(0) = [0.1, 0, 0, 0] are [zhang_adsc], section 4.
"""

from __future__ import annotations

import casadi as ca

from fmu_src.model.geometry import rotate
from fmu_src.model.lagrange import PlantBuilder, PlantModel

DESCRIPTION = "Single-link flexible joint robot (Spong), after Zhang & Zhao 2025 [zhang_adsc]"
DRAWN_LENGTH = 1.0  # m: the model has no link length; the drawing's link is this long


def build(**options) -> PlantModel:
    """Derive the plant. No build options."""
    if options:
        raise TypeError(f"flexible_joint takes no build options, got {sorted(options)}")
    b = PlantBuilder("flexible_joint", DESCRIPTION)
    I = b.parameter("I", 1.0, "kg.m2", "link inertia about the joint axis", positive=True)
    J = b.parameter("J", 1.0, "kg.m2", "rotor inertia", positive=True)
    MgL = b.parameter("MgL", 5.0, "N.m", "link mass x gravity x distance to centre of mass",
                      lower=0.0)
    K = b.parameter("K", 40.0, "N.m/rad", "joint stiffness", positive=True)
    q = b.coordinate("q", "rad", "link angle")
    qm = b.coordinate("qm", "rad", "rotor angle")
    u = b.input("u", "N.m", "motor torque")
    d1 = b.disturbance("delta1", "N.m", "disturbance torque on the link")
    d2 = b.disturbance("delta2", "N.m", "disturbance torque on the rotor")

    b.T = 0.5 * I * q.vel**2 + 0.5 * J * qm.vel**2
    b.V = 0.5 * K * (q.pos - qm.pos) ** 2 + MgL * (1 - ca.cos(q.pos))
    b.Q = ca.vertcat(d1, u + d2)

    b.output("q", q.pos, "rad", "link angle")
    b.output("q_dot", q.vel, "rad/s", "link angular velocity")
    b.output("qm", qm.pos, "rad", "rotor angle")
    b.output("qm_dot", qm.vel, "rad/s", "rotor angular velocity")
    b.solver = {"method": "rk4", "step": 1e-3}  # 3.6e-10 relative error vs Radau over 5 s
    _geometry(b, q, qm)
    return b.derive(initial_state={"q": 0.1})


def _geometry(b: PlantBuilder, q, qm) -> None:
    """Angles from the downward vertical (the link hangs at q = 0), y up; the link is drawn
    DRAWN_LENGTH long, the rotor as an arm of a quarter of it."""
    down = (0.0, -DRAWN_LENGTH)
    b.points("axis", [(0, 0)], "joint axis (link and rotor)")
    b.polyline("rotor", [(0, 0), rotate(qm.pos, (0.0, -DRAWN_LENGTH / 4))],
               "rotor arm at the rotor angle qm")
    b.polyline("link_undeflected", [(0, 0), rotate(qm.pos, down)],
               "the link of a rigid joint: at the rotor angle qm")
    b.polyline("link", [(0, 0), rotate(q.pos, down)], "the link at its angle q",
               undeflected="link_undeflected")
