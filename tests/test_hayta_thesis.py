"""[hayta_thesis]: the derivations behind docs/controllers/hayta_thesis.md, checked.

Hub inertia of the lost Table 3.1, eq. (7.11) against the ZOH of eq. (7.10), the chapter 4 feedback
question, chapter 5's profile and the standard shapers, chapter 6's rule table and chapter 7's
Appendix B loop. References: hand derivations and closed forms, mpmath/scipy quadrature and
integration, scipy.signal; the project's plant and profile unit are what is checked against them.
"""

import math

import mpmath
import numpy as np
import pytest
from scipy import signal
from scipy.integrate import solve_ivp
from scipy.linalg import expm

import hayta_reference as ref


def test_appendix_a_code_shape_is_the_mass_normalised_one():
    for sign, m1_expected in ((-1.0, 1.00016), (+1.0, 0.159363)):
        phi = ref.appendix_a_shape(sign)
        m1 = ref.RHO_A * mpmath.quad(lambda x: phi(float(x)) ** 2, [0, ref.L])
        gamma = -ref.RHO_A * mpmath.quad(lambda x: float(x) * phi(float(x)), [0, ref.L])
        c = ref.modal_constants(sign)
        assert float(m1) == pytest.approx(m1_expected, rel=1e-5)
        assert c["M1"] == pytest.approx(float(m1), rel=1e-12)
        assert c["Gamma1"] == pytest.approx(float(gamma), rel=1e-12)
    # only the code's "−" form is normalised by A = 0.4251: the thesis simulated that shape
    c = ref.modal_constants(-1.0)
    assert c["Gamma1"] == pytest.approx(-0.120228, rel=1e-5)
    assert c["phi_l"] == pytest.approx(7.6179, rel=1e-4)


def test_hub_inertia_of_table_3_1_from_eq_7_10():
    b = ref.B_7_10[1, 0]                                    # Γ1/(M1 J) as printed, −7.6
    J = ref.modal_constants(-1.0)["Gamma_over_M"] / b
    assert J == pytest.approx(0.015817, rel=1e-4)
    lo, hi = (ref.modal_constants(-1.0)["Gamma_over_M"] / (b + s * 0.05) for s in (-1, 1))
    assert 0.01571 < lo < J < hi < 0.01593                  # −7.6 printed to 2 digits: ±0.66 %
    assert J == pytest.approx(ref.J_BEAM, rel=2e-3)         # = ρA l³/3, the beam about the hub
    assert ref.modal_constants(+1.0)["Gamma_over_M"] / b < 0   # eq. (3.26)'s "+": no inertia


def test_eq_7_10_is_table_6_2s_mode_and_delta_0_02():
    w2, two_dw = -ref.A_7_10[1, 0], -ref.A_7_10[1, 1]
    assert math.sqrt(w2) == 21.0 and two_dw / (2 * 21.0) == pytest.approx(0.02, rel=1e-12)
    assert ref.OMEGA_CODE == pytest.approx(21.068, abs=1e-3)  # Appendix A's beta = 2.67


@pytest.fixture(scope="module")
def imposed_torque_plant():
    from fmu_src.plants import load_plant
    return load_plant("flexible_link", modes=1, drive="torque", hub="imposed")


def oscillatory_frequencies(model):
    from fmu_src.model.linearize import linearize
    ev = np.linalg.eigvals(np.asarray(linearize(model).A))
    return np.sort(np.abs(ev[ev.imag > 1e-6]))


def test_plant_with_imposed_hub_is_the_thesis_mode_in_physical_units(imposed_torque_plant):
    from fmu_src.model.linearize import linearize
    from fmu_src.plants.flexible_link import clamped_free_roots
    lam = clamped_free_roots(1)[0]
    model = imposed_torque_plant.with_values({"J_m": ref.J_BEAM})
    sys_ = linearize(model)
    omega = lam**2 * math.sqrt(ref.EI / (ref.RHO_A * ref.L**4))  # 21.206 rad/s
    assert oscillatory_frequencies(model)[0] == pytest.approx(omega, rel=1e-9)
    # tip equation w'' + 2δωw' + ω²w = (Γ/M) τ/J with Γ/M = −4 l/λ² for φ(l) = 1 (∫ξφ = 1/λ²)
    gm_physical = -4 * ref.L / lam**2
    b_q = np.asarray(sys_.B)[model.state_names.index("q1_dot"), 0]
    assert b_q == pytest.approx(gm_physical / ref.J_BEAM, rel=1e-9)
    # physical tip [m] per thesis modal unit, for the same hub motion
    assert gm_physical / ref.modal_constants(-1.0)["Gamma_over_M"] == pytest.approx(6.625, abs=1e-3)


def test_the_system_period_is_the_clamped_free_mode_not_the_coupled_one():
    from fmu_src.plants import load_plant
    coupled = load_plant("flexible_link", modes=2, drive="torque").with_values({"J_m": ref.J_BEAM})
    w_coupled = oscillatory_frequencies(coupled)[0]
    assert w_coupled == pytest.approx(29.55, abs=0.01)      # the beam reacting on J = ρA l³/3
    assert abs(w_coupled / ref.OMEGA_CODE - 1) > 0.3         # Appendix A shapes for 21.07


def test_eq_7_11_is_the_zoh_of_eq_7_10_rounded():
    ts = 1e-3
    A, B, C, D = ref.A_7_10, ref.B_7_10, np.array([[1.0, 0.0]]), np.zeros((1, 1))
    Ad, Bd, Cd, Dd, _ = signal.cont2discrete((A, B, C, D), ts, method="zoh")
    num, den = signal.ss2tf(Ad, Bd, Cd, Dd)
    num_h, den_h = ref.zoh_oscillator(-7.6, 441.0, 0.84, ts)
    np.testing.assert_allclose(num[0], num_h, rtol=1e-9, atol=1e-18)
    np.testing.assert_allclose(den, den_h, rtol=1e-12)
    assert num_h[1] == pytest.approx(-3.79880e-6, rel=1e-5)
    assert num_h[2] == pytest.approx(-3.79773e-6, rel=1e-5)
    assert abs(ref.NUM_7_11[1] / num_h[1] - 1) < 5e-4       # "−3.8e−6": rounding
    assert ref.NUM_7_11[2] / num_h[2] - 1 == pytest.approx(-0.0047, abs=2e-4)  # "−3.78e−6"
    # the printed denominator z² − 2z + 1 is a double integrator; the exact one is a mode
    assert np.allclose(np.roots(ref.DEN_7_11), 1.0, atol=1e-6)
    assert np.abs(np.roots(den_h)) == pytest.approx(math.exp(-0.42 * ts), rel=1e-12)


def test_appendix_b_initial_state_is_a_displacement_with_a_velocity():
    ts = 1e-3
    num, den = ref.zoh_oscillator(-7.6, 441.0, 0.84, ts)
    y_free, u, _ = ref.hebbian_thesis(num, den, steps=400, K=0.0)   # K = 0: u stays 0
    assert not u.any()
    E = expm(-ref.A_7_10 * ts)                                # y(−ts) = 0, y(0) = 1
    x0 = np.array([1.0, -E[0, 0] / E[0, 1]])
    assert x0[1] == pytest.approx(999.43, abs=0.01)           # modal units per s
    step, x, y = expm(ref.A_7_10 * ts), x0, []
    for _ in range(400):                                      # free response at t = k ts
        x = step @ x
        y.append(x[0])
    np.testing.assert_allclose(y_free, y, rtol=1e-9, atol=1e-9)


def test_appendix_b_run_reproduces_chapter_7s_behaviour():
    num, den = ref.zoh_oscillator(-7.6, 441.0, 0.84, 1e-3)
    y, u, w = ref.hebbian_thesis(num, den)
    t = 1e-3 * np.arange(1, 5001)
    peak = np.abs(y).max()
    assert 45 < peak < 50 and 0.3 < t[np.abs(y).argmax()] < 0.45   # "at the beginning error increases"
    assert np.abs(y[t > 1.5]).max() < 0.1 * peak                     # "after 1 second ... decreases"
    assert np.abs(y[t > 4.0]).max() < 0.005 * peak
    assert np.abs(u).max() == 150.0 and np.ptp(w[:, 1]) == 0.0         # saturates; eta_I = 0
    # with the printed, rounded eq. (7.11) as the plant the same loop runs away
    y_printed, _, _ = ref.hebbian_thesis(ref.NUM_7_11, ref.DEN_7_11)
    assert np.abs(y_printed[-1000:]).min() > 50 * peak


def closed_loop_step(kp, kd, ki=0.0, t_end=2.0, **options):
    A, B, C, D = ref.pid_loop(ref.J_BEAM, ref.modal_constants(-1.0)["Gamma_over_M"], kp, kd, ki,
                              **options)
    t = np.linspace(0.0, t_end, 8001)
    _, y, _ = signal.lsim((A, B, C, D), np.ones_like(t), t)
    return t, y, np.linalg.eigvals(A)


def test_chapter_4_p_control_of_the_tip_output_is_unstable_of_the_hub_marginal():
    # Kp = 10 "oscillation ... decreases with respect time": not with y = L θ + q fed back
    assert closed_loop_step(10.0, 0.0, feedback="output")[2].real.max() > 4.0
    for kp in (1.0, 10.0, 100.0):                  # hub fed back: θ oscillates around 1 undamped
        t, y, ev = closed_loop_step(kp, 0.0, feedback="theta")
        assert abs(ev.real.max()) < 1e-9 and y[:, 0].max() == pytest.approx(2.0, abs=1e-3)


def test_chapter_4_pd_on_the_hub():
    # D on the measurement: J s² + Kd s + Kp, poles −10.1 and −623, 63 % at 0.1 s, no overshoot
    t, y, ev = closed_loop_step(100.0, 10.0, derivative="measurement", N=1e6)
    assert np.sort(ev.real)[:2] == pytest.approx([-1e6, -622.8], rel=2e-3)
    assert t[np.argmax(y[:, 0] > 1 - math.exp(-1))] == pytest.approx(0.1, abs=0.005)
    assert y[:, 0].max() < 1.0 + 1e-6
    # D on the error through Simulink's default filter N = 100: the kick overshoots
    peaks = {kd: closed_loop_step(100.0, kd)[1][:, 0].max() for kd in (1.0, 10.0)}
    assert peaks[1.0] == pytest.approx(1.690, abs=2e-3)      # thesis: "below 1.6"
    assert peaks[10.0] == pytest.approx(1.594, abs=2e-3)     # thesis: "less than 1.4"


def profile_response(travel_time, omega_design, omega_plant, zeta_design, delta):
    """Thesis modal coordinate q under the profile's hub acceleration (Appendix A's plant)."""
    from cosim.library.references import CycloidVersineProfile
    prof = CycloidVersineProfile("r", distance=1.0, travel_time=travel_time, omega=omega_design,
                                 zeta=zeta_design)
    gm = ref.modal_constants(-1.0)["Gamma_over_M"]

    def rhs(t, x):
        return [x[1], -omega_plant**2 * x[0] - 2 * delta * omega_plant * x[1]
                + gm * prof.derivatives(t)[2]]
    sol = solve_ivp(rhs, (0, travel_time), [0, 0], method="DOP853", rtol=1e-11, atol=1e-14,
                    max_step=travel_time / 400, dense_output=True)
    q, qd = sol.y[:, -1]
    wd = omega_plant * math.sqrt(1 - delta**2)
    residual = math.hypot(q, (qd + delta * omega_plant * q) / wd)
    peak = np.abs(sol.sol(np.linspace(0, travel_time, 2001))[0]).max()
    return residual, peak, prof.A


@pytest.mark.parametrize("periods", [8, 3, 1.25])
def test_profile_leaves_no_residual_vibration_at_its_design_mode(periods):
    tr = periods * 2 * math.pi / ref.OMEGA_CODE
    for delta in (0.0, 0.02):                       # the ζ term of eq. (5.1) for the damped mode
        residual, peak, A = profile_response(tr, ref.OMEGA_CODE, ref.OMEGA_CODE, delta, delta)
        assert residual < 1e-9 * peak
    assert A == pytest.approx(1 / (2 * (tr / 4) ** 2), rel=1e-12)   # Appendix A: 6/(12 tpp²)


def test_profile_at_three_periods_peak_and_robustness():
    tr = 3 * 2 * math.pi / ref.OMEGA_CODE
    _, peak, A = profile_response(tr, ref.OMEGA_CODE, ref.OMEGA_CODE, 0.0, 0.0)
    assert peak == pytest.approx(0.002707, rel=1e-3)   # thesis ch. 8: "approximately 0.0025"
    assert peak == pytest.approx(abs(ref.modal_constants(-1.0)["Gamma_over_M"]) * A
                                 / ref.OMEGA_CODE**2, rel=1e-3)   # quasi-static: Γ/M·A/ω²
    residual, peak, _ = profile_response(tr, ref.OMEGA_CODE, 21.206, 0.0, 0.0)  # 0.65 % off
    assert residual / peak == pytest.approx(0.0251, abs=5e-4)


def test_shaper_amplitudes_times_and_insensitivity():
    w = 21.206
    a, t = ref.shaper("ZV", w)
    assert a == pytest.approx([0.5, 0.5]) and t[1] == pytest.approx(math.pi / w)
    a, t = ref.shaper("ZVD", w, 0.02)
    K = math.exp(-0.02 * math.pi / math.sqrt(1 - 0.02**2))
    assert a == pytest.approx(np.array([1, 2 * K, K**2]) / (1 + K) ** 2)
    v = {k: ref.residual_vibration(*ref.shaper(k, w), 1.05 * w) for k in ("ZV", "ZVD", "EI")}
    assert v["ZV"] == pytest.approx(0.0785, abs=5e-4)       # ≈ 7.9 %
    assert v["ZVD"] == pytest.approx(0.0062, abs=5e-4)      # ≈ 0.6 %
    assert v["EI"] == pytest.approx(0.0435, abs=5e-4)
    assert ref.residual_vibration(*ref.shaper("EI", w), w) == pytest.approx(0.05, rel=1e-12)
    for kind in ("ZV", "ZVD"):                                   # zero at the damped design mode
        assert ref.residual_vibration(*ref.shaper(kind, w, 0.02), w, 0.02) < 1e-12


def test_residual_vibration_formula_against_simulation():
    w, z = 21.206, 0.02
    sigma, wd = z * w, w * math.sqrt(1 - z**2)

    def residual(amps, times, t_end=1.0):
        """Amplitude of y − 1 at t_end for the staircase command, brought back to the last
        impulse t_N (Singer & Seering's normalisation: against the unshaped step's at t = 0)."""
        x, edges = np.zeros(2), [*times, t_end]
        for k in range(len(amps)):                   # exact breakpoints: one solve per stair
            level = float(np.sum(amps[:k + 1]))
            x = solve_ivp(lambda _, s: [s[1], w**2 * (level - s[0]) - 2 * z * w * s[1]],
                          (edges[k], edges[k + 1]), x, method="DOP853", rtol=1e-12,
                          atol=1e-14).y[:, -1]
        e, ed = x[0] - 1.0, x[1]
        return math.hypot(e, (ed + sigma * e) / wd) * math.exp(sigma * (t_end - times[-1]))
    unshaped = residual([1.0], [0.0])
    for kind in ("ZV", "ZVD", "EI"):
        for design in (w, w / 1.05):                          # exact, and designed 5 % low
            amps, times = ref.shaper(kind, design, z)
            assert residual(amps, times) / unshaped == pytest.approx(
                ref.residual_vibration(amps, times, w, z), abs=1e-6)


def test_rule_table_6_1_reading():
    T = ref.TABLE_6_1
    assert (T == T.T).all() and (T == -T[::-1, ::-1]).all()   # symmetric in e, ė; odd
    grid = (-1.0, 0.0, 1.0)
    for i, de in enumerate(grid):                              # at the MF peaks: the table
        for j, e in enumerate(grid):
            for op in ("prod", "min"):
                assert ref.sugeno_table_6_1(e, de, op) == T[i, j]
    # unit partition + product AND = bilinear interpolation, 0.8 (a + b) − 0.6 a b on [0, 1]²
    for a, b in ((0.3, 0.7), (0.5, 0.5), (0.9, 0.1)):
        assert ref.sugeno_table_6_1(a, b, "prod", 1.0) == pytest.approx(0.8 * (a + b) - 0.6 * a * b)
    # MATLAB's default triangles (half width 0.8): the AND operator changes the surface
    assert ref.sugeno_table_6_1(0.5, 0.3, "prod") == pytest.approx(0.27188 / 0.5625, rel=1e-4)
    assert ref.sugeno_table_6_1(0.5, 0.3, "min") == pytest.approx(0.525, rel=1e-12)
