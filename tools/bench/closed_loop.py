"""Closed loop vs fmpy: examples/flexible_joint_pid.toml, 400 s at 2 ms (the compiled loop: plant
FMU, symbolic PID and sine stepped in C; full recording with the /scene topic at its default
50 Hz, and without the scene: scene_rate 0), against fmpy's simulate_fmu of the same plant FMU alone
(no controller, output_interval 2 ms), all measured in the same run, best of --repeat, the runs
interleaved. Prints s and µs per step of each and the speed-ups fmpy / closed loop, by CPU time
(the process's threads, the MCAP writer's included, and its children: what a run costs, whatever
share of a loaded machine it gets) and by wall time:

* with full MCAP recording (target >= 5x) and with recording off (target >= 10x), both through
  cosim.run (units built, reset and closed inside the timing) — and the same with
  ``loop = "python"`` (the Python-stepped master on the same compiled units);
* whole processes: ``flexcosim run SCENARIO --stop-time T -o F.mcap -q`` against
  ``fmpy simulate PLANT.fmu --stop-time T --output-interval 0.002 --output-file F.csv``
  (interpreter start, imports, FMU loading, writing the results included);
* the PID and sine reference of before the symbolic form (tools/bench/legacy_units.py, from git
  history) in place of the compiled ones, with and without recording (run_system on systems
  built beforehand), and the two units alone (output + advance per step, no master).

    .venv/bin/python tools/bench/closed_loop.py [--stop-time 400] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy import simulate_fmu

import cosim
from cosim.core.master import run_system
from cosim.core.scenario import load_scenario
from cosim.core.system import System
from fmu_src.conventions import DEFAULT_STEP
from fmu_src.export.cached import plant_fmu

sys.path.insert(0, str(Path(__file__).resolve().parent))
from legacy_units import legacy_unit  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "examples" / "flexible_joint_pid.toml"
STEP = DEFAULT_STEP


def _cpu() -> float:
    """CPU seconds of this process (every thread: the MCAP writer's too) and of its waited-for
    children: what a run costs, whatever share of a loaded machine it gets."""
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + children.ru_utime + children.ru_stime


def _best(runs: dict, repeat: int) -> tuple[dict, dict]:
    """Best wall time and best CPU time [s] of each of ``runs`` (name → function), the runs
    interleaved so that a slower phase of a shared machine hits all of them alike."""
    wall = {name: [] for name in runs}
    cpu = {name: [] for name in runs}
    for _ in range(repeat):
        for name, fn in runs.items():
            t0, c0 = time.perf_counter(), _cpu()
            fn()
            wall[name].append(time.perf_counter() - t0)
            cpu[name].append(_cpu() - c0)
    return ({name: min(ts) for name, ts in wall.items()},
            {name: min(ts) for name, ts in cpu.items()})


def _python_system(scenario) -> System:
    """The scenario's system with the PID and the reference as the Python units of before."""
    units = scenario.build_units()
    pid, ref = (scenario.units[n]["parameters"] for n in ("pid", "reference"))
    replace = {"pid": legacy_unit("controllers/pid.py", "PID")("pid", **pid),
               "reference": legacy_unit("cosim/library/references.py", "Sine")("reference",
                                                                               **ref)}
    return System([replace.get(u.name, u) for u in units], scenario.connections)


def _units_alone(pid, ref, steps: int) -> float:
    """Wall time of ``steps`` steps of reference → PID (measurement 0), outputs and advances,
    the PID's inputs in its own input buffer where it has one (as the System gathers them)."""
    pid.reset(0.0, STEP)
    ref.reset(0.0, STEP)
    u = getattr(pid, "input_buffer", None)
    u, none = (np.zeros(2) if u is None else u), np.zeros(0)
    u[:] = 0.0
    t0 = time.perf_counter()
    for k in range(steps):
        t = k * STEP
        u[0] = ref.output(t, none)[0]
        pid.output(t, u)
        ref.advance(t, STEP, none)
        pid.advance(t, STEP, u)
    return time.perf_counter() - t0


def _process(args: list) -> None:
    subprocess.run([sys.executable, *map(str, args)], check=True, stdout=subprocess.DEVNULL)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop-time", type=float, default=400.0)
    ap.add_argument("--repeat", type=int, default=3, help="best of N for each side")
    args = ap.parse_args()
    steps = int(round(args.stop_time / STEP))
    stop = args.stop_time
    fmu = plant_fmu("flexible_joint")
    scenario = load_scenario(SCENARIO)
    compiled, python = scenario.build_system(), _python_system(scenario)
    pid_c, ref_c = (compiled.by_name[n] for n in ("pid", "reference"))
    pid_p, ref_p = (python.by_name[n] for n in ("pid", "reference"))
    with tempfile.TemporaryDirectory() as tmp:
        out, csv = Path(tmp) / "run.mcap", Path(tmp) / "fmpy.csv"
        load = os.getloadavg()[0]
        walls, cpus = _best({
            "run": lambda: cosim.run(scenario, stop_time=stop, output=out),
            "run_plain": lambda: cosim.run(scenario, stop_time=stop, output=out, scene_rate=0),
            "run_bare": lambda: cosim.run(scenario, stop_time=stop, record=False),
            "run_py": lambda: cosim.run(scenario, stop_time=stop, output=out, loop="python"),
            "run_py_bare": lambda: cosim.run(scenario, stop_time=stop, record=False,
                                             loop="python"),
            "fmpy": lambda: simulate_fmu(str(fmu), stop_time=stop, output_interval=STEP),
            "process": lambda: _process(["-m", "cosim.cli", "run", SCENARIO, "--stop-time",
                                         stop, "-o", out, "-q"]),
            "process_fmpy": lambda: _process([
                "-c", "import sys; from fmpy.cli import main; sys.exit(main())", "simulate",
                fmu, "--stop-time", stop, "--output-interval", STEP, "--output-file", csv]),
            # both by run_system on systems built beforehand (construction untimed)
            "c_rec": lambda: run_system(compiled, stop, out, STEP),
            "p_rec": lambda: run_system(python, stop, out, STEP),
            "c_bare": lambda: run_system(compiled, stop, None, STEP),
            "p_bare": lambda: run_system(python, stop, None, STEP),
            "c_alone": lambda: _units_alone(pid_c, ref_c, steps),
            "p_alone": lambda: _units_alone(pid_p, ref_p, steps),
        }, args.repeat)
        size = out.stat().st_size
    print(f"{steps} steps of {STEP * 1e3:g} ms ({stop:g} s), best of {args.repeat}; load "
          f"average {load:.1f} before, {os.getloadavg()[0]:.1f} after, on {os.cpu_count()} "
          "CPUs")
    for clock, best in (("CPU time (process + children)", cpus), ("wall time", walls)):
        print(f"--- {clock}")
        _report(best, steps, size)


def _report(best: dict, steps: int, size: int) -> None:
    f = best["fmpy"]

    def us(seconds):
        return f"{seconds:.2f} s = {1e6 * seconds / steps:.2f} us/step"
    print(f"fmpy simulate_fmu (plant FMU alone):      {us(f)}")
    for name, what, target in (("run", f"recording ({size / 1e6:.1f} MB MCAP)", 5),
                               ("run_bare", "recording off", 10)):
        print(f"closed loop in C, {what}: {us(best[name])}; fmpy / closed loop "
              f"{f / best[name]:.2f}x (target >= {target}x)")
    print(f"closed loop in C, recording without the scene (scene_rate 0): "
          f"{us(best['run_plain'])}; scene on / off {best['run'] / best['run_plain']:.3f}")
    for name, c_name, what in (("run_py", "run", "recording"),
                               ("run_py_bare", "run_bare", "recording off")):
        print(f"closed loop in Python (loop = \"python\"), {what}: {us(best[name])}; "
              f"fmpy / closed loop {f / best[name]:.2f}x; the C loop "
              f"{best[name] / best[c_name]:.1f}x faster")
    print(f"whole process: flexcosim run {best['process']:.2f} s, fmpy simulate "
          f"{best['process_fmpy']:.2f} s; fmpy / flexcosim "
          f"{best['process_fmpy'] / best['process']:.2f}x")
    print("compiled PID + sine (symbolic units, loop in C) vs the Python units of before "
          "(loop in Python):")
    for what, c, p in (("loop with recording:   ", "c_rec", "p_rec"),
                       ("loop without recording:", "c_bare", "p_bare"),
                       ("the two units alone:   ", "c_alone", "p_alone")):
        print(f"  {what} compiled {us(best[c])}, Python {us(best[p])}, "
              f"ratio compiled / Python {best[c] / best[p]:.3f}")


if __name__ == "__main__":
    main()
