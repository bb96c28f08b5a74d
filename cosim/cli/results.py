"""Subcommands on a recorded run: export (CSV or Parquet tables), report (plots, metrics),
animate (the robot moving beside its signals) and recover (the file of a killed run made a
standard MCAP file)."""

from __future__ import annotations

import sys

from cosim.cli.command import Command, param_argument


def _warn_damage(path, damage) -> None:
    """One warning line per damaged part of a recording that was read around it."""
    for part in damage:
        print(f"flexcosim: warning: {path}: damaged {part}; read the intact parts",
              file=sys.stderr)


def _export_arguments(p) -> None:
    p.add_argument("mcap", metavar="RUN.mcap")
    fmt = p.add_mutually_exclusive_group(required=True)
    fmt.add_argument("--csv", metavar="DIR", help="one CSV table per unit in DIR")
    fmt.add_argument("--parquet", metavar="DIR", help="one Parquet table per unit in DIR")


def export(args) -> int:
    from cosim.analysis.export import export
    fmt, folder = ("csv", args.csv) if args.csv else ("parquet", args.parquet)
    damage = []
    files = export(args.mcap, folder, fmt, damage=damage)
    _warn_damage(args.mcap, damage)
    print(f"{len(files)} files in {folder}: " + ", ".join(f.name for f in files))
    return 0


def _report_arguments(p) -> None:
    p.add_argument("mcap", metavar="RUN.mcap")
    p.add_argument("-o", "--output", metavar="DIR",
                   help="folder (default: <name>_report next to the file)")
    p.add_argument("--animate", action="store_true",
                   help="add animation.gif, the robot beside its signals (flexcosim animate)")


def report(args) -> int:
    from cosim.analysis.report import report
    damage = []
    out = report(args.mcap, args.output, damage=damage, animate=args.animate)
    _warn_damage(args.mcap, damage)
    print(out)
    return 0


def _animate_arguments(p) -> None:
    from cosim.analysis import animate
    p.add_argument("mcap", metavar="RUN.mcap")
    p.add_argument("-o", "--output", metavar="FILE",
                   help="FILE.gif, FILE.mp4 (needs ffmpeg) or, with --time, FILE.png "
                        "(default: <name>.gif next to the recording)")
    for param in (animate.SPEED, animate.FPS, animate.EXAGGERATE):
        param_argument(p, param, default=param.default)
    param_argument(p, animate.TIME, default_text="none: an animation")


def animate(args) -> int:
    from cosim.analysis.animate import animate
    damage = []
    out = animate(args.mcap, args.output, args.speed, args.exaggerate, args.fps, args.time,
                  damage=damage)
    _warn_damage(args.mcap, damage)
    print(out)
    return 0


def _recover_arguments(p) -> None:
    p.add_argument("file", metavar="FILE.partial")
    p.add_argument("-o", "--output", metavar="FILE.mcap",
                   help="file to write (default: FILE without .partial)")


def recover(args) -> int:
    from cosim.recording.recover import recover
    result = recover(args.file, args.output)
    _warn_damage(args.file, result.damage)
    print(f"{result.output}: {result.steps} steps recovered (t = 0…{result.t_end:g} s)"
          + ("; the chunk being written when the run ended was incomplete and is dropped"
             if result.cut_short else ""))
    return 0


COMMANDS = [
    Command("export", "a recorded run as CSV or Parquet tables, one per unit", export,
            _export_arguments, api="cosim.analysis.export.export"),
    Command("report", "PNG plots and a Markdown metrics table of a run", report,
            _report_arguments, api="cosim.analysis.report.report"),
    Command("animate", "the robot of a run moving beside its signals (GIF, MP4 or PNG)",
            animate, _animate_arguments, api="cosim.analysis.animate.animate"),
    Command("recover", "make the file of a killed run a standard MCAP file", recover,
            _recover_arguments, api="cosim.recording.recover.recover"),
]
