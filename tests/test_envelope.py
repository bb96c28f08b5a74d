"""Robustness envelopes against a closed-form stability boundary.

Controllers: a P controller u = k (1 − x) (k = 100 or 50) on the plant x' = b u (a PID with
kp = 0, ki = b, behind a one-step delay), sampled at h = 2 ms. The loop is
x_{n+1} = x_n + h b u_{n−1}: characteristic polynomial z² − z + k b h, stable (Jury) exactly
when k b h < 1, i.e. b < 5 for k = 100 and b < 10 for k = 50. A stable loop has settled by
2.5 s (|z| ≤ √0.95 per step); an unstable one has grown without bound.
"""

import numpy as np
import pytest

from cosim.analysis.envelope import envelope

EXPERIMENT = """
title = "P control of an integrator over plant-gain deviations"
source = "zhang_adsc"
[scenario]
connections = ["step.r -> ctrl.setpoint", "integ.u -> ctrl.measurement",
               "ctrl.u -> hold.u", "hold.u -> integ.setpoint"]
[scenario.run]
stop_time = 3.0
step = 0.002
[scenario.units.step]
type = "step"
parameters = { initial = 0.0, final = 1.0, time = 0.0 }
[scenario.units.ctrl]
type = "pid"
parameters = { kp = 100.0 }
[scenario.units.hold]
type = "delay"
parameters = { ports = ["u"], steps = 1 }
[scenario.units.integ]
type = "pid"
parameters = { kp = 0.0, ki = 1.0 }

[variants.fast]
[variants.slow]
parameters = { "ctrl.kp" = 50.0 }

[quantities.late_e]
expr = "max_abs(step.r - integ.u, after=2.5)"

[envelope]
quantities = ["late_e"]
success = "late_e < 0.01"
"""
K = {"fast": 100.0, "slow": 50.0}
H = 0.002


def _stable(variant: str, b: float) -> bool:
    return K[variant] * b * H < 1.0


@pytest.fixture
def experiment(tmp_path):
    def write(envelope_keys: str):
        path = tmp_path / "env.toml"
        path.write_text(EXPERIMENT + envelope_keys)
        return path
    return write


def test_scaled_deviations_succeed_exactly_inside_the_stability_region(experiment, tmp_path):
    path = experiment('deviations = { "integ.ki" = 4.0 }\n'
                      'scales = [0.5, 1.0, 1.1, 1.4, 2.0, 3.0, 4.0]\n')
    result = envelope(path, jobs=1)
    runs = result.runs
    assert len(runs) == 14
    np.testing.assert_allclose(runs["integ.ki"], 4.0 * runs["scale"])
    expected = [_stable(v, b) for v, b in zip(runs["variant"], runs["integ.ki"])]
    assert list(runs["success"]) == expected
    assert sum(expected) == 3 + 5  # b = 2, 4, 4.4 for k = 100; b < 10 for k = 50
    unstable = runs[~runs["success"]]
    assert set(unstable["status"]) <= {"diverged", "completed"}
    # b = 16, k = 100: |z| = 1.79 per step overflows within 3 s: the compiled integrator's
    # state update stops being finite (the FMU runtime's error), which is a divergence
    diverged = runs[runs["status"] == "diverged"]
    assert list(zip(diverged["variant"], diverged["integ.ki"])) == [("fast", 16.0)]
    assert "not finite" in diverged["reason"].iloc[0]
    s = result.summary.set_index(["variant", "scale"])
    assert s.loc[("fast", 1.1), "success_fraction"] == 1.0
    assert s.loc[("fast", 1.4), "success_fraction"] == 0.0
    assert s.loc[("slow", 2.0), "success_fraction"] == 1.0
    files = result.write(tmp_path / "out")
    assert [f.name for f in files] == ["envelope.parquet", "summary.md", "envelope.png"]
    assert files[2].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_sampled_deviations_use_the_same_draws_for_every_controller(experiment):
    path = experiment('dist = { "integ.ki" = "uniform(2, 12)" }\nsamples = 8\nseed = 3\n')
    result = envelope(path, jobs=1)
    runs = result.runs
    fast, slow = runs[runs["variant"] == "fast"], runs[runs["variant"] == "slow"]
    np.testing.assert_array_equal(fast["integ.ki"].to_numpy(), slow["integ.ki"].to_numpy())
    np.testing.assert_array_equal(fast["integ.ki"].to_numpy(),
                                  np.random.default_rng(3).uniform(2, 12, 8))
    expected = [_stable(v, b) for v, b in zip(runs["variant"], runs["integ.ki"])]
    assert list(runs["success"]) == expected
    summary = result.summary.set_index("variant")
    assert summary.loc["fast", "success_fraction"] == pytest.approx(np.mean(
        fast["integ.ki"] < 5.0))


def test_cli_envelope(experiment, tmp_path, capsys):
    from cosim.cli import main
    path = experiment('deviations = { "integ.ki" = 4.0 }\nscales = [1.0, 2.0]\n')
    assert main(["envelope", str(path), "--jobs", "1", "-o", str(tmp_path / "e")]) == 0
    assert (tmp_path / "e" / "envelope.png").is_file()
    assert main(["envelope", str(path), "--variant", "nope", "--jobs", "1"]) == 2
    assert "variant 'nope'" in capsys.readouterr().err
