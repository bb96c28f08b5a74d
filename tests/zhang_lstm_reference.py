"""Reference predictors of the [zhang_adsc] position error (Fig. 12) that an LSTM must be judged
against: the last value and a linear autoregressive model, on the windows the LSTM sees.

A sample k of a 2 ms series e is decimated by ``decimate``; the predictor sees the last ``window``
decimated values up to k and predicts the value ``horizon`` decimated steps later.
"""

from __future__ import annotations

import numpy as np


def windows(e: np.ndarray, window: int, horizon: int, decimate: int, start: int = 0):
    """(X (n, window), y (n,)) from the 2 ms series e; the first window ends at decimated index
    max(window − 1, start)."""
    d = np.asarray(e)[::decimate]
    ends = np.arange(max(window - 1, start), len(d) - horizon)
    X = np.stack([d[k - window + 1:k + 1] for k in ends])
    return X, d[ends + horizon]


def last_value(X: np.ndarray) -> np.ndarray:
    return X[:, -1]


def fit_ar(X: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Least-squares weights (window + 1,) of y ≈ X w + b."""
    return np.linalg.lstsq(np.column_stack([X, np.ones(len(X))]), y, rcond=None)[0]


def predict_ar(w: np.ndarray, X: np.ndarray) -> np.ndarray:
    return X @ w[:-1] + w[-1]


def rmse(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((np.asarray(a) - np.asarray(b)) ** 2)))
