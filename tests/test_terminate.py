"""An FMU that ends the simulation (FMI terminateSimulation: FMI 2 fmi2Discard with
fmi2Terminated, FMI 3 doStep's flag, model exchange's event update) ends the run with status
"terminated", not an error, keeping every sample before — as fmpy's simulate_fmu stops there
too (the reference: the same FMU, the same step)."""

from __future__ import annotations

import subprocess
import sys

import fmpy
import numpy as np
import pytest

import cosim
from cosim.recording.reader import read_metadata

STEP, STOP = 0.01, 10.0
RTOL = 1e-6  # model exchange: CVODE's, on both sides, with fmpy's largest step (stop / 50)


def _run(tmp_path, fmu, interface, parameters, loop="auto"):
    scenario = tmp_path / f"{fmu.stem}-{interface}-{loop}.toml"
    values = ", ".join(f"{k} = {str(v).lower()}" for k, v in parameters.items())
    scenario.write_text(f'[run]\nstop_time = {STOP}\nstep = {STEP}\nloop = "{loop}"\n'
                        f'[units.b]\nfmu = "{fmu}"\ninterface = "{interface}"\n'
                        f"parameters = {{ {values} }}\n"
                        + (f"rtol = {RTOL}\nmax_step = {STOP / 50}\n" if interface == "me"
                           else ""))
    return scenario, cosim.run(scenario, output=scenario.with_suffix(".mcap"))


def _fmpy(fmu, interface, parameters):
    """fmpy's result at the communication points (model exchange adds rows at events: at a
    point, the last row is the value after the event, as a co-simulation master sees it)."""
    result = fmpy.simulate_fmu(str(fmu), stop_time=STOP, output_interval=STEP,
                               start_values=parameters, relative_tolerance=RTOL,
                               fmi_type="CoSimulation"
                               if interface == "cs" else "ModelExchange")
    k = result["time"] / STEP
    on_grid = np.abs(k - np.round(k)) < 1e-9
    last = np.append(result["time"][1:] != result["time"][:-1], True)
    return result[on_grid & last], result["time"][-1]


CASES = [("bouncing_ball", {"stop_at_rest": True}, "h"), ("stair", {"last": 3}, "counter")]


@pytest.mark.parametrize("fmi_version", [2, 3])
@pytest.mark.parametrize("interface", ["cs", "me"])
@pytest.mark.parametrize("model, parameters, signal", CASES, ids=[c[0] for c in CASES])
def test_a_terminating_fmu_ends_the_run_as_fmpy_does(tmp_path, built_test_fmu, model,
                                                    parameters, signal, interface,
                                                    fmi_version):
    fmu = built_test_fmu(model, fmi_version)
    _, result = _run(tmp_path, fmu, interface, parameters)
    assert result.status == "terminated", result.reason
    assert "ended the simulation (terminateSimulation)" in result.reason
    assert f"before the stop time {STOP} s" in result.reason
    assert read_metadata(result.output)["stop"]["status"] == "terminated"
    ours = result.read()["b"]
    reference, stopped = _fmpy(fmu, interface, parameters)
    # fmpy samples the communication points, then the state where the FMU stopped; ours holds
    # every communication point before the step in which it stopped, equal to fmpy's there
    grid = reference["time"][:len(ours)]
    np.testing.assert_allclose(ours.index.to_numpy(), grid, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ours[signal].to_numpy(dtype=float),
                               reference[signal][:len(ours)].astype(float), rtol=0, atol=1e-9)
    assert 0 < stopped - ours.index[-1] <= STEP + 1e-12  # it stopped in the next step


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_termination_in_the_loop_in_c_equals_the_python_loop(tmp_path, built_test_fmu,
                                                            fmi_version):
    """bouncing_ball has only Float64 ports: the loop in C steps it and reports the request."""
    fmu = built_test_fmu("bouncing_ball", fmi_version)
    _, in_c = _run(tmp_path, fmu, "cs", {"stop_at_rest": True})
    _, in_python = _run(tmp_path, fmu, "cs", {"stop_at_rest": True}, loop="python")
    assert (in_c.loop, in_python.loop) == ("C", "Python")
    assert in_c.status == in_python.status == "terminated"
    assert in_c.reason == in_python.reason
    assert in_c.read()["b"].equals(in_python.read()["b"])


def test_the_cli_exits_0_and_says_terminated(tmp_path, built_test_fmu):
    scenario, _ = _run(tmp_path, built_test_fmu("stair", 2), "cs", {"last": 2})
    done = subprocess.run([sys.executable, "-m", "cosim.cli", "run", str(scenario), "-o",
                           str(tmp_path / "cli.mcap")], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "terminated: unit 'b' (stair-fmi2.fmu) ended the simulation" in done.stdout
