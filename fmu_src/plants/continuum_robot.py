"""Three-section planar extensible continuum arm (OCTARM VI class), [octarm_mfvsc] section 2A, eq. 1–17.

Each section i is a straight chord of length s_i from its base to a rigid rod of length l that
joins the ends of its two actuators (pneumatic muscles 1 and 2, springs k1i, k2i, dampers c1i,
c2i, rest length s0i); θ_i is the rod's bend relative to the previous rod, so section i + 1
extends along the direction φ_i = θ_1 + … + θ_i (φ_0 = 0). A lumped mass m_i sits at the centre
of rod i, at (eq. 1–3; n3 = z along the undeflected arm, n1 = x across)

    p_1 = s_1 e(0),  p_2 = p_1 + s_2 e(φ_1),  p_3 = p_2 + s_3 e(φ_2),   e(φ) = (sin φ, cos φ).

Energies, derived from these positions rather than transcribed:

    T = Σ_i ½ m_i |p_i'|² + ½ I_i φ_i'²                              (eq. 4)
    V = −g Σ_i m_i z_i + ½ Σ_i [k1i (s_i + (l/2) θ_i − s0i)² + k2i (s_i − (l/2) θ_i − s0i)²]
    D = ½ Σ_i [c1i (s_i' + (l/2) θ_i')² + c2i (s_i' − (l/2) θ_i')²]

Gravity acts along +z (eq. 5 is −m g z: the arm hangs from its base). Generalized forces by
virtual work of the force model behind eq. (7)–(12) and F_coeff (eq. 14): the actuator pair of
section i pushes mass i along its section, (F1i + F2i) e(φ_{i−1}), and turns rod i with the couple
(l/2)(F1i − F2i): Q = Σ_i (∂p_i/∂q)ᵀ (F1i + F2i) e(φ_{i−1}) + (∂φ_i/∂q)ᵀ (l/2)(F1i − F2i).

Reading of the OCR (recorded in docs/plants/continuum_robot.md and tested): "(1/2)" in eq. 5, 6,
10–12, 14 and 17 is (l/2); actuator 2's elongation is s_i − (l/2) θ_i − s0i, as in G(q) (eq. 17),
where the printed eq. (5) and (6) repeat "+"; the rod inertias turn with the absolute angles
φ_i, as the inertia matrix (eq. 15) shows, where eq. (4) prints I_2 (θ_1'² + θ_2'²).

The paper gives no numbers: the defaults are plausible for a pneumatic arm of OCTARM's size (see
the parameter table in docs/plants/continuum_robot.md). Build option ``inputs``: "actuators"
(default) takes the six forces F11, F21, F12, F22, F13, F23 in F_coeff's column order;
"sum_difference" takes F_sum_i = F1i + F2i and F_diff_i = F1i − F2i, which a decentralized
controller (one PD per coordinate) can drive one to one.
"""

from __future__ import annotations

import casadi as ca

from fmu_src.model.lagrange import PlantBuilder, PlantModel

DESCRIPTION = "Three-section planar extensible continuum robot (OCTARM VI class) [octarm_mfvsc]"
INPUTS = ("actuators", "sum_difference")

#: Per-section defaults (base, middle, tip): value, unit, description.
SECTION_DEFAULTS = {
    "m": ((0.60, 0.40, 0.25), "kg", "lumped mass at the centre of rod {i}"),
    "I": ((3.2e-4, 2.1e-4, 1.3e-4), "kg.m2", "inertia of rod {i} about its centre, m{i} l^2/12"),
    "s0": ((0.30, 0.28, 0.26), "m", "rest length of the actuators of section {i}"),
    "k1": ((800.0, 600.0, 400.0), "N/m", "stiffness of actuator 1 of section {i}"),
    "k2": ((800.0, 600.0, 400.0), "N/m", "stiffness of actuator 2 of section {i}"),
    "c1": ((8.0, 6.0, 4.0), "N.s/m", "damping of actuator 1 of section {i}"),
    "c2": ((8.0, 6.0, 4.0), "N.s/m", "damping of actuator 2 of section {i}"),
}


def _direction(phi):
    """Unit vector (x, z) at angle phi from the z axis (n3), shape (2,)."""
    return ca.vertcat(ca.sin(phi), ca.cos(phi))


def _geometry(b: PlantBuilder, centres, phi, l) -> None:
    """Drawn with x = n1 and y = −n3 (up: the arm hangs down). Each section is the straight
    chord its kinematics define, from the previous rod's centre to rod i's (the backbone);
    rod i (rod 0: the base plate) is perpendicular to e(φ_i), actuator 1 joins the rods'
    ends on the side that a positive bend θ_i lengthens (to first order its length is
    s_i + (l/2) θ_i, as in V), actuator 2 the other ends."""
    def drawn(v):  # (n1, n3) -> (x, y)
        return ca.vertcat(v[0], -v[1])

    centres = [ca.SX.zeros(2)] + list(centres)
    across = [ca.vertcat(-ca.cos(f), ca.sin(f)) * (l / 2) for f in phi]  # to actuator 1
    b.polyline("backbone", [drawn(c) for c in centres],
               "the sections' chords from the base through the rod centres")
    for i, (c, a) in enumerate(zip(centres, across)):
        b.polyline(f"rod{i}", [drawn(c - a), drawn(c + a)],
                   "the base plate" if i == 0 else f"rod {i}, length l")
    for side, sign in (("actuator1", 1), ("actuator2", -1)):
        b.polyline(side, [drawn(c + sign * a) for c, a in zip(centres, across)],
                   f"actuator {side[-1]} of each section, rod end to rod end")
    b.points("masses", [drawn(c) for c in centres[1:]], "the lumped masses m1..m3")


def build(inputs: str = "actuators") -> PlantModel:
    """Derive the plant; ``inputs`` in INPUTS (see the module docstring)."""
    if inputs not in INPUTS:
        raise ValueError(f"continuum_robot: inputs must be one of {INPUTS}, got {inputs!r}")
    b = PlantBuilder("continuum_robot", DESCRIPTION)
    prm = {key: [b.parameter(f"{key}{i + 1}", values[i], unit, text.format(i=i + 1),
                             positive=key in ("m", "I", "s0"), lower=0.0)
                 for i in range(3)]
           for key, (values, unit, text) in SECTION_DEFAULTS.items()}
    l = b.parameter("l", 0.08, "m", "length of the rods joining each section's two actuators",
                    positive=True)
    g = b.parameter("g", 9.81, "m/s2", "gravitational acceleration, along +z", lower=0.0)
    s = [b.coordinate(f"s{i + 1}", "m", f"length of section {i + 1}") for i in range(3)]
    th = [b.coordinate(f"theta{i + 1}", "rad", f"bend of rod {i + 1} relative to rod {i}")
          for i in range(3)]
    coords = s + th
    q = ca.vertcat(*[c.pos for c in coords])
    qd = ca.vertcat(*[c.vel for c in coords])

    phi = [th[0].pos, th[0].pos + th[1].pos, th[0].pos + th[1].pos + th[2].pos]
    axis = [_direction(0), _direction(phi[0]), _direction(phi[1])]  # section i's direction
    p, base = [], ca.SX.zeros(2)
    for i in range(3):
        base = base + s[i].pos * axis[i]
        p.append(base)
    vel = [ca.jtimes(pi, q, qd) for pi in p]
    phid = [ca.jtimes(f, q, qd) for f in phi]
    m, I = prm["m"], prm["I"]
    b.T = sum(0.5 * m[i] * ca.sumsqr(vel[i]) + 0.5 * I[i] * phid[i] ** 2 for i in range(3))
    stretch = [(s[i].pos + l / 2 * th[i].pos - prm["s0"][i],
                s[i].pos - l / 2 * th[i].pos - prm["s0"][i]) for i in range(3)]
    rate = [(s[i].vel + l / 2 * th[i].vel, s[i].vel - l / 2 * th[i].vel) for i in range(3)]
    b.V = sum(-g * m[i] * p[i][1] + 0.5 * prm["k1"][i] * stretch[i][0] ** 2
              + 0.5 * prm["k2"][i] * stretch[i][1] ** 2 for i in range(3))
    b.D = sum(0.5 * prm["c1"][i] * rate[i][0] ** 2 + 0.5 * prm["c2"][i] * rate[i][1] ** 2
              for i in range(3))

    if inputs == "actuators":
        F = [(b.input(f"F1{i + 1}", "N", f"force of actuator 1 of section {i + 1}"),
              b.input(f"F2{i + 1}", "N", f"force of actuator 2 of section {i + 1}"))
             for i in range(3)]
        pair = [(F1 + F2, F1 - F2) for F1, F2 in F]
    else:
        pair = [(b.input(f"F_sum{i + 1}", "N", f"F1{i + 1} + F2{i + 1}: extends section {i + 1}"),
                 b.input(f"F_diff{i + 1}", "N", f"F1{i + 1} - F2{i + 1}: bends rod {i + 1}"))
                for i in range(3)]
    dist = [b.disturbance(f"d_{c.name}", "N" if c.unit == "m" else "N.m",
                          f"disturbance generalized force on {c.name}") for c in coords]
    Q = ca.vertcat(*dist)
    for i, (total, difference) in enumerate(pair):
        Q += ca.jacobian(p[i], q).T @ (total * axis[i])
        Q += ca.jacobian(phi[i], q).T * (l / 2 * difference)
    b.Q = Q

    for c in coords:
        b.output(c.name, c.pos, c.unit, c.description)
    for c in coords:
        b.output(f"{c.name}_dot", c.vel, c.rate_unit, f"rate of {c.name}")
    for i in range(3):
        b.output(f"tip{i + 1}_x", p[i][0], "m", f"x (n1) of the centre of rod {i + 1}")
        b.output(f"tip{i + 1}_z", p[i][1], "m", f"z (n3, down) of the centre of rod {i + 1}")
    for i in range(3):
        b.limit(f"s{i + 1}", s[i].pos, 0.5 * prm["s0"][i], 1.5 * prm["s0"][i], "warning",
                "outside the pneumatic sections' working range 0.5 .. 1.5 s0")
        b.limit(f"s{i + 1} > 0", s[i].pos, 1e-3 * prm["s0"][i], ca.inf, "error",
                "a section length must stay positive: the mass matrix is singular at s = 0")
    b.solver = {"method": "rk4", "step": 5e-4}
    _geometry(b, p, [0] + phi, l)
    return b.derive(initial_state={f"s{i + 1}": SECTION_DEFAULTS["s0"][0][i] for i in range(3)})
