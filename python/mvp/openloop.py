"""Open-loop runs of a plant FMU: prescribed leg forces in, accelerations out.

Used to check the plant FMUs against the model (tests) and to characterise
them (Table 3-style comparisons, nonlinearity). A closed loop with the
controller FMU is the master's job (:mod:`mvp.master`).
"""
from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model, FMU2Slave

from .paths import built_fmu

DOF_NAMES = ("x", "y", "z", "rx", "ry", "rz")


def scalar_names(base: str, n: int = 6) -> list[str]:
    """``["base[1]", ..., "base[n]"]``: FMI names of a scalarised array."""
    return [f"{base}[{i}]" for i in range(1, n + 1)]


def set_parameters(fmu, vrs: dict[str, int], params: dict) -> None:
    """Set FMU parameters by name; arrays are spread over ``name[i]``."""
    for name, value in params.items():
        values = np.atleast_1d(np.asarray(value, dtype=float)).ravel()
        names = [name] if np.ndim(value) == 0 else scalar_names(name, values.size)
        missing = [n for n in names if n not in vrs]
        if missing:
            raise KeyError(f"FMU has no parameter {missing[0]!r}")
        fmu.setReal([vrs[n] for n in names], [float(v) for v in values])


@dataclass
class PlantRun:
    """Outputs of an open-loop run, sampled at the end of every step."""
    time_s: np.ndarray            # (n,) end time of each step
    platform_accel: np.ndarray    # (n, 6) m/s^2, rad/s^2
    sensor_accel: np.ndarray      # (n, 6) m/s^2


class Plant:
    """A plant FMU (any FMU with the plant interface) opened for Co-Simulation.

    ``Plant("SimplifiedPlant", payloadMass=10.0)`` loads the compiled FMU from
    ``fmus/build``; a path selects any other FMU with the plant's interface.
    """

    def __init__(self, fmu: str | Path, **params):
        path = Path(fmu) if str(fmu).endswith(".fmu") else built_fmu(str(fmu))
        self.path = path
        self.md = read_model_description(str(path))
        self.vrs = {v.name: v.valueReference for v in self.md.modelVariables}
        self._unzipdir = extract(str(path))
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self._unzipdir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName="plant")
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        set_parameters(self.fmu, self.vrs, params)
        self.fmu.exitInitializationMode()
        self.time_s = 0.0
        self._force_vr = [self.vrs[n] for n in scalar_names("legForce")]
        self._out_vr = [self.vrs[n] for n in scalar_names("platformAccel") + scalar_names("sensorAccel")]

    def step(self, leg_force_N, dt_s: float) -> np.ndarray:
        """Hold ``leg_force_N`` (6,) over one step; returns the 12 outputs at its end."""
        self.fmu.setReal(self._force_vr, [float(f) for f in leg_force_N])
        self.fmu.doStep(currentCommunicationPoint=self.time_s, communicationStepSize=dt_s)
        self.time_s += dt_s
        return np.array(self.fmu.getReal(self._out_vr))

    def run(self, leg_force_N: np.ndarray, dt_s: float) -> PlantRun:
        """Apply the force samples ``leg_force_N`` (n, 6), each held for ``dt_s``."""
        out = np.array([self.step(f, dt_s) for f in leg_force_N])
        t = self.time_s - dt_s * len(leg_force_N) + dt_s * np.arange(1, len(leg_force_N) + 1)
        return PlantRun(t, out[:, :6], out[:, 6:])

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self._unzipdir, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def line_phasors(signal: np.ndarray, time_s: np.ndarray, f_hz: float) -> np.ndarray:
    """Complex amplitudes of the line ``f_hz`` in ``signal`` (n, k), sine convention.

    ``time_s`` (n,) are the sample times; the window must span a whole number
    of periods. Returns (k,) phasors P = A e^{j phi} for lines A sin(wt + phi):
    j times the cosine-convention phasor of :func:`mvp.report.line_phasors`.
    """
    from .report import line_phasors as cosine_phasors
    return 1j * cosine_phasors(time_s, signal, [f_hz])[0]


def raised_cosine_ramp(time_s: np.ndarray, ramp_s: float) -> np.ndarray:
    """0 -> 1 over ``ramp_s`` seconds as (1 - cos(pi t / ramp_s)) / 2, then 1 (shape of ``time_s``)."""
    if ramp_s <= 0:
        return np.ones_like(time_s)
    x = np.clip(np.asarray(time_s) / ramp_s, 0.0, 1.0)
    return 0.5 * (1.0 - np.cos(np.pi * x))


def initial_forces(platform, freqs_hz: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """F0 = H(w) A for each line (eq. 11, the model ``platform``): leg-force phasors (nL, 6), N.

    ``targets`` (nL, 6) are sine-convention phasors A e^{j phi} of the 6-DOF accelerations.
    """
    from . import model
    return np.array([model.frf_force_per_accel(platform, f) @ a for f, a in zip(freqs_hz, targets)])


def line_drive(freqs_hz: np.ndarray, force_phasors: np.ndarray, time_s: np.ndarray, onset_s: float) -> np.ndarray:
    """Leg forces (n, 6) at ``time_s``: the sum of lines Im(F e^{jwt}) with a raised-cosine onset."""
    lines = sum(np.imag(np.outer(np.exp(2j * np.pi * f * time_s), F)) for f, F in zip(freqs_hz, force_phasors))
    return raised_cosine_ramp(time_s, onset_s)[:, None] * lines
