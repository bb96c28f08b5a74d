"""sf_anfis, madaline and st_pid as built against independent numpy re-implementations of one
step (the reference updates of tests/test_pena_sfanfis_gradients.py, α-LMS, RLS and the pole
placement of tests/test_st_pid_design.py), the Table 2 initialisation and the saturation."""

import math

import numpy as np
import pytest

from controllers.madaline import Madaline
from controllers.sf_anfis import SfAnfis, table2_sets
from controllers.st_pid import StPid, nominal_arx, pole_placement
from test_pena_sfanfis_gradients import _forward, _printed_step, _true_step
from test_st_pid_design import _joint1_arx

DT = 0.002
RNG = np.random.default_rng(4)


def _get(unit, name):
    """A local variable (a state) of the unit's FMU (FMI 2)."""
    (variable,) = (v for v in unit.md.modelVariables if v.name == name)
    return unit._fmu.getReal([variable.valueReference])[0]


def _states(unit, prefix, n):
    return np.array([_get(unit, f"state.{prefix}[{i + 1}]") for i in range(n)])


def _model(unit, j):
    """c, XC, D of joint j as (rules, inputs) arrays from the FMU's states."""
    return {k: _states(unit, f"{k}{j}", 40).reshape(5, 8) for k in ("c", "xc", "d")}


def _regressor(unit):
    return np.array([_get(unit, f"state.x_{n}") for n in
                     ("q1", "e1", "u1", "q2", "e2", "u2", "lou1", "lou2")])


@pytest.fixture(scope="module", params=["document", "gradient"])
def anfis(request):
    return request.param, SfAnfis("ctrl", learning=request.param, seed=3,
                                  rho=[0.02, 0.2], alpha=0.05, ou_sigma=0.0)


def test_initial_sets_are_table2_and_consequents_uniform(anfis):
    _, unit = anfis
    unit.reset(0.0, DT)
    xc, d = table2_sets()
    for j in (1, 2):
        p = _model(unit, j)
        np.testing.assert_array_equal(p["xc"], xc.T)
        np.testing.assert_array_equal(p["d"], d.T)
        assert np.all(np.abs(p["c"]) <= 1) and p["c"].std() > 0.4


def test_one_step_against_the_numpy_reference(anfis):
    """After 50 random steps: ŷ, the learning update (eq. 17-19 or the true gradient) and the
    control step u = sat(u_prev + ρ e Ĵ) from the numpy formulas at the FMU's own state."""
    learning, unit = anfis
    unit.reset(0.0, DT)
    step = _printed_step if learning == "document" else _true_step
    for k in range(60):
        inputs = np.r_[RNG.uniform(-0.7, 0.7, 2), RNG.uniform(-0.7, 0.7, 2), 0.0, 0.0]
        t = k * DT
        if k >= 50:
            x = _regressor(unit)
            before = {j: _model(unit, j) for j in (1, 2)}
        out = dict(zip(unit.outputs, unit.output(t, inputs)))
        unit.advance(t, DT, inputs)
        if k < 50:
            continue
        for i, j in enumerate((1, 2)):
            p = {"c": before[j]["c"], "xc": before[j]["xc"].T.T, "d": before[j]["d"]}
            y, hn, L = _forward(p, x)
            assert out[f"yhat{j}"] == pytest.approx(y, rel=1e-12, abs=1e-14)
            want = step(p, x, inputs[i])
            after = _model(unit, j)
            for key in ("c", "xc"):
                np.testing.assert_allclose(after[key], p[key] + 0.05 * want[key], rtol=1e-10,
                                           atol=1e-13)
            np.testing.assert_allclose(after["d"], np.maximum(p["d"] + 0.05 * want["d"], 0.01),
                                       rtol=1e-10, atol=1e-13)
            slot = 2 if j == 1 else 5
            dist = (x[slot] - p["xc"][:, slot]) / p["d"][:, slot] ** 2
            jhat = hn @ p["c"][:, slot] + (hn @ (dist * L) if learning == "document"
                                           else -hn @ (dist * (L - y)))
            assert out[f"jhat{j}"] == pytest.approx(jhat, rel=1e-10)
            rho = [0.02, 0.2][i]
            u = np.clip(x[slot] + rho * (inputs[2 + i] - inputs[i]) * jhat, -1.2, 1.2)
            assert out[f"u{j}"] == pytest.approx(u, rel=1e-12, abs=1e-15)
            assert out[f"tau{j}"] == pytest.approx([8.925, 0.87][i] * u, rel=1e-12)


def test_control_is_limited_to_1_2_ampere():
    unit = SfAnfis("ctrl", seed=1, rho=[50.0, 50.0], ou_sigma=0.0)
    unit.reset(0.0, DT)
    peaks = []
    for k in range(200):
        inputs = np.array([0.0, 0.0, 0.7, -0.7, 0.0, 0.0])
        peaks.append(unit.output(k * DT, inputs)[[0, 4]])
        unit.advance(k * DT, DT, inputs)
    assert np.abs(peaks).max() == pytest.approx(1.2)


def test_madaline_alpha_lms_converges_to_a_known_linear_model():
    """Identification mode: q_{l,k} = w*ᵀ[x_k; 1] with persistently exciting inputs; the
    normalised LMS drives the weights to w* (closed-form target)."""
    unit = Madaline("m", mode="identification", error_input="residual", alpha=0.5)
    unit.reset(0.0, DT)
    w_star = np.array([0.6, 0.0, 0.3, -0.2, 0.0, 0.1, 0.0, 0.0, 0.05])
    w2_star = np.array([0.1, 0.0, -0.3, 0.5, 0.0, 0.2, 0.0, 0.0, -0.05])
    q_prev = np.zeros(2)
    u_prev = np.zeros(2)
    rng = np.random.default_rng(0)
    for k in range(6000):
        x = np.array([q_prev[0], 0.0, u_prev[0], q_prev[1], 0.0, u_prev[1], 0.0, 0.0, 1.0])
        q = np.array([w_star @ x, w2_star @ x])
        u = rng.uniform(-1, 1, 2)
        unit.output(k * DT, np.r_[q, 0.0, 0.0, 0.0, 0.0, u])
        unit.advance(k * DT, DT, np.r_[q, 0.0, 0.0, 0.0, 0.0, u])
        q_prev, u_prev = q, u
    # the residual inputs e and the lou slots carry no information: their weights only decay
    for name, target in (("w1", w_star), ("w2", w2_star)):
        w = _states(unit, name, 9)
        np.testing.assert_allclose(w[[0, 2, 3, 5, 8]], target[[0, 2, 3, 5, 8]], atol=1e-3)


def test_st_pid_arx_and_gains_against_the_design_module():
    """The nominal model is the ZOH model of tests/test_st_pid_design.py; with a frozen
    estimator (P_0 = 0) the unit is the incremental PID with the pole-placement gains."""
    a1, a2, b1, b2 = _joint1_arx(0.02)
    mine = nominal_arx(0.234, 4.0, 3.75, 8.925, 0.02)
    np.testing.assert_allclose(mine, (a1, a2, b1 + b2), rtol=2e-3)
    unit = StPid("pid", p0=0.0)
    unit.period = 10
    unit.reset(0.0, DT)
    q0, q1, q2 = pole_placement(*mine, math.exp(-5.0 * 0.02))
    e_hist, u = [0.0, 0.0], 0.0
    for k in range(30):
        q = 0.01 * k
        sp = 0.3
        out = dict(zip(unit.outputs, unit.output(k * 0.02, np.array([q, sp, 0.0, 0.0]))))
        e = sp - q
        u = float(np.clip(u + q0 * e + q1 * e_hist[0] + q2 * e_hist[1], -1.2, 1.2))
        e_hist = [e, e_hist[0]]
        assert out["u1"] == pytest.approx(u, rel=1e-9, abs=1e-12)
        unit.advance(k * 0.02, 0.02, np.array([q, sp, 0.0, 0.0]))
