"""modelDescription.xml against fmpy's reader and the FMI XML schemas, the FMI rules for
causality, variability, initial and start, the SI unit definitions, and the model structure
of the flexible joint derived by hand."""

import datetime
import re
import xml.etree.ElementTree as ET

import casadi as ca
import pytest
from fmpy import read_model_description

from fmu_src.export.build import SOURCE_FILES, exported_model
from fmu_src.export.model_description import model_description_xml
from fmu_src.model.lagrange import PlantBuilder
from fmu_src.model.si_units import BASE_UNITS
from fmu_src.plants import load_plant

GENERATED = datetime.datetime(2025, 1, 1, tzinfo=datetime.timezone.utc)

# FMI 2.0.4 sec. 2.2.7 / FMI 3.0 sec. 2.4.7.4: for each (causality, variability) used here,
# the allowed values of `initial` (None: the attribute is not allowed) and whether a start
# value is required (True) or forbidden (False).
FMI_RULES = {
    ("independent", "continuous"): ({None}, False),
    ("parameter", "fixed"): ({"exact"}, True),
    ("parameter", "tunable"): ({"exact"}, True),
    ("input", "continuous"): ({None}, True),
    ("output", "continuous"): ({"calculated"}, False),  # calculated: no start
    ("local", "continuous"): ({"calculated"}, False),
}

# SI definitions, by hand: exponents of (kg, m, s, A, rad)
DERIVED = {"N": {"kg": 1, "m": 1, "s": -2}, "V": {"kg": 1, "m": 2, "s": -3, "A": -1},
           "Ohm": {"kg": 1, "m": 2, "s": -3, "A": -2}, "H": {"kg": 1, "m": 2, "s": -2, "A": -2},
           "Pa": {"kg": 1, "m": -1, "s": -2}}


def si_exponents(unit: str) -> dict[str, int]:
    """Exponents of ``unit`` written as FMI examples write it ("N.m.s/rad", "kg.m2")."""
    exps: dict[str, int] = {}
    numerator, _, denominator = unit.partition("/")
    for sign, part in ((1, numerator), (-1, denominator)):
        for factor in filter(None, part.split(".")):
            symbol, power = re.fullmatch(r"([A-Za-z]+|1)(\d*)", factor).groups()
            for base, e in DERIVED.get(symbol, {} if symbol == "1" else {symbol: 1}).items():
                exps[base] = exps.get(base, 0) + sign * e * int(power or 1)
    return {k: v for k, v in exps.items() if v}


@pytest.fixture(scope="module")
def model():
    return exported_model(load_plant("flexible_joint"))


@pytest.fixture(scope="module", params=[2, 3], ids=["fmi2", "fmi3"])
def described(request, model, tmp_path_factory):
    """(the XML read back by fmpy, validated against its FMI schema and model-structure rules;
    each variable's `initial` attribute as written, since fmpy fills in defaults)."""
    path = tmp_path_factory.mktemp(f"md{request.param}") / "modelDescription.xml"
    path.write_text(model_description_xml(model, "{0-1-2}", SOURCE_FILES, GENERATED,
                                          request.param))
    md = read_model_description(str(path), validate=True, validate_model_structure=True)
    tag = "ScalarVariable" if request.param == 2 else "Float64"
    initial = {e.get("name"): e.get("initial")
               for e in ET.parse(path).getroot().find("ModelVariables").iter(tag)}
    return md, initial


@pytest.fixture(scope="module")
def md(described):
    return described[0]


def test_header_and_interfaces(md, model):
    assert md.modelName == "flexible_joint" and md.guid == "{0-1-2}"
    assert md.description == model.description and md.generationTool == "flexcosim"
    assert md.generationDateAndTime == "2025-01-01T00:00:00Z"
    assert md.coSimulation.modelIdentifier == md.modelExchange.modelIdentifier == "flexible_joint"
    assert md.defaultExperiment.stepSize == "0.002"


def test_every_variable_follows_the_fmi_rules(described, model):
    md, initial = described
    names = [v.name for v in md.modelVariables]
    assert names[0] == "time" and names[-1] == "der(state.qm_dot)" and len(names) == 39
    assert [v.valueReference for v in md.modelVariables] == list(range(len(names)))
    for v in md.modelVariables:
        initials, needs_start = FMI_RULES[(v.causality, v.variability)]
        assert initial[v.name] in initials, (v.name, initial[v.name])
        assert (v.start is not None) == needs_start, (v.name, v.start)
    by_name = {v.name: v for v in md.modelVariables}
    params = {p.name: p for p in model.parameters}
    for name in ("I", "K", "MgL", "delta.K"):
        assert float(by_name[name].start) == params[name].value
        assert by_name[name].variability == "tunable"
    assert by_name["q_0"].variability == "fixed" and float(by_name["q_0"].start) == 0.1
    # "> 0" is the smallest positive normal double (FMI min is inclusive); lower = 0 is 0
    assert by_name["K"].min == "2.2250738585072014e-308" and by_name["MgL"].min == "0.0"
    assert (by_name["solver.method"].min, by_name["solver.method"].max) == ("0.0", "1.0")
    # each state derivative names its state
    for s in ("q", "qm", "q_dot", "qm_dot"):
        assert by_name[f"der(state.{s})"].derivative is by_name[f"state.{s}"]


def test_units_are_defined_with_their_si_exponents(md):
    units = {u.name: u.baseUnit for u in md.unitDefinitions}
    used = {v.unit for v in md.modelVariables if v.unit}
    assert used == set(units) == {"s", "kg.m2", "N.m", "N.m/rad", "rad", "rad/s", "rad/s2"}
    for name, base in units.items():
        got = {k: getattr(base, k) for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad")}
        assert {k: v for k, v in got.items() if v} == si_exponents(name), name
    by_name = {v.name: v for v in md.modelVariables}
    assert by_name["der(state.q_dot)"].unit == "rad/s2"  # d/dt of rad/s
    assert by_name["lie.b_q"].unit is None  # the Lie terms' units are in their descriptions
    assert "[rad/s^4]" in by_name["lie.b_q"].description


def test_si_unit_table_against_the_si_definitions():
    for unit, exps in BASE_UNITS.items():
        assert exps == si_exponents(unit), unit


def test_model_structure_is_the_sparsity_of_eq_2(md):
    """[zhang_adsc] eq. (2): q'' depends on q, qm and Δ1, qm'' on q, qm, u and Δ2."""
    deps = {d.variable.name: {k.name for k in d.dependencies} for d in md.derivatives}
    assert deps == {"der(state.q)": {"state.q_dot"}, "der(state.qm)": {"state.qm_dot"},
                    "der(state.q_dot)": {"state.q", "state.qm", "delta1"},
                    "der(state.qm_dot)": {"state.q", "state.qm", "u", "delta2"}}
    out = {o.variable.name: {k.name for k in o.dependencies} for o in md.outputs}
    assert out["q"] == {"state.q"} and out["qm_dot"] == {"state.qm_dot"}
    assert out["lie.A_q_u"] == set()  # K / (I J): no state
    assert out["lie.xi_q_3"] == {"state.q", "state.q_dot", "state.qm_dot"}
    assert {u.variable.name for u in md.initialUnknowns} >= {"q", "state.q", "der(state.q)"}


def test_a_unit_without_si_definition_is_named(tmp_path):
    b = PlantBuilder("furlongs", "a cart measured in furlongs")
    x = b.coordinate("x", "m", "position")
    b.parameter("m", 1.0, "kg", "mass", positive=True)
    b.T, b.V, b.Q = 0.5 * x.vel**2, 0, ca.SX(0)
    b.output("x_f", x.pos / 201.168, "furlong", "position in furlongs")
    with pytest.raises(ValueError, match=r"plant 'furlongs', variable 'x_f': unit 'furlong' is "
                                         r"not defined"):
        model_description_xml(b.derive(), "{t}", SOURCE_FILES, GENERATED, 2)
