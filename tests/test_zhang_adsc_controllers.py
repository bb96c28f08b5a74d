"""The compiled [zhang_adsc] controllers (controllers/adsc_rbfnn.py, controllers/nn_absc.py)
against the independent references (tests/zhang_adsc_reference.py, zhang_absc_reference.py):
the in-process units sample for sample against the references' discrete laws, and the
co-simulation (plant FMU, reference and disturbance units) against the references' sampled loops
with the FMU's 1 ms RK4 and held disturbances. Runs shortened to ≤ 3 s. (The unit with its
internal step halved is compiled and checked in tests/test_zhang_adsc_experiment.py.)"""

import numpy as np
import pytest

import cosim
from cosim.core.scenario import parse_scenario
from controllers.adsc_rbfnn import AdscRbfnn
from controllers.nn_absc import NnAbsc
import zhang_absc_reference as absc_ref
import zhang_adsc_reference as adsc_ref

TS = 0.002
SETUP = adsc_ref.Setup()


def _drive(unit, law_step, z0, n, reference):
    """Run ``unit`` and the reference law side by side on the reference plant (RK4, 0.125 ms),
    both fed the same measured x; returns the unit's outputs and the reference's (u, z) per
    sample."""
    unit.reset(0.0, TS)
    x, z = list(SETUP.x0), np.array(z0, dtype=float)
    ours, theirs = [], []
    for k in range(n):
        t = k * TS
        inputs = [*x, *reference(t)]
        ours.append(list(unit.output(t, inputs)))
        u, z_next = law_step(x, z, t)
        theirs.append((u, z.copy()))
        unit.advance(t, TS, inputs)
        x, z = adsc_ref.plant_step(SETUP, x, u, t, TS), z_next
    return np.array(ours), theirs


@pytest.mark.parametrize("params, substeps", [
    (adsc_ref.STATED, 1), (adsc_ref.CONDITION_56, 1), (adsc_ref.TRUE_INV_A0, 1)])
def test_adsc_unit_equals_the_reference_sampled_law(params, substeps):
    """0.4 s through the transient (|u| up to ~1e4 N.m): u, S1…S4, the 1/a estimates and the
    weight norms of the compiled unit equal the numpy law's within 1e-9 relative; the first
    sample starts the filters at x̄2, x̄3, x̄4 (the reference's initial_state)."""
    unit = AdscRbfnn("adsc", c1=params.c[0], c2=params.c[1], c3=params.c[2], c4=params.c[3],
                     inv_a1_0=params.inv_a0[0], inv_a2_0=params.inv_a0[1], substeps=substeps)
    law = adsc_ref.make_law(params)

    def step(x, z, t):
        return adsc_ref.controller_step(law, x, z, *SETUP.reference(t), TS, substeps)

    ours, theirs = _drive(unit, step, adsc_ref.initial_state(params, SETUP), 200,
                          SETUP.reference)
    out = {name: ours[:, i] for i, name in enumerate(unit.outputs)}
    u = np.array([a for a, _ in theirs])
    z = np.array([b for _, b in theirs])
    scale = np.abs(u).max()
    assert scale > 1e3                                   # the transient is in the window
    np.testing.assert_allclose(out["u"], u, rtol=1e-9, atol=1e-9 * scale)
    np.testing.assert_allclose(out["inv_a1_hat"], z[:, 10], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(out["inv_a2_hat"], z[:, 18], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(out["theta2_norm"], np.linalg.norm(z[:, 11:18], axis=1),
                               rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose([out["x2d"][0], out["x3d"][0], out["x4d"][0]], z[0, :3],
                               rtol=1e-12, atol=1e-12)
    S0 = law(SETUP.x0, z[0], *SETUP.reference(0.0)).S
    np.testing.assert_allclose([out[f"S{i}"][0] for i in range(1, 5)], S0, atol=1e-12)


def test_nn_absc_unit_equals_the_reference_sampled_law():
    """1 s: u, e4, φ̂3 and ‖Ŵ‖ of the compiled unit (CasADi derivatives of α1…α3) equal the
    sympy-derived numpy law's within 1e-9 relative."""
    p = absc_ref.Absc()
    law = absc_ref.make_law(p)

    def reference(t):
        return absc_ref.reference_derivatives(SETUP, t)

    def step(x, z, t):
        r = reference(t)
        k1 = np.array(law(x, z, r)[1])
        k2 = np.array(law(x, z + TS / 2 * k1, r)[1])
        k3 = np.array(law(x, z + TS / 2 * k2, r)[1])
        k4 = np.array(law(x, z + TS * k3, r)[1])
        return law(x, z, r)[0], z + TS / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    unit = NnAbsc("absc")
    ours, theirs = _drive(unit, step, absc_ref.initial_state(p), 500, reference)
    out = {name: ours[:, i] for i, name in enumerate(unit.outputs)}
    u = np.array([a for a, _ in theirs])
    z = np.array([b for _, b in theirs])
    np.testing.assert_allclose(out["u"], u, rtol=1e-9, atol=1e-9 * np.abs(u).max())
    np.testing.assert_allclose(out["phi3_hat"], z[:, 5], rtol=1e-9)
    np.testing.assert_allclose(out["w_norm"], np.linalg.norm(z[:, :5], axis=1), rtol=1e-9,
                               atol=1e-12)


SCENARIO = {
    "run": {"stop_time": 3.0, "step": TS},
    "units": {
        "plant": {"plant": "flexible_joint"},
        "reference": {"type": "sine", "parameters": {"amplitude": 1.0, "omega": 1.0}},
        "d1": {"type": "sine_disturbance", "parameters": {"amplitude": 0.1, "omega": 2.0}},
        "d2": {"type": "sine_disturbance", "parameters": {"amplitude": 0.1, "omega": 2.0,
                                                         "phase": np.pi / 2}},
    },
    "connections": ["d1.d -> plant.delta1", "d2.d -> plant.delta2"],
}
PLANT_PORTS = ("q", "q_dot", "qm", "qm_dot")


def _cosim(tmp_path, unit: dict, references: tuple[str, ...]):
    scenario = {**SCENARIO, "units": {**SCENARIO["units"], "ctrl": unit},
                "connections": SCENARIO["connections"]
                + [f"plant.{p} -> ctrl.{p}" for p in PLANT_PORTS]
                + [f"reference.{r} -> ctrl.{r}" for r in references] + ["ctrl.u -> plant.u"]}
    cosim.run(parse_scenario(tmp_path / "scenario.toml", scenario), output=tmp_path / "run.mcap")
    frames = cosim.read(tmp_path / "run.mcap")
    return frames["plant"], frames["ctrl"]


def test_adsc_closed_loop_cosimulation_equals_the_reference_sampled_loop(tmp_path):
    """c2 = 61, 3 s in the co-simulation (plant FMU: RK4 at 1 ms, disturbance units held over the
    step) against the reference's sampled loop with the same plant discretization: the link
    angle within 1e-6 rad, the 1/a2 estimate (which the transient drives to ~50) within 1e-4
    relative, and the RMS of e after 2 s within 1e-4 relative."""
    plant, ctrl = _cosim(tmp_path, {"type": "adsc_rbfnn", "parameters": {"c2": 61.0}},
                         ("r", "r_d1"))
    ref = adsc_ref.sampled_loop(adsc_ref.CONDITION_56, t_end=3.0, plant_substeps=2,
                                hold_disturbances=True)
    q = plant["q"].to_numpy()
    n = min(len(q), len(ref.t))
    assert n >= 1500
    np.testing.assert_allclose(q[:n], ref.x[:n, 0], atol=1e-6)
    inv_a2 = ctrl["inv_a2_hat"].to_numpy()
    assert inv_a2[n - 1] == pytest.approx(ref.z[n - 1, 18], rel=1e-4)
    m = ref.after(2.0)[:n]
    e_ours = (q[:n] - ref.x1d[:n])[m]
    assert np.sqrt(np.mean(e_ours ** 2)) == pytest.approx(
        np.sqrt(np.mean(ref.e[:n][m] ** 2)), rel=1e-4)


def test_nn_absc_closed_loop_cosimulation_equals_the_reference_sampled_loop(tmp_path):
    """3 s as above for the NN-ABSC: q within 1e-6 rad, φ̂3 within 1e-6 relative."""
    plant, ctrl = _cosim(tmp_path, {"type": "nn_absc"}, ("r", "r_d1", "r_d2", "r_d3", "r_d4"))
    ref = absc_ref.sampled_loop(t_end=3.0, plant_substeps=2, hold_disturbances=True)
    q = plant["q"].to_numpy()
    n = min(len(q), len(ref.t))
    np.testing.assert_allclose(q[:n], ref.x[:n, 0], atol=1e-6)
    assert ctrl["phi3_hat"].to_numpy()[n - 1] == pytest.approx(ref.z[n - 1, 5], rel=1e-6)


def test_adsc_defaults_are_table_1_and_bad_sizes_are_one_clear_error():
    with pytest.raises(ValueError, match="gamma1 needs 8 entries"):
        AdscRbfnn("adsc", gamma1=[3.0] * 7)
    with pytest.raises(ValueError, match="centres2_x1 and centres2_x3"):
        AdscRbfnn("adsc", centres2_x3=[0.0, 1.0])
    values = AdscRbfnn("adsc").values
    stated = adsc_ref.STATED
    assert [values[c] for c in ("c1", "c2", "c3", "c4")] == list(stated.c)
    assert list(values["gamma1"]) == list(stated.gamma1)
    assert list(values["gamma2"]) == list(stated.gamma2)
    assert list(zip(values["centres2_x1"], values["centres2_x3"])) == list(stated.centres2)
    assert (values["eta1"], values["eta2"]) == stated.eta
