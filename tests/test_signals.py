"""No signal timing can make the recorder duplicate or drop a step: 50 real ``flexcosim run``
processes, 4 at a time, each sent SIGINT or SIGTERM at a random moment of its run (from the
moment its output file is claimed: while units reset, between and during chunks, while the
writer thread writes). Every file holds steps 0 … n−1 exactly once per unit, the standard
reader counts n messages per unit (= the stop record's steps), the status is "interrupted"
by that signal, and the exit code is 128 + the signal number."""

import random
import signal
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from mcap.reader import make_reader

from cosim.recording.reader import read_arrays, read_metadata

from test_run_end import LONG, flexcosim

RUNS, PARALLEL = 50, 4
LATEST = 0.3  # s after the output is claimed: the latest moment a signal is sent


def _interrupt(tmp_path: Path, scenario: Path, i: int) -> int:
    """Run i: sends its signal at a random moment, checks its file, returns its steps."""
    rng = random.Random(i)
    sig = (signal.SIGINT, signal.SIGTERM)[i % 2]
    name = signal.Signals(sig).name
    folder = tmp_path / f"run{i}"
    folder.mkdir()
    out = folder / "out.mcap"
    proc = flexcosim(["run", scenario, "-o", out, "-q"], folder)
    try:
        deadline = time.monotonic() + 120
        while not Path(f"{out}.partial").exists() and proc.poll() is None:
            assert time.monotonic() < deadline, "the run never claimed its output"
            time.sleep(0.001)
        time.sleep(rng.uniform(0, LATEST))
        proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 128 + sig, f"{out}: exit {proc.returncode}\n{stdout}{stderr}"
    assert f"interrupted: interrupted by {name}" in stdout and "Traceback" not in stderr
    stop = read_metadata(out)["stop"]
    assert stop["status"] == "interrupted" and stop["reason"] == f"interrupted by {name}"
    n = int(stop["steps"])
    for unit, arrays in read_arrays(out).items():
        np.testing.assert_array_equal(arrays["k"], np.arange(n), err_msg=f"{out} {unit}")
    with open(out, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        counts = {}
        for _, channel, _ in reader.iter_messages(log_time_order=False):
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
        scene = len(range(0, n, 10))  # the plant drawn at 50 Hz: every 10th step of 2 ms
        assert reader.get_summary().statistics.message_count == 2 * n + scene
    assert counts == {"/plant": n, "/pid": n, "/scene": scene}, out
    assert not Path(f"{out}.partial").exists()
    out.unlink()
    return n


def test_random_signals_never_duplicate_or_drop_a_step(tmp_path, flexible_joint_fmu):
    scenario = tmp_path / "long.toml"
    scenario.write_text(LONG.format(fmu=flexible_joint_fmu).replace(
        "stop_time = 20000.0", 'stop_time = 20000.0\nrecord = ["plant.q", "pid"]'))
    with ThreadPoolExecutor(PARALLEL) as pool:
        steps = list(pool.map(lambda i: _interrupt(tmp_path, scenario, i), range(RUNS)))
    # the signals landed all over the run: in its first chunk of 1000 steps (the compiled loop
    # makes those in about a millisecond, so "at its start" is within that chunk) and after many
    assert min(steps) <= 1000 < max(steps)
