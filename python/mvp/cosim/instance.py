"""The one FMU wrapper: an FMI 2.0 Co-Simulation instance, its log, its errors.

Two layers, as fmpy has them:

- the **raw** FMI functions of the FMU's shared library (:attr:`Instance.do_step`,
  :attr:`~Instance.get_real`, :attr:`~Instance.set_real`,
  :attr:`~Instance.get_integer`), as ctypes function objects without argument
  conversion, for a master's hot loop that passes ready-made ctypes arrays;
  their status goes through :meth:`Instance.check`;
- **Pythonic** calls by variable name (:meth:`~Instance.get_reals`,
  :meth:`~Instance.set_reals`, :meth:`~Instance.get_integers`,
  :meth:`~Instance.step`) for everything else.

Every status is checked in one place (:meth:`Instance.check`): Error or
Fatal raises :class:`FMUError` carrying the FMU's own log messages (the FMU
logs through callbacks that this module records), so a failure reaches the
console and summary.json with the FMU's reason, not only "fmi2DoStep returned
Error". After Error or Fatal the instance is marked failed and
:meth:`Instance.close` frees it without ``fmi2Terminate`` (which the standard
forbids then).

Variables by name, in one place: :func:`model_description` reads an FMU's
``modelDescription.xml`` once per version of the file (the plan, the preflight, every
instance and the other tools ask again and again), :func:`model_variables` is its
name -> variable map and :func:`value_references` turns names into value references,
naming the FMU and the missing variable when one is not there.
"""
from __future__ import annotations

import contextlib
import ctypes
import functools
import shutil
from collections import deque
from ctypes import byref
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, calloc, free)
from fmpy.logging import addLoggerProxy
from fmpy.simulation import apply_start_values

from mvp.interrupts import Interrupts

__all__ = ["FMUError", "FMULog", "Instance", "STATUS", "model_description", "model_variables", "value_references"]

STATUS = {0: "OK", 1: "Warning", 2: "Discard", 3: "Error", 4: "Fatal", 5: "Pending"}


class FMUError(RuntimeError):
    """An FMU could not be loaded, or an FMI call returned Error or Fatal (or Discard in a
    fixed-step loop). ``instance``, ``call``, ``status`` and ``time_s`` say which and when;
    ``reasons`` are the messages the FMU logged at Warning or worse (its own words)."""

    def __init__(self, instance: str, call: str = "", status: str = "Error", time_s: float | None = None,
                 reasons: Iterable[str] = (), detail: str = ""):
        self.instance, self.call, self.status, self.time_s = instance, call, status, time_s
        self.reasons = list(reasons)
        where = "" if time_s is None else f" at t = {time_s:.6f} s"
        if detail:
            text = f"{instance}: {detail}"
        elif call:
            text = f"{instance}: {call} returned {status}{where}"
        else:                       # a plain message (e.g. from another FMI tool)
            text = instance
        if self.reasons:
            text += ": " + "; ".join(self.reasons)
        super().__init__(text)


@functools.lru_cache(maxsize=64)
def _read(path: str, mtime_ns: int, size: int):
    description = read_model_description(path)
    return description, {v.name: v for v in description.modelVariables}


def model_description(fmu: str | Path):
    """fmpy's model description of ``fmu``, read once per version of the file (shared: do not
    modify it). Raises what fmpy raises for a file that is not an FMU, OSError for a missing one."""
    path = Path(fmu).resolve()
    st = path.stat()
    return _read(str(path), st.st_mtime_ns, st.st_size)[0]


def model_variables(fmu: str | Path) -> Mapping[str, Any]:
    """``fmu``'s variables by name (fmpy ModelVariable objects; shared, as :func:`model_description`)."""
    path = Path(fmu).resolve()
    st = path.stat()
    return _read(str(path), st.st_mtime_ns, st.st_size)[1]


def value_references(variables: Mapping[str, Any], names: Iterable[str], causality: str | None = None, *,
                     owner: str = "FMU", model: str = "the FMU") -> list[int]:
    """The value references of ``names`` in ``variables`` (a :func:`model_variables` map); raises
    :class:`FMUError` (``owner``: the instance's name) naming the first missing one, or the first
    whose causality is not ``causality``."""
    vrs = []
    for n in names:
        v = variables.get(n)
        if v is None or (causality and v.causality != causality):
            raise FMUError(owner, "look-up", detail=f"{model} has no {causality + ' ' if causality else ''}"
                                                    f"variable {n!r}")
        vrs.append(v.valueReference)
    return vrs


class FMULog:
    """What an FMU logged, as ``(status, category, message)``; the last ``keep`` entries.

    ``echo`` prints each message as it comes (e.g. for a verbose CLI or a test reading stdout)."""

    def __init__(self, keep: int = 200, echo: bool = False):
        self.entries: deque[tuple[str, str, str]] = deque(maxlen=keep)
        self.echo = echo
        self._problems: deque[str] = deque(maxlen=keep)   # Warning or worse, not yet handed to an error

    def add(self, status: int, category: bytes | None, message: bytes | None) -> None:
        entry = (STATUS.get(status, str(status)), (category or b"").decode(errors="replace"),
                 (message or b"").decode(errors="replace"))
        self.entries.append(entry)
        if entry[0] != "OK":
            self._problems.append(entry[2])
        if self.echo:
            print(f"[{entry[0]}] {entry[1]}: {entry[2]}")

    def problems(self) -> list[str]:
        """The messages logged at Warning or worse since the last call (the last five, oldest
        first): each error carries the FMU's reasons for that failure, not older ones."""
        out = list(self._problems)[-5:]
        self._problems.clear()
        return out

    def __str__(self) -> str:
        return "; ".join(f"[{s}] {m}" for s, _, m in self.entries)


# One logger for the whole process. fmpy's native proxy (which expands the printf arguments of an
# FMU's log call) keeps a single global pointer to the Python logger it forwards to, so a logger
# per instance would leave the proxy pointing at a freed callback once that instance is gone.
# Instead every instance's callbacks carry this one function, never freed, and a key in their
# componentEnvironment that says which FMULog a message belongs to.
_LOGS: dict[int, FMULog] = {}
_next_key = iter(range(1, 1 << 62))


@Interrupts.callback              # a Ctrl-C handled in here is raised by the next status check
def _dispatch(env, instance_name, status, category, message) -> None:
    log = _LOGS.get(env or 0)
    if log is not None:
        log.add(status, category, message)
    else:                       # an FMU instantiated with fmpy's default callbacks: print, as fmpy does
        name = (instance_name or b"").decode(errors="replace")
        print(f"[{name}] {STATUS.get(status, status)}: {(message or b'').decode(errors='replace')}")


_LOGGER = fmi2CallbackLoggerTYPE(_dispatch)
_ALLOCATE = fmi2CallbackAllocateMemoryTYPE(calloc)
_FREE = fmi2CallbackFreeMemoryTYPE(free)


def _callbacks(log: FMULog) -> tuple[fmi2CallbackFunctions, int]:
    """FMI 2.0 callbacks whose log messages reach ``log``; returns them and the key to release."""
    key = next(_next_key)
    _LOGS[key] = log
    cb = fmi2CallbackFunctions()
    cb.logger, cb.allocateMemory, cb.freeMemory = _LOGGER, _ALLOCATE, _FREE
    cb.componentEnvironment = ctypes.c_void_p(key)
    addLoggerProxy(byref(cb))           # the proxy forwards to _LOGGER (the same function every time)
    return cb, key


class Instance:
    """One FMU 2.0 Co-Simulation slave: loaded, instantiated and initialised with
    ``start_values`` (by name; parameters and inputs) at ``start_time``.

    ``initialize=False`` stops after instantiation (call :meth:`initialize` later, e.g.
    to set values between). Use as a context manager or call :meth:`close`.
    """

    def __init__(self, name: str, fmu: str | Path, start_values: Mapping[str, Any] | None = None, *,
                 start_time: float = 0.0, tolerance: float | None = None, logging_on: bool = False,
                 log: FMULog | None = None, initialize: bool = True):
        fmu = Path(fmu)
        self.name, self.path = name, fmu
        self.failed = False            # an FMI call returned Error/Fatal: no fmi2Terminate then
        self._instantiated = self._terminated = False
        #: what fmi2Terminate returned in :meth:`close` (0 OK, 1 Warning; None: not called, or it failed)
        self.terminate_status: int | None = None
        self._unzipdir = None
        self.log = log or FMULog()
        if not fmu.is_file():
            raise FMUError(name, "load", detail=f"{fmu} does not exist (run `make fmus`)")
        try:
            self.md, self.vars = model_description(fmu), model_variables(fmu)
        except Exception as exc:
            raise FMUError(name, "load", detail=f"{fmu} is not a readable FMU ({exc})") from None
        if self.md.coSimulation is None:
            raise FMUError(name, "load", detail=f"{fmu.name} has no Co-Simulation interface")
        self._unzipdir = extract(str(fmu))
        try:
            self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=self._unzipdir,
                                   modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        except Exception as exc:
            shutil.rmtree(self._unzipdir, ignore_errors=True)
            raise FMUError(name, "load", detail=f"cannot load the binary of {fmu.name} ({exc})") from None
        try:
            self._setup(start_values, start_time, tolerance, logging_on, initialize)
        except BaseException:
            self.close()
            raise

    def _setup(self, start_values, start_time, tolerance, logging_on, initialize) -> None:
        self._callbacks, self._log_key = _callbacks(self.log)   # kept alive as long as the instance
        self._fmi(lambda: self.slave.instantiate(loggingOn=logging_on, callbacks=self._callbacks), "fmi2Instantiate")
        self._instantiated = True
        self.component = self.slave.component
        self.c = ctypes.c_void_p(self.component)
        dll = self.slave.dll
        # Our own function objects (dll[name] is a fresh one, fmpy's wrappers are untouched),
        # without argtypes: the hot loop passes ready-made ctypes objects, which skips the
        # per-argument conversion (about 1 us per call).
        self.do_step, self.get_real = dll["fmi2DoStep"], dll["fmi2GetReal"]
        self.set_real, self.get_integer = dll["fmi2SetReal"], dll["fmi2GetInteger"]
        for f in (self.do_step, self.get_real, self.set_real, self.get_integer):
            f.restype = ctypes.c_int
        self._fmi(lambda: self.slave.setupExperiment(tolerance=tolerance, startTime=start_time),
                  "fmi2SetupExperiment")
        if initialize:
            self.initialize(start_values)

    # ---- status, in one place ---------------------------------------------------------

    def check(self, status: int, call: str, time_s: float | None = None) -> None:
        """Raise :class:`FMUError` unless ``status`` is OK or Warning (Error/Fatal mark the
        instance failed)."""
        if status > 1:
            self.failed = self.failed or status >= 3
            Interrupts.raise_pending()       # a signal the FMU's log callback saw: the run was interrupted
            raise FMUError(self.name, call, STATUS.get(status, str(status)), time_s, self.log.problems())

    def _fmi(self, call, what: str, time_s: float | None = None):
        """Run one of fmpy's wrapped calls, turning its exception into :class:`FMUError`."""
        try:
            result = call()
        except FMICallException as exc:
            self.check(int(getattr(exc, "status", 3)) or 3, what, time_s)
            raise   # pragma: no cover - a Warning never raises
        except OSError as exc:          # a crash inside the library that ctypes caught
            self.failed = True
            raise FMUError(self.name, what, "Fatal", time_s, self.log.problems() + [str(exc)]) from None
        Interrupts.raise_pending()
        return result

    # ---- the Pythonic layer -----------------------------------------------------------

    def initialize(self, start_values: Mapping[str, Any] | None = None) -> None:
        """Enter initialisation, set ``start_values`` (names checked), exit initialisation."""
        values = dict(start_values or {})
        unknown = sorted(n for n in values if n not in self.vars)
        if unknown:
            raise FMUError(self.name, "set start values",
                           detail=f"{self.md.modelName} has no variable(s) {', '.join(unknown)}")
        self._fmi(self.slave.enterInitializationMode, "fmi2EnterInitializationMode")
        self._fmi(lambda: apply_start_values(self.slave, self.md, values), "setting the start values")
        self._fmi(self.slave.exitInitializationMode, "fmi2ExitInitializationMode")

    def refs(self, names: Iterable[str], causality: str | None = None) -> "ctypes.Array":
        """Value references of ``names`` as a ctypes array (checks they exist, with ``causality``)."""
        vrs = value_references(self.vars, names, causality, owner=self.name, model=self.md.modelName)
        return (ctypes.c_uint * len(vrs))(*vrs)

    def has(self, name: str) -> bool:
        return name in self.vars

    def get_reals(self, names: list[str]) -> np.ndarray:
        """Values of the Real variables ``names`` (not for the hot loop)."""
        vr = self.refs(names)
        out = (ctypes.c_double * len(vr))()
        self.check(self.get_real(self.c, vr, ctypes.c_size_t(len(vr)), out), "fmi2GetReal")
        return np.frombuffer(out, dtype=np.float64).copy()

    def get_integers(self, names: list[str]) -> list[int]:
        """Values of the Integer variables ``names``."""
        vr = self.refs(names)
        out = (ctypes.c_int * len(vr))()
        self.check(self.get_integer(self.c, vr, ctypes.c_size_t(len(vr)), out), "fmi2GetInteger")
        return list(out)

    def set_reals(self, values: Mapping[str, float], time_s: float | None = None) -> None:
        """Set Real variables by name."""
        vr = self.refs(list(values))
        buf = (ctypes.c_double * len(vr))(*[float(v) for v in values.values()])
        self.check(self.set_real(self.c, vr, ctypes.c_size_t(len(vr)), buf), "fmi2SetReal", time_s)

    def step(self, time_s: float, step_s: float) -> None:
        """One fmi2DoStep from ``time_s`` over ``step_s``."""
        self.check(self.do_step(self.c, ctypes.c_double(time_s), ctypes.c_double(step_s), ctypes.c_int(1)),
                   "fmi2DoStep", time_s)

    # ---- the end ----------------------------------------------------------------------

    def terminate(self) -> None:
        """fmi2Terminate (outputs such as final counters may still be read; then :meth:`close`)."""
        self._fmi(self.slave.terminate, "fmi2Terminate")
        self._terminated = True

    def close(self) -> None:
        """Terminate (unless an error forbids it or it was done), free the instance and the library."""
        try:
            if self._instantiated:
                if not self.failed and not self._terminated:
                    with contextlib.suppress(Exception):
                        self.terminate_status = int(self.slave.terminate())
                with contextlib.suppress(Exception):
                    self.slave.fmi2FreeInstance(self.slave.component)
                self._instantiated = False
            with contextlib.suppress(Exception):
                self.slave.freeLibrary()
        finally:
            _LOGS.pop(getattr(self, "_log_key", 0), None)
            if self._unzipdir:
                shutil.rmtree(self._unzipdir, ignore_errors=True)
                self._unzipdir = None

    def __enter__(self) -> "Instance":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
