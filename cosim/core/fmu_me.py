"""ModelExchangeUnit: an FMI 2.0 or 3.0 model-exchange FMU as a Unit, integrated by the master.

Between communication points t and t + dt the unit integrates the FMU's continuous states with
a named solver (cosim.core.me_solvers: ``cvode`` through fmpy's SUNDIALS, or a scipy method),
with the inputs held. The loop is that of fmpy's ``simulateME``, so the same solver gives the
same trajectory as ``fmpy.simulate_fmu(fmi_type="ModelExchange")``:

- the solver steps towards min(t + dt, the FMU's next time event) and stops early at a state
  event (an event indicator changes sign);
- after each solver step: setTime, completedIntegratorStep where the FMU needs it (a step
  event), and on a time, state or step event the event iteration: enterEventMode,
  fmi2NewDiscreteStates / fmi3UpdateDiscreteStates until no further update is needed,
  enterContinuousTimeMode, then the solver restarts from the FMU's states;
- an input that changed since the last integration is an input discontinuity: it is set in
  event mode at t (with the event iteration) and the solver restarts at t; otherwise the solver
  continues across communication points without a restart (as CVODE does in fmpy).

terminateSimulation from the FMU ends the run (cosim.core.unit.Terminated: status
"terminated", the samples before kept).
FMU state get/set is not used. A loop in C cannot step this unit (it has no doStep); the master
runs the Python loop (cosim.core.native_loop.python_units).
"""

from __future__ import annotations

from math import inf, isclose
from pathlib import Path

import numpy as np
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model
from fmpy.fmi3 import FMU3Model

from cosim.core import schema
from cosim.core.fmu_extraction import read_description
from cosim.core.fmu_unit import FmuError, FmuUnit
from cosim.core.me_solvers import make_solver
from cosim.core.params import ParamError


class ModelExchangeUnit(FmuUnit):
    """A model-exchange FMU, FMI 2.0 or 3.0; ports and ``parameters`` as :class:`FmuUnit`.

    ``solver``: one of cosim.core.me_solvers.SOLVERS; ``rtol``: relative tolerance; ``atol``:
    absolute tolerance of every state (None: nominal × rtol per state); ``max_step``: largest
    internal step [s] (None: unbounded). Bad values raise ValueError naming the unit and key.
    """

    INTERFACE, KIND = "modelExchange", "model-exchange"
    FMPY_CLASSES = {"2.0": FMU2Model, "3.0": FMU3Model}

    def __init__(self, name: str, path: str | Path, parameters: dict[str, float] | None = None,
                 solver: str = schema.SOLVER.default, rtol: float = schema.RTOL.default,
                 atol: float | None = None, max_step: float | None = None):
        super().__init__(name, path, parameters)
        try:
            self.solver, self.rtol, self.atol, self.max_step = (
                p.check(v) for p, v in zip(schema.SOLVER_KEYS, (solver, rtol, atol, max_step)))
        except ParamError as exc:
            raise ValueError(f"unit {name!r}: {exc}") from None
        self.nx, self.nz = self.md.numberOfContinuousStates, self.md.numberOfEventIndicators
        self._needs_completed_step = bool(self.interface.needsCompletedIntegratorStep)
        self._held = np.array(self.input_defaults)  # the inputs the FMU integrates with
        self._changed = np.zeros(self._n_in, dtype=bool)
        self._solver = None

    # --- lifecycle ---------------------------------------------------------------------
    def _bind_step(self) -> None:
        """The FMU's model-exchange functions (fmpy's wrappers, as simulateME calls them); a
        model-exchange FMU has no doStep (``_step_tail`` empty, the step arguments unused)."""
        fmu, fmi3 = self._fmu, self.fmi_version == "3.0"
        self._step_tail = ()
        self._set_time = fmu.setTime
        self._discrete_update = fmu.updateDiscreteStates if fmi3 else fmu.newDiscreteStates
        self._solver_callbacks = dict(
            nx=self.nx, nz=self.nz, get_x=fmu.getContinuousStates,
            set_x=fmu.setContinuousStates,
            get_dx=fmu.getContinuousStateDerivatives if fmi3 else fmu.getDerivatives,
            get_z=fmu.getEventIndicators, set_time=fmu.setTime,
            get_nominals=(fmu.getNominalsOfContinuousStates if self.atol is None
                          else self._atol_nominals),
            input=_HeldInputs, relativeTolerance=self.rtol,
            maxStep=inf if self.max_step is None else self.max_step)

    def _atol_nominals(self, nominals, nx: int) -> None:
        """Nominals of atol / rtol: the solvers take atol_i = nominal_i · rtol."""
        for i in range(nx):
            nominals[i] = self.atol / self.rtol

    def _initialize(self, t0: float, dt: float) -> None:
        """Initialization mode, the initial event iteration, continuous-time mode, the solver
        started at ``t0`` with the start values of the inputs held; the outputs read."""
        self._initialization_mode(t0, dt)
        self._held[:] = self.input_defaults
        self._solver = None  # the last instance's, freed before the new one starts
        self._update_discrete_states(t0)
        try:
            self._solver = make_solver(self.solver, startTime=t0, **self._solver_callbacks)
        except Exception as exc:  # fmpy's CVodeSolver raises plain Exception
            raise FmuError(f"unit {self.name!r}: starting solver {self.solver!r} at t = "
                           f"{t0:.6g} s failed: {exc}") from None
        self._read_outputs()

    def close(self) -> None:
        self._solver = None
        super().close()

    # --- stepping ----------------------------------------------------------------------
    def output(self, t: float, u: np.ndarray) -> np.ndarray:
        """y(t): a feedthrough FMU takes an input discontinuity at t first (in event mode, so
        discrete inputs are set where FMI allows it), then its outputs are read; another's
        were read after its last step."""
        if self.feedthrough:
            self._hold(t, u)
            self._get_outputs(t)
        return self.y

    def _hold(self, t: float, u: np.ndarray) -> None:
        """The inputs ``u`` at t [s]: if they differ from the held ones, an input
        discontinuity (event iteration with them set, solver restarted)."""
        if self._n_in:
            if u is not self.input_buffer:
                self.input_buffer[:] = u
            np.not_equal(self.input_buffer, self._held, out=self._changed)
            if self._changed.any():
                self._held[:] = self.input_buffer
                self._event(t, inputs=True)

    def advance(self, t: float, dt: float, u: np.ndarray) -> None:
        """Integrates from t to t + dt [s] with ``u`` held (an input discontinuity at t first:
        event iteration and solver restart); the outputs at t + dt are read after."""
        self._hold(t, u)
        t_end, time = t + dt, t
        solver, set_time = self._solver, self._set_time
        while time < t_end and not isclose(time, t_end):
            t_next, next_event = t_end, self._next_event
            if t_next > next_event and not isclose(t_next, next_event):
                t_next = next_event
            try:
                state_event, _, time = solver.step(time, t_next)
                set_time(time)
            except FMICallException:
                raise self._error(f"integrating at t = {time:.6g} s") from None
            except RuntimeError as exc:  # the solver failed
                raise FmuError(f"unit {self.name!r} ({self.path.name}): solver "
                               f"{self.solver!r} failed after t = {time:.6g} s: {exc}") from None
            step_event = self._needs_completed_step and self._completed_integrator_step(time)
            if state_event or step_event or isclose(time, next_event):
                self._event(time)
        if not self.feedthrough:
            self._get_outputs(t_end)

    def _completed_integrator_step(self, time: float) -> bool:
        """Whether the FMU asks for a step event after the solver's step to ``time``."""
        try:
            enter_event_mode, terminate = self._fmu.completedIntegratorStep()
        except FMICallException:
            raise self._error(f"completedIntegratorStep at t = {time:.6g} s") from None
        if terminate:
            raise self.terminated(f"at t = {time:.6g} s")
        return enter_event_mode

    def _event(self, time: float, inputs: bool = False) -> None:
        """The event iteration at ``time`` [s] (``inputs``: the held inputs set in event
        mode), continuous-time mode again, the solver restarted."""
        self._call(f"fmi{self.fmi_version[0]}EnterEventMode at t = {time:.6g} s",
                   self._fmu.enterEventMode)
        if inputs:
            self._set_inputs(time)
        self._update_discrete_states(time)
        self._solver.reset(time)

    def _update_discrete_states(self, time: float) -> None:
        """From event mode: discrete-state updates until none is needed, the next time event
        kept, continuous-time mode entered."""
        try:
            needed, terminate = True, False
            while needed and not terminate:
                needed, terminate, _, _, defined, next_time = self._discrete_update()
            if terminate:
                raise self.terminated(f"at t = {time:.6g} s")
            self._next_event = next_time if defined else inf
            self._fmu.enterContinuousTimeMode()
        except FMICallException:
            raise self._error(f"the event update at t = {time:.6g} s") from None

    def describe(self) -> dict:
        return {**super().describe(), "interface": "me", "solver": self.solver,
                "rtol": self.rtol, "atol": self.atol, "max_step": self.max_step}


class _HeldInputs:
    """fmpy's solvers apply input signals at each root-function call; the unit's inputs are
    set by the unit and held over the step, so there is nothing to apply."""

    @staticmethod
    def apply(t: float) -> None:
        pass


def fmu_unit(name: str, path: str | Path, parameters: dict[str, float] | None = None,
             interface: str | None = None, **solver) -> FmuUnit:
    """The unit of the FMU at ``path``: ``interface`` "cs" (FmuUnit) or "me"
    (ModelExchangeUnit with the ``solver`` keys of schema.SOLVER_KEYS); None: "cs" if the FMU
    has co-simulation, else "me". ParamError naming the key (``interface`` or a solver key)
    when the FMU lacks the interface asked for, or solver keys are given for a co-simulation
    unit; ValueError naming the unit for a bad solver value."""
    md = read_description(path, name)
    has = {"cs": md.coSimulation is not None, "me": md.modelExchange is not None}
    interface = schema.INTERFACE.check(interface)
    if not any(has.values()):
        raise ParamError("interface", f"{Path(path).name} (unit {name!r}) has neither a "
                                      "co-simulation nor a model-exchange interface "
                                      "(scheduled execution is not supported)")
    if interface is None:
        interface = "cs" if has["cs"] or not has["me"] else "me"
    elif not has[interface]:
        kind = "co-simulation" if interface == "cs" else "model-exchange"
        raise ParamError("interface", f"{Path(path).name} (unit {name!r}) has no {kind} "
                                      f"interface; expected one of "
                                      f"{[k for k, v in has.items() if v]}")
    if interface == "me":
        return ModelExchangeUnit(name, path, parameters, **solver)
    if solver:
        raise ParamError(min(solver), f"applies to model-exchange units only (interface = "
                                      f"\"me\"), not to the co-simulation unit {name!r}")
    return FmuUnit(name, path, parameters)
