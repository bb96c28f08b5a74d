"""Plant subcommands: plants, info, gen, lie, linearize. A PLANT is a registered plant id or
the path of a plant module (``./my_arm.py``)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys

from cosim.cli.command import CliError, Command, assignments
from fmu_src.conventions import DEFAULT_FMI_VERSION, FMI_VERSIONS, FMU_SUFFIX, fmi_version_number

PLANT_HELP = "a plant id (flexcosim plants) or the path of a plant module (./my_arm.py)"


def _fmi_version(text: str) -> int:
    try:
        return fmi_version_number(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _plant_argument(p) -> None:
    p.add_argument("plant", metavar="PLANT", help=PLANT_HELP)


def _json_argument(p) -> None:
    p.add_argument("--json", action="store_true", help="print JSON")


# --- plants --------------------------------------------------------------------------------
def plants(args) -> int:
    from fmu_src.plants import plant_description, plant_ids
    for pid in plant_ids():
        print(f"{pid:28s} {plant_description(pid)}")
    return 0


# --- info ----------------------------------------------------------------------------------
def _info_arguments(p) -> None:
    _plant_argument(p)
    _json_argument(p)


def info(args) -> int:
    from fmu_src.plants.info import plant_info
    info = plant_info(args.plant)
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    print(f"{info['plant']}: {info['description']}")
    print(f"solver: {info['solver']}")
    for section in ("states", "inputs", "disturbances", "outputs"):
        print(f"\n{section}:")
        for s in info[section]:
            print(f"  {s['name']:16s} [{s['unit']}] {s.get('description', '')}")
    print("\nparameters:")
    for p in info["parameters"]:
        print(f"  {p['name']:16s} = {p['value']:<12g} [{p['unit']}] {p['description']}"
              f" ({p['variability']}{_bounds(p)})")
    return 0


def _bounds(p: dict) -> str:
    parts = [f"> {p['greater_than']:g}"] if "greater_than" in p else []
    parts += [f">= {p['lower']:g}"] if "lower" in p else []
    parts += [f"<= {p['upper']:g}"] if "upper" in p else []
    return (", " + " and ".join(parts)) if parts else ""


# --- gen -----------------------------------------------------------------------------------
def _gen_arguments(p) -> None:
    p.add_argument("plant", nargs="?", metavar="PLANT", help=PLANT_HELP)
    p.add_argument("--all", action="store_true", help="every registered plant in every FMI "
                   "version (unless --fmi-version): DIR/fmi<v>/<plant>.fmu")
    p.add_argument("-o", "--output", required=True, help="FMU file to write (--all: folder)")
    p.add_argument("--fmi-version", type=_fmi_version, metavar="VERSION",
                   help=f"FMI version, one of {', '.join(FMI_VERSIONS)} or the major number "
                        f"(default {DEFAULT_FMI_VERSION}; --all: every version)")
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="parameter start value (repeatable)")


def gen(args) -> int:
    """One plant's FMU at FILE, or with --all every plant's in DIR/fmi<v>/ (a build failure of
    one plant is reported and the others are still built; exit 1)."""
    from fmu_src.export.cached import plant_fmu
    from fmu_src.plants import plant_ids
    if args.all == bool(args.plant):
        raise CliError("gen: give either a PLANT or --all")
    if not args.all:
        from fmu_src.parameter_check import ParameterRangeError, check_parameters
        values = assignments(args.set, "--set")
        try:
            check_parameters(values, args.plant)
        except ParameterRangeError as exc:
            raise CliError(f"--set {exc.key}: {exc}") from None
        print(plant_fmu(args.plant, values, output=args.output,
                        fmi_version=args.fmi_version or DEFAULT_FMI_VERSION))
        return 0
    if args.set:
        raise CliError("gen --all: --set applies to one plant; give a PLANT")
    versions = [args.fmi_version] if args.fmi_version else \
        [fmi_version_number(v) for v in FMI_VERSIONS]
    failed = []
    for plant in plant_ids():
        for version in versions:
            target = Path(args.output) / f"fmi{version}" / f"{plant}{FMU_SUFFIX}"
            try:
                print(plant_fmu(plant, output=target, fmi_version=version))
            except Exception as exc:  # report every plant that fails, build the others
                failed.append(plant)
                print(f"flexcosim: {plant} (FMI {version}) failed: {type(exc).__name__}: {exc}",
                      file=sys.stderr)
    return 1 if failed else 0


# --- lie and linearize ---------------------------------------------------------------------
def _operating_point(fn, *args):
    """``fn(*args)`` with a bad --state/--input named by its flag."""
    from fmu_src.model.reports import OperatingPointError
    try:
        return fn(*args)
    except OperatingPointError as exc:
        raise CliError(f"--{exc.argument} {exc.detail}") from None


def _lie_arguments(p) -> None:
    _plant_argument(p)
    p.add_argument("--output", action="append", metavar="NAME",
                   help="controlled output (repeatable; default the plant's)")
    p.add_argument("--state", action="append", metavar="NAME=VALUE",
                   help="evaluate b, A, det A, cond A at this state (others: initial state)")
    _json_argument(p)


def lie(args) -> int:
    from fmu_src.model.reports import lie_report
    state = assignments(args.state, "--state") if args.state else None
    rep = _operating_point(lie_report, args.plant, args.output, state)
    if args.json:
        print(json.dumps(rep, indent=2))
        return 0
    print(f"{rep['plant']}: controlled outputs {rep['outputs']}, controls {rep['controls']}")
    for i, name in enumerate(rep["outputs"]):
        sym, r = rep["symbolic"][name], rep["relative_degree"][i]
        print(f"\n{name}: relative degree {r}")
        for k, e in enumerate(sym["xi"]):
            print(f"  L_f^{k} {name} = {e}")
        print(f"  b = L_f^{r} {name} = {sym['b']}")
        for c, e in zip(rep["controls"], sym["A"]):
            print(f"  A[{name},{c}] = L_g_{c} L_f^{r - 1} {name} = {e}")
    if state is not None:
        print(f"\nat {rep['state']}:")
        print(f"  b(x) = {rep['drift']}")
        print(f"  A(x) = {rep['decoupling_matrix']}")
        print(f"  det A = {rep['determinant']}, cond A = {rep['condition_number']}")
    return 0


def _linearize_arguments(p) -> None:
    _plant_argument(p)
    p.add_argument("--state", action="append", metavar="NAME=VALUE",
                   help="operating state (others: the plant's initial state)")
    p.add_argument("--input", action="append", metavar="NAME=VALUE",
                   help="operating control input (others: 0)")
    _json_argument(p)


def linearize(args) -> int:
    import numpy as np
    from fmu_src.model.reports import linearization
    lin = _operating_point(linearization, args.plant, assignments(args.state, "--state"),
                           assignments(args.input, "--input"))
    if args.json:
        print(json.dumps(lin, indent=2))
        return 0
    print(f"{lin['plant']} linearized at x = {lin['state']}, u = {lin['input']}")
    print(f"states {lin['states']}, inputs {lin['inputs']}, outputs {lin['outputs']}")
    with np.printoptions(precision=6, suppress=True, linewidth=120):
        for key in "ABCD":
            print(f"{key} =\n{np.array(lin[key])}")
        print("poles [rad/s] =", np.array([complex(*p) for p in lin["poles"]]))
    return 0


COMMANDS = [
    Command("plants", "list the registered plant ids", plants,
            api="fmu_src.plants.plant_ids"),
    Command("info", "states, inputs, outputs and parameters of a plant", info, _info_arguments,
            api="fmu_src.plants.info.plant_info"),
    Command("gen", "build a plant FMU (co-simulation and model exchange)", gen, _gen_arguments,
            api="fmu_src.export.cached.plant_fmu"),
    Command("lie", "relative degrees and feedback-linearization terms", lie, _lie_arguments,
            api="fmu_src.model.reports.lie_report"),
    Command("linearize", "A, B, C, D at an operating point", linearize, _linearize_arguments,
            api="fmu_src.model.reports.linearization"),
]
