"""Run subcommands: run (a scenario to MCAP) and validate (an FMU)."""

from __future__ import annotations

import sys

from cosim.cli.command import EXIT_FAILED, EXIT_SIGNAL, CliError, Command, param_argument
from cosim.core import schema


def _run_arguments(p) -> None:
    p.add_argument("scenario", metavar="SCENARIO", help="scenario file (TOML)")
    for param, flags in ((schema.OUTPUT, ("-o", "--output")), (schema.STOP_TIME, ()),
                         (schema.STEP, ()), (schema.SEED, ()), (schema.SCENE_RATE, ()),
                         (schema.MASTER, ()), (schema.LOOP, ())):
        param_argument(p, param, *flags, default_text=f"the scenario's run.{param.name}")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    p.add_argument("--live", action="store_true",
                   help="serve the run to Foxglove over a websocket on 127.0.0.1")
    param_argument(p, schema.PORT, default=schema.PORT.default)
    param_argument(p, schema.REALTIME, nargs="?", const=1.0, metavar="FACTOR",
                   default_text="as fast as possible; FACTOR 1 if the flag has no value")


def run(args) -> int:
    from cosim.core.run import run
    from cosim.core.scenario import load_scenario
    scenario = load_scenario(args.scenario)  # bad input fails before a server starts
    live = None
    if args.live:
        from cosim.recording.live import LiveServer
        try:
            live = LiveServer(port=args.port)
        except Exception as exc:  # the SDK raises its own error types for a busy port
            raise CliError(f"--live: cannot serve on 127.0.0.1:{args.port}: {exc}") from None
        print(f"live: {live.url} (Foxglove: Open connection → Foxglove WebSocket)", flush=True)
    try:
        result = run(scenario, stop_time=args.stop_time, output=args.output, step=args.step,
                     seed=args.seed, realtime=args.realtime, live=live,
                     scene_rate=args.scene_rate, master=args.master, loop=args.loop,
                     progress=not args.quiet and sys.stderr.isatty())
    finally:
        if live is not None:
            live.close()
    _summary(result)
    if result.status in ("completed", "terminated"):
        return 0
    return EXIT_SIGNAL + result.signal if result.signal else EXIT_FAILED


def _summary(result) -> None:
    from cosim.recording.reader import read_arrays
    for warning in result.warnings:
        print(f"warning: {warning}")
    print(f"{result.status}: {result.reason}")
    print(f"{result.steps} steps of {result.step * 1e3:g} ms in {result.wall_time:.2f} s "
          f"({result.us_per_step:.2f} us/step, loop in {result.loop}: {result.loop_reason}) "
          f"-> {result.output}")
    try:
        arrays = read_arrays(result.output)
    except ValueError as exc:  # a port named like a time column: values are in the file
        print(f"  (final values not shown: {exc})")
        return
    for unit, columns in arrays.items():
        ports = [p for p in columns if p not in ("t", "k")]
        if not len(columns["t"]):
            print(f"  {unit:12s} no samples")
            continue
        values = ", ".join(f"{p}={columns[p][-1]:.4g}" for p in ports[:6])
        more = f" (+{len(ports) - 6} more)" if len(ports) > 6 else ""
        print(f"  {unit:12s} final: {values}{more}")


def validate(args) -> int:
    from cosim.core.validation import SMOKE_STEPS, validate
    from fmu_src.conventions import DEFAULT_STEP
    problems = validate(args.fmu)
    for p in problems:
        print(p)
    if problems:
        print(f"{args.fmu}: {len(problems)} problem(s)", file=sys.stderr)
        return 1
    print(f"{args.fmu}: valid (fmpy validation clean, {SMOKE_STEPS} steps of "
          f"{DEFAULT_STEP * 1e3:g} ms OK)")
    return 0


COMMANDS = [
    Command("run", "run a scenario file, recording to MCAP", run, _run_arguments,
            api="cosim.run"),
    Command("validate", "validate an FMU (fmpy) and smoke-test it", validate,
            lambda p: p.add_argument("fmu", metavar="FILE.fmu"),
            api="cosim.core.validation.validate"),
]
