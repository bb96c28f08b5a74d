"""experiments/zhang_adsc_tracking.toml at a reduced duration (6 s instead of 20 s, the
boundedness windows at 3 s instead of 10 s): the headline verdicts of docs/results/zhang_adsc.md
— the ADSC tracks better than the NN-ABSC (Fig. 6), with a lower peak |u| after 2 s (Fig. 7);
halving the ADSC's internal RK4 step changes RMS and max |e| after 2 s by < 1 %; at 2 ms S4 does
not fall below 0.1 and the 1/a2 estimate does not approach 1 (Fig. 8, 9 fail) — and the tracking
numbers against the independent reference's sampled loops."""

from pathlib import Path

import numpy as np
import pytest

from cosim.analysis.experiments import load_experiment, run_experiment
import zhang_absc_reference as absc_ref
import zhang_adsc_reference as adsc_ref

ROOT = Path(__file__).resolve().parents[1]
STOP = 6.0


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    text = (ROOT / "experiments" / "zhang_adsc_tracking.toml").read_text()
    text = text.replace('scenario = "../examples/', f'scenario = "{ROOT}/examples/')
    text = text.replace("before=10", "before=3").replace("after=10", "after=3")
    text = text.replace('source = "zhang_adsc"\n',
                        f'source = "zhang_adsc"\nrun = {{ stop_time = {STOP} }}\n', 1)
    folder = tmp_path_factory.mktemp("zhang")
    (folder / "short.toml").write_text(text)
    return run_experiment(load_experiment(folder / "short.toml"), folder / "out", jobs=1)


def _verdict(result, where, variants):
    rows = [v for v in result.verdicts if v.kind == "trend" and v.cited.startswith(
        f"[zhang_adsc] {where}") and all(f"[{name}]" in v.ours for name in variants)]
    assert rows, (where, variants)
    return rows[0].verdict


def test_headline_verdicts(result):
    assert _verdict(result, "Fig. 6", ["adsc", "nn_absc"]) == "pass"
    assert _verdict(result, "Fig. 6", ["adsc_stated", "nn_absc"]) == "pass"
    assert _verdict(result, "Fig. 7", ["adsc", "nn_absc"]) == "pass"
    assert _verdict(result, "eq. (14)", ["adsc_half_step", "adsc"]) == "pass"
    assert _verdict(result, "Fig. 8", ["adsc"]) == "fail"
    assert _verdict(result, "Fig. 9", ["adsc"]) == "fail"
    values = result.values
    assert values[("s4_late", "adsc")] > 0.1 > values[("s3_late", "adsc")]
    assert values[("inv_a2_end", "adsc")] > 10


def test_tracking_numbers_agree_with_the_reference_sampled_loops(result):
    """RMS and max |e| over 2 s ≤ t ≤ 6 s against the references with the plant FMU's
    discretization (RK4 at 1 ms, disturbances held): within 1e-4 relative."""
    for variant, run in (
            ("adsc", adsc_ref.sampled_loop(adsc_ref.CONDITION_56, t_end=STOP, plant_substeps=2,
                                           hold_disturbances=True)),
            ("adsc_stated", adsc_ref.sampled_loop(adsc_ref.STATED, t_end=STOP, plant_substeps=2,
                                                  hold_disturbances=True)),
            ("nn_absc", absc_ref.sampled_loop(t_end=STOP, plant_substeps=2,
                                              hold_disturbances=True))):
        m = run.after(2.0)
        assert result.values[("rms_e", variant)] == pytest.approx(
            float(np.sqrt(np.mean(run.e[m] ** 2))), rel=1e-4), variant
        assert result.values[("max_e", variant)] == pytest.approx(
            float(np.abs(run.e[m]).max()), rel=1e-4), variant
