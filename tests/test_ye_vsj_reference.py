"""The independent [ye_vsj] reference (tests/ye_vsj_reference.py) against the product: its plain
feedback-linearization loop is the FMU loop of examples/vsj_fl.toml step for step, it fails
under Table 2 where the FMU loop fails, and how well its LESO follows the true derivatives."""

from pathlib import Path

import numpy as np

import cosim
from ye_vsj_reference import NSFAR, PlainFL, closed_loop, lie_terms

ROOT = Path(__file__).resolve().parents[1]


def test_reference_plain_fl_loop_is_the_fmu_loop_of_examples_vsj_fl(tmp_path):
    """Same law, plant, RK4 step (2.5e-4 s) and zero-order hold: the reference's q, K and
    torques equal the FMU scenario's over 2 s, saturation included."""
    result = cosim.run(ROOT / "examples" / "vsj_fl.toml", output=tmp_path / "fl.mcap",
                       stop_time=2.0)
    assert result.status == "completed", result.reason
    frames = result.read()
    t, log, status = closed_loop(PlainFL(), scale=0.0, stop_time=2.0)
    assert status == "ok"
    plant, sat = frames["plant"], frames["sat"]
    n = len(t)
    q_ref = log["e_q"] + np.array([2 - 2 * np.sin(6 * tt) * np.exp(-0.5 * tt) for tt in t])
    np.testing.assert_allclose(plant["q"].to_numpy()[:n], q_ref, rtol=0, atol=1e-9)
    np.testing.assert_allclose(sat["tau_p"].to_numpy()[:n], log["tau_p"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(sat["tau_s"].to_numpy()[:n], log["tau_s"], rtol=0, atol=1e-8)
    assert np.abs(log["tau_p"]).max() == 40.0


def test_reference_plain_fl_leaves_the_chute_under_table_2_where_the_fmu_loop_does():
    """docs/plants/variable_stiffness_joint.md: with Table 2's deviations and torques, plain
    feedback linearization drives θ_s out of the chute at t ≈ 1.04 s."""
    t, log, status = closed_loop(PlainFL(), scale=1.0, stop_time=1.5)
    assert status.startswith("theta_s left the chute at t = 1.04")


def test_leso_estimates_in_the_nominal_loop():
    """Nominal plant, FL + LESO at 2 ms, t in [2.5, 3.5] s (after the saturation): the true z_q,
    z_k are the Lie coordinates at the true state. Measured: q within 4e-5 rad, q' within 0.3 %
    of its range, q'' 5 %, q''' 25 %, K 0.14 N.m/rad, K' 13 %; the disturbance estimates reach
    810 rad/s⁴ and 370 N.m/rad/s² although nothing is perturbed: the intra-step variation of
    q^(4) and K'' under the held torques, which the LESO (40 rad/s) reports with a lag."""
    truth, est = [], []

    def observe(t, x, info):
        xi_q, xi_k, _, _ = lie_terms(x)
        truth.append(np.r_[xi_q, xi_k])
        est.append(np.r_[info["z_q"], info["z_k"]])
    t, log, status = closed_loop(NSFAR(extras=False), scale=0.0, stop_time=3.5, observe=observe)
    assert status == "ok"
    truth, est = np.array(truth), np.array(est)
    late = t >= 2.5
    err = np.abs(est[late][:, [0, 1, 2, 3, 5, 6]] - truth[late]).max(0)
    rel = err / np.abs(truth[late]).max(0)
    assert err[0] < 1e-4 and err[4] < 0.3                   # q [rad], K [N.m/rad]
    assert rel[1] < 0.01 and rel[2] < 0.1 and rel[3] < 0.4 and rel[5] < 0.25
    assert rel[3] > 0.1                                      # the lag is real, not round-off
    assert np.abs(est[late][:, 4]).max() < 1500 and np.abs(est[late][:, 7]).max() < 800


def test_discrete_laws_converge_to_the_continuous_time_laws_at_first_order():
    """The reconstructed SMC (variant B) with the discrete LESO against the same law with the
    continuous LESO of eq. (15), integrated by scipy (LSODA, rtol 1e-8), Table 2 on, first 0.6 s
    (τ_p saturated): max |Δq| = 0.021 rad at 2 ms, 0.011 at 1 ms, 0.0027 at 0.25 ms — first order
    in the sample period, so the 2 ms discretization is the document's law plus a zero-order-hold
    error, not another law."""
    from ye_vsj_reference import SMC, continuous_closed_loop, reference, stiffness
    tc, X = continuous_closed_loop("smc", scale=1.0, stop_time=0.6)
    gaps = []
    for T, substeps in ((0.001, 4), (0.00025, 1)):
        t, log, status = closed_loop(SMC(T=T), scale=1.0, stop_time=0.6, substeps=substeps)
        assert status == "ok"
        q = log["e_q"] + np.array([reference(tt)[0][0] for tt in t])
        K = log["e_K"] + np.array([reference(tt)[1][0] for tt in t])
        gaps.append((np.abs(q - np.interp(t, tc, X[:, 0])).max(),
                     np.abs(K - np.interp(t, tc, stiffness(X[:, 4]))).max()))
    (dq1, dK1), (dq4, dK4) = gaps
    assert dq4 < 5e-3 and dK4 < 0.3
    assert 3.3 < dq1 / dq4 < 4.7 and 3.3 < dK1 / dK4 < 4.7
