"""[zhang_adsc] checked against itself and against the project's plant (sympy, numpy, by hand).

What each test establishes is written in docs/controllers/adsc_rbfnn.md ("Checks").
"""

import math

import numpy as np
import pytest
import sympy as sp

from fmu_src.plants import load_plant
from zhang_adsc_reference import (CONDITION_56, STATED, TRUE_INV_A0, Plant, Setup,
                                  initial_state, make_law, rbf)

A1, A2 = 40.0, 1.0          # a1 = K/I, a2 = 1/J with the section-4 values
P_BOUND = 0.23              # p, section 4


def test_eq2_is_the_project_plant_and_the_true_values_are_1_40_and_1():
    """Eq. (1) → (2) with section-4 values equals the Lagrangian-derived flexible_joint plant."""
    model = load_plant("flexible_joint")
    rhs, p = model.function("rhs"), model.parameter_values
    plant = Plant()
    rng = np.random.default_rng(1)
    for _ in range(20):
        q, qm, dq, dqm, u, d1, d2 = rng.uniform(-2, 2, 7)
        fmu_order = np.array(rhs([q, qm, dq, dqm], [u], [d1, d2], p)).ravel()  # [q, qm, q', qm']'
        doc = plant.rhs([q, dq, qm, dqm], u, d1, d2)                           # [x1..x4]'
        np.testing.assert_allclose(doc, fmu_order[[0, 2, 1, 3]], rtol=1e-13, atol=1e-12)
    assert (1 / plant.a1, 1 / plant.a2) == (1 / 40, 1.0)   # "respectively equal to 1/40 and 1"


def test_filter_initial_values_are_those_of_section_4():
    """x2d(0) = −5(0.1 − 0) + 1 = 0.5, x3d(0) = 0 (zero weights), x4d(0) = 0."""
    np.testing.assert_allclose(initial_state(STATED, Setup())[:3], [0.5, 0.0, 0.0], atol=1e-15)
    # With the 1/a estimates at their true values instead: x̄3(0) = −(1/40)(0.5 + 6)(−0.5),
    # x̄4(0) = −25 (0 − x3d(0)), u(0) = −1 · (0.5 + 5)(0 − x4d(0)) (network weights still 0).
    z = initial_state(TRUE_INV_A0, Setup())
    x3d = -(1 / 40) * (0.5 + 6.0) * (-0.5)
    x4d = 25.0 * x3d
    np.testing.assert_allclose(z[:3], [0.5, x3d, x4d], rtol=1e-14)
    out = make_law(TRUE_INV_A0)(Setup().x0, z, 0.0, 1.0)
    assert out.u == pytest.approx(-(0.5 + 5.0) * (0.0 - x4d), rel=1e-14)
    assert out.S == pytest.approx((0.1, -0.5, -x3d, -x4d), rel=1e-14)


def test_V0_is_0_13_only_if_the_weight_errors_are_zero():
    """Section 4: V(0) = 0.13 ≤ p = 0.23, 'since ... V3(0) = 0'. With the stated zero estimates
    Θ̃(0) = −Θ, and the 1/a entries alone give V3(0) ≥ ½a1(1/a1)²/0.001 + ½a2(1/a2)²/0.4."""
    z = initial_state(STATED, Setup())
    S = make_law(STATED)(Setup().x0, z, 0.0, 1.0).S
    V1 = 0.5 * sum(s * s for s in S)            # eq. (47)
    V2 = 0.0                                    # eq. (48): y_i(0) = x_id(0) − x̄_i(0) = 0
    assert V1 + V2 == pytest.approx(0.13, abs=1e-15)
    gamma1_last, gamma2_last = STATED.gamma1[-1], STATED.gamma2[-1]
    V3_lower = 0.5 * A1 * (1 / A1) ** 2 / gamma1_last + 0.5 * A2 * (1 / A2) ** 2 / gamma2_last
    assert V3_lower == pytest.approx(12.5 + 1.25)
    assert V1 + V3_lower > 60 * P_BOUND        # V(0) ≥ 13.88: the invariant set V ≤ p excludes it


def _table1_condition_56(c, tau, eps, M, a1M, a2M):
    """Eq. (56) solved for r: the interval of r > 0 each inequality allows (upper bounds)."""
    c1, c2, c3, c4 = c
    t2, t3, t4 = tau
    return {"c1": c1 - 1, "c2": c2 - 0.5 - 1.5 * a1M, "c3": c3 - 1 - a1M / 2,
            "c4": c4 - 0.5 - a2M / 2, "tau2": 1 / t2 - 0.5 - M ** 2 / (2 * eps),
            "tau3": 1 / t3 - a1M / 2 - M ** 2 / (2 * eps),
            "tau4": 1 / t4 - 0.5 - M ** 2 / (2 * eps)}


def test_eq56_coefficients_follow_from_the_young_bounds_of_eq54():
    """Collect eq. (54)'s Young's-inequality terms: the S_i², y_i² coefficients are those of
    eq. (55)/(56)."""
    S1, S2, S3, S4, y2, y3, y4 = sp.symbols("S1:5 y2:5")
    a1, a2, c1, c2, c3, c4, t2, t3, t4, eps = sp.symbols("a1 a2 c1:5 tau2:5 epsilon", positive=True)
    B2, B3, B4 = sp.symbols("B2:5")
    half = sp.Rational(1, 2)
    bound54 = (half * (S1**2 + S2**2) + half * (S1**2 + y2**2) + a1 / 2 * (S2**2 + S3**2)
               + a1 / 2 * (S2**2 + y3**2) + half * (S3**2 + S4**2) + half * (S3**2 + y4**2)
               - c1 * S1**2 - c2 * S2**2 - c3 * S3**2 - c4 * S4**2 + a1 / 2 * S2**2
               + a2 / 2 * S4**2
               + sum(-yi**2 / ti + Bi**2 * yi**2 / (2 * eps)
                     for yi, ti, Bi in ((y2, t2, B2), (y3, t3, B3), (y4, t4, B4))))
    poly = sp.Poly(sp.expand(bound54), S1, S2, S3, S4, y2, y3, y4)
    coeff = {str(g): poly.coeff_monomial(g**2) for g in (S1, S2, S3, S4, y2, y3, y4)}
    assert sp.simplify(coeff["S1"] - (1 - c1)) == 0
    assert sp.simplify(coeff["S2"] - (half + 3 * a1 / 2 - c2)) == 0
    assert sp.simplify(coeff["S3"] - (1 + a1 / 2 - c3)) == 0
    assert sp.simplify(coeff["S4"] - (half + a2 / 2 - c4)) == 0
    assert sp.simplify(coeff["y2"] - (half + B2**2 / (2 * eps) - 1 / t2)) == 0
    assert sp.simplify(coeff["y3"] - (a1 / 2 + B3**2 / (2 * eps) - 1 / t3)) == 0   # a1/2, not ½
    assert sp.simplify(coeff["y4"] - (half + B4**2 / (2 * eps) - 1 / t4)) == 0


def test_table1_gains_violate_condition_56_through_c2_and_61_meets_it():
    """With a1M = a1 = 40 (the tightest bound), a2M = a2 = 1, M = 1: c2 = 6 needs r ≤ −54.5;
    c2 = 61 allows r ≤ 0.5; the other conditions cap r at 4 (c1, c3, c4), 30 (τ3), 49.5."""
    caps = _table1_condition_56(STATED.c, STATED.tau, STATED.eps, 1.0, A1, A2)
    assert caps["c2"] == pytest.approx(-54.5)
    assert min(v for k, v in caps.items() if k != "c2") == pytest.approx(4.0)
    assert caps["tau3"] == pytest.approx(30.0) and caps["tau2"] == pytest.approx(49.5)
    r_floor = (5 * STATED.eps / 2) / (2 * P_BOUND)     # r ≥ Q/(2p) with Q ≥ 5ε/2 alone
    fixed = _table1_condition_56(CONDITION_56.c, STATED.tau, STATED.eps, 1.0, A1, A2)
    assert r_floor < 0.5 <= min(fixed.values())
    assert min(fixed.values()) == pytest.approx(0.5)


def test_eta_conditions_of_eq56_cap_the_decay_rate_of_eq60_at_eta_times_min_gamma():
    """η_i ≥ 2 r λmax(Γ_i⁻¹) η0 (eq. 56) gives 2 r η0 ≤ η_i / λmax(Γ_i⁻¹) = η_i min(Γ_i) for any r:
    with η1 = η2 = 1e-3 (ours) the rate of eq. (59)–(60) is at most 1e-6 /s (Γ1's 0.001 entry) —
    the bound says nothing within a 20 s run. The document asks for "very small" η0."""
    rates = [eta * min(gamma) for eta, gamma in zip(STATED.eta, (STATED.gamma1, STATED.gamma2))]
    assert rates == pytest.approx([1e-6, 4e-4])
    for r in (0.06, 0.5, 4.0):
        eta0 = min(eta / (2 * r * max(1 / g for g in gamma))
                   for eta, gamma in zip(STATED.eta, (STATED.gamma1, STATED.gamma2)))
        assert 2 * r * eta0 == pytest.approx(min(rates))


def test_eq33_and_eq37_surface_dynamics():
    """Ṡ2, Ṡ4 from eq. (2), (15)–(19), (26)–(27) with x3 = S3 + y3 + x̄3: eq. (33) holds, and
    eq. (37) holds with Δ2 where it prints Δ̇2 (erratum)."""
    a1, a2, c2, c4, d1, d2, eps = sp.symbols("a1 a2 c2 c4 delta1 delta2 epsilon", positive=True)
    S2, S3, S4, y3, D1, D2, dx2d, dx4d, e1, e2, f1, f2, u = sp.symbols(
        "S2 S3 S4 y3 Delta1 Delta2 dx2d dx4d eps1 eps2 f1 f2 u")
    n = 3
    W1, W1h = sp.Matrix(sp.symbols(f"W1_:{n}")), sp.Matrix(sp.symbols(f"W1h_:{n}"))
    W2, W2h = sp.Matrix(sp.symbols(f"W2_:{n}")), sp.Matrix(sp.symbols(f"W2h_:{n}"))
    h1, h2 = sp.Matrix(sp.symbols(f"h1_:{n}")), sp.Matrix(sp.symbols(f"h2_:{n}"))
    ia1h, ia2h = sp.symbols("ia1h ia2h")
    phi1 = h1.col_join(sp.Matrix([d1**2 * S2 / (2 * eps) - dx2d + c2 * S2]))      # (18)
    phi2 = h2.col_join(sp.Matrix([d2**2 * S4 / (2 * eps) - dx4d + c4 * S4]))      # (26)
    Th1, Th1h = W1.col_join(sp.Matrix([1 / a1])), W1h.col_join(sp.Matrix([ia1h]))
    Th2, Th2h = W2.col_join(sp.Matrix([1 / a2])), W2h.col_join(sp.Matrix([ia2h]))
    xbar3 = -(Th1h.T * phi1)[0]                                                    # (19)
    f1_of = a1 * ((W1.T * h1)[0] + e1)                                             # (17)
    f2_of = a2 * ((W2.T * h2)[0] + e2)
    dS2 = a1 * (S3 + y3 + xbar3) + f1_of + D1 - dx2d                               # (2), (15)
    eq33 = a1 * (S3 + y3 - ((Th1h - Th1).T * phi1)[0] + e1) + (D1 - d1**2 * S2 / (2 * eps)
                                                               - c2 * S2)
    assert sp.simplify(sp.expand(dS2 - eq33)) == 0
    u_law = -(Th2h.T * phi2)[0]                                                    # (27), Θ̂2
    dS4 = a2 * u_law + f2_of + D2 - dx4d
    eq37 = a2 * (-((Th2h - Th2).T * phi2)[0] + e2) + (D2 - d2**2 * S4 / (2 * eps) - c4 * S4)
    assert sp.simplify(sp.expand(dS4 - eq37)) == 0
    dD2 = sp.Symbol("dDelta2")
    assert sp.simplify(sp.expand(dS4 - eq37.subs(D2, dD2))) != 0    # the printed Δ̇2 is wrong


def test_eq60_exponent_contains_r():
    """V̇ = −2 r η0 V + Q (eq. 59, with equality) gives the exponent −2 r η0 t; eq. (60) prints
    −2 η0 t."""
    t, r, eta0, Q, V0 = sp.symbols("t r eta0 Q V0", positive=True)
    V = sp.Function("V")
    sol = sp.dsolve(sp.Eq(V(t).diff(t), -2 * r * eta0 * V(t) + Q), V(t), ics={V(0): V0}).rhs
    expected = Q / (2 * r * eta0) + (V0 - Q / (2 * r * eta0)) * sp.exp(-2 * r * eta0 * t)
    assert sp.simplify(sol - expected) == 0


def test_rbf_networks_match_the_gamma_matrices():
    """Table 1: 7 centres on x1 and 7 on (x1, x3), so Θ̂1, φ1, Θ̂2, φ2 have 8 entries — the
    sizes of Γ1 = diag(3×7, 0.001), Γ2 = diag(10×7, 0.4)."""
    assert [c[0] for c in STATED.centres1] == [-3, -2, -1, 0, 1, 2, 3]
    assert STATED.centres2 == tuple((c, c) for c in (-1.5, -1, -0.5, 0, 0.5, 1, 1.5))
    out = make_law(STATED)((0.3, 0.1, 0.2, 0.0), np.zeros(19), 0.0, 1.0)
    assert len(out.phi[0]) == len(STATED.gamma1) == 8
    assert len(out.phi[1]) == len(STATED.gamma2) == 8
    # Eq. (4), b = 10: exp(−‖x − d‖²/200), checked at one point by hand.
    assert rbf((0.3, 0.2), ((1.0, 1.0),), 10.0)[0] == pytest.approx(math.exp(-(0.49 + 0.64) / 200))
    assert out.phi[1][6] == pytest.approx(math.exp(-((0.3 - 1.5) ** 2 + (0.2 - 1.5) ** 2) / 200))


def test_h2_is_symmetric_in_x1_x3_so_it_cannot_approximate_f2_over_a2():
    """The paired centres (c, c) make h2(x1, x3) = h2(x3, x1); (1/a2) f2 = K (x1 − x3) is
    antisymmetric, so its least-squares fit on a swap-symmetric grid is 0 and εM ≥ max |K(x1 − x3)|.
    Along perfect tracking x1 = sin t, K(x3 − x1) = −sin t + 5 sin(sin t) − Δ1 reaches 3.2."""
    g = np.linspace(-1.5, 1.5, 31)
    X1, X3 = (a.ravel() for a in np.meshgrid(g, g))
    H = np.array([rbf((a, b), STATED.centres2, STATED.width) for a, b in zip(X1, X3)])
    H_swapped = np.array([rbf((b, a), STATED.centres2, STATED.width) for a, b in zip(X1, X3)])
    np.testing.assert_allclose(H, H_swapped, rtol=1e-15)
    target = 40.0 * (X1 - X3)
    w = np.linalg.lstsq(H, target, rcond=None)[0]
    assert np.linalg.norm(H @ w) < 1e-6 * np.linalg.norm(target)   # round-off of an ill-posed fit
    t = np.linspace(0, 2 * math.pi, 4001)
    deflection = -np.sin(t) + 5 * np.sin(np.sin(t)) - 0.1 * np.sin(2 * t)
    eps_M = np.abs(deflection).max()
    assert 3.2 < eps_M < 3.3
    # Q ≥ a2 εM²/2, so r ≥ Q/(2p) > 11: above the cap r ≤ 4 that c1, c3, c4 set in eq. (56).
    assert A2 * eps_M**2 / 2 / (2 * P_BOUND) > 11


def test_h1_basis_is_numerically_dependent_on_the_operating_range():
    """Width 10 against centres 1 apart: on |x1| ≤ 1.1 the 7 Gaussians differ by < 10 % and their
    matrix has condition > 1e12; fitting (1/a1) f1 = −x1 − (MgL/K) sin x1 to 1e-5 needs weights
    of norm > 1e3 (so V3(0) ≥ ½ a1 ‖Θ1*‖²/3 is far above p)."""
    x = np.linspace(-1.1, 1.1, 401)
    H = np.array([rbf((xi,), STATED.centres1, STATED.width) for xi in x])
    assert H.min() > 0.9
    assert np.linalg.cond(H) > 1e12
    f = -x - 5.0 / 40.0 * np.sin(x)
    w = np.linalg.lstsq(H, f, rcond=None)[0]
    assert np.abs(H @ w - f).max() < 1e-5
    assert np.linalg.norm(w) > 1e3
