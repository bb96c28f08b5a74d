"""``flexcosim train-lstm RUN.mcap ... -o MODEL.pt``: train the [zhang_adsc] position-error LSTM
on recorded runs (controllers.lstm.train; needs the optional extra [ml])."""

from __future__ import annotations

from pathlib import Path

from cosim.cli.command import CliError, Command, param_argument
from cosim.core.params import Param

_SETTINGS = (
    Param("window", "int", 50, "window W: decimated samples of history", lower=2),
    Param("horizon", "int", 10, "horizon H: decimated samples ahead", lower=1),
    Param("decimate", "int", 5, "recording steps per decimated sample", lower=1),
    Param("hidden", "int", 32, "LSTM hidden size", lower=1),
    Param("epochs", "int", 300, "training epochs", lower=1),
    Param("seed", "int", 0, "torch seed of the initial weights and minibatch order",
           lower=0),
)


def _arguments(p) -> None:
    p.add_argument("runs", nargs="+", metavar="RUN.mcap",
                   help="recordings with plant.q, plant.q_dot, reference.r, reference.r_d1")
    p.add_argument("-o", "--output", required=True, metavar="MODEL.pt", help="model file to write")
    for param in _SETTINGS:
        param_argument(p, param, default=param.default)


def train_lstm(args) -> int:
    from controllers.lstm import Settings, save, train
    for run in args.runs:
        if not Path(run).is_file():
            raise CliError(f"{run}: recording does not exist")
    if Path(args.output).resolve() in {Path(r).resolve() for r in args.runs}:
        raise CliError(f"-o {args.output}: would overwrite one of the recordings")
    settings = Settings(**{param.name: getattr(args, param.name) for param in _SETTINGS})
    model = train(args.runs, settings)
    save(model, args.output)
    print(f"trained on {len(args.runs)} run(s) in {model['train_seconds']:.1f} s CPU, "
          f"final loss {model['final_loss']:.3g} (normalized MSE) -> {args.output}")
    return 0


COMMANDS = [
    Command("train-lstm", "train the position-error LSTM predictor on recorded runs "
            "(needs the [ml] extra)", train_lstm, _arguments, api="controllers.lstm.train"),
]
