"""[pena_sfanfis] eq. (45), the oscillatory dynamics at operating points with a change of
direction, derived from its own eq. (43)–(44) by Lagrange's equation; the printed eq. (45) does
not follow. The derivation, its equilibrium and small-oscillation frequency (checked against a
scipy integration of the derived equation) are the reference for the oscillator disturbance
unit (docs/controllers/pena_sfanfis_setup.md)."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.signal import find_peaks

sp = pytest.importorskip("sympy")

t = sp.Symbol("t")
m, l, g, k1, k2, R1, R2, b = sp.symbols("m l g k1 k2 R1 R2 b", positive=True)
f = sp.Symbol("f", real=True)
q = sp.Function("q")(t)
qd, qdd = q.diff(t), q.diff(t, 2)
Q, QD = sp.symbols("Q QD")  # q and q' as plain symbols


def _plain(expr):
    return expr.subs(qdd, sp.Symbol("QDD")).subs(qd, QD).subs(q, Q)


# eq. (43)–(44) as printed; b: a Rayleigh damper ½ b q'², the dissipation eq. (45) writes as f q'.
T = sp.Rational(2, 3) * m * l**2 * qd**2
U = m * g * (l - l * sp.sin(q)) + k1 * (2 * R1 * sp.sin(q)) ** 2 / 2 \
    + k2 * (R1 - 2 * R2 * sp.sin(q)) ** 2 / 2
lagrange = T.diff(qd).diff(t) - T.diff(q) + U.diff(q) + b * qd  # = 0
QDD_DERIVED = _plain(sp.solve(sp.Eq(lagrange, 0), qdd)[0])

# the closed form written in the docs
DERIVED = (3 * g / (4 * l) * sp.cos(Q) - 3 * k1 * R1**2 / (m * l**2) * sp.sin(Q) * sp.cos(Q)
           + 3 * k2 * R2 / (2 * m * l**2) * (R1 - 2 * R2 * sp.sin(Q)) * sp.cos(Q)
           - 3 * b / (4 * m * l**2) * QD)
# eq. (45) as printed
PRINTED = (sp.Rational(3, 4) * g * sp.cos(Q) - 3 * R1 * k1 / (2 * m * l) * sp.sin(Q) * sp.cos(Q)
           + sp.Rational(3, 2) * (R1 - 2 * R2 * sp.sin(Q)) * sp.cos(Q) + f * QD)


def test_eq43_is_a_point_mass_plus_a_rod_about_its_end():
    """T = ½ m l² q'² + ½ I q'² = (2/3) m l² q'² holds for I = m l²/3 only."""
    inertia = sp.Symbol("I", positive=True)
    sol = sp.solve(sp.Eq(m * l**2 / 2 + inertia / 2, sp.Rational(2, 3) * m * l**2), inertia)
    assert sol == [m * l**2 / 3]


def test_lagrange_on_eq43_44_gives_the_documented_closed_form():
    assert sp.simplify(QDD_DERIVED - DERIVED) == 0


def test_printed_eq45_differs_from_the_derivation():
    diff = sp.expand(PRINTED - DERIVED)
    assert diff != 0
    # term by term: gravity lacks 1/l, the k1 term has R1 and l to the first power and 3/2
    # for 3, the k2 term lacks k2 R2/(m l²), and the damper has the sign of an energy source
    by_term = {
        "gravity": (sp.Rational(3, 4) * g, 3 * g / (4 * l)),
        "k1": (-3 * R1 * k1 / (2 * m * l), -3 * k1 * R1**2 / (m * l**2)),
        "k2": (sp.Rational(3, 2), 3 * k2 * R2 / (2 * m * l**2)),
    }
    for printed, derived in by_term.values():
        assert sp.simplify(printed - derived) != 0
    # they agree only on the special set m = l = 1, R1 = 1/2, k2 R2 = 1, f = -3b/4
    special = {m: 1, l: 1, R1: sp.Rational(1, 2), k2: 1 / R2, f: -sp.Rational(3, 4) * b}
    assert sp.simplify((PRINTED - DERIVED).subs(special)) == 0


def test_printed_eq45_is_dimensionally_inconsistent_and_the_derivation_is_not():
    """Change the unit of length by λ: l, R → λ l, λ R; g → λ g; k [N/m = kg/s²] unchanged;
    b [N·m·s] → λ² b. q'' [1/s²] must not change."""
    lam = sp.Symbol("lambda", positive=True)
    scale = {l: lam * l, R1: lam * R1, R2: lam * R2, g: lam * g, b: lam**2 * b}
    assert sp.simplify(DERIVED.subs(scale, simultaneous=True) - DERIVED) == 0
    printed_scaled = PRINTED.subs(scale, simultaneous=True)
    assert sp.simplify(printed_scaled - PRINTED) != 0
    # the printed gravity and [R1 − 2 R2 sin q] terms carry a length; the k1 term does not
    gravity = sp.Rational(3, 4) * g * sp.cos(Q)
    assert sp.simplify(gravity.subs(scale, simultaneous=True) / gravity) == lam


PARAMS = dict(m=0.157, l=0.202, g=9.81, k1=400.0, k2=300.0, R1=0.02, R2=0.015, b=0.0)


def _equilibrium_and_frequency(p):
    """sin q* = (m g l + 2 k2 R1 R2) / (4 (k1 R1² + k2 R2²)),
    ω² = 3 (k1 R1² + k2 R2²) cos² q* / (m l²)."""
    s = (p["m"] * p["g"] * p["l"] + 2 * p["k2"] * p["R1"] * p["R2"]) \
        / (4 * (p["k1"] * p["R1"] ** 2 + p["k2"] * p["R2"] ** 2))
    qs = np.arcsin(s)
    w2 = 3 * (p["k1"] * p["R1"] ** 2 + p["k2"] * p["R2"] ** 2) * np.cos(qs) ** 2 \
        / (p["m"] * p["l"] ** 2)
    return qs, np.sqrt(w2)


def test_equilibrium_and_small_oscillation_frequency_closed_forms():
    subs = {m: PARAMS["m"], l: PARAMS["l"], g: PARAMS["g"], k1: PARAMS["k1"],
            k2: PARAMS["k2"], R1: PARAMS["R1"], R2: PARAMS["R2"], b: 0}
    qs, w = _equilibrium_and_frequency(PARAMS)
    acc = sp.lambdify((Q, QD), DERIVED.subs(subs))
    assert abs(acc(qs, 0.0)) < 1e-12
    # linearisation by sympy: −∂q''/∂q at q*
    stiffness = -sp.diff(DERIVED.subs(subs), Q)
    assert float(stiffness.subs({Q: qs, QD: 0})) == pytest.approx(w**2, rel=1e-12)
    # integration of the nonlinear derived equation from a small displacement
    sol = solve_ivp(lambda _t, y: [y[1], acc(y[0], y[1])], (0, 5.0), [qs + 1e-4, 0.0],
                    method="DOP853", rtol=1e-11, atol=1e-14, max_step=1e-3,
                    dense_output=True)
    tt = np.linspace(0, 5.0, 500001)
    peaks, _ = find_peaks(sol.sol(tt)[0])
    period = np.mean(np.diff(tt[peaks]))
    assert 2 * np.pi / period == pytest.approx(w, rel=1e-4)


def test_printed_sign_of_the_friction_term_pumps_energy():
    """With f > 0 (a viscosity coefficient, [pena_sfanfis] after eq. (2)) the printed + f q' makes
    the oscillation grow; the derived − 3b/(4 m l²) q' makes it decay."""
    subs = {m: PARAMS["m"], l: PARAMS["l"], g: PARAMS["g"], k1: PARAMS["k1"],
            k2: PARAMS["k2"], R1: PARAMS["R1"], R2: PARAMS["R2"]}
    qs, w = _equilibrium_and_frequency(PARAMS)
    coeff = 0.05 * w  # a damping rate of 5 % of ω in both
    printed = sp.lambdify((Q, QD), (DERIVED.subs(b, 0) + f * QD).subs(subs).subs(f, coeff))
    derived = sp.lambdify((Q, QD), DERIVED.subs(subs).subs(
        b, coeff * 4 * PARAMS["m"] * PARAMS["l"] ** 2 / 3))
    amplitudes = {}
    for name, acc in (("printed", printed), ("derived", derived)):
        period = 2 * np.pi / w
        sol = solve_ivp(lambda _t, y: [y[1], acc(y[0], y[1])], (0, 20 * period),
                        [qs + 1e-3, 0.0], rtol=1e-10, atol=1e-13, dense_output=True)
        last = sol.sol(np.linspace(19 * period, 20 * period, 1001))[0]
        amplitudes[name] = np.max(np.abs(last - qs))
    assert amplitudes["printed"] > 1e-2   # grown by e^{0.05 · 40π / 2} ≈ 23
    assert amplitudes["derived"] < 1e-4   # decayed by the same factor
