"""A plant FMU linearised at rest in Model Exchange: its small-signal frequency response.

The FMU's own derivative and output functions are differentiated by central
differences about the rest state (zero states, zero leg forces). For a model
that is linear at micro-vibration amplitudes (both plants, every effect of the
virtual prototype) this is its exact state-space model, with no hold and no
integrator in between, so each effect's transfer function can be compared with
its analytic form (``tests/test_prototype_effects.py``).
"""
from __future__ import annotations

import ctypes
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import extract
from fmpy.fmi2 import FMU2Model

from mvp.contract import PLANT_INPUTS, PLANT_OUTPUTS
from mvp.cosim.instance import model_description, model_variables, value_references
from mvp.paths import built_fmu


@dataclass
class StateSpace:
    """x' = A x + B u, y = C x + D u; u = legForce[1..6],
    y = platformAccel[1..6] + sensorAccel[1..MAX_SENSORS] (rows beyond the plant's nSensors 0)."""
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: list[str]

    def frf(self, f_hz: float) -> np.ndarray:
        """(6 + MAX_SENSORS, 6) complex response of the outputs to the leg forces at ``f_hz``."""
        s = 2j * np.pi * f_hz
        return self.C @ np.linalg.solve(s * np.eye(len(self.A)) - self.A, self.B) + self.D

    def platform_frf(self, f_hz: float) -> np.ndarray:
        return self.frf(f_hz)[:6]

    def sensor_frf(self, f_hz: float) -> np.ndarray:
        return self.frf(f_hz)[6:]


#: states the virtual prototype keeps in micrometres (and urad): a step of 1e-7 of them would be
#: 1e-13 m, lost in the rounding of 0.2 m joint coordinates, so they get MICRO_STEP instead
MICRO_STATES = ("legs.rodShift", "legs.rodVelocity", "seismicBase.")
MICRO_STEP = 1e-4


def linearise(fmu: str | Path, step: float = 1e-7, **params) -> StateSpace:
    """Linearise the plant FMU ``fmu`` (a model name under fmus/build or a path) at rest.

    ``step`` is the central-difference step on each SI state and input (MICRO_STEP on the
    states in micrometres); the models are linear to parts in 1e9 at that size, so the
    result is exact to rounding.
    """
    path = Path(fmu) if str(fmu).endswith(".fmu") else built_fmu(str(fmu))
    md, variables = model_description(path), model_variables(path)
    unzip = extract(str(path))
    model = FMU2Model(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.modelExchange.modelIdentifier,
                      instanceName="linearise")
    try:
        model.instantiate()
        model.setupExperiment(startTime=0.0)
        model.enterInitializationMode()
        for name, value in params.items():       # (nSensors, an Integer, among them)
            vr = value_references(variables, [name], owner="linearise", model=md.modelName)
            kind = variables[name].type
            if kind in ("Integer", "Enumeration"):
                model.setInteger(vr, [int(value)])
            elif kind == "Boolean":
                model.setBoolean(vr, [bool(value)])
            else:
                model.setReal(vr, [float(value)])
        model.exitInitializationMode()
        model.newDiscreteStates()
        model.enterContinuousTimeMode()
        nx = md.numberOfContinuousStates
        states = [d.variable.name[4:-1] for d in md.derivatives]     # "der(x)" -> "x"
        x_c, dx_c = (ctypes.c_double * nx)(), (ctypes.c_double * nx)()
        u_vr = value_references(variables, PLANT_INPUTS, owner="linearise", model=md.modelName)
        y_vr = value_references(variables, PLANT_OUTPUTS, owner="linearise", model=md.modelName)

        def evaluate(x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            x_c[:] = list(x)
            model.setContinuousStates(x_c, nx)
            model.setReal(u_vr, list(u))
            model.getDerivatives(dx_c, nx)
            return np.array(dx_c[:]), np.array(model.getReal(y_vr))

        def central(x_step: np.ndarray, u_step: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            (dx_p, y_p), (dx_m, y_m) = evaluate(x_step, u_step), evaluate(-x_step, -u_step)
            h = np.abs(x_step).sum() + np.abs(u_step).sum()
            return (dx_p - dx_m) / (2 * h), (y_p - y_m) / (2 * h)

        steps = [MICRO_STEP if name.startswith(MICRO_STATES) else step for name in states]
        by_state = [central(h * e, np.zeros(6)) for h, e in zip(steps, np.eye(nx))]
        by_input = [central(np.zeros(nx), step * e) for e in np.eye(6)]
        A, C = (np.array([c[k] for c in by_state]).T for k in (0, 1))
        B, D = (np.array([c[k] for c in by_input]).T for k in (0, 1))
        model.terminate()
    finally:
        model.freeInstance()
        shutil.rmtree(unzip, ignore_errors=True)
    return StateSpace(A, B, C, D, states)
