"""The [ye_vsj] controller units (controllers/leso.py, nsfar_rbfnn_isc.py, fl_leso_smc_isc.py)
against the independent numpy reference tests/ye_vsj_reference.py: the discrete LESO's
matrices, the printed P matrices, every law step for step on the same measured trajectory, and
the compiled units in the co-simulation against the reference closed loop."""

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import cosim
from controllers.fl_leso_smc_isc import FlLesoSmcIsc
from controllers.leso import LESO, eso_matrices
from controllers.nsfar_rbfnn_isc import NsfarRbfnnIsc, lyapunov_rows
from cosim.analysis.experiments import load_experiment
from cosim.core.scenario import parse_scenario
from ye_vsj_reference import (NSFAR, SMC, STEP, DiscreteESO, binomial_gains, closed_loop,
                              lie_terms, reference, stiffness)

ROOT = Path(__file__).resolve().parents[1]
OFF = dict(gamma_w=[0.0, 0.0], gamma_u=[0.0, 0.0], kappa=[0.0, 0.0], eta=[0.0, 0.0])


@pytest.fixture(scope="module")
def trajectory():
    """Plant states of the reference FL + LESO loop under Table 2, 1.5 s (saturated start)."""
    xs = []
    t, log, status = closed_loop(NSFAR(extras=False), 1.0, stop_time=1.5,
                                 observe=lambda t, x, info: xs.append(x.copy()))
    assert status == "ok"
    return xs


def _inputs(unit, t, x, tau=(0.0, 0.0)):
    qd, kd = reference(t)
    _, _, b, G = lie_terms(x)
    values = {"q": x[0], "K": stiffness(x[4]), "lie.b_q": b[0], "lie.b_K": b[1],
              "lie.A_q_tau_p": G[0, 0], "lie.A_q_tau_s": G[0, 1], "lie.A_K_tau_p": G[1, 0],
              "lie.A_K_tau_s": G[1, 1], "tau_p": tau[0], "tau_s": tau[1]}
    values.update({f"ref_q.{'r' if k == 0 else f'r_d{k}'}": qd[k] for k in range(5)})
    values.update({f"ref_K.{'r' if k == 0 else f'r_d{k}'}": kd[k] for k in range(3)})
    return np.array([values[p] for p in unit.inputs])


@pytest.mark.parametrize("r, omega", [(4, 40.0), (2, 40.0), (4, 200.0)])
def test_leso_matrices_are_the_reference_pole_mapped_eso(r, omega):
    """Φ, Γ and M of the closed form (Vandermonde inverse, no symbolic solve) equal the
    reference's matrix exponential and Ackermann gain; every pole of (I − M C) Φ at e^{−ωT}."""
    Phi, Gamma, M = (np.array(ca.DM(m)).reshape(-1) for m in eso_matrices(r, omega, STEP))
    ref = DiscreteESO(r, omega, STEP)
    N = r + 1
    np.testing.assert_allclose(Phi.reshape(N, N), ref.Phi, rtol=0, atol=1e-15)
    np.testing.assert_allclose(Gamma, ref.Gamma, rtol=0, atol=1e-15)
    np.testing.assert_allclose(M, ref.M, rtol=1e-9)
    error = (np.eye(N) - np.outer(M, np.eye(N)[0])) @ Phi.reshape(N, N)
    np.testing.assert_allclose(np.poly(error), np.poly([np.exp(-omega * STEP)] * N), atol=1e-9)


def test_lyapunov_rows_reproduce_the_printed_p_matrices():
    """[ye_vsj] eq. (71): the last rows of P_q1, P_k1 (eq. (26)) and P_q2, P_k2 (the dual observer
    equation) as printed, to their 5 digits (P_q2's corner 3.9062e-7 is round-off for scipy)."""
    q1, q2 = lyapunov_rows((10000.0, 5000.0, 800.0, 50.0), binomial_gains(5, 40.0), 10.0, 10.0)
    k1, k2 = lyapunov_rows((100.0, 20.0), binomial_gains(3, 40.0), 10.0, 10.0)
    np.testing.assert_allclose(q1, [0.0005, 1.6846, 0.84176, 0.11684], rtol=1e-4)
    np.testing.assert_allclose(k1, [0.05, 0.2525], rtol=1e-4)
    np.testing.assert_allclose(q2[1:], [4.3640e5, 2.3280e7, 4.6560e8], rtol=1e-4)
    assert abs(q2[0]) < 1e-6
    np.testing.assert_allclose(k2, [0.0010417, 200.17], rtol=1e-4)


def test_leso_unit_is_the_reference_observer_step_for_step(trajectory):
    """Fed the measured q, K and the applied torques of the trajectory, the ``leso`` unit's
    estimates equal the reference DiscreteESO's (correct with y_k, predict with b + G τ)."""
    unit = LESO("leso")
    unit.reset(0.0, STEP)
    eso = (DiscreteESO(4, 40.0), DiscreteESO(2, 40.0))
    z = None
    index = [unit.outputs.index(n) for n in
             ("z_q_1", "z_q_2", "z_q_3", "z_q_4", "v_dq", "z_K_1", "z_K_2", "v_dK")]
    rng = np.random.default_rng(0)
    for k, x in enumerate(trajectory):
        tau = rng.uniform([-40, -10], [40, 10])
        _, _, b, G = lie_terms(x)
        y = np.array([x[0], stiffness(x[4])])
        z = z or [np.r_[y[0], np.zeros(4)], np.r_[y[1], np.zeros(2)]]
        post = [e.correct(zz, yy)[0] for e, zz, yy in zip(eso, z, y)]
        u = _inputs(unit, k * STEP, x, tau)
        out = unit.output(k * STEP, u)[index]
        np.testing.assert_allclose(out, np.r_[post[0], post[1]], rtol=1e-7, atol=1e-7)
        unit.advance(k * STEP, STEP, u)
        z = [e.predict(p, s) for e, p, s in zip(eso, post, b + G @ tau)]


#: unit, reference, duration [s], tolerance [N.m]. The NSFAR cases share one build (the
#: structure: Lambda, omega, Q); a stated-NSFAR run is compared over 1 s only, since its
#: adaptation gain B^T P_2 E_m ~ 3e14 per rad of innovation amplifies round-off later.
CASES = {
    "nsfar": (lambda: NsfarRbfnnIsc("u"), lambda: NSFAR(), 1.0, 1e-5),
    "fl_leso": (lambda: NsfarRbfnnIsc("u", **OFF), lambda: NSFAR(extras=False), 1.5, 1e-7),
    "nsfar_no_nn": (lambda: NsfarRbfnnIsc("u", gamma_w=[0.0, 0.0]),
                    lambda: NSFAR(neural_feedback=False), 1.5, 1e-7),
    "smc": (lambda: FlLesoSmcIsc("u"), lambda: SMC(), 1.5, 1e-7),
    "smc_omega200": (lambda: FlLesoSmcIsc("u", omega_q=200.0, omega_K=200.0),
                     lambda: SMC(omega=200.0), 1.5, 1e-7),
    "smc_no_isc": (lambda: FlLesoSmcIsc("u", isc=False), lambda: SMC(isc=False), 1.5, 1e-7),
}


@pytest.mark.parametrize("case", CASES)
def test_controller_units_are_the_reference_laws_step_for_step(case, trajectory):
    """Same measured trajectory (saturated start included) → same applied torques."""
    make_unit, make_reference, duration, tolerance = CASES[case]
    unit, ref = make_unit(), make_reference()
    unit.reset(0.0, STEP)
    index = [unit.outputs.index("tau_p"), unit.outputs.index("tau_s")]
    saturated = 0
    for k, x in enumerate(trajectory[:int(round(duration / STEP))]):
        u = _inputs(unit, k * STEP, x)
        tau = unit.output(k * STEP, u)[index]
        tau_ref, _ = ref(k * STEP, x)
        np.testing.assert_allclose(tau, tau_ref, rtol=tolerance, atol=tolerance)
        saturated += abs(tau_ref[0]) == 40.0
        unit.advance(k * STEP, STEP, u)
    assert saturated > 10


@pytest.mark.parametrize("variant, make", [("smc", SMC), ("fl_leso", lambda: NSFAR(extras=False))])
def test_experiment_variant_is_the_reference_closed_loop(variant, make, tmp_path):
    """The compiled unit in the co-simulation of experiments/ye_vsj_simulation.toml (plant FMU,
    RK4 at 0.25 ms, Table 2) is the reference closed loop (hand-written plant, same RK4 step) over
    2 s, saturation included."""
    exp = load_experiment(ROOT / "experiments" / "ye_vsj_simulation.toml")
    scenario = parse_scenario(exp.path, exp.variants[variant])
    result = cosim.run(scenario, stop_time=2.0, output=tmp_path / "run.mcap")
    assert result.status == "completed", result.reason
    frames = result.read()
    t, log, status = closed_loop(make(), 1.0, stop_time=2.0)
    assert status == "ok"
    n = len(t)
    e_q = frames["ref_q"]["r"].to_numpy()[:n] - frames["plant"]["q"].to_numpy()[:n]
    np.testing.assert_allclose(-e_q, log["e_q"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(frames["sat"]["tau_p"].to_numpy()[:n], log["tau_p"], atol=1e-4)
    assert np.abs(log["tau_p"]).max() == 40.0
