"""The [zhang_adsc] ADSC closed loop from the independent reference (tests/zhang_adsc_reference.py):
stated values, the documented changes, and the 2 ms sampled law phase 2 compiles.

Runs are shortened (≤ 8 s instead of 20 s); the full figures are printed by
``.venv/bin/python tests/zhang_adsc_reference.py`` and quoted in docs/controllers/adsc_rbfnn.md.
"""

import math

import numpy as np
import pytest

from zhang_adsc_reference import (CONDITION_56, STATED, TRUE_INV_A0, Setup, closed_loop_rhs,
                                  continuous_loop, inv_a_estimates, make_law, sampled_loop,
                                  weight_norms)

TRUE_INV_A = np.array([1 / 40, 1.0])


def rms_after(run, t0=2.0):
    m = run.after(t0)
    return float(np.sqrt(np.mean(run.e[m] ** 2)))


def window(run, t0, t1):
    return (run.t >= t0 - 1e-12) & (run.t <= t1 + 1e-12)


@pytest.fixture(scope="module")
def continuous_56():
    return continuous_loop(CONDITION_56, t_end=8.0)


@pytest.fixture(scope="module")
def sampled_56():
    return sampled_loop(CONDITION_56, t_end=6.0, substeps=1)


def test_stated_values_with_zero_initial_weights_diverge_in_continuous_time():
    """Table 1 and Θ̂(0) = 0: the 1/a1 estimate runs away (7× its true value by 0.7 s, still
    rising) and S2, S3 grow; the full run reaches |u| = 1e7 at t ≈ 1.04 s. The same window with
    c2 = 61 (eq. 56) stays an order of magnitude smaller."""
    stated = continuous_loop(STATED, t_end=0.7)
    fixed = continuous_loop(CONDITION_56, t_end=0.7)
    assert stated.status == fixed.status == "ok"
    late = window(stated, 0.5, 0.7)
    inv_a1 = inv_a_estimates(stated)[:, 0]
    assert inv_a1[-1] > 5 * TRUE_INV_A[0]
    at = {t: inv_a1[np.argmin(abs(stated.t - t))] for t in (0.3, 0.5, 0.7)}
    assert at[0.3] < at[0.5] < at[0.7]
    assert np.abs(stated.S[late, 1:3]).max() > 5.0
    assert np.abs(fixed.S[window(fixed, 0.5, 0.7), 1:3]).max() < 0.6


def test_condition_56_converges_with_zero_initial_weights(continuous_56):
    """c2 = 61, all else Table 1, Θ̂(0) = 0: the surfaces fall to a residual set |S_i| < 0.1
    (Fig. 8), the 1/a estimates reach their true values within 10 % (Fig. 9), the weights stay
    bounded, the RMS of e after 2 s is below 0.01 rad."""
    run = continuous_56
    assert run.status == "ok"
    assert rms_after(run) < 0.01
    late, early = np.abs(run.S[run.after(5.0)]).max(axis=0), np.abs(run.S[run.t <= 0.5]).max(axis=0)
    assert np.all(late < 0.1) and np.all(late < early / 5)   # a residual set, not exactly 0
    np.testing.assert_allclose(inv_a_estimates(run)[-1], TRUE_INV_A, rtol=0.1)
    assert np.all(weight_norms(run).max(axis=0) < 5)


def test_true_initial_inverse_gains_converge_with_table1_gains():
    """Table 1 gains unchanged, the 1/a estimates started at 1/40 and 1 (the stated true values)."""
    run = continuous_loop(TRUE_INV_A0, t_end=3.0)
    assert run.status == "ok"
    assert rms_after(run) < 0.012


def test_sampled_2ms_halving_the_internal_step_changes_the_error_below_1_percent(sampled_56):
    """RK4 with one sub-step per 2 ms sample against two: RMS and max |e| after 2 s."""
    halved = sampled_loop(CONDITION_56, t_end=6.0, substeps=2)
    assert sampled_56.status == halved.status == "ok"
    m = sampled_56.after(2.0)
    assert rms_after(halved) == pytest.approx(rms_after(sampled_56), rel=0.01)
    assert np.abs(halved.e[m]).max() == pytest.approx(np.abs(sampled_56.e[m]).max(), rel=0.01)


def test_sampled_2ms_tracks_like_continuous_time_but_its_estimates_do_not(sampled_56,
                                                                           continuous_56):
    """After 2 s the 2 ms loop's RMS error is within 3 % of the continuous one; its 1/a2 estimate
    does not converge to 1: in the first 0.3 s the continuous loop passes through a lightly damped
    adaptation mode (up to ~2.8e3 rad/s) that a sampled law cannot follow (see the docs)."""
    cont = continuous_56
    cut = cont.t <= 6.0 + 1e-12
    e_cont = cont.e[cut][cont.t[cut] >= 2.0 - 1e-12]
    assert rms_after(sampled_56) == pytest.approx(float(np.sqrt(np.mean(e_cont ** 2))), rel=0.03)
    assert abs(inv_a_estimates(cont)[-1, 1] - 1.0) < 0.1
    assert inv_a_estimates(sampled_56)[-1, 1] > 10.0


def test_the_fast_transient_mode_is_the_1_over_a2_adaptation_and_beyond_2_ms_nyquist():
    """Where |φ2,8| (the last regressor entry, 5.5 S4 − ẋ4d) peaks in the first 0.3 s, the
    closed-loop Jacobian (finite differences) has its largest eigenvalue at
    √(Γ2,8 a2) |φ2,8| within 5 %: the S4 ↔ 1/a2-estimate loop. It lies above π/Ts for Ts = 2 ms,
    and the per-sample adaptation gain Ts Γ2,8 a2 φ2,8² of a sampled law is far above 2."""
    run = continuous_loop(CONDITION_56, t_end=0.3)
    law, rhs = make_law(CONDITION_56), closed_loop_rhs(CONDITION_56, Setup())
    phi28 = np.array([law(x, z, *Setup().reference(t)).phi[1][7]
                      for t, x, z in zip(run.t, run.x, run.z)])
    k = int(np.argmax(np.abs(phi28)))
    y = np.concatenate([run.x[k], run.z[k]])
    f0, h = np.array(rhs(run.t[k], y)), 1e-7
    jac = np.column_stack([(np.array(rhs(run.t[k], y + h * np.eye(23)[i])) - f0) / h
                           for i in range(23)])
    fastest = np.abs(np.linalg.eigvals(jac)).max()
    gamma, a2, Ts = CONDITION_56.gamma2[7], 1.0, 0.002
    assert fastest == pytest.approx(math.sqrt(gamma * a2) * abs(phi28[k]), rel=0.05)
    assert fastest > math.pi / Ts
    assert Ts * gamma * a2 * phi28[k] ** 2 > 1000


def test_sampled_2ms_stated_values_stay_bounded():
    """At 2 ms the stated values do not diverge (they do in continuous time, first test): the
    1/a2 estimate jumps to tens in the first 0.3 s and stiffens the rotor loop."""
    run = sampled_loop(STATED, t_end=6.0)
    assert run.status == "ok"
    assert rms_after(run) < 0.01
    assert inv_a_estimates(run)[-1, 1] > 10.0


def test_rk4_one_substep_on_the_filter_pole_is_within_4e_6_of_exact():
    """τ = 0.01 s at Ts = 2 ms: hλ = −0.2. RK4 gives 1 + z + z²/2 + z³/6 + z⁴/24 against e^z;
    forward Euler 1 + z is 2.3 % off and would lose stability beyond Ts = 2τ."""
    z = -0.002 / 0.01
    rk4 = 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24
    assert abs(rk4 / math.exp(z) - 1) < 4e-6      # 3.2e-6
    assert abs((1 + z) / math.exp(z) - 1) > 0.02
