"""The flexcosim command end to end: gen, validate, run, info; bad input is one line, exit 2."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "flexible_joint_pid.toml"


def flexcosim(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "cosim.cli", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd or ROOT)


def test_plants_and_info():
    out = flexcosim("plants")
    assert out.returncode == 0 and "flexible_joint" in out.stdout
    info = json.loads(flexcosim("info", "flexible_joint", "--json").stdout)
    params = {p["name"]: (p["value"], p["unit"]) for p in info["parameters"]}
    assert params["K"] == (40.0, "N.m/rad") and params["MgL"] == (5.0, "N.m")
    assert params["q_0"][0] == 0.1
    assert [s["name"] for s in info["outputs"]] == ["q", "q_dot", "qm", "qm_dot"]


def test_gen_validate_run_end_to_end(tmp_path):
    fmu = tmp_path / "fj.fmu"
    gen = flexcosim("gen", "flexible_joint", "-o", fmu, "--set", "K=35")
    assert gen.returncode == 0, gen.stderr
    val = flexcosim("validate", fmu)
    assert val.returncode == 0, val.stdout + val.stderr

    scenario = tmp_path / "s.toml"
    scenario.write_text(EXAMPLE.read_text().replace('plant = "flexible_joint"', 'fmu = "fj.fmu"'))
    mcap_path = tmp_path / "run.mcap"
    run = flexcosim("run", scenario, "-o", mcap_path, "--stop-time", "1.0")
    assert run.returncode == 0, run.stderr
    assert "completed" in run.stdout

    n = 501  # samples at t = 0, 2 ms, ..., 1 s
    times: dict[str, list[int]] = {}
    with open(mcap_path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        for schema, channel, message in reader.iter_messages():
            times.setdefault(channel.topic, []).append(message.log_time)
    assert sorted(times) == ["/pid", "/plant", "/reference"]
    for topic, ts in times.items():
        assert np.array_equal(np.sort(ts), np.arange(n) * 2_000_000), topic

    from cosim.record import read
    frames = read(mcap_path)
    # the reference is sin t, exactly, at every recorded time
    ref = frames["reference"]
    np.testing.assert_allclose(ref["r"].to_numpy(), np.sin(ref.index.to_numpy()), atol=1e-15)
    # --set changed the start value in the FMU, and the run's metadata names that FMU
    from fmpy import read_model_description
    from cosim.record import read_metadata
    start = {v.name: v.start for v in read_model_description(str(fmu)).modelVariables}
    assert float(start["K"]) == 35.0
    plant = json.loads(read_metadata(mcap_path)["units"]["plant"])
    assert plant["fmu"] == str(fmu) and len(plant["sha256"]) == 64


@pytest.mark.parametrize("args, needle", [
    (("info", "no_such_plant"), "unknown plant 'no_such_plant'"),
    (("gen", "flexible_joint", "-o", "x.fmu", "--set", "Kx=1"), "no parameter 'Kx'"),
    (("gen", "flexible_joint", "-o", "x.fmu", "--set", "K"), "expected NAME=VALUE"),
    (("validate", "missing.fmu"), "does not exist"),
    (("run", "missing.toml"), "missing.toml: scenario file does not exist"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, needle):
    out = flexcosim(*args, cwd=tmp_path)
    assert out.returncode == 2
    assert needle in out.stderr
    assert "Traceback" not in out.stderr and len(out.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("text, needle", [
    ("[run]\nstop_time = 1\n", "units: a scenario needs at least one unit"),
    ("[run]\nstop_time = 'x'\n[units.a]\ntype='sine'\n", "run.stop_time: expected a finite number"),
    ("[units.a]\ntype='sine'\n", "run.stop_time: missing"),
    ("[run]\nstop_time = 1\n[units.a]\ntype='nope'\n", "units.a.type: unknown unit type 'nope'"),
    ("[run]\nstop_time = 1\n[units.a]\nplant='nope'\n", "units.a.plant: unknown plant 'nope'"),
    ("[run]\nstop_time = 1\n[units.a]\nfmu='nope.fmu'\n", "units.a.fmu: FMU file"),
    ("[run]\nstop_time = 1\n[units.a]\ntype='sine'\nparameters={omegax=1}\n",
     "units.a.parameters.omegax: unknown parameter 'omegax' for unit type 'sine'"),
    ("connections=['a.r -> a.zz']\n[run]\nstop_time = 1\n[units.a]\ntype='sine'\n",
     "connections[0]: connection target 'a.zz': unit 'a' has no input 'zz'; its inputs are []"),
    ("connections=['a.nope -> b.setpoint']\n[run]\nstop_time = 1\n[units.a]\ntype='sine'\n"
     "[units.b]\ntype='pid'\nparameters={kp=1}\n",
     "unit 'a' has no output 'nope'; its outputs are ['r', 'r_d1', 'r_d2', 'r_d3', 'r_d4']"),
    ("[run]\nstop_time = 1\n[units.a\n", "not valid TOML"),
])
def test_malformed_scenarios_name_file_and_key(tmp_path, text, needle):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = flexcosim("run", path, cwd=tmp_path)
    assert out.returncode == 2, out.stdout + out.stderr
    assert str(path) in out.stderr and needle in out.stderr, out.stderr
    assert "Traceback" not in out.stderr
