"""Physical parameter ranges: declared next to each parameter, written to modelDescription.xml
as min/max, enforced by the FMU, and checked before anything is built or run by `flexcosim gen
--set` and by scenarios (fmu_src.parameter_check), with one line naming the key and the range.

The bad values are those of the reliability issue: I = -1, K = -40, J = 0, solver.step = -1,
solver.method = 7, K = nan, K = inf."""

from __future__ import annotations

import math
import re
import sys

import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException

from cosim import cli
from fmi_helpers import FMI_VERSIONS, Instance
from fmu_src.model.ranges import SMALLEST_POSITIVE, ParameterRangeError, Range
from fmu_src.parameter_check import check_parameters
from fmu_src.plants import PLANT_IDS, load_plant

BAD = [("I", -1.0, "I > 0 [kg.m2]"), ("K", -40.0, "K > 0 [N.m/rad]"), ("J", 0.0, "J > 0 [kg.m2]"),
       ("solver.step", -1.0, "solver.step > 0 [s]"),
       ("solver.method", 7.0, "solver.method one of 0 (rk4), 1 (radau_iia)"),
       ("K", math.nan, "K > 0 [N.m/rad]"), ("K", math.inf, "K > 0 [N.m/rad]")]
bad = pytest.mark.parametrize("name, value, expected", BAD,
                              ids=[f"{n}={v}" for n, v, _ in BAD])

#: What physics says of a parameter by its unit: (lowest allowed value, whether it is allowed).
#: Masses and inertias, lengths, stiffnesses, moduli, motor constants: > 0 or >= 0; damping,
#: friction, gravity: >= 0.
NON_NEGATIVE_UNITS = {"kg", "kg.m2", "kg/m", "m", "N.m/rad", "N/m", "Pa", "N.m/A", "Ohm", "H",
                      "N.m.s/rad", "N.s/m", "m/s2", "N.m"}


@pytest.mark.parametrize("plant", PLANT_IDS)
def test_every_physical_parameter_declares_a_lower_bound_physics_requires(plant):
    """Initial states and deviations may take any finite value; every other parameter of a
    plant has a lower bound of 0, open or closed, whatever its unit says it is."""
    for prm in load_plant(plant).parameters:
        if prm.name.endswith("_0"):
            assert prm.range == Range(), prm
            continue
        if prm.unit in NON_NEGATIVE_UNITS or prm.unit == "":
            assert prm.range.lower == 0.0 and prm.range.min >= 0.0, prm


@pytest.mark.parametrize("plant", PLANT_IDS)
@pytest.mark.parametrize("version", FMI_VERSIONS)
def test_model_description_min_max_are_the_declared_ranges(plant_fmus, plant, version):
    """FMI min/max are inclusive: "> 0" is the smallest positive normal double; ">= a" is a."""
    md = read_model_description(str(plant_fmus(plant, version)))
    by_name = {v.name: v for v in md.modelVariables}
    for prm in load_plant(plant).parameters:
        v = by_name[prm.name]
        if prm.positive and prm.lower <= 0.0:
            assert float(v.min) == sys.float_info.min == SMALLEST_POSITIVE, prm
        elif math.isinf(prm.lower):
            assert v.min is None, prm
        else:
            assert float(v.min) == prm.lower, prm
        assert (v.max is None) if math.isinf(prm.upper) else float(v.max) == prm.upper
    assert float(by_name["solver.step"].min) == sys.float_info.min
    assert (float(by_name["solver.method"].min), float(by_name["solver.method"].max)) == (0, 1)
    assert (float(by_name["strict"].min), float(by_name["strict"].max)) == (0, 1)
    assert float(by_name["strict"].start) == 0.0
    assert by_name["strict"].variability == "fixed"


@pytest.mark.parametrize("version", FMI_VERSIONS)
@bad
def test_the_fmu_rejects_each_bad_value_naming_variable_value_and_range(plant_fmus, version,
                                                                         name, value,
                                                                         expected):
    fmu = Instance(plant_fmus("flexible_joint", version))
    with pytest.raises(FMICallException):
        fmu.initialize({name: value})
    text = fmu.messages()
    if math.isfinite(value):
        assert f"{name} = {value:g} is out of range: expected {expected}" in text
    else:
        assert f"{name} = {value:g} is not a finite number" in text
    fmu.free()


@pytest.mark.parametrize("version", FMI_VERSIONS)
def test_the_fmu_accepts_the_closed_bound_and_the_smallest_positive_value(plant_fmus, version):
    fmu = Instance(plant_fmus("flexible_joint", version))
    fmu.initialize({"MgL": 0.0, "solver.method": 1.0})   # >= 0 includes 0; radau_iia
    fmu.step(0.0, 0.002)
    fmu.free()
    fmu = Instance(plant_fmus("flexible_joint", version))
    with pytest.raises(FMICallException):   # 2.2e-308 is in range; 1e-310 (subnormal) is not
        fmu.initialize({"K": 1e-310})
    assert re.search(r"K = 9\.9+\d*e-311 is out of range: expected K > 0", fmu.messages())
    fmu.free()


@pytest.mark.parametrize("version", FMI_VERSIONS)
def test_a_deviation_must_keep_the_true_parameter_in_range(plant_fmus, version):
    """K + delta.K is the plant's stiffness: 40 - 50 < 0 fails at initialization; while
    running, a tunable delta.K that would make it negative is refused and the plant keeps its
    values."""
    fmu = Instance(plant_fmus("flexible_joint", version))
    with pytest.raises(FMICallException):
        fmu.initialize({"delta.K": -50.0})
    assert "K + delta.K = -10 is out of range: expected K > 0 [N.m/rad] (K = 40, delta.K = -50)" \
        in fmu.messages()
    fmu.free()
    fmu = Instance(plant_fmus("flexible_joint", version))
    fmu.initialize({"delta.K": -30.0})                     # K = 10: fine
    fmu.step(0.0, 0.002)
    with pytest.raises(FMICallException):
        fmu.set({"K": 20.0, "delta.K": -25.0})             # K = 20 - 30 first: refused
    assert "K + delta.K = -10 is out of range" in fmu.messages()
    fmu.free()


# --- the check before building or running ----------------------------------------------------

def test_check_parameters_reads_plant_declarations_and_model_descriptions(plant_fmus, tmp_path):
    md = read_model_description(str(plant_fmus("flexible_joint", 2)))
    for source in ("flexible_joint", md):
        for name, value, expected in BAD:
            with pytest.raises(ParameterRangeError) as info:
                check_parameters({name: value}, source)
            assert info.value.key == name and info.value.expected == expected
        check_parameters({"K": 1.0, "MgL": 0.0, "solver.method": 1, "delta.K": -0.5}, source)
        with pytest.raises(ParameterRangeError, match=r"solver.method = 0.5 is out of range"):
            check_parameters({"solver.method": 0.5}, source)   # a code, not just in [0, 1]
        with pytest.raises(ParameterRangeError) as info:
            check_parameters({"delta.K": -50.0}, source)
        assert info.value.key == "delta.K" and "K + delta.K = -10" in str(info.value)


FOREIGN_MODEL_DESCRIPTION = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="spring" guid="{0}" generationTool="other">
  <CoSimulation modelIdentifier="spring"/>
  <UnitDefinitions><Unit name="N/m"><BaseUnit kg="1" s="-2"/></Unit></UnitDefinitions>
  <ModelVariables>
    <ScalarVariable name="k" valueReference="1" causality="parameter" variability="fixed"
                    initial="exact"><Real start="1" min="0" max="10" unit="N/m"/></ScalarVariable>
    <ScalarVariable name="solver.method" valueReference="2" causality="parameter"
                    variability="fixed" initial="exact"><Real start="0" min="0" max="1"/>
    </ScalarVariable>
    <ScalarVariable name="y" valueReference="3" causality="output"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="3"/></Outputs></ModelStructure>
</fmiModelDescription>
"""


def test_an_fmu_of_another_tool_is_checked_against_its_inclusive_min_max(tmp_path):
    path = tmp_path / "modelDescription.xml"
    path.write_text(FOREIGN_MODEL_DESCRIPTION)
    md = read_model_description(str(path))
    check_parameters({"k": 0.0, "solver.method": 0.5}, md)   # min is inclusive; no codes here
    check_parameters({"k": 10.0}, md)
    for value in (-1e-9, 10.5, math.nan):
        with pytest.raises(ParameterRangeError, match=r"expected 0 <= k <= 10 \[N/m\]"):
            check_parameters({"k": value}, md)


def run_cli(capsys, *args) -> tuple[int, str]:
    code = cli.main([str(a) for a in args])
    err = capsys.readouterr().err
    return code, err


@bad
def test_gen_set_rejects_each_bad_value_before_building(capsys, tmp_path, name, value,
                                                        expected):
    target = tmp_path / "fj.fmu"
    code, err = run_cli(capsys, "gen", "flexible_joint", "-o", target, "--set",
                        f"{name}={value}")
    assert code == 2 and not target.exists()
    assert err.count("\n") == 1 and "Traceback" not in err
    if math.isfinite(value):
        assert err.startswith(f"flexcosim: error: --set {name}: ")
        assert f"expected {expected}" in err
    else:   # the command line's own number check comes first
        assert err == f"flexcosim: error: --set '{name}={value}': expected a finite real " \
                      f"number, got {value}\n"


def scenario_file(tmp_path, unit: str, parameter: str) -> str:
    path = tmp_path / "s.toml"
    path.write_text(f"[run]\nstop_time = 0.01\n[units.plant]\n{unit}\n"
                    f"parameters = {{ {parameter} }}\n")
    return path


def toml_value(value: float) -> str:
    return {math.inf: "inf", -math.inf: "-inf"}.get(value, "nan" if math.isnan(value)
                                                      else repr(value))


@bad
def test_a_scenario_rejects_each_bad_plant_parameter_before_running(capsys, tmp_path, name,
                                                                    value, expected):
    path = scenario_file(tmp_path, 'plant = "flexible_joint"', f'"{name}" = {toml_value(value)}')
    code, err = run_cli(capsys, "run", path, "-o", tmp_path / "out.mcap")
    assert code == 2 and not (tmp_path / "out.mcap").exists()
    assert err.count("\n") == 1 and "Traceback" not in err
    assert f"s.toml: units.plant.parameters.{name}: " in err
    # the scenario's own number check comes first for a non-finite value
    assert f"expected {expected}" in err if math.isfinite(value) else "finite" in err


def test_a_scenario_rejects_a_bad_parameter_of_an_fmu_file(capsys, tmp_path, plant_fmus):
    fmu = plant_fmus("variable_stiffness_joint", 3)
    path = scenario_file(tmp_path, f'fmu = "{fmu}"', "C_s = -0.1")
    code, err = run_cli(capsys, "run", path, "-o", tmp_path / "out.mcap")
    assert code == 2
    assert "units.plant.parameters.C_s: C_s = -0.1 is out of range: expected C_s >= 0" in err


@pytest.mark.parametrize("command, flag", [("lie", "--state"), ("linearize", "--state"),
                                           ("linearize", "--input")])
@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_lie_and_linearize_reject_non_finite_states_and_inputs(capsys, command, flag, value):
    name = "u" if flag == "--input" else "q"
    code, err = run_cli(capsys, command, "flexible_joint", flag, f"{name}={value}")
    assert code == 2 and err.count("\n") == 1
    assert err.startswith(f"flexcosim: error: {flag} ") and "finite" in err
