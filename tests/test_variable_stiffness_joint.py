"""variable_stiffness_joint ([ye_vsj]): the derivation against eq. (1) by hand, the Lie terms
against sympy and the hand closed form (eq. 11 is a paper erratum), the FMU against scipy
Radau, the physical-range error through the FMU and the master, and the eq. (69) closed loop.

fmpy validation, libcosim vs fmpy and the other FMU-level checks are in test_fmi_export.py,
parametrized over every plant."""

from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

import cosim
from controllers.feedback_linearization import chain_gains
from cosim.core.fmu_unit import FmuError, FmuUnit
from cosim.library.trajectories import DampedSines
from fmu_src.model.lie import evaluate, lie_terms, relative_degrees
from fmu_src.plants import load_plant
from zoh import fmu_outputs, radau_outputs, relative_errors

ROOT = Path(__file__).resolve().parents[1]
PLANT = "variable_stiffness_joint"
DT = 0.002          # s, communication step
HOLD = 50           # inputs change every HOLD steps (0.1 s); zero-order hold in between
N = int(round(5.0 / DT))
TABLE_1 = dict(H=0.09, C=0.2, J_p=0.105, J_s=0.00082, C_p=10.255, C_s=0.158, k_s=1e4,
               Omega=0.015, n=0.006)
rng = np.random.default_rng(4)


@pytest.fixture(scope="module")
def model():
    return load_plant(PLANT)


@pytest.fixture(scope="module")
def fmu(plant_fmus):
    return plant_fmus(PLANT)


def random_case():
    """Parameters within ±50 % of Table 1 (p vector, with zero initial-state parameters), and a
    state [q, θ_p, θ_s, q', θ_p', θ_s'] with the pivot inside the chute."""
    prm = {k: v * rng.uniform(0.5, 1.5) for k, v in TABLE_1.items()}
    theta_s = rng.uniform(0.05, 0.95) * prm["Omega"] / prm["n"]
    x = np.r_[rng.normal(size=2), theta_s, rng.normal(size=3) * 2]
    return prm, [*prm.values(), *[0.0] * 6], x


def eq_1_by_hand(prm, x):
    """[ye_vsj] eq. (1) as printed: M, c, G, ∂D/∂q' and the input/disturbance map Q."""
    H, C, J_p, J_s, C_p, C_s, k_s, Om, n = prm.values()
    q, th_p, th_s, qd, th_pd, th_sd = x
    phi, delta = q - th_p, n * th_s
    K = 2 * k_s * delta**2 * Om**2 / (Om - delta) ** 2
    tau_k = K * phi
    tau_R = 2 * k_s * n**2 * th_s * phi**2 * Om**3 / (Om - n * th_s) ** 3
    return (np.diag([H, J_p, J_s]), np.zeros(3), np.array([tau_k, -tau_k, tau_R]),
            np.array([C * qd, C_p * th_pd, C_s * th_sd]), K)


def test_euler_lagrange_reproduces_ye_vsj_eq_1_term_by_term(model):
    fns = {k: model.function(k) for k in ("M", "c", "G", "D", "Q", "rhs", "h")}
    for _ in range(50):
        prm, p, x = random_case()
        M, c, G, D, K = eq_1_by_hand(prm, x)
        np.testing.assert_allclose(np.array(fns["M"](x, p)), M, rtol=1e-12)
        np.testing.assert_allclose(np.array(fns["c"](x, p)).ravel(), c, atol=1e-12)
        np.testing.assert_allclose(np.array(fns["G"](x, p)).ravel(), G, rtol=1e-10)
        np.testing.assert_allclose(np.array(fns["D"](x, p)).ravel(), D, rtol=1e-12)
        u, d = rng.normal(size=2), rng.normal(size=3)   # τ_p, τ_s; τ_e, τ_pf, τ_sf
        Q = np.array([d[0], u[0] - d[1], u[1] - d[2]])
        np.testing.assert_allclose(np.array(fns["Q"](x, u, d, p)).ravel(), Q, rtol=1e-12)
        acc = np.linalg.solve(M, Q - c - G - D)
        np.testing.assert_allclose(np.array(fns["rhs"](x, u, d, p)).ravel(),
                                   np.r_[x[3:], acc], rtol=1e-10, atol=1e-10)
        y = np.array(fns["h"](x, p)).ravel()
        np.testing.assert_allclose(y[:3], [x[0], K, x[0] - x[1]], rtol=1e-12)


def sympy_lie_terms():
    """An independent derivation: Euler–Lagrange, state space and Lie derivatives in sympy,
    from the same energies. Returns a function (x, prm) -> (A (2, 2), b (2,))."""
    H, C, J_p, J_s, C_p, C_s, k_s, Om, n = sp.symbols("H C J_p J_s C_p C_s k_s Omega n",
                                                     positive=True)
    qs = sp.symbols("q theta_p theta_s")
    vs = sp.symbols("qd theta_pd theta_sd")
    tau = sp.symbols("tau_p tau_s")
    q, th_p, th_s = qs
    delta = n * th_s
    K = 2 * k_s * delta**2 * Om**2 / (Om - delta) ** 2
    T = (H * vs[0] ** 2 + J_p * vs[1] ** 2 + J_s * vs[2] ** 2) / 2
    V = K * (q - th_p) ** 2 / 2
    D = (C * vs[0] ** 2 + C_p * vs[1] ** 2 + C_s * vs[2] ** 2) / 2
    Q = [0, tau[0], tau[1]]
    Mm = sp.Matrix(3, 3, lambda i, j: sp.diff(T, vs[i], vs[j]))
    rest = sp.Matrix([Q[i] - sp.diff(V, qs[i]) - sp.diff(D, vs[i])
                      - sum(sp.diff(T, vs[i], qs[j]) * vs[j] for j in range(3))
                      + sp.diff(T, qs[i]) for i in range(3)])
    acc = Mm.LUsolve(rest)
    x = sp.Matrix([*qs, *vs])
    xdot = sp.Matrix([*vs, *acc])
    f = xdot.subs({tau[0]: 0, tau[1]: 0})
    g = xdot.jacobian(tau)

    def chain(h, r):
        for _ in range(r - 1):
            h = (sp.Matrix([h]).jacobian(x) * f)[0]
        row = sp.Matrix([h]).jacobian(x) * g
        return row, (sp.Matrix([h]).jacobian(x) * f)[0]

    (A_q, b_q), (A_K, b_K) = chain(q, 4), chain(K, 2)
    syms = [*x, H, C, J_p, J_s, C_p, C_s, k_s, Om, n]
    fn = sp.lambdify(syms, [A_q.row_join(sp.Matrix([b_q])), A_K.row_join(sp.Matrix([b_K]))])
    return lambda xv, prm: np.array(fn(*xv, *prm.values()), dtype=float).reshape(2, 3)


def det_by_hand(prm, theta_s):
    """det A = K K' / (H J_p J_s), K' = dK/dθ_s: 8 k_s² n⁴ θ_s³ Ω⁵ / (H J_p J_s (Ω − n θ_s)⁵)."""
    H, J_p, J_s, k_s, Om, n = (prm[k] for k in ("H", "J_p", "J_s", "k_s", "Omega", "n"))
    return 8 * k_s**2 * n**4 * theta_s**3 * Om**5 / (H * J_p * J_s * (Om - n * theta_s) ** 5)


def det_ye_vsj_eq_11(prm, theta_s):
    """[ye_vsj] eq. (11) as printed: 8 k_s² n⁴ x5³ Ω⁵ / (J_p J_s H (Ω − n x5)²)."""
    H, J_p, J_s, k_s, Om, n = (prm[k] for k in ("H", "J_p", "J_s", "k_s", "Omega", "n"))
    return 8 * k_s**2 * n**4 * theta_s**3 * Om**5 / (J_p * J_s * H * (Om - n * theta_s) ** 2)


def test_relative_degrees_4_2_and_decoupling_matrix_agree_with_sympy_and_by_hand(model):
    assert relative_degrees(model, ["q", "K"]) == [4, 2]
    terms = lie_terms(model, model.controlled_outputs)
    assert terms.outputs == ["q", "K"] and terms.relative_degree == [4, 2]
    independent = sympy_lie_terms()
    for _ in range(20):
        prm, p, x = random_case()
        ev = evaluate(model, terms, x, p)
        ref = independent(x, prm)
        np.testing.assert_allclose(ev["A"], ref[:, :2], rtol=1e-10, atol=0)
        np.testing.assert_allclose(ev["b"], ref[:, 2], rtol=1e-9)
        # by hand: A = [[K/(H J_p), -K' phi/(H J_s)], [0, K'/J_s]]
        M, c, G, D, K = eq_1_by_hand(prm, x)
        dK = 2 * G[2] / (x[0] - x[1]) ** 2          # τ_R = ½ φ² K'
        hand = [[K / (prm["H"] * prm["J_p"]), -dK * (x[0] - x[1]) / (prm["H"] * prm["J_s"])],
                [0.0, dK / prm["J_s"]]]
        np.testing.assert_allclose(ev["A"], hand, rtol=1e-10)
        assert ev["det"] == pytest.approx(det_by_hand(prm, x[2]), rel=1e-10)


def test_ye_vsj_eq_11_determinant_is_a_paper_erratum():
    """Eq. (11) prints (Ω − n x5)² in the denominator; both derivations give (Ω − n x5)⁵.
    The printed form is off by the factor (Ω − n θ_s)³ (about 2e-8 m³ at Table 1's θ_s = 1.75
    rad), so it is kept as a documented erratum, not used."""
    for _ in range(20):
        prm, _, x = random_case()
        ours, printed = det_by_hand(prm, x[2]), det_ye_vsj_eq_11(prm, x[2])
        assert printed / ours == pytest.approx((prm["Omega"] - prm["n"] * x[2]) ** 3, rel=1e-12)
        assert abs(printed / ours - 1) > 0.99


def zoh_inputs(n_steps):
    """τ_p, τ_s, τ_e, τ_pf, τ_sf per step, piecewise constant over HOLD steps; τ_s is a
    cosine so θ_s (an integrator against C_s) stays near its start inside the chute."""
    tb = (np.arange(n_steps) // HOLD) * HOLD * DT
    return np.column_stack([8 * np.sin(2 * tb), 0.1 * np.cos(3 * tb), 0.5 * np.cos(tb),
                            0.1 * np.sin(5 * tb), 0.02 * np.cos(2 * tb)])


def test_fmu_matches_scipy_radau_over_5_s(model, fmu):
    inputs = zoh_inputs(N)
    names = [o.signal.name for o in model.outputs]
    ref = radau_outputs(model, inputs, names, HOLD)
    rel = relative_errors(fmu_outputs(fmu, inputs, names), ref)
    assert np.all(rel < 1e-6), dict(zip(names, rel))
    assert ref[:, names.index("K")].max() > 50 and ref[:, names.index("K")].min() < 5


def test_fmu_lie_outputs_are_the_nominal_terms_even_for_a_perturbed_plant(model, fmu):
    """With Table 2's ΔH = 0.4 H, ΔJ_s = 0.5 J_s the plant moves differently, but lie.* stay
    the controller's nominal model: det A = 8 k_s² n⁴ θ_s³ Ω⁵ / (H J_p J_s (Ω − n θ_s)⁵)."""
    unit = FmuUnit("plant", fmu, {"delta.H": 0.036, "delta.J_s": 0.00041})
    unit.reset(0.0, DT)
    names = list(unit.outputs)
    for k in range(300):
        unit.advance(k * DT, DT, np.array([2.0, 0.05, 0.0, 0.0, 0.0]))
    y = dict(zip(names, unit.output(0.0, None)))
    unit.close()
    assert y["theta_s"] != pytest.approx(1.75, abs=1e-3)  # it moved
    assert y["lie.det_A"] == pytest.approx(det_by_hand(TABLE_1, y["theta_s"]), rel=1e-9)
    assert y["lie.A_K_tau_p"] == 0.0


def test_leaving_the_lever_chute_is_an_fmi_error_naming_theta_s(fmu):
    unit = FmuUnit("plant", fmu)
    unit.reset(0.0, DT)
    with pytest.raises(FmuError, match=r"theta_s = 2\.5\d* left its physical range "
                                       r"\[0, 2\.5\] at t = 0\.\d+ s \(the lever pivot"):
        for k in range(1000):   # τ_s = 1 N.m drives θ_s at ~ τ_s / C_s = 6.3 rad/s
            unit.advance(k * DT, DT, np.array([0.0, 1.0, 0.0, 0.0, 0.0]))
    unit.close()


def test_deflection_beyond_0_35_rad_is_a_warning_once_per_excursion(fmu):
    """A 12 N.m link torque pulse bends the transmission past 0.35 rad; released, the lightly
    damped link swings past -0.35 rad. The stiffness motor is held by J_s = 10 kg.m2 and
    C_s = 1e3 N.m.s/rad (else τ_R = ½ φ² K' would drive θ_s out of the chute)."""
    unit = FmuUnit("plant", fmu, {"J_s": 10.0, "C_s": 1e3})
    unit.reset(0.0, DT)
    phi = []
    for k in range(1000):
        unit.advance(k * DT, DT, np.array([0.0, 0.0, 12.0 if k < 100 else 0.0, 0.0, 0.0]))
        phi.append(unit.output(0.0, None)[unit.outputs.index("phi")])
    unit.close()
    outside = np.abs(np.array(phi)) > 0.35
    excursions = int(outside[0]) + int(np.sum(outside[1:] & ~outside[:-1]))
    warnings = unit.advisories
    assert excursions >= 2 and len(warnings) == excursions, list(unit.log)
    assert all(w.startswith("phi = ") and "[-0.35, 0.35]" in w for w in warnings)


def test_a_run_that_leaves_the_chute_ends_with_a_one_line_error_and_keeps_its_data(tmp_path):
    scenario = tmp_path / "vsj_out.toml"
    scenario.write_text('connections = ["push.r -> plant.tau_s"]\n'
                        '[run]\nstop_time = 1.0\n'
                        f'[units.plant]\nplant = "{PLANT}"\n'
                        '[units.push]\ntype = "step"\nparameters = { initial = 1.0 }\n')
    result = cosim.run(scenario, output=tmp_path / "out.mcap")
    assert result.status == "error"
    assert "\n" not in result.reason and "Traceback" not in result.reason
    assert "theta_s = 2.5" in result.reason and "[0, 2.5]" in result.reason
    frames = cosim.recording.reader.read(tmp_path / "out.mcap")
    plant = frames["plant"]
    t, theta_s = plant.index.to_numpy(), plant["theta_s"].to_numpy()
    assert len(t) == result.steps and 0.1 < t[-1] < 0.2   # every step up to the failed one
    assert np.all(np.diff(theta_s) > 0) and 2.45 < theta_s[-1] <= 2.5


def test_damped_sines_derivatives_are_exact():
    ref = DampedSines("k", amplitudes=[20.0, 20.0], omegas=[6.0, 6.0], decays=[0.5, 0.0],
                      offset=24.5, rectified=True)
    t = np.linspace(0.05, 3.0, 40)
    t = t[np.abs(np.sin(6 * t)) > 0.05]    # away from the kinks of |s|
    got = np.array([ref.derivatives(tt) for tt in t])
    s = 20 * (1 + np.exp(-0.5 * t)) * np.sin(6 * t)
    np.testing.assert_allclose(got[:, 0], 24.5 + np.abs(s), rtol=1e-14)
    h = 1e-4
    for k in range(1, 5):
        up = np.array([ref.derivatives(tt + h)[k - 1] for tt in t])
        down = np.array([ref.derivatives(tt - h)[k - 1] for tt in t])
        np.testing.assert_allclose(got[:, k], (up - down) / (2 * h), rtol=1e-6,
                                   atol=1e-7 * np.abs(got[:, k]).max())
    q = DampedSines("q", amplitudes=[-2.0], omegas=[6.0], decays=[0.5], offset=2.0)
    assert q.derivatives(0.0) == pytest.approx((2.0, -12.0, 12.0, 423.0, -858.0))


def eq_69(t):
    """[ye_vsj] eq. (69) as read in docs/plants/variable_stiffness_joint.md."""
    return (2 - 2 * np.sin(6 * t) * np.exp(-0.5 * t),
            24.5 + np.abs(20 * (1 + np.exp(-0.5 * t)) * np.sin(6 * t)))


def ideal_stiffness_response(t, K0, K0_dot):
    """K(t) of the exact continuous-time linearized loop K'' = k_d'' − Λ_k2 e' − Λ_k1 e."""
    ref = DampedSines("k", amplitudes=[20.0, 20.0], omegas=[6.0, 6.0], decays=[0.5, 0.0],
                      offset=24.5, rectified=True)
    c0, c1 = chain_gains([-10.0, -10.0])

    def rhs(tt, e):
        r = ref.derivatives(tt)
        return [e[1], r[2] - c1 * (e[1] - r[1]) - c0 * (e[0] - r[0])]
    return solve_ivp(rhs, (0, t[-1]), [K0, K0_dot], t_eval=t, rtol=1e-10, atol=1e-10,
                     max_step=1e-3).y[0]


def run_example(tmp_path, step, stop_time):
    result = cosim.run(ROOT / "examples" / "vsj_fl.toml", output=tmp_path / "vsj.mcap",
                       step=step, stop_time=stop_time)
    assert result.status == "completed", result.reason
    frames = result.read()
    t = frames["plant"].index.to_numpy()
    np.testing.assert_allclose(frames["ref_K"]["r"].to_numpy(), eq_69(t)[1], rtol=1e-13)
    return t, frames


def test_eq_69_feedback_linearization_example_tracks(tmp_path):
    """examples/vsj_fl.toml, 10 s at 2 ms: q converges to q_d once τ_p leaves saturation; K
    follows the designed error dynamics (s + 10)² of Table 3 through the kinks of k_d, up to
    ~2 N.m/rad that the 2 ms ZOH of τ_s costs against the stiffness motor's J_s/C_s = 5.2 ms."""
    t, frames = run_example(tmp_path, 0.002, 10.0)
    plant, sat = frames["plant"], frames["sat"]
    e_q = plant["q"].to_numpy() - eq_69(t)[0]
    assert abs(e_q[0]) < 1e-12 and plant["K"].iloc[0] == pytest.approx(24.5, rel=1e-12)
    assert np.abs(sat["tau_p"]).max() == 40.0                  # saturated at first
    assert np.abs(sat["tau_p"].to_numpy()[t > 3.0]).max() < 30.0
    assert np.abs(sat["tau_s"]).max() < 1.0
    assert np.abs(e_q[t >= 5.0]).max() < 1e-2 and np.abs(e_q[t >= 9.0]).max() < 2e-3
    ideal = ideal_stiffness_response(t, plant["K"].iloc[0], plant["lie.xi_K_1"].iloc[0])
    assert np.abs(plant["K"].to_numpy() - ideal)[t > 3.0].max() < 3.0
    assert np.abs(plant["phi"]).max() < 0.35 and plant["K"].min() > 20.0


def test_eq_69_stiffness_loop_is_the_designed_linear_one_at_a_short_step(tmp_path):
    """At 0.1 ms the ZOH costs ~0.3 N.m/rad (it scales with the step: 5 N.m/rad at 2 ms):
    K(t) is the continuous-time linearized loop's, kinks and all."""
    t, frames = run_example(tmp_path, 0.0001, 4.0)
    plant = frames["plant"]
    ideal = ideal_stiffness_response(t, plant["K"].iloc[0], plant["lie.xi_K_1"].iloc[0])
    assert np.abs(plant["K"].to_numpy() - ideal)[t > 1.0].max() < 0.5
