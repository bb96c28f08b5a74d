"""The reading of [ye_vsj]'s printed values (docs/controllers/leso.md, nsfar_rbfnn_isc.md,
fl_leso_smc_isc.md, docs/experiments/ye_vsj.md) checked against closed forms, sympy, scipy and
the project's plant: Table 3's LESO gains, the P matrices of eq. (71), the pendulum strike of
sec. 5.1, the references (69)/(75), the saturation levels and Table 2's mapping onto the plant."""

from decimal import Decimal

import numpy as np
import pytest
import sympy as sp
from scipy.linalg import solve_continuous_lyapunov

from cosim.library.trajectories import DampedSines
from ye_vsj_reference import (LAMBDA_K, LAMBDA_Q, OMEGA_LESO, TABLE_1, TABLE_2_FRACTIONS,
                              TABLE_2_TORQUES, U_MAX, binomial_gains, eq_1_rhs, lie_terms,
                              reference, stiffness, true_parameters)

# Table 3's L_e as printed: a 4×4 block, transposed.
PRINTED_LE_BLOCK = [[200, 16000, 6.4e5, 1.28e7], [0, 0, 0, 0], [0, 0, 1.024e8, 0],
                    [120, 4800, 0, 6.4e4]]
# Eq. (71) as printed (strings keep the printed number of digits).
PRINTED_P_Q1 = [["16848.0", "8418.0", "1168.4", "0.0005"], ["8418.0", "4388.1", "668.4047", "1.6846"],
                ["1168.4", "668.4047", "133.8713", "1.6846"], ["0.0005", "1.6846", "0.8418", "0.1168"]]
PRINTED_P_Q2 = [["0.0341", "1.8188", "36.375", "3.9062e-7"], ["1.8188", "872.875", "2.9095e4", "4.364e5"],
                ["36.375", "2.9095e4", "1.3096e6", "2.328e7"], ["3.9062e-7", "4.364e5", "2.328e7", "4.656e8"]]
PRINTED_P_K1 = [["26.25", "0.05"], ["0.05", "0.2525"]]
PRINTED_P_K2 = [["0.0417", "0.001"], ["0.001", "200.1667"]]


def printed_mismatches(computed, printed) -> list[tuple[int, int]]:
    """Entries (1-based) where ``computed`` differs from the printed number by more than 0.6
    units of its last digit — the last printed digit or the 5th significant one, whichever is
    coarser (the document prints MATLAB's 5 significant digits: 16848.0 for 16848.417)."""
    computed, bad = np.array(computed, float), []
    for i, row in enumerate(printed):
        for j, text in enumerate(row):
            value = float(text)
            fifth = 10.0 ** (np.floor(np.log10(abs(value))) - 4) if value else 0.0
            ulp = max(10.0 ** Decimal(text).as_tuple().exponent, fifth)
            if abs(computed[i, j] - value) > 0.6 * ulp:
                bad.append((i + 1, j + 1))
    return bad


def chain(n):
    A = sp.zeros(n)
    for i in range(n - 1):
        A[i, i + 1] = 1
    B, C = sp.zeros(n, 1), sp.zeros(1, n)
    B[n - 1], C[0] = 1, 1
    return A, B, C


def exact_lyapunov(M, weight):
    """The exact solution S of Mᵀ S + S M = −weight·I (sympy, rational arithmetic)."""
    n = M.shape[0]
    S = sp.Matrix(n, n, lambda i, j: sp.Symbol(f"p{min(i, j)}_{max(i, j)}"))
    (solution,) = sp.solve(list(M.T * S + S * M + weight * sp.eye(n)), list(S.free_symbols),
                           dict=True)
    return S.subs(solution)


def test_table_3_leso_gains_are_the_binomial_gains_of_a_40_rad_s_bandwidth():
    """The printed 4×4 block is L_eᵀ (2×8, eq. (15)) wrapped after column 4: its rows are
    L_eᵀ[0, :4], L_eᵀ[1, :4], L_eᵀ[0, 4:], L_eᵀ[1, 4:]. Then l_1…l_5 are the coefficients of
    (s + 40)^5 and l_6…l_8 those of (s + 40)^3, and A_e − L_e C_e has all 8 poles at −40."""
    block = np.array(PRINTED_LE_BLOCK, float)
    Le_T = np.hstack([block[0:2], block[2:4]])
    ordering = [0, 1, 2, 3, 6]              # ẑ_e = [ẑq1…ẑq4, ẑk1, ẑk2, ẑq5, ẑk3]
    assert np.array_equal(Le_T[0, ordering], binomial_gains(5, OMEGA_LESO))
    assert np.array_equal(Le_T[1, [4, 5, 7]], binomial_gains(3, OMEGA_LESO))
    assert not Le_T[0, [4, 5, 7]].any() and not Le_T[1, ordering].any()

    A_e = sp.zeros(8)                       # eq. (12)–(15) in the ẑ_e ordering
    for i, j in ((0, 1), (1, 2), (2, 3), (3, 6), (4, 5), (5, 7)):
        A_e[i, j] = 1
    C_e = sp.zeros(2, 8)
    C_e[0, 0] = C_e[1, 4] = 1
    L_e = sp.Matrix(Le_T.T.astype(int).tolist())
    s = sp.Symbol("s")
    assert sp.expand((A_e - L_e * C_e).charpoly(s).as_expr() - (s + 40) ** 8) == 0


def test_leso_disturbance_estimate_is_the_disturbance_through_N_lags_at_omega():
    """For the binomial gains the LESO's disturbance estimate is d̂ = (ω/(s + ω))^N d. At q_d's
    6 rad/s, ω = 40 leaves |d − d̂|/|d| = 0.71 of the angle channel's disturbance (N = 5) and
    0.44 of the stiffness channel's (N = 3): why Table 3's bandwidth rejects Table 2's mass
    deviations poorly (docs/controllers/leso.md)."""
    residual = {}
    for r in (4, 2):
        N = r + 1
        A = np.diag(np.ones(N - 1), 1)
        l = binomial_gains(N, OMEGA_LESO)[:, None]
        C = np.eye(N)[:1]
        for w in (2.0, 6.0, 30.0):
            s = 1j * w
            y_over_d = s ** (-r)                     # the chain x^(r) = d, y = x_1
            dhat_over_d = (np.linalg.solve(s * np.eye(N) - (A - l @ C), l)[-1, 0] * y_over_d)
            assert dhat_over_d == pytest.approx((OMEGA_LESO / (s + OMEGA_LESO)) ** N, rel=1e-9)
        residual[N] = abs(1 - (OMEGA_LESO / (6j + OMEGA_LESO)) ** N)
    assert residual[5] == pytest.approx(0.709, abs=1e-3)
    assert residual[3] == pytest.approx(0.437, abs=1e-3)


def test_printed_P_q1_and_P_k1_solve_eq_26_but_for_one_entry_of_P_q1():
    """(A − BΛᵀ)ᵀ P_1 + P_1 (A − BΛᵀ) = −10 I (eq. (26), Q_1 of eq. (72)). P_k1 is exact; P_q1
    matches to its printed digits except entry (3,4), printed 1.6846 — the value of (2,4) — where
    the symmetric solution has 0.84176 (printed correctly at (4,3))."""
    for Lam, printed, bad in ((LAMBDA_Q, PRINTED_P_Q1, [(3, 4)]), (LAMBDA_K, PRINTED_P_K1, [])):
        A, B, _ = (np.array(m, float) for m in chain(len(Lam)))
        Acl = A - B @ Lam[None]
        P = solve_continuous_lyapunov(Acl.T, -10 * np.eye(len(Lam)))
        assert printed_mismatches(P, printed) == bad
        assert np.all(np.linalg.eigvalsh(P) > 0)
    P_q1 = exact_lyapunov(sp.Matrix(chain(4)[0] - chain(4)[1] * sp.Matrix([list(LAMBDA_Q.astype(int))])), 10)
    assert P_q1[2, 3] == sp.Rational(1010107, 1200000)      # 0.841756, not 1.6846
    assert float(P_q1[1, 3]) == pytest.approx(1.6846, abs=1e-4)


def test_printed_P_q2_and_P_k2_solve_the_dual_observer_equation_not_eq_50():
    """Eq. (50) prints Aᵀ P_2 + P_2 A = −Q_2 with the Brunovsky A: A is nilpotent, so the
    Lyapunov operator is singular (every λ_i + λ_j = 0) and the equation has no solution. The
    printed P_q2, P_k2 are the exact solutions of (A − L_l C) P + P (A − L_l C)ᵀ = −10 I with
    L_l = the first r LESO gains [l_1…l_4] = [200, 16000, 6.4e5, 1.28e7] and [l_6, l_7] =
    [120, 4800] — every printed digit, including the corner 3.9062e-7 = 1/2 560 000 (scipy's
    solve_continuous_lyapunov loses that corner to round-off: cond(P_q2) ≈ 2e10)."""
    for r, N, printed in ((4, 5, PRINTED_P_Q2), (2, 3, PRINTED_P_K2)):
        A, _, C = chain(r)
        kron = np.kron(np.eye(r), np.array(A.T, float)) + np.kron(np.array(A.T, float), np.eye(r))
        assert np.linalg.matrix_rank(kron) < r * r               # eq. (50) is singular
        l = sp.Matrix([int(v) for v in binomial_gains(N, OMEGA_LESO)[:r]])
        A_o = A - l * C
        dual = exact_lyapunov(A_o.T, 10)                          # A_o P + P A_oᵀ = −10 I
        assert printed_mismatches(dual, printed) == []
        primal = exact_lyapunov(A_o, 10)                          # A_oᵀ P + P A_o = −10 I
        assert len(printed_mismatches(primal, printed)) >= r * r - 2
        P_num = solve_continuous_lyapunov(np.array(A_o, float), -10 * np.eye(r))
        np.testing.assert_allclose(P_num, np.array(dual, float), rtol=0,
                                   atol=1e-9 * float(dual[r - 1, r - 1]))
    A4, _, C4 = chain(4)
    corner = exact_lyapunov((A4 - sp.Matrix([200, 16000, 640000, 12800000]) * C4).T, 10)[0, 3]
    assert corner == sp.Rational(1, 2560000)


def test_pendulum_strike_from_the_stated_values_is_7_6_times_the_printed_force():
    """Eq. (73)–(74) with θ = 30°, α_0 = 10°, α_t ≈ 3.8°, l = 0.2 m, g = 9.8 m/s², m = 5 kg,
    Δt = 0.01 s: v_0 = 0.2440 m/s, v_t = 0.0928 m/s, F = m (v_0 − v_t)/Δt = 75.6 N and
    f_yaw = F sin θ = 37.8 N, not the printed "F ≈ 10 N, f_yaw ≈ 5 N" (10 N would need
    m = 0.661 kg or Δt = 0.0756 s)."""
    g, l, m, dt, theta = 9.8, 0.2, 5.0, 0.01, np.radians(30.0)
    v0 = np.sqrt(2 * g * l * (1 - np.cos(np.radians(10.0))))
    vt = np.sqrt(2 * g * l * (1 - np.cos(np.radians(3.8))))
    F = m * (v0 - vt) / dt
    assert (v0, vt) == pytest.approx((0.24404, 0.09283), abs=1e-5)
    assert F == pytest.approx(75.60, abs=0.01) and F * np.sin(theta) == pytest.approx(37.80, abs=0.01)
    assert F / 10.0 == pytest.approx(7.56, abs=0.01)
    assert 10.0 * dt / (v0 - vt) == pytest.approx(0.6614, abs=1e-4)    # m for 10 N
    assert m * (v0 - vt) / 10.0 == pytest.approx(0.0756, abs=1e-4)      # Δt for 10 N
    assert m * (v0 + vt) / dt == pytest.approx(168.4, abs=0.1)          # if v_t were a rebound


@pytest.mark.parametrize("equation, q0, amplitude, k_range", [(69, 2.0, 20.0, (24.5, 62.07)),
                                                              (75, 0.0, 12.0, (24.5, 47.04))])
def test_references_69_and_75_as_read(equation, q0, amplitude, k_range):
    """As printed, sign(a sin 6t e^{−t/2} + a sin 6t + 24.5) is +1 for all t, so k_d would be
    negative half the time. Read with the 24.5 outside: k_d = 24.5 + |a (1 + e^{−t/2}) sin 6t|,
    ranging over 24.5 … 62.07 N.m/rad for (69) and 24.5 … 47.04 for (75) (first peak, t = 0.26 s;
    the envelope bound 24.5 + 2a is not reached), and the project's damped_sines unit with these
    parameters gives it and its derivatives."""
    t = np.linspace(0.0, 10.0, 20001)
    s = amplitude * (1 + np.exp(-0.5 * t)) * np.sin(6 * t)
    literal = s * np.sign(np.sin(6 * t) * np.exp(-0.5 * t) + np.sin(6 * t) + 24.5)
    assert np.all(np.sign(np.sin(6 * t) * np.exp(-0.5 * t) + np.sin(6 * t) + 24.5) == 1)
    assert literal.min() < -amplitude                       # a negative "stiffness"
    k_read = 24.5 + np.abs(s)
    assert (k_read.min(), k_read.max()) == pytest.approx(k_range, abs=0.01)
    assert stiffness(1.75) == pytest.approx(24.5, rel=1e-12)  # k_d(0) = K at θ_s = 1.75 rad

    ts = sp.Symbol("t")
    q_sym = q0 - 2 * sp.sin(6 * ts) * sp.exp(-ts / 2)
    s_sym = amplitude * (1 + sp.exp(-ts / 2)) * sp.sin(6 * ts)
    ref_q = DampedSines("q", amplitudes=[-2.0], omegas=[6.0], decays=[0.5], offset=q0)
    ref_k = DampedSines("k", amplitudes=[amplitude, amplitude], omegas=[6.0, 6.0],
                        decays=[0.5, 0.0], offset=24.5, rectified=True)
    for tt in (0.0, 0.1, 0.37, 2.2, 4.9):
        want_q = [float(sp.diff(q_sym, ts, k).subs(ts, tt)) for k in range(5)]
        np.testing.assert_allclose(ref_q.derivatives(tt), want_q, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(reference(tt, equation)[0], want_q, rtol=1e-12, atol=1e-12)
        if tt > 0:                                           # the branch 24.5 ± s of |s|
            branch = 24.5 + np.sign(np.sin(6 * tt)) * s_sym
            want_k = [float(sp.diff(branch, ts, k).subs(ts, tt)) for k in range(3)]
            np.testing.assert_allclose(ref_k.derivatives(tt)[:3], want_k, rtol=1e-12)
            np.testing.assert_allclose(reference(tt, equation)[1], want_k, rtol=1e-12)
    assert ref_q.derivatives(0.0) == pytest.approx((q0, -12.0, 12.0, 423.0, -858.0))


def test_table_2_maps_onto_the_plants_delta_parameters_and_disturbance_inputs():
    """ΔH = 0.4 H → delta.H = 0.036 kg.m2, ΔC = 0.4 C → delta.C = 0.08 N.m.s/rad, ΔJ_p = 0.5 J_p
    → delta.J_p = 0.0525 kg.m2, ΔJ_s = 0.5 J_s → delta.J_s = 0.00041 kg.m2, "ΔC_v" = 0.5 C_p →
    delta.C_p = 5.1275 N.m.s/rad, ΔC_s = 0.5 C_s → delta.C_s = 0.079 N.m.s/rad; τ_e = 5, τ_pf =
    0.3, τ_sf = 0.2 N.m are the disturbance inputs tau_e, tau_pf, tau_sf. With those set, the
    plant's dynamics are eq. (1) written by hand with H_t = H + ΔH, …"""
    from fmu_src.export.build import exported_model
    from fmu_src.plants import load_plant
    model = exported_model(load_plant("variable_stiffness_joint"))
    units = {p.name: p.unit for p in model.parameters}
    deltas = {f"delta.{k}": f * TABLE_1[k] for k, f in TABLE_2_FRACTIONS.items()}
    assert deltas == pytest.approx({"delta.H": 0.036, "delta.C": 0.08, "delta.J_p": 0.0525,
                                    "delta.J_s": 0.00041, "delta.C_p": 5.1275,
                                    "delta.C_s": 0.079}, rel=1e-12)
    assert {k: units[k] for k in deltas} == {
        "delta.H": "kg.m2", "delta.C": "N.m.s/rad", "delta.J_p": "kg.m2", "delta.J_s": "kg.m2",
        "delta.C_p": "N.m.s/rad", "delta.C_s": "N.m.s/rad"}
    assert [(d.name, d.unit) for d in model.disturbances] == [
        ("tau_e", "N.m"), ("tau_pf", "N.m"), ("tau_sf", "N.m")]
    names = [p.name for p in model.parameters]
    values = {**dict(zip(names, model.parameter_values)), **deltas}
    p = np.array([values[n] for n in names])
    dist = [TABLE_2_TORQUES[k] for k in ("tau_e", "tau_pf", "tau_sf")]
    rng = np.random.default_rng(15)
    for _ in range(20):
        x = np.r_[rng.normal(size=2), rng.uniform(0.3, 2.2), rng.normal(size=3)]  # FMU order
        tau = rng.uniform(-10, 10, size=2)
        got = np.array(model.function("rhs")(x, tau, dist, p)).ravel()
        paper = x[[0, 3, 1, 4, 2, 5]]                  # [q, q', θ_p, θ_p', θ_s, θ_s']
        want = eq_1_rhs(paper, tau, dist, true_parameters(1.0))
        np.testing.assert_allclose(got[3:], want[[1, 3, 5]], rtol=1e-12, atol=1e-9)


def test_plant_lie_outputs_are_the_hand_derived_nominal_lie_terms():
    """The reference's Lie terms (eq. (4) differentiated here) are the plant's lie.* outputs —
    also with Table 2's deviations set, since the Lie outputs use the nominal parameters."""
    from fmu_src.export.build import exported_model
    from fmu_src.plants import load_plant
    model = exported_model(load_plant("variable_stiffness_joint"))
    names = [p.name for p in model.parameters]
    values = {**dict(zip(names, model.parameter_values)),
              **{f"delta.{k}": f * TABLE_1[k] for k, f in TABLE_2_FRACTIONS.items()}}
    p = np.array([values[n] for n in names])
    out = [o.signal.name for o in model.outputs]
    rng = np.random.default_rng(16)
    for _ in range(10):
        x = np.r_[rng.normal(size=2) * 0.3, rng.uniform(0.5, 2.2), rng.normal(size=3)]
        y = dict(zip(out, np.array(model.function("h")(x, p)).ravel()))
        xi_q, xi_k, b, G = lie_terms(x[[0, 3, 1, 4, 2, 5]])
        np.testing.assert_allclose([y[f"lie.xi_q_{k}"] for k in range(4)], xi_q, rtol=1e-10)
        np.testing.assert_allclose([y["lie.xi_K_0"], y["lie.xi_K_1"]], xi_k, rtol=1e-10)
        np.testing.assert_allclose([y["lie.b_q"], y["lie.b_K"]], b, rtol=1e-9)
        np.testing.assert_allclose([[y["lie.A_q_tau_p"], y["lie.A_q_tau_s"]],
                                    [y["lie.A_K_tau_p"], y["lie.A_K_tau_s"]]], G,
                                   rtol=1e-10, atol=1e-12 * np.abs(G).max())


def test_saturation_levels_hold_the_steady_state_but_not_the_start():
    """±40 N.m on τ_p and ±10 N.m on τ_s (Table 3). At eq. (69)'s start (plant at rest on
    q_d(0) = 2 rad, K = 24.5 N.m/rad, φ = 0: b = 0, G = diag(K/(H J_p), K'/J_s)) the plain
    feedback-linearization demand is only τ_p = v_q H J_p / K = −11.6 N.m with
    v_q = q_d^(4) + Λ·q_d^(1..3) = −30108 rad/s⁴; it passes 40 N.m at t ≈ 0.35 s as the link
    speeds up towards q_d' = −12 rad/s (Fig. 5e's saturation at the start). τ_s stays far from
    10 N.m. The static torques that hold Table 2's constant disturbances (τ_k = τ_e,
    τ_p = τ_pf − τ_e, τ_s = τ_sf + τ_R) are well inside both limits over k_d's whole range."""
    from ye_vsj_reference import PlainFL, closed_loop
    x0 = np.array([2.0, 0.0, 2.0, 0.0, 1.75, 0.0])
    xi_q, xi_k, b, G = lie_terms(x0)
    qd, kd = reference(0.0, 69)
    v = np.array([qd[4] - LAMBDA_Q @ (xi_q - qd[:4]), kd[2] - LAMBDA_K @ (xi_k - kd[:2])])
    u = np.linalg.solve(G, v - b)
    K0 = 24.5
    dK = 4 * TABLE_1["k_s"] * TABLE_1["n"] ** 2 * TABLE_1["Omega"] ** 3 * 1.75 / (
        TABLE_1["Omega"] - TABLE_1["n"] * 1.75) ** 3             # dK/dθ_s = 93.33 N.m/rad²
    v_q = -858.0 + 5000 * (-12.0) + 800 * 12.0 + 50 * 423.0
    assert v[0] == pytest.approx(v_q, rel=1e-12) and np.abs(b).max() < 1e-9
    assert u[0] == pytest.approx(v_q * TABLE_1["H"] * TABLE_1["J_p"] / K0, rel=1e-9)
    assert u[0] == pytest.approx(-11.613, abs=1e-3)
    assert u[1] == pytest.approx((kd[2] + 20 * kd[1]) * TABLE_1["J_s"] / dK, rel=1e-9)

    t, log, status = closed_loop(PlainFL(), scale=0.0, stop_time=0.4)
    assert status == "ok"
    first = t[np.argmax(np.abs(log["tau_p"]) >= U_MAX[0])]
    assert np.abs(log["tau_p"]).max() == U_MAX[0] and 0.3 < first < 0.4
    assert np.abs(log["tau_s"]).max() < 0.1 * U_MAX[1]

    for theta_s in np.linspace(1.75, 1.97, 23):                # k_d from 24.5 to 62.1
        K = stiffness(theta_s)
        phi = TABLE_2_TORQUES["tau_e"] / K
        tau_R = 2 * TABLE_1["k_s"] * TABLE_1["n"] ** 2 * theta_s * phi**2 * TABLE_1["Omega"] ** 3 / (
            TABLE_1["Omega"] - TABLE_1["n"] * theta_s) ** 3
        assert abs(TABLE_2_TORQUES["tau_pf"] - TABLE_2_TORQUES["tau_e"]) < U_MAX[0]
        assert abs(TABLE_2_TORQUES["tau_sf"] + tau_R) < 0.3 * U_MAX[1]
        assert phi < 0.35
