"""FmuUnit: an FMI 2.0 co-simulation FMU as a Unit, on fmpy's low-level API.

Inputs and outputs go through ctypes arrays allocated once; numpy views over them make the
per-step work a slice copy, one ``fmi2SetReal``, one ``fmi2DoStep`` and one ``fmi2GetReal``.
Outputs are read after every step and returned from :meth:`FmuUnit.output` without a call, so an
output read at t reflects the FMU's state at t.
"""

from __future__ import annotations

import ctypes
from ctypes import c_double
import hashlib
import shutil
from collections import deque
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackAllocateMemoryTYPE, fmi2CallbackLoggerTYPE)
from fmpy.fmi1 import FMICallException
from fmpy import calloc, free

from cosim.unit import Unit

_STATUS = {0: "OK", 1: "Warning", 2: "Discard", 3: "Error", 4: "Fatal", 5: "Pending"}


class FmuError(RuntimeError):
    """An FMU call failed; the message names the unit, the call and the FMU's own log lines."""


class FmuUnit(Unit):
    """A co-simulation FMU. Ports are the FMU's input and output variables, by name.

    ``parameters``: {name: value} set before initialization (start values override).
    ``log`` keeps the last FMU log messages (status, category, text) for error reports.
    """

    def __init__(self, name: str, path: str | Path, parameters: dict[str, float] | None = None):
        super().__init__(name)
        self.path = Path(path)
        if not self.path.is_file():
            raise FileNotFoundError(f"unit {name!r}: FMU file {str(self.path)!r} does not exist")
        self.md = read_model_description(str(self.path))
        if self.md.fmiVersion != "2.0" or self.md.coSimulation is None:
            raise ValueError(f"unit {name!r}: {self.path} is not an FMI 2.0 co-simulation FMU "
                             f"(fmiVersion {self.md.fmiVersion})")
        by_name = {v.name: v for v in self.md.modelVariables}
        self._reals = {v.name: v for v in self.md.modelVariables if v.type == "Real"}
        ins = [v for v in self.md.modelVariables if v.causality == "input" and v.type == "Real"]
        outs = [v for v in self.md.modelVariables if v.causality == "output" and v.type == "Real"]
        self.inputs = tuple(v.name for v in ins)
        self.outputs = tuple(v.name for v in outs)
        self.output_units = tuple(v.unit or "" for v in outs)
        self.input_defaults = tuple(float(v.start or 0.0) for v in ins)
        self._n_in, self._n_out = len(ins), len(outs)
        self.feedthrough = any(u.dependencies for u in self.md.outputs)
        self.parameters = dict(parameters or {})
        for pname in self.parameters:
            var = by_name.get(pname)
            if var is None or var.causality != "parameter":
                valid = [v.name for v in self.md.modelVariables if v.causality == "parameter"]
                raise KeyError(f"unit {name!r}: FMU {self.path.name} has no parameter "
                               f"{pname!r}; expected one of {valid}")
        self._in_vr, self._in_buf, self.input_buffer = _buffers([v.valueReference for v in ins])
        self._out_vr, out_buf, y = _buffers([v.valueReference for v in outs])
        self._out_keep = out_buf  # y is a view of it until bind_outputs
        self.bind_outputs(y)
        self.log: deque[tuple[str, str, str]] = deque(maxlen=20)
        self._unzipdir: str | None = None
        self._fmu: FMU2Slave | None = None

    # --- lifecycle ---------------------------------------------------------------------
    def _callbacks(self) -> fmi2CallbackFunctions:
        def logger(env, instance, status, category, message):
            self.log.append((_STATUS.get(status, str(status)), category.decode(errors="replace"),
                             message.decode(errors="replace")))

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        from fmpy.logging import addLoggerProxy
        addLoggerProxy(ctypes.byref(cb))
        return cb

    def reset(self, t0: float, dt: float) -> None:
        """(Re)instantiate and initialize the FMU at ``t0`` with the unit's parameters."""
        self.close()
        self._unzipdir = extract(str(self.path))
        self._fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self._unzipdir,
                              modelIdentifier=self.md.coSimulation.modelIdentifier,
                              instanceName=self.name)
        self._cb = self._callbacks()
        self._call("instantiate", lambda: self._fmu.instantiate(callbacks=self._cb))
        self._comp = self._fmu.component
        # Per step, the C functions of the library fmpy loaded are called directly with
        # arguments converted once (fmpy's wrapper and argtypes checks cost ~0.4 us a call);
        # any status above fmi2Warning raises FmuError.
        self._set_real, self._do_step, self._get_real = (
            _raw_function(self._fmu.dll, name)
            for name in ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal"))
        self._c_comp = ctypes.c_void_p(self._comp)
        self._c_n_in, self._c_n_out = ctypes.c_size_t(self._n_in), ctypes.c_size_t(self._n_out)
        self._dt, self._c_dt = dt, c_double(dt)
        self._call("fmi2SetupExperiment", lambda: self._fmu.setupExperiment(startTime=t0))
        for pname, value in self.parameters.items():
            vr = self._reals[pname].valueReference
            self._call(f"fmi2SetReal({pname}={value})",
                       lambda: self._fmu.setReal([vr], [float(value)]))
        self._call("fmi2EnterInitializationMode", self._fmu.enterInitializationMode)
        self._call("fmi2ExitInitializationMode", self._fmu.exitInitializationMode)
        self._read_outputs()

    def close(self) -> None:
        if self._fmu is not None:
            try:
                self._fmu.terminate()
            except FMICallException:
                pass  # an FMU in its error state may refuse; it is freed all the same
            self._fmu.freeInstance()
            self._fmu = None
        if self._unzipdir is not None:
            shutil.rmtree(self._unzipdir, ignore_errors=True)
            self._unzipdir = None

    # --- stepping ----------------------------------------------------------------------
    def bind_outputs(self, y: np.ndarray) -> None:
        """fmi2GetReal writes straight into ``y`` (contiguous float64, len(outputs))."""
        if not (y.flags.c_contiguous and y.dtype == np.float64 and y.shape == (self._n_out,)):
            raise ValueError(f"unit {self.name!r}: output view must be contiguous float64 "
                             f"of shape ({self._n_out},)")
        if hasattr(self, "y"):
            y[:] = self.y
        self.y = y
        self._out_ptr = ctypes.c_void_p(y.ctypes.data)

    def output(self, t: float, u: np.ndarray) -> np.ndarray:
        return self.y

    def advance(self, t: float, dt: float, u: np.ndarray) -> None:
        comp = self._c_comp
        if self._n_in:
            if u is not self.input_buffer:
                self.input_buffer[:] = u
            if self._set_real(comp, self._in_vr, self._c_n_in, self._in_buf) > 1:
                raise self._error(f"fmi2SetReal at t = {t:.6g} s")
        if dt != self._dt:
            self._dt, self._c_dt = dt, c_double(dt)
        if self._do_step(comp, c_double(t), self._c_dt, 1) > 1:
            raise self._error(f"fmi2DoStep at t = {t:.6g} s")
        if self._get_real(comp, self._out_vr, self._c_n_out, self._out_ptr) > 1:
            raise self._error(f"fmi2GetReal at t = {t:.6g} s")

    def _read_outputs(self) -> None:
        if self._get_real(self._c_comp, self._out_vr, self._c_n_out, self._out_ptr) > 1:
            raise self._error("fmi2GetReal after initialization")

    def _call(self, what: str, fn) -> None:
        try:
            fn()
        except FMICallException as exc:
            raise self._error(what) from None
        except Exception as exc:  # fmpy raises plain Exception when instantiation fails
            raise self._error(f"{what}: {exc}") from None

    def _error(self, what: str) -> FmuError:
        lines = "; ".join(f"[{status}] {text}" for status, _, text in self.log
                          if status not in ("OK",))
        return FmuError(f"unit {self.name!r} ({self.path.name}): {what} failed"
                        + (f": {lines}" if lines else ""))

    def describe(self) -> dict:
        digest = hashlib.sha256(self.path.read_bytes()).hexdigest()
        return {"fmu": str(self.path), "sha256": digest, "guid": self.md.guid,
                "model": self.md.modelName, "parameters": self.parameters}


def _raw_function(dll: ctypes.CDLL, name: str):
    """``name`` from ``dll`` as a ctypes function without argtypes, returning int."""
    fn = dll._FuncPtr((name, dll))
    fn.restype = ctypes.c_int
    return fn


def _buffers(vrs: list[int]):
    """ctypes value-reference array, ctypes double array, numpy view of the doubles."""
    n = len(vrs)
    vr = (ctypes.c_uint * max(n, 1))(*vrs)
    buf = (ctypes.c_double * max(n, 1))()
    view = np.ctypeslib.as_array(buf)[:n]
    return vr, buf, view
