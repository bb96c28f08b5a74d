"""``flexcosim export-ssp SCENARIO -o LOOP.ssp``: the scenario's whole loop as an SSP 1.0 archive
(cosim.core.ssp.export_scenario)."""

from __future__ import annotations

from cosim.cli.command import Command


def _arguments(p) -> None:
    p.add_argument("scenario", metavar="SCENARIO", help="scenario file (TOML)")
    p.add_argument("-o", "--output", required=True, metavar="LOOP.ssp",
                   help="SSP archive to write (SystemStructure.ssd and every unit's FMU)")


def export_ssp(args) -> int:
    from cosim.core.ssp import export_scenario
    print(export_scenario(args.scenario, args.output))
    return 0


COMMANDS = [
    Command("export-ssp", "write a scenario's loop as an SSP 1.0 archive (every unit an FMU), "
            "for fmpy's simulate_ssp, libcosim and other SSP importers", export_ssp, _arguments,
            api="cosim.core.ssp.export_scenario"),
]
