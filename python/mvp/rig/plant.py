"""The emulated rig's physics: a plant FMU stepped one sample at a time through fmpy.

Any FMI 2.0 Co-Simulation FMU with the plant interface of README.md works
(``legForce[1..6]`` in; ``sensorAccel[1..6]``, ``platformAccel[1..6]`` out).
The calls are the ones a master makes when it steps the plant directly
(set ``legForce``, ``doStep(t0 + j*Ts, Ts)``, get the outputs), so a lockstep
session through the adapter reproduces a direct run bit for bit.
"""
from __future__ import annotations

import ctypes
import shutil
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2True, fmi2ValueReference

FORCE_NAMES = [f"legForce[{i}]" for i in range(1, 7)]
READING_NAMES = [f"sensorAccel[{i}]" for i in range(1, 7)] + [f"platformAccel[{i}]" for i in range(1, 7)]


def scalarise(params: Mapping[str, float | Sequence[float]] | None) -> dict[str, float]:
    """``{"payloadInertia": [a, b, c]}`` -> ``{"payloadInertia[1]": a, ...}``; scalars unchanged."""
    flat: dict[str, float] = {}
    for name, value in (params or {}).items():
        array = np.asarray(value, dtype=float)
        if array.ndim == 0:
            flat[name] = float(array)
        else:
            for i, x in enumerate(array.ravel(), start=1):
                flat[f"{name}[{i}]"] = float(x)
    return flat


class PlantFMU:
    """A plant FMU, loaded once; :meth:`start` instantiates a fresh plant for each session."""

    def __init__(self, fmu_path: str | Path, params: Mapping[str, float | Sequence[float]] | None = None,
                 tolerance: float | None = None):
        self.path = Path(fmu_path)
        self.md = read_model_description(str(self.path))
        if self.md.coSimulation is None:
            raise ValueError(f"{self.path} is not a Co-Simulation FMU")
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        missing = [n for n in FORCE_NAMES + READING_NAMES if n not in self.vr]
        if missing:
            raise ValueError(f"{self.path} lacks the plant interface: no {', '.join(missing)}")
        self.params = scalarise(params)
        unknown = [n for n in self.params if n not in self.vr]
        if unknown:
            raise ValueError(f"{self.path} has no parameter {', '.join(unknown)}")
        self.tolerance = tolerance
        self._unzipdir = extract(str(self.path))
        self._fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self._unzipdir,
                              modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="rigPlant")
        # preallocated ctypes arrays: one sample costs three FMI calls and no allocation
        self._force_vr = (fmi2ValueReference * 6)(*[self.vr[n] for n in FORCE_NAMES])
        self._reading_vr = (fmi2ValueReference * 12)(*[self.vr[n] for n in READING_NAMES])
        self._force = (fmi2Real * 6)()
        self._reading = (fmi2Real * 12)()
        self._running = False
        self.sample_period = 0.0
        self.start_time = 0.0

    def start(self, sample_period: float, start_time: float = 0.0) -> np.ndarray:
        """Instantiate and initialise the plant at ``start_time`` (s) with zero leg forces.

        Returns the initial reading, shape (12,): sensorAccel then platformAccel.
        """
        self.stop()
        self.sample_period, self.start_time = float(sample_period), float(start_time)
        fmu = self._fmu
        fmu.instantiate()
        fmu.setupExperiment(tolerance=self.tolerance, startTime=self.start_time)
        if self.params:
            fmu.setReal([self.vr[n] for n in self.params], list(self.params.values()))
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        self._running = True
        return self.reading()

    def reading(self) -> np.ndarray:
        """The 12 output channels now, shape (12,)."""
        fmu = self._fmu
        fmu.fmi2GetReal(fmu.component, self._reading_vr, 12, self._reading)
        return np.frombuffer(self._reading, dtype=np.float64).copy()

    def step(self, sample: int, force: np.ndarray) -> np.ndarray:
        """Hold ``force`` (N, shape (6,)) over sample ``sample``; the reading at its end, shape (12,)."""
        fmu = self._fmu
        ctypes.memmove(self._force, np.ascontiguousarray(force, dtype=np.float64).ctypes.data, 48)
        fmu.fmi2SetReal(fmu.component, self._force_vr, 6, self._force)
        t = self.start_time + sample * self.sample_period
        fmu.fmi2DoStep(fmu.component, t, self.sample_period, fmi2True)
        return self.reading()

    def stop(self) -> None:
        """Terminate and free the current plant instance, if any."""
        if self._running:
            self._running = False
            self._fmu.terminate()
            # the instance only: fmpy's freeInstance() would also unload the library,
            # which the next session instantiates again
            self._fmu.fmi2FreeInstance(self._fmu.component)

    def close(self) -> None:
        """Free the plant and unload its library."""
        self.stop()
        self._fmu.freeLibrary()
        shutil.rmtree(self._unzipdir, ignore_errors=True)
