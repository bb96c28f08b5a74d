"""One PID, three forms in one loop: the compiled in-process unit, its FMU as an ``fmu = ...``
unit (direct feedthrough: inputs set and outputs read at t, before the step), and the Python PID
of before the symbolic form (from git history, an independent implementation); and the PID FMU
in libcosim."""

import sys
from pathlib import Path

import numpy as np
import pytest

import cosim
from controllers.compiled import controller_fmu
from cosim.core.master import run_system
from cosim.core.scenario import load_scenario
from cosim.core.system import System
from cosim.recording.reader import read_arrays

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "flexible_joint_pid.toml"
GAINS = {"kp": 400.0, "ki": 200.0, "kd": 40.0, "u_min": -100.0, "u_max": 100.0}
STOP = 4.0
DT = 0.002


def _legacy_pid():
    sys.path.insert(0, str(ROOT / "tools" / "bench"))
    from legacy_units import legacy_unit
    try:
        return legacy_unit("controllers/pid.py", "PID")
    except LookupError as exc:
        pytest.skip(str(exc))


def _run_scenario(path: Path, out: Path) -> dict:
    result = cosim.run(path, stop_time=STOP, output=out)
    assert result.status == "completed", result.reason
    return read_arrays(out)


def test_pid_fmu_unit_equals_the_in_process_pid_and_the_python_pid_of_before(tmp_path):
    in_process = _run_scenario(EXAMPLE, tmp_path / "a.mcap")

    fmu = controller_fmu("pid", GAINS, tmp_path / "pid.fmu")
    text = EXAMPLE.read_text().replace(
        'type = "pid"\nparameters = { kp = 400.0, ki = 200.0, kd = 40.0, u_min = -100.0, '
        'u_max = 100.0 }', f'fmu = "{fmu.name}"')
    assert 'fmu = "pid.fmu"' in text
    scenario = tmp_path / "fmu_pid.toml"
    scenario.write_text(text)
    as_fmu = _run_scenario(scenario, tmp_path / "b.mcap")

    loaded = load_scenario(EXAMPLE)
    units = [u for u in loaded.build_units() if u.name != "pid"] + [_legacy_pid()("pid", **GAINS)]
    result = run_system(System(units, loaded.connections), STOP, tmp_path / "c.mcap", DT)
    assert result.status == "completed", result.reason
    python = read_arrays(tmp_path / "c.mcap")

    for unit, port in (("plant", "q"), ("plant", "qm"), ("pid", "u")):
        np.testing.assert_array_equal(as_fmu[unit][port], in_process[unit][port])
        np.testing.assert_allclose(python[unit][port], in_process[unit][port], rtol=0,
                                   atol=1e-12)
    assert np.ptp(in_process["pid"]["u"]) > 1.0  # the loop did something


def test_libcosim_runs_the_pid_fmu_with_the_outputs_of_the_in_process_pid(tmp_path):
    """libcosim sets the inputs, steps, then reads the outputs: its value at t_{k+1} is
    u(x_{k+1}, inputs of step k), which the in-process unit gives for the same calls. libcosim
    counts time in integer ns: t = ns / 1e9, h = (ns + step) / 1e9 - t (within the FMU's
    tolerance of a whole number of samples)."""
    from controllers.pid import PID
    from fmi_helpers import libcosim_single

    values = {"kp": 3.0, "ki": 20.0, "kd": 0.05, "derivative_filter": 0.01, "u_max": 2.5}
    path = controller_fmu("pid", values, tmp_path / "pid.fmu")
    n, step_ns = 400, int(round(DT * 1e9))
    k = np.arange(n)
    inputs = np.column_stack([np.sin(2.0 * k * DT), 0.3 * np.cos(5.0 * k * DT)])

    pid = PID("pid", **values)
    pid.reset(0.0, DT)
    ours = []
    for j in range(n):
        t, t_next = j * step_ns / 1e9, (j + 1) * step_ns / 1e9
        pid.advance(t, t_next - t, inputs[j])
        ours.append(pid.output(t_next, inputs[j])[0])

    ex, idx, obs, man, vr = libcosim_single(path, "pid", step_ns)
    theirs = []
    for j in range(n):
        man.slave_real_values(idx, [vr["setpoint"], vr["measurement"]], list(inputs[j]))
        assert ex.step()
        theirs.append(obs.last_real_values(idx, [vr["u"]])[0])
    np.testing.assert_array_equal(theirs, ours)
    assert max(ours) == pytest.approx(2.5) and np.ptp(ours) > 1.0
