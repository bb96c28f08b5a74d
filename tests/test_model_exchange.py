"""Model-exchange FMUs as units (cosim.core.fmu_me): FMUs this project did not generate, run in
scenarios, against independent references (CasADi's integrator, fmpy's simulate_fmu, closed
forms)."""

from __future__ import annotations

import re
import textwrap
import zipfile
from pathlib import Path

import casadi as ca
import fmpy
import numpy as np
import pytest

import cosim
from cosim.core.scenario import ScenarioError, load_scenario
from tests.casadi_fmu import export_casadi_fmu

STEP = 1 / 64  # s: a power of two, so every communication point and the step time are exact
STEP_TIME = 0.5  # s: the input steps from 0 to 1 here
STOP = 2.0
K, C = 4.0, 0.3  # stiffness, damping of the oscillator (per unit mass)


@pytest.fixture(scope="module")
def oscillator(tmp_path_factory):
    """CasADi's FMI 3 model-exchange export of q'' = -K q - C q' + u, output y = q; and the
    same DAE as a CasADi Function f(x, u) -> ode for CasADi's own integrator."""
    dae = ca.DaeBuilder("osc")
    q = dae.add("q", "local", "continuous", {"start": 1.0})
    v = dae.add("v", "local", "continuous", {"start": 0.0})
    u = dae.add("u", "input", {"start": 0.0})
    y = dae.add("y", "output", {})
    dae.eq(dae.der(q), v)
    dae.eq(dae.der(v), -K * q - C * v + u)
    dae.eq(y, q)
    fmu = export_casadi_fmu(dae, tmp_path_factory.mktemp("casadi"))
    return fmu, dae.create("f", ["x", "u"], ["ode"])


def casadi_reference(f: ca.Function, times: np.ndarray) -> np.ndarray:
    """q at ``times`` by CasADi's cvodes, u = 0 before STEP_TIME and 1 from it on (the
    integration restarted at the step), tolerances 1e-12 relative, 1e-14 absolute."""
    x, u = ca.MX.sym("x", 2), ca.MX.sym("u")
    ode = {"x": x, "p": u, "ode": f(x, u)}
    opts = {"abstol": 1e-14, "reltol": 1e-12}
    out, x0 = [], np.array([1.0, 0.0])
    for lo, hi, level in ((0.0, STEP_TIME, 0.0), (STEP_TIME, times[-1], 1.0)):
        grid = times[(times > lo) & (times <= hi)]
        sol = ca.integrator("F", "cvodes", ode, lo, list(grid), opts)(x0=x0, p=level)
        xs = np.array(sol["xf"])
        out.append(xs[0])
        x0 = xs[:, -1]
    return np.concatenate([[1.0], *out])


def scenario(tmp_path, fmu, final: float = 1.0, **unit_keys) -> str:
    """A scenario: a step reference (0, then ``final`` from STEP_TIME on) driving input u of
    the FMU unit "plant", with ``unit_keys``; STOP, STEP."""
    keys = "".join(f"{k} = {v!r}\n".replace("'", '"') for k, v in unit_keys.items())
    path = tmp_path / "me.toml"
    path.write_text(textwrap.dedent(f"""\
        [run]
        stop_time = {STOP}
        step = {STEP}
        [units.ref]
        type = "step"
        parameters = {{ initial = 0.0, final = {final}, time = {STEP_TIME} }}
        [units.plant]
        fmu = "{fmu}"
        """) + keys + '[[connections]]\nfrom = "ref.r"\nto = "plant.u"\n')
    return str(path)


@pytest.mark.parametrize("solver, tol", [("cvode", 1e-7), ("DOP853", 1e-7), ("Radau", 1e-6)])
def test_casadi_export_in_a_scenario_matches_casadi_integrator(tmp_path, oscillator, solver,
                                                              tol):
    fmu, f = oscillator
    path = scenario(tmp_path, fmu, solver=solver, rtol=1e-10, atol=1e-12)
    result = cosim.run(path, output=tmp_path / "me.mcap")
    assert result.status == "completed", result.reason
    assert result.loop == "Python" and "plant (ModelExchangeUnit)" in result.loop_reason
    y = result.read()["plant"]
    times = np.arange(round(STOP / STEP) + 1) * STEP
    np.testing.assert_allclose(y.index.to_numpy(), times, atol=1e-12)
    np.testing.assert_allclose(y["y"].to_numpy(), casadi_reference(f, times), atol=tol)


G, E, H0 = 9.81, 0.8, 1.0  # gravity [m/s2], restitution, drop height [m] of the ball


@pytest.fixture(scope="module")
def ball(tmp_path_factory):
    """CasADi's bouncing ball (FMI 3 model exchange): a state event when h < 0 reinitializes
    v to -E v."""
    dae = ca.DaeBuilder("ball")
    h = dae.add("h", "output", "continuous", {"start": H0})
    v = dae.add("v", "output", "continuous", {"start": 0.0})
    dae.eq(dae.der(h), v)
    dae.eq(dae.der(v), -G)
    dae.when(h < 0, [dae.reinit("v", -E * v)], {})
    return export_casadi_fmu(dae, tmp_path_factory.mktemp("ball"))


def ball_closed_form(times: np.ndarray, e: float, v_min: float = 0.0):
    """h, v of a ball dropped from H0 at ``times``: free fall between bounces at t_1 =
    sqrt(2 H0 / G), t_k+1 = t_k + 2 e^k v_1 / G, where it leaves with e^k v_1 (v_1 = G t_1);
    at rest (h = v = 0) from the first bounce that leaves it slower than ``v_min``."""
    v1 = G * np.sqrt(2 * H0 / G)
    speeds = e ** np.arange(1, 60) * v1
    bounces = np.sqrt(2 * H0 / G) + np.concatenate([[0.0], np.cumsum(2 * speeds / G)])
    k = np.searchsorted(bounces, times, side="right")  # bounces before each time
    tk = np.where(k > 0, bounces[np.maximum(k - 1, 0)], 0.0)
    vk = np.where(k > 0, e ** k * v1, 0.0)
    hk = np.where(k > 0, 0.0, H0)
    dt = times - tk
    h, v = hk + vk * dt - G / 2 * dt ** 2, vk - G * dt
    rest = (k > 0) & (vk < v_min)
    return np.where(rest, 0.0, h), np.where(rest, 0.0, v)


def run_unit(unit, stop: float, step: float) -> np.ndarray:
    """The unit's outputs at 0, step, …, stop (shape (n + 1, outputs)), inputs held at their
    start values."""
    unit.reset(0.0, step)
    u = np.array(unit.input_defaults)
    rows = [unit.y.copy()]
    for k in range(round(stop / step)):
        unit.advance(k * step, step, u)
        rows.append(unit.y.copy())
    unit.close()
    return np.array(rows)


def alone_against_fmpy(tmp_path, fmu, stop: float, step: float, rtol: float, **keys):
    """The FMU as the only unit "plant" of a scenario run (recorded) with ``keys``, rtol and
    max_step = stop / 50, and each recorded output against fmpy's simulateME (CVode, the same
    rtol and output interval) to 1e-9; returns ours (pandas DataFrame by time)."""
    path = tmp_path / "alone.toml"
    path.write_text(f'[run]\nstop_time = {stop}\nstep = {step}\n[units.plant]\n'
                    f'fmu = "{fmu}"\nrtol = {rtol}\nmax_step = {stop / 50}\n'
                    + "".join(f'{k} = "{v}"\n' for k, v in keys.items()))
    result = cosim.run(str(path), output=tmp_path / "alone.mcap")
    assert result.status == "completed", result.reason
    ours = result.read()["plant"]
    ref = fmpy_me(fmu, ours.columns, stop, step, rtol)
    assert len(ref) == len(ours) == round(stop / step) + 1
    for name in ours.columns:
        np.testing.assert_allclose(ours[name].to_numpy(), ref[name], rtol=0, atol=1e-9,
                                   err_msg=name)
    return ours


def test_ball_state_events_with_cvode_match_fmpy(tmp_path, ball):
    ours = alone_against_fmpy(tmp_path, ball, 2.0, 1 / 128, 1e-8)
    h, v = ball_closed_form(ours.index.to_numpy(), E)
    np.testing.assert_allclose(ours["v"].to_numpy(), v, atol=1e-5)  # CVODE at rtol 1e-8


def fmpy_me(fmu, names, stop: float, step: float, rtol: float):
    """fmpy's own model-exchange run: CVode, no extra rows at events."""
    return fmpy.simulate_fmu(str(fmu), fmi_type="ModelExchange", solver="CVode",
                             relative_tolerance=rtol, output_interval=step, stop_time=stop,
                             record_events=False, output=list(names))


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_test_fmu_ball_with_cvode_matches_fmpy(built_test_fmu, fmi_version):
    """The hand-written bouncing ball (tests/fmus), FMI 2 event iteration and FMI 3 event
    mode: the same trajectory as fmpy's simulateME to 1e-9, so the events at the same
    times; and the bounces where the closed form has them."""
    from cosim.core.fmu_me import ModelExchangeUnit
    fmu = built_test_fmu("bouncing_ball", fmi_version)
    stop, step, rtol = 3.0, 0.01, 1e-8
    ys = run_unit(ModelExchangeUnit("ball", fmu, rtol=rtol, max_step=stop / 50), stop, step)
    ref = fmpy_me(fmu, ("h", "v"), stop, step, rtol)
    assert len(ref) == len(ys)
    np.testing.assert_allclose(ys[:, 0], ref["h"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(ys[:, 1], ref["v"], rtol=0, atol=1e-9)
    h, v = ball_closed_form(np.arange(len(ys)) * step, 0.7, 0.1)
    np.testing.assert_allclose(ys[:, 1], v, atol=1e-5)


@pytest.mark.parametrize("solver", ["RK45", "DOP853", "BDF", "Radau"])
def test_test_fmu_ball_with_scipy_matches_the_closed_form(built_test_fmu, solver):
    """h, v at every communication point to 1e-7 (a bounce misplaced by d s shows in v as
    about (1 + e) G d, so the events are located to ~1e-8 s), the ball at rest at the end."""
    from cosim.core.fmu_me import ModelExchangeUnit
    stop, step = 3.0, 0.01
    fmu = built_test_fmu("bouncing_ball", 2)
    ys = run_unit(ModelExchangeUnit("ball", fmu, solver=solver, rtol=1e-10, atol=1e-12),
                  stop, step)
    h, v = ball_closed_form(np.arange(len(ys)) * step, 0.7, 0.1)
    np.testing.assert_allclose(ys[:, 0], h, atol=1e-7)
    np.testing.assert_allclose(ys[:, 1], v, atol=1e-7)
    assert ys[-1, 0] == ys[-1, 1] == 0.0


@pytest.mark.parametrize("fmi_version, solver", [(2, "cvode"), (3, "cvode"), (3, "RK45")])
def test_test_fmu_stair_time_events(built_test_fmu, fmi_version, solver):
    """The stair FMU (no continuous state; a time event every 1 s increments an integer
    counter): after each communication step the counter is floor(t), as fmpy's simulateME
    has it. (Its Int32 output is no port of the unit yet: it is read from the instance.)"""
    from cosim.core.fmu_me import ModelExchangeUnit
    fmu = built_test_fmu("stair", fmi_version)
    stop, step = 10.0, 0.1
    unit = ModelExchangeUnit("stair", fmu, solver=solver)
    vr = next(v.valueReference for v in unit.md.modelVariables if v.name == "counter")
    unit.reset(0.0, step)
    get = unit._fmu.getInt32 if fmi_version == 3 else unit._fmu.getInteger
    counts = [get([vr])[0]]
    for k in range(round(stop / step)):
        unit.advance(k * step, step, np.zeros(0))
        counts.append(get([vr])[0])
    unit.close()
    times = np.arange(len(counts)) * step
    ref = fmpy_me(fmu, ("counter",), stop, step, 1e-5)
    np.testing.assert_array_equal(counts, ref["counter"])
    np.testing.assert_array_equal(counts, np.floor(times + 1e-9))


DQ_LEVEL = 2.0  # the input's value from STEP_TIME on


def dahlquist_closed_form(times: np.ndarray) -> np.ndarray:
    """x of x' = -x + u, x(0) = 1 (k = 1), u = 0 before STEP_TIME and DQ_LEVEL after."""
    x_step = np.exp(-STEP_TIME)
    after = DQ_LEVEL + (x_step - DQ_LEVEL) * np.exp(-(times - STEP_TIME))
    return np.where(times < STEP_TIME, np.exp(-times), after)


@pytest.mark.parametrize("fmi_version, solver, tol", [(2, "cvode", 1e-8), (3, "cvode", 1e-8),
                                                      (2, "DOP853", 1e-8)])
def test_dahlquist_input_step_restarts_the_solver(tmp_path, built_test_fmu, fmi_version,
                                                  solver, tol):
    """dahlquist_input (x' = -k x + u) driven by a step from a Python unit, in a scenario: the
    restart at the input discontinuity makes it the closed-form piecewise solution; with
    CVODE it is also fmpy's simulateME given the same step as an input signal (≤ 1e-9)."""
    fmu = built_test_fmu("dahlquist_input", fmi_version)
    path = scenario(tmp_path, fmu, DQ_LEVEL, interface="me", solver=solver, rtol=1e-10,
                    max_step=STOP / 50)
    result = cosim.run(path, output=tmp_path / "dq.mcap")
    assert result.status == "completed", result.reason
    x = result.read()["plant"]["x"]
    times = x.index.to_numpy()
    np.testing.assert_allclose(x.to_numpy(), dahlquist_closed_form(times), atol=tol)
    if solver == "cvode":
        signal = np.array([(0.0, 0.0), (STEP_TIME, 0.0), (STEP_TIME, DQ_LEVEL),
                           (STOP, DQ_LEVEL)], dtype=[("time", float), ("u", float)])
        ref = fmpy.simulate_fmu(str(fmu), fmi_type="ModelExchange", solver="CVode",
                                relative_tolerance=1e-10, output_interval=STEP,
                                stop_time=STOP, record_events=False, input=signal,
                                output=["x"])
        np.testing.assert_allclose(x.to_numpy(), ref["x"], rtol=0, atol=1e-9)


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_feedthrough_me_fmu_gets_its_inputs_at_t(tmp_path, built_test_fmu, fmi_version):
    """typed_feedthrough as model exchange, its Float64 input a sine from a Python unit: the
    output y is the input at the same t (direct feedthrough, read in output(t, u)); x
    integrates the held input (zero-order hold, a restart at every step) exactly:
    x(t_k) = dt · Σ_{j<k} u(t_j)."""
    fmu = built_test_fmu("typed_feedthrough", fmi_version)
    path = tmp_path / "ft.toml"
    path.write_text(textwrap.dedent(f"""\
        [run]
        stop_time = 1.0
        step = {STEP}
        [units.ref]
        type = "sine"
        parameters = {{ amplitude = 1.0, omega = 3.0 }}
        [units.plant]
        fmu = "{fmu}"
        interface = "me"
        rtol = 1e-10
        [[connections]]
        from = "ref.r"
        to = "plant.u_float64"
        """))
    result = cosim.run(str(path), output=tmp_path / "ft.mcap")
    assert result.status == "completed", result.reason
    plant = result.read()["plant"]
    u = np.sin(3.0 * plant.index.to_numpy())
    np.testing.assert_allclose(plant["y_float64"].to_numpy(), u, rtol=0, atol=1e-15)
    held = STEP * np.concatenate([[0.0], np.cumsum(u[:-1])])
    np.testing.assert_allclose(plant["x"].to_numpy(), held, rtol=0, atol=1e-9)


def test_a_sweep_builds_model_exchange_units(tmp_path, built_test_fmu):
    """A sweep over the decay rate k of dahlquist_input run as model exchange (the runner's
    cached units go through the same interface choice): each row's mean of x is that of the
    closed form exp(-k t) on the recorded samples."""
    from cosim.analysis.sweep import sweep
    fmu = built_test_fmu("dahlquist_input", 2)
    path = tmp_path / "sweep.toml"
    path.write_text(f'[run]\nstop_time = 1.0\nstep = {STEP}\n[units.plant]\nfmu = "{fmu}"\n'
                    'interface = "me"\nsolver = "DOP853"\nrtol = 1e-10\n')
    table = sweep(str(path), grid={"plant.k": [0.5, 2.0]}, quantities=["m=mean(plant.x)"],
                  jobs=1)
    assert set(table["status"]) == {"completed"}
    times = np.arange(round(1.0 / STEP) + 1) * STEP
    for k, mean in zip(table["plant.k"], table["m"]):
        assert mean == pytest.approx(np.mean(np.exp(-k * times)), abs=1e-9)


@pytest.mark.parametrize("keys, message", [
    ({"solver": "cvodes"}, "units.plant.solver: expected one of 'cvode', 'RK45'"),
    ({"rtol": -1e-6}, "units.plant.rtol: expected a real number > 0"),
    ({"max_step": 0.0}, "units.plant.max_step: expected a real number > 0"),
    ({"interface": "cs"}, "units.plant.interface: osc.fmu (unit 'plant') has no co-simulation "
                          "interface; expected one of ['me']"),
])
def test_bad_solver_keys_are_one_line(tmp_path, oscillator, keys, message):
    with pytest.raises(ScenarioError) as err:
        load_scenario(scenario(tmp_path, oscillator[0], **keys)).build_system()
    assert message in str(err.value) and "\n" not in str(err.value)


def co_simulation_only(fmu: Path, folder: Path) -> Path:
    """A copy of ``fmu`` whose modelDescription.xml declares no ModelExchange element."""
    return _without(fmu, folder, b"ModelExchange")


def _without(fmu: Path, folder: Path, element: bytes) -> Path:
    """A copy of ``fmu`` whose modelDescription.xml lacks the interface ``element``."""
    out = folder / fmu.name
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = re.sub(rb"<%s [^>]*/>|<%s .*?</%s>" % (element, element, element), b"",
                              data, flags=re.S)
            dst.writestr(item, data)
    return out


def test_validate_smoke_tests_a_model_exchange_only_fmu(tmp_path, built_test_fmu):
    """`flexcosim validate` steps an FMU without co-simulation as model exchange; a terminating
    FMU is no problem."""
    from cosim.core.validation import validate
    fmu = _without(built_test_fmu("bouncing_ball", 3), tmp_path, b"CoSimulation")
    assert b"CoSimulation" not in zipfile.ZipFile(fmu).read("modelDescription.xml")
    assert validate(fmu) == []


def test_a_plant_fmu_as_model_exchange_matches_fmpy(tmp_path, flexible_joint_fmu):
    """Our own FMI 2 plant FMU has both interfaces: run as model exchange with CVODE, it gives
    fmpy's simulate_fmu(ModelExchange, CVode) at the same tolerance and max step (stop/50)."""
    alone_against_fmpy(tmp_path, flexible_joint_fmu, 0.5, 1 / 256, 1e-8, interface="me")


def test_interface_me_on_a_co_simulation_only_fmu(tmp_path, flexible_joint_fmu):
    fmu = co_simulation_only(flexible_joint_fmu, tmp_path)
    path = tmp_path / "cs.toml"
    path.write_text(f'[run]\nstop_time = 0.1\n[units.arm]\nfmu = "{fmu}"\n'
                    'interface = "me"\n')
    with pytest.raises(ScenarioError, match=r"units\.arm\.interface: .* \(unit 'arm'\) has no "
                                            r"model-exchange interface; expected one of "
                                            r"\['cs'\]$"):
        load_scenario(path).build_system()


def test_solver_keys_on_a_co_simulation_unit(tmp_path, flexible_joint_fmu):
    path = tmp_path / "cs.toml"
    path.write_text(f'[run]\nstop_time = 0.1\n[units.arm]\nfmu = "{flexible_joint_fmu}"\n'
                    'solver = "RK45"\n')
    with pytest.raises(ScenarioError, match=r"units\.arm\.solver: applies to model-exchange "
                                            r"units only"):
        load_scenario(path).build_system()


def test_a_plant_unit_can_run_as_model_exchange(tmp_path, flexible_joint_fmu):
    """A `plant` (its generated FMU has both interfaces) takes `interface = "me"`: the unit is
    then integrated by the master, as the same FMU given as a file."""
    from cosim.core.fmu_me import ModelExchangeUnit
    path = tmp_path / "plant.toml"
    path.write_text('[run]\nstop_time = 0.1\n[units.arm]\nplant = "flexible_joint"\n'
                    'interface = "me"\nsolver = "Radau"\n')
    (unit,) = load_scenario(path).build_system().units
    assert isinstance(unit, ModelExchangeUnit) and unit.solver == "Radau"


def test_solver_keys_on_a_python_unit(tmp_path):
    path = tmp_path / "py.toml"
    path.write_text('[run]\nstop_time = 0.1\n[units.ref]\ntype = "step"\nrtol = 1e-6\n')
    with pytest.raises(ScenarioError, match=r"units\.ref\.rtol: applies to 'plant' and 'fmu' "
                                            r"units only, not to 'type' units"):
        load_scenario(path)
