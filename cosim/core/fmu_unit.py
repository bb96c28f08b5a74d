"""FmuUnit: an FMI 2.0 or FMI 3.0 co-simulation FMU as a Unit, on fmpy's low-level API.

Inputs and outputs go through ctypes arrays allocated once; numpy views over them make the
per-step work a slice copy, one ``fmi2SetReal``/``fmi3SetFloat64``, one ``fmi2DoStep``/
``fmi3DoStep`` and one ``fmi2GetReal``/``fmi3GetFloat64``. Ports are of every FMI type but
Binary, Clock and String (cosim.core.port_types); a side (inputs, outputs) with types other
than float64 is read and written per type group (cosim.core.fmu_ports), an all-float64 side
as above.

Direct feedthrough comes from the ModelStructure: an FMU is feedthrough when an output depends
on an input (an output without a ``dependencies`` attribute depends on all of them). For such an
FMU, :meth:`FmuUnit.output` sets the inputs at t and reads the outputs at t (in the System's
feedthrough order), and :meth:`FmuUnit.advance` only steps; so a controller FMU gives the same
loop as its in-process twin. For the others, the outputs are read after every step and
returned from :meth:`FmuUnit.output` without a call, so an output read at t reflects the FMU's
state at t.
"""

from __future__ import annotations

import ctypes
from ctypes import c_double
import hashlib
import itertools
import os
import weakref
from collections import deque
from pathlib import Path

import fmpy
import numpy as np
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Terminated)
from fmpy.fmi3 import FMU3Slave
from fmpy import calloc, free
from fmpy.fmi1 import FMICallException

from cosim.core import fmu_extraction as extraction, port_types
from cosim.core.fmu_extraction import read_description
from cosim.core.fmu_ports import (feedthrough, float64_buffers, fmi_suffix, get_groups, groups,
                                  port_variables, raw_function, set_groups, start_value)
from cosim.core.native import NativeUnit
from cosim.core.unit import Terminated, Unit

_STATUS = {0: "OK", 1: "Warning", 2: "Discard", 3: "Error", 4: "Fatal", 5: "Pending"}
_VERSIONS = ("2.0", "3.0")
#: Per FMI version: the float64 per-step set and get functions.
_IO_FUNCTIONS = {"2.0": ("fmi2SetReal", "fmi2GetReal"),
                 "3.0": ("fmi3SetFloat64", "fmi3GetFloat64")}


#: FMI 2 units by componentEnvironment, for the one logger fmpy's proxy allows per process.
_FMI2_UNITS: weakref.WeakValueDictionary = weakref.WeakValueDictionary()
_LOG_KEYS = itertools.count(1)


def _fmi2_log(env, instance, status, category, message) -> None:
    unit = _FMI2_UNITS.get(env or 0)
    if unit is not None:
        unit._on_log(env, status, category, message)


_FMI2_LOGGER = fmi2CallbackLoggerTYPE(_fmi2_log)


class FmuError(RuntimeError):
    """An FMU call failed; the message names the unit, the call and the FMU's own log lines."""


class FmuUnit(Unit):
    """A co-simulation FMU, FMI 2.0 or 3.0. Ports are its input and output variables, by name.

    ``parameters``: {name: value} set before initialization (start values override); a value
    must fit the variable's type (a whole number in range for an integer, true/false for a
    Boolean, an item's value for an enumeration). ``input_types``/``output_types``: the
    ports' cosim.core.port_types; Binary/Clock/String inputs and outputs are no ports
    (``unsupported_ports``: {name: FMI type}; ``warnings`` lists them).
    ``log`` keeps the last FMU log messages (status, category, text) for error reports.
    ``advisories`` keeps the FMU's advisory messages since the last reset (category
    logStatusWarning: a range warning, a near-singular decoupling matrix, a solver step that
    does not resolve the dynamics; status OK unless the FMU's ``strict`` parameter is 1), the
    first ``ADVISORY_LIMIT`` of them; the run's stop record carries them.
    """

    role = "plant"
    ADVISORY_LIMIT = 100
    #: The model description's interface element this class runs, its name in messages, and
    #: fmpy's class per FMI version (a model-exchange subclass changes the three).
    INTERFACE, KIND = "coSimulation", "co-simulation"
    FMPY_CLASSES = {"2.0": FMU2Slave, "3.0": FMU3Slave}

    def __init__(self, name: str, path: str | Path, parameters: dict[str, float] | None = None):
        super().__init__(name)
        self.path = Path(path)
        if not self.path.is_file():
            raise FileNotFoundError(f"unit {name!r}: FMU file {str(self.path)!r} does not exist")
        self.md = read_description(self.path, name)
        self.interface = getattr(self.md, self.INTERFACE)
        if self.md.fmiVersion not in _VERSIONS or self.interface is None:
            raise ValueError(f"unit {name!r}: {self.path} is not an FMI 2.0 or 3.0 "
                             f"{self.KIND} FMU (fmiVersion {self.md.fmiVersion})")
        self.fmi_version = self.md.fmiVersion
        by_name = {v.name: v for v in self.md.modelVariables}
        ins, outs, self.unsupported_ports, self.warnings = port_variables(self.md, name)
        self.inputs = tuple(v.name for v in ins)
        self.outputs = tuple(v.name for v in outs)
        self.input_types = tuple(self._type(v) for v in ins)
        self.output_types = tuple(self._type(v) for v in outs)
        self.output_units = tuple(v.unit or "" for v in outs)
        self.input_defaults = tuple(
            float(port_types.check_value(start_value(v), kind, f"unit {name!r}: input "
                                                               f"{v.name!r} start value"))
            for v, kind in zip(ins, self.input_types))
        self._n_in, self._n_out = len(ins), len(outs)
        self.feedthrough = feedthrough(self.md, bool(ins))
        self._variables = by_name
        self.parameters = dict(parameters or {})
        for pname, value in self.parameters.items():
            var = by_name.get(pname)
            if var is None or var.causality != "parameter":
                valid = [v.name for v in self.md.modelVariables if v.causality == "parameter"]
                raise KeyError(f"unit {name!r}: FMU {self.path.name} has no parameter "
                               f"{pname!r}; expected one of {valid}")
            self.parameters[pname] = self._parameter_value(pname, value)[1]
        # a side of float64 ports only is one FMI call on a double buffer (the fast path);
        # another is split into type groups, and the System gathers into a float64 array
        in_vrs, out_vrs = [v.valueReference for v in ins], [v.valueReference for v in outs]
        self._in_groups = self._out_groups = None
        self._in_vr, self._in_buf, self.input_buffer = float64_buffers(in_vrs)
        if any(t != port_types.FLOAT64 for t in self.input_types):
            self._in_groups = groups(self.fmi_version, self.input_types, in_vrs, self.inputs)
            self.input_buffer = np.zeros(self._n_in)
        self._out_vr, out_buf, y = float64_buffers(out_vrs)
        self._out_keep = out_buf  # y is a view of it until bind_outputs
        if any(t != port_types.FLOAT64 for t in self.output_types):
            self._out_groups = groups(self.fmi_version, self.output_types, out_vrs,
                                      self.outputs)
        self._c_t = c_double()  # the communication point, passed to doStep without allocating
        self.bind_outputs(y)
        self.log: deque[tuple[str, str, str]] = deque(maxlen=20)
        self.advisories: list[str] = []
        self._unzipdir: str | None = None  # the extracted FMU, from the first reset to close
        self._fmu: FMU2Slave | FMU3Slave | None = None

    def _type(self, variable) -> port_types.PortType:
        return port_types.fmi_type(variable, self.fmi_version, self.name)

    def _parameter_value(self, pname: str, value):
        """(the setter's name, ``value`` checked against parameter ``pname``'s type)."""
        kind = self._type(self._variables[pname])
        checked = port_types.check_value(value, kind, f"unit {self.name!r}: parameter "
                                                      f"{pname!r}")
        return "set" + fmi_suffix(self.fmi_version, kind), checked

    @property
    def python_loop_reason(self) -> str | None:
        """Why the loop in C cannot step this unit (it steps float64 ports only), or None."""
        typed = [f"{p} ({t})" for p, t in zip(self.inputs + self.outputs,
                                              self.input_types + self.output_types)
                 if t != port_types.FLOAT64]
        return f"ports of types other than float64: {', '.join(typed)}" if typed else None

    # --- lifecycle ---------------------------------------------------------------------
    def _callbacks(self) -> fmi2CallbackFunctions:
        """FMI 2 callbacks whose logger reaches this unit's log. fmpy's proxy (which formats
        the variadic message) keeps one logger per process, so every unit registers the same
        dispatcher and is told apart by its componentEnvironment."""
        key = next(_LOG_KEYS)
        _FMI2_UNITS[key] = self
        cb = fmi2CallbackFunctions()
        cb.logger = _FMI2_LOGGER
        cb.componentEnvironment = key
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        from fmpy.logging import addLoggerProxy
        addLoggerProxy(ctypes.byref(cb))
        return cb

    def reset(self, t0: float, dt: float) -> None:
        """Initialize the FMU at ``t0`` with the unit's parameters: the first call extracts
        the FMU (once per unit, until :meth:`close`) and instantiates it; later calls reset
        the instance (fmi2Reset/fmi3Reset: start values again) or, should that fail,
        instantiate it anew from the extracted folder. On failure the unit is closed (no
        instance, no folder left) and the error raised."""
        self.advisories.clear()
        try:
            if self._fmu is not None:
                try:
                    self._call("reset", self._fmu.reset)
                except FmuError:
                    self._free_instance()
            if self._fmu is None:
                self._instantiate()
            self._initialize(t0, dt)
        except BaseException:
            self.close()
            raise

    def _instantiate(self) -> None:
        if self._unzipdir is None:
            try:
                self._unzipdir, release = extraction.checkout(
                    self.path, shared=not self.interface.canBeInstantiatedOnlyOncePerProcess)
            except extraction.ExtractionError as exc:
                raise FmuError(f"unit {self.name!r}: {exc}") from None
            self._remove_folder = weakref.finalize(self, release)
        fmi3 = self.fmi_version == "3.0"
        cwd = os.getcwd()
        try:  # fmpy changes into the library's folder to load it and stays there if that fails
            self._fmu = self.FMPY_CLASSES[self.fmi_version](
                guid=self.md.guid, unzipDirectory=self._unzipdir,
                modelIdentifier=self.interface.modelIdentifier, instanceName=self.name)
        except Exception as exc:
            raise self._load_error(exc) from None
        finally:
            os.chdir(cwd)
        if fmi3:
            self._call("instantiate", lambda: self._fmu.instantiate(logMessage=self._on_log))
        else:
            self._cb = self._callbacks()
            self._call("instantiate", lambda: self._fmu.instantiate(callbacks=self._cb))
        self._comp = self._fmu.component
        # Per step, the C functions of the library fmpy loaded are called directly with
        # arguments converted once (fmpy's wrapper and argtypes checks cost ~0.4 us a call);
        # any status above Warning raises FmuError.
        self._set_real, self._get_real = (
            raw_function(self._fmu.dll, name) for name in _IO_FUNCTIONS[self.fmi_version])
        self._c_comp = ctypes.c_void_p(self._comp)
        self._c_n_in, self._c_n_out = ctypes.c_size_t(self._n_in), ctypes.c_size_t(self._n_out)
        # argument lists after (instance, vr, n, values): FMI 3 adds nValues
        self._set_tail = (self._c_n_in,) if fmi3 else ()
        self._get_tail = (self._c_n_out,) if fmi3 else ()
        for side, action in ((self._in_groups, "Set"), (self._out_groups, "Get")):
            for group in side or ():  # the typed ports' functions (cosim.core.fmu_ports)
                group.bind(self._fmu.dll, self._c_comp, action)
        self._bind_step()

    def _bind_step(self) -> None:
        """The raw doStep and its argument tail after (instance, t, h): FMI 2
        noSetFMUStatePriorToCurrentPoint, FMI 3 that and four outputs."""
        fmi3 = self.fmi_version == "3.0"
        self._do_step = raw_function(self._fmu.dll, "fmi3DoStep" if fmi3 else "fmi2DoStep")
        self._step_flags = (ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), c_double())
        self._step_tail = ((ctypes.c_bool(True), *map(ctypes.byref, self._step_flags)) if fmi3
                           else (1,))

    def _initialize(self, t0: float, dt: float) -> None:
        self._initialization_mode(t0, dt)
        self._read_outputs()

    def _initialization_mode(self, t0: float, dt: float) -> None:
        """Initialization mode at ``t0``, the parameters set, exited."""
        fmi3 = self.fmi_version == "3.0"
        self._dt, self._c_dt = dt, c_double(dt)
        if not fmi3:
            self._call("fmi2SetupExperiment", lambda: self._fmu.setupExperiment(startTime=t0))
            self._call("fmi2EnterInitializationMode", self._fmu.enterInitializationMode)
        else:
            self._call("fmi3EnterInitializationMode",
                       lambda: self._fmu.enterInitializationMode(startTime=t0))
        for pname, value in self.parameters.items():
            vr = self._variables[pname].valueReference
            setter, value = self._parameter_value(pname, value)
            self._call(f"set {pname} = {value}",
                       lambda: getattr(self._fmu, setter)([vr], [value]))
        self._call("exitInitializationMode", self._fmu.exitInitializationMode)

    def _load_error(self, exc: Exception) -> FmuError:
        """fmpy's failure to load the FMU's library, as one line naming the unit and file."""
        library = f"binaries/{fmpy.platform}/{self.interface.modelIdentifier}" \
                  f"{fmpy.sharedLibraryExtension}"
        cause = exc.__context__ if isinstance(exc.__context__, OSError) else exc
        text = str(cause).rsplit(".so: ", 1)[-1] if isinstance(cause, OSError) else str(cause)
        return FmuError(f"unit {self.name!r} ({self.path}): cannot load the FMU's shared "
                        f"library {library}: {text}")

    def _on_log(self, env, status, category, message):
        entry = (_STATUS.get(status, str(status)), category.decode(errors="replace"),
                 message.decode(errors="replace"))
        self.log.append(entry)
        if entry[1] == "logStatusWarning" and len(self.advisories) < self.ADVISORY_LIMIT:
            self.advisories.append(entry[2])

    def _free_instance(self) -> None:
        if self._fmu is not None:
            fmu, self._fmu = self._fmu, None
            try:
                fmu.terminate()
            except Exception:
                pass  # an FMU in its error state may refuse; it is freed all the same
            fmu.freeInstance()

    def close(self) -> None:
        """Frees the instance and removes the extracted folder (a later reset extracts again)."""
        try:
            self._free_instance()
        finally:
            if self._unzipdir is not None:
                self._remove_folder()
                self._unzipdir = None

    # --- stepping ----------------------------------------------------------------------
    def bind_outputs(self, y: np.ndarray) -> None:
        """The get function writes straight into ``y`` (contiguous float64, len(outputs))."""
        if not (y.flags.c_contiguous and y.dtype == np.float64 and y.shape == (self._n_out,)):
            raise ValueError(f"unit {self.name!r}: output view must be contiguous float64 "
                             f"of shape ({self._n_out},)")
        if hasattr(self, "y"):
            y[:] = self.y
        self.y = y
        self._out_ptr = ctypes.c_void_p(y.ctypes.data)
        if getattr(self, "_fmu", None) is not None:
            self._prepare_calls()

    def _prepare_calls(self) -> None:
        """The argument tuples of the per-step calls (instance, buffers, communication point
        and step objects), built once per instance and output binding: a call is then one
        attribute lookup and one ctypes call."""
        comp = self._c_comp
        if self._in_groups is None:
            self._set_call = self._set_real
            self._set_args = (comp, self._in_vr, self._c_n_in, self._in_buf, *self._set_tail)
        else:
            self._set_call, self._set_args = set_groups, (self._in_groups, self.input_buffer)
        if self._out_groups is None:
            self._get_call = self._get_real
            self._get_args = (comp, self._out_vr, self._c_n_out, self._out_ptr, *self._get_tail)
        else:
            self._get_call, self._get_args = get_groups, (self._out_groups, self.y, self.name)
        self._step_args = (comp, self._c_t, self._c_dt, *self._step_tail)

    def output(self, t: float, u: np.ndarray) -> np.ndarray:
        """y(t): a feedthrough FMU gets the inputs ``u`` at t and computes its outputs from
        them; another's were read after its last step."""
        if self.feedthrough:
            if self._n_in:
                if u is not self.input_buffer:
                    self.input_buffer[:] = u
                self._set_inputs(t)
            self._get_outputs(t)
        return self.y

    def advance(self, t: float, dt: float, u: np.ndarray) -> None:
        """doStep from t over dt with ``u`` held: a feedthrough FMU has them from
        :meth:`output` (set again only if ``u`` is not its input buffer); another gets them now
        and its outputs at t + dt are read after the step."""
        if self._n_in and (not self.feedthrough or u is not self.input_buffer):
            if u is not self.input_buffer:
                self.input_buffer[:] = u
            self._set_inputs(t)
        if dt != self._dt:
            self._dt, self._c_dt = dt, c_double(dt)
            self._prepare_calls()
        self._c_t.value = t
        status = self._do_step(*self._step_args)
        if status > 1 or self._step_flags[1]:
            raise self.step_error(t, status, bool(self._step_flags[1]))
        if not self.feedthrough:
            self._get_outputs(t)

    def _set_inputs(self, t: float) -> None:
        """The input buffer to the FMU's inputs (``t``: for the error message)."""
        if self._set_call(*self._set_args) > 1:
            raise self._error(f"setting the inputs at t = {t:.6g} s")

    def _get_outputs(self, t: float) -> None:
        """The FMU's outputs into ``y`` (``t``: for the error message)."""
        if self._get_call(*self._get_args) > 1:
            raise self._error(f"getting the outputs at t = {t:.6g} s")

    def native(self) -> NativeUnit:
        """What a loop in C needs to step this unit (after :meth:`reset`); ValueError for
        a unit with ports other than float64 (:attr:`python_loop_reason`)."""
        if self.python_loop_reason:
            raise ValueError(f"unit {self.name!r}: the loop in C cannot step it: "
                             f"{self.python_loop_reason}")
        return NativeUnit(self.name, int(self.fmi_version[0]), self._fmu.dll._handle,
                          self._comp, self._in_vr, self._n_in, self._out_vr, self._n_out,
                          self.feedthrough, self.period,
                          tuple(ctypes.cast(fn, ctypes.c_void_p).value for fn in
                                (self._set_real, self._do_step, self._get_real)),
                          self._in_buf, self._out_ptr.value)

    def _read_outputs(self) -> None:
        """After (re)initialization: the per-step calls prepared, the outputs read (those of a
        feedthrough FMU are read by output(t), with the inputs at t)."""
        self._prepare_calls()
        if self.feedthrough:
            return
        if self._get_call(*self._get_args) > 1:
            raise self._error("getting the outputs after initialization")

    def step_error(self, t: float, status: int, terminate: bool) -> Exception:
        """Why doStep from t [s] returned ``status`` above Warning or ``terminate``:
        Terminated when the FMU asks to end the simulation (FMI 3 terminateSimulation; FMI 2
        fmi2Discard with fmi2Terminated), otherwise the FmuError."""
        if terminate or (status == 2 and self.fmi_version == "2.0" and self._fmi2_terminated()):
            return self.terminated(f"in the communication step from t = {t:.6g} s")
        return self._error(f"doStep at t = {t:.6g} s")

    def _fmi2_terminated(self) -> bool:
        try:
            return self._fmu.getBooleanStatus(fmi2Terminated)
        except FMICallException:
            return False

    def terminated(self, when: str) -> Terminated:
        """The FMU's request to end the simulation ``when`` ("at t = 1 s")."""
        return Terminated(f"unit {self.name!r} ({self.path.name}) ended the simulation "
                          f"(terminateSimulation) {when}")

    def failed(self, what: str) -> FmuError:
        """The error of a per-step call ``what`` (e.g. "doStep at t = 0.5 s") that returned a
        status above Warning, as this unit's own calls report it (a loop in C made the call)."""
        return self._error(what)

    def _call(self, what: str, fn) -> None:
        try:
            fn()
        except FMICallException:
            raise self._error(what) from None
        except Exception as exc:  # fmpy raises plain Exception when instantiation fails
            raise self._error(f"{what}: {exc}") from None

    def _error(self, what: str) -> FmuError:
        """The failure of ``what``, quoting the FMU's error messages (earlier warnings are
        history, not the cause: they are left out when an error was logged)."""
        errors = [text for status, _, text in self.log if status in ("Error", "Fatal")]
        lines = "; ".join(errors[-3:])
        return FmuError(f"unit {self.name!r} ({self.path.name}): {what} failed"
                        + (f": {lines}" if lines else ""))

    def describe(self) -> dict:
        digest = hashlib.sha256(self.path.read_bytes()).hexdigest()
        return {"fmu": str(self.path), "sha256": digest, "guid": self.md.guid,
                "model": self.md.modelName, "parameters": self.parameters}
