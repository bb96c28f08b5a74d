"""``flexcosim gen``: one plant in FMI 2 or 3, every plant in both (``--all``), bad input."""

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from cosim.cli import main
from fmu_src.plants import PLANT_IDS


@pytest.mark.parametrize("version", [2, 3])
def test_gen_one_plant_in_the_requested_fmi_version(tmp_path, capsys, version):
    out = tmp_path / "fj.fmu"
    assert main(["gen", "flexible_joint", "--fmi-version", str(version), "-o", str(out),
                 "--set", "K=35"]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    md = read_model_description(str(out))
    assert md.fmiVersion == f"{version}.0" and validate_fmu(str(out)) == []
    assert {v.name: v.start for v in md.modelVariables}["K"] in ("35.0", 35.0)


def test_gen_all_builds_every_plant_in_both_versions(tmp_path, capsys):
    status = main(["gen", "--all", "-o", str(tmp_path)])
    written = sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*.fmu"))
    assert written == sorted(f"fmi{v}/{p}.fmu" for p in PLANT_IDS for v in (2, 3)), (
        capsys.readouterr().err)
    assert status == 0
    for v in (2, 3):
        md = read_model_description(str(tmp_path / f"fmi{v}" / f"{PLANT_IDS[0]}.fmu"))
        assert md.fmiVersion == f"{v}.0"


@pytest.mark.parametrize("argv, message", [
    (["gen", "-o", "x.fmu"], "give either a PLANT or --all"),
    (["gen", "flexible_joint", "--all", "-o", "x"], "give either a PLANT or --all"),
    (["gen", "--all", "-o", "x", "--set", "K=1"], "--set applies to one plant"),
])
def test_gen_bad_input_is_one_line_and_exit_2(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


@pytest.mark.parametrize("version", [2, 3])
def test_gen_controller_writes_a_valid_fmu_with_the_values_asked_for(tmp_path, capsys, version):
    out = tmp_path / "sat.fmu"
    assert main(["gen-controller", "saturation", "-o", str(out), "--fmi-version", str(version),
                 "--set", 'ports=["tau_p", "tau_s"]', "--set", "lower=-40",
                 "--set", "upper=[40, 10]", "--set", "Ts=0.001"]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    md = read_model_description(str(out))
    assert md.fmiVersion == f"{version}.0" and validate_fmu(str(out)) == []
    starts = {v.name: float(v.start) for v in md.modelVariables if v.start is not None}
    assert (starts["lower.tau_p"], starts["upper.tau_s"], starts["Ts"]) == (-40.0, 10.0, 0.001)
    assert [v.name for v in md.modelVariables if v.causality == "input"] == ["in.tau_p",
                                                                             "in.tau_s"]


@pytest.mark.parametrize("argv, message", [
    (["gen-controller", "pdi", "-o", "x.fmu"], "unknown unit type 'pdi'"),
    (["gen-controller", "pid", "-o", "x.fmu"], "unit type 'pid' needs this parameter"),
    (["gen-controller", "pid", "-o", "x.fmu", "--set", "kp=1", "--set", "u_min=2",
      "--set", "u_max=1"], "u_min must be less than u_max"),
    (["gen-controller", "pid", "-o", "x.fmu", "--set", "kp"], "expected NAME=VALUE"),
])
def test_gen_controller_bad_input_is_one_line_and_exit_2(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
