"""The baselines an LSTM predictor of the [zhang_adsc] position error is compared with, on ADSC
runs (2 ms sampled law, c2 = 61) with other disturbance phases and reference amplitudes.

After the transient the error is a sum of a few sinusoids (reference at 1 rad/s, disturbances at
2 rad/s, their products), which a linear predictor with enough taps extrapolates exactly: the
AR model is the baseline to beat, the last value a floor. Runs shortened to 6 s; measured
(held-out φ = π/3, A = 0.8): last value 7.5e-4 rad, AR 1.2e-6 rad over the whole run, 6.2e-4
and 1.5e-10 after 2 s.
"""

import math

import numpy as np
import pytest

from zhang_adsc_reference import CONDITION_56, Setup, sampled_loop
from zhang_lstm_reference import fit_ar, last_value, predict_ar, rmse, windows

WINDOW, HORIZON, DECIMATE = 50, 10, 5     # 0.5 s of history at 10 ms, 0.1 s ahead


@pytest.fixture(scope="module")
def runs():
    cases = {"train_0": (0.0, 1.0), "train_90": (math.pi / 2, 1.0), "train_180": (math.pi, 1.2),
             "held_out": (math.pi / 3, 0.8)}
    return {k: sampled_loop(CONDITION_56, Setup(disturbance_phase=ph, amplitude=A), t_end=6.0).e
            for k, (ph, A) in cases.items()}


@pytest.mark.parametrize("start_s, ratio", [(0.0, 0.01), (2.0, 1e-5)])
def test_ar_predicts_a_held_out_run_far_better_than_the_last_value(runs, start_s, ratio):
    start = int(round(start_s / (0.002 * DECIMATE)))
    train = [windows(runs[k], WINDOW, HORIZON, DECIMATE, start) for k in runs if k != "held_out"]
    w = fit_ar(np.vstack([X for X, _ in train]), np.concatenate([y for _, y in train]))
    X, y = windows(runs["held_out"], WINDOW, HORIZON, DECIMATE, start)
    last, ar = rmse(last_value(X), y), rmse(predict_ar(w, X), y)
    assert 0.05 * y.std() < last < 0.5 * y.std()     # the last value is a poor predictor at 0.1 s
    assert ar < ratio * last
