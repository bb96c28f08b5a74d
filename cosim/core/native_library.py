"""The loop in C (cosim/core/native_loop.c) as a shared library: compiled once with gcc, cached
by content (``$FLEXCOSIM_CACHE/loops``, fmu_src.cache: the source, the flags and fmpy's FMI
headers), loaded with ctypes; its structures mirrored as ctypes Structures.

No Python C-API: the library only calls the FMUs' FMI functions through the pointers
cosim.core.native.NativeUnit gives, and ctypes releases the GIL for the call (an FMU's logger,
a Python callback, takes it back when it logs).
"""

from __future__ import annotations

import ctypes
from ctypes import POINTER, c_double, c_int, c_longlong, c_size_t, c_uint, c_void_p
import functools
import hashlib
from pathlib import Path
import subprocess

SOURCE = Path(__file__).with_name("native_loop.c")
LIBRARY_NAME = "native_loop.so"
#: -ffp-contract=off: a gain and an offset are a multiply and an add, each rounded (as numpy)
CFLAGS = ("-O2", "-fPIC", "-shared", "-std=c99", "-ffp-contract=off", "-Wall", "-Wextra",
          "-Wpedantic", "-Werror")

# the enums of native_loop.c
CLOCK_NONE, CLOCK_STATE, CLOCK_STATELESS = range(3)
EVENT_BLOCK, EVENT_END, EVENT_SIGNAL, EVENT_FAILED, EVENT_CLOCK = range(5)
CALL_SET, CALL_STEP, CALL_GET = range(3)


class LoopError(RuntimeError):
    """The loop in C could not be built or loaded (the master then steps in Python)."""


class LoopUnit(ctypes.Structure):
    """native_loop.c's LoopUnit: one unit as the loop steps it."""

    _fields_ = [("fmi", c_int), ("feedthrough", c_int), ("period", c_longlong),
                ("instance", c_void_p), ("set", c_void_p), ("step", c_void_p),
                ("get", c_void_p), ("in_vr", POINTER(c_uint)), ("n_in", c_size_t),
                ("inputs", c_void_p), ("out_vr", POINTER(c_uint)), ("n_out", c_size_t),
                ("out", c_void_p), ("bus_out", c_void_p), ("n_copies", c_size_t),
                ("copy_to", c_void_p), ("copy_from", c_void_p), ("gain", c_void_p),
                ("offset", c_void_p), ("clock", c_int), ("t0", c_double), ("ts", c_double),
                ("samples", c_longlong)]


class Loop(ctypes.Structure):
    """native_loop.c's Loop: the run's settings, the block's rows, why the block ended."""

    _fields_ = [("dt", c_double), ("k", c_longlong), ("last", c_longlong), ("jacobi", c_int),
                ("bus", c_void_p), ("n_bus", c_size_t), ("rows", c_void_p),
                ("room", c_longlong), ("flush", c_void_p), ("pace_period", c_double),
                ("pace_t0", c_double), ("rows_written", c_longlong), ("event", c_int),
                ("unit", c_int), ("call", c_int), ("call_k", c_longlong), ("signal", c_int),
                ("status", c_int), ("terminate", c_int)]


@functools.cache
def library() -> ctypes.CDLL:
    """The loaded library (built into the cache first if it is not there); LoopError if gcc
    fails or the library does not load."""
    import fmpy
    from fmu_src import cache
    headers = Path(fmpy.__file__).parent / "c-code"
    try:
        digest = hashlib.sha256(SOURCE.read_bytes())
        for name in ("fmi2FunctionTypes.h", "fmi2TypesPlatform.h", "fmi3FunctionTypes.h",
                     "fmi3PlatformTypes.h"):
            digest.update((headers / name).read_bytes())
        key = cache.content_key(what="loop", source=digest.hexdigest(), cflags=CFLAGS)
        path = cache.lookup("loops", key, LIBRARY_NAME) or cache.store(
            "loops", key, LIBRARY_NAME, lambda out: _compile(headers, out))
        lib = ctypes.CDLL(str(path))
    except (OSError, subprocess.SubprocessError) as exc:
        raise LoopError(f"the loop in C could not be built or loaded: {exc}") from None
    lib.fcs_loop_run.argtypes = (POINTER(Loop), POINTER(LoopUnit), c_int)
    lib.fcs_loop_run.restype = c_int
    lib.fcs_loop_signals.argtypes = (c_int,)
    lib.fcs_loop_signals.restype = c_int
    lib.fcs_loop_pending.argtypes = (c_int,)
    lib.fcs_loop_pending.restype = None
    return lib


def _compile(headers: Path, out: Path) -> None:
    cmd = ["gcc", *CFLAGS, f"-I{headers}", str(SOURCE), "-o", str(out), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise OSError(f"gcc failed on {SOURCE.name}: {proc.stderr.strip()}")
