"""flexible_link ([hayta_thesis]): modes and modal integrals, clamped and free-hub frequencies, the
1-mode model against hand-written forms, and the FMU against scipy, fmpy's validator and
libcosim."""

import numpy as np
import pytest
from fmpy.validation import validate_fmu
from scipy.integrate import quad
from scipy.optimize import brentq

from fmu_src.model.lie import relative_degrees
from fmu_src.plants import load_plant
from zoh import fmu_outputs, radau_outputs
from fmu_src.plants.flexible_link import clamped_free_roots, modal_integrals

DT = 0.002
HOLD = 50           # inputs change every 0.1 s
T_END = 5.0
N = int(round(T_END / DT))
rng = np.random.default_rng(20261214)
TABLE = dict(l=0.7, w=0.002, h=0.0255, E=71e9, rho_A=0.1382, delta=0.02, J_m=3.2284e-6,
             B=3.5077e-6, K=0.0274, R=4.0, L=2.75e-6)


def thesis_mode(lam):
    """Eq. (3.26) as printed (any scale), as a function of ξ = x / l, scaled to φ(1) = 1."""
    def raw(xi):
        return ((np.sin(lam) - np.sinh(lam)) * (np.sin(lam * xi) - np.sinh(lam * xi))
                + (np.cos(lam) + np.cosh(lam)) * (np.cos(lam * xi) - np.cosh(lam * xi)))
    return lambda xi: raw(xi) / raw(1.0)


def test_roots_are_the_thesis_values_and_solve_the_frequency_equation():
    lam = clamped_free_roots(5)
    np.testing.assert_allclose(lam[:3], [1.875, 4.694, 7.855], atol=6e-4)  # thesis, 3 decimals
    np.testing.assert_allclose(np.cosh(lam) * np.cos(lam), -1.0, rtol=1e-9)
    assert np.all(np.diff(lam) > 2.5)  # one root per bracket, none skipped


def test_modal_integrals_against_adaptive_quadrature_of_eq_3_26():
    mi = modal_integrals(4)
    for j, lam in enumerate(mi["lam"]):
        phi = thesis_mode(lam)
        assert mi["s"][j] == pytest.approx(quad(lambda t: t * phi(t), 0, 1, epsabs=1e-14)[0],
                                           rel=1e-10)
        # clamped-free identity: ∫ φ² dξ = φ(1)² / 4
        assert mi["Phi"][j, j] == pytest.approx(0.25, rel=1e-12)
        assert mi["K"][j, j] == pytest.approx(lam**4 / 4, rel=1e-10)
    off = ~np.eye(4, dtype=bool)
    assert np.abs(mi["Phi"][off]).max() < 1e-13 and np.abs(mi["K"][off]).max() < 1e-10
    assert mi["I2"] == pytest.approx(1 / 3, rel=1e-14)


def linear_matrices(model, values=None):
    """A = d rhs / d x at x = 0, u = 0 with parameter overrides ``values``."""
    import casadi as ca
    m = model.with_values(values or {})
    jac = ca.Function("A", [m.x, m.u, m.d, m.p], [ca.jacobian(m.rhs, m.x)])
    return np.array(jac(np.zeros(m.nx), np.zeros(m.u.numel()), np.zeros(m.d.numel()),
                        m.parameter_values))


def flexible_frequencies(A):
    """Undamped-ish natural frequencies |λ| of the oscillatory eigenvalues, ascending."""
    ev = np.linalg.eigvals(A)
    return np.sort(np.abs(ev[ev.imag > 1e-6]))


def test_clamped_first_mode_is_21_2_rad_s_with_the_hub_locked():
    import casadi as ca
    m = load_plant("flexible_link", drive="torque")
    p = m.parameter_values
    x0 = np.zeros(m.nx)
    M = np.array(m.function("M")(x0, p))
    K = np.array(ca.Function("K", [m.x, m.p], [ca.jacobian(m.G, m.x)])(x0, p))[:, :m.nq]
    w = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(M[1:, 1:], K[1:, 1:])).real))
    EI = 71e9 * 0.002**3 * 0.0255 / 12
    assert w[0] == pytest.approx(21.2, rel=5e-3)
    assert w[0] == pytest.approx(1.8751041**2 * np.sqrt(EI / (0.1382 * 0.7**4)), rel=1e-7)


@pytest.mark.parametrize("options", [{"drive": "torque"}, {}])
def test_huge_hub_inertia_gives_the_clamped_mode_and_a_free_hub_the_pinned_free_one(options):
    m = load_plant("flexible_link", **options)
    w_clamped = flexible_frequencies(linear_matrices(m, {"J_m": 1e3}))
    assert w_clamped[0] == pytest.approx(21.2, rel=5e-3)
    # free hub, thesis rotor J_m << ρA l³/3: near the pinned-free mode, tan λ = tanh λ
    lam_pf = brentq(lambda x: np.tan(x) - np.tanh(x), 3.5, 4.5)
    EI = 71e9 * 0.002**3 * 0.0255 / 12
    w_pf = lam_pf**2 * np.sqrt(EI / (0.1382 * 0.7**4))
    w_free = flexible_frequencies(linear_matrices(m))
    assert w_pf == pytest.approx(93.0, rel=2e-3)
    assert w_free[0] == pytest.approx(w_pf, rel=5e-3)


def one_mode_hand_written(x, u, d, prm, hub):
    """The 1-mode voltage-driven model written out from T, V, D; or eq. (6.4) for hub="imposed".

    x = [theta, q, theta', q', i], u = [V], d = [tau_d]."""
    th, q, thd, qd, i = x
    l, rA = prm["l"], prm["rho_A"]
    lam = 1.8751040687119611
    s = quad(lambda t: t * thesis_mode(lam)(t), 0, 1, epsabs=1e-15)[0]
    EI = prm["E"] * prm["w"] ** 3 * prm["h"] / 12
    w1 = lam**2 * np.sqrt(EI / (rA * l**4))
    m_q, m_tq = rA * l / 4, rA * l**2 * s      # ρA l ∫φ², ρA l² ∫ξφ
    k, c = m_q * w1**2, 2 * prm["delta"] * w1 * m_q
    torque = prm["K"] * i + d[0] - prm["B"] * thd
    di = (u[0] - prm["R"] * i - prm["K"] * thd) / prm["L"]
    if hub == "imposed":      # eq. (6.4): J θ'' + B θ' = K i; q'' + 2δω q' + ω² q = (Γ/M) θ''
        thdd = torque / prm["J_m"]
        qdd = -2 * prm["delta"] * w1 * qd - w1**2 * q + (-m_tq / m_q) * thdd
    else:
        M = np.array([[prm["J_m"] + rA * l**3 / 3, m_tq], [m_tq, m_q]])
        thdd, qdd = np.linalg.solve(M, [torque, -c * qd - k * q])
    return np.array([thd, qd, thdd, qdd, di])


@pytest.mark.parametrize("hub", ["coupled", "imposed"])
def test_one_mode_model_matches_the_hand_written_form(hub):
    m = load_plant("flexible_link", modes=1, hub=hub)
    rhs = m.function("rhs")
    names = [p.name for p in m.parameters]
    for _ in range(20):
        prm = {k: v * rng.uniform(0.5, 2.0) for k, v in TABLE.items()}
        p = [prm.get(n, 0.0) for n in names]
        x = rng.normal(size=5) * [1, 0.01, 5, 0.5, 1]
        u, d = rng.normal(size=1) * 5, rng.normal(size=1) * 0.1
        got = np.array(rhs(x, u, d, p)).ravel()
        want = one_mode_hand_written(x, u, d, prm, hub)
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())


def test_state_layout_and_relative_degrees():
    m = load_plant("flexible_link")
    assert m.state_names == ["theta", "q1", "q2", "theta_dot", "q1_dot", "q2_dot", "i"]
    assert m.state_units == ["rad", "m", "m", "rad/s", "m/s", "m/s", "A"]
    assert relative_degrees(m) == [3]                       # V -> i -> theta''
    assert relative_degrees(load_plant("flexible_link", drive="torque")) == [2]


def test_bad_build_options_are_named():
    with pytest.raises(ValueError, match="modes must be an integer"):
        load_plant("flexible_link", modes=0)
    with pytest.raises(ValueError, match="drive must be one of"):
        load_plant("flexible_link", drive="current")
    with pytest.raises(ValueError, match="hub must be one of"):
        load_plant("flexible_link", hub="locked")


# --- the FMU ------------------------------------------------------------------------------------
OUTPUTS = ("theta", "theta_dot", "tip_deflection", "tip_position", "q1", "q1_dot", "q2",
           "q2_dot", "current")


def input_sequence(n_steps):
    """V, tau_d per step, piecewise constant over HOLD-step blocks (a bang-bang-like voltage)."""
    t_block = (np.arange(n_steps) // HOLD) * HOLD * DT
    return np.column_stack([6.0 * np.sign(np.sin(2.5 * t_block) + 0.3) * np.cos(t_block),
                            2e-3 * np.sin(3 * t_block)])


@pytest.fixture(scope="module")
def flexible_link_fmu(fresh_fmu_cache):
    from fmu_src.export.build import plant_fmu
    return plant_fmu("flexible_link")


def fmpy_outputs(fmu, inputs, parameters=None, names=OUTPUTS, times=None):
    return fmu_outputs(fmu, inputs, names, parameters, times)


def scipy_outputs(inputs, names=OUTPUTS):
    """Radau over each hold block (atol 1e-14: the current is ~1e-4 A)."""
    return radau_outputs(load_plant("flexible_link"), inputs, names, HOLD, atol=1e-14)




#: libcosim's communication points: integer ns / 1e9; its step sizes are their differences,
#: which differ from DT in the last bits from t = 0.016 s on
LIBCOSIM_TIMES = np.arange(N + 1) * 2_000_000 / 1e9


def test_validate_fmu_reports_no_problems(flexible_link_fmu):
    assert validate_fmu(str(flexible_link_fmu)) == []


def test_fmu_matches_scipy_radau_over_5_s(flexible_link_fmu):
    inputs = input_sequence(N)
    y_fmu = fmpy_outputs(flexible_link_fmu, inputs)
    y_ref = scipy_outputs(inputs)
    rel = np.abs(y_fmu - y_ref).max(axis=0) / np.abs(y_ref).max(axis=0)
    assert np.all(rel < 1e-6), dict(zip(OUTPUTS, rel))


def test_libcosim_gives_the_same_outputs_as_fmpy(flexible_link_fmu):
    from fmpy import read_model_description
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    md = read_model_description(str(flexible_link_fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outs = [v.name for v in md.modelVariables if v.causality == "output"]
    n = 500
    inputs = input_sequence(n)
    y_fmpy = fmpy_outputs(flexible_link_fmu, inputs, names=outs,
                          times=LIBCOSIM_TIMES[:n + 1])
    ex = CosimExecution.from_step_size(step_size=int(DT * 1e9))
    idx = ex.add_local_slave(CosimLocalSlave(fmu_path=str(flexible_link_fmu),
                                             instance_name="plant"))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    man = CosimManipulator.create_override()
    ex.add_manipulator(man)
    out_vr = [vr[o] for o in outs]
    y_cosim = []
    for k in range(n):
        man.slave_real_values(idx, [vr["V"], vr["tau_d"]], list(inputs[k]))
        assert ex.step()
        y_cosim.append(obs.last_real_values(idx, out_vr))
    np.testing.assert_array_equal(np.array(y_cosim), y_fmpy[1:])


def test_pid_example_reproduces_the_thesis_response_time(tmp_path):
    import cosim
    from pathlib import Path
    example = Path(__file__).resolve().parents[1] / "examples" / "flexible_link_pid.toml"
    result = cosim.run(example, output=tmp_path / "fl.mcap")
    assert result.status == "completed", result.reason
    plant = result.read()["plant"]
    t, theta = plant.index.to_numpy(), plant["theta"].to_numpy()
    t63 = t[np.argmax(theta > 1 - np.exp(-1))] - 0.1      # step at 0.1 s
    assert t63 == pytest.approx(0.1, abs=0.01)            # thesis: response time 0.1 s
    assert abs(theta[-1] - 1.0) < 1e-6 and theta.max() < 1.0 + 1e-6   # overdamped hub
    tip, late = plant["tip_deflection"].to_numpy(), t > 0.5
    k = np.flatnonzero(np.diff(np.sign(tip[late])) != 0)  # zero crossings, interpolated
    tl, yl = t[late], tip[late]
    crossings = tl[k] - yl[k] * (tl[k + 1] - tl[k]) / (yl[k + 1] - yl[k])
    w = np.pi * (len(crossings) - 1) / (crossings[-1] - crossings[0])
    assert w == pytest.approx(21.2, rel=0.01)             # rings at the clamped-free mode


# --- modal reduction (static residualization) ---------------------------------------------------
def test_static_residualization_gives_the_cantilever_deflection_under_hub_acceleration():
    """At rest with current i (imposed hub: θ'' = K i / J_m), the residual modes 2..10 hold the
    quasi-static tip deflection; with mode 1's own static share they give the closed-form tip
    deflection of a cantilever under the d'Alembert load −ρA x θ'' (linearly increasing to the
    tip): w(l) = −11 ρA θ'' l⁵ / (120 EI)."""
    model = load_plant("flexible_link", modes=10, hub="imposed", static_above=25.0)
    assert model.nq == 2  # theta and q1 dynamic: ω_1 = 21.2 rad/s, ω_2 = 133 rad/s
    p = TABLE
    EI = p["E"] * p["w"] ** 3 * p["h"] / 12
    x = np.zeros(model.nx)
    x[model.state_names.index("i")] = 1.0
    names = [o.signal.name for o in model.outputs]
    y = np.array(model.function("h")(x, model.parameter_values)).ravel()
    theta_dd = p["K"] * 1.0 / p["J_m"]
    mi = modal_integrals(1)
    mode1 = -p["rho_A"] * p["l"] ** 5 * mi["s"][0] / mi["K"][0, 0] * theta_dd / EI
    closed = -11 / 120 * p["rho_A"] * theta_dd * p["l"] ** 5 / EI
    assert y[names.index("tip_deflection")] + mode1 == pytest.approx(closed, rel=2e-4)


def test_static_residualization_is_refused_for_the_torque_drive_and_all_static():
    with pytest.raises(ValueError, match="static_above needs drive = 'voltage'"):
        load_plant("flexible_link", modes=4, drive="torque", static_above=200.0)
    with pytest.raises(ValueError, match="keeps no mode dynamic"):
        load_plant("flexible_link", modes=4, static_above=10.0)
