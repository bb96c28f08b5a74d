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


def scenario(tmp_path, fmu, **unit_keys) -> str:
    """A scenario: a step reference driving the FMU's input u."""
    keys = "".join(f"{k} = {v!r}\n".replace("'", '"') for k, v in unit_keys.items())
    path = tmp_path / "me.toml"
    path.write_text(textwrap.dedent(f"""\
        [run]
        stop_time = {STOP}
        step = {STEP}
        [units.ref]
        type = "step"
        parameters = {{ initial = 0.0, final = 1.0, time = {STEP_TIME} }}
        [units.osc]
        fmu = "{fmu}"
        """) + keys + '[[connections]]\nfrom = "ref.r"\nto = "osc.u"\n')
    return str(path)


@pytest.mark.parametrize("solver, tol", [("cvode", 1e-7), ("DOP853", 1e-7), ("Radau", 1e-6)])
def test_casadi_export_in_a_scenario_matches_casadi_integrator(tmp_path, oscillator, solver,
                                                              tol):
    fmu, f = oscillator
    path = scenario(tmp_path, fmu, solver=solver, rtol=1e-10, atol=1e-12)
    result = cosim.run(path, output=tmp_path / "me.mcap")
    assert result.status == "completed", result.reason
    y = result.read()["osc"]
    times = np.arange(round(STOP / STEP) + 1) * STEP
    np.testing.assert_allclose(y.index.to_numpy(), times, atol=1e-12)
    np.testing.assert_allclose(y["y"].to_numpy(), casadi_reference(f, times), atol=tol)


@pytest.mark.parametrize("keys, message", [
    ({"solver": "cvodes"}, "units.osc.solver: expected one of 'cvode', 'RK45'"),
    ({"rtol": -1e-6}, "units.osc.rtol: expected a real number > 0"),
    ({"max_step": 0.0}, "units.osc.max_step: expected a real number > 0"),
    ({"interface": "cs"}, "units.osc: unit 'osc': interface: osc.fmu has no co-simulation "
                          "interface; expected one of ['me']"),
])
def test_bad_solver_keys_are_one_line(tmp_path, oscillator, keys, message):
    with pytest.raises(ScenarioError) as err:
        load_scenario(scenario(tmp_path, oscillator[0], **keys)).build_system()
    assert message in str(err.value) and "\n" not in str(err.value)


def co_simulation_only(fmu: Path, folder: Path) -> Path:
    """A copy of ``fmu`` whose modelDescription.xml declares no ModelExchange element."""
    out = folder / fmu.name
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = re.sub(rb"<ModelExchange .*?</ModelExchange>", b"", data, flags=re.S)
            dst.writestr(item, data)
    return out


def test_a_plant_fmu_as_model_exchange_matches_fmpy(tmp_path, flexible_joint_fmu):
    """Our own FMI 2 plant FMU has both interfaces: run as model exchange with CVODE, it gives
    fmpy's simulate_fmu(ModelExchange, CVode) at the same tolerance and max step (stop/50)."""
    stop, step = 0.5, 1 / 256
    path = tmp_path / "arm.toml"
    path.write_text(f'[run]\nstop_time = {stop}\nstep = {step}\n[units.arm]\n'
                    f'fmu = "{flexible_joint_fmu}"\ninterface = "me"\nrtol = 1e-8\n'
                    f'max_step = {stop / 50}\n')
    result = cosim.run(str(path), output=tmp_path / "arm.mcap")
    assert result.status == "completed", result.reason
    ours = result.read()["arm"]
    ref = fmpy.simulate_fmu(str(flexible_joint_fmu), fmi_type="ModelExchange", solver="CVode",
                            relative_tolerance=1e-8, output_interval=step, stop_time=stop,
                            output=list(ours.columns))
    assert len(ref) == len(ours)
    for name in ours.columns:
        np.testing.assert_allclose(ours[name].to_numpy(), ref[name], rtol=0, atol=1e-9,
                                   err_msg=name)


def test_interface_me_on_a_co_simulation_only_fmu(tmp_path, flexible_joint_fmu):
    fmu = co_simulation_only(flexible_joint_fmu, tmp_path)
    path = tmp_path / "cs.toml"
    path.write_text(f'[run]\nstop_time = 0.1\n[units.arm]\nfmu = "{fmu}"\n'
                    'interface = "me"\n')
    with pytest.raises(ScenarioError, match=r"units\.arm: unit 'arm': interface: .* has no "
                                            r"model-exchange interface; expected one of "
                                            r"\['cs'\]$"):
        load_scenario(path).build_system()


def test_solver_keys_on_a_co_simulation_unit(tmp_path, flexible_joint_fmu):
    path = tmp_path / "cs.toml"
    path.write_text(f'[run]\nstop_time = 0.1\n[units.arm]\nfmu = "{flexible_joint_fmu}"\n'
                    'solver = "RK45"\n')
    with pytest.raises(ScenarioError, match="solver: applies to model-exchange units only"):
        load_scenario(path).build_system()
