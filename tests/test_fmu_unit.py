"""FmuUnit's life cycle: extracted once per FMU file (its units share it) and reset in place
(sweeps reset thousands of times), its folder removed at close and on every failure; an FMU
whose binary is corrupt is a clear error that leaves the working directory alone; a file that
is no FMU is one line."""

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cosim.core.fmu_extraction import FmuFileError
from cosim.core.fmu_unit import FmuError, FmuUnit

ROOT = Path(__file__).resolve().parents[1]
DT = 0.002


@pytest.fixture
def private_tmp(tmp_path, monkeypatch):
    """A TMPDIR of its own, to see the folders units extract into."""
    import tempfile
    folder = tmp_path / "tmp"
    folder.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    return folder


def _simulate(unit: FmuUnit, steps: int = 300) -> np.ndarray:
    unit.reset(0.0, DT)
    rows = [unit.y.copy()]
    u = np.array([0.3] * len(unit.inputs))
    for k in range(steps):
        unit.advance(k * DT, DT, u)
        rows.append(unit.y.copy())
    return np.array(rows)


def _own_copy(fmu: Path, folder: Path) -> Path:
    """A copy of ``fmu`` that no other unit of the session loads (units of one FMU file share
    one extraction, which another test's open unit may hold)."""
    own = folder / f"own-{fmu.name}"
    shutil.copyfile(fmu, own)
    return own


@pytest.mark.parametrize("version", [2, 3])
def test_reset_reuses_the_extracted_fmu_and_starts_over(plant_fmus, private_tmp, version):
    fmu = _own_copy(plant_fmus("flexible_joint", version), private_tmp.parent)
    unit = FmuUnit("plant", fmu, {"K": 20.0})
    first = _simulate(unit)
    (folder,) = private_tmp.iterdir()
    for _ in range(5):  # the state, parameters included, starts over at every reset
        np.testing.assert_array_equal(_simulate(unit), first)
    assert list(private_tmp.iterdir()) == [folder]  # extracted once
    fresh = FmuUnit("plant", fmu, {"K": 20.0})
    np.testing.assert_array_equal(_simulate(fresh), first)  # as a new instance does
    default = FmuUnit("plant", fmu)
    assert not np.array_equal(_simulate(default), first)  # K matters
    for u in (unit, fresh, default):
        u.close()
    assert not any(private_tmp.iterdir())


def test_units_of_one_fmu_file_share_one_extraction_until_the_last_closes(
        flexible_joint_fmu, private_tmp, tmp_path):
    """N units of one FMU file load one copy of its library (instances side by side, each its
    own state); an FMU that can be instantiated only once per process gets a copy per unit."""
    flexible_joint_fmu = _own_copy(flexible_joint_fmu, tmp_path)
    reference = _simulate(FmuUnit("alone", flexible_joint_fmu, {"K": 20.0}))
    units = [FmuUnit(f"plant{i}", flexible_joint_fmu, {"K": 20.0 + i}) for i in range(3)]
    for u in units:
        u.reset(0.0, DT)
    assert len(list(private_tmp.iterdir())) == 1
    np.testing.assert_array_equal(_simulate(units[0]), reference)  # others instantiated
    units[0].close()
    units[1].close()
    assert len(list(private_tmp.iterdir())) == 1  # plant2 still loads from it
    units[2].close()
    assert not any(private_tmp.iterdir())
    once = tmp_path / "once.fmu"
    with zipfile.ZipFile(flexible_joint_fmu) as src, zipfile.ZipFile(once, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                assert b'canBeInstantiatedOnlyOncePerProcess="false"' in data
                data = data.replace(b'canBeInstantiatedOnlyOncePerProcess="false"',
                                    b'canBeInstantiatedOnlyOncePerProcess="true"')
            dst.writestr(item, data)
    apart = [FmuUnit(f"once{i}", once) for i in range(2)]
    for u in apart:
        u.reset(0.0, DT)
    assert len(list(private_tmp.iterdir())) == 2
    for u in apart:
        u.close()
    assert not any(private_tmp.iterdir())


def test_failed_initialization_removes_the_folder(flexible_joint_fmu, private_tmp):
    unit = FmuUnit("plant", flexible_joint_fmu, {"K": float("nan")})
    with pytest.raises(FmuError, match="unit 'plant'"):
        unit.reset(0.0, DT)
    assert not any(private_tmp.iterdir())


def _corrupt_binary(fmu: Path, to: Path) -> Path:
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(to, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            dst.writestr(item, b"\x7fELF garbage" * 100 if item.filename.endswith(".so")
                         else data)
    return to


def test_corrupt_binary_is_a_clear_error_and_keeps_the_directory(
        tmp_path, flexible_joint_fmu, private_tmp):
    broken = _corrupt_binary(flexible_joint_fmu, tmp_path / "broken.fmu")
    cwd = os.getcwd()
    unit = FmuUnit("plant", broken)
    with pytest.raises(FmuError) as error:
        unit.reset(0.0, DT)
    assert os.getcwd() == cwd
    assert str(error.value).startswith(
        f"unit 'plant' ({broken}): cannot load the FMU's shared library "
        "binaries/linux64/flexible_joint.so: ")
    assert not any(private_tmp.iterdir())


def test_run_with_a_corrupt_binary_writes_its_relative_output(tmp_path, flexible_joint_fmu):
    _corrupt_binary(flexible_joint_fmu, tmp_path / "broken.fmu")
    (tmp_path / "s.toml").write_text('[run]\nstop_time = 1.0\n[units.plant]\n'
                                     'fmu = "broken.fmu"\n')
    out = subprocess.run([sys.executable, "-m", "cosim.cli", "run", "s.toml", "-o", "out.mcap",
                          "-q"], cwd=tmp_path, capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert out.returncode == 1 and "Traceback" not in out.stderr
    assert out.stdout.startswith("error: FmuError: unit 'plant' (broken.fmu): cannot load the "
                                 "FMU's shared library binaries/linux64/flexible_joint.so: ")
    from cosim.recording.reader import read_metadata
    stop = read_metadata(tmp_path / "out.mcap")["stop"]
    assert stop["status"] == "error" and stop["steps"] == "0"


@pytest.mark.parametrize("content", [b"", "half"])
def test_validate_a_file_that_is_no_fmu(tmp_path, flexible_joint_fmu, content):
    bad = tmp_path / "bad.fmu"
    data = flexible_joint_fmu.read_bytes()
    bad.write_bytes(data[: len(data) // 2] if content == "half" else content)
    out = subprocess.run([sys.executable, "-m", "cosim.cli", "validate", str(bad)],
                         capture_output=True, text=True, env={**os.environ,
                                                              "PYTHONPATH": str(ROOT)})
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert out.stderr.strip() == (f"flexcosim: error: {bad} is not an FMU: not a zip archive "
                                  "(empty or truncated?)")
    with pytest.raises(FmuFileError, match="unit 'p': "):
        FmuUnit("p", bad)


def test_validate_reports_a_corrupt_binary(tmp_path, flexible_joint_fmu, capsys, private_tmp):
    from cosim.cli import main
    broken = _corrupt_binary(flexible_joint_fmu, tmp_path / "broken.fmu")
    cwd = os.getcwd()
    assert main(["validate", str(broken)]) == 1
    out = capsys.readouterr().out
    assert out.startswith("smoke test: unit 'smoke'") and "cannot load" in out
    assert os.getcwd() == cwd and not any(private_tmp.iterdir())
