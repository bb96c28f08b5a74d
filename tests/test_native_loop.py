"""The compiled loop (cosim.core.native_loop) gives the Python loops' runs bit for bit: the same
recorded trajectories, steps, statuses and reasons, on systems that exercise each part of the
master — feedthrough order, periods (held outputs, stateless units restarting at their own
time), gains and offsets, constants of unconnected inputs, the plant's Lie outputs, seeded
random units, FMI 3, an FMU error mid-run, pacing, master "jacobi" — and says which loop ran.
The Python loops are the reference: they step the units through their own Python methods."""

from pathlib import Path

import numpy as np
import pytest

import cosim
from controllers.compiled import SymbolicUnit
from cosim.core.master import run_system
from cosim.core.scenario import load_scenario
from cosim.core.system import Connection, System
from cosim.recording.reader import read_arrays, read_metadata

ROOT = Path(__file__).resolve().parents[1]
DT = 0.002

MULTIRATE = """
connections = ["reference.r -> pid.setpoint", "plant.qm -> noise.qm",
               "noise.qm -> pid.measurement", "pid.u -> plant.u", "dist.d -> plant.delta1",
               "plant.q -> late.q"]
[run]
stop_time = 3.0
[units.plant]
plant = "flexible_joint"
[units.reference]
type = "sine"
period = 9
parameters = { amplitude = 1.0, omega = 2.0 }
[units.noise]
type = "gaussian_noise"
period = 11
parameters = { ports = ["qm"], std = 0.001, seed = 7 }
[units.pid]
type = "pid"
period = 5
parameters = { kp = 400.0, ki = 200.0, kd = 40.0, u_min = -100.0, u_max = 100.0 }
[units.dist]
type = "ornstein_uhlenbeck"
period = 4
parameters = { sigma = 0.5, theta = 2.0, seed = 3 }
[units.late]
type = "delay"
period = 7
parameters = { ports = ["q"], steps = 2 }
"""

RANDOM_FMI3 = """
connections = ["reference.r -> pid.setpoint", "plant.qm -> noise.qm",
               "noise.qm -> pid.measurement", "pid.u -> act.u", "act.u -> plant.u",
               "dist.d -> plant.delta2"]
[run]
stop_time = 3.0
[units.plant]
plant = "flexible_joint"
fmi_version = "3.0"
[units.reference]
type = "step"
parameters = { time = 0.5, final = 0.8 }
[units.noise]
type = "gaussian_noise"
parameters = { ports = ["qm"], std = 0.002, bias = 0.01, seed = 11 }
[units.pid]
type = "pid"
parameters = { kp = 300.0, ki = 50.0, kd = 30.0 }
[units.act]
type = "saturation"
parameters = { ports = ["u"], lower = -20.0, upper = 20.0 }
[units.dist]
type = "ornstein_uhlenbeck"
parameters = { sigma = 1.0, seed = 5 }
"""


def _runs(tmp_path: Path, target, stop_time=None, **settings):
    """(arrays, result) of the run of ``target`` (a scenario path, or a function making a
    System) with the compiled loop, then with the Python loop."""
    out = []
    for loop in ("auto", "python"):
        path = tmp_path / f"{loop}.mcap"
        what = target() if callable(target) else target
        result = cosim.run(what, stop_time=stop_time, output=path, loop=loop, **settings)
        out.append((read_arrays(path), result, read_metadata(path)["stop"]))
    return out


def _identical(tmp_path, target, stop_time=None, **settings):
    (c, rc, stop_c), (p, rp, stop_p) = _runs(tmp_path, target, stop_time, **settings)
    assert (rc.loop, rp.loop) == ("C", "Python"), rc.loop_reason
    assert (stop_c["loop"], stop_p["loop"]) == ("C", "Python")
    assert (rc.status, rc.reason, rc.steps) == (rp.status, rp.reason, rp.steps)
    assert c.keys() == p.keys()
    for unit in c:
        assert c[unit].keys() == p[unit].keys()
        for port in c[unit]:
            np.testing.assert_array_equal(c[unit][port], p[unit][port],
                                          err_msg=f"{unit}.{port}")
    return c, rc


def _scenario(tmp_path, text: str) -> Path:
    path = tmp_path / "scenario.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("master", ["ordered", "jacobi"])
def test_flexible_joint_pid_sine(tmp_path, master):
    data, result = _identical(tmp_path, ROOT / "examples" / "flexible_joint_pid.toml", 4.0,
                              master=master)
    assert result.steps == 2001 and np.ptp(data["pid"]["u"]) > 1.0


def test_feedback_linearization_from_the_plant_s_lie_outputs(tmp_path):
    data, _ = _identical(tmp_path, ROOT / "examples" / "flexible_joint_fl.toml", 4.0)
    assert np.max(np.abs(data["plant"]["q"][-500:] - data["reference"]["r"][-500:])) < 0.05


def test_multirate_with_stateless_units_restarting_at_their_own_time(tmp_path, monkeypatch):
    """Periods 4 … 11: held outputs, samples at k % p == 0. A stateless unit at period p counts
    its own time m·(p·dt), which is not always (m·p)·dt (for p = 9 and 11 at 2 ms): then it
    restarts at the master's t (its Python side, called back by the C loop)."""
    assert any(m * (9 * DT) != (9 * m) * DT for m in range(100))
    moves = []
    original = SymbolicUnit._move_to

    def counted(self, t):
        moves.append(self.name)
        original(self, t)
    monkeypatch.setattr(SymbolicUnit, "_move_to", counted)
    data, result = _identical(tmp_path, _scenario(tmp_path, MULTIRATE))
    assert {"reference", "noise"} <= set(moves)
    assert result.steps == 1501
    np.testing.assert_array_equal(data["pid"]["k"], np.arange(0, 1501, 5))
    u = data["pid"]["u"]
    assert np.ptp(u) > 1.0


def test_gains_offsets_and_constants_of_unconnected_inputs(tmp_path):
    """Gain and offset on a measurement and on the actuation (every input of a scaled unit
    re-read each step, its constants included), and a constant disturbance input."""
    scenario = load_scenario(ROOT / "examples" / "flexible_joint_pid.toml")

    def system():
        connections = [Connection("reference.r", "pid.setpoint", 0.5, 0.1),
                       Connection("plant.qm", "pid.measurement", 1.25, -0.02),
                       Connection("pid.u", "plant.u", -0.75, 0.3)]
        return System(scenario.build_units(), connections,
                      defaults={"plant.delta2": 0.05, "plant.delta1": -0.3})
    data, _ = _identical(tmp_path, system, 3.0)
    assert np.ptp(data["plant"]["q"]) > 0.1


def test_random_units_fmi3_plant_and_a_saturating_actuator(tmp_path):
    data, _ = _identical(tmp_path, _scenario(tmp_path, RANDOM_FMI3))
    noise = data["noise"]["qm"] - data["plant"]["qm"]
    assert 0.001 < np.std(noise) < 0.004 and abs(np.max(data["act"]["u"])) <= 20.0


def test_an_fmu_error_ends_both_loops_at_the_same_step_with_the_same_reason(tmp_path):
    """A step at 1 s scaled by 1e306 into the plant: the plant's state diverges (doStep
    fails)."""
    text = """
connections = [{ from = "kick.r", to = "plant.u", gain = 1e306 }]
[run]
stop_time = 2.0
[units.plant]
plant = "flexible_joint"
[units.kick]
type = "step"
parameters = { time = 1.0, final = 1.0 }
"""
    (c, rc, stop_c), (p, rp, stop_p) = _runs(tmp_path, _scenario(tmp_path, text))
    assert rc.status == rp.status == "error"
    assert rc.reason == rp.reason and "unit 'plant'" in rc.reason and "FmuError" in rc.reason
    assert rc.steps == rp.steps and 500 < rc.steps < 1001
    assert stop_c["reason"] == stop_p["reason"] and "doStep at t = 1" in rc.reason
    np.testing.assert_array_equal(c["plant"]["q"], p["plant"]["q"])


def test_paced_run_and_a_system_given_to_run_system(tmp_path):
    """realtime pacing in C; run_system on a built System without recording counts the
    steps."""
    _identical(tmp_path, ROOT / "examples" / "flexible_joint_pid.toml", 0.2, realtime=20.0)
    system = load_scenario(ROOT / "examples" / "flexible_joint_pid.toml").build_system()
    result = run_system(system, 1.0, None, DT)
    assert (result.status, result.steps, result.loop) == ("completed", 501, "C")


def test_python_units_keep_the_python_loop_and_say_so(tmp_path):
    from sim_units import Integrator
    scenario = load_scenario(ROOT / "examples" / "flexible_joint_pid.toml")
    units = [u for u in scenario.build_units() if u.name != "plant"] + [Integrator("plant")]
    result = run_system(System(units, [Connection("pid.u", "plant.u"),
                                       Connection("plant.x", "pid.measurement")]),
                        0.1, None, DT)
    assert result.loop == "Python" and "plant (Integrator)" in result.loop_reason


def test_jacobi_refuses_units_with_a_period(tmp_path):
    with pytest.raises(ValueError, match="master: \"jacobi\" steps every unit at every step, "
                                         "but unit 'reference' has period > 1"):
        cosim.run(_scenario(tmp_path, MULTIRATE), output=tmp_path / "x.mcap", master="jacobi")


def test_the_writer_s_flush_ends_a_block_of_a_slow_run(tmp_path):
    """A run paced at wall-clock speed makes 1000 steps (a block) in 2 s; the writer asks for
    the rows every 100 ms, so the file holds steps long before the first block is full."""
    import threading
    import time
    out = tmp_path / "paced.mcap"
    done = []
    runner = threading.Thread(target=lambda: done.append(cosim.run(
        ROOT / "examples" / "flexible_joint_pid.toml", stop_time=3.0, output=out,
        realtime=1.0)))
    runner.start()
    partial = Path(f"{out}.partial")
    seen = 0
    while runner.is_alive() and not seen:
        if partial.exists():
            try:
                seen = len(read_arrays(partial)["plant"]["k"])
            except Exception:  # the header is still being written
                pass
        time.sleep(0.02)
    runner.join()
    assert 0 < seen < 1000
    assert done[0].loop == "C" and done[0].steps == 1501


def test_a_signal_before_the_loop_starts_ends_both_loops_after_step_0(tmp_path):
    """SIGINT while the units reset (the master's handler has it; the C loop's is not yet
    installed): both loops make step 0 only and say "interrupted by SIGINT"."""
    import os
    import signal
    from cosim.library.references import Sine

    class SignallingSine(Sine):
        """A sine whose reset sends SIGINT to this process once armed (still compiled: it
        changes neither output nor advance)."""

        armed = False

        def reset(self, t0, dt):
            super().reset(t0, dt)
            if self.armed:
                os.kill(os.getpid(), signal.SIGINT)

    scenario = load_scenario(ROOT / "examples" / "flexible_joint_pid.toml")

    def system():
        units = [u for u in scenario.build_units() if u.name != "reference"]
        reference = SignallingSine("reference", amplitude=1.0, omega=1.0)
        reference.armed = True
        return System(units + [reference], scenario.connections)
    # not recorded: no writer's flush that would end the C loop's first block anyway
    results = [run_system(system(), 1.0, None, DT, loop=loop) for loop in ("auto", "python")]
    assert [r.loop for r in results] == ["C", "Python"]
    for result in results:
        assert (result.status, result.reason, result.steps) == (
            "interrupted", "interrupted by SIGINT", 1)
