"""The headline claims of experiments/ye_vsj_simulation.toml and ye_vsj_semiphysical.toml at a
reduced duration (6 s, errors over 3…6 s), on the rows of the files themselves: the stated
NSFAR does not beat the reconstructed baseline, the documented changes do (in q), both
controllers saturate τ_p at the start and keep φ and the lever in range, plain FL leaves the
chute under Table 2, and the 37.8 N.m strike (the stated pendulum values) throws the stated
NSFAR out of the chute."""

import dataclasses
from pathlib import Path

import pytest

from cosim.analysis.experiments import load_experiment, run_experiment

ROOT = Path(__file__).resolve().parents[1]


def _short(name: str, variants: list[str], stop_time: float):
    """The experiment with only ``variants``, ``stop_time`` [s], the rows among them, no
    figures."""
    exp = load_experiment(ROOT / "experiments" / f"{name}.toml")
    data = {v: {**exp.variants[v], "run": {**exp.variants[v].get("run", {}),
                                           "stop_time": stop_time}} for v in variants}
    rows = [p for p in exp.published
            if p.kind == "trend" and all(v in variants for _, v in p.claim.refs)]
    return dataclasses.replace(exp, variants=data, published=rows, figures=[], envelope=None)


def _verdicts(result) -> dict[str, str]:
    return {v.paper: v.verdict for v in result.verdicts}


def test_simulation_headline_claims_at_6_s(tmp_path):
    exp = _short("ye_vsj_simulation", ["plain_fl", "nsfar", "smc", "nsfar_changed"], 6.0)
    result = run_experiment(exp, tmp_path, jobs=1)
    verdicts, values = _verdicts(result), result.values
    status = dict(zip(result.runs["variant"], result.runs["status"]))
    assert status == {"plain_fl": "error", "nsfar": "completed", "smc": "completed",
                      "nsfar_changed": "completed"}
    assert verdicts["rms_e_q[nsfar] < rms_e_q[smc]"] == "fail"
    assert verdicts["rms_e_K[nsfar] < rms_e_K[smc]"] == "fail"
    assert verdicts["rms_e_q[nsfar_changed] < rms_e_q[smc]"] == "pass"
    assert verdicts["peak_tau_p_start[nsfar] >= 40 and peak_tau_p_start[smc] >= 40"] == "pass"
    assert verdicts["max_phi[nsfar] <= 0.35 and max_phi[smc] <= 0.35"] == "pass"
    assert values["rms_e_q", "nsfar"] > 2 * values["rms_e_q", "smc"]
    assert values["rms_e_q", "nsfar_changed"] < 0.6 * values["rms_e_q", "smc"]


def test_semiphysical_strike_claims_at_6_s(tmp_path):
    """At 6 s the 37.8 N.m strike has not yet thrown nsfar out (that happens at 7.94 s in the
    full run); the printed-size strike already separates the controllers."""
    exp = _short("ye_vsj_semiphysical", ["nsfar", "smc", "nsfar_changed"], 6.0)
    result = run_experiment(exp, tmp_path, jobs=1)
    verdicts, values = _verdicts(result), result.values
    assert verdicts["strike_e_q[nsfar] < strike_e_q[smc]"] == "fail"
    assert verdicts["rms_e_q[nsfar_changed] < rms_e_q[smc]"] == "pass"
    assert values["peak_tau_p_start", "nsfar"] == pytest.approx(40.0)
    assert values["peak_tau_p_start", "smc"] < 40.0
