"""tools/check_reference_fmus.py on the hand-written test FMUs: the master and fmpy agree on a
co-simulation FMU, what the master refuses is reported (not raised), bad input is one line."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
import check_reference_fmus as tool  # noqa: E402


@pytest.fixture(scope="module")
def fmu_dir(built_test_fmu, tmp_path_factory):
    folder = tmp_path_factory.mktemp("reference-like")
    for model, version in (("bouncing_ball", 3), ("dahlquist_input", 2), ("stair", 2)):
        shutil.copy(built_test_fmu(model, version), folder)
    return folder


def test_master_and_fmpy_agree_on_a_bouncing_ball(fmu_dir):
    """Same FMU, same steps: equal to rounding (fmpy's steps differ from k·h by ulps)."""
    row = tool.compare_fmu(fmu_dir / "bouncing_ball-fmi3.fmu", step=0.01, stop_time=2.0)
    assert (row.fmi_version, row.interface, row.outputs) == ("3.0", "CS", ["h", "v"])
    assert row.status == "agree" and row.max_abs < 1e-9


def test_master_and_fmpy_agree_in_model_exchange(fmu_dir):
    """Both integrate with CVODE at rtol 1e-8 and max step stop/50: the bounce times and the
    samples agree far inside the 1e-6 relative agreement tolerance (measured 5e-13)."""
    row = tool.compare_fmu(fmu_dir / "bouncing_ball-fmi3.fmu", step=0.01, stop_time=2.0,
                           interface="me")
    assert (row.interface, row.outputs, row.status) == ("ME", ["h", "v"], "agree")


def test_table_has_a_row_per_fmu_and_reports_refusals(fmu_dir, capsys):
    """stair's Integer output: compared once the master records Integers, until then the
    master's own refusal as the status; never an exception."""
    assert tool.main([str(fmu_dir), "--stop-time", "3"]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = {cells[0]: cells for cells in
            ([c.strip() for c in line.strip("|").split("|")] for line in lines[2:])}
    assert sorted(rows) == ["bouncing_ball-fmi3.fmu", "dahlquist_input-fmi2.fmu", "stair-fmi2.fmu"]
    assert rows["dahlquist_input-fmi2.fmu"][1:4] == ["2.0", "CS", "x"]
    assert rows["dahlquist_input-fmi2.fmu"][6] == "agree"
    stair = tool.compare_fmu(fmu_dir / "stair-fmi2.fmu", stop_time=3.0)
    assert stair.status == "agree" or (stair.status.startswith("not supported: ")
                                       and stair.outputs == [])
    assert rows["stair-fmi2.fmu"][6] == stair.status


def test_unreadable_fmu_is_a_failed_row(tmp_path, capsys):
    (tmp_path / "broken.fmu").write_bytes(b"not a zip")
    assert tool.main([str(tmp_path)]) == 1
    assert "| broken.fmu | – | – | – | – | – | failed: cannot read modelDescription.xml" in \
        capsys.readouterr().out


def test_bad_directory_is_one_line(tmp_path, capsys):
    assert tool.main([str(tmp_path / "missing")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is not a directory" in err
