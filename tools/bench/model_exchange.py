"""Cost per communication step of a model-exchange unit against fmpy's own simulate_fmu.

For each case and solver, times in the same run, alternating, best of ``--repeat``:

- ours: ``ModelExchangeUnit.reset`` and ``advance`` over every communication step of ``--dt``
  up to the model's stop time (cosim.core.fmu_me);
- fmpy: ``fmpy.simulate_fmu(fmi_type="ModelExchange", solver="CVode", output_interval=dt,
  record_events=False)`` on the same extracted FMU and instance (its setup, initialization,
  loop and recorder), with the same relative tolerance and max step (stop time / 50, fmpy's).

Cases (test FMUs of tests/fmus, FMI 2): ``bouncing_ball`` (state events), ``dahlquist_input``
with its input held at its start value, and ``dahlquist_input zoh``: the input u_k =
sin(t_k) changes at every communication point (a controller's output), a discontinuity and a
solver restart at every step for both (fmpy gets the same piecewise-constant signal as an
input with an event at every step).

fmpy has no scipy method, so a scipy row's baseline is fmpy's CVode (the ratio then compares
solvers as well as loops; it says so). CPU time of this process, µs per communication step.

    .venv/bin/python tools/bench/model_exchange.py [--dt 0.002] [--repeat 5] [--rtol 1e-6]
                                                   [--solver cvode RK45] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path
import sys
import tempfile
import time

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))

from fmus.build import build_test_fmu  # noqa: E402
from fmus.declarations import MODELS  # noqa: E402

from cosim.core.fmu_me import ModelExchangeUnit  # noqa: E402

#: (case name, test FMU, whether its input changes at every step)
CASES = tuple(c for c in (("bouncing_ball", "bouncing_ball", False),
                          ("dahlquist_input", "dahlquist_input", False),
                          ("dahlquist_input zoh", "dahlquist_input", True))
              if c[1] in MODELS)


def time_ours(unit: ModelExchangeUnit, inputs: np.ndarray, dt: float) -> float:
    """CPU seconds of reset and one advance of ``dt`` [s] per row of ``inputs``."""
    t0 = time.process_time()
    unit.reset(0.0, dt)
    for k, u in enumerate(inputs):
        unit.advance(k * dt, dt, u)
    return time.process_time() - t0


def time_fmpy(fmpy, folder: str, md, instance, stop: float, dt: float, rtol: float,
              outputs: list[str], signal) -> float:
    """CPU seconds of one fmpy.simulate_fmu model-exchange run on an extracted FMU."""
    instance.reset()
    t0 = time.process_time()
    fmpy.simulate_fmu(folder, model_description=md, fmu_instance=instance,
                      fmi_type="ModelExchange", solver="CVode", relative_tolerance=rtol,
                      output_interval=dt, stop_time=stop, record_events=False, output=outputs,
                      input=signal, initialize=True, terminate=False)
    return time.process_time() - t0


def held_signal(name: str, u: np.ndarray, dt: float):
    """fmpy's input array for u[k] held over [k dt, (k + 1) dt): every time twice (before
    and after its step), so fmpy sees an input event at every communication point."""
    times = np.arange(len(u) + 1) * dt
    signal = np.zeros(2 * len(u), dtype=[("time", float), (name, float)])
    signal["time"][0::2], signal["time"][1::2] = times[:-1], times[1:]
    signal[name][0::2] = signal[name][1::2] = u
    return signal


def bench(case: str, model: str, zoh: bool, solver: str, dt: float, rtol: float, repeat: int,
          workdir: Path) -> dict:
    import fmpy
    from fmpy import extract, instantiate_fmu, read_model_description
    fmu = build_test_fmu(model, 2, workdir)
    stop = MODELS[model].stop_time
    steps = round(stop / dt)
    unit = ModelExchangeUnit("unit", fmu, solver=solver, rtol=rtol, max_step=stop / 50)
    inputs = np.tile(np.array(unit.input_defaults), (steps, 1))
    signal = None
    if zoh:
        inputs[:, 0] = np.sin(np.arange(steps) * dt)
        signal = held_signal(unit.inputs[0], inputs[:, 0], dt)
    folder = extract(str(fmu), str(workdir / f"{model}-x"))
    md = read_model_description(folder)
    instance = instantiate_fmu(folder, md, fmi_type="ModelExchange")
    ours = theirs = math.inf
    try:
        for _ in range(repeat):
            ours = min(ours, time_ours(unit, inputs, dt))
            theirs = min(theirs, time_fmpy(fmpy, folder, md, instance, stop, dt, rtol,
                                           list(unit.outputs), signal))
    finally:
        unit.close()
        instance.freeInstance()
    return {"case": case, "solver": solver, "baseline": "fmpy CVode", "steps": steps,
            "ours_us": 1e6 * ours / steps, "fmpy_us": 1e6 * theirs / steps,
            "ratio": ours / theirs}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dt", type=float, default=0.002, help="communication step [s]")
    parser.add_argument("--rtol", type=float, default=1e-6, help="relative tolerance")
    parser.add_argument("--repeat", type=int, default=5, help="runs per side; best counts")
    parser.add_argument("--solver", nargs="+", default=["cvode", "RK45"])
    parser.add_argument("--json", action="store_true", help="one JSON object per row")
    args = parser.parse_args(argv)
    print(f"# load: {os.getloadavg()[0]:.2f} (1 min); dt = {args.dt} s, rtol = {args.rtol}, "
          f"max_step = stop / 50, FMI 2, best of {args.repeat}, CPU time")
    if not args.json:
        print(f"{'case':20} {'solver':7} {'steps':>6} {'ours us':>9} {'fmpy us':>9} "
              f"{'ratio':>6}  baseline")
    with tempfile.TemporaryDirectory(prefix="bench-me-") as tmp:
        for case, model, zoh in CASES:
            for solver in args.solver:
                row = bench(case, model, zoh, solver, args.dt, args.rtol, args.repeat,
                            Path(tmp))
                if args.json:
                    print(json.dumps(row))
                else:
                    print(f"{row['case']:20} {row['solver']:7} {row['steps']:6d} "
                          f"{row['ours_us']:9.2f} {row['fmpy_us']:9.2f} {row['ratio']:6.2f}"
                          f"  {row['baseline']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
