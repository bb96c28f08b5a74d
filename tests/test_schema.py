"""The declarations of scenario and run keys (cosim.core.schema on cosim.core.params.Param):
what they accept, and that the master's arguments are checked by the same declarations."""

import math

import pytest

from cosim.core import schema
from cosim.core.master import run_system
from cosim.core.params import Param, ParamError, check_all
from cosim.core.system import System
from fmu_src.conventions import DEFAULT_STEP, FMI_VERSIONS, fmi_version_number, fmi_version_text
from sim_units import Clock


@pytest.mark.parametrize("param, text, value", [
    (Param("x", "float"), "1e-3", 1e-3),
    (Param("n", "int", lower=0), "7", 7),
    (Param("b", "bool"), "True", True),
    (Param("s", "str", nonempty=True), "a", "a"),
])
def test_parse_turns_command_line_text_into_the_checked_value(param, text, value):
    assert param.parse(text) == value and type(param.parse(text)) is type(value)


@pytest.mark.parametrize("param, text, message", [
    (Param("x", "float"), "nan", "x: expected a finite real number, got nan"),
    (Param("x", "float"), "abc", "x: expected a finite real number, got 'abc'"),
    (Param("n", "int", lower=0), "-1", "n: expected a whole number >= 0, got -1"),
    (Param("n", "int"), "1.5", "n: expected a whole number, got '1.5'"),
    (Param("b", "bool"), "yes", "b: expected true or false, got 'yes'"),
])
def test_parse_rejects_with_what_was_expected(param, text, message):
    with pytest.raises(ParamError) as err:
        param.parse(text)
    assert str(err.value) == message


def test_nonempty_and_pattern():
    name = Param("name", "str", pattern=schema.IDENTIFIER)
    assert name.check("_a1") == "_a1"
    for bad in ("1a", "a-b", "", "a.b"):
        with pytest.raises(ParamError, match=r"expected a string matching "):
            name.check(bad)
    record = schema.RECORD
    assert record.check(["plant", "pid.u"]) == ("plant", "pid.u") and record.check(None) is None
    with pytest.raises(ParamError, match="record: expected a non-empty list of strings"):
        record.check([])
    with pytest.raises(ParamError, match=r"record\[1\]: expected a string"):
        record.check(["plant", ""])


def test_check_all_names_unknown_and_missing_keys_with_the_noun():
    with pytest.raises(ParamError, match=r"unknown key 'stp' for \[run\]; expected one of "):
        check_all(schema.RUN_KEYS, {"stop_time": 1.0, "stp": 1}, "[run]", noun="key")
    with pytest.raises(ParamError, match=r"stop_time: missing; \[run\] needs this key"):
        check_all(schema.RUN_KEYS, {}, "[run]", noun="key")
    got = check_all(schema.RUN_KEYS, {"stop_time": 2}, "[run]", noun="key")
    assert got == {"stop_time": 2.0, "step": DEFAULT_STEP, "output": None, "seed": None,
                   "record": None, "scene_rate": 50.0, "master": "ordered", "loop": "auto"}


@pytest.mark.parametrize("stop_time, step, steps", [(1.0, 0.002, 500), (0.0, 0.002, 0),
                                                     (0.3, 0.1, 3), (1e6, 1e-3, 10**9)])
def test_step_count(stop_time, step, steps):
    assert schema.step_count(stop_time, step) == steps


@pytest.mark.parametrize("stop_time, step, message", [
    (0.0031, 0.002, "stop_time: 0.0031 s is not a whole number of steps of 0.002 s"),
    (-1.0, 0.002, "stop_time: expected a real number >= 0 [s], got -1.0"),
    (1.0, 0.0, "step: expected a real number > 0 [s], got 0.0"),
    (1e300, 1e-300, "stop_time: 1e+300 s is not a whole number of steps of 1e-300 s"),
    (math.inf, 0.002, "stop_time: expected a real number >= 0 [s], got inf"),
])
def test_step_count_rejects_naming_the_argument(stop_time, step, message):
    with pytest.raises(ParamError) as err:
        schema.step_count(stop_time, step)
    assert str(err.value) == message


@pytest.mark.parametrize("kwargs, message", [
    ({"step": -1.0}, "step: expected a real number > 0 [s], got -1.0"),
    ({"stop_time": math.nan}, "stop_time: expected a real number >= 0 [s], got nan"),
    ({"realtime": 0.0}, "realtime: expected a real number > 0, got 0.0"),
])
def test_master_checks_its_arguments_by_the_declarations(kwargs, message):
    system = System([Clock("c")], [])
    args = {"stop_time": 1.0, "output": None, "step": DEFAULT_STEP, **kwargs}
    with pytest.raises(ParamError) as err:
        run_system(system, **args)
    assert str(err.value) == message


def test_fmi_versions_have_one_spelling():
    assert FMI_VERSIONS == ("2.0", "3.0") and schema.FMI_VERSION.choices == FMI_VERSIONS
    for given in (2, "2", "2.0"):
        assert fmi_version_number(given) == 2 and fmi_version_text(given) == "2.0"
    for bad in (4, "3.1", True, None):
        with pytest.raises(ValueError, match=r"fmi_version must be one of \['2.0', '3.0'\]"):
            fmi_version_number(bad)
