"""``flexcosim export-ssp``: the whole loop of a scenario as an SSP 1.0 archive. Its
SystemStructure.ssd validates against the SSP 1.0 schema (the XSDs fmpy ships, byte-identical
to modelica/ssp-standard v1.0.1), it carries every unit's FMU and values, and two independent
SSP importers — fmpy's ``simulate_ssp`` and libcosim's ``CosimExecution.from_ssp_file`` — run
it to the trajectories of our ``master = "jacobi"`` (≤ 1e-9); the ordered master differs from
them by the one step of delay across feedthrough."""

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

import cosim
from cosim.core.scenario import load_scenario
from cosim.core.ssp import SSD_NAME, NS, SspError, export_scenario
from cosim.recording.reader import read_arrays

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "flexible_joint_pid.toml"
DT, STOP, STEPS = 0.002, 1.0, 500
COMPARED = [("plant", "q"), ("plant", "qm"), ("plant", "q_dot"), ("pid", "u"),
            ("reference", "r")]


def _schema(name: str) -> etree.XMLSchema:
    import fmpy.ssp
    return etree.XMLSchema(file=str(Path(fmpy.ssp.__file__).parent / "schema" / name))


@pytest.fixture(scope="module")
def archive(tmp_path_factory) -> Path:
    return export_scenario(EXAMPLE, tmp_path_factory.mktemp("ssp") / "loop.ssp")


@pytest.fixture(scope="module")
def jacobi(tmp_path_factory) -> dict:
    """Our run of the example, master "jacobi", recorded: {unit: {port: array}}."""
    out = tmp_path_factory.mktemp("jacobi") / "j.mcap"
    result = cosim.run(EXAMPLE, stop_time=STOP, output=out, master="jacobi")
    assert result.status == "completed" and result.steps == STEPS + 1
    return read_arrays(out)


def test_the_ssd_validates_against_the_ssp_1_0_schema(archive):
    root = etree.fromstring(zipfile.ZipFile(archive).read(SSD_NAME))
    ssd = _schema("SystemStructureDescription.xsd")
    assert ssd.validate(root), ssd.error_log
    # the inline parameter sets are lax content there: each against its own schema
    ssv = _schema("SystemStructureParameterValues.xsd")
    sets = root.findall(".//ssv:ParameterSet", NS)
    assert len(sets) == 3
    for s in sets:
        assert ssv.validate(etree.ElementTree(s)), ssv.error_log


def test_the_archive_holds_every_unit_s_fmu_connections_and_values(archive):
    scenario = load_scenario(EXAMPLE)
    system = scenario.build_system()
    zf = zipfile.ZipFile(archive)
    for unit in system.units:
        assert zf.read(f"resources/{unit.name}.fmu") == unit.path.read_bytes()
    root = etree.fromstring(zf.read(SSD_NAME))
    pairs = {(c.get("startElement") + "." + c.get("startConnector"),
              c.get("endElement") + "." + c.get("endConnector"))
             for c in root.findall(".//ssd:Connection", NS)}
    assert pairs == {(c.source, c.target) for c in scenario.connections}
    values = {(p.getparent().getparent().get("name"), p.get("name")):
              float(p[0].get("value")) for p in root.findall(".//ssv:Parameter", NS)}
    given = scenario.units["pid"]["parameters"]
    assert all(values["pid", k] == v for k, v in given.items())
    assert values["pid", "Ts"] == values["reference", "Ts"] == DT  # the sample period
    assert values["plant", "delta1"] == 0.0  # an unconnected input's constant
    experiment = root.find("ssd:DefaultExperiment", NS)
    assert float(experiment.get("stopTime")) == scenario.stop_time
    step = experiment.find(".//osp:FixedStepAlgorithm", NS)
    assert float(step.get("baseStepSize")) == DT


def test_fmpy_simulate_ssp_gives_our_jacobi_trajectories(archive, jacobi):
    """fmpy's rows: after each step, at its start time; so its row i is our row i + 1. It does
    not apply the SSD's parameter bindings itself (it takes a parameter_set): they are passed
    to it as read from the SSD by fmpy's own reader."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import ParameterSet, find_components, read_ssd
    bindings = ParameterSet(name="bindings")
    for component in find_components(read_ssd(str(archive)).system):
        for binding in component.parameterBindings:
            for s in binding.parameterValues:
                for p in s.parameters:
                    p.name = f"{component.name}.{p.name}"
                    bindings.parameters.append(p)
    rows = simulate_ssp(str(archive), stop_time=STOP, step_size=DT, parameter_set=bindings)
    assert len(rows) >= STEPS
    for unit, port in COMPARED:
        np.testing.assert_allclose(rows[f"{unit}.{port}"][:STEPS], jacobi[unit][port][1:],
                                   rtol=0, atol=1e-9, err_msg=f"{unit}.{port}")
    assert np.ptp(jacobi["pid"]["u"]) > 10.0  # the loop does something


def test_libcosim_from_ssp_file_gives_our_jacobi_trajectories(archive, jacobi):
    """libcosim steps in integer ns (t = ns / 1e9): equal to 1e-9, not bit for bit."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    execution = CosimExecution.from_ssp_file(str(archive), step_size=int(round(DT * 1e9)))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    index = {s.name.decode(): s.index for s in execution.slave_infos()}
    vr = {name: {v.name.decode(): v.reference for v in execution.slave_variables(i)}
          for name, i in index.items()}
    rows = []
    for _ in range(STEPS):
        assert execution.step()
        rows.append([observer.last_real_values(index[u], [vr[u][p]])[0] for u, p in COMPARED])
    rows = np.array(rows)
    for i, (unit, port) in enumerate(COMPARED):
        np.testing.assert_allclose(rows[:, i], jacobi[unit][port][1:], rtol=0, atol=1e-9,
                                   err_msg=f"{unit}.{port}")


def test_the_ordered_master_differs_by_the_delay_across_feedthrough(tmp_path, jacobi):
    """Ordered: the PID's output of step k reaches the plant in step k; Jacobi: in step k + 1.
    Same system, so the trajectories part from the first steps on."""
    out = tmp_path / "o.mcap"
    cosim.run(EXAMPLE, stop_time=STOP, output=out)
    ordered = read_arrays(out)
    assert ordered["pid"]["u"][1] != jacobi["pid"]["u"][1]
    assert np.max(np.abs(ordered["plant"]["q"] - jacobi["plant"]["q"])) > 1e-4


def test_units_that_cannot_be_fmus_are_named_in_one_line(tmp_path):
    scenario = tmp_path / "python_unit.toml"
    scenario.write_text('connections = ["clock.time -> pid.setpoint"]\n[run]\nstop_time = 1.0\n'
                        '[units.clock]\ntype = "ending_units:Raises"\nparameters = { at = 5.0 }\n'
                        '[units.pid]\ntype = "pid"\nparameters = { kp = 1.0 }\n')
    with pytest.raises(SspError, match=r"python_unit.toml: units that cannot be FMUs .*: "
                                       r"clock \(Raises\)$"):
        export_scenario(scenario, tmp_path / "x.ssp")
    proc = subprocess.run([sys.executable, "-m", "cosim.cli", "export-ssp", str(scenario),
                           "-o", str(tmp_path / "x.ssp")], capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": f"{ROOT}:{ROOT / 'tests'}"},
                          cwd=tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.count("\n") == 1 and "clock (Raises)" in proc.stderr
    assert not (tmp_path / "x.ssp").exists()
