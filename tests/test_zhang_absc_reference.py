"""Our NN-ABSC design for [zhang_adsc] eq. (61)–(64), from its independent reference
(tests/zhang_absc_reference.py): the backstepping chain against a closed form, and the loop."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from zhang_absc_reference import (Absc, _backstepping, continuous_loop, reference_derivatives,
                                  sampled_loop)
from zhang_adsc_reference import CONDITION_56, Plant, Setup
from zhang_adsc_reference import continuous_loop as adsc_continuous_loop


def test_backstepping_chain_with_the_true_rotor_channel_is_the_linear_error_system():
    """With f̂3 = f2, φ̂3 = a2, no disturbance and no switching term, u of eq. (64) makes
    e' = A e exactly, A = [[−λ1, 1, 0, 0], [−1, −λ2, a1, 0], [0, −a1, −λ3, 1], [0, 0, −1, −k3]]:
    the sympy derivatives α1', α2', α3' checked against expm(A t) e(0)."""
    p, plant, setup = Absc(), Plant(), Setup()
    chain = _backstepping(p.lambdas, p.a1n, p.mgl_n)

    def rhs(t, x):
        e1, e2, e3, alpha3, dalpha3 = chain(*x, *reference_derivatives(setup, t))
        u = (-plant.f2(x[0], x[2]) + dalpha3 - p.k3 * (x[3] - alpha3) - e3) / plant.a2
        return plant.rhs(x, u, 0.0, 0.0)

    sol = solve_ivp(rhs, (0, 2.0), setup.x0, method="DOP853", rtol=1e-11, atol=1e-13,
                    t_eval=np.linspace(0, 2.0, 21))
    errors = np.array([chain(*x, *reference_derivatives(setup, t))[:3] + [x[3] - chain(
        *x, *reference_derivatives(setup, t))[3]] for t, x in zip(sol.t, sol.y.T)])
    l1, l2, l3 = p.lambdas
    A = np.array([[-l1, 1, 0, 0], [-1, -l2, plant.a1, 0], [0, -plant.a1, -l3, 1],
                  [0, 0, -1, -p.k3]])
    expected = np.array([expm(A * t) @ errors[0] for t in sol.t])
    np.testing.assert_allclose(errors, expected, atol=1e-7 * np.abs(errors[0]).max())


@pytest.fixture(scope="module")
def absc_continuous():
    return continuous_loop(t_end=8.0)


def test_nn_absc_tracks_worse_than_adsc_after_2_s(absc_continuous):
    """The document's ranking (Fig. 6) holds for our design: RMS e over [2, 8] s of NN-ABSC is
    above 3× that of ADSC with c2 = 61 (both continuous time)."""
    adsc = adsc_continuous_loop(CONDITION_56, t_end=8.0)
    m = absc_continuous.after(2.0)
    rms_absc = np.sqrt(np.mean(absc_continuous.e[m] ** 2))
    rms_adsc = np.sqrt(np.mean(adsc.e[adsc.after(2.0)] ** 2))
    assert absc_continuous.status == adsc.status == "ok"
    assert rms_absc > 3 * rms_adsc
    assert np.linalg.norm(absc_continuous.z[:, :5], axis=1).max() < 100     # weights bounded
    assert absc_continuous.z[:, 5].min() > Absc().phi_min                   # φ̂3 never floored


def test_nn_absc_sampled_at_2_ms_is_within_5_percent_of_continuous_time(absc_continuous):
    sampled = sampled_loop(t_end=8.0)
    halved = sampled_loop(t_end=8.0, substeps=2)
    rms = [np.sqrt(np.mean(r.e[r.after(2.0)] ** 2)) for r in (absc_continuous, sampled, halved)]
    assert rms[1] == pytest.approx(rms[0], rel=0.05)
    assert rms[2] == pytest.approx(rms[1], rel=0.01)
