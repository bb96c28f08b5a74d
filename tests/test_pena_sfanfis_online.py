"""eda_mago_online (EDA-MAGO in the loop) and sf_anfis's gene inputs: on a problem with a known
optimum the applied genes converge to it; a seed repeats the run; the window objective is the
hand sum of squared errors; gene inputs held at the parameters' values give the parameters' run."""

import numpy as np

from controllers.eda_mago_online import GENES, EdaMagoOnline
from controllers.sf_anfis import SfAnfis

DT = 0.002
LOWER = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
UPPER = np.array([1.0, 2.0, 1.0, 0.5, 1.0, 0.5])
OPTIMUM = np.array([0.3, 1.4, 0.7, 0.1, 0.25, 0.4])


def _drive(unit, windows, window):
    """A plant whose error on joint 1 is the distance of the applied genes from OPTIMUM
    (relative to the box), joint 2 error-free: the window's Σe² is window × that distance²,
    minimal (0) exactly at OPTIMUM. Returns the applied genes, one row per window."""
    unit.reset(0.0, DT)
    applied = []
    for k in range(windows * window):
        genes = unit.output(k * DT, np.zeros(4))[:len(GENES)].copy()
        if k % window == 0:
            applied.append(genes)
        e1 = np.linalg.norm((genes - OPTIMUM) / (UPPER - LOWER))
        unit.advance(k * DT, DT, np.array([e1, 0.0, 0.3, 0.3]))
    return np.array(applied)


def _tuner(seed, window=5):
    return EdaMagoOnline("tuner", lower=list(LOWER), upper=list(UPPER), window=window,
                         seed=seed)


def test_online_genes_converge_to_a_known_optimum():
    applied = _drive(_tuner(seed=7), windows=400, window=5)
    first = np.abs(applied[:10] - OPTIMUM) / (UPPER - LOWER)  # the uniform initial population
    last = np.abs(applied[-20:] - OPTIMUM) / (UPPER - LOWER)
    assert first.mean() > 0.15
    assert last.max() < 0.05, last.max()


def test_window_objective_is_the_sum_of_squared_errors():
    unit = _tuner(seed=1, window=4)
    unit.reset(0.0, DT)
    errors = np.array([[0.1, -0.2], [0.3, 0.0], [-0.05, 0.4], [0.2, 0.1]])
    for k, (e1, e2) in enumerate(errors):
        y = unit.output(k * DT, np.zeros(4))
        assert y[-1] == 0.0  # no window finished yet
        unit.advance(k * DT, DT, np.array([1.0 + e1, 1.0, -0.5 + e2, -0.5]))
    y = unit.output(4 * DT, np.zeros(4))
    assert np.isclose(y[-1], np.sum(errors**2), rtol=1e-12)
    x, f = unit.core.best
    assert np.isclose(f, np.sum(errors**2)) and np.all((LOWER <= x) & (x <= UPPER))


def test_a_seed_repeats_the_run_and_another_seed_does_not():
    a = _drive(_tuner(seed=11), windows=60, window=3)
    b = _drive(_tuner(seed=11), windows=60, window=3)
    c = _drive(_tuner(seed=12), windows=60, window=3)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    unit = _tuner(seed=11, window=3)
    np.testing.assert_array_equal(_drive(unit, 60, 3), _drive(unit, 60, 3))  # reset repeats


def test_gene_inputs_at_the_parameter_values_reproduce_the_parameters_run():
    rho, theta, sigma = (0.02, 0.2), (0.3, 0.5), (0.01, 0.02)
    common = dict(seed=5, alpha=0.05, rho=list(rho), ou_theta=list(theta),
                  ou_sigma=list(sigma))
    fixed = SfAnfis("fixed", **common)
    online = SfAnfis("online", gene_inputs=True, **common)
    assert set(GENES) <= set(online.inputs) and not set(GENES) & set(fixed.inputs)
    genes = {"rho1": rho[0], "rho2": rho[1], "theta1": theta[0], "theta2": theta[1],
             "sigma1": sigma[0], "sigma2": sigma[1]}
    rng = np.random.default_rng(2)
    fixed.reset(0.0, DT)
    online.reset(0.0, DT)
    peak = 0.0
    for k in range(200):
        t = k * DT
        signals = {"q1": 0.3 * np.sin(t) + 0.01 * rng.standard_normal(), "q2": 0.2 * t,
                   "sp1": 0.3 * np.sin(t + 0.1), "sp2": 0.25 * t, "f1": float(k > 50),
                   "f2": float(k > 120)}
        u_fixed = np.array([signals[p] for p in fixed.inputs])
        u_online = np.array([{**signals, **genes}[p] for p in online.inputs])
        y = fixed.output(t, u_fixed)
        np.testing.assert_array_equal(online.output(t, u_online), y)
        peak = max(peak, np.abs(y[list(fixed.outputs).index("u1")]))
        fixed.advance(t, DT, u_fixed)
        online.advance(t, DT, u_online)
    assert peak > 1e-3  # the control law acted
