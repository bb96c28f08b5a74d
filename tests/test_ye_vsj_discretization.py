"""Discretizing the [ye_vsj] LESO (eq. (15), Table 3's 40 rad/s) at the 2 ms communication step
(docs/controllers/leso.md): discrete eigenvalues of the candidate schemes, and their accuracy
against the exact derivatives of a known signal."""

import numpy as np
import pytest
from scipy.linalg import expm

from ye_vsj_reference import OMEGA_LESO, STEP, DiscreteESO, binomial_gains, reference

T = STEP


def continuous_leso(r, omega=OMEGA_LESO):
    """Eq. (15) for one channel: dẑ/dt = (A − L C) ẑ + B sat(v) + L y, N = r + 1 states."""
    N = r + 1
    A = np.diag(np.ones(N - 1), 1)
    B = np.eye(N)[:, r - 1]
    L = binomial_gains(N, omega)
    return A - np.outer(L, np.eye(N)[0]), B, L


def zoh(M, inputs, T):
    big = np.zeros((M.shape[0] + inputs.shape[1],) * 2)
    big[:M.shape[0], :M.shape[0]] = M * T
    big[:M.shape[0], M.shape[0]:] = inputs * T
    E = expm(big)
    return E[:M.shape[0], :M.shape[0]], E[:M.shape[0], M.shape[0]:]


@pytest.mark.parametrize("r", [4, 2])
def test_discrete_eigenvalues_of_the_leso_at_2_ms(r):
    """ωT = 0.08: not stiff. Exact ZOH of eq. (15) has the N-fold eigenvalue e^{−ωT} = 0.9231,
    forward Euler 1 − ωT = 0.92, RK4 the degree-4 Taylor polynomial of e^{−ωT} (0.92312); all
    inside the unit circle. Euler would turn unstable only beyond ωT = 2 (ω = 1000 rad/s at
    2 ms). Checked on the characteristic polynomials: the N-fold root's eigenvalues themselves
    are ill-conditioned (numerically spread by ~(1e-16)^(1/N))."""
    N = r + 1
    M, B, L = continuous_leso(r)
    Phi = expm(M * T)
    euler = np.eye(N) + T * M
    rk4, term = np.eye(N), np.eye(N)
    for k in range(1, 5):
        term = term @ (M * T) / k
        rk4 = rk4 + term
    a = OMEGA_LESO * T
    for matrix, root in ((Phi, np.exp(-a)), (euler, 1 - a),
                         (rk4, 1 - a + a**2 / 2 - a**3 / 6 + a**4 / 24)):
        np.testing.assert_allclose(np.poly(matrix), np.poly([root] * N), rtol=0, atol=1e-9)
        assert abs(root) < 1
    for omega, stable in ((900.0, True), (1100.0, False)):
        M_fast = continuous_leso(r, omega)[0]
        rho = np.abs(np.linalg.eigvals(np.eye(N) + T * M_fast)).max()
        assert (rho < 1) == stable
        assert np.abs(np.linalg.eigvals(expm(M_fast * T))).max() < 1   # ZOH: always


@pytest.mark.parametrize("r", [4, 2])
def test_pole_mapped_discrete_eso_places_every_pole_at_exp_minus_omega_t(r):
    """The scheme of docs/controllers/leso.md: Φ = e^{AT} of the extended chain, L_d with
    det(zI − Φ + L_d C) = (z − e^{−ωT})^N; as T → 0, L_d/T → Table 3's L_e (first order in T).
    (Ackermann's formula is ill-conditioned for ωT ≲ 1e-3 — fine at 2 ms.)"""
    N = r + 1
    eso = DiscreteESO(r, OMEGA_LESO, T)
    C = np.eye(N)[:1]
    np.testing.assert_allclose(np.poly(eso.Phi - np.outer(eso.L_d, C)),
                               np.poly([np.exp(-OMEGA_LESO * T)] * N), rtol=0, atol=1e-12)
    np.testing.assert_allclose(eso.Phi @ eso.M, eso.L_d, rtol=1e-12)
    deviation = [np.abs(DiscreteESO(r, OMEGA_LESO, h).L_d / h / binomial_gains(N, OMEGA_LESO)
                        - 1).max() for h in (4e-4, 2e-4)]
    assert deviation[1] < 0.025 and deviation[1] == pytest.approx(deviation[0] / 2, rel=0.05)
    if r == 4:
        np.testing.assert_allclose(eso.L_d, [0.38442, 28.448, 1093.1, 21334.0, 1.6790e5],
                                   rtol=1e-4)


def test_pole_mapped_eso_is_the_accurate_discretization():
    """Drive the angle channel with eq. (69)'s q_d sampled every 2 ms (y = q_d, sat(v) = q_d^(4),
    no disturbance: the true state is q_d's derivatives and ẑ_5 should be 0). Maximum errors for
    t ≥ 1 s (measured; rad, rad/s, rad/s², rad/s³, rad/s⁴):
      pole-mapped discrete ESO (current form)  [4e-7, 9e-5, 7e-3, 0.30, 9.2]
      forward Euler of eq. (15)                [2e-6, 0.038, 0.54, 5.4, 37]
      exact ZOH of eq. (15), y held            [7.7e-3, 0.046, 1.3, 31, 246]
    Holding y over the step lags the measured output by T/2 on average; the 5-state observer
    turns that lag into large errors of the high derivatives and of the disturbance estimate.
    RK4 sub-steps of eq. (15) with y held converge to the ZOH result (not better)."""
    M, B, L = continuous_leso(4)
    Phi_o, Gam_o = zoh(M, np.column_stack([B, L]), T)
    eso = DiscreteESO(4, OMEGA_LESO, T)
    n = int(round(3.0 / T))
    z = {k: np.r_[2.0, 0, 0, 0, 0] for k in ("mapped", "euler", "zoh")}
    worst = {k: np.zeros(5) for k in z}
    for k in range(n):
        qd = reference(k * T, 69)[0]
        truth = np.r_[qd[:4], 0.0]
        post, _ = eso.correct(z["mapped"], qd[0])
        errors = {"mapped": post - truth, "euler": z["euler"] - truth, "zoh": z["zoh"] - truth}
        if k * T >= 1.0:
            for key, e in errors.items():
                worst[key] = np.maximum(worst[key], np.abs(e))
        z["mapped"] = eso.predict(post, qd[4])
        z["euler"] = z["euler"] + T * (M @ z["euler"] + B * qd[4] + L * qd[0])
        z["zoh"] = Phi_o @ z["zoh"] + Gam_o @ np.r_[qd[4], qd[0]]
    assert np.all(worst["mapped"] < [1e-6, 2e-4, 1.5e-2, 0.6, 15.0])
    assert np.all(worst["euler"][1:] > 3 * worst["mapped"][1:])
    assert worst["zoh"][3] > 50 * worst["mapped"][3] and worst["zoh"][4] > 20 * worst["mapped"][4]
    assert worst["euler"][3] > 10 * worst["mapped"][3]
