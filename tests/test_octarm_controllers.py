"""The [octarm_mfvsc] controllers as built (controllers/actuator_mapping.py, pd.py, pd_flc.py,
mfvsc.py) against the independent references of tests/octarm_reference.py: the actuator
mapping against the hand back-substitution, each law's default values against the rules of
tests/octarm_design.py, and each compiled controller in the co-simulation (plant FMU, RK4 at
0.5 ms, 2 ms communication step) against the 2 ms sampled-data reference (scipy DOP853,
rtol 1e-11) over the step of examples/continuum_mfvsc.toml."""

from pathlib import Path

import numpy as np
import pytest

import cosim
from cosim.core.scenario import parse_scenario, read_toml
from cosim.recording.reader import read_arrays
from octarm_design import (H, START, STEP, controllers, fuzzy_gain_design, pd_gains,
                           pdflc_gamma, reference, switching_gain)
from octarm_model import COORDINATES, ArmModel, plant_values
from octarm_reference import sampled_loop
from test_octarm_dynamics import actuator_forces_by_hand

ROOT = Path(__file__).resolve().parent.parent
BASE = ROOT / "examples" / "continuum_mfvsc.toml"
FORCES = ("F11", "F21", "F12", "F22", "F13", "F23")
rng = np.random.default_rng(11)


def unit_defaults(type_name: str) -> dict:
    from cosim.core.registry import unit_type
    return {p.name: p.default for p in unit_type(type_name).params}


def test_the_actuator_mapping_inverts_the_input_matrix_by_hand():
    from controllers.actuator_mapping import ActuatorMapping
    unit = ActuatorMapping("map")
    unit.reset(0.0, H)
    assert unit.outputs == FORCES
    coords = [p for p in unit.inputs if not p.startswith("Q_")]
    for _ in range(20):
        q = np.r_[rng.uniform(0.15, 0.45, 3), rng.uniform(-2.5, 2.5, 3)]
        Q = rng.normal(size=6) * [10, 10, 10, 1, 1, 1]
        u = [*Q, *(q[COORDINATES.index(c)] for c in coords)]
        np.testing.assert_allclose(unit.output(0.0, u), actuator_forces_by_hand(q, Q, 0.08),
                                   rtol=1e-12, atol=1e-12)


def test_the_default_values_are_the_documented_rules():
    values = plant_values()
    kp, kv = pd_gains(values)
    K = switching_gain(values)
    fz = fuzzy_gain_design(K)
    lam = np.log(9.0) / 0.9
    expected = {
        "pd": {"kp": kp, "kv": kv},
        "mfvsc": {"lam": lam, "ks": lam, "K": K, "phi": 2 * K * H, "s_range": fz["s_range"],
                  "theta_max": fz["theta_max"], "gamma": fz["gamma"][0]},
        "pd_flc": {"kp": kp, "kv": kv, "lam": lam, "gamma": pdflc_gamma(values),
                   "q_centre": START + STEP / 2, "scale": np.abs(STEP)},
    }
    for type_name, rules in expected.items():
        defaults = unit_defaults(type_name)
        for name, value in rules.items():
            np.testing.assert_allclose(defaults[name], value, rtol=1e-9,
                                       err_msg=f"{type_name}.{name}")


def closed_loop(tmp_path, controller: dict, stop_time: float, name: str = "run",
                plant_parameters: dict | None = None):
    """The base scenario with unit ``ctl`` replaced by ``controller`` (and the plant's
    ``plant_parameters``, e.g. deviations); samples (t, q, tau)."""
    data, text = read_toml(BASE)
    data["units"]["ctl"] = controller
    if plant_parameters:
        data["units"]["plant"]["parameters"] = plant_parameters
    data["run"] = {**data["run"], "stop_time": stop_time}
    result = cosim.run(parse_scenario(BASE, data, text), output=tmp_path / f"{name}.mcap")
    assert result.status == "completed", result.reason
    rec = read_arrays(tmp_path / f"{name}.mcap")
    q = np.column_stack([rec["plant"][c] for c in COORDINATES])
    tau = np.column_stack([rec["map"][f] for f in FORCES])
    return rec["plant"]["t"], q, tau


def reference_run(name: str, stop_time: float):
    values = plant_values()
    model = ArmModel(values)
    return sampled_loop(model, controllers(model, values)[name], reference(),
                        np.r_[START, np.zeros(6)], stop_time)


@pytest.mark.parametrize("name, unit", [
    ("pd", {"type": "pd"}),
    ("mfvsc_sat", {"type": "mfvsc", "parameters": {"switching": "sat"}}),
    ("mfvsc_fuzzy", {"type": "mfvsc", "parameters": {"switching": "fuzzy"}}),
])
def test_the_compiled_controller_follows_the_sampled_reference(tmp_path, name, unit):
    """1 s (the hold and 0.5 s of the step): the co-simulation's q against the reference's, to
    the plant FMU's RK4 error; relative to each coordinate's step."""
    t, q, tau = closed_loop(tmp_path, unit, 1.0)
    ref = reference_run(name, 1.0)
    np.testing.assert_allclose(t, ref.t, atol=1e-9)
    err = np.abs(q - ref.q).max(axis=0) / np.abs(STEP)
    assert err.max() < 1e-4, dict(zip(COORDINATES, err))
    scale = np.abs(ref.tau).max(axis=0)
    assert (np.abs(tau - ref.tau).max(axis=0) / scale).max() < 1e-3


def symbolic_law(type_name: str):
    """The unit's DiscreteSystem at its defaults as CasADi Functions, uncompiled: (G, F, x0)
    of (x, u) with the parameters at their start values."""
    import casadi as ca
    from controllers.compiled import definition
    from cosim.core.registry import unit_type
    unit = unit_type(type_name)
    system = definition(unit.factory, unit_defaults(type_name)).system()
    p = [prm.value for prm in system.parameters]
    G = ca.Function("G", [system.x, system.u, system.p, system.t], [system.G])
    F = ca.Function("F", [system.x, system.u, system.p, system.t], [system.F])
    x0 = np.array(ca.Function("x0", [system.p], [system.x0])(p)).ravel()
    return (lambda x, u: np.array(G(x, u, p, 0.0)).ravel(),
            lambda x, u: np.array(F(x, u, p, 0.0)).ravel(), x0, system)


def test_the_pd_flc_law_is_the_references_one_step():
    """pd_flc's G (outputs) and F (update) against tests/octarm_reference.PDFLC at random
    states, weights and references: Q and Θ_{k+1} = Θ_k + h Θ'_k, q''_k by the backward
    difference. (Its compiled C build takes minutes — its Jacobians are large — so the closed
    loop of the compiled unit is exercised by the experiments, not here.)"""
    model = ArmModel(plant_values())
    law = controllers(model)["pd_flc"]
    G, F, x0, system = symbolic_law("pd_flc")
    inputs = [s.name for s in system.inputs]
    states = [s.name for s in system.states]
    assert np.all(x0 == 0.0)
    weights = [i for i, name in enumerate(states) if name.startswith("F")]
    for _ in range(5):
        q = START + STEP * rng.uniform(-0.5, 1.5, 6)
        qd, qd_prev = rng.normal(size=6) * np.abs(STEP) * 3, rng.normal(size=6) * np.abs(STEP)
        ref = (START + STEP, rng.normal(size=6) * np.abs(STEP), rng.normal(size=6) * np.abs(STEP))
        theta = rng.normal(size=162) * 0.5
        signals = {**{c: q[j] for j, c in enumerate(COORDINATES)},
                   **{f"{c}_dot": qd[j] for j, c in enumerate(COORDINATES)},
                   **{f"ref_{c}.{port}": ref[k][j] for j, c in enumerate(COORDINATES)
                      for k, port in enumerate(("r", "r_d1", "r_d2"))}}
        u = np.array([signals[name] for name in inputs])
        x = np.zeros(len(states))
        x[weights] = theta          # states ordered F1_s1[1..9], …, F3_theta3[1..9]
        x[[states.index(f"qd_prev[{j + 1}]") for j in range(6)]] = qd_prev
        x[states.index("started")] = 1.0
        Q, zdot = law.law(0.0, q, qd, ref, theta, (qd - qd_prev) / H)
        outputs = dict(zip((s.name for s in system.outputs), G(x, u)))
        np.testing.assert_allclose([outputs[f"Q_{c}"] for c in COORDINATES], Q, rtol=1e-10,
                                   atol=1e-10)
        np.testing.assert_allclose(F(x, u)[weights], theta + H * zdot, rtol=1e-10, atol=1e-12)


def total_variation_rate(t, tau, after: float) -> float:
    """Σ over the six forces of Σ_k |τ_{k+1} − τ_k| / duration, t ≥ after [N/s]."""
    keep = t >= after - 1e-9
    return float(np.abs(np.diff(tau[keep], axis=0)).sum() / (t[keep][-1] - t[keep][0]))


def test_the_tracking_claims_hold_on_a_shortened_run(tmp_path):
    """experiments/octarm_mfvsc_tracking.toml's rows at 2.5 s: the fuzzy MFVSC's rise time
    (θ1, masses +20 %) within 20 % of the published 0.9 s; its chattering < 1 % of the sign
    law's (t ≥ 1.5 s); the PD oscillates on s1 and s3 (over its own value at 2.5 s) by more
    than 1 percentage point above the MFVSC."""
    from cosim.analysis.metrics import step_response
    from octarm_design import deltas
    uncertain = {f"plant.{k}": v for k, v in deltas().items()}
    runs = {}
    for name, unit in [("fuzzy", {"type": "mfvsc"}),
                       ("sign", {"type": "mfvsc", "parameters": {"switching": "sign"}}),
                       ("pd", {"type": "pd"})]:
        runs[name] = closed_loop(tmp_path, unit, 2.5, name)
    t, q, tau = closed_loop(tmp_path, {"type": "mfvsc"}, 2.5, "fuzzy_uncertain",
                            plant_parameters={k.removeprefix("plant."): v
                                              for k, v in uncertain.items()})
    after = t >= 0.5
    rise = step_response(t[after], q[after, 3], START[3] + STEP[3], START[3])["rise_time"]
    assert rise == pytest.approx(0.9, rel=0.2)
    tv = {name: total_variation_rate(r[0], r[2], 1.5) for name, r in runs.items()}
    assert tv["fuzzy"] < 0.01 * tv["sign"], tv

    def oscillation(run, j):
        t, q, _ = run
        y = q[t >= 0.5, j]
        return 100 * (y.max() - y[-1]) / (y[-1] - START[j])
    for j in (0, 2):
        assert oscillation(runs["pd"], j) > oscillation(runs["fuzzy"], j) + 1
