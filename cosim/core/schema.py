"""The keys of a scenario file and the settings of a run, declared once.

Each key is a :class:`cosim.core.params.Param` (type, bounds, default, unit, one-line doc).
The same declarations check a scenario (cosim.core.scenario), the arguments of
:func:`cosim.core.master.run_system` and :func:`cosim.run`, make the flags of
``flexcosim run`` (cosim.cli) and write the tables of ``docs/scenarios.md``
(``tools/gen_docs.py``), so none of these can disagree.
"""

from __future__ import annotations

import math

from cosim.core.me_solvers import SOLVERS
from cosim.core.params import Param, ParamError
from fmu_src.conventions import DEFAULT_FMI_VERSION, DEFAULT_STEP, FMI_VERSIONS

#: What a unit name (and so its MCAP topic ``/NAME`` and its protobuf message) may be.
IDENTIFIER = r"[A-Za-z_][A-Za-z0-9_]*"
MCAP_SUFFIX = ".mcap"
SCENARIO_SUFFIX = ".toml"

STOP_TIME = Param("stop_time", "float", doc="simulated time to run; a whole number of steps",
                  unit="s", lower=0.0)
STEP = Param("step", "float", DEFAULT_STEP, "communication step", "s", lower=0.0,
             lower_open=True)
OUTPUT = Param("output", "str", None, "MCAP file, relative to the current directory; the "
               "Foxglove layout goes next to it as `<stem>.layout.json`", nullable=True,
               nonempty=True, default_doc=f"<scenario stem>{MCAP_SUFFIX}")
SEED = Param("seed", "int", None, "run seed: each random unit without a `seed` parameter gets "
             "`derive_seed(seed, unit name)`", lower=0, nullable=True)
RECORD = Param("record", "strs", None, "what to record: `\"unit\"` (all its outputs), "
               "`\"unit.port\"`, `\"unit.prefix*\"`; one topic per selected unit",
               nullable=True, nonempty=True, default_doc="every output of every unit")
SCENE_RATE = Param("scene_rate", "float", 50.0, "rate of the `/scene` topic (Foxglove "
                   "SceneUpdate messages drawing each plant FMU that has a geometry, frame id "
                   "the unit's name, metres): one message every max(1, round(1 / (scene_rate "
                   "* step))) steps; 0: no scene", unit="Hz", lower=0.0)
#: The masters (cosim.core.master): feedthrough outputs at t in order, or a Jacobi exchange.
MASTERS = ("ordered", "jacobi")
MASTER = Param("master", "str", MASTERS[0], "`\"ordered\"`: at each step the outputs at t, "
               "feedthrough units in topological order (no delay across feedthrough); "
               "`\"jacobi\"`: every unit gets the outputs read after the previous step and its "
               "outputs are read after its step (one step of delay across feedthrough), as "
               "fmpy's `simulate_ssp` and libcosim (docs/architecture.md, masters); every unit "
               "at period 1",
               choices=MASTERS)
#: How the master steps: in C when every unit is compiled, or in Python.
LOOPS = ("auto", "python")
LOOP = Param("loop", "str", LOOPS[0], "`\"auto\"`: the loop runs in C when every unit is "
             "compiled (plant FMUs, symbolic units), else in Python; `\"python\"`: in Python "
             "always (the same trajectories, bit for bit; for comparison)", choices=LOOPS)
#: ``[run]`` of a scenario file; the API and ``flexcosim run`` override each.
RUN_KEYS = (STOP_TIME, STEP, OUTPUT, SEED, RECORD, SCENE_RATE, MASTER, LOOP)

REALTIME = Param("realtime", "float", None, "pace the run at this multiple of wall-clock speed",
                 lower=0.0, lower_open=True, nullable=True, default_doc="as fast as possible")
PORT = Param("port", "int", 8765, "port of the live Foxglove websocket on 127.0.0.1 (0: any "
             "free port)", lower=0, upper=65535)
#: Settings of a run that a scenario file does not hold (API arguments and CLI flags).
RUN_OPTIONS = (REALTIME, PORT)

UNIT_NAME = Param("NAME", "str", doc="unit name: its MCAP topic is `/NAME` and its protobuf "
                  "message `flexcosim.NAME`", pattern=IDENTIFIER)
PLANT = Param("plant", "str", None, "a plant: a registered plant id (`flexcosim plants`) or the "
              "path of a plant module (`./my_arm.py`, relative to the scenario file); its FMU "
              "is generated and cached by content", nullable=True, nonempty=True)
FMU = Param("fmu", "str", None, "an FMI 2.0 or 3.0 FMU file, co-simulation or model exchange "
            "(`interface`), relative to the scenario file", nullable=True, nonempty=True)
TYPE = Param("type", "str", None, "a Python unit: a registered unit type (`flexcosim units`) "
             "or `\"module:Class\"`", nullable=True, nonempty=True)
PARAMETERS = Param("parameters", "table", {}, "for FMUs: parameter start values by variable "
                   "name (numbers); for Python units: the unit type's parameters")
OPTIONS = Param("options", "table", {}, "build options of a `plant`: keyword arguments of its "
                "module's `build`")
FMI_VERSION = Param("fmi_version", "str", DEFAULT_FMI_VERSION, "FMI version of a `plant`'s FMU "
                    "(an `fmu` file's is read from the file)", choices=FMI_VERSIONS)
GEOMETRY_OUTPUTS = Param("geometry_outputs", "bool", False, "a `plant`'s geometry as FMU "
                         "outputs too, `geometry.<part>.x<i>`, `.y<i>`, `.z<i>` [m]")
PERIOD = Param("period", "int", 1, "the unit samples every `period` steps and holds its outputs "
               "in between", unit="steps", lower=1)
#: How an `fmu` unit runs its FMU: co-simulation or model exchange (cosim.core.fmu_me).
INTERFACES = ("cs", "me")
INTERFACE = Param("interface", "str", None, "how an `fmu` or `plant` FMU runs when it has both "
                  "interfaces (plant FMUs do): "
                  "`\"cs\"` (co-simulation: the FMU steps itself) or `\"me\"` (model "
                  "exchange: the master integrates it with `solver`; docs/model_exchange.md)",
                  choices=INTERFACES, nullable=True,
                  default_doc="`\"cs\"` if the FMU has co-simulation, else `\"me\"`")
SOLVER = Param("solver", "str", SOLVERS[0], "integrator of a model-exchange unit: `\"cvode\"` "
               "(SUNDIALS CVODE, BDF, through fmpy; stiff or not) or a scipy.integrate method "
               "(`RK45`, `DOP853`: explicit Runge-Kutta; `BDF`, `Radau`: implicit, for stiff "
               "models)",
               choices=SOLVERS)
RTOL = Param("rtol", "float", 1e-5, "relative tolerance of a model-exchange unit's solver",
             lower=0.0, lower_open=True)
ATOL = Param("atol", "float", None, "absolute tolerance of every state of a model-exchange "
             "unit", lower=0.0, lower_open=True, nullable=True,
             default_doc="each state's nominal value × `rtol` (as fmpy)")
MAX_STEP = Param("max_step", "float", None, "largest internal step of a model-exchange unit's "
                 "solver", "s", lower=0.0, lower_open=True, nullable=True,
                 default_doc="unbounded (fmpy's `simulate_fmu` uses stop time / 50)")
#: The keys of a model-exchange unit's solver (keyword arguments of ModelExchangeUnit).
SOLVER_KEYS = (SOLVER, RTOL, ATOL, MAX_STEP)
#: The unit kinds, exactly one per unit, and the keys each kind accepts besides.
UNIT_KINDS = (PLANT, FMU, TYPE)
UNIT_KEYS = UNIT_KINDS + (PARAMETERS, OPTIONS, FMI_VERSION, GEOMETRY_OUTPUTS, PERIOD,
                          INTERFACE) + SOLVER_KEYS
PLANT_ONLY = ("options", "fmi_version", "geometry_outputs")
#: The keys of every FMU unit (a `plant`'s FMU has both interfaces too).
FMU_KEYS = ("interface",) + tuple(p.name for p in SOLVER_KEYS)

FMU_PARAMETER = Param("value", "float", doc="an FMU parameter's start value (a Boolean "
                      "parameter's: true/false; an integer's or enumeration's: whole and in "
                      "the type's range, cosim.core.port_types.check_value)")

SOURCE = Param("from", "str", doc="source output `\"unit.port\"`", nonempty=True)
TARGET = Param("to", "str", doc="target input `\"unit.port\"`", nonempty=True)
GAIN = Param("gain", "float", 1.0, "the target receives gain · source + offset")
OFFSET = Param("offset", "float", 0.0, "added after the gain")
CONVERT = Param("convert", "bool", False, "convert the value to the target input's type where "
                "that is not lossless (docs/architecture.md, typed ports): to an integer or "
                "enumeration rounded to the nearest (ties to even), an error when out of the "
                "type's range; to a Boolean non-zero → true; to float32 the nearest float32. "
                "Needed for a narrowing connection (float64 → int32: a Python unit into an FMU's "
                "Integer input) and for a gain/offset into an input that is not float64")
#: A connection written as a table.
CONNECTION_KEYS = (SOURCE, TARGET, GAIN, OFFSET, CONVERT)

#: The top level of a scenario file.
TOP_KEYS = (Param("connections", "list", [], "connections, `\"unit.port -> unit.port\"` or "
                  "tables"),
            Param("run", "table", {}, "run settings"),
            Param("units", "table", {}, "one table per unit, `[units.NAME]`; at least one"))


def step_count(stop_time: float, step: float) -> int:
    """The number of steps of ``step`` in ``stop_time`` (both checked: :data:`STOP_TIME`,
    :data:`STEP`); ParamError naming ``stop_time`` if it is not a whole number of steps."""
    stop_time, step = STOP_TIME.check(stop_time), STEP.check(step)
    ratio = stop_time / step
    n = round(ratio) if math.isfinite(ratio) else -1
    if n < 0 or abs(n * step - stop_time) > 1e-9 * max(1.0, stop_time):
        raise ParamError("stop_time", f"{stop_time!r} s is not a whole number of steps of "
                                      f"{step!r} s")
    return int(n)
