"""The experiment and every controller value of [octarm_mfvsc] that the document leaves out,
computed by the rules of docs/controllers/octarm_mfvsc.md (one place, so tests and the
experiment files cannot drift apart). Units per coordinate: (s1, s2, s3) in m, (θ1, θ2, θ3) in rad.

Run ``python tests/octarm_design.py`` to print the values the experiment files carry.
"""

from __future__ import annotations

import numpy as np

from octarm_model import ArmModel, linearization_at_hold, plant_values
from octarm_reference import (H, MFVSC, PD, PDFLC, StepReference, gaussian_basis, grid_basis)

# --- the experiment (chosen: the document gives no trajectory, load, uncertainty or duration) ---
START = np.array([0.30, 0.28, 0.26, 0.0, 0.0, 0.0])  # the plant's default initial pose, at rest
STEP = np.array([0.02, 0.02, 0.02, 0.3, -0.2, 0.1])  # as examples/continuum_pd.toml
STEP_TIME = 0.5      # s
LOAD_TIME = 5.0      # s, the payload is hung on the tip (load experiment)
T_END = 10.0         # s
PAYLOAD = 0.1        # kg at the centre of rod 3 (40 % of m3)
UNCERTAINTY = 0.2    # the true masses and rod inertias are 20 % above the model's
TARGET = START + STEP

# --- published values, [octarm_mfvsc] abstract and conclusion ---
PUBLISHED = {"overshoot": 1.0, "rise_time": 0.9, "steady_state_error": 1.6e-8,
             "rms_error": 4.8e-8}

#: Sliding-surface slope: on S = 0 the error obeys ė = −λ e, a first-order response whose
#: 10–90 % rise time is ln 9 / λ; λ is set from the published 0.9 s (the only performance
#: value the document gives).
LAMBDA = np.full(6, np.log(9.0) / PUBLISHED["rise_time"])

RULES = np.array([-1.0, -0.5, 0.0, 0.5, 1.0])     # fuzzy gain: rule centres / s_range
THETA_SHAPE = np.array([-1.0, -1.0, 0.0, 1.0, 1.0])  # θ(0) / K: a smooth K sgn(S)
PD_RHO, PD_ZETA = 3.0, 1.0


def reference() -> StepReference:
    return StepReference(START.copy(), STEP.copy(), STEP_TIME)


def uncertain_values(values: dict | None = None) -> dict:
    """The true plant of the uncertainty variant: m_i, I_i × (1 + UNCERTAINTY)."""
    values = dict(plant_values() if values is None else values)
    for i in (1, 2, 3):
        values[f"m{i}"] *= 1 + UNCERTAINTY
        values[f"I{i}"] *= 1 + UNCERTAINTY
    return values


def deltas(values: dict | None = None) -> dict:
    """The uncertainty variant as the plant FMU's ``delta.*`` parameters (true − nominal)."""
    values = dict(plant_values() if values is None else values)
    true = uncertain_values(values)
    return {f"delta.{k}": true[k] - values[k] for k in true if true[k] != values[k]}


def load_forces(q, mass: float = PAYLOAD, g: float = 9.81) -> np.ndarray:
    """Generalized forces (6,) of a point mass at the centre of rod 3 (gravity along +z):
    J3(q)ᵀ (0, mass g) with J3 the Jacobian of eq. (3)'s z coordinate."""
    s1, s2, s3, t1, t2, _ = q
    dz = np.array([1.0, np.cos(t1), np.cos(t1 + t2), -s2 * np.sin(t1) - s3 * np.sin(t1 + t2),
                   -s3 * np.sin(t1 + t2), 0.0])
    return mass * g * dz


def pd_gains(values: dict | None = None, rho: float = PD_RHO, zeta: float = PD_ZETA):
    """Kp, Kv (6,) per coordinate: coordinate i alone, as the diagonal of the linearization at
    the start pose with the holding forces, M_ii s² + D_ii s + K_ii, closed by Kp + Kv s to a
    pole pair at ω_i = ρ √(K_ii/M_ii) with damping ζ: Kp = (ρ² − 1) K_ii,
    Kv = 2 ζ ρ √(K_ii M_ii) − D_ii."""
    lin = linearization_at_hold(plant_values() if values is None else values, START)
    M, K, D = (np.diag(lin[k]) for k in ("M0", "K0", "D0"))
    return (rho ** 2 - 1) * K, 2 * zeta * rho * np.sqrt(K * M) - D


def acceleration_bounds(values: dict | None = None, h: float = H) -> np.ndarray:
    """|Δq''| (5, 6) that the model errors cause, the rows being: the uncertainty at rest at the
    start and at the target pose, M_true⁻¹ (N̂ − N_true); the payload at the target pose,
    M̂⁻¹ J3ᵀ (0, m g); the inertia error on the nominal acceleration command, λ² |Δq| · u/(1 + u);
    the zero-order hold: the spring forces change by K0 q' h/2 on average over a held step,
    ½ h |M0⁻¹ K0| λ |Δq| at the nominal peak speed λ |Δq|."""
    values = plant_values() if values is None else values
    nominal, true = ArmModel(values), ArmModel(uncertain_values(values))
    rest = np.zeros(6)
    rows = [np.linalg.solve(true.M(q), nominal.N(q, rest) - true.N(q, rest))
            for q in (START, TARGET)]
    rows.append(np.linalg.solve(nominal.M(TARGET), load_forces(TARGET, g=values["g"])))
    rows.append(LAMBDA ** 2 * np.abs(STEP) * UNCERTAINTY / (1 + UNCERTAINTY))
    lin = linearization_at_hold(values, START)
    rows.append(h / 2 * np.abs(np.linalg.solve(lin["M0"], lin["K0"])) @ (LAMBDA * np.abs(STEP)))
    return np.abs(np.array(rows))


def switching_gain(values: dict | None = None, margin: float = 1.5) -> np.ndarray:
    """K (6,) [m/s², rad/s²] of eq. (39)/(49): ``margin`` × the largest acceleration error."""
    return margin * acceleration_bounds(values).max(axis=0)


def unit_slope() -> float:
    """dK/dS at S = 0 of θ(0)ᵀζ(S) for K = 1 and s_range = 1."""
    widths = np.full(len(RULES), 0.5)
    eps = 1e-6
    return float((gaussian_basis(eps, RULES, widths) - gaussian_basis(-eps, RULES, widths))
                 @ THETA_SHAPE / (2 * eps))


def fuzzy_gain_design(K: np.ndarray, h: float = H, lam: np.ndarray = LAMBDA) -> dict:
    """The fuzzy switching gain (eq. 73–78) from K:

    * θ(0) = K (−1, −1, 0, 1, 1), |θ| ≤ θ_max = 2 K (projection);
    * s_range such that the slope of K(S) with |θ| = θ_max stays 1/(2h) (a monotone 2 ms
      S-loop): s_range = 4 h K · unit_slope / K … = 4 h unit_slope K;
    * γ placing the adaptation's pole at −λ: the linearized loop Ṡ = −(k_s + κ) S − u,
      u' = γ |ζ(0)|² S has its slow pole at γ |ζ(0)|²/(k_s + κ) = λ, κ = θ(0)ᵀζ'(0)."""
    slope = unit_slope()
    s_range = 4 * h * slope * K
    kappa = K * slope / s_range
    zeta0 = gaussian_basis(0.0, RULES, np.full(len(RULES), 0.5))
    gamma = lam * (lam + kappa) / float(zeta0 @ zeta0)
    return {"s_range": s_range, "theta0": np.outer(K, THETA_SHAPE), "theta_max": 2 * K,
            "gamma": gamma, "kappa": kappa}


def pdflc_gamma(values: dict | None = None, lam: np.ndarray = LAMBDA) -> np.ndarray:
    """Θ adaptation gains (6,) [N/(unit·s)…]: each estimator's weight loop
    M_jj S' = −Θᵀε, Θ' = γ S ε at ω = λ, shared by the three: γ = λ² M_jj / (3 |ε(centre)|²)."""
    lin = linearization_at_hold(plant_values() if values is None else values, START)
    unit = np.array([-1.0, 0.0, 1.0])
    eps = grid_basis(0.0, 0.0, unit, np.ones(3), unit, np.ones(3))
    return lam ** 2 * np.diag(lin["M0"]) / (3 * float(eps @ eps))


def controllers(model: ArmModel, values: dict | None = None) -> dict:
    """The compared controllers with their default values, ``model`` the controller's model."""
    values = plant_values() if values is None else values
    kp, kv = pd_gains(values)
    K = switching_gain(values)
    fz = fuzzy_gain_design(K)
    return {
        "pd": PD(kp, kv),
        "pd_flc": PDFLC(model, kp, kv, LAMBDA, pdflc_gamma(values), START + STEP / 2,
                        np.abs(STEP)),
        "mfvsc_sign": MFVSC(model, LAMBDA, LAMBDA, "sign", K=K),
        "mfvsc_sat": MFVSC(model, LAMBDA, LAMBDA, "sat", K=K, phi=2 * K * H),
        "mfvsc_fuzzy": MFVSC(model, LAMBDA, LAMBDA, "fuzzy", s_range=fz["s_range"],
                             gamma=fz["gamma"], theta0=fz["theta0"], theta_max=fz["theta_max"]),
    }


if __name__ == "__main__":
    np.set_printoptions(precision=6, linewidth=120)
    kp, kv = pd_gains()
    K = switching_gain()
    fz = fuzzy_gain_design(K)
    print("lambda", LAMBDA[0])
    print("pd kp", kp, "\npd kv", kv)
    print("K", K, "\nphi", 2 * K * H)
    for key in ("s_range", "theta_max", "gamma"):
        print(key, fz[key])
    print("pd_flc gamma", pdflc_gamma())
    print("load forces at the target", load_forces(TARGET))
    print("deltas", deltas())
