"""``flexcosim recover``: the file of a run killed by SIGKILL — paced and unpaced — becomes a
standard MCAP file (summary, indexes) that the ``mcap`` reader reads completely; the writer
flushed it at least every 1000 steps and every 100 ms, so a paced run killed before its
1000th step still has its first steps."""

import signal
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from cosim.cli import main
from cosim.recording.reader import read_arrays, read_metadata
from cosim.recording.recover import recover

from test_run_end import LONG, flexcosim


def _steps_in(partial: Path) -> int:
    try:
        return read_arrays(partial, damage=[])["plant"]["k"].size
    except (ValueError, KeyError, OSError):  # not yet written
        return 0


def _killed(tmp_path, fmu, args, enough) -> tuple[Path, Path]:
    """Runs the long scenario with ``args`` and SIGKILLs it once ``enough(partial)``."""
    scenario = tmp_path / "long.toml"
    scenario.write_text(LONG.format(fmu=fmu))
    out = tmp_path / "run.mcap"
    partial = Path(f"{out}.partial")
    proc = flexcosim(["run", scenario, "-o", out, "-q", *args], tmp_path)
    try:
        deadline = time.monotonic() + 60
        while not (partial.exists() and enough(partial)):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "no steps reached the file"
            time.sleep(0.02)
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL and not out.exists()
    return out, partial


def _check_standard(path: Path) -> int:
    """The standard reader reads every message through the summary's indexes; steps 0 … n−1
    of every unit, every 10th on /scene (50 Hz at 2 ms); returns n (the stop record's
    steps)."""
    stop = read_metadata(path)["stop"]
    n = int(stop["steps"])
    assert stop["status"] == "recovered" and n > 0
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None and summary.chunk_indexes
        steps = {}
        for _, channel, message in reader.iter_messages():
            steps.setdefault(channel.topic, []).append(message.log_time // 2_000_000)
    assert summary.statistics.message_count == 3 * n + len(range(0, n, 10))
    for topic, ks in steps.items():
        np.testing.assert_array_equal(ks, np.arange(0, n, 10 if topic == "/scene" else 1),
                                      err_msg=topic)
    assert set(steps) == {"/plant", "/reference", "/pid", "/scene"}
    return n


def test_paced_run_killed_before_its_1000th_step(tmp_path, capsys, flexible_joint_fmu):
    """At 1/20 of real time a step takes 40 ms: the steps are on disk long before step 1000
    (the 100 ms flush), and recover makes them a standard file."""
    out, partial = _killed(tmp_path, flexible_joint_fmu, ["--realtime", "0.05"],
                           lambda p: _steps_in(p) > 0)
    assert main(["recover", str(partial)]) == 0
    said = capsys.readouterr().out
    n = _check_standard(out)
    assert 0 < n < 1000 and said.startswith(f"{out}: {n} steps recovered")
    assert not partial.exists()
    assert "metadata" not in said and read_metadata(out)["scenario"]["text"]


def test_unpaced_run_killed_mid_way(tmp_path, flexible_joint_fmu):
    out, partial = _killed(tmp_path, flexible_joint_fmu, [],
                           lambda p: p.stat().st_size > 2_000_000)
    on_disk = _steps_in(partial)
    result = recover(partial, tmp_path / "recovered.mcap")
    assert result.output == tmp_path / "recovered.mcap" and not partial.exists()
    n = _check_standard(result.output)
    assert n == result.steps >= on_disk > 1000 and n % 2 == 0
    assert result.t_end == pytest.approx((n - 1) * 0.002)
    # the recovered values are those the run computed: the plant of an uninterrupted run
    import cosim
    again = cosim.run(tmp_path / "long.toml", stop_time=(n - 1) * 0.002,
                      output=tmp_path / "again.mcap")
    np.testing.assert_array_equal(read_arrays(result.output)["plant"]["q"],
                                  read_arrays(again.output)["plant"]["q"])


def test_recover_refuses_a_file_being_written(tmp_path, flexible_joint_fmu):
    scenario = tmp_path / "long.toml"
    scenario.write_text(LONG.format(fmu=flexible_joint_fmu))
    out = tmp_path / "run.mcap"
    partial = Path(f"{out}.partial")
    proc = flexcosim(["run", scenario, "-o", out, "-q"], tmp_path)
    try:
        deadline = time.monotonic() + 60
        while not partial.exists() or partial.stat().st_size < 1000:
            assert time.monotonic() < deadline and proc.poll() is None
            time.sleep(0.02)
        with pytest.raises(RuntimeError, match="a run is still writing it"):
            recover(partial)
    finally:
        proc.kill()
        proc.communicate()


@pytest.mark.parametrize("content, needle", [(b"", "not an MCAP file"),
                                             (b"\x89MCAP0\r\n", "nothing to recover")])
def test_nothing_to_recover(tmp_path, capsys, content, needle):
    partial = tmp_path / "x.mcap.partial"
    partial.write_bytes(content)
    assert main(["recover", str(partial)]) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1
    assert partial.exists()
