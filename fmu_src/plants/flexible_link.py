"""Single flexible link on a DC motor, Hayta's thesis [hayta_thesis]: chapter 3, section 6.3, Table 6.2.

Coordinates: the hub angle ``theta`` and N assumed-mode coordinates ``q1..qN`` of a clamped-free
Euler–Bernoulli beam of length l, w(x, t) = Σ_j φ_j(x) q_j(t). The mode shapes are those of
eq. (3.26) with β_j l = λ_j the roots of cosh λ cos λ = −1 (eq. 3.25), found numerically, and
scaled to φ_j(l) = 1, so q_j is mode j's share of the tip deflection [m]. With ρA the mass per
unit length, EI = E w³ h / 12 (bending across the 2 mm width, as the thesis' code) and
ξ = x / l, the energies over the beam are

    T = ½ J_m θ'² + ½ ∫₀ˡ ρA (x θ' + w')² dx
      = ½ J_m θ'² + ½ ρA [l³ I₂ θ'² + 2 l² θ' Σ_j s_j q_j' + l Σ_jk Φ_jk q_j' q_k']
    V = ½ ∫₀ˡ EI w''² dx = ½ (EI / l³) Σ_jk K_jk q_j q_k
    D = ½ B θ'² + ½ Σ_j c_j q_j'²,   c_j = 2 δ ω_j ρA l Φ_jj,   ω_j = λ_j² √(EI / (ρA l⁴))

with the dimensionless modal integrals I₂ = ∫ ξ² dξ, s_j = ∫ ξ φ_j dξ, Φ_jk = ∫ φ_j φ_k dξ and
K_jk = ∫ φ_j'' φ_k'' dξ (derivatives in ξ) computed by Gauss–Legendre quadrature when the
plant is built; δ is the modal damping ratio of the clamped-free modes. The hub carries the
motor rotor (J_m, viscous B) driven by

    drive = "voltage":  Q_θ = K i + τ_d,   L i' = V − R i − K θ'   (eq. 6.1–6.2, K = K_e = K_t;
                        the current i is a first-order state)
    drive = "torque":   Q_θ = τ + τ_d      (the chapter 4, 5 and 7 experiments)

``hub = "coupled"`` (default) is the full Lagrangian: the beam reacts on the hub. With the
thesis' tiny rotor inertia the coupled first flexible mode is then far above the clamped-free
21.2 rad/s. ``hub = "imposed"`` is the thesis' simplified model (eq. 3.39 and 6.4): the hub's
equation is formed from the hub's own energies ½ J_m θ'², ½ B θ'² (the beam does not act on the
hub), the beam's from the full T, V, D, which gives

    J_m θ'' + B θ' = Q_θ,    ρA l Φ q'' + C q' + (EI / l³) K q = −ρA l² s θ''

i.e. q'' + 2δω q' + ω² q = (Γ/M) θ'' of eq. (3.35), Γ = −ρA l² s_j, M = ρA l Φ_jj.
Geometric stiffening (the ½ ∫ ρA w² θ'² term) and gravity (horizontal plane) are not modelled.
Parameters: Table 6.2; l also as ``l = 0.7`` in Appendix A; δ = 0.02 from eq. (7.10), where
A = [0 1; −441 −0.84] gives ω₁ = 21 rad/s and 2 δ ω₁ = 0.84.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from scipy.optimize import brentq

from fmu_src.model.geometry import rotate
from fmu_src.model.lagrange import PlantBuilder, PlantModel

DESCRIPTION = "Single flexible link on a DC motor (assumed modes), after Hayta 2013 [hayta_thesis]"
QUADRATURE_NODES = 96   # Gauss–Legendre nodes on [0, 1]: exact to round-off for λ ≤ 32
MAX_MODES = 10          # λ_10 = 29.8
DRIVES = ("voltage", "torque")
HUBS = ("coupled", "imposed")
GEOMETRY_SAMPLES = 21   # points of the drawn beam, equally spaced in x from hub to tip


def clamped_free_roots(n: int) -> np.ndarray:
    """λ_1..λ_n, the roots of cosh λ cos λ = −1, as cos λ + 1/cosh λ = 0 (bracket ((j−1)π, jπ))."""
    return np.array([brentq(lambda lam: np.cos(lam) + 1.0 / np.cosh(lam), (j - 1) * np.pi,
                            j * np.pi, xtol=1e-15, rtol=1e-15) for j in range(1, n + 1)])


def mode_shapes(lam: float, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """φ(ξ) and φ''(ξ) (in ξ) of the clamped-free mode with root λ, scaled to φ(1) = 1.

    φ ∝ cosh λξ − cos λξ − σ (sinh λξ − sin λξ), σ = (cosh λ + cos λ)/(sinh λ + sin λ), written
    with exponentials and 1 − σ formed without cancellation so large λ stays accurate."""
    sigma = (np.cosh(lam) + np.cos(lam)) / (np.sinh(lam) + np.sin(lam))
    one_minus = (np.sin(lam) - np.cos(lam) - np.exp(-lam)) / (np.sinh(lam) + np.sin(lam))

    def hyperbolic(t):  # cosh t − σ sinh t
        return 0.5 * (one_minus * np.exp(t) + (1.0 + sigma) * np.exp(-t))

    def shape(s):
        return hyperbolic(lam * s) - np.cos(lam * s) + sigma * np.sin(lam * s)

    tip = shape(1.0)
    return (shape(xi) / tip,
            lam**2 * (hyperbolic(lam * xi) + np.cos(lam * xi) - sigma * np.sin(lam * xi)) / tip)


def modal_integrals(n: int) -> dict[str, np.ndarray]:
    """Dimensionless integrals over ξ ∈ [0, 1] of the first n modes: "I2" ∫ξ², "s" ∫ξφ_j (n,),
    "Phi" ∫φ_jφ_k (n, n), "K" ∫φ_j''φ_k'' (n, n), plus the roots "lam" (n,)."""
    nodes, weights = np.polynomial.legendre.leggauss(QUADRATURE_NODES)
    xi, wq = 0.5 * (nodes + 1.0), 0.5 * weights
    lam = clamped_free_roots(n)
    phi, phi2 = (np.array(a) for a in zip(*(mode_shapes(lj, xi) for lj in lam)))
    return {"lam": lam, "I2": float(wq @ xi**2), "s": phi @ (wq * xi),
            "Phi": (phi * wq) @ phi.T, "K": (phi2 * wq) @ phi2.T}


def clamped_free_frequencies(n: int, **values: float) -> np.ndarray:
    """ω_1..ω_n [rad/s] of the clamped-free beam, λ_j² √(EI / (ρA l⁴)), at the default
    parameters (Table 6.2) or ``values`` of l, w, h, E, rho_A."""
    p = {"l": 0.7, "w": 0.002, "h": 0.0255, "E": 71e9, "rho_A": 0.1382, **values}
    EI = p["E"] * p["w"] ** 3 * p["h"] / 12
    return clamped_free_roots(n) ** 2 * np.sqrt(EI / (p["rho_A"] * p["l"] ** 4))


def _static_deflection(b, theta, q, qd, hub_force, mi, static, prm, hub):
    """Σ_h q_h over the residual modes h: with q_h'' = q_h' = 0 mode h's equation
    ρA l² s_h θ'' + (EI / l³) K_hh q_h = 0 gives q_h = −ρA l⁵ s_h θ'' / (EI K_hh), θ'' the hub's
    acceleration of the dynamic model (its mass matrix, which is constant, and forces) under
    the motor torque ``hub_force`` (τ_d is left out: outputs depend on the state only)."""
    l, EI, rhoA, J_m, B = prm
    if hub == "imposed":
        theta_dd = (hub_force - B * theta.vel) / J_m
    else:
        qdot = ca.vertcat(theta.vel, qd)
        M = ca.hessian(b.T, qdot)[0]
        forces = (ca.vertcat(hub_force, ca.SX.zeros(q.numel()))
                  - ca.gradient(b.D, qdot) - ca.gradient(b.V, ca.vertcat(theta.pos, q)))
        theta_dd = ca.solve(M, forces)[0]
    gain = sum(float(mi["s"][h] / mi["K"][h, h]) for h in static)
    return -rhoA * l**5 * gain * theta_dd / EI


def build(modes: int = 2, drive: str = "voltage", hub: str = "coupled",
          static_above: float | None = None) -> PlantModel:
    """Derive the plant with ``modes`` assumed modes (1..MAX_MODES), ``drive`` in DRIVES and
    ``hub`` in HUBS (see the module docstring). ``static_above`` [rad/s]: the modes whose
    clamped-free frequency at the default parameters exceeds it are kept quasi-statically
    (static residualization, docs/plants/flexible_link.md) instead of as coordinates."""
    if isinstance(modes, bool) or not isinstance(modes, int) or not 1 <= modes <= MAX_MODES:
        raise ValueError(f"flexible_link: modes must be an integer in 1..{MAX_MODES}, "
                         f"got {modes!r}")
    if drive not in DRIVES:
        raise ValueError(f"flexible_link: drive must be one of {DRIVES}, got {drive!r}")
    if hub not in HUBS:
        raise ValueError(f"flexible_link: hub must be one of {HUBS}, got {hub!r}")
    dynamic = modes if static_above is None else int(np.sum(
        clamped_free_frequencies(modes) <= float(static_above)))
    if dynamic < 1:
        raise ValueError(f"flexible_link: static_above = {static_above!r} rad/s keeps no mode "
                         f"dynamic; the first clamped-free mode is at "
                         f"{clamped_free_frequencies(1)[0]:.4g} rad/s")
    all_modes = modal_integrals(modes)
    static = range(dynamic, modes)
    modes = dynamic
    mi = {"I2": all_modes["I2"], "lam": all_modes["lam"][:modes], "s": all_modes["s"][:modes],
          "Phi": all_modes["Phi"][:modes, :modes], "K": all_modes["K"][:modes, :modes]}
    b = PlantBuilder("flexible_link", DESCRIPTION)
    l = b.parameter("l", 0.7, "m", "link length (Table 6.2)", positive=True)
    w = b.parameter("w", 0.002, "m", "cross-section width, the bending direction (Table 6.2)",
                    positive=True)
    h = b.parameter("h", 0.0255, "m", "cross-section height (Table 6.2)", positive=True)
    E = b.parameter("E", 71e9, "Pa", "modulus of elasticity, aluminium (Table 6.2)",
                    positive=True)
    rhoA = b.parameter("rho_A", 0.1382, "kg/m", "mass per unit length (Table 6.2)",
                       positive=True)
    delta = b.parameter("delta", 0.02, "", "modal damping ratio of the clamped-free modes "
                        "(eq. 7.10: 2 delta omega_1 = 0.84 at omega_1 = 21 rad/s)", lower=0.0)
    J_m = b.parameter("J_m", 3.2284e-6, "kg.m2", "motor rotor (hub) inertia (Table 6.2)",
                      positive=True)
    B = b.parameter("B", 3.5077e-6, "N.m.s/rad", "motor viscous friction (Table 6.2)",
                    lower=0.0)
    theta = b.coordinate("theta", "rad", "hub angle")
    qs = [b.coordinate(f"q{j + 1}", "m", f"tip deflection of clamped-free mode {j + 1}")
          for j in range(modes)]
    q, qd = ca.vertcat(*[c.pos for c in qs]), ca.vertcat(*[c.vel for c in qs])

    EI = E * w**3 * h / 12
    T_hub = 0.5 * J_m * theta.vel**2
    T_beam = 0.5 * rhoA * (l**3 * mi["I2"] * theta.vel**2
                           + 2 * l**2 * theta.vel * ca.dot(ca.DM(mi["s"]), qd)
                           + l * ca.bilin(ca.DM(mi["Phi"]), qd, qd))
    omega = [float(lj) ** 2 * ca.sqrt(EI / (rhoA * l**4)) for lj in mi["lam"]]
    c_modal = [2 * delta * omega[j] * rhoA * l * float(mi["Phi"][j, j]) for j in range(modes)]
    D_hub = 0.5 * B * theta.vel**2
    b.T = T_hub + T_beam
    b.V = 0.5 * EI / l**3 * ca.bilin(ca.DM(mi["K"]), q, q)
    b.D = D_hub + 0.5 * sum(c_modal[j] * qd[j] ** 2 for j in range(modes))
    if hub == "imposed":
        b.own_equation(theta, T=T_hub, D=D_hub)

    if drive == "voltage":
        K = b.parameter("K", 0.0274, "N.m/A", "motor constant K = K_t = K_e [N.m/A = V.s/rad] "
                        "(Table 6.2)", positive=True)
        R = b.parameter("R", 4.0, "Ohm", "armature resistance (Table 6.2)", positive=True)
        L = b.parameter("L", 2.75e-6, "H", "armature inductance (Table 6.2)", positive=True)
        V = b.input("V", "V", "motor voltage")
        i = b.first_order_state("i", "A", "armature current")
        b.rate(i, (V - R * i - K * theta.vel) / L)
        hub_torque = K * i
    else:
        hub_torque = b.input("tau", "N.m", "hub (motor) torque")
    tau_d = b.disturbance("tau_d", "N.m", "disturbance torque on the hub")
    b.Q = ca.vertcat(hub_torque + tau_d, ca.SX.zeros(modes))

    tip = ca.sum1(q)  # φ_j(l) = 1
    if static:  # residual modes at their quasi-static deflection under the hub's acceleration
        if drive != "voltage":
            raise ValueError("flexible_link: static_above needs drive = 'voltage' (the static "
                             "deflection follows the hub torque, a state only there: outputs "
                             "are functions of the state)")
        tip += _static_deflection(b, theta, q, qd, hub_torque, all_modes, static,
                                  (l, EI, rhoA, J_m, B), hub)
    b.output("theta", theta.pos, "rad", "hub angle")
    b.output("theta_dot", theta.vel, "rad/s", "hub angular velocity")
    b.output("tip_deflection", tip, "m", "elastic tip deflection w(l)")
    b.output("tip_position", l * theta.pos + tip, "m",
             "tip arc position l theta + w(l) (C = [l 0 1 0] of eq. 3.39)")
    for j, c in enumerate(qs):
        b.output(c.name, c.pos, "m", f"modal coordinate {j + 1} (its tip deflection)")
        b.output(f"{c.name}_dot", c.vel, "m/s", f"rate of modal coordinate {j + 1}")
    if drive == "voltage":
        b.output("current", i, "A", "armature current")
    b.limit("tip_deflection", tip, -0.1 * l, 0.1 * l, "warning",
            "beyond the small-deflection range |w(l)| <= 0.1 l of the linear beam model")
    # adaptive steps (solver.tolerance, docs/solvers.md) of at most the fixed step that gives
    # 1e-6 relative accuracy against scipy Radau with N = 2 (docs/plants/flexible_link.md);
    # with solver.tolerance = 0 (fixed sub-steps) more modes need solver.step ∝ (λ_2 / λ_N)²
    # (voltage drive: stiff, L/R = 0.69 µs, RK4 would need > 1000 sub-steps; torque drive: RK4's
    # order-3 estimate gives 2e-5 with 6 modes at this tolerance, Radau's 1e-6)
    b.solver = {"method": "radau_iia", "step": 5e-4, "tolerance": 1e-6}
    _geometry(b, l, theta.pos, q, mi["lam"])
    return b.derive()


def _geometry(b: PlantBuilder, l, theta, q, lam) -> None:
    """The beam in the horizontal plane of the hub (z: the hub axis), from the hub's angle
    theta and w(x) = Σ_j φ_j(x / l) q_j sampled at GEOMETRY_SAMPLES points x = 0 … l; the
    last point is the tip, w(l) = tip_deflection."""
    xi = np.linspace(0.0, 1.0, GEOMETRY_SAMPLES)
    shapes = ca.DM(np.array([mode_shapes(lj, xi)[0] for lj in lam]).T)  # (samples, modes)
    w = ca.mtimes(shapes, q)
    b.points("hub", [(0, 0)], "the hub (motor axis)")
    b.polyline("beam_undeflected", [rotate(theta, (l * x, 0)) for x in xi],
               "the undeflected beam along the hub angle theta")
    b.polyline("beam", [rotate(theta, (l * x, w[k])) for k, x in enumerate(xi)],
               "the beam deflected by w(x, t) of the assumed modes",
               undeflected="beam_undeflected")
