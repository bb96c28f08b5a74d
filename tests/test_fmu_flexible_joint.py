"""The flexible_joint FMU against scipy, fmpy's validator, libcosim, and itself."""

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from cosim.core.fmu_unit import FmuUnit
from fmu_src.plants import load_plant
from zoh import fmu_outputs, radau_outputs, relative_errors

DT = 0.002          # s, communication step
HOLD = 50           # input changes every HOLD steps (0.1 s); zero-order hold in between
T_END = 5.0         # s
N = int(round(T_END / DT))
OUTPUTS = ("q", "q_dot", "qm", "qm_dot")


def input_sequence(n_steps):
    """u, delta1, delta2 per step: piecewise constant over HOLD-step blocks."""
    k = np.arange(n_steps) // HOLD
    t_block = k * HOLD * DT
    return np.column_stack([3 * np.sin(2.0 * t_block), 0.1 * np.sin(2 * t_block),
                            0.1 * np.cos(2 * t_block)])


def fmpy_trajectory(fmu_path, inputs, parameters=None):
    """Every output of the FMU at t = 0 and after each step."""
    names = FmuUnit("probe", fmu_path).outputs
    return fmu_outputs(fmu_path, inputs, names, parameters)


def test_validate_fmu_reports_no_problems(flexible_joint_fmu):
    assert validate_fmu(str(flexible_joint_fmu)) == []


def test_fmu_matches_scipy_radau_over_5_s(flexible_joint_fmu):
    inputs = input_sequence(N)
    y_fmu = fmu_outputs(flexible_joint_fmu, inputs, OUTPUTS)
    y_ref = radau_outputs(load_plant("flexible_joint"), inputs, OUTPUTS, HOLD)
    assert y_fmu.shape == y_ref.shape == (N + 1, 4)
    rel = relative_errors(y_fmu, y_ref)
    assert np.all(rel < 1e-6), dict(zip(OUTPUTS, rel))


def test_two_instances_with_different_parameters_stay_independent(flexible_joint_fmu):
    inputs = input_sequence(500)
    alone_a = fmpy_trajectory(flexible_joint_fmu, inputs)
    alone_b = fmpy_trajectory(flexible_joint_fmu, inputs, {"K": 20.0})
    a = FmuUnit("a", flexible_joint_fmu)
    b = FmuUnit("b", flexible_joint_fmu, {"K": 20.0})
    a.reset(0.0, DT)
    b.reset(0.0, DT)
    ya, yb = [a.output(0, None).copy()], [b.output(0, None).copy()]
    for k in range(len(inputs)):   # interleaved in one process
        a.advance(k * DT, DT, inputs[k])
        b.advance(k * DT, DT, inputs[k])
        ya.append(a.output(0, None).copy())
        yb.append(b.output(0, None).copy())
    a.close()
    b.close()
    np.testing.assert_array_equal(np.array(ya), alone_a)
    np.testing.assert_array_equal(np.array(yb), alone_b)
    assert np.abs(alone_a - alone_b).max() > 1e-3  # K really changed the second one


def test_libcosim_gives_the_same_outputs_as_fmpy(flexible_joint_fmu):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
    from fmpy import read_model_description

    md = read_model_description(str(flexible_joint_fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    n = 1000
    inputs = input_sequence(n)
    y_fmpy = fmpy_trajectory(flexible_joint_fmu, inputs)

    ex = CosimExecution.from_step_size(step_size=int(DT * 1e9))
    idx = ex.add_local_slave(CosimLocalSlave(fmu_path=str(flexible_joint_fmu),
                                             instance_name="plant"))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    man = CosimManipulator.create_override()
    ex.add_manipulator(man)
    out_vr = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    assert len(out_vr) == y_fmpy.shape[1]  # every output, the Lie terms included
    in_vr = [vr["u"], vr["delta1"], vr["delta2"]]
    y_cosim = []
    for k in range(n):
        man.slave_real_values(idx, in_vr, list(inputs[k]))
        assert ex.step()
        y_cosim.append(obs.last_real_values(idx, out_vr))
    np.testing.assert_allclose(np.array(y_cosim), y_fmpy[1:], rtol=1e-12, atol=1e-12)


def test_nan_input_is_an_fmi_error_naming_the_input(flexible_joint_fmu):
    from cosim.core.fmu_unit import FmuError
    unit = FmuUnit("plant", flexible_joint_fmu)
    unit.reset(0.0, DT)
    with pytest.raises(FmuError, match=r"u = nan is not a finite number"):
        unit.advance(0.0, DT, np.array([np.nan, 0.0, 0.0]))
    unit.close()


def test_non_physical_parameter_is_rejected_with_its_name(flexible_joint_fmu):
    from cosim.core.fmu_unit import FmuError
    unit = FmuUnit("plant", flexible_joint_fmu, {"I": 0.0})
    with pytest.raises(FmuError, match=r"I = 0 is out of range: expected I > 0 \[kg.m2\]"):
        unit.reset(0.0, DT)
    unit.close()
