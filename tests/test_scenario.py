"""Scenario keys: seed, record, fmi_version; metadata, layout and metrics of a run."""

import hashlib
import json

import numpy as np
import pytest

import cosim
from cosim.library.randomness import derive_seed
from cosim.recording.reader import read, read_metadata
from cosim.core.scenario import ScenarioError, load_scenario

NOISY = """
connections = ["ref.r -> n1.y", "ref.r -> n2.y"]
[run]
stop_time = 0.2
{run}
[units.ref]
type = "sine"
[units.n1]
type = "gaussian_noise"
parameters = {{ ports = ["y"], std = 1.0 {n1} }}
[units.n2]
type = "gaussian_noise"
parameters = {{ ports = ["y"], std = 1.0 }}
[units.ou]
type = "ornstein_uhlenbeck"
parameters = {{ sigma = 1.0 }}
"""

CLOSED = """
connections = ["reference.r -> pid.setpoint", "plant.qm -> pid.measurement",
               "pid.u -> sat.u", "sat.u -> plant.u"]
[run]
stop_time = 1.0
{run}
[units.plant]
plant = "flexible_joint"
parameters = {{ K = 35.0 }}
{plant}
[units.reference]
type = "step"
parameters = {{ initial = 0.0, final = 0.5, time = 0.1, unit = "rad" }}
[units.pid]
type = "pid"
parameters = {{ kp = 400.0, ki = 200.0, kd = 40.0 }}
[units.sat]
type = "saturation"
parameters = {{ ports = ["u"], lower = -50.0, upper = 50.0 }}
"""


def _write(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _noise(path, **kw):
    result = cosim.run(path, output=path.with_suffix(".mcap"), **kw)
    assert result.status == "completed", result.reason
    frames = read(result.output)
    return {u: frames[u].to_numpy() for u in ("n1", "n2", "ou")}


def test_run_seed_derives_unit_seeds(tmp_path):
    seeded = _write(tmp_path, NOISY.format(run="seed = 5", n1=""))
    first, again = _noise(seeded), _noise(seeded)
    for unit in first:
        np.testing.assert_array_equal(first[unit], again[unit])
    assert not np.allclose(first["n1"], first["n2"])  # independent streams
    units = read_metadata(seeded.with_suffix(".mcap"))["units"]
    assert json.loads(units["n1"])["seed"] == derive_seed(5, "n1")
    other = _noise(seeded, seed=6)  # cosim.run(seed=...) overrides [run] seed
    assert not np.allclose(other["n1"], first["n1"])
    own = _write(tmp_path, NOISY.format(run="seed = 5", n1=", seed = 123"), "own.toml")
    mine = _noise(own)
    np.testing.assert_array_equal(mine["n2"], first["n2"])
    assert not np.allclose(mine["n1"], first["n1"])
    assert json.loads(read_metadata(own.with_suffix(".mcap"))["units"]["n1"])["seed"] == 123
    # no seed anywhere: fresh entropy, recorded so the run can be repeated
    free = _write(tmp_path, NOISY.format(run="", n1=""), "free.toml")
    _noise(free)
    seed = json.loads(read_metadata(free.with_suffix(".mcap"))["units"]["n1"])["seed"]
    assert isinstance(seed, int) and seed >= 0


def test_record_selects_topics_and_ports(tmp_path):
    path = _write(tmp_path, CLOSED.format(run='record = ["plant.q*", "pid"]', plant=""))
    result = cosim.run(path, output=tmp_path / "sel.mcap")
    frames = read(result.output)
    assert sorted(frames) == ["pid", "plant"]
    assert list(frames["plant"].columns) == ["q", "q_dot", "qm", "qm_dot"]
    assert list(frames["pid"].columns) == ["u"] and len(frames["pid"]) == 501
    for record, needle in [('["nope"]', "run.record: selector 'nope': unknown unit 'nope'"),
                           ('["plant.zz"]', "unit 'plant' has no output matching 'zz'; its "
                                            "outputs are ['q', 'q_dot'"),
                           ("[]", "run.record: expected a non-empty list")]:
        bad = _write(tmp_path, CLOSED.format(run=f"record = {record}", plant=""), "bad.toml")
        with pytest.raises(ScenarioError, match=needle.replace("[", r"\[")):
            load_scenario(bad).build_system()


def test_fmi_version_key(tmp_path):
    ok = _write(tmp_path, CLOSED.format(run="", plant='fmi_version = "2.0"'))
    assert load_scenario(ok).units["plant"]["fmi_version"] == "2.0"
    bad = _write(tmp_path, CLOSED.format(run="", plant='fmi_version = "4.0"'), "bad.toml")
    with pytest.raises(ScenarioError, match=r"units.plant.fmi_version: expected one of "
                                            r"'2.0', '3.0', got '4.0'"):
        load_scenario(bad)
    three = _write(tmp_path, CLOSED.format(run="", plant='fmi_version = "3.0"'), "three.toml")
    result = cosim.run(three, stop_time=0.2, output=tmp_path / "three.mcap")
    assert load_scenario(three).build_system().by_name["plant"].fmi_version == "3.0"
    assert load_scenario(ok).build_system().by_name["plant"].fmi_version == "2.0"
    two = cosim.run(ok, stop_time=0.2, output=tmp_path / "two.mcap")
    assert result.status == two.status == "completed"
    params = json.loads(read_metadata(result.output)["parameters"]["plant"])
    assert params["K"] == 35.0 and params["MgL"] == 5.0
    np.testing.assert_allclose(read(result.output)["plant"]["q"], read(two.output)["plant"]["q"],
                               rtol=1e-12, atol=1e-14)


def _panels(node):
    """Every panel of a Foxglove layout's content tree (tabs, splits, stacks)."""
    if isinstance(node, dict):
        if "panelType" in node:
            yield node
        for value in node.values():
            yield from _panels(value)
    elif isinstance(node, list):
        for value in node:
            yield from _panels(value)


def test_metadata_layout_and_metrics(tmp_path):
    path = _write(tmp_path, CLOSED.format(run="", plant=""))
    result = cosim.run(path, output=tmp_path / "run.mcap")
    assert result.status == "completed"
    meta = read_metadata(result.output)
    assert meta["scenario"]["text"] == path.read_text()
    assert meta["versions"]["fmpy"] and meta["versions"]["numpy"] == np.__version__
    assert "git" in meta["versions"]
    params = json.loads(meta["parameters"]["plant"])
    assert params["K"] == 35.0 and params["MgL"] == 5.0 and params["I"] == 1.0
    plant = json.loads(meta["units"]["plant"])
    fmu_bytes = open(plant["fmu"], "rb").read()
    assert plant["sha256"] == hashlib.sha256(fmu_bytes).hexdigest()
    assert json.loads(meta["signals"]["tracking"]) == [["plant.qm", "reference.r"]]
    assert json.loads(meta["signals"]["controls"]) == ["sat.u"]
    assert json.loads(meta["run"]["stop_time"]) == 1.0
    # the Foxglove layout next to the file: one plot per output, the reference beside qm
    layout = json.loads((tmp_path / "run.layout.json").read_text())
    panels = list(_panels(layout["content"]))
    # the 3D panel draws /scene
    assert {p["panelType"] for p in panels} == {"Plot", "ThreeDee"}
    paths = [[s["value"] for s in p["config"]["paths"]] for p in panels
             if p["panelType"] == "Plot"]
    assert ["/plant.qm", "/reference.r"] in paths and ["/plant.q"] in paths
    assert ["/sat.u"] in paths and ["/pid.u"] in paths
    # metrics of the run
    m = result.metrics()
    assert list(m["output"]) == ["plant.qm"]
    row = m.iloc[0]
    assert 0 < row["rms"] < 0.5 and row["overshoot"] >= 0 and row["rise_time"] > 0
    frames = result.read()
    e = frames["reference"]["r"].to_numpy() - frames["plant"]["qm"].to_numpy()
    assert row["max_error"] == np.abs(e).max() and row["rms"] == pytest.approx(
        np.sqrt(np.mean(e**2)))
    assert row["final_error"] == e[-1]
    from cosim.analysis.metrics import step_response
    t = frames["plant"].index.to_numpy()
    after = t >= 0.1
    sr = step_response(t[after], frames["plant"]["qm"].to_numpy()[after], y_final=0.5)
    for key in ("overshoot", "rise_time", "settling_time"):
        np.testing.assert_equal(row[key], sr[key])
