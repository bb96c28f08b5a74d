"""One FMU instance of either FMI version and either interface, driven through fmpy, for the
FMI export tests: the same calls whatever the version, every logger message kept."""

from __future__ import annotations

import ctypes
import shutil

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import (FMU2Model, FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE,
                       fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE)
from fmpy.fmi3 import FMU3Model, FMU3Slave
from fmpy.logging import addLoggerProxy
from fmpy import calloc, free

from fmu_src import conventions
from fmu_src.conventions import fmi_version_number

FMI_VERSIONS = tuple(fmi_version_number(v) for v in conventions.FMI_VERSIONS)  # 2, 3
INTERFACES = ("CS", "ME")
_CLASSES = {(2, "CS"): FMU2Slave, (2, "ME"): FMU2Model, (3, "CS"): FMU3Slave,
            (3, "ME"): FMU3Model}


class Description:
    """What the tests need from a modelDescription.xml: value references by name, the states
    (in their order), inputs, outputs, parameters."""

    def __init__(self, path):
        md = self.md = read_model_description(str(path))
        self.version = int(md.fmiVersion[0])
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.variables = {v.name: v for v in md.modelVariables}
        self.states = [d.variable.derivative.name for d in md.derivatives]
        self.derivatives = [d.variable.name for d in md.derivatives]
        self.inputs = [v.name for v in md.modelVariables if v.causality == "input"]
        self.outputs = [v.name for v in md.modelVariables if v.causality == "output"]
        self.parameters = [v.name for v in md.modelVariables if v.causality == "parameter"]


class Instance:
    """An instantiated FMU. ``log`` holds (status, message) of every logger call."""

    def __init__(self, path, interface: str = "CS", name: str = "instance",
                 token: str | None = None):
        self.d = Description(path)
        self.version, self.interface = self.d.version, interface
        self._dir = extract(str(path))
        md = self.d.md
        identifier = (md.coSimulation if interface == "CS" else md.modelExchange).modelIdentifier
        self.fmu = _CLASSES[self.version, interface](
            guid=token or md.guid, unzipDirectory=self._dir, modelIdentifier=identifier,
            instanceName=name)
        self.log: list[tuple[int, str]] = []
        try:
            if self.version == 2:
                self._cb = fmi2CallbackFunctions()
                self._cb.logger = fmi2CallbackLoggerTYPE(self._log)
                self._cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
                self._cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
                addLoggerProxy(ctypes.byref(self._cb))
                self.fmu.instantiate(callbacks=self._cb)
            else:
                self.fmu.instantiate(logMessage=lambda env, status, cat, msg: self.log.append(
                    (status, msg.decode())))
        except Exception:
            shutil.rmtree(self._dir, ignore_errors=True)
            raise RuntimeError(f"instantiation failed: {self.messages()}") from None
        self.nx = len(self.d.states)

    def _log(self, env, instance, status, category, message):
        self.log.append((status, message.decode()))

    def messages(self) -> str:
        return "\n".join(m for _, m in self.log)

    # --- lifecycle -------------------------------------------------------------------------
    def initialize(self, parameters: dict | None = None, t0: float = 0.0) -> None:
        if self.version == 2:
            self.fmu.setupExperiment(startTime=t0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=t0)
        if parameters:
            self.set(parameters)
        self.fmu.exitInitializationMode()
        if self.interface == "ME":
            if self.version == 2:
                self.fmu.newDiscreteStates()
            else:
                self.fmu.updateDiscreteStates()
            self.fmu.enterContinuousTimeMode()

    def free(self) -> None:
        self.fmu.freeInstance()
        shutil.rmtree(self._dir, ignore_errors=True)

    # --- values ----------------------------------------------------------------------------
    def set(self, values: dict) -> None:
        vrs = [self.d.vr[n] for n in values]
        vals = [float(v) for v in values.values()]
        (self.fmu.setReal if self.version == 2 else self.fmu.setFloat64)(vrs, vals)

    def get(self, names) -> np.ndarray:
        vrs = [self.d.vr[n] for n in names]
        return np.array((self.fmu.getReal if self.version == 2 else self.fmu.getFloat64)(vrs))

    # --- co-simulation ---------------------------------------------------------------------
    def step(self, t: float, h: float) -> None:
        self.fmu.doStep(t, h)

    # --- model exchange --------------------------------------------------------------------
    def set_time(self, t: float) -> None:
        self.fmu.setTime(t)

    def set_states(self, x) -> None:
        x = (ctypes.c_double * self.nx)(*x)
        self.fmu.setContinuousStates(x, self.nx)

    def states(self) -> np.ndarray:
        x = (ctypes.c_double * self.nx)()
        self.fmu.getContinuousStates(x, self.nx)
        return np.array(x)

    def derivatives(self) -> np.ndarray:
        dx = (ctypes.c_double * self.nx)()
        if self.version == 2:
            self.fmu.getDerivatives(dx, self.nx)
        else:
            self.fmu.getContinuousStateDerivatives(dx, self.nx)
        return np.array(dx)

    def completed_step(self) -> None:
        self.fmu.completedIntegratorStep()

    # --- partial derivatives ---------------------------------------------------------------
    def directional(self, unknowns, knowns, seed) -> np.ndarray:
        u = [self.d.vr[n] for n in unknowns]
        k = [self.d.vr[n] for n in knowns]
        return np.array(self.fmu.getDirectionalDerivative(u, k, list(seed)))

    def adjoint(self, unknowns, knowns, seed) -> np.ndarray:
        u = [self.d.vr[n] for n in unknowns]
        k = [self.d.vr[n] for n in knowns]
        return np.array(self.fmu.getAdjointDerivative(u, k, list(seed), nSensitivity=len(k)))

    # --- FMU state -------------------------------------------------------------------------
    def get_state(self):
        return self.fmu.getFMUState()

    def set_state(self, state) -> None:
        self.fmu.setFMUState(state)

    def free_state(self, state) -> None:
        self.fmu.freeFMUState(state)

    def serialize(self, state) -> bytes:
        return (self.fmu.serializeFMUstate if self.version == 2
                else self.fmu.serializeFMUState)(state)

    def deserialize(self, data: bytes):
        return (self.fmu.deSerializeFMUstate if self.version == 2
                else self.fmu.deserializeFMUState)(data)


def libcosim_single(path, name: str, step_ns: int):
    """A libcosim execution of the one FMI 2 FMU ``path`` at ``step_ns`` ns per step: (execution,
    slave index, last-value observer, override manipulator, value references by name)."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
    ex = CosimExecution.from_step_size(step_size=step_ns)
    idx = ex.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name=name))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    man = CosimManipulator.create_override()
    ex.add_manipulator(man)
    vrs = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
    return ex, idx, obs, man, vrs
