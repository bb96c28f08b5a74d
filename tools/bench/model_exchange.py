"""Cost per communication step of a model-exchange unit against fmpy's own simulate_fmu.

For each test FMU (tests/fmus: bouncing_ball, and dahlquist_input where the checkout has it;
FMI 2) and solver, times in the same run, alternating, best of ``--repeat``:

- ours: ``ModelExchangeUnit.reset`` and ``advance`` over every communication step of ``--dt``
  up to the model's stop time (cosim.core.fmu_me);
- fmpy: ``fmpy.simulate_fmu(fmi_type="ModelExchange", solver="CVode", output_interval=dt,
  record_events=False)`` on the same extracted FMU and instance (its setup, initialization,
  loop and recorder), with the same relative tolerance and max step (stop time / 50, fmpy's).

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

BENCH_MODELS = tuple(m for m in ("bouncing_ball", "dahlquist_input") if m in MODELS)


def time_ours(unit: ModelExchangeUnit, steps: int, dt: float) -> float:
    """CPU seconds of reset and ``steps`` advances of ``dt`` [s], inputs at their start."""
    u = np.array(unit.input_defaults)
    t0 = time.process_time()
    unit.reset(0.0, dt)
    for k in range(steps):
        unit.advance(k * dt, dt, u)
    return time.process_time() - t0


def time_fmpy(fmpy, folder: str, md, instance, stop: float, dt: float, rtol: float,
              outputs: list[str]) -> float:
    """CPU seconds of one fmpy.simulate_fmu model-exchange run on an extracted FMU."""
    instance.reset()
    t0 = time.process_time()
    fmpy.simulate_fmu(folder, model_description=md, fmu_instance=instance,
                      fmi_type="ModelExchange", solver="CVode", relative_tolerance=rtol,
                      output_interval=dt, stop_time=stop, record_events=False, output=outputs,
                      initialize=True, terminate=False)
    return time.process_time() - t0


def bench(model: str, solver: str, dt: float, rtol: float, repeat: int, workdir: Path) -> dict:
    import fmpy
    from fmpy import extract, instantiate_fmu, read_model_description
    fmu = build_test_fmu(model, 2, workdir)
    stop = MODELS[model].stop_time
    steps = round(stop / dt)
    unit = ModelExchangeUnit("unit", fmu, solver=solver, rtol=rtol, max_step=stop / 50)
    folder = extract(str(fmu), str(workdir / f"{model}-x"))
    md = read_model_description(folder)
    instance = instantiate_fmu(folder, md, fmi_type="ModelExchange")
    ours = theirs = math.inf
    try:
        for _ in range(repeat):
            ours = min(ours, time_ours(unit, steps, dt))
            theirs = min(theirs, time_fmpy(fmpy, folder, md, instance, stop, dt, rtol,
                                           list(unit.outputs)))
    finally:
        unit.close()
        instance.freeInstance()
    return {"model": model, "solver": solver, "baseline": "fmpy CVode", "steps": steps,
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
        print(f"{'model':16} {'solver':7} {'steps':>6} {'ours us':>9} {'fmpy us':>9} "
              f"{'ratio':>6}  baseline")
    with tempfile.TemporaryDirectory(prefix="bench-me-") as tmp:
        for model in BENCH_MODELS:
            for solver in args.solver:
                row = bench(model, solver, args.dt, args.rtol, args.repeat, Path(tmp))
                if args.json:
                    print(json.dumps(row))
                else:
                    print(f"{row['model']:16} {row['solver']:7} {row['steps']:6d} "
                          f"{row['ours_us']:9.2f} {row['fmpy_us']:9.2f} {row['ratio']:6.2f}"
                          f"  {row['baseline']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
