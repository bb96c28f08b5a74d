"""Symbolic units: exported FMUs (fmpy validation, ModelStructure, docs, FMU state, step
rules), the discretization methods against scipy, the plant's model terms, the blocks."""

import math

import casadi as ca
import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from splitmix import normal

from controllers.blocks import (dead_zone, gaussian, rule_strengths, saturate,
                                sign_boundary_layer, trapezoidal, triangular, weighted_average)
from controllers.compiled import SymbolicUnit, controller_fmu
from cosim.core.params import Param
from cosim.core.registry import register
from cosim.library.randomness import SEED
from fmi_helpers import Instance

DT = 0.002
A = np.array([[0.0, 1.0], [-40.0, -4.0]])   # a lightly damped 2nd-order filter
B = np.array([[0.0], [40.0]])


@register("test_lowpass", role="other", params=(
    Param("ts", "float", DT, "sample period the ZOH is built for", "s", lower=0.0,
          lower_open=True),))
class LowPass(SymbolicUnit):
    """x' = A x + B u (A, B of this test), y = x_1: exact zero-order hold."""

    structural = ("ts",)

    def define(self, b):
        u = b.input("u")
        x = b.states("x", 2)
        b.zoh(x, A, B, u, why="a linear filter")
        b.output("y", x[0])


@register("test_cubic", role="other", params=(
    Param("method", "str", "rk4", "rk4 or euler"), Param("substeps", "int", 4, ""),
    Param("gain", "float", 2.0, "")))
class Cubic(SymbolicUnit):
    """x' = -gain x^3 + u + sin(t), x_0 = 1."""

    def define(self, b):
        u = b.input("u")
        x = b.state("x", 1.0)
        b.continuous(x, -b.param("gain") * x**3 + u + ca.sin(b.t), b.param("method"),
                     b.param("substeps"), why="a nonlinear test")
        b.output("x", x)


@register("test_started_filter", role="other")
class StartedFilter(SymbolicUnit):
    """x' = (u − x)/0.01 by Euler, the filter set to its input at the first sample (start=)."""

    def define(self, b):
        u = b.input("u")
        x, started = b.state("x", 5.0), b.state("started")
        x_now = ca.if_else(started, x, u)
        b.continuous(x, (u - x) / 0.01, "euler", 1, why="a test", start=x_now)
        b.update(started, 1.0)
        b.output("x", x_now)


@register("test_gravity", role="other")
class Gravity(SymbolicUnit):
    """G(q) and M(q) of the flexible joint at the measured q."""

    def define(self, b):
        plant = b.plant("flexible_joint")
        q = ca.vertcat(b.input("q"), b.input("qm"))
        b.output("G_q", plant.G(q)[0])
        b.output("M_11", plant.M(q)[0, 0])


def _run(unit, inputs, dt=DT):
    unit.reset(0.0, dt)
    out = []
    for k, u in enumerate(inputs):
        out.append(unit.output(k * dt, u).copy())
        unit.advance(k * dt, dt, u)
    return np.array(out)


def test_zoh_is_exact_against_scipy_and_pins_ts():
    from scipy.signal import cont2discrete, dlsim
    n = 400
    u = np.sin(0.05 * np.arange(n))[:, None]
    y = _run(LowPass("f"), u)[:, 0]
    ad, bd, cd, dd, _ = cont2discrete((A, B, [[1.0, 0.0]], [[0.0]]), DT, method="zoh")
    np.testing.assert_allclose(y, dlsim((ad, bd, cd, dd, DT), u)[1][:, 0], rtol=0,
                               atol=1e-12)
    with pytest.raises(ValueError, match="built for Ts = 0.002 s"):
        LowPass("f").reset(0.0, 0.001)
    assert _run(LowPass("f", ts=0.001), u[:5], dt=0.001).shape == (5, 1)


@pytest.mark.parametrize("method, substeps, atol", [("rk4", 4, 1e-11), ("euler", 1, None)])
def test_continuous_dynamics_against_solve_ivp_and_by_hand(method, substeps, atol):
    from scipy.integrate import solve_ivp
    n, u = 200, 0.3
    x = _run(Cubic("c", method=method, substeps=substeps), np.full((n, 1), u))[:, 0]
    if method == "euler":  # the recursion itself
        ref = [1.0]
        for k in range(n - 1):
            ref.append(ref[-1] + DT * (-2 * ref[-1] ** 3 + u + math.sin(k * DT)))
        np.testing.assert_allclose(x, ref, rtol=1e-14)
        return
    sol = solve_ivp(lambda t, z: -2 * z**3 + u + np.sin(t), (0, (n - 1) * DT), [1.0],
                    t_eval=np.arange(n) * DT, method="DOP853", rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(x, sol.y[0], rtol=0, atol=atol)


def test_continuous_start_sets_where_the_first_sample_integrates_from():
    """start=: the first sample integrates from u_0 (not the declared x_0 = 5), later samples
    from the stored state: x_{k+1} = x_k + Ts (u_k − x_k)/0.01, x_0 = u_0."""
    u = [0.5, 1.0, -1.0, 2.0]
    x = _run(StartedFilter("f"), np.array(u)[:, None])[:, 0]
    ref = [u[0]]
    for k in range(len(u) - 1):
        ref.append(ref[-1] + DT * (u[k] - ref[-1]) / 0.01)
    np.testing.assert_allclose(x, ref, rtol=1e-14)


def test_plant_model_terms_by_hand():
    """flexible_joint: V = MgL (1 - cos q) + K/2 (q - qm)^2, T = I/2 q'^2 + J/2 qm'^2."""
    unit = Gravity("g")
    assert {"plant.MgL", "plant.K", "plant.I"} <= set(unit.parameters) | {
        v.name for v in unit.md.modelVariables}
    y = unit.output(0.0, np.array([0.4, 0.1]))
    assert y[0] == pytest.approx(5.0 * math.sin(0.4) + 40.0 * 0.3, rel=1e-14)
    assert y[1] == pytest.approx(1.0, rel=1e-14)


@pytest.mark.parametrize("version", [2, 3])
def test_exported_fmus_validate_and_declare_feedthrough(tmp_path, version):
    cases = {"pid": ({"kp": 3.0, "ki": 1.0}, {"u": {"setpoint", "measurement"}}),
             "delay": ({"ports": ["q"], "steps": 2}, {"q": set()}),
             "gaussian_noise": ({"ports": ["q", "qm"], "std": 0.1}, {"q": {"in.q"},
                                                                      "qm": {"in.qm"}}),
             "sine": ({"unit": "rad"}, {f"r{s}": set() for s in
                                        ("", "_d1", "_d2", "_d3", "_d4")})}
    for type_name, (values, expected) in cases.items():
        path = controller_fmu(type_name, values, tmp_path / f"{type_name}.fmu", version)
        assert validate_fmu(str(path)) == [], type_name
        md = read_model_description(str(path))
        assert md.coSimulation.canHandleVariableCommunicationStepSize is False
        assert md.modelExchange is None and float(md.defaultExperiment.stepSize) == DT
        deps = {o.variable.name: {d.name for d in o.dependencies} for o in md.outputs}
        assert deps == expected, type_name
        starts = {v.name: v.start for v in md.modelVariables}
        for name, value in values.items():  # the values asked for are the start values
            if isinstance(value, float):
                fmu_names = [name] if name in starts else [
                    f"{name}.{port}" for port in values["ports"]]
                assert [float(starts[n]) for n in fmu_names] == [value] * len(fmu_names)
    if version == 3:
        assert float(read_model_description(str(tmp_path / "pid.fmu"))
                     .coSimulation.fixedInternalStepSize) == DT


def test_documentation_states_the_law_and_parameters(tmp_path):
    import zipfile
    path = controller_fmu("pid", {"kp": 2.0}, tmp_path / "pid.fmu")
    page = zipfile.ZipFile(path).read("documentation/index.html").decode()
    for text in ("conditional integration", "derivative_filter", "Direct feedthrough",
                 "setpoint, measurement", "Ts", "None: the law is discrete-time"):
        assert text in page, text
    lowpass = controller_fmu("test_lowpass", {}, tmp_path / "lp.fmu")
    page = zipfile.ZipFile(lowpass).read("documentation/index.html").decode()
    assert "zoh" in page and "a linear filter" in page and "fixed at this value" in page


@pytest.mark.parametrize("version", [2, 3])
def test_fmu_state_reproduces_the_random_stream(tmp_path, version):
    path = controller_fmu("gaussian_noise", {"ports": ["y"], "std": 1.0, "seed": 11},
                          tmp_path / "noise.fmu", version)
    fmu = Instance(path)
    fmu.initialize()

    def steps(k0, n):
        out = []
        for k in range(k0, k0 + n):
            fmu.set({"in.y": 0.0})
            out.append(float(fmu.get(["y"])[0]))
            fmu.step(k * DT, DT)
        return out

    first = steps(0, 5)
    assert first == pytest.approx([normal(11, k, 1, 0) for k in range(5)], rel=1e-15)
    state = fmu.get_state()
    ahead = steps(5, 5)
    fmu.set_state(state)
    assert steps(5, 5) == ahead
    restored = fmu.deserialize(fmu.serialize(state))
    fmu.set_state(restored)
    assert steps(5, 5) == ahead
    fmu.free()


def test_step_that_is_not_a_multiple_of_ts_is_an_error(tmp_path):
    path = controller_fmu("pid", {"kp": 1.0}, tmp_path / "pid.fmu")
    from fmpy.fmi1 import FMICallException
    fmu = Instance(path)
    fmu.initialize({"setpoint": 1.0})
    fmu.step(0.0, 0.004)                          # two samples
    assert float(fmu.get(["state.integral"])[0]) == 0.0   # ki = 0
    with pytest.raises(FMICallException):
        fmu.step(0.004, 0.003)
    assert any("not a whole multiple of the sample period Ts = 0.002" in m for _, m in fmu.log)
    fmu.free()


def test_native_description_for_a_loop_in_c():
    from controllers.pid import PID
    pid = PID("pid", kp=1.0)
    native = pid.native()
    assert native.feedthrough and native.period == 1 and native.n_inputs == 2
    assert all(native.functions) and native.instance and native.library
    md_vr = {v.name: v.valueReference for v in pid.md.modelVariables}
    assert list(native.input_vrs)[:2] == [md_vr["setpoint"], md_vr["measurement"]]
    assert native.outputs == pid.y.ctypes.data


def test_blocks_by_hand():
    x = ca.SX.sym("x")

    def at(expr, v):
        return float(ca.Function("f", [x], [expr])(v))
    assert [at(saturate(x, -1, 2), v) for v in (-3, 0.5, 3)] == [-1, 0.5, 2]
    assert [at(sign_boundary_layer(x, 0.5), v) for v in (-2, 0.25, 2)] == [-1, 0.5, 1]
    assert [at(dead_zone(x, -1, 1), v) for v in (-3, 0.5, 3)] == [-2, 0, 2]
    assert [at(triangular(x, 0, 1, 3), v) for v in (-1, 0.5, 1, 2, 4)] == [0, 0.5, 1, 0.5, 0]
    assert [at(trapezoidal(x, 0, 1, 2, 4), v) for v in (0.5, 1.5, 3, 5)] == [0.5, 1, 0.5, 0]
    assert at(gaussian(x, 1.0, 2.0), 3.0) == pytest.approx(math.exp(-0.5))
    w = rule_strengths([0.2, 0.8], [0.5, 0.5])
    assert [float(v) for v in ca.vertsplit(ca.DM(w))] == pytest.approx([0.1, 0.1, 0.4, 0.4])
    assert float(weighted_average(w, [1.0, 2.0, 3.0, 4.0])) == pytest.approx(3.1)  # 3.1 / 1


def test_random_units_must_declare_a_seed():
    from controllers.symbolic import Definition
    with pytest.raises(ValueError, match="must declare the parameter 'seed'"):
        Definition("unseeded", "", declared={}, values={}).normal("n")
    assert SEED.upper == 2**53


def test_the_example_of_the_controllers_guide_runs(tmp_path):
    """docs/controllers/README.md: its code blocks, run as written; then the law by hand."""
    import re
    from pathlib import Path
    text = (Path(__file__).resolve().parents[1] / "docs" / "controllers" / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    namespace: dict = {}
    for block in blocks:
        exec(block, namespace)
    smc = namespace["smc"]
    # at t = 0: s = 0 - 0 + 5 (0 - 0.1) = -0.5, k_hat(0) = 0: u = 0; after one sample
    # k_hat = γ |s| Ts exactly (s is held over the sample, RK4 integrates a constant)
    assert namespace["u"][0] == 0.0 and namespace["u"][1] == pytest.approx(-0.5)
    y = smc.output(DT, np.array([0.1, 0.0, 0.0, 0.0]))
    assert y[0] == pytest.approx(-20.0 * 0.5 * DT, rel=1e-12)   # k_hat · sat(-0.5 / 0.05)
    path = controller_fmu("adaptive_smc_example", {"gamma": 20.0}, tmp_path / "smc.fmu")
    assert validate_fmu(str(path)) == []
