"""serial_flexible_joint ([pena_sfanfis]): the derivation against eq. (1)–(2) by hand plus the spring
terms, the stiff-spring limit, relative degrees and decoupling matrices, the FMU against scipy
Radau, the joint-range warning and the PID example.

fmpy validation, libcosim vs fmpy and the other FMU-level checks are in test_fmi_export.py,
parametrized over every plant."""

import re
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import cosim
from cosim.core.fmu_unit import FmuUnit
from fmu_src.model.lie import evaluate, lie_terms, relative_degrees
from fmu_src.plants import load_plant
from zoh import fmu_outputs, radau_outputs, relative_errors

ROOT = Path(__file__).resolve().parents[1]
PLANT = "serial_flexible_joint"
DT = 0.002          # s, communication step
HOLD = 50           # inputs change every HOLD steps (0.1 s); zero-order hold in between
N = int(round(5.0 / DT))
NAMES = ("m1", "m2", "l1", "l2", "lc1", "lc2", "I1", "I2", "g", "f1f", "f2f",
         "Ks1", "Ks2", "Jm1", "Jm2", "Bm1", "Bm2")
rng = np.random.default_rng(0)


@pytest.fixture(scope="module")
def model():
    return load_plant(PLANT)


def random_case(model, spring_damping=False):
    """Parameters within ±50 % of the defaults (dict, and the p vector with zero initial-state
    parameters) and a state [q1, q2, θ1, θ2, q1', q2', θ1', θ2']."""
    defaults = {prm.name: prm.value for prm in model.parameters if prm.tunable}
    prm = {k: v * rng.uniform(0.5, 1.5) for k, v in defaults.items()}
    prm["f1f"] = rng.uniform(0.0, 0.2)       # its default is 0
    x = np.r_[rng.uniform(-1, 1, 4), rng.normal(size=4) * 2]
    return prm, [*prm.values(), *[0.0] * 8], x


def eq_1_2_by_hand(prm, q, qd):
    """[pena_sfanfis] eq. (1)–(2): the rigid arm's M(q), c(q, q'), G(q) and friction F q'."""
    m1, m2, l1, l2, lc1, lc2, I1, I2, g, f1, f2 = (prm[k] for k in NAMES[:11])
    c2 = np.cos(q[1])
    h = m2 * l1 * lc2 * np.sin(q[1])
    M = np.array([[m1 * lc1**2 + m2 * l1**2 + m2 * lc2**2 + 2 * m2 * l1 * lc2 * c2 + I1 + I2,
                   m2 * lc2**2 + m2 * l1 * lc2 * c2 + I2],
                  [m2 * lc2**2 + m2 * l1 * lc2 * c2 + I2, m2 * lc2**2 + I2]])
    c = np.array([-2 * h * qd[0] * qd[1] - h * qd[1] ** 2, h * qd[0] ** 2])
    G = np.array([(m1 * lc1 + m2 * l1) * g * np.sin(q[0]) + m2 * g * lc2 * np.sin(q[0] + q[1]),
                  m2 * g * lc2 * np.sin(q[0] + q[1])])
    return M, c, G, np.array([f1 * qd[0], f2 * qd[1]])


def test_derivation_is_pena_sfanfis_eq_1_2_plus_springs_and_motors(model):
    fns = {k: model.function(k) for k in ("M", "c", "G", "D", "Q", "h")}
    for _ in range(50):
        prm, p, x = random_case(model)
        q, th, qd, thd = x[:2], x[2:4], x[4:6], x[6:]
        M, c, G, F = eq_1_2_by_hand(prm, q, qd)
        Ks, Jm, Bm = (np.array([prm[f"{k}1"], prm[f"{k}2"]]) for k in ("Ks", "Jm", "Bm"))
        spring = Ks * (q - th)
        full_M = np.block([[M, np.zeros((2, 2))], [np.zeros((2, 2)), np.diag(Jm)]])
        np.testing.assert_allclose(np.array(fns["M"](x, p)), full_M, rtol=1e-10, atol=1e-14)
        np.testing.assert_allclose(np.array(fns["c"](x, p)).ravel(), np.r_[c, 0, 0],
                                   rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(np.array(fns["G"](x, p)).ravel(), np.r_[G + spring, -spring],
                                   rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(np.array(fns["D"](x, p)).ravel(), np.r_[F, Bm * thd],
                                   rtol=1e-10, atol=1e-14)
        u, d = rng.normal(size=2), rng.normal(size=2)
        np.testing.assert_allclose(np.array(fns["Q"](x, u, d, p)).ravel(), np.r_[d, u])
        y = dict(zip([o.signal.name for o in model.outputs],
                     np.array(fns["h"](x, p)).ravel()))
        a, b = q[0], q[0] + q[1]
        np.testing.assert_allclose([y["tip_x"], y["tip_y"], y["phi1"], y["phi2"]],
                                   [prm["l1"] * np.sin(a) + prm["l2"] * np.sin(b),
                                    -prm["l1"] * np.cos(a) - prm["l2"] * np.cos(b),
                                    *(q - th)], rtol=1e-12, atol=1e-15)


def test_spring_damping_option_adds_a_damper_across_each_spring():
    model = load_plant(PLANT, spring_damping=True)
    D = model.function("D")
    prm, p, x = random_case(model)
    qd, thd = x[4:6], x[6:]
    F = np.array([prm["f1f"] * qd[0], prm["f2f"] * qd[1]])
    Ds = np.array([prm["Ds1"], prm["Ds2"]])
    Bm = np.array([prm["Bm1"], prm["Bm2"]])
    np.testing.assert_allclose(np.array(D(x, p)).ravel(),
                               np.r_[F + Ds * (qd - thd), Bm * thd - Ds * (qd - thd)],
                               rtol=1e-10)
    with pytest.raises(TypeError, match="spring_damping must be true or false"):
        load_plant(PLANT, spring_damping="yes")


def rigid_arm_rhs(prm, tau):
    """[pena_sfanfis] eq. (1)–(2) driven by the motors through rigid joints (θ = q): the motor rows
    J_m q'' + B_m q' = τ − τ_link added to the link rows, τ_link the torque eq. (1)–(2) need."""
    Jm, Bm = (np.array([prm[f"{k}1"], prm[f"{k}2"]]) for k in ("Jm", "Bm"))

    def rhs(t, x):
        M, c, G, F = eq_1_2_by_hand(prm, x[:2], x[2:])
        return np.r_[x[2:], np.linalg.solve(M + np.diag(Jm), tau - c - G - F - Bm * x[2:])]
    return rhs


def test_link_dynamics_reduce_to_pena_sfanfis_eq_1_2_in_the_stiff_spring_limit(model):
    """Link angles of the full model converge to the rigid arm's as Ks -> inf, error ~ 1/Ks."""
    rhs = model.function("rhs")
    defaults = {prm.name: prm.value for prm in model.parameters if prm.tunable}
    tau = np.array([1.5, -0.2])
    x0 = np.array([0.2, -0.3, 0.0, 0.0])
    t = np.linspace(0, 1.0, 101)
    rigid = solve_ivp(rigid_arm_rhs(defaults, tau), (0, 1), x0, method="Radau", rtol=1e-10,
                      atol=1e-12, t_eval=t).y[:2]
    errors = []
    for scale in (10.0, 100.0, 1000.0):
        prm = {**defaults, "Ks1": scale * defaults["Ks1"], "Ks2": scale * defaults["Ks2"]}
        p = [*prm.values(), *[0.0] * 8]
        # start on the spring's static deflection under the gravity torque, at rest
        G = eq_1_2_by_hand(prm, x0[:2], x0[2:])[2]
        th0 = x0[:2] + G / np.array([prm["Ks1"], prm["Ks2"]])
        full = solve_ivp(lambda tt, x: np.array(rhs(x, tau, [0, 0], p)).ravel(), (0, 1),
                         np.r_[x0[:2], th0, 0, 0, 0, 0], method="Radau", rtol=1e-10,
                         atol=1e-12, t_eval=t).y[:2]
        errors.append(np.abs(full - rigid).max())
    assert errors[0] > 3 * errors[1] > 9 * errors[2], errors
    assert errors[2] < 1e-3 * np.abs(rigid - x0[:2, None]).max()


def test_link_angles_have_relative_degree_4_with_A_equal_M_inverse_Ks_over_Jm(model):
    assert relative_degrees(model, ["q1", "q2"]) == [4, 4]
    terms = lie_terms(model, model.controlled_outputs)
    assert terms.outputs == ["q1", "q2"] and terms.relative_degree == [4, 4]
    for _ in range(20):
        prm, p, x = random_case(model)
        M = eq_1_2_by_hand(prm, x[:2], x[4:6])[0]
        A = np.linalg.solve(M, np.diag([prm["Ks1"] / prm["Jm1"], prm["Ks2"] / prm["Jm2"]]))
        ev = evaluate(model, terms, x, p)
        np.testing.assert_allclose(ev["A"], A, rtol=1e-10)
        assert ev["det"] == pytest.approx(np.linalg.det(A), rel=1e-10)


def test_spring_dampers_lower_the_relative_degree_to_3():
    """q'' then holds Ds (θ' − q'), so τ reaches q''' : A = M^-1 diag(Ds / Jm)."""
    model = load_plant(PLANT, spring_damping=True)
    terms = lie_terms(model, ["q1", "q2"])
    assert terms.relative_degree == [3, 3]
    prm, p, x = random_case(model)
    M = eq_1_2_by_hand(prm, x[:2], x[4:6])[0]
    A = np.linalg.solve(M, np.diag([prm["Ds1"] / prm["Jm1"], prm["Ds2"] / prm["Jm2"]]))
    np.testing.assert_allclose(evaluate(model, terms, x, p)["A"], A, rtol=1e-10)


def zoh_inputs(n_steps):
    """τ1, τ2, τ_d1, τ_d2 per step, piecewise constant over HOLD steps."""
    tb = (np.arange(n_steps) // HOLD) * HOLD * DT
    return np.column_stack([3 * np.sin(2 * tb), np.cos(3 * tb), 0.2 * np.sin(tb),
                            0.1 * np.cos(2 * tb)])


def test_fmu_matches_scipy_radau_over_5_s(model, plant_fmus):
    inputs = zoh_inputs(N)
    names = [o.signal.name for o in model.outputs]
    ref = radau_outputs(model, inputs, names, HOLD)
    rel = relative_errors(fmu_outputs(plant_fmus(PLANT), inputs, names), ref)
    assert np.all(rel < 1e-6), dict(zip(names, rel))


def test_leaving_the_joint_range_is_a_warning_and_the_run_goes_on(plant_fmus):
    unit = FmuUnit("plant", plant_fmus(PLANT), {"g": 0.0})
    unit.reset(0.0, DT)
    for k in range(1000):   # joint 1 is pushed past pi/4 (against B_m1 = 4 N.m.s/rad), then back
        unit.advance(k * DT, DT, np.array([6.0 if k < 400 else -6.0, 0.0, 0.0, 0.0]))
    unit.close()
    warnings = unit.advisories
    assert len(warnings) >= 1, list(unit.log)
    assert re.match(r"q1 = 0\.78\d* exceeds its range \[-0\.785398163, 0\.785398163\] at "
                    r"t = 0\.\d+ s \(joint range of \[pena_sfanfis\]", warnings[0]), warnings


def test_pid_example_tracks_the_set_points_on_the_motor_angles(tmp_path):
    result = cosim.run(ROOT / "examples" / "serial_flexible_joint_pid.toml",
                       output=tmp_path / "sfj.mcap")
    assert result.status == "completed", result.reason
    frames = result.read()
    plant = frames["plant"]
    t = plant.index.to_numpy()
    sp = [0.6 * np.sin(0.02 * np.pi * t), 0.6 * np.sin(0.03 * np.pi * t)]
    for i in (1, 2):
        np.testing.assert_allclose(frames[f"sp{i}"]["r"].to_numpy(), sp[i - 1], atol=1e-12)
        err = plant[f"theta{i}"].to_numpy() - sp[i - 1]
        assert np.abs(err[t > 2]).max() < 3e-3
        # the link lags the motor by the spring's deflection under gravity, phi = -tau / Ks
        assert np.abs(plant[f"q{i}"] - plant[f"theta{i}"] - plant[f"phi{i}"]).max() < 1e-12
    assert np.abs(plant["phi1"]).max() < 0.06 and np.abs(plant["q1"]).max() < np.pi / 4
