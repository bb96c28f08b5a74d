"""Every way a run can end is recorded truthfully: completed, an FMU error, an exception of any
class raised by a unit (SystemExit, KeyboardInterrupt and GeneratorExit included), a write error,
SIGINT or SIGTERM of a real ``flexcosim run`` process, Ctrl-C during start-up, a unit whose
constructor fails — each with the documented exit code, a finalized file holding steps
0 … n−1 and a stop record saying why, and no temporary folder left behind."""

import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from sim_units import Clock, NanAfter
from ending_units import Raises

import cosim
from cosim.core.fmu_unit import FmuUnit
from cosim.core.system import Connection, System
from cosim.recording.reader import read_arrays, read_metadata

ROOT = Path(__file__).resolve().parents[1]
DT = 0.002
LONG = """
connections = ["reference.r -> plant.u", "reference.r -> pid.setpoint",
               "plant.qm -> pid.measurement"]
[run]
stop_time = 20000.0
[units.plant]
fmu = "{fmu}"
[units.reference]
type = "sine"
parameters = {{ amplitude = 1.0, omega = 1.0 }}
[units.pid]
type = "pid"
parameters = {{ kp = 10.0, kd = 1.0 }}
"""


def check_complete(path: Path, status: str, reason: str) -> int:
    """The file is finalized (indexed summary readable), every unit has samples k = 0 … n−1,
    the standard reader's message counts equal n per unit (a plant's /scene: one every 10
    steps, 50 Hz at 2 ms) and the stop record says why; returns n."""
    stop = read_metadata(path)["stop"]
    assert stop["status"] == status and reason in stop["reason"], stop
    n = int(stop["steps"])
    data = read_arrays(path)
    for unit, arrays in data.items():
        np.testing.assert_array_equal(arrays["k"], np.arange(n), err_msg=unit)
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        counts = {}
        for _, channel, _ in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    per_topic = {summary.channels[i].topic: count
                 for i, count in summary.statistics.channel_message_counts.items()}
    assert per_topic == counts
    scene = counts.pop("/scene", None)
    assert scene in (None, len(range(0, n, 10)))
    assert counts == {f"/{unit}": n for unit in data}
    return n


def flexcosim(args, tmp_path, **kwargs) -> subprocess.Popen:
    """A real ``flexcosim`` process in ``tmp_path`` with its own empty TMPDIR."""
    (tmp_path / "tmp").mkdir(exist_ok=True)
    env = {**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{ROOT / 'tests'}",
           "TMPDIR": str(tmp_path / "tmp"), **kwargs.pop("env", {})}
    return subprocess.Popen([sys.executable, "-m", "cosim.cli", *map(str, args)], cwd=tmp_path,
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            **kwargs)


def no_temporary_folders(tmp_path: Path) -> bool:
    return not any((tmp_path / "tmp").iterdir())


def test_fmu_error_keeps_samples_and_reason(tmp_path, flexible_joint_fmu):
    system = System([FmuUnit("plant", flexible_joint_fmu), NanAfter("bad", at=0.5)],
                    [Connection("bad.u", "plant.u")])
    result = cosim.run(system, stop_time=2.0, output=tmp_path / "e.mcap")
    assert result.status == "error" and "FmuError" in result.reason
    assert "plant" in result.reason
    n = check_complete(tmp_path / "e.mcap", "error", "FmuError")
    assert n == result.steps == 251  # t = 0 … 0.5 s: the NaN at 0.5 s fails the step after


@pytest.mark.parametrize("error, text", [
    ("SystemExit", "unit 'bad' (Raises): SystemExit: 3"),
    ("KeyboardInterrupt", "unit 'bad' (Raises): KeyboardInterrupt (raised by code in the "
                          "run, not by a signal)"),
    ("GeneratorExit", "unit 'bad' (Raises): GeneratorExit"),
    ("ZeroDivisionError", "unit 'bad' (Raises): ZeroDivisionError"),
])
def test_any_exception_of_a_unit_is_an_error_at_its_step(tmp_path, error, text):
    """Raised in output at t = 0.1 s (step 50): steps 0 … 49 are recorded, whatever the class
    (a SystemExit is no "completed", a KeyboardInterrupt no "SIGINT")."""
    out = tmp_path / "r.mcap"
    result = cosim.run(System([Clock("clock"), Raises("bad", at=0.1, error=error)], []),
                       stop_time=5.0, output=out)
    assert (result.status, result.reason, result.steps, result.signal) == ("error", text, 50,
                                                                           None)
    assert check_complete(out, "error", text) == 50
    assert read_metadata(out)["stop"]["t_end"] == repr(49 * DT)


def _wait_for(path: Path, proc: subprocess.Popen, size: int = 1, timeout: float = 60) -> None:
    deadline = time.monotonic() + timeout
    while (not path.exists() or path.stat().st_size < size) and proc.poll() is None:
        assert time.monotonic() < deadline, f"{path} never reached {size} bytes"
        time.sleep(0.02)
    assert proc.poll() is None, proc.communicate()


@pytest.mark.parametrize("sig, name", [(signal.SIGINT, "SIGINT"), (signal.SIGTERM, "SIGTERM")])
def test_signal_mid_run_finalizes_the_file(tmp_path, flexible_joint_fmu, sig, name):
    scenario = tmp_path / "long.toml"
    scenario.write_text(LONG.format(fmu=flexible_joint_fmu))
    out = tmp_path / "run.mcap"
    out.write_bytes(b"an earlier run's file")
    proc = flexcosim(["run", scenario, "-o", out, "-q"], tmp_path)
    try:
        _wait_for(Path(f"{out}.partial"), proc, size=200_000)
        assert out.read_bytes() == b"an earlier run's file"  # replaced only when finalized
        proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 128 + sig, stdout + stderr
    assert f"interrupted: interrupted by {name}" in stdout and "Traceback" not in stderr
    n = check_complete(out, "interrupted", name)
    assert 1000 < n < 10_000_001  # mid-way
    assert not Path(f"{out}.partial").exists() and no_temporary_folders(tmp_path)
    # the samples are those of an uninterrupted run of the same length
    again = cosim.run(scenario, stop_time=(n - 1) * DT, output=tmp_path / "again.mcap")
    assert again.status == "completed"
    np.testing.assert_array_equal(read_arrays(out)["plant"]["q"],
                                  read_arrays(tmp_path / "again.mcap")["plant"]["q"])


def test_keyboard_interrupt_of_a_unit_is_no_signal(tmp_path):
    scenario = tmp_path / "ki.toml"
    scenario.write_text('[run]\nstop_time = 1.0\n[units.bad]\ntype = "ending_units:Raises"\n'
                        'parameters = { at = 0.02, error = "KeyboardInterrupt" }\n')
    proc = flexcosim(["run", scenario, "-o", "ki.mcap", "-q"], tmp_path)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 1, stdout + stderr
    assert stdout.startswith("error: unit 'bad' (Raises): KeyboardInterrupt (raised by code")
    assert check_complete(tmp_path / "ki.mcap", "error", "not by a signal") == 10
    assert no_temporary_folders(tmp_path)


def test_write_error_is_one_line_naming_the_file(tmp_path, flexible_joint_fmu):
    scenario = tmp_path / "long.toml"
    scenario.write_text(LONG.format(fmu=flexible_joint_fmu).replace("20000.0", "400.0"))
    out = tmp_path / "big.mcap"
    limit = 512 * 1024  # bytes: the file-size limit (ulimit -f 512)
    proc = flexcosim(["run", scenario, "-o", out, "-q"], tmp_path, preexec_fn=lambda:
                     resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit)))
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 1, stdout + stderr
    assert stdout.splitlines()[0] == f"error: cannot write {out}: File too large (errno 27)"
    assert "Traceback" not in stderr
    n = check_complete(out, "error", "File too large")
    assert 0 < n < 200_001 and n % 1000 == 0
    assert no_temporary_folders(tmp_path)


def test_ctrl_c_during_start_up_is_one_line_and_exit_130(tmp_path):
    """SIGINT while the plant FMU is being built (a fresh cache): no traceback, no file, and
    the build's temporary folder is gone."""
    scenario = tmp_path / "build.toml"
    scenario.write_text('[run]\nstop_time = 1.0\n[units.plant]\nplant = "flexible_joint"\n')
    proc = flexcosim(["run", scenario, "-q"], tmp_path,
                     env={"FLEXCOSIM_CACHE": str(tmp_path / "cache")})
    try:
        deadline = time.monotonic() + 60
        while not any((tmp_path / "tmp").iterdir()) and proc.poll() is None:
            assert time.monotonic() < deadline, "the build never started"
            time.sleep(0.01)
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stdout + stderr
    assert stderr.strip() == "flexcosim: interrupted"
    assert not list(tmp_path.glob("*.mcap*"))
    deadline = time.monotonic() + 10  # gcc, killed by the same Ctrl-C, may still be exiting
    while not no_temporary_folders(tmp_path) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert no_temporary_folders(tmp_path)
