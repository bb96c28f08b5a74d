"""FmuUnit: an FMI 2.0 co-simulation FMU as a Unit, on fmpy's low-level API.

Inputs and outputs go through ctypes arrays allocated once; numpy views over them make the
per-step work a slice copy, one ``fmi2SetReal``, one ``fmi2DoStep`` and one ``fmi2GetReal``.
Outputs are read after every step and returned from :meth:`FmuUnit.output` without a call, so an
output read at t reflects the FMU's state at t.
"""

from __future__ import annotations

import ctypes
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
        self.feedthrough = any(u.dependencies for u in self.md.outputs)
        self.parameters = dict(parameters or {})
        for pname in self.parameters:
            var = by_name.get(pname)
            if var is None or var.causality != "parameter":
                valid = [v.name for v in self.md.modelVariables if v.causality == "parameter"]
                raise KeyError(f"unit {name!r}: FMU {self.path.name} has no parameter "
                               f"{pname!r}; expected one of {valid}")
        self._in_vr, self._in_buf, self._u = _buffers([v.valueReference for v in ins])
        self._out_vr, self._out_buf, self._y = _buffers([v.valueReference for v in outs])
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
    def output(self, t: float, u: np.ndarray) -> np.ndarray:
        return self._y

    def advance(self, t: float, dt: float, u: np.ndarray) -> None:
        fmu = self._fmu
        try:
            if len(self._u):
                self._u[:] = u
                fmu.fmi2SetReal(self._comp, self._in_vr, len(self._u), self._in_buf)
            fmu.fmi2DoStep(self._comp, t, dt, 1)
            fmu.fmi2GetReal(self._comp, self._out_vr, len(self._y), self._out_buf)
        except FMICallException as exc:
            raise self._error(f"{exc.function} at t = {t:.6g} s") from None

    def _read_outputs(self) -> None:
        self._call("fmi2GetReal", lambda: self._fmu.fmi2GetReal(
            self._comp, self._out_vr, len(self._y), self._out_buf))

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


def _buffers(vrs: list[int]):
    """ctypes value-reference array, ctypes double array, numpy view of the doubles."""
    n = len(vrs)
    vr = (ctypes.c_uint * max(n, 1))(*vrs)
    buf = (ctypes.c_double * max(n, 1))()
    view = np.ctypeslib.as_array(buf)[:n]
    return vr, buf, view
