"""Real-time factor of every experiment's closed loops, with full MCAP recording.

For each experiment file (default: all of ``experiments/``) and each of its variants: one warm-up
run, then the best of ``--repeat`` runs of the variant exactly as ``flexcosim experiment`` runs
it (cosim.analysis.runner.execute: build, reset, the loop, recording to an MCAP file, the
quantities), each over ``--stop-time`` simulated seconds (default: the variant's own stop time).
Printed per variant: simulated time, wall time, the real-time factor (simulated / wall; the
product's target is >= 100x) and, as the baseline measured in the same run, fmpy's
``simulate_fmu`` of the variant's plant FMU alone over the same time at the same step (output
every step, no controller): loop wall / bare-plant wall.

    .venv/bin/python tools/bench/experiments.py [FILE ...] [--stop-time S] [--repeat 2]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from fmpy import simulate_fmu

from cosim.analysis.experiment_run import variant_specs
from cosim.analysis.experiments import EXPERIMENTS_DIR, load_experiment
from cosim.analysis.runner import execute
from fmu_src.conventions import DEFAULT_STEP

TARGET = 100.0


def _plant_fmu(exp, variant: str) -> Path | None:
    """The first FMU unit of the variant (its plant), as a path."""
    for spec in exp.variants[variant]["units"].values():
        if "fmu" in spec:
            path = Path(spec["fmu"])
            return path if path.is_absolute() else exp.path.parent / path
    return None


def _bare_plant_wall(fmu: Path, stop: float, step: float, repeat: int) -> float:
    """Best wall time of fmpy's simulate_fmu of ``fmu`` alone; nan when the FMU cannot run
    without its loop (e.g. a plant whose state leaves its range with zero input)."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        try:
            simulate_fmu(str(fmu), stop_time=stop, step_size=step, output_interval=step,
                         fmi_type="CoSimulation")
        except Exception:
            return float("nan")
        best = min(best, time.perf_counter() - t0)
    return best


def bench_experiment(path: Path, stop_time: float | None, repeat: int) -> list[dict]:
    """One row per variant: variant, sim [s], wall [s], factor, bare-plant ratio, status."""
    exp = load_experiment(path)
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for spec in variant_specs(exp, Path(folder)):
            name = spec.labels["variant"]
            run = exp.variants[name]["run"]
            stop = stop_time if stop_time is not None else float(run["stop_time"])
            step = float(run.get("step", DEFAULT_STEP))
            spec.stop_time = stop
            execute(spec)  # warm-up: FMUs extracted and loaded, compiled units built
            walls, status = [], ""
            for _ in range(repeat):
                row = execute(spec)
                walls.append(row["wall_time"])
                status = row["status"] if row["status"] == "completed" else \
                    f"{row['status']}: {row['reason'][:60]}"
                os.remove(spec.output) if spec.output and os.path.exists(spec.output) else None
            wall = min(walls)
            fmu = _plant_fmu(exp, name)
            bare = _bare_plant_wall(fmu, stop, step, repeat) if fmu else float("nan")
            rows.append({"variant": name, "sim": stop, "wall": wall, "factor": stop / wall,
                         "vs_bare": wall / bare, "status": status})
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("files", nargs="*", type=Path,
                        help="experiment files (default: every file in experiments/)")
    parser.add_argument("--stop-time", type=float, default=None,
                        help="simulated seconds per run (default: each variant's stop time)")
    parser.add_argument("--repeat", type=int, default=2, help="timed runs per variant (best)")
    args = parser.parse_args(argv)
    files = args.files or sorted(Path(EXPERIMENTS_DIR).glob("*.toml"))
    print(f"load average {os.getloadavg()[0]:.2f}; full MCAP recording; best of {args.repeat}")
    print(f"{'experiment / variant':48} {'sim [s]':>8} {'wall [s]':>9} {'x real time':>11} "
          f"{'loop / bare plant':>17}  status")
    short = []
    for path in files:
        for r in bench_experiment(path, args.stop_time, args.repeat):
            label = f"{path.stem} / {r['variant']}"
            print(f"{label:48} {r['sim']:8.1f} {r['wall']:9.3f} {r['factor']:11.0f} "
                  f"{r['vs_bare']:17.2f}  {r['status']}")
            if r["factor"] < TARGET:
                short.append(label)
    print(f"target >= {TARGET:.0f}x real time: "
          + ("met by every variant" if not short else "missed by " + ", ".join(short)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
