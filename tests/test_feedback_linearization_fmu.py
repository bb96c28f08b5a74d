"""Lie outputs of the plant FMU, the feedback-linearization unit and its closed loop."""

import json
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import cosim
from cosim.core.fmu_unit import FmuUnit
from fmu_src.export.build import build_fmu
from fmu_src.model.lagrange import PlantBuilder
from fmu_src.model.lie import evaluate, lie_terms
from fmu_src.plants import load_plant

ROOT = Path(__file__).resolve().parents[1]
DT = 0.002


def _run_plant(fmu, parameters, n=1500):
    unit = FmuUnit("plant", fmu, parameters)
    unit.reset(0.0, DT)
    rows = []
    for k in range(n):
        unit.advance(k * DT, DT, np.array([3 * np.sin(3 * k * DT), 0.05, -0.05]))
        if k % 100 == 0:
            rows.append(dict(zip(unit.outputs, unit.output(0, None).tolist())))
    unit.close()
    return rows


@pytest.mark.parametrize("parameters", [{}, {"delta.K": 8.0, "MgL": 4.0}])
def test_fmu_lie_outputs_equal_the_symbolic_terms_at_the_fmu_state(flexible_joint_fmu,
                                                                   parameters):
    model = load_plant("flexible_joint")
    nominal = model.with_values({k: v for k, v in parameters.items() if "." not in k})
    terms = lie_terms(model)
    for row in _run_plant(flexible_joint_fmu, parameters):
        x = [row["q"], row["qm"], row["q_dot"], row["qm_dot"]]
        ev = evaluate(model, terms, x, nominal.parameter_values)
        got_xi = [row[f"lie.xi_q_{k}"] for k in range(4)]
        np.testing.assert_allclose(got_xi, ev["xi"], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(row["lie.b_q"], ev["b"][0], rtol=1e-12)
        np.testing.assert_allclose(row["lie.A_q_u"], ev["A"][0, 0], rtol=1e-12)
        np.testing.assert_allclose(row["lie.det_A"], ev["det"], rtol=1e-12)
        # A = K/(I J) by hand, with the nominal K even when the true plant has K + delta.K
        assert row["lie.A_q_u"] == pytest.approx(40.0, rel=1e-15)


def _fl_run(tmp_path, parameters):
    text = (ROOT / "examples" / "flexible_joint_fl.toml").read_text()
    if parameters:
        text = text.replace('plant = "flexible_joint"\n', 'plant = "flexible_joint"\n'
                            f"parameters = {parameters}\n")
    path = tmp_path / "fl.toml"
    path.write_text(text)
    result = cosim.run(path, output=tmp_path / "fl.mcap")
    assert result.status == "completed", result.reason
    return result.read()


def test_feedback_linearization_tracks_sin_t_exact_model(tmp_path):
    frames = _fl_run(tmp_path, None)
    plant, ref = frames["plant"], frames["reference"]
    t = plant.index.to_numpy()
    e = plant["q"].to_numpy() - np.sin(t)        # independent of the controller's own e_q
    np.testing.assert_allclose(ref["r"].to_numpy(), np.sin(t), atol=1e-15)
    assert np.abs(e[t >= 3.0]).max() < 1e-3
    assert abs(e[0] - 0.1) < 1e-12               # x(0) = [0.1, 0, 0, 0]


def test_feedback_linearization_stays_bounded_with_20_percent_stiffness_error(tmp_path):
    frames = _fl_run(tmp_path, '{ "delta.K" = 8.0 }')   # true K = 48, controller's K = 40
    plant = frames["plant"]
    t = plant.index.to_numpy()
    e = plant["q"].to_numpy() - np.sin(t)
    assert np.all(np.isfinite(e))
    first, last = np.abs(e[(t >= 5) & (t < 12.5)]).max(), np.abs(e[t >= 12.5]).max()
    assert first < 0.1 and last < 0.1 and last <= 1.1 * first   # bounded, not growing
    # and the mismatch is real: the error is far larger than with the exact model
    assert last > 1e-2


def test_singular_decoupling_matrix_is_an_fmi_warning_not_nan(tmp_path):
    """y = q, q'' = cos(q) u: A = cos q vanishes at q = pi/2."""
    b = PlantBuilder("cos_input", "test plant with state-dependent input gain")
    q = b.coordinate("q", "rad", "angle")
    u = b.input("u", "N.m", "torque")
    b.T = 0.5 * q.vel**2
    b.Q = ca.vertcat(ca.cos(q.pos) * u)
    b.output("q", q.pos, "rad", "angle")
    fmu = build_fmu(b.derive(), tmp_path / "cos_input.fmu")
    unit = FmuUnit("plant", fmu, {"q_dot_0": 2.0})   # coasting: q passes pi/2 at 0.785 s
    unit.reset(0.0, DT)
    A = []
    for k in range(1000):
        unit.advance(k * DT, DT, np.array([0.0]))
        A.append(unit.output(0, None)[unit.outputs.index("lie.A_q_u")])
    unit.close()
    A = np.array(A)
    assert np.all(np.isfinite(A)) and A.min() < 0 < A.max()  # crossed the singularity
    warnings = unit.advisories
    assert len(warnings) == 1 and "det A (decoupling matrix)" in warnings[0], list(unit.log)
    assert "singular" in warnings[0] and "t = 0.786 s" in warnings[0]  # pi/2 / (2 rad/s)


def flexcosim(*args):
    return subprocess.run([sys.executable, "-m", "cosim.cli", *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT)


def test_cli_lie_json_with_state():
    out = flexcosim("lie", "flexible_joint", "--json", "--state", "q=0.3", "--state",
                    "q_dot=0.2")
    assert out.returncode == 0, out.stderr
    rep = json.loads(out.stdout)
    assert rep["relative_degree"] == [4] and rep["outputs"] == ["q"]
    assert rep["decoupling_matrix"] == [[pytest.approx(40.0)]]
    assert rep["determinant"] == pytest.approx(40.0)
    # b by hand at q = 0.3, q' = 0.2, qm = qm' = 0 with I = J = 1, MgL = 5, K = 40
    q, qd = 0.3, 0.2
    qdd = -5 * np.sin(q) - 40 * q
    b = 5 * np.sin(q) * qd**2 - (5 * np.cos(q) + 40) * qdd + 40 * 40 * q
    assert rep["drift"] == [pytest.approx(b, rel=1e-12)]
    out = flexcosim("lie", "flexible_joint", "--json", "--output", "qm")
    assert json.loads(out.stdout)["relative_degree"] == [2]


def test_cli_linearize_json_poles():
    rep = json.loads(flexcosim("linearize", "flexible_joint", "--json", "--state", "q=0").stdout)
    omegas = sorted(abs(p[1]) for p in rep["poles"])
    ref = np.sqrt(np.sort(-np.roots([1, 85, 200])))  # s^4 + 85 s^2 + 200: w^2 roots
    np.testing.assert_allclose(omegas[::2], ref, rtol=1e-9)
    assert np.array(rep["A"]).shape == (4, 4) and np.array(rep["B"]).shape == (4, 1)


def test_cli_lie_bad_state_is_one_line():
    out = flexcosim("lie", "flexible_joint", "--state", "z=1")
    assert out.returncode == 2 and "has no state 'z'" in out.stderr
    assert "Traceback" not in out.stderr
