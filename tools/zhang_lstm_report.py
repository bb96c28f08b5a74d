"""Held-out accuracy of the [zhang_adsc] position-error LSTM (eq. (5)–(10), Fig. 12) against the
last-value predictor and a linear AR model, on ADSC runs not used in training.

Runs: variant ``adsc`` of experiments/zhang_adsc_tracking.toml (c2 = 61, 2 ms) with the
disturbances' phase φ (Δ1 = 0.1 sin(2t + φ), Δ2 = 0.1 cos(2t + φ)) and the reference amplitude A
changed: training φ ∈ {0, π/2, π} with A = 1, 1, 1.2; held out (φ = π/3, A = 1) and (φ = 0,
A = 0.8). Usage::

    .venv/bin/python tools/zhang_lstm_report.py [-o DIR] [--stop-time 20] [--epochs 300]
        [--figure PNG]

prints a Markdown table (RMSE [rad] over the whole run and over t >= 2 s) and the training's
CPU time; the recordings and model.pt stay in DIR. ``--figure``: Fig. 12's counterpart on the
first held-out run (observed error, the LSTM's prediction, each predictor's error).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))           # controllers, cosim without an installed project
sys.path.insert(0, str(ROOT / "tests"))  # the independent baselines

from zhang_lstm_reference import fit_ar, predict_ar, rmse  # noqa: E402
from zhang_lstm_reference import windows as ar_windows  # noqa: E402

EXPERIMENT = ROOT / "experiments" / "zhang_adsc_tracking.toml"
TRAIN = {"train_phase_0": (0.0, 1.0), "train_phase_90": (math.pi / 2, 1.0),
         "train_phase_180_A1.2": (math.pi, 1.2)}
HELD_OUT = {"held_phase_60": (math.pi / 3, 1.0), "held_A0.8": (0.0, 0.8)}


def adsc_run(phase: float, amplitude: float, stop_time: float, output: str | Path,
             units: dict | None = None, connections: tuple[str, ...] = ()) -> Path:
    """Record variant adsc with disturbance phase ``phase`` [rad] and reference amplitude
    ``amplitude`` [rad] for ``stop_time`` s into ``output``; ``units``/``connections`` are
    added to the scenario (e.g. an lstm_predictor)."""
    import cosim
    from cosim.analysis.experiments import load_experiment
    from cosim.core.scenario import parse_scenario
    exp = load_experiment(EXPERIMENT)
    data = exp.variants["adsc"]
    u = data["units"]
    u["d1"]["parameters"]["phase"] = phase
    u["d2"]["parameters"]["phase"] = phase + math.pi / 2
    u["reference"]["parameters"]["amplitude"] = amplitude
    u.update(units or {})
    data["connections"] = list(data["connections"]) + list(connections)
    data["run"] = {**data["run"], "stop_time": stop_time}
    cosim.run(parse_scenario(exp.path, data), output=output)
    return Path(output)


def held_out_rmse(model: dict, net, path: Path, train_paths: list[Path]) -> dict[str, float]:
    """RMSE [rad] of last value, AR (fitted on ``train_paths``) and the LSTM on ``path``,
    keys "<predictor> <window>", windows "all" and "t>=2s"."""
    from controllers.lstm import error_series, predict, settings_of
    s = settings_of(model)
    out = {}
    for label, start_s in (("all", 0.0), ("t>=2s", 2.0)):
        start = int(round(start_s / (model["step"] * s.decimate)))
        fits = [ar_windows(error_series(p)[0], s.window, s.horizon, s.decimate, start)
                for p in train_paths]
        w = fit_ar(np.vstack([X for X, _ in fits]), np.concatenate([y for _, y in fits]))
        e, e_dot, _ = error_series(path)
        X, y = ar_windows(e, s.window, s.horizon, s.decimate, start)
        _, lstm = predict(model, net, e, e_dot, start)
        out[f"last value {label}"] = rmse(X[:, -1], y)
        out[f"AR {label}"] = rmse(predict_ar(w, X), y)
        out[f"LSTM {label}"] = rmse(lstm, y)
        out[f"std {label}"] = float(y.std())
    return out


def figure(model: dict, net, path: Path, train_paths: list[Path], png: Path) -> None:
    """Observed e and the LSTM's prediction of it made H samples earlier (top); |prediction
    error| of the last value, the AR model and the LSTM (bottom, log scale)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from controllers.lstm import error_series, predict, settings_of
    s = settings_of(model)
    fits = [ar_windows(error_series(p)[0], s.window, s.horizon, s.decimate) for p in train_paths]
    w = fit_ar(np.vstack([X for X, _ in fits]), np.concatenate([y for _, y in fits]))
    e, e_dot, step = error_series(path)
    X, y = ar_windows(e, s.window, s.horizon, s.decimate)
    ends, lstm = predict(model, net, e, e_dot)
    t = (ends + s.horizon) * s.decimate * step      # the time each prediction is for
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    top.plot(np.arange(len(e)) * step, e, label="observed e = q − x1d")
    top.plot(t, lstm, "--", label=f"LSTM, predicted {s.horizon * s.decimate * step:g} s ahead")
    top.set_ylabel("e [rad]")
    top.legend()
    for label, pred in (("last value", X[:, -1]), ("LSTM", lstm), ("linear AR", predict_ar(w, X))):
        bottom.semilogy(t, np.abs(pred - y) + 1e-16, label=label)
    bottom.set_ylabel("|prediction error| [rad]")
    bottom.set_xlabel("t [s]")
    bottom.legend()
    fig.suptitle(f"held-out run {path.stem}: [zhang_adsc] Fig. 12 counterpart")
    fig.tight_layout()
    fig.savefig(png, dpi=100)


def main(argv=None) -> int:
    from controllers.lstm import Settings, load, save, train
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("-o", "--output", default="zhang_lstm_runs", help="folder for the runs")
    p.add_argument("--stop-time", type=float, default=20.0)
    p.add_argument("--epochs", type=int, default=Settings.epochs)
    p.add_argument("--hidden", type=int, default=Settings.hidden)
    p.add_argument("--figure", type=Path, help="PNG of the first held-out run")
    args = p.parse_args(argv)
    folder = Path(args.output)
    folder.mkdir(parents=True, exist_ok=True)
    paths = {name: adsc_run(ph, a, args.stop_time, folder / f"{name}.mcap")
             for name, (ph, a) in {**TRAIN, **HELD_OUT}.items()}
    train_paths = [paths[n] for n in TRAIN]
    model = train(train_paths, Settings(epochs=args.epochs, hidden=args.hidden))
    save(model, folder / "model.pt")
    model, net = load(folder / "model.pt")
    print(f"training: {len(train_paths)} runs of {args.stop_time:g} s, hidden {args.hidden}, "
          f"{args.epochs} epochs, {model['train_seconds']:.1f} s CPU (1 thread), "
          f"final normalized MSE {model['final_loss']:.3g}\n")
    print("| held-out run | window | std of target | last value | linear AR | LSTM |")
    print("|---|---|---|---|---|---|")
    for name in HELD_OUT:
        r = held_out_rmse(model, net, paths[name], train_paths)
        for label in ("all", "t>=2s"):
            print(f"| {name} | {label} | {r['std ' + label]:.2e} | "
                  f"{r['last value ' + label]:.2e} | {r['AR ' + label]:.2e} | "
                  f"{r['LSTM ' + label]:.2e} |")
    if args.figure:
        figure(model, net, paths[next(iter(HELD_OUT))], train_paths, args.figure)
    return 0


if __name__ == "__main__":
    sys.exit(main())
