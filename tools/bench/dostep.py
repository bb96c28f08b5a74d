"""Cost of one 2 ms communication step of each plant FMU, in µs.

Times ``FmuUnit.advance`` (fmi2SetReal of the inputs, fmi2DoStep, fmi2GetReal of every output,
the Lie terms included; CPU time of the process) over ``--steps`` steps with small piecewise-constant inputs
(0.1 sin(2t + i) on input i, as in tests/test_fmi_export.py), best of ``--repeat`` runs, for
every plant in fmu_src.plants.PLANT_IDS. Also prints the embedded solver, its sub-steps per
communication step and the cost per sub-step. A plant that fails is reported in its row.

``--against REF`` also builds each plant's FMU from the ``fmu_src`` of git revision REF (e.g.
``main``) and times both in the same run, alternating, with the same inputs: the ratio column
is this checkout's µs per doStep over REF's.

    .venv/bin/python tools/bench/dostep.py [--plant ID ...] [--steps 5000] [--repeat 5]
                                           [--against REF] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

import numpy as np

from cosim.core.fmu_unit import FmuUnit
from fmu_src.conventions import DEFAULT_STEP
from fmu_src.export.cached import plant_fmu
from fmu_src.plants import PLANT_IDS, load_plant

DT = DEFAULT_STEP  # s, communication step


def _time_fmu(unit: FmuUnit, inputs: np.ndarray) -> float:
    """CPU seconds of this process for len(inputs) advances from a fresh initialization (CPU
    time, not wall time: time the process waits while other jobs run is not counted)."""
    unit.reset(0.0, DT)
    t0 = time.process_time()
    for k, u in enumerate(inputs):
        unit.advance(k * DT, DT, u)
    return time.process_time() - t0


def fmu_at_revision(plant_id: str, ref: str, workdir: Path) -> Path:
    """The plant's FMU built by the fmu_src of git revision ``ref`` (in its own cache)."""
    root = Path(__file__).resolve().parents[2]
    src = workdir / "src"
    if not src.exists():
        src.mkdir(parents=True)
        archive = subprocess.run(["git", "-C", str(root), "archive", ref, "fmu_src"],
                                 check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(src)], input=archive, check=True)
    env = {**os.environ, "FLEXCOSIM_CACHE": str(workdir / "cache"), "PYTHONPATH": str(src)}
    out = subprocess.run([sys.executable, "-c", "from fmu_src.export.build import plant_fmu; "
                          f"print(plant_fmu({plant_id!r}))"], env=env, check=True,
                         capture_output=True, text=True, cwd=src).stdout
    return Path(out.strip().splitlines()[-1])


def bench_plant(plant_id: str, steps: int, repeat: int, baseline: Path | None = None) -> dict:
    """µs per advance (best of ``repeat``), with the plant's solver settings; with a
    ``baseline`` FMU, both timed alternately and their ratio."""
    solver = load_plant(plant_id).solver
    units = [FmuUnit("plant", plant_fmu(plant_id))]
    if baseline is not None:
        units.append(FmuUnit("baseline", baseline))
    t = (np.arange(steps) // 25) * 25 * DT
    inputs = np.column_stack([0.1 * np.sin(2.0 * t + i) for i in range(len(units[0].inputs))])
    best = [math.inf] * len(units)
    try:
        for _ in range(repeat):
            for i, unit in enumerate(units):
                best[i] = min(best[i], _time_fmu(unit, inputs))
    finally:
        for unit in units:
            unit.close()
    substeps = math.ceil(DT / solver["step"] * (1 - 1e-12))
    us = 1e6 * best[0] / steps
    row = {"plant": plant_id, "method": solver["method"], "solver_step_s": solver["step"],
           "substeps": substeps, "inputs": len(units[0].inputs),
           "outputs": len(units[0].outputs), "us_per_step": us, "us_per_substep": us / substeps}
    if baseline is not None:
        row["baseline_us_per_step"] = 1e6 * best[1] / steps
        row["ratio"] = best[0] / best[1]
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plant", action="append", choices=PLANT_IDS,
                    help="plant id (repeatable; default every plant)")
    ap.add_argument("--steps", type=int, default=5000, help="communication steps per run")
    ap.add_argument("--repeat", type=int, default=5, help="best of N runs")
    ap.add_argument("--against", metavar="REF",
                    help="also time the FMUs built by git revision REF, alternating")
    ap.add_argument("--json", action="store_true", help="print the rows as JSON")
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory(prefix="dostep-baseline-") as tmp:
        for plant_id in args.plant or PLANT_IDS:
            try:
                baseline = (fmu_at_revision(plant_id, args.against, Path(tmp))
                            if args.against else None)
                rows.append(bench_plant(plant_id, args.steps, args.repeat, baseline))
            except Exception as exc:  # report the plant, time the others
                rows.append({"plant": plant_id, "error": f"{type(exc).__name__}: {exc}"})
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    against = f" {args.against + ' us':>10s} {'ratio':>6s}" if args.against else ""
    print(f"{'plant':26s} {'solver':>9s} {'step s':>9s} {'sub':>4s} {'in':>3s} {'out':>4s} "
          f"{'us/doStep':>10s} {'us/sub-step':>11s}{against}")
    for r in rows:
        if "error" in r:
            print(f"{r['plant']:26s} failed: {r['error']}")
            continue
        ratio = (f" {r['baseline_us_per_step']:10.2f} {r['ratio']:6.3f}" if "ratio" in r
                 else "")
        print(f"{r['plant']:26s} {r['method']:>9s} {r['solver_step_s']:9.3g} {r['substeps']:4d} "
              f"{r['inputs']:3d} {r['outputs']:4d} {r['us_per_step']:10.2f} "
              f"{r['us_per_substep']:11.3f}{ratio}")


if __name__ == "__main__":
    main()
