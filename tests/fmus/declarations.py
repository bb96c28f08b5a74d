"""The test FMUs' variables, declared once: build.py writes both the C value references and
modelDescription.xml from these, so they cannot disagree.

Value references are the declaration order (``time`` is 0), the same in FMI 2 and FMI 3; a
variable of a type FMI 2 lacks exists only in the FMI 3 FMU, its value reference unused in FMI 2.
"""

from __future__ import annotations

from dataclasses import dataclass, field

#: FMI 3 type name → FMI 2 element (None: not in FMI 2).
FMI2_TYPES = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean",
              "Enumeration": "Enumeration"}
#: Every FMI 3 type the framework stores (the C VarType order).
FMI3_TYPES = ("Float64", "Float32", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32",
              "Int64", "UInt64", "Boolean", "Enumeration", "Binary")


@dataclass(frozen=True)
class Variable:
    """One model variable. ``start`` None: calculated (outputs, locals); ``derivative_of``: the
    state this variable is the derivative of; ``depends_on``: an output's ModelStructure
    dependencies (names; None: not declared, i.e. all). Binary starts are ``bytes``."""

    name: str
    type: str
    causality: str
    variability: str
    start: object = None
    description: str = ""
    derivative_of: str | None = None
    depends_on: tuple[str, ...] | None = None

    @property
    def c_name(self) -> str:
        """The identifier in C: ``der(h)`` → ``der_h``."""
        return "".join(c if c.isalnum() else "_" for c in self.name).strip("_")

    def in_version(self, fmi_version: int) -> bool:
        return fmi_version == 3 or self.type in FMI2_TYPES


@dataclass(frozen=True)
class TestModel:
    """A model: its C file is ``models/<name>.c``. ``event_indicators``: names of the local
    Float64 variables holding them; ``solver_step``: the co-simulation forward-Euler step (s);
    ``enumerations``: {type name: ((item, value), ...)}; ``stop_time``/``step``: the default
    experiment (s)."""

    name: str
    description: str
    variables: tuple[Variable, ...]
    event_indicators: tuple[str, ...] = ()
    solver_step: float = 1e-3
    enumerations: dict = field(default_factory=dict)
    stop_time: float = 3.0
    step: float = 0.01

    def __post_init__(self):
        time = Variable("time", "Float64", "independent", "continuous", description="time, s")
        object.__setattr__(self, "variables", (time, *self.variables))

    def value_reference(self, name: str) -> int:
        return next(i for i, v in enumerate(self.variables) if v.name == name)

    def variables_of(self, fmi_version: int) -> list[tuple[int, Variable]]:
        """(value reference, variable) of the variables FMI ``fmi_version`` declares."""
        return [(vr, v) for vr, v in enumerate(self.variables) if v.in_version(fmi_version)]

    def states(self, fmi_version: int) -> list[tuple[Variable, Variable]]:
        """(state, derivative) pairs in state order."""
        by_name = {v.name: v for v in self.variables}
        return [(by_name[v.derivative_of], v) for _, v in self.variables_of(fmi_version)
                if v.derivative_of]


def _real(name, causality, variability="continuous", start=None, description="", **kw):
    return Variable(name, "Float64", causality, variability, start, description, **kw)


BOUNCING_BALL = TestModel(
    "bouncing_ball", "A ball bouncing on the ground: state event h <= 0 gives v := -e v.",
    (
        _real("h", "output", start=1.0, description="height, m"),
        _real("der(h)", "local", derivative_of="h", description="vertical speed, m/s"),
        _real("v", "output", start=0.0, description="vertical velocity, m/s"),
        _real("der(v)", "local", derivative_of="v", description="acceleration, m/s2"),
        _real("g", "parameter", "fixed", 9.81, "gravity, m/s2"),
        _real("e", "parameter", "fixed", 0.7, "coefficient of restitution, 1"),
        _real("v_min", "parameter", "fixed", 0.1, "below this bounce speed the ball rests, m/s"),
        _real("impact_indicator", "local", description="event indicator: h (1 at rest), m"),
        Variable("stop_at_rest", "Boolean", "parameter", "fixed", False,
                 "end the simulation (terminateSimulation) when the ball comes to rest"),
    ),
    event_indicators=("impact_indicator",))

STAIR = TestModel(
    "stair", "A counter of whole seconds, incremented by a time event every 1 s.",
    (Variable("counter", "Int32", "output", "discrete", 0, "floor(time / 1 s)"),
     Variable("last", "Int32", "parameter", "fixed", 0,
              "the count at which the model ends the simulation (0: never)")),
    stop_time=10.0, step=0.1)

#: typed_feedthrough's start values of the inputs, one per type.
FEEDTHROUGH_STARTS = {"Float64": 0.0, "Float32": 0.0, "Int8": 0, "UInt8": 0, "Int16": 0,
                      "UInt16": 0, "Int32": 0, "UInt32": 0, "Int64": 0, "UInt64": 0,
                      "Boolean": False, "Enumeration": 1, "Binary": b"\xca\xfe"}


def _feedthrough(fmi3_type: str) -> tuple[Variable, Variable]:
    """Input ``u_<type>`` and output ``y_<type>`` = input (declared direct feedthrough)."""
    t = fmi3_type.lower()
    variability = "continuous" if fmi3_type.startswith("Float") else "discrete"
    return (Variable(f"u_{t}", fmi3_type, "input", variability, FEEDTHROUGH_STARTS[fmi3_type],
                     f"{fmi3_type} input"),
            Variable(f"y_{t}", fmi3_type, "output", variability,
                     description=f"{fmi3_type} output: u_{t}", depends_on=(f"u_{t}",)))


TYPED_FEEDTHROUGH = TestModel(
    "typed_feedthrough",
    "Outputs equal inputs for every type (FMI 2: Real, Integer, Boolean, Enumeration; FMI 3: "
    "all but String and Clock); state x integrates u_float64.",
    (*(v for t in FMI3_TYPES for v in _feedthrough(t)),
     _real("x", "output", start=0.0, description="integral of u_float64, s"),
     _real("der(x)", "local", derivative_of="x", description="u_float64, 1")),
    enumerations={"Mode": (("off", 1), ("slow", 2), ("fast", 3))},
    stop_time=1.0, step=0.01)

DAHLQUIST_INPUT = TestModel(
    "dahlquist_input", "Dahlquist's test equation with an input: x' = -k x + u.",
    (_real("x", "output", start=1.0, description="state, 1"),
     _real("der(x)", "local", derivative_of="x", description="x', 1/s"),
     _real("k", "parameter", "fixed", 1.0, "decay rate, 1/s"),
     _real("u", "input", start=0.0, description="input, 1/s")),
    solver_step=1e-4, stop_time=10.0, step=0.1)

MODELS = {m.name: m for m in (BOUNCING_BALL, STAIR, TYPED_FEEDTHROUGH, DAHLQUIST_INPUT)}
