"""How the plants' cost grows with the model: modes, sections, instances.

Three tables, each with ratios against a baseline measured in the same run:

* **size**: for the flexible link with 1..8 modes (``modes`` build option), the continuum robot
  and the serial flexible-joint arm (fixed sizes: neither takes a count): derive, generate (C)
  and gcc time, the generated C size, then CPU µs per 2 ms doStep through ``FmuUnit.advance``
  (best of ``--repeat``), the embedded solver's settings, and the accuracy of the run: worst
  output's max |FMU − ref| / max |ref| against scipy Radau (rtol 1e-10) of the same equations with
  the same held inputs (tests/zoh.py). The ratio column is µs/doStep over the 2-mode link's.
* **instances**: N = 1, 10, 100 instances of the 2-mode link in one process, all stepped each
  2 ms, as ``FmuUnit``s (sharing one extraction and library, cosim.core.fmu_extraction) and as N
  instances of one loaded library (fmpy's FMU2Slave); the ratio is the time of N over N × the
  time of one, per kind.

``--baseline CHECKOUT`` (e.g. ``/work/main``) also measures every size row with the generator
and runtime of another checkout, in a subprocess whose ``PYTHONPATH`` starts with it (the
same inputs, reference and settings), and prints its generate/gcc times, C size, µs/doStep
and error beside this one's; ``x us`` is its µs/doStep over this checkout's.

``--set NAME=VALUE`` sets an FMU parameter on every instance (e.g. ``solver.tolerance=0`` for
the fixed-step solver). Inputs: V = 6 sign(sin 2.5t + 0.3) cos t, τ_d = 2e-3 sin 3t, held over
0.1 s blocks (tests/test_flexible_link.py); other plants 0.1 sin(2t + i) on input i.

    .venv/bin/python tools/bench/scaling.py [--modes 1 2 4 6 8] [--seconds 0.5] [--repeat 3]
                                            [--instances 1 10 100] [--set NAME=VALUE ...]
                                            [--baseline CHECKOUT]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
from pathlib import Path
import subprocess
import sys
import tempfile
import time

import numpy as np

from cosim.core.fmu_unit import FmuUnit
from fmu_src.conventions import DEFAULT_STEP
from fmu_src.export.build import binary_path, compile_binary, exported_model, stage_fmu, zip_fmu
from fmu_src.plants import load_plant

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests"))
from zoh import radau_outputs, relative_errors  # noqa: E402  (the tests' scipy reference)

DT = DEFAULT_STEP
HOLD = 50  # steps per input block


def inputs_for(plant_id: str, n_inputs: int, steps: int) -> np.ndarray:
    """(steps, n_inputs) inputs, piecewise constant over HOLD steps."""
    t = (np.arange(steps) // HOLD) * HOLD * DT
    if plant_id == "flexible_link":
        return np.column_stack([6.0 * np.sign(np.sin(2.5 * t) + 0.3) * np.cos(t),
                                2e-3 * np.sin(3 * t)])
    return np.column_stack([0.1 * np.sin(2.0 * t + i) for i in range(n_inputs)])


def build_timed(plant_id: str, options: dict, directory: Path) -> tuple[Path, dict]:
    """The FMU of the plant (no cache) and its build phases in s: derive, generate, gcc."""
    t0 = time.perf_counter()
    model = load_plant(plant_id, **options)
    t1 = time.perf_counter()
    exported = exported_model(model)
    root = directory / "root"
    stage_fmu(exported, root)
    t2 = time.perf_counter()
    compile_binary(root / "sources", binary_path(root, exported.name, 2))
    t3 = time.perf_counter()
    path = zip_fmu(root, directory / f"{plant_id}.fmu")
    c_kb = (root / "sources" / "plant_casadi.c").stat().st_size / 1024
    return path, {"model": model, "derive_s": t1 - t0, "generate_s": t2 - t1,
                  "gcc_s": t3 - t2, "c_kb": c_kb}


def baseline_row(checkout: Path, case: tuple, steps: int, repeat: int, settings: dict) -> dict:
    """:func:`size_row` with the fmu_src of ``checkout``: a subprocess running this script with
    ``--row`` and ``PYTHONPATH`` starting with ``checkout``."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(checkout), *filter(None, [os.environ.get("PYTHONPATH")])]))
    out = subprocess.run([sys.executable, __file__, "--row", json.dumps(
        [case, steps, repeat, settings])], env=env, capture_output=True, text=True)
    if out.returncode:
        raise SystemExit(f"scaling.py: the baseline {checkout} failed on {case[0]}:\n"
                         f"{out.stderr[-2000:]}")
    return json.loads(out.stdout.splitlines()[-1])


def print_row(arguments: str) -> None:
    """One JSON line: :func:`size_row` of ``[case, steps, repeat, settings]`` (JSON), with
    the folder of the fmu_src it used."""
    import fmu_src
    case, steps, repeat, settings = json.loads(arguments)
    row = size_row(*case, steps, repeat, settings)
    print(json.dumps(dict(row, source=str(Path(fmu_src.__file__).parent))))


def run_units(units: list[FmuUnit], inputs: np.ndarray, keep: list[int] | None = None):
    """CPU seconds to step every unit over ``inputs`` from a fresh initialization, and the
    first unit's outputs ``keep`` at t = 0 and after each step."""
    for unit in units:
        unit.reset(0.0, DT)
    ys = [units[0].output(0.0, None)[keep].copy()] if keep else []
    t0 = time.process_time()
    for k, u in enumerate(inputs):
        for unit in units:
            unit.advance(k * DT, DT, u)
        if keep:
            ys.append(units[0].y[keep].copy())
    return time.process_time() - t0, np.array(ys)


def size_row(label: str, plant_id: str, options: dict, steps: int, repeat: int,
             settings: dict) -> dict:
    with tempfile.TemporaryDirectory(prefix="scaling-") as tmp:
        path, row = build_timed(plant_id, options, Path(tmp))
        model = row.pop("model")
        unit = FmuUnit("plant", path, settings)
        try:
            inputs = inputs_for(plant_id, len(unit.inputs), steps)
            names = [o.signal.name for o in model.outputs]
            keep = [unit.outputs.index(n) for n in names]
            best, ys = math.inf, None
            for _ in range(repeat):
                seconds, y = run_units([unit], inputs, keep)
                best, ys = min(best, seconds), y if ys is None else ys
            advisories = len(unit.advisories)
        finally:
            unit.close()
    ref = radau_outputs(model, inputs, names, HOLD, atol=1e-14)
    moving = np.abs(ref).max(axis=0) > 0  # an output that stays 0 has no relative error
    err = np.where(moving, relative_errors(ys, np.where(moving, ref, 1.0)), 0.0)
    worst = int(np.argmax(err))
    row.update(label=label, nx=model.nx, method=model.solver["method"],
               step=model.solver["step"], us=1e6 * best / steps, error=float(err[worst]),
               worst=names[worst], advisories=advisories)
    return row


def shared_library_seconds(path: Path, n: int, inputs: np.ndarray, settings: dict) -> float:
    """CPU seconds for n instances of one extracted FMU (one loaded library, its code shared)
    stepped through fmpy's FMU2Slave, set inputs / doStep / get every output per step."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(str(path))
    folder = extract(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    ins = [v.valueReference for v in md.modelVariables if v.causality == "input"]
    outs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    fmus = [FMU2Slave(guid=md.guid, unzipDirectory=folder,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=f"i{k}")
            for k in range(n)]
    try:
        for fmu in fmus:
            fmu.instantiate()
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            if settings:
                fmu.setReal([vr[k] for k in settings], list(settings.values()))
            fmu.exitInitializationMode()
        rows = [list(map(float, u)) for u in inputs]
        t0 = time.process_time()
        for k, u in enumerate(rows):
            for fmu in fmus:
                fmu.setReal(ins, u)
                fmu.doStep(k * DT, DT)
                fmu.getReal(outs)
        return time.process_time() - t0
    finally:
        for fmu in fmus:
            fmu.terminate()
            fmu.freeInstance()
        shutil.rmtree(folder, ignore_errors=True)


def instances_rows(counts: list[int], steps: int, repeat: int, settings: dict) -> list[dict]:
    """µs per 2 ms step of all n instances: FmuUnit (each unit extracts and loads its own copy
    of the FMU) and n instances of one loaded library (fmpy)."""
    with tempfile.TemporaryDirectory(prefix="scaling-") as tmp:
        path, _ = build_timed("flexible_link", {}, Path(tmp))
        inputs = inputs_for("flexible_link", 2, steps)
        rows = []
        for n in counts:
            units = [FmuUnit(f"plant{i}", path, settings) for i in range(n)]
            try:
                best = min(run_units(units, inputs)[0] for _ in range(repeat))
            finally:
                for unit in units:
                    unit.close()
            shared = min(shared_library_seconds(path, n, inputs, settings)
                         for _ in range(repeat))
            rows.append({"n": n, "us": 1e6 * best / steps, "shared_us": 1e6 * shared / steps})
    return rows


def _baseline_columns(row: dict) -> str:
    """The baseline's columns of a size row; ``x us``: its µs/step over this one's."""
    base = row["base"]
    if base is None:
        return ""
    return (f" |       {base['generate_s']:6.2f} {base['gcc_s']:6.2f} {base['c_kb']:7.0f} "
            f"{base['us']:9.1f} {base['error']:8.1e} {base['us'] / row['us']:6.2f}")


def parse_settings(pairs: list[str]) -> dict[str, float]:
    out = {}
    for pair in pairs:
        name, sep, value = pair.partition("=")
        if not sep:
            raise SystemExit(f"scaling.py: --set expects NAME=VALUE, got {pair!r}")
        out[name] = float(value)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--modes", type=int, nargs="+", default=[1, 2, 3, 4, 5, 6, 7, 8])
    ap.add_argument("--seconds", type=float, default=0.5, help="simulated time per run")
    ap.add_argument("--repeat", type=int, default=3, help="best of N runs")
    ap.add_argument("--instances", type=int, nargs="*", default=[1, 10, 100])
    ap.add_argument("--no-others", action="store_true",
                    help="only the flexible link (no continuum robot, serial arm)")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="FMU parameter for every instance (repeatable)")
    ap.add_argument("--baseline", type=Path, metavar="CHECKOUT",
                    help="also measure each size row with this checkout's generator and "
                         "runtime (e.g. /work/main) and print it beside, with the ratios")
    ap.add_argument("--row", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.row:
        print_row(args.row)
        return
    settings = parse_settings(args.set)
    steps = int(round(args.seconds / DT))
    cases = [(f"flexible_link modes={m}", "flexible_link", {"modes": m}) for m in args.modes]
    if not args.no_others:
        cases += [("continuum_robot (3 sections)", "continuum_robot", {}),
                  ("serial_flexible_joint", "serial_flexible_joint", {})]
    if 2 not in args.modes:
        cases.insert(0, ("flexible_link modes=2", "flexible_link", {"modes": 2}))
    print(f"size: {steps} steps of {DT * 1e3:g} ms, best of {args.repeat}; settings {settings}")
    print(f"{'model':30s} {'nx':>3s} {'solver':>9s} {'step s':>9s} {'derive':>7s} {'gen':>6s} "
          f"{'gcc':>6s} {'C kB':>7s} {'us/step':>9s} {'ratio':>6s} {'error':>8s} worst  adv"
          + (f" | base: {'gen':>6s} {'gcc':>6s} {'C kB':>7s} {'us/step':>9s} {'error':>8s}"
             f" {'x us':>6s}" if args.baseline else ""))
    rows = [size_row(label, pid, opt, steps, args.repeat, settings) for label, pid, opt in cases]
    for r, case in zip(rows, cases):
        r["base"] = (baseline_row(args.baseline, case, steps, args.repeat, settings)
                     if args.baseline else None)
    base = next(r["us"] for r in rows if r["label"] == "flexible_link modes=2")
    for r in rows:
        print(f"{r['label']:30s} {r['nx']:3d} {r['method']:>9s} {r['step']:9.3g} "
              f"{r['derive_s']:7.2f} {r['generate_s']:6.2f} {r['gcc_s']:6.2f} {r['c_kb']:7.0f} "
              f"{r['us']:9.1f} {r['us'] / base:6.2f} {r['error']:8.1e} {r['worst']} "
              f"{r['advisories']}" + _baseline_columns(r))
    if args.instances:
        rows = instances_rows(args.instances, steps, args.repeat, settings)
        one = next(r for r in rows if r["n"] == 1) if any(r["n"] == 1 for r in rows) else None
        print(f"\ninstances of flexible_link (2 modes) in one process, {steps} steps each: "
              "FmuUnit (one shared extraction) | fmpy's FMU2Slave, one library for all")
        print(f"{'N':>4s} {'us/step':>10s} {'us/inst':>8s} {'ratio':>6s} | {'us/step':>10s} "
              f"{'us/inst':>8s} {'ratio':>6s}   (ratio: time of N / (N x time of 1))")
        for r in rows:
            ratio = (f"{r['us'] / (r['n'] * one['us']):6.2f}" if one else f"{'':6s}")
            shared = (f"{r['shared_us'] / (r['n'] * one['shared_us']):6.2f}" if one
                      else f"{'':6s}")
            print(f"{r['n']:4d} {r['us']:10.1f} {r['us'] / r['n']:8.2f} {ratio} | "
                  f"{r['shared_us']:10.1f} {r['shared_us'] / r['n']:8.2f} {shared}")


if __name__ == "__main__":
    main()
