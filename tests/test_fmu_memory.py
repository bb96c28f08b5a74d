"""Memory and concurrency of every plant FMU, FMI 2 and 3, through a C harness that dlopens the
binary (tests/fmu_harness.c): 500 instantiate/initialize/use/free cycles under valgrind with no
error and no byte definitely lost; 8 instances stepped from 8 threads equal to sequential runs,
and free of data races under helgrind."""

from __future__ import annotations

import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy
import pytest

from fmi_helpers import FMI_VERSIONS, Description
from fmu_src.plants import PLANT_IDS

HARNESS = Path(__file__).parent / "fmu_harness.c"
CYCLES = 500
plants = pytest.mark.parametrize("plant", PLANT_IDS)
versions = pytest.mark.parametrize("version", FMI_VERSIONS)


@pytest.fixture(scope="module")
def harness(tmp_path_factory):
    exe = tmp_path_factory.mktemp("harness") / "fmu_harness"
    subprocess.run(["gcc", "-std=c99", "-O1", "-g", "-Wall", "-Wextra", "-Wpedantic", "-Werror",
                    f"-I{Path(fmpy.__file__).parent / 'c-code'}", str(HARNESS), "-o", str(exe),
                    "-ldl", "-lm", "-pthread"], check=True)
    return exe


def harness_args(path, directory: Path) -> list[str]:
    """LIB VERSION TOKEN NX IN_VRS OUT_VRS KNOWN_VR UNKNOWN_VR for ``path``."""
    with zipfile.ZipFile(path) as zf:
        zf.extractall(directory)
    (library,) = directory.glob("binaries/*/*.so")
    d = Description(path)
    vrs = lambda names: ",".join(str(d.vr[n]) for n in names) or "-"  # noqa: E731
    return [str(library), str(d.version), d.md.guid, str(len(d.states)), vrs(d.inputs),
            vrs(d.outputs), str(d.vr[d.states[0]]), str(d.vr[d.derivatives[0]])]


@plants
@versions
def test_500_cycles_under_valgrind_have_no_errors_and_no_leaks(harness, plant_fmus, plant,
                                                                version, tmp_path):
    if not shutil.which("valgrind"):
        pytest.skip("valgrind is not installed (.ci/run installs it)")
    args = harness_args(plant_fmus(plant, version), tmp_path)
    proc = subprocess.run(["valgrind", "--leak-check=full", "--error-exitcode=99",
                           str(harness), *args, "cycles", str(CYCLES)],
                          capture_output=True, text=True, timeout=600)
    report = proc.stderr
    assert proc.returncode == 0, report[-3000:]
    assert f"cycles: {CYCLES}," in proc.stdout
    assert re.search(r"ERROR SUMMARY: 0 errors", report), report[-3000:]
    lost = re.search(r"definitely lost: ([\d,]+) bytes", report)
    assert lost is None or lost.group(1) == "0", report[-3000:]


@plants
@versions
def test_eight_instances_on_eight_threads_equal_sequential_runs(harness, plant_fmus, plant,
                                                                version, tmp_path):
    args = harness_args(plant_fmus(plant, version), tmp_path)
    proc = subprocess.run([str(harness), *args, "threads", "8", "2000"], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "8 instances x 2000 steps, concurrent == sequential" in proc.stdout
    if shutil.which("valgrind"):   # and no data race: helgrind on a shorter run
        proc = subprocess.run(["valgrind", "--tool=helgrind", "--error-exitcode=99",
                               str(harness), *args, "threads", "8", "100"],
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stderr[-3000:]
        assert "ERROR SUMMARY: 0 errors" in proc.stderr
