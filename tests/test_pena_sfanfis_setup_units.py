"""[pena_sfanfis] plant setup as built: the rigid variant of serial_flexible_joint against the
hand-written eq. (1)–(2) with rigidly coupled motors (test_serial_flexible_joint.rigid_arm_rhs),
its FMU against scipy Radau, and the opcd_setup unit against a numpy/scipy re-implementation of
Table 1's signals, the gate, the derived eq. (45) with kicks and the OU recursion."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from controllers.opcd import OpcdSetup
from cosim.core.fmu_unit import FmuUnit
from fmu_src.export.build import plant_fmu
from fmu_src.plants import load_plant
from test_serial_flexible_joint import rigid_arm_rhs

DT = 0.002


@pytest.fixture(scope="module")
def rigid():
    return load_plant("serial_flexible_joint", joints="rigid")


def _defaults(model):
    return {p.name: p.value for p in model.parameters if p.tunable}


def test_rigid_variant_is_eq_1_2_with_the_motors_on_the_joints(rigid):
    rhs = rigid.function("rhs")
    prm = _defaults(rigid)
    ref_prm = {**prm, "Ks1": 1.0, "Ks2": 1.0}
    rng = np.random.default_rng(3)
    p = [v for k, v in prm.items()] + [0.0] * 4
    for _ in range(20):
        x, tau, d = rng.uniform(-1, 1, 4), rng.normal(size=2), rng.normal(size=2)
        got = np.array(rhs(x, tau, d, p)).ravel()
        want = rigid_arm_rhs(ref_prm, tau + d)(0.0, x)
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12)
    assert [o.signal.name for o in rigid.outputs][:4] == ["q1", "q2", "q1_dot", "q2_dot"]
    with pytest.raises(ValueError, match="joints must be one of"):
        load_plant("serial_flexible_joint", joints="stiff")


def test_rigid_fmu_matches_radau_over_2_s(rigid):
    unit = FmuUnit("plant", plant_fmu("serial_flexible_joint", options={"joints": "rigid"}), {})
    unit.reset(0.0, DT)
    prm = {**_defaults(rigid), "Ks1": 1.0, "Ks2": 1.0}
    tau = np.array([2.0, 0.3])
    n = 1000
    for k in range(n):
        unit.advance(k * DT, DT, np.r_[tau, 0.0, 0.0])
    got = unit.output(n * DT, np.r_[tau, 0.0, 0.0])[:4]
    unit.close()
    ref = solve_ivp(rigid_arm_rhs(prm, tau), (0, n * DT), np.zeros(4), method="Radau",
                    rtol=1e-11, atol=1e-13).y[:, -1]
    np.testing.assert_allclose(got, ref, rtol=1e-6, atol=1e-9)


# --- opcd_setup ---------------------------------------------------------------------------
P = dict(A=math.pi / 4, w=(0.02 * math.pi, 0.03 * math.pi), m=(1.578, 0.157), l=0.202,
         R1=0.020, R2=0.015, k=(9345.0, 3944.0), b=(0.131, 0.0279), kappa=0.05)


def _qdd(q, qd, j):
    m, l, r1, r2, k, b, g = P["m"][j], P["l"], P["R1"], P["R2"], P["k"][j], P["b"][j], 9.81
    return (3 * g / (4 * l) * np.cos(q) - 3 * k * r1**2 / (m * l**2) * np.sin(q) * np.cos(q)
            + 3 * k * r2 / (2 * m * l**2) * (r1 - 2 * r2 * np.sin(q)) * np.cos(q)
            - 3 * b / (4 * m * l**2) * qd)


def _reference_oscillation(j, t_end):
    """d(t) on the sample grid: DOP853 between samples, kicked at sign changes of s − s_d."""
    m, l, r1, r2, k = P["m"][j], P["l"], P["R1"], P["R2"], P["k"][j]
    q_star = math.asin((m * 9.81 * l + 2 * k * r1 * r2) / (4 * (k * r1**2 + k * r2**2)))
    w = P["w"][j]
    x, side, out = np.array([q_star, 0.0]), 0.0, []
    for n in range(int(round(t_end / DT)) + 1):
        t = n * DT
        s, sd = P["A"] * np.sin(w * t), P["A"] * np.sin(w * (t - 0.25 * math.pi / w))
        out.append(x[0] - q_star)
        if side * (s - sd) < 0:
            x = x + [P["kappa"] * sd, 0.0]
        side = s - sd
        x = solve_ivp(lambda _, y: [y[1], _qdd(y[0], y[1], j)], (0, DT), x, method="DOP853",
                      rtol=1e-11, atol=1e-13).y[:, -1]
    return np.array(out)


def test_opcd_setup_signals_gate_oscillation_and_ou():
    """Over 26 s (joint 2's first OPCD at 20.8 s, a kick of κ·s_d): signals and gate exact,
    the oscillation within RK4's error of DOP853, the OU deviation zero outside the gate and
    the measured angle the sum."""
    unit = OpcdSetup("setup", seed=5, ou_theta=2.0, ou_sigma=0.01)
    unit.reset(0.0, DT)
    names = unit.outputs
    t_end, rows = 26.0, []
    for n in range(int(round(t_end / DT)) + 1):
        rows.append(unit.output(n * DT, np.array([0.1, -0.2])).copy())
        unit.advance(n * DT, DT, np.array([0.1, -0.2]))
    Y = dict(zip(names, np.array(rows).T))
    t = np.arange(len(rows)) * DT
    for j in (0, 1):
        w = P["w"][j]
        s, sd = P["A"] * np.sin(w * t), P["A"] * np.sin(w * (t - 0.25 * math.pi / w))
        np.testing.assert_allclose(Y[f"sp{j + 1}"], s, atol=1e-12)
        np.testing.assert_allclose(Y[f"sd{j + 1}"], sd, atol=1e-12)
        np.testing.assert_array_equal(Y[f"f{j + 1}"], (np.abs(sd) >= np.abs(s)).astype(float))
        d = _reference_oscillation(j, t_end)
        # joint 2's first crossing is at 20.8 s (a kick), joint 1's at 31.25 s (at rest until then)
        assert np.abs(d).max() > 0.02 if j == 1 else np.abs(d).max() < 1e-12
        np.testing.assert_allclose(Y[f"d{j + 1}"], d, atol=1e-6 * np.abs(d).max() + 1e-9)
        ou = Y[f"ou{j + 1}"]
        on = Y[f"f{j + 1}"] == 1
        assert np.all(ou[~on] == 0) and np.any(ou[on] != 0)
        np.testing.assert_allclose(Y[f"y{j + 1}"], [0.1, -0.2][j] + Y[f"d{j + 1}"] + ou,
                                   atol=1e-14)
