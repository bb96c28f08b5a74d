"""``flexcosim gen-controller TYPE -o FILE [--set NAME=VALUE ...] [--fmi-version 2|3]``: the
co-simulation FMU of a symbolic unit type (controllers.compiled.controller_fmu)."""

from __future__ import annotations

from cosim.cli.command import CliError, Command
from cosim.cli.plants import _fmi_version  # the one --fmi-version check of the FMU builders
from fmu_src.conventions import DEFAULT_FMI_VERSION, FMI_VERSIONS


def _arguments(p) -> None:
    p.add_argument("type", metavar="TYPE", help="a symbolic unit type (flexcosim units), e.g. pid")
    p.add_argument("-o", "--output", required=True, help="FMU file to write")
    p.add_argument("--fmi-version", type=_fmi_version, metavar="VERSION",
                   help=f"FMI version, one of {', '.join(FMI_VERSIONS)} or the major number "
                        f"(default {DEFAULT_FMI_VERSION})")
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="parameter value as a TOML value (1.5, \"rad\", [\"q\", \"qm\"]), "
                        "repeatable; Ts=... sets the sample period [s] (default 0.002)")


def values(items: list[str] | None) -> dict:
    """--set NAME=VALUE items; VALUE as a TOML value, or else the text itself."""
    import tomllib
    out = {}
    for item in items or []:
        name, eq, value = item.partition("=")
        if not eq or not name.strip():
            raise CliError(f"--set {item!r}: expected NAME=VALUE")
        try:
            out[name.strip()] = tomllib.loads(f"v = {value}")["v"]
        except tomllib.TOMLDecodeError:
            out[name.strip()] = value
    return out


def gen_controller(args) -> int:
    from controllers.compiled import controller_fmu
    print(controller_fmu(args.type, values(args.set), args.output,
                         args.fmi_version or DEFAULT_FMI_VERSION))
    return 0


COMMANDS = [
    Command("gen-controller", "build the co-simulation FMU of a symbolic unit type "
            "(controller, reference, disturbance, sensor, actuator)", gen_controller,
            _arguments, api="controllers.compiled.controller_fmu"),
]
