"""The controller laws of [octarm_mfvsc] as read in docs/controllers/: the fuzzy basis (eq. 52),
the Lyapunov argument of the adaptive fuzzy gain (eq. 65–83), the sliding dynamics the MFVSC
law gives on the arm, and the closed-loop references of tests/octarm_reference.py against a
scalar closed form and against each other."""

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from octarm_design import LAMBDA, START, STEP, controllers, fuzzy_gain_design, switching_gain
from octarm_model import ArmModel, plant_values
from octarm_reference import (MFVSC, StepReference, continuous_loop, gaussian_basis,
                              grid_basis, sampled_loop)

rng = np.random.default_rng(7)
RULES = np.array([-1.0, -0.5, 0.0, 0.5, 1.0])


@pytest.fixture(scope="module")
def arm():
    return ArmModel(plant_values())


def test_the_fuzzy_basis_is_a_normalized_partition():
    widths = np.full(5, 0.5)
    for x in np.r_[rng.normal(size=50), 1e3, -1e6, 0.0]:
        z = gaussian_basis(x, RULES, widths)
        assert z.sum() == pytest.approx(1.0, abs=1e-15) and np.all(z >= 0)
        np.testing.assert_allclose(gaussian_basis(-x, RULES, widths), z[::-1], atol=1e-16)
        if abs(x) < 5:    # eq. (52)/(53) written out where nothing underflows
            mu = np.exp(-((x - RULES) / widths) ** 2)
            np.testing.assert_allclose(z, mu / mu.sum(), rtol=1e-13)
    assert gaussian_basis(1e6, RULES, widths)[-1] == 1.0       # far out: the outer rule only
    c1, c2 = np.array([-1.0, 0.0, 1.0]), np.array([-2.0, 0.0, 2.0])
    for x1, x2 in rng.normal(size=(20, 2)) * 2:
        e = grid_basis(x1, x2, c1, np.ones(3), c2, np.full(3, 2.0))
        prod = np.outer(np.exp(-(x1 - c1) ** 2), np.exp(-((x2 - c2) / 2) ** 2)).ravel()
        np.testing.assert_allclose(e, prod / prod.sum(), rtol=1e-13)   # Π μ / Σ Π μ
        assert e.sum() == pytest.approx(1.0, abs=1e-15)


def test_the_lyapunov_function_of_the_adaptive_fuzzy_gain_decreases():
    """V = ½ S² + (1/2γ) φᵀφ, φ = θ* − θ, along S' = Δ − k_s S − θᵀζ(S) (the MFVSC's sliding
    dynamics on the arm, below) and θ' = γ S ζ(S) (eq. 78): V' = S (Δ − θ*ᵀζ) − k_s S², i.e.
    S e_m − k_s S² (eq. 79–81, with S_j multiplying e_mj, which the printed eq. (78) drops);
    V' < 0 for |S| > |e_m|/k_s (eq. 83). With the adaptation's sign reversed a term 2 S φᵀζ
    remains: the sign of eq. (78) is the one the proof needs."""
    S, Delta, gamma, ks = sp.symbols("S Delta gamma k_s", real=True)
    theta = sp.Matrix(sp.symbols("theta1:6", real=True))
    star = sp.Matrix(sp.symbols("thetastar1:6", real=True))
    zeta = sp.Matrix(sp.symbols("zeta1:6", real=True))   # ζ(S): any basis, the same in K and θ'
    phi = star - theta
    V = S ** 2 / 2 + (phi.T * phi)[0] / (2 * gamma)
    S_dot = Delta - ks * S - (theta.T * zeta)[0]
    for sign in (1, -1):
        theta_dot = sign * gamma * S * zeta
        V_dot = sp.diff(V, S) * S_dot + sum(sp.diff(V, th) * thd
                                            for th, thd in zip(theta, theta_dot))
        e_m = Delta - (star.T * zeta)[0]
        rest = sp.expand(V_dot - (S * e_m - ks * S ** 2))
        if sign == 1:
            assert rest == 0
        else:
            assert sp.expand(rest - 2 * S * (phi.T * zeta)[0]) == 0


def test_the_mfvsc_law_makes_every_coordinate_a_scalar_sliding_loop(arm):
    """With the exact model, Q = M̂ (q_d'' − λė − k_s S − K(S)) + N̂ through τ = F_coeff⁻¹ Q
    gives S' = −k_s S − K(S) per coordinate (S' = ë + λė from the arm's own acceleration):
    the loop decouples, whatever the state."""
    ctl = controllers(arm)["mfvsc_fuzzy"]
    for _ in range(10):
        q = np.r_[rng.uniform(0.2, 0.4, 3), rng.uniform(-1, 1, 3)]
        qd = rng.normal(size=6)
        ref = (START + rng.normal(size=6) * 0.05, rng.normal(size=6), rng.normal(size=6))
        z = ctl.z0 + rng.normal(size=ctl.nz)
        Q, _ = ctl.law(0.0, q, qd, ref, z)
        tau = np.linalg.solve(arm.F_coeff(q), Q)
        e_dot = qd - ref[1]
        S = e_dot + ctl.lam * (q - ref[0])
        S_dot = arm.acceleration(q, qd, tau) - ref[2] + ctl.lam * e_dot
        K, _ = ctl.switching_term(S, z)
        np.testing.assert_allclose(S_dot, -ctl.ks * S - K, rtol=1e-9, atol=1e-9)


def scalar_loop(ctl: MFVSC, j: int, t_end: float, t_eval):
    """Coordinate j after a step of STEP[j] at t = 0: e' = S − λe, S' = −k_s S − K(S),
    θ' = γ S ζ(S) within ±θ_max (fuzzy), from e = −STEP[j], S = −λ STEP[j], θ = θ(0)."""
    lam, ks = ctl.lam[j], ctl.ks[j]

    def rhs(t, y):
        e, S, theta = y[0], y[1], y[2:]
        if ctl.switching == "fuzzy":
            bound = ctl.theta_max[j]
            theta = np.clip(theta, -bound, bound)
            zeta = ctl.basis(j, S)
            rate = ctl.gamma[j] * S * zeta
            rate[((theta >= bound) & (rate > 0)) | ((theta <= -bound) & (rate < 0))] = 0.0
            return np.r_[S - lam * e, -ks * S - theta @ zeta, rate]
        return [S - lam * e, -ks * S - ctl.K[j] * np.clip(S / ctl.phi[j], -1, 1)]

    theta0 = ctl.z0.reshape(6, -1)[j] if ctl.nz else []
    y0 = np.r_[-STEP[j], -lam * STEP[j], theta0]
    return solve_ivp(rhs, (0, t_end), y0, method="DOP853", rtol=1e-12, atol=1e-14,
                     t_eval=t_eval).y


@pytest.mark.parametrize("variant", ["mfvsc_sat", "mfvsc_fuzzy"])
def test_the_continuous_reference_is_the_scalar_sliding_loop_on_every_coordinate(arm, variant):
    """The arm, the law and the actuator mapping in continuous_loop (six coupled coordinates)
    against six independent scalar ODEs of the sliding variable (exact model)."""
    ctl = controllers(arm)[variant]
    ref = StepReference(START, STEP, 0.0)
    t = np.linspace(0, 3.0, 61)
    run = continuous_loop(arm, ctl, ref, np.r_[START, np.zeros(6)], 3.0, t)
    for j in range(6):
        e = scalar_loop(ctl, j, 3.0, t)[0]
        np.testing.assert_allclose(run.q[:, j] - START[j] - STEP[j], e,
                                   atol=2e-9 * abs(STEP[j]))


def test_the_sampled_loop_converges_to_the_continuous_law(arm):
    """The sampled-data loop (actuator forces held) departs from the continuous law by O(h):
    halving h halves the deviation (MFVSC with the fuzzy gain, a step at 0.1 s). At 2 ms the
    hold is a real disturbance — up to 2.2 % of a step (θ3) in 0.5 s — which the switching
    gain's zero-order-hold row covers (without it, 10 % on s2)."""
    ctl = controllers(arm)["mfvsc_fuzzy"]
    ref = StepReference(START, STEP, 0.1)
    x0 = np.r_[START, np.zeros(6)]
    t = np.arange(0, 151) * 0.004
    cont = continuous_loop(arm, ctl, ref, x0, 0.6, t)
    dev = []
    for h in (0.004, 0.002):
        run = sampled_loop(arm, ctl, ref, x0, 0.6, h=h)
        k = np.round(t / h).astype(int)
        dev.append(np.abs((run.q[k] - cont.q) / STEP).max())
    assert dev[1] < 0.05
    assert dev[0] / dev[1] == pytest.approx(2.0, rel=0.15)


def test_the_switching_gain_covers_the_model_errors_and_the_fuzzy_gain_keeps_2ms_monotone():
    """K (eq. 49) is 1.5 × the largest acceleration error; the fuzzy gain's steepest slope with
    |θ| ≤ θ_max is 1/(2h), so one 2 ms step of S' = −(k_s + dK/dS) S cannot overshoot."""
    K = switching_gain()
    fz = fuzzy_gain_design(K)
    for j in range(6):
        S = np.linspace(-3, 3, 6001) * fz["s_range"][j]
        for theta in (fz["theta0"][j], fz["theta_max"][j] * np.array([-1, -1, 0, 1, 1.0]),
                      fz["theta_max"][j] * np.array([1, -1, 1, -1, 1.0])):
            Kf = np.array([theta @ gaussian_basis(s, RULES * fz["s_range"][j],
                                                  np.full(5, fz["s_range"][j] / 2)) for s in S])
            slope = np.abs(np.diff(Kf) / np.diff(S)).max()
            assert (LAMBDA[j] + slope) * 0.002 < 1.0


def test_the_sign_law_chatters_at_2ms_and_the_fuzzy_gain_does_not(arm):
    """Total variation of the actuator forces per second after the step transient (a step at
    0.1 s, [1.1, 1.5) s), 2 ms sampled loop: the discrete sgn switches every step or two."""
    ref = StepReference(START, STEP, 0.1)
    x0 = np.r_[START, np.zeros(6)]
    tv = {}
    for name in ("mfvsc_sign", "mfvsc_fuzzy"):
        run = sampled_loop(arm, controllers(arm)[name], ref, x0, 1.5)
        m = run.t >= 1.1
        tv[name] = np.abs(np.diff(run.tau[m], axis=0)).sum() / 0.4
    assert tv["mfvsc_sign"] > 100 * tv["mfvsc_fuzzy"]
    assert tv["mfvsc_sign"] > 1000.0       # N/s


def test_the_published_steady_state_error_is_where_the_exact_model_loop_is_7s_after_the_step(arm):
    """Continuous law, exact model, fuzzy gain: 10-90 % rise times within 10 % of ln 9/λ = 0.9 s
    (the choice of λ), no overshoot above 0.1 %, and |e| of every coordinate below the
    published 1.6e-8 at 7.5 s after the step but not yet at 5 s."""
    from cosim.analysis.metrics import step_response
    ctl = controllers(arm)["mfvsc_fuzzy"]
    ref = StepReference(START, STEP, 0.0)
    t = np.arange(0, 7.5 + 1e-9, 0.002)
    run = continuous_loop(arm, ctl, ref, np.r_[START, np.zeros(6)], 7.5, t)
    for j in range(6):
        sr = step_response(t, run.q[:, j], START[j] + STEP[j], START[j])
        assert sr["rise_time"] == pytest.approx(np.log(9) / LAMBDA[j], rel=0.1)
        assert sr["overshoot"] < 0.1
    e = np.abs(run.q - START - STEP)
    assert e[-1].max() < 1.6e-8
    assert e[t >= 5.0][0].max() > 1.6e-8
