"""The generalized-delta-rule updates of [pena_sfanfis] eq. (17)–(19) and the control Jacobian
of eq. (21)/(23) against the true gradient of the stated error eq. (16), derived by sympy for
the normalized first-order Sugeno model of eq. (3)–(9) with product Gaussian memberships
(eq. 32), and by finite differences. Reference for docs/controllers/sf_anfis.md."""

import numpy as np
import pytest

sp = pytest.importorskip("sympy")

N_RULES, N_INPUTS = 3, 2


def _model(n_rules: int, n_inputs: int):
    x = sp.symbols(f"x0:{n_inputs}", real=True)
    c = sp.Matrix(n_rules, n_inputs, lambda j, i: sp.Symbol(f"c{j}{i}", real=True))
    xc = sp.Matrix(n_rules, n_inputs, lambda j, i: sp.Symbol(f"XC{j}{i}", real=True))
    d = sp.Matrix(n_rules, n_inputs, lambda j, i: sp.Symbol(f"D{j}{i}", positive=True))
    h = [sp.exp(-sp.Rational(1, 2) * sum(((xc[j, i] - x[i]) / d[j, i]) ** 2
                                         for i in range(n_inputs))) for j in range(n_rules)]
    s = sum(h)
    L = [sum(c[j, i] * x[i] for i in range(n_inputs)) for j in range(n_rules)]
    y = sum(h[j] * L[j] for j in range(n_rules)) / s
    target = sp.Symbol("yd", real=True)
    err = sp.Rational(1, 2) * (target - y) ** 2  # eq. (16)
    return dict(x=x, c=c, xc=xc, d=d, h=h, s=s, L=L, y=y, yd=target, E=err)


M = _model(N_RULES, N_INPUTS)
RNG = np.random.default_rng(18)


def _point(model, rng):
    vals = {v: rng.uniform(-0.8, 0.8) for v in model["x"]}
    vals.update({v: rng.uniform(-1, 1) for v in model["c"]})
    vals.update({v: rng.uniform(-0.5, 0.5) for v in model["xc"]})
    vals.update({v: rng.uniform(0.2, 0.6) for v in model["d"]})
    vals[model["yd"]] = rng.uniform(-0.8, 0.8)
    return vals


def _num(expr, vals):
    """expr at vals, through a lambdified (cached) function of every model symbol."""
    keys = tuple(sorted(vals, key=str))
    fn = _LAMBDAS.get((expr, keys))
    if fn is None:
        fn = _LAMBDAS[(expr, keys)] = sp.lambdify(keys, expr, "mpmath")
    return float(fn(*[vals[k] for k in keys]))


_LAMBDAS: dict = {}


def _pieces(model, vals):
    h = np.array([_num(hj, vals) for hj in model["h"]])
    L = np.array([_num(Lj, vals) for Lj in model["L"]])
    hn = h / h.sum()
    y = float(hn @ L)
    e = vals[model["yd"]] - y
    return h, hn, L, y, e


POINTS = [_point(M, RNG) for _ in range(3)]


def _minus_grad(name, vals):
    """−∂E/∂p for every p of the rules × inputs matrix M[name], at vals (sympy)."""
    return np.array([[-_num(sp.diff(M["E"], M[name][j, i]), vals) for i in range(N_INPUTS)]
                     for j in range(N_RULES)])


@pytest.mark.parametrize("vals", POINTS)
def test_eq17_is_the_true_gradient_for_the_consequents(vals):
    _, hn, _, _, e = _pieces(M, vals)
    x = np.array([vals[v] for v in M["x"]])
    eq17 = e * hn[:, None] * x[None, :]
    assert np.allclose(eq17, _minus_grad("c", vals), rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("vals", POINTS)
def test_eq18_lacks_the_normalisation_term_minus_y(vals):
    """−∂E/∂XC_ji = e hn_j (x_i − XC_ji)/D_ji² (L_j − y); printed eq. (18) has L_j."""
    _, hn, L, y, e = _pieces(M, vals)
    grad = _minus_grad("xc", vals)
    for j in range(N_RULES):
        for i in range(N_INPUTS):
            true = grad[j, i]
            z = (vals[M["x"][i]] - vals[M["xc"][j, i]]) / vals[M["d"][j, i]] ** 2
            assert e * hn[j] * z * (L[j] - y) == pytest.approx(true, rel=1e-12, abs=1e-15)
            printed = e * hn[j] * z * L[j]
            assert printed - true == pytest.approx(e * hn[j] * z * y, rel=1e-10, abs=1e-15)
            assert abs(printed - true) > 1e-6


@pytest.mark.parametrize("vals", POINTS)
def test_eq19_is_not_the_width_gradient(vals):
    """−∂E/∂D_ji = e hn_j (x_i − XC_ji)²/D_ji³ (L_j − y) per input; with one width per rule,
    −∂E/∂D_j = e hn_j Σ_i (x_i − XC_ji)²/D_j³ (L_j − y). Printed eq. (19):
    e hn_j Σ_i (XC_ji − x_i)/σ_j² L_j — linear in the distance, D², opposite sign to (18)."""
    _, hn, L, y, e = _pieces(M, vals)
    grad = _minus_grad("d", vals)
    for j in range(N_RULES):
        for i in range(N_INPUTS):
            true = grad[j, i]
            dist, width = vals[M["x"][i]] - vals[M["xc"][j, i]], vals[M["d"][j, i]]
            assert e * hn[j] * dist**2 / width**3 * (L[j] - y) \
                == pytest.approx(true, rel=1e-12, abs=1e-15)
        printed = e * hn[j] * sum((vals[M["xc"][j, i]] - vals[M["x"][i]])
                                  / vals[M["d"][j, i]] ** 2 for i in range(N_INPUTS)) * L[j]
        shared = e * hn[j] * sum((vals[M["x"][i]] - vals[M["xc"][j, i]]) ** 2
                                 for i in range(N_INPUTS)) * (L[j] - y)
        assert abs(printed) > 1e-6 and abs(printed - shared) > 1e-6


def test_eq19_has_the_opposite_sign_of_eq18_for_one_input():
    x, xc, d, e, hn, L = 0.3, -0.1, 0.25, 0.05, 0.4, 0.7
    eq18 = e * hn * (x - xc) / d**2 * L
    eq19 = e * hn * (xc - x) / d**2 * L
    assert eq19 == -eq18


def test_one_rule_the_premise_does_not_matter_but_eq18_moves_it():
    """With n_o = 1, hn ≡ 1 and y = Σ c_i x_i: ∂E/∂XC = ∂E/∂D = 0 exactly, while eq. (18)
    and (19) still change XC and D whenever e L ≠ 0."""
    one = _model(1, 2)
    vals = _point(one, np.random.default_rng(3))
    assert sp.simplify(sp.diff(one["E"], one["xc"][0, 0])) == 0
    assert sp.simplify(sp.diff(one["E"], one["d"][0, 1])) == 0
    _, hn, L, _, e = _pieces(one, vals)
    z = (vals[one["x"][0]] - vals[one["xc"][0, 0]]) / vals[one["d"][0, 0]] ** 2
    assert abs(e * hn[0] * z * L[0]) > 1e-4


@pytest.mark.parametrize("vals", POINTS)
def test_control_jacobian_of_eq21_23_has_the_wrong_sign_and_lacks_minus_y(vals):
    """∂y/∂x_u = Σ_j hn_j c_ju + Σ_j hn_j (XC_ju − x_u)/D_ju² (L_j − y) (true);
    eq. (23) summed over j: Σ_j hn_j (x_u − XC_ju)/D_ju² L_j + Σ_j hn_j c_ju."""
    _, hn, L, y, _ = _pieces(M, vals)
    u = 1  # take input 1 as the control input x_u
    true = _num(sp.diff(M["y"], M["x"][u]), vals)
    z = np.array([(vals[M["xc"][j, u]] - vals[M["x"][u]]) / vals[M["d"][j, u]] ** 2
                  for j in range(N_RULES)])
    cu = np.array([vals[M["c"][j, u]] for j in range(N_RULES)])
    assert float(hn @ cu + hn @ (z * (L - y))) == pytest.approx(true, rel=1e-12)
    printed = float(hn @ (-z * L) + hn @ cu)
    assert abs(printed - true) > 1e-6


def test_eq20_as_printed_differs_from_eq21():
    """eq. (20) u_k = u_{k−1} − ρ ∂e/∂u; with e = yd − y that is u + ρ ∂y/∂u (no factor e).
    eq. (21) is u + ρ e ∂y/∂u = u − ρ ∂(½ e²)/∂u: the derivative is of e², eq. (16)."""
    u, rho, yd = sp.symbols("u rho yd", real=True)
    y = sp.Function("y")(u)
    e = yd - y
    eq20 = -rho * sp.diff(e, u)
    eq21 = -rho * sp.diff(e**2 / 2, u)
    assert sp.simplify(eq20 - rho * sp.diff(y, u)) == 0
    assert sp.simplify(eq21 - rho * e * sp.diff(y, u)) == 0
    assert sp.simplify(eq20 - eq21) != 0


def _numeric_model(n_rules, n_inputs, rng):
    return dict(c=rng.uniform(-1, 1, (n_rules, n_inputs)),
                xc=rng.uniform(-0.5, 0.5, (n_rules, n_inputs)),
                d=rng.uniform(0.2, 0.6, (n_rules, n_inputs)))


def _forward(p, x):
    logh = -0.5 * np.sum(((p["xc"] - x) / p["d"]) ** 2, axis=1)
    hn = np.exp(logh - logh.max())
    hn /= hn.sum()
    L = p["c"] @ x
    return float(hn @ L), hn, L


def _true_step(p, x, yd):
    y, hn, L = _forward(p, x)
    e = yd - y
    dist = x - p["xc"]
    w = (e * hn * (L - y))[:, None]
    return {"c": e * hn[:, None] * x[None, :], "xc": w * dist / p["d"] ** 2,
            "d": w * dist**2 / p["d"] ** 3}


def _printed_step(p, x, yd):
    y, hn, L = _forward(p, x)
    e = yd - y
    dist = x - p["xc"]
    w = (e * hn * L)[:, None]
    eq19 = e * hn * L * np.sum(-dist / p["d"] ** 2, axis=1)
    return {"c": e * hn[:, None] * x[None, :], "xc": w * dist / p["d"] ** 2,
            "d": np.repeat(eq19[:, None], x.size, axis=1)}


def _err(p, x, yd):
    return 0.5 * (yd - _forward(p, x)[0]) ** 2


def test_true_gradient_matches_finite_differences_in_the_8_input_5_rule_model():
    """The C-ARMA(1,1,1,1) size: 8 inputs, 5 rules; central differences, step 1e-6."""
    rng = np.random.default_rng(7)
    p, x, yd = _numeric_model(5, 8, rng), rng.uniform(-0.8, 0.8, 8), 0.3
    step = _true_step(p, x, yd)
    for key in ("c", "xc", "d"):
        for j, i in ((0, 0), (2, 5), (4, 7)):
            plus = {k: v.copy() for k, v in p.items()}
            minus = {k: v.copy() for k, v in p.items()}
            plus[key][j, i] += 1e-6
            minus[key][j, i] -= 1e-6
            fd = -(_err(plus, x, yd) - _err(minus, x, yd)) / 2e-6
            assert step[key][j, i] == pytest.approx(fd, rel=1e-5, abs=1e-10)


def test_printed_premise_updates_can_increase_the_error():
    """The true-gradient step with a small α never increases E (first order); the printed
    eq. (18)–(19) step (premise parameters only) increases it at a sizeable share of random
    states: it is not a descent direction."""
    rng = np.random.default_rng(11)
    alpha, worse_printed, worse_true, n = 1e-4, 0, 0, 400
    for _ in range(n):
        p, x, yd = _numeric_model(5, 8, rng), rng.uniform(-0.8, 0.8, 8), rng.uniform(-0.8, 0.8)
        e0 = _err(p, x, yd)
        for step_fn, counter in ((_true_step, "true"), (_printed_step, "printed")):
            s = step_fn(p, x, yd)
            q = {"c": p["c"], "xc": p["xc"] + alpha * s["xc"], "d": p["d"] + alpha * s["d"]}
            if _err(q, x, yd) > e0 + 1e-15:
                if counter == "true":
                    worse_true += 1
                else:
                    worse_printed += 1
    assert worse_true == 0
    assert worse_printed > n // 10
