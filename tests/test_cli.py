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
    assert sorted(times) == ["/pid", "/plant", "/reference", "/scene"]
    for topic, ts in times.items():  # the scene at its default 50 Hz: every 10th step
        every = 10 if topic == "/scene" else 1
        assert np.array_equal(np.sort(ts), np.arange(0, n, every) * 2_000_000), topic

    from cosim.recording.reader import read
    frames = read(mcap_path)
    # the reference is sin t, exactly, at every recorded time
    ref = frames["reference"]
    np.testing.assert_allclose(ref["r"].to_numpy(), np.sin(ref.index.to_numpy()), atol=1e-15)
    # --set changed the start value in the FMU, and the run's metadata names that FMU
    from fmpy import read_model_description
    from cosim.recording.reader import read_metadata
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
    (("export", "missing.mcap", "--csv", "out"), "MCAP file 'missing.mcap' does not exist"),
    (("report", "missing.mcap"), "MCAP file 'missing.mcap' does not exist"),
    (("run", "bad.toml"), "bad.toml: units.a.parameters.omegax: unknown parameter 'omegax'"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, needle):
    (tmp_path / "bad.toml").write_text("[run]\nstop_time = 1\n[units.a]\ntype='sine'\n"
                                       "parameters={omegax=1}\n")
    out = flexcosim(*args, cwd=tmp_path)
    assert out.returncode == 2
    assert needle in out.stderr
    assert "Traceback" not in out.stderr and len(out.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("text, needle", [
    ("[run]\nstop_time = 1\n", "units: a scenario needs at least one unit"),
    ("[run]\nstop_time = 'x'\n[units.a]\ntype='sine'\n", "run.stop_time: expected a real number >= 0 [s], got 'x'"),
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
    ("[run]\nstop_time = 1\nseed = -1\n[units.a]\ntype='sine'\n",
     "run.seed: expected a whole number >= 0, got -1"),
    ("[run]\nstop_time = 1\nrecord = 'a'\n[units.a]\ntype='sine'\n",
     "run.record: expected a non-empty list of strings, got 'a'"),
    ("[run]\nstop_time = 1\nrecord = ['a.x']\n[units.a]\ntype='sine'\n",
     "run.record: selector 'a.x': unit 'a' has no output matching 'x'; its outputs are ['r',"),
    ("[run]\nstop_time = 1\nbogus = 1\n[units.a]\ntype='sine'\n",
     "run.bogus: unknown key 'bogus' for [run]; expected one of ['"),
    ("[run]\nstop_time = 0.0031\n[units.a]\ntype='sine'\n",
     "run.stop_time: 0.0031 s is not a whole number of steps of 0.002 s"),
    ("[run]\nstop_time = 1\n[units.a]\ntype='sine'\nperiod = 0\n",
     "units.a.period: expected a whole number >= 1 [steps], got 0"),
    ("[run]\nstop_time = 1\n[units.a]\ntype='sine'\nplant='x'\n",
     "units.a: expected exactly one of 'plant' (a plant id or module path), 'fmu' (an FMU "
     "file) or 'type' (a Python unit), got ['plant', 'type']"),
    ("[run]\nstop_time = 1\n[units.a]\ntype='sine'\nfmi_version='3.0'\n",
     "units.a.fmi_version: applies to 'plant' units only"),
    ("[run]\nstop_time = 1\n[units.p]\nplant='flexible_joint'\nfmi_version=3\n",
     "units.p.fmi_version: expected one of '2.0', '3.0', got 3"),
    ("[run]\nstop_time = 1\n[units.p]\nplant='flexible_joint'\nparameters={K='x'}\n",
     "units.p.parameters.K: expected a finite real number, got 'x'"),
    ("[run]\nstop_time = 1\n[units.p]\nplant='flexible_joint'\nparameters={Kx=1.0}\n",
     "units.p.parameters.Kx: FMU flexible_joint.fmu has no parameter 'Kx'; expected one of ["),
    ("[run]\nstop_time = 1\n[units.n]\ntype='gaussian_noise'\n"
     "parameters={ports=['y'], std=-1.0}\n", "units.n.parameters.std: expected a real number or a list of real numbers >= 0, "
     "got -1.0"),
    ("[run]\nstop_time = 1\n[units.n]\ntype='delay'\nparameters={ports=['y'], steps=1.5}\n",
     "units.n.parameters.steps: expected a whole number >= 0, got 1.5"),
    ("connections=['a.r b.u']\n[run]\nstop_time = 1\n[units.a]\ntype='sine'\n",
     "connections[0]: expected 'unit.port -> unit.port', got 'a.r b.u'"),
    ("connections=['a.r -> s.u', {from='s.u', to='t.u'}, 't.u -> s.u']\n[run]\nstop_time = 1\n"
     "[units.a]\ntype='sine'\n[units.s]\ntype='saturation'\n"
     "parameters={ports=['u'], lower=-1, upper=1}\n[units.t]\ntype='saturation'\n"
     "parameters={ports=['u'], lower=-1, upper=1}\n",
     "connections[2]: input 's.u' is connected twice"),
    ("connections=[{from='s.u', to='t.u'}, 't.u -> s.u']\n[run]\nstop_time = 1\n"
     "[units.s]\ntype='saturation'\nparameters={ports=['u'], lower=-1, upper=1}\n"
     "[units.t]\ntype='saturation'\nparameters={ports=['u'], lower=-1, upper=1}\n",
     "connections: algebraic loop through feedthrough units: s -> t -> s"),
    ("[run]\nstop_time = 1\n[units.a]\ntype='cosim.core.unit:Nope'\n",
     "units.a.type: cannot import unit type 'cosim.core.unit:Nope'"),
])
def test_malformed_scenarios_name_file_and_key(tmp_path, capsys, monkeypatch, text, needle):
    """In-process (cosim.cli.main, as the console script calls it) to keep the suite fast;
    test_bad_input_is_one_line_and_exit_2 checks the same path in a real process."""
    from cosim.cli import main
    path = tmp_path / "bad.toml"
    path.write_text(text)
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(path)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and needle in err, err
    assert len(err.strip().splitlines()) == 1


def test_failed_fmu_build_is_one_line_and_exit_1(capsys, monkeypatch, tmp_path):
    from cosim.cli import main
    from fmu_src.export import build

    def broken_gcc(sources, library):
        raise build.BuildError(f"gcc failed building {library.name}:\nall.c:1: error: boom")
    monkeypatch.setattr(build, "compile_binary", broken_gcc)
    out = tmp_path / "x.fmu"   # K = 41.5: content no earlier test has put in the cache
    assert main(["gen", "flexible_joint", "-o", str(out), "--set", "K=41.5"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("flexcosim: error: gcc failed building flexible_joint.so")
    assert "Traceback" not in err and not out.exists()
