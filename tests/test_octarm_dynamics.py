"""[octarm_mfvsc] eq. (1)–(17) against the continuum_robot plant, the actuator mapping
(eq. 14 inverted by hand) and the linearization behind the PD gain rule.

The document's model is re-derived by sympy from its own energies (tests/octarm_model.py), so
these checks do not replay the plant's CasADi derivation.
"""

import casadi as ca
import numpy as np
import pytest
import sympy as sp
from scipy.linalg import expm

from fmu_src.model.linearize import linearize
from fmu_src.plants import load_plant
from octarm_design import START, pd_gains
from octarm_model import ArmModel, derive, linearization_at_hold, plant_values

rng = np.random.default_rng(20260317)
H = 0.002


@pytest.fixture(scope="module")
def plant():
    return load_plant("continuum_robot")


def random_values(plant):
    return {prm.name: prm.value * rng.uniform(0.5, 2.0) for prm in plant.parameters
            if not prm.name.endswith("_0")}


def test_the_documents_equations_give_the_plants_M_N_and_F_coeff(plant):
    """M, C q' + D_f + G and F_coeff of the sympy derivation from eq. (1)-(6), (14) equal the
    plant's M, c + ∂D/∂q' + G and ∂Q/∂u at random states and parameters."""
    B = ca.Function("B", [plant.x, plant.p], [ca.jacobian(plant.Q, plant.u)])
    parts = [plant.function(k) for k in ("M", "c", "G", "D")]
    for _ in range(4):
        values = random_values(plant)
        arm = ArmModel(values)
        p = [values.get(prm.name, prm.value) for prm in plant.parameters]
        for _ in range(5):
            x = np.r_[rng.uniform(0.15, 0.45, 3), rng.uniform(-1.2, 1.2, 3), rng.normal(size=6)]
            q, qd = x[:6], x[6:]
            M, c, G, D = (np.array(f(x, p)) for f in parts)
            np.testing.assert_allclose(arm.M(q), M, rtol=1e-12, atol=1e-14)
            np.testing.assert_allclose(arm.N(q, qd), (c + G + D).ravel(), rtol=1e-11,
                                       atol=1e-11)
            np.testing.assert_allclose(arm.F_coeff(q), np.array(B(x, p)), atol=1e-15)


def test_G_of_the_reading_is_eq_17_exactly_and_the_printed_eq_5_is_not():
    e = derive("plant")
    (s1, s2, s3, t1, t2, t3), p = e["q"], e["p"]
    h = p["l"] / 2
    m1, m2, m3, g = p["m1"], p["m2"], p["m3"], p["g"]
    a1 = [s + h * t - p[f"s0{i}"] for i, (s, t) in enumerate(zip((s1, s2, s3), (t1, t2, t3)), 1)]
    a2 = [s - h * t - p[f"s0{i}"] for i, (s, t) in enumerate(zip((s1, s2, s3), (t1, t2, t3)), 1)]
    k1 = [p[f"k1{i}"] for i in (1, 2, 3)]
    k2 = [p[f"k2{i}"] for i in (1, 2, 3)]
    eq17 = sp.Matrix([   # eq. (17) as printed, "(1/2)" read as l/2
        -m1 * g - m2 * g + k1[0] * a1[0] + k2[0] * a2[0] - m3 * g,
        -m2 * g * sp.cos(t1) + k1[1] * a1[1] + k2[1] * a2[1] - m3 * g * sp.cos(t1),
        -m3 * g * sp.cos(t1 + t2) + k1[2] * a1[2] + k2[2] * a2[2],
        m2 * s2 * g * sp.sin(t1) + m3 * s3 * g * sp.sin(t1 + t2) + m3 * s2 * g * sp.sin(t1)
        + k1[0] * a1[0] * h - k2[0] * a2[0] * h,
        m3 * s3 * g * sp.sin(t1 + t2) + k1[1] * a1[1] * h - k2[1] * a2[1] * h,
        k1[2] * a1[2] * h - k2[2] * a2[2] * h])
    assert sp.simplify(e["G"] - eq17) == sp.zeros(6, 1)
    printed = derive("printed")["G"]
    assert sp.simplify(printed - eq17) != sp.zeros(6, 1)


def _coefficient(expr, *monomial):
    return sp.Poly(sp.expand(expr), *derive("plant")["qd"]).coeff_monomial(sp.Mul(*monomial))


def test_the_legible_entries_of_eq_16_are_the_unique_terms_of_c_and_the_damping():
    """c(q, q') = C q' is unique as a polynomial in q'; eq. (16)'s legible entries are
    coefficients of its monomials. The damping entries follow the reading (actuator 2 with
    −(l/2)θ): eq. (16)'s (6, 3) entry "(1/2)(c13 − c23)" agrees, its (1, 4) and (3, 6) entries
    "(1/2)(c11 + c21)", "(1/2)(c13 + c23)" are the printed "+" of eq. (6) — and make the printed
    damping matrix unsymmetric, which a Rayleigh function's Hessian cannot be."""
    e = derive("plant")
    (s1, s2, s3, t1, t2, t3), (s1d, s2d, s3d, t1d, t2d, t3d), p = e["q"], e["qd"], e["p"]
    m2, m3, h = p["m2"], p["m3"], p["l"] / 2
    c = e["C"] * sp.Matrix(e["qd"])
    zero = sp.simplify
    assert zero(_coefficient(c[0], s2d, t1d) + 2 * (m2 + m3) * sp.sin(t1)) == 0      # C(1,2)
    assert zero(_coefficient(c[0], s3d, t1d) + 2 * m3 * sp.sin(t1 + t2)) == 0        # C(1,3)
    assert zero(_coefficient(c[0], s3d, t2d) + 2 * m3 * sp.sin(t1 + t2)) == 0
    assert zero(_coefficient(c[0], t1d, t1d) + (m2 + m3) * s2 * sp.cos(t1)            # C(1,4)
                + m3 * s3 * sp.cos(t1 + t2)) == 0
    assert zero(_coefficient(c[1], s3d, t1d) + 2 * m3 * sp.sin(t2)) == 0             # C(2,3)
    assert zero(_coefficient(c[2], s2d, t1d) - 2 * m3 * sp.sin(t2)) == 0             # C(3,2)
    Dm = e["Df"].jacobian(sp.Matrix(e["qd"]))
    assert Dm == Dm.T
    assert zero(Dm[0, 0] - p["c11"] - p["c21"]) == 0                                  # C(1,1)
    assert zero(Dm[3, 3] - h ** 2 * (p["c11"] + p["c21"])) == 0                       # "(1²/4)"
    assert zero(Dm[5, 2] - h * (p["c13"] - p["c23"])) == 0                            # C(6,3)
    assert zero(Dm[0, 3] - h * (p["c11"] - p["c21"])) == 0       # printed: h (c11 + c21)
    printed = derive("printed")["Df"].jacobian(sp.Matrix(e["qd"]))
    assert zero(printed[0, 3] - h * (p["c11"] + p["c21"])) == 0


def test_the_printed_eq_4_drops_the_rod_couplings_that_eq_15_prints():
    """Eq. (4) as printed, ½ I2 (θ1'² + θ2'²), gives a diagonal rotational inertia; eq. (15)
    prints D(6,4) = D(6,5) = I3, which only the absolute-angle reading ½ I2 (θ1' + θ2')² has."""
    read, printed = derive("plant"), derive("printed")
    p = read["p"]
    diff = sp.simplify(read["M"] - printed["M"])
    want = sp.zeros(6, 6)
    want[3, 4] = want[4, 3] = p["I2"] + p["I3"]
    want[3, 5] = want[5, 3] = want[4, 5] = want[5, 4] = p["I3"]
    assert diff == want
    assert read["M"][5, 3] == read["M"][5, 4] == read["M"][5, 5] == p["I3"]


def actuator_forces_by_hand(q, Q, l):
    """F_coeff(q)⁻¹ Q by back substitution in the section pairs (Σ_i = F1i + F2i,
    Δ_i = F1i − F2i): eq. (9), (8), (7) give Σ3, Σ2, Σ1; eq. (12), (11), (10) give Δ3, Δ2, Δ1."""
    s2, t1, t2 = q[1], q[3], q[4]
    h = l / 2
    S3 = Q[2]
    S2 = Q[1] - np.cos(t2) * S3
    S1 = Q[0] - np.cos(t1) * S2 - np.cos(t1 + t2) * S3
    D3 = Q[5] / h
    D2 = Q[4] / h - D3
    D1 = (Q[3] - s2 * np.sin(t2) * S3) / h - D2 - D3
    return np.array([(S1 + D1) / 2, (S1 - D1) / 2, (S2 + D2) / 2, (S2 - D2) / 2,
                     (S3 + D3) / 2, (S3 - D3) / 2])


def test_the_actuator_mapping_inverts_the_plants_input_matrix(plant):
    """τ = F_coeff(q)⁻¹ Q: the hand back-substitution against the plant's ∂Q/∂u; det = l³ at
    every pose (never singular)."""
    B = ca.Function("B", [plant.x, plant.p], [ca.jacobian(plant.Q, plant.u)])
    for _ in range(30):
        values = random_values(plant)
        p = [values.get(prm.name, prm.value) for prm in plant.parameters]
        x = np.r_[rng.uniform(0.15, 0.45, 3), rng.uniform(-3, 3, 3), np.zeros(6)]
        F = np.array(B(x, p))
        Q = rng.normal(size=6) * [10, 10, 10, 1, 1, 1]
        tau = actuator_forces_by_hand(x[:6], Q, values["l"])
        np.testing.assert_allclose(F @ tau, Q, rtol=1e-10, atol=1e-10)
        assert np.linalg.det(F) == pytest.approx(values["l"] ** 3, rel=1e-9)


def test_the_linearization_at_the_start_pose_with_the_holding_forces(plant):
    """The plant's Jacobian linearization at the start pose with τ0 = F_coeff⁻¹ G (an
    equilibrium) has the poles of the sympy M0 s² + D0 s + K0; K0 holds the holding forces'
    own stiffness ∂(F_coeff τ0)/∂q (K0[3,4] = 1.324 ≠ K0[4,3] = 0.638, not symmetric)."""
    lin = linearization_at_hold(plant_values(plant), START)
    x0 = np.r_[START, np.zeros(6)]
    Bq = ca.Function("B", [plant.x, plant.p], [ca.jacobian(plant.Q, plant.u)])
    assert np.abs(np.array(plant.function("rhs")(x0, lin["tau0"], np.zeros(6),
                                                 plant.parameter_values))).max() < 1e-12
    np.testing.assert_allclose(np.array(Bq(x0, plant.parameter_values)) @ lin["tau0"],
                               np.array(plant.function("G")(x0, plant.parameter_values)).ravel(),
                               atol=1e-12)
    ss = linearize(plant, x0, lin["tau0"])
    M0, K0, D0 = lin["M0"], lin["K0"], lin["D0"]
    A = np.block([[np.zeros((6, 6)), np.eye(6)],
                  [-np.linalg.solve(M0, K0), -np.linalg.solve(M0, D0)]])
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(ss.A)),
                               np.sort_complex(np.linalg.eigvals(A)), rtol=1e-9)
    assert K0[3, 4] == pytest.approx(1.3243, abs=1e-4)
    assert K0[4, 3] == pytest.approx(0.6377, abs=1e-4)
    np.testing.assert_allclose(np.sort(np.abs(np.linalg.eigvals(A)))[::2],
                               [6.774, 21.655, 28.154, 63.246, 89.855, 99.858], atol=2e-3)


def test_the_pd_gain_rule_and_its_2ms_loop_at_the_start_pose(plant):
    """Kp = (ρ² − 1) K_ii, Kv = 2ζρ√(K_ii M_ii) − D_ii (ρ = 3, ζ = 1): by hand from the
    diagonal; the coupled linearized loop (PD in generalized forces, actuator mapping, ZOH at
    2 ms, scipy expm) is stable; the diagonal design leaves the coupled modes underdamped —
    ζ ≈ 0.69 (lengths, 87 rad/s) and ζ ≈ 0.76 (bends 1–2, 21 rad/s) — the PD's oscillation."""
    kp, kv = pd_gains()
    v = plant_values(plant)
    m1, m2, m3, g, h = v["m1"], v["m2"], v["m3"], v["g"], v["l"] / 2
    s1, s2, s3 = START[:3]
    k = [v[f"k1{i}"] + v[f"k2{i}"] for i in (1, 2, 3)]
    c = [v[f"c1{i}"] + v[f"c2{i}"] for i in (1, 2, 3)]
    inertia = [v["I1"] + v["I2"] + v["I3"], v["I2"] + v["I3"], v["I3"]]
    # the diagonal at θ = 0 by hand: masses on the chord, rods and masses turning about the
    # section bases; springs k h² plus the hanging weights' pendulum stiffness
    M = np.array([m1 + m2 + m3, m2 + m3, m3, inertia[0] + m2 * s2 ** 2 + m3 * (s2 + s3) ** 2,
                  inertia[1] + m3 * s3 ** 2, inertia[2]])
    K = np.array([k[0], k[1], k[2], k[0] * h ** 2 + g * ((m2 + m3) * s2 + m3 * s3),
                  k[1] * h ** 2 + g * m3 * s3, k[2] * h ** 2])
    D = np.array([c[0], c[1], c[2], c[0] * h ** 2, c[1] * h ** 2, c[2] * h ** 2])
    np.testing.assert_allclose(kp, 8 * K, rtol=1e-12)
    np.testing.assert_allclose(kv, 6 * np.sqrt(K * M) - D, rtol=1e-12)
    lin = linearization_at_hold(plant_values(plant), START)
    x0 = np.r_[START, np.zeros(6)]
    ss = linearize(plant, x0, lin["tau0"])
    F0 = np.array(ca.Function("B", [plant.x, plant.p],
                              [ca.jacobian(plant.Q, plant.u)])(x0, plant.parameter_values))
    gain = np.linalg.solve(F0, np.hstack([np.diag(kp), np.diag(kv)]))   # τ = −F0⁻¹ (Kp e + Kv ė)
    closed = ss.A - ss.B @ gain
    poles = np.linalg.eigvals(closed)
    damping = -poles.real / np.abs(poles)
    under = sorted({(round(abs(z), 0), round(d, 2)) for z, d in zip(poles, damping) if d < 0.9})
    assert under == [(21.0, 0.76), (87.0, 0.69)]
    big = expm(np.block([[ss.A, ss.B], [np.zeros((6, 18))]]) * H)
    Phi, Gam = big[:12, :12], big[:12, 12:]
    assert np.abs(np.linalg.eigvals(Phi - Gam @ gain)).max() < 0.999
    kp4, kv4 = pd_gains(rho=4.0)    # the rule's limit: ρ = 4 is unstable at 2 ms
    gain4 = np.linalg.solve(F0, np.hstack([np.diag(kp4), np.diag(kv4)]))
    assert np.abs(np.linalg.eigvals(Phi - Gam @ gain4)).max() > 1.0


def test_the_christoffel_coriolis_matrix_makes_Mdot_minus_2C_skew_symmetric(plant):
    """Eq. (66) ("Ṁ − 2V is skew-symmetric") holds for the Coriolis matrix from the Christoffel
    symbols of M — the factorization the document's eq. (68) form τ = M̂ q_r'' + V̂ q'_r + …
    needs; Ṁ by a central difference of M along q'."""
    arm = ArmModel(plant_values(plant))
    for _ in range(10):
        q = np.r_[rng.uniform(0.2, 0.4, 3), rng.uniform(-1, 1, 3)]
        qd = rng.normal(size=6)
        step = 1e-6
        M_dot = (arm.M(q + step * qd) - arm.M(q - step * qd)) / (2 * step)
        W = M_dot - 2 * arm.C(q, qd)
        np.testing.assert_allclose(W, -W.T, atol=1e-8)
        assert np.abs(W).max() > 1e-3     # not trivially zero
