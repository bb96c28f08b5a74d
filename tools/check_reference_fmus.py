"""Run every FMU of a directory through flexcosim's master and through fmpy, and compare.

    .venv/bin/python tools/check_reference_fmus.py DIR [--step S] [--stop-time T]
                                                   [--interface cs|me] [--max-steps N]
                                                   [--solver-rtol R] [--rtol R] [--atol A]

For each ``DIR/**/*.fmu`` (sorted): a scenario with the FMU as its only unit runs through the
normal run path (``cosim.core.run.run``, recording to MCAP and reading it back), and fmpy's
``simulate_fmu`` runs the same FMU with the same communication step (co-simulation) or output
interval (model exchange: CVODE on both sides, same tolerance and largest step). Every output both recorded is compared at the common
sample times. The master is asked, never second-guessed: what it refuses shows as
"not supported: <its own message>", so FMUs it learns to take later are compared without a
change here. ``--interface cs|me`` writes the unit key ``interface = "cs"|"me"`` into the
scenario; without it the master chooses (co-simulation where the FMU has it).

Prints one Markdown table row per FMU: file, FMI version, interface, outputs compared, max
absolute and relative difference, status (agree / differ / not supported / failed). Exit
status 1 if an FMU differs or fails, 2 for bad arguments, else 0.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

DEFAULT_STOP_TIME = 1.0  # s, for an FMU without a DefaultExperiment stopTime
DEFAULT_STEP = 1e-3      # s, for an FMU without a DefaultExperiment stepSize
MAX_STEPS = 100_000      # default --max-steps: longer runs are skipped, not started
SOLVER_RTOL = 1e-8       # default --solver-rtol: CVODE's relative tolerance on both sides (ME)
UNIT = "fmu"             # the unit's name in the generated scenario


@dataclass
class Row:
    """One FMU's comparison. ``max_abs``/``max_rel``: over every compared output and sample,
    |master − fmpy| and that over max(|master|, |fmpy|) (0 where both are 0)."""

    fmu: str
    fmi_version: str = ""
    interface: str = ""
    outputs: list[str] = field(default_factory=list)
    max_abs: float = float("nan")
    max_rel: float = float("nan")
    status: str = ""


def first_line(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    return text.splitlines()[0]


def compare_fmu(path: Path, step: float | None = None, stop_time: float | None = None,
                interface: str | None = None, rtol: float = 1e-6, atol: float = 1e-9,
                max_steps: int = MAX_STEPS, solver_rtol: float = SOLVER_RTOL) -> Row:
    """Run FMU ``path`` through the master and through fmpy; ``interface`` "cs"/"me" (None:
    co-simulation if the FMU has it, else model exchange). Samples agree when
    |master − fmpy| <= atol + rtol·|fmpy|. ``step``/``stop_time`` [s]: default the FMU's
    DefaultExperiment (else 1 ms and 1 s); the stop time is rounded to whole steps. Both runs
    start at t = 0 (the master's start); more than ``max_steps`` steps: skipped. Model
    exchange: both integrate with CVODE at relative tolerance ``solver_rtol`` and fmpy's
    largest step, stop time / 50 (unit keys ``rtol``, ``max_step`` for the master)."""
    from fmpy import read_model_description
    row = Row(path.name)
    try:
        md = read_model_description(str(path))
    except Exception as exc:  # fmpy raises plain Exception for a bad archive or XML
        row.status = f"failed: cannot read modelDescription.xml: {first_line(exc)}"
        return row
    row.fmi_version = md.fmiVersion
    asked = interface
    interface = interface or ("cs" if md.coSimulation is not None else
                              "me" if md.modelExchange is not None else None)
    row.interface = interface.upper() if interface else "neither"
    experiment = md.defaultExperiment
    step = step or (experiment and experiment.stepSize and float(experiment.stepSize)) \
        or DEFAULT_STEP
    stop_time = stop_time or (experiment and experiment.stopTime and float(experiment.stopTime)) \
        or DEFAULT_STOP_TIME
    steps = max(1, round(stop_time / step))
    if steps > max_steps:
        row.status = (f"skipped: {stop_time:g} s / {step:g} s is {steps:.3g} steps, over "
                      f"--max-steps {max_steps}")
        return row
    stop_time = step * steps
    with tempfile.TemporaryDirectory(prefix="check-fmu-") as tmp:
        master = _master_run(path, Path(tmp), step, stop_time, asked,
                             solver_rtol if interface == "me" else None)
    if isinstance(master, str):
        row.status = master
        return row
    if interface is None:
        row.status = "not supported by fmpy's simulate_fmu: neither CS nor ME"
        return row
    try:
        reference = _fmpy_run(path, step, stop_time, interface, solver_rtol)
    except Exception as exc:  # fmpy raises plain Exception and FMICallException
        row.status = f"fmpy failed: {first_line(exc)}"
        return row
    row.outputs = [c for c in master if c in reference.dtype.names]
    if not row.outputs:
        row.status = "no common outputs"
        return row
    a, b = _aligned(master, reference, row.outputs, step)
    diff = np.abs(a - b)
    scale = np.maximum(np.abs(a), np.abs(b))
    row.max_abs = float(diff.max())
    row.max_rel = float(np.max(np.divide(diff, scale, out=np.zeros_like(diff),
                                         where=scale > 0)))
    row.status = "agree" if np.all(diff <= atol + rtol * np.abs(b)) else "differ"
    return row


def _master_run(path: Path, tmp: Path, step: float, stop_time: float, interface: str | None,
                solver_rtol: float | None):
    """{output: (times, values)} recorded by the master, or the status line of its refusal.
    ``interface``: the one asked for (a unit key in the scenario), None: the master's choice;
    ``solver_rtol``: for model exchange, the solver's keys (None: co-simulation)."""
    from cosim.core.run import run
    scenario = tmp / "scenario.toml"
    key = f'\ninterface = "{interface}"' if interface else ""
    if solver_rtol is not None:
        key += f"\nrtol = {solver_rtol!r}\nmax_step = {stop_time / 50!r}"
    scenario.write_text(f"[run]\nstop_time = {stop_time!r}\nstep = {step!r}\n\n"
                        f"[units.{UNIT}]\nfmu = {json.dumps(str(path.resolve()))}{key}\n")
    try:
        result = run(scenario, output=tmp / "run.mcap", layout=False)
    except Exception as exc:  # the master refusing the FMU: its own message, one line
        return "not supported: " + first_line(exc).replace(f"{scenario}: ", "")
    if result.status not in ("completed", "terminated"):  # fmpy, too, stops at a termination
        return f"failed: {result.status}: {result.reason.splitlines()[0]}"
    frames = result.read()
    if UNIT not in frames:  # no output is a port (the run's warnings say why)
        return "nothing to compare: " + "; ".join(result.warnings or ("no outputs",))
    frame = frames[UNIT]
    times = frame.index.to_numpy(dtype=float)
    return {c: (times, frame[c].to_numpy(dtype=float)) for c in frame.columns}


def _fmpy_run(path: Path, step: float, stop_time: float, interface: str,
              solver_rtol: float):
    from fmpy import simulate_fmu
    if interface == "cs":
        return simulate_fmu(str(path), fmi_type="CoSimulation", start_time=0.0,
                            stop_time=stop_time, output_interval=step)
    return simulate_fmu(str(path), fmi_type="ModelExchange", solver="CVode",
                        relative_tolerance=solver_rtol, start_time=0.0, stop_time=stop_time,
                        output_interval=step)


def _aligned(master: dict, reference, outputs: list[str], step: float):
    """Master and fmpy values (flattened over ``outputs``) at the sample times both have:
    fmpy's rows at events between samples are left out, and where it records an event twice
    at a sample time, its value after the event is taken."""
    t_ref = np.asarray(reference["time"], dtype=float)
    k_ref = np.round(t_ref / step).astype(np.int64)
    on_grid = np.abs(t_ref - k_ref * step) <= 1e-9 * np.maximum(1.0, np.abs(t_ref))
    last = on_grid & np.append(k_ref[1:] != k_ref[:-1], True)
    a, b = [], []
    for name in outputs:
        times, values = master[name]
        k = np.round(times / step).astype(np.int64)
        common, i, j = np.intersect1d(k, k_ref[last], return_indices=True)
        a.append(values[i])
        b.append(np.asarray(reference[name], dtype=float)[last][j])
    return np.concatenate(a), np.concatenate(b)


def table(rows: list[Row]) -> str:
    """The rows as a Markdown table."""
    lines = ["| FMU | FMI | interface | outputs compared | max abs diff | max rel diff | status |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        outputs = ", ".join(r.outputs) or "–"
        numbers = [f"{x:.3g}" if x == x else "–" for x in (r.max_abs, r.max_rel)]
        lines.append(f"| {r.fmu} | {r.fmi_version or '–'} | {r.interface or '–'} | {outputs} | "
                     f"{numbers[0]} | {numbers[1]} | {r.status} |")
    return "\n".join(lines)


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds, got {text}")
    return value


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("directory", metavar="DIR", type=Path, help="folder searched for *.fmu")
    parser.add_argument("--step", type=_positive, help="communication step, s (default: each "
                        "FMU's DefaultExperiment stepSize, else 1 ms)")
    parser.add_argument("--stop-time", type=_positive, help="s (default: each FMU's "
                        "DefaultExperiment stopTime, else 1 s)")
    parser.add_argument("--interface", choices=("cs", "me"), help="default: co-simulation "
                        "where the FMU has it, else model exchange")
    parser.add_argument("--max-steps", type=int, default=MAX_STEPS, help="skip an FMU whose "
                        "run would take more steps (default %(default)s)")
    parser.add_argument("--solver-rtol", type=float, default=SOLVER_RTOL, help="model "
                        "exchange: CVODE's relative tolerance, master and fmpy alike "
                        "(default %(default)s)")
    parser.add_argument("--rtol", type=float, default=1e-6, help="agreement: relative part")
    parser.add_argument("--atol", type=float, default=1e-9, help="agreement: absolute part")
    args = parser.parse_args(argv)
    if not args.directory.is_dir():
        print(f"check_reference_fmus: DIR {str(args.directory)!r} is not a directory",
              file=sys.stderr)
        return 2
    fmus = sorted(args.directory.rglob("*.fmu"))
    if not fmus:
        print(f"check_reference_fmus: no *.fmu under {str(args.directory)!r}", file=sys.stderr)
        return 2
    rows = [compare_fmu(p, args.step, args.stop_time, args.interface, args.rtol, args.atol,
                        args.max_steps, args.solver_rtol) for p in fmus]
    print(table(rows))
    return 1 if any(r.status == "differ" or "failed" in r.status for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
