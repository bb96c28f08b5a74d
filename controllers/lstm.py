"""[zhang_adsc] eq. (5)–(10), Fig. 12: an LSTM that predicts the position error e = q − x1d
[rad] ``horizon`` decimated samples ahead, trained offline on recorded runs (MCAP), and the
Python unit ``lstm_predictor`` that predicts online from a saved model. docs/controllers/lstm.md.

Data: from each recording, through cosim.recording.reader, e = q − r and ė = q_dot − r_d1 at
the recording step (2 ms), decimated by ``decimate``. Features per decimated sample: e / σ_e,
ė / σ_ė (σ: standard deviations over the training runs). A window is the last ``window``
feature rows up to sample k; the target is the increment (e(k + H) − e(k)) / σ_Δ. Network: one
``torch.nn.LSTM`` layer (exactly eq. (5)–(10); gate order i, f, g, o) and a linear head on its
last hidden state. Everything in float32 on the CPU; training is seeded and deterministic.

torch is the optional extra ``[ml]``: it is imported only by the functions that train, load or
evaluate a network, so this module (and the registry's listing of the unit) needs no torch.
"""

from __future__ import annotations

import math
import pickle
import time
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from cosim.core.params import Param
from cosim.core.registry import register
from cosim.core.unit import Unit

FEATURES = 2  # e, ė
INSTALL_HINT = "pip install '.[ml]'"


class LstmInputError(ValueError):
    """Bad training input or model file: one line naming the file or setting."""


def require_torch(what: str):
    """The torch module, or LstmInputError naming ``what`` and the extra to install."""
    try:
        import torch
    except ImportError:
        raise LstmInputError(f"{what} needs torch, the optional extra [ml]: "
                             f"{INSTALL_HINT}") from None
    return torch


@dataclass(frozen=True)
class Settings:
    """Window W and horizon H [decimated samples], decimation [recording steps], hidden size,
    training epochs, minibatch size, Adam learning rate and the seed."""

    window: int = 50
    horizon: int = 10
    decimate: int = 5
    hidden: int = 32
    epochs: int = 300
    batch: int = 256
    learning_rate: float = 3e-3
    seed: int = 0

    def check(self) -> None:
        for name in ("window", "horizon", "decimate", "hidden", "epochs", "batch"):
            least = 2 if name == "window" else 1
            if getattr(self, name) < least:
                raise LstmInputError(f"--{name}: expected a whole number >= {least}, "
                                     f"got {getattr(self, name)}")


def error_series(path: str | PathLike, plant: str = "plant", reference: str = "reference"
                 ) -> tuple[np.ndarray, np.ndarray, float]:
    """(e (m,), ė (m,)) [rad, rad/s] at the recording step, and that step [s], from the MCAP
    file ``path`` (ports q, q_dot of unit ``plant``; r, r_d1 of unit ``reference``)."""
    from cosim.recording.reader import read_arrays
    try:
        arrays = read_arrays(path)
    except (OSError, ValueError) as exc:
        raise LstmInputError(f"{path}: not a readable recording: {exc}") from None
    for unit, ports in ((plant, ("q", "q_dot")), (reference, ("r", "r_d1"))):
        missing = [p for p in ports if p not in arrays.get(unit, {})]
        if missing:
            raise LstmInputError(f"{path}: needs ports {', '.join(unit + '.' + p for p in ports)}"
                                 f"; missing {', '.join(missing)}")
    q, r = arrays[plant], arrays[reference]
    if len(q["t"]) < 3 or not np.array_equal(q["k"], r["k"]):
        raise LstmInputError(f"{path}: {plant} and {reference} need the same samples (>= 3)")
    step = float(np.median(np.diff(q["t"])))
    return q["q"] - r["r"], q["q_dot"] - r["r_d1"], step


def decimated_features(e: np.ndarray, e_dot: np.ndarray, decimate: int,
                       scale: np.ndarray) -> np.ndarray:
    """(n, 2) float32 rows [e/σ_e, ė/σ_ė] of every ``decimate``-th sample."""
    return (np.column_stack([e[::decimate], e_dot[::decimate]]) / scale).astype(np.float32)


def window_ends(n: int, settings: Settings, start: int = 0) -> np.ndarray:
    """Decimated indices k of the windows' last samples that have a target k + H < n: from
    max(W − 1, start), as tests/zhang_lstm_reference.windows."""
    return np.arange(max(settings.window - 1, start), n - settings.horizon)


def windows(features: np.ndarray, ends: np.ndarray, window: int) -> np.ndarray:
    """(len(ends), W, 2) windows of ``features`` ending at ``ends``."""
    return sliding_window_view(features, (window, FEATURES))[ends - window + 1, 0]


def network(hidden: int):
    """An untrained LSTM(2 → hidden) + Linear(hidden → 1) on the last hidden state."""
    torch = require_torch("the LSTM predictor")

    class ErrorLstm(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.lstm = torch.nn.LSTM(FEATURES, hidden, batch_first=True)
            self.head = torch.nn.Linear(hidden, 1)

        def forward(self, x):  # x (batch, W, 2) -> (batch,)
            out, _ = self.lstm(x)
            return self.head(out[:, -1]).squeeze(-1)

    return ErrorLstm()


def train(paths: list[str | PathLike], settings: Settings = Settings()) -> dict:
    """Train on the recordings ``paths``; returns the model dict :func:`save` writes
    (``state``: the state dict; ``scale`` (2,), ``target_scale``, the settings, ``step`` [s],
    ``runs``, ``train_seconds``, ``final_loss``)."""
    settings.check()
    if not paths:
        raise LstmInputError("train-lstm: needs at least one recording")
    torch = require_torch("train-lstm")
    series = [error_series(p) for p in paths]
    steps = {round(s, 12) for _, _, s in series}
    if len(steps) != 1:
        raise LstmInputError(f"{paths[0]}: the recordings have different steps {sorted(steps)}")
    scale = np.array([np.concatenate([s[i] for s in series]).std() for i in (0, 1)])
    X, y = [], []
    for path, (e, e_dot, _) in zip(paths, series):
        feats = decimated_features(e, e_dot, settings.decimate, scale)
        ends = window_ends(len(feats), settings)
        if not len(ends):
            raise LstmInputError(f"{path}: shorter than --window + --horizon decimated samples")
        d = e[::settings.decimate]
        X.append(windows(feats, ends, settings.window))
        y.append(d[ends + settings.horizon] - d[ends])
    y = np.concatenate(y)
    target_scale = float(y.std()) or 1.0
    Xt = torch.from_numpy(np.ascontiguousarray(np.concatenate(X)))
    yt = torch.from_numpy((y / target_scale).astype(np.float32))
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    torch.manual_seed(settings.seed)
    generator = torch.Generator().manual_seed(settings.seed)
    net = network(settings.hidden)
    optimizer = torch.optim.Adam(net.parameters(), lr=settings.learning_rate)
    begin = time.process_time()
    try:
        for _ in range(settings.epochs):
            order = torch.randperm(len(yt), generator=generator)
            for i in range(0, len(yt), settings.batch):
                batch = order[i:i + settings.batch]
                optimizer.zero_grad()
                loss = torch.nn.functional.mse_loss(net(Xt[batch]), yt[batch])
                loss.backward()
                optimizer.step()
        with torch.no_grad():
            final = float(torch.nn.functional.mse_loss(net(Xt), yt))
    finally:
        torch.set_num_threads(threads)
    return {"state": net.state_dict(), "scale": [float(s) for s in scale],
            "target_scale": target_scale, "step": steps.pop(), "runs": [str(p) for p in paths],
            **{k: getattr(settings, k) for k in Settings.__dataclass_fields__},
            "train_seconds": time.process_time() - begin, "final_loss": final}


def save(model: dict, path: str | PathLike) -> None:
    """Write ``model`` (a plain dict of tensors, numbers, strings) with torch.save."""
    require_torch("saving an LSTM model").save(model, path)


def load(path: str | PathLike) -> tuple[dict, object]:
    """(model dict, network in eval mode) from ``path`` (torch.load, weights_only=True)."""
    torch = require_torch(f"LSTM model {path}")
    if not Path(path).is_file():
        raise LstmInputError(f"{path}: model file does not exist")
    try:
        model = torch.load(path, weights_only=True)
        net = network(int(model["hidden"]))
        net.load_state_dict(model["state"])
    except (OSError, RuntimeError, KeyError, TypeError, EOFError, ValueError,
            pickle.UnpicklingError) as exc:
        text = str(exc).strip()
        reason = text.splitlines()[0].split(". ")[0] if text else type(exc).__name__
        raise LstmInputError(f"{path}: not an LSTM model file of train-lstm: {reason}") from None
    return model, net.eval()


def predict(model: dict, net, e: np.ndarray, e_dot: np.ndarray, start: int = 0
            ) -> tuple[np.ndarray, np.ndarray]:
    """Offline batch prediction over a recorded series: (ends (n,) decimated indices k,
    e_pred (n,) [rad] of e at k + H), windows as in training."""
    torch = require_torch("the LSTM predictor")
    settings = settings_of(model)
    feats = decimated_features(e, e_dot, settings.decimate, np.array(model["scale"]))
    ends = window_ends(len(feats), settings, start)
    with torch.no_grad():
        out = net(torch.from_numpy(np.ascontiguousarray(windows(feats, ends, settings.window))))
    increment = out.numpy().astype(np.float64) * model["target_scale"]
    return ends, e[::settings.decimate][ends] + increment


def settings_of(model: dict) -> Settings:
    return Settings(**{k: model[k] for k in Settings.__dataclass_fields__})


@register("lstm_predictor", role="observer", params=(
    Param("model", "str", None, "model file written by `flexcosim train-lstm` (relative to the "
          "current directory); none: the last-value predictor e_pred = e", nullable=True),))
class LstmPredictor(Unit):
    """[zhang_adsc] Fig. 12: the position error e = q − r predicted a horizon ahead by an LSTM.

    Inputs q, q_dot [rad, rad/s] (plant), r, r_d1 (reference); outputs e [rad], e_pred [rad] (e at
    t + horizon_s; the last value until a window is full) and horizon_s [s]."""

    inputs = ("q", "q_dot", "r", "r_d1")
    outputs = ("e", "e_pred", "horizon_s")
    output_units = ("rad", "rad", "s")
    feedthrough = True

    def __init__(self, name: str, model: str | None = None):
        super().__init__(name)
        self.model_path = model
        self.y = np.zeros(len(self.outputs))
        if model is None:
            self.model, self.net, self.settings = None, None, None
            return
        try:
            self.model, self.net = load(model)
        except LstmInputError as exc:
            raise LstmInputError(f"unit {name!r} (lstm_predictor): {exc}") from None
        s = self.settings = settings_of(self.model)
        self.period, self.window = s.decimate, s.window
        self.scale_e, self.scale_de = (float(v) for v in self.model["scale"])
        self.target_scale = float(self.model["target_scale"])
        torch = require_torch(f"unit {name!r} (lstm_predictor)")
        self._no_grad, self._set_threads = torch.no_grad, torch.set_num_threads
        # window rows twice over: samples i and i + W hold the same row, so the last W rows
        # are always the contiguous slice [head + 1, head + 1 + W) (no copy per sample)
        self.rows = torch.zeros((1, 2 * s.window, FEATURES), dtype=torch.float32)
        self.slices = [self.rows[:, i + 1:i + 1 + s.window] for i in range(s.window)]

    def reset(self, t0: float, dt: float) -> None:
        self.count, self.head = 0, 0
        if self.net is None:
            self.y[2] = 0.0
            return
        if not math.isclose(dt, self.model["step"], rel_tol=1e-9):
            raise LstmInputError(f"unit {self.name!r} (lstm_predictor): the model was trained "
                                 f"on {self.model['step']:g} s recordings, the run's step is "
                                 f"{dt:g} s")
        self.rows.zero_()
        # one window of a small network gains nothing from threads; with torch's default (one
        # per core) a busy machine made each evaluation 150 times slower (0.38 ms -> 58 ms)
        self._set_threads(1)
        self.y[2] = self.settings.horizon * self.settings.decimate * dt

    def output(self, t: float, u: np.ndarray) -> np.ndarray:
        e = u[0] - u[2]
        self.y[0] = self.y[1] = e
        if self.net is None:
            return self.y
        w = self.window
        row = self.rows[0]
        row[self.head, 0] = row[self.head + w, 0] = e / self.scale_e
        row[self.head, 1] = row[self.head + w, 1] = (u[1] - u[3]) / self.scale_de
        if self.count >= w - 1:  # a full window ends at this sample
            with self._no_grad():
                self.y[1] = e + float(self.net(self.slices[self.head])) * self.target_scale
        return self.y

    def advance(self, t: float, dt: float, u: np.ndarray) -> None:
        self.count += 1
        if self.net is not None:
            self.head = (self.head + 1) % self.window

    def describe(self) -> dict:
        if self.model is None:
            return {"model": None}
        return {"model": self.model_path, "runs": self.model["runs"],
                **{k: getattr(self.settings, k) for k in ("window", "horizon", "decimate",
                                                          "hidden")}}
