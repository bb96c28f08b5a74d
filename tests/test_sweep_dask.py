"""A sweep on a real Dask cluster: a ``dask scheduler`` and two ``dask worker`` processes on
127.0.0.1, one of them killed (SIGKILL) during the sweep. Its runs are redone on the other
and the table equals the sequential one."""

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cosim.analysis.sweep import sweep

ROOT = Path(__file__).resolve().parents[1]
PID = ROOT / "examples" / "flexible_joint_pid.toml"
DASK = [sys.executable, "-m", "dask"]  # the `dask` command of this interpreter
GRID = {"pid.kp": [200.0, 300.0, 400.0, 500.0], "plant.delta.K": [0.0, 5.0, 10.0]}
QUANTITIES = ["rms_e=rms(reference.r - plant.q, after=2)", "peak_u=max_abs(pid.u)"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def cluster():
    """(scheduler address, [worker processes]); everything is stopped afterwards."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    procs = [subprocess.Popen([*DASK, "scheduler", "--host", "127.0.0.1", "--port",
                               str(port), "--no-dashboard"], **quiet)]
    try:
        for i in range(2):
            procs.append(subprocess.Popen(
                [*DASK, "worker", address, "--nthreads", "1", "--no-nanny",
                 "--no-dashboard", "--name", f"w{i}", "--host", "127.0.0.1"], **quiet))
        yield address, procs[1:]
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def test_killed_worker_runs_are_redone_and_the_table_is_complete(cluster):
    from distributed import Client
    address, workers = cluster
    with Client(address, timeout="30s") as client:
        client.wait_for_workers(2, timeout=60)
        pids = client.run(os.getpid)  # {worker address: pid}
        assert sorted(pids.values()) == sorted(p.pid for p in workers)
        killed = {}

        def kill_one(row, done, total):
            if done == 2 and not killed:  # most runs are still to come
                victim = row["worker"]
                os.kill(pids[victim], signal.SIGKILL)
                killed.update(address=victim, at=done, time=time.monotonic())

        table = sweep(PID, grid=GRID, quantities=QUANTITIES, client=client, stop_time=20.0,
                      progress=kill_one)
    assert killed, "the sweep ended before a worker could be killed"
    assert next(p for p in workers if p.pid == pids[killed["address"]]).wait(timeout=10) != 0
    survivor = next(a for a in pids if a != killed["address"])
    assert len(table) == 12 and set(table["status"]) == {"completed"}
    # the killed worker finished some runs (killed after 2 of 12), the survivor the rest
    assert 1 <= (table["worker"] == killed["address"]).sum() <= 6
    assert set(table["worker"]) == {killed["address"], survivor}
    sequential = sweep(PID, grid=GRID, quantities=QUANTITIES, jobs=1, stop_time=20.0)
    cols = [c for c in table.columns if c not in ("wall_time", "worker")]
    assert table[cols].equals(sequential[cols])
