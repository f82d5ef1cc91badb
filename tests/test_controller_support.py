"""Helpers of the controller tests (no tests here): the Controller FMU driven sample by sample,
the plants it is closed around, and the settings of the float64 law for the same parameters.

- :class:`ControllerFMU`: the compiled ``fmus/build/Controller.fmu`` through fmpy's
  low-level calls (preallocated ctypes buffers: about 6 us per sample), with the
  FMU's log messages captured.
- :class:`ExactPlant`: a linear plant whose loop response at the line frequencies is
  *exactly* the controller's model H(w)^-1 (a short real FIR in front of the
  exact zero-order-hold plant cancels the Co-Simulation hold): against it the
  first drive F_0 = H A is already right, so every error is the numerical floor.
- :func:`run_loop`: plant stepped first, then the controller (tick k reads the
  plant output at the end of the step over which legForce of tick k-1 was held),
  the same coupling as :func:`mvp.control_law.simulate`.
"""
from __future__ import annotations

import ctypes
import shutil
from dataclasses import dataclass

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CallbackAllocateMemoryTYPE, \
    fmi2CallbackFreeMemoryTYPE, calloc, free, fmi2OK

from mvp import model
from oracles import control_law
from mvp.contract import MAX_SENSORS
from mvp.paths import built_fmu

TS = 1e-4          # s, the controller's default sample period
N_LINES = 8        # capacity of the FMU
SIM_TABLE4 = dict(  # paper Sec. 4.3 (scenario sim-table4): the FMU's defaults
    lineFreq=[50.0, 80.0],
    targetAmp=[0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.06, 0.05, 0.04, 0.03, 0.02, 0.01],
    targetPhase=[10, 20, 30, 40, 50, 60, 30, 20, 10, 40, 50, 60])


def controller_parameters(**overrides) -> dict:
    """FMU parameter values: sim-table4 with ``overrides`` (arrays padded to 8 lines)."""
    p = {"nLines": 2, **SIM_TABLE4, "ampTolPct": 0.0, "phaseTolDeg": 0.0, "maxIterations": 8,
         "initialRampTime": 1.0, "rampTime": 0.5, "settleTime": 1.0, "windowTime": 0.2}
    p.update(overrides)
    for name, size in (("lineFreq", N_LINES), ("targetAmp", 6 * N_LINES), ("targetPhase", 6 * N_LINES)):
        values = list(p[name])
        p[name] = values + [0.0] * (size - len(values))
    return p


class ControllerFMU:
    """The Controller FMU, one tick per :meth:`step`."""

    def __init__(self, fmu=None, **params):
        path = str(fmu or built_fmu("Controller"))
        self.md = read_model_description(path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self._dir = extract(path)
        self.messages: list[tuple[int, str, str]] = []   # (status, category, message)
        self._fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self._dir,
                              modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="controller")
        self._fmu.instantiate(callbacks=self._callbacks(), loggingOn=True)
        self._fmu.setupExperiment(startTime=0.0)
        self._fmu.enterInitializationMode()
        for name, value in params.items():
            self.set(name, value)
        self.time = 0.0
        self._in = self._buffer("sensorAccel", MAX_SENSORS, ctypes.c_double)     # every channel
        self._out = self._buffer("legForce", 6, ctypes.c_double)
        self._status = self._buffer(None, 3, ctypes.c_int, ["iteration", "state", "acquisitions"])

    def _callbacks(self):
        def log(env, name, status, category, message):
            self.messages.append((status, category.decode(), message.decode()))
        self._logger = fmi2CallbackLoggerTYPE(log)
        cb = fmi2CallbackFunctions()
        cb.logger = self._logger
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._cb = cb
        return cb

    def _buffer(self, base, n, ctype, names=None):
        names = names or [f"{base}[{i}]" for i in range(1, n + 1)]
        return (ctypes.c_uint * n)(*[self.vr[k] for k in names]), (ctype * n)()

    def set(self, name: str, value) -> None:
        """Set a parameter or input by name; lists are spread over name[1..]."""
        values = list(value) if np.ndim(value) else [value]
        names = [f"{name}[{i}]" for i in range(1, len(values) + 1)] if np.ndim(value) else [name]
        for n, v in zip(names, values):
            if self.types[n] == "Integer":
                self._fmu.setInteger([self.vr[n]], [int(v)])
            else:
                self._fmu.setReal([self.vr[n]], [float(v)])

    def initialize(self) -> int:
        """fmi2ExitInitializationMode (the configuration tick); returns its fmi2Status."""
        return self._fmu.fmi2ExitInitializationMode(self._fmu.component)

    def step(self, sensor_accel) -> np.ndarray:
        """Set sensorAccel (the channels given: 6 for the six-sensor layout, up to MAX_SENSORS; the rest
        0), one doStep of one sample; returns legForce (6,)."""
        vr, buf = self._in
        values = [float(a) for a in sensor_accel]
        buf[:] = values + [0.0] * (MAX_SENSORS - len(values))
        f = self._fmu
        f.fmi2SetReal(f.component, vr, MAX_SENSORS, buf)
        status = f.fmi2DoStep(f.component, self.time, TS, 1)
        assert status == fmi2OK, status
        self.time += TS
        return self.force()

    def force(self) -> np.ndarray:
        vr, buf = self._out
        self._fmu.fmi2GetReal(self._fmu.component, vr, 6, buf)
        return np.array(buf[:])

    def status(self) -> tuple[int, int, int]:
        """(iteration, state, acquisitions)."""
        vr, buf = self._status
        self._fmu.fmi2GetInteger(self._fmu.component, vr, 3, buf)
        return buf[0], buf[1], buf[2]

    def reals(self, base: str, n: int) -> np.ndarray:
        return np.array(self._fmu.getReal([self.vr[f"{base}[{i}]"] for i in range(1, n + 1)]))

    def real(self, name: str) -> float:
        return self._fmu.getReal([self.vr[name]])[0]

    def integer(self, name: str) -> int:
        return self._fmu.getInteger([self.vr[name]])[0]

    def close(self) -> None:
        self._fmu.freeInstance()
        shutil.rmtree(self._dir, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


# ---- plants ---------------------------------------------------------------------------

def zoh_plant(platform: model.Platform, sample_period_s: float = TS) -> control_law.LinearPlant:
    """The exact zero-order-hold discretisation of eq. (1) for ``platform``, sensor outputs."""
    return control_law.LinearPlant.zero_order_hold(
        model.mass_matrix(platform), model.damping_matrix(platform), model.stiffness_matrix(platform),
        model.jacobian(platform), model.sensor_matrix(platform), sample_period_s)


class ExactPlant:
    """W(z) then ``inner``: W a real 6x6 FIR with 2 taps per line chosen so that the loop
    response seen by the controller at every line frequency is exactly H(w_i)^-1."""

    def __init__(self, inner: control_law.LinearPlant, freqs_hz, H, sensor_to_dof, sample_period_s: float = TS):
        z = np.exp(2j * np.pi * np.asarray(freqs_hz) * sample_period_s)
        taps = 2 * len(z)
        wanted = np.array([np.linalg.solve(sensor_to_dof @ inner.response(zi), np.linalg.inv(Hi))
                           for zi, Hi in zip(z, H)])
        powers = z[:, None] ** -np.arange(taps)
        A = np.vstack([powers.real, powers.imag])
        rhs = np.concatenate([wanted.real, wanted.imag]).reshape(taps, 36)
        self.W = np.linalg.solve(A, rhs).reshape(taps, 6, 6)
        self.inner = inner
        self._history = np.zeros((taps - 1, 6))    # the last taps-1 inputs, oldest first

    def run(self, u: np.ndarray) -> np.ndarray:
        taps = len(self.W)
        ext = np.vstack([self._history, u])
        filtered = sum(ext[taps - 1 - m: taps - 1 - m + len(u)] @ self.W[m].T for m in range(taps))
        self._history = ext[-(taps - 1):]
        return self.inner.run(filtered)

    def step(self, u: np.ndarray) -> np.ndarray:
        """One sample (a tick-by-tick loop): the FIR from its history, then the inner plant's own
        step (its direct recursion: :meth:`run`'s vectorised path costs a dozen filter calls for a
        single row; the two agree to rounding)."""
        u = np.asarray(u, float)
        taps = len(self.W)
        filtered = u @ self.W[0].T
        for m in range(1, taps):
            filtered = filtered + self._history[taps - 1 - m] @ self.W[m].T
        self._history = np.vstack([self._history[1:], u]) if taps > 1 else self._history
        return self.inner.step(filtered)


# ---- settings of the float64 law for the same parameters --------------------------------

def law_settings(params: dict, platform: model.Platform, sensor_to_dof: np.ndarray) -> control_law.LawSettings:
    """:class:`mvp.control_law.LawSettings` for the FMU parameter values ``params``."""
    n = params["nLines"]
    freqs = np.asarray(params["lineFreq"][:n], float)
    return control_law.LawSettings(
        sample_period_s=TS, line_freq_hz=freqs,
        target_amp=np.asarray(params["targetAmp"][:6 * n], float).reshape(n, 6),
        target_phase_deg=np.asarray(params["targetPhase"][:6 * n], float).reshape(n, 6),
        force_per_accel=np.array([model.frf_force_per_accel(platform, f) for f in freqs]),
        sensor_to_dof=sensor_to_dof, settle_time_s=params["settleTime"], window_time_s=params["windowTime"],
        ramp_time_s=params["rampTime"], initial_ramp_time_s=params["initialRampTime"],
        max_iterations=params["maxIterations"], amp_tol_pct=params["ampTolPct"],
        phase_tol_deg=params["phaseTolDeg"], force_limit_n=params.get("forceLimit", 50.0),
        model_update=params.get("modelUpdate", 1), secant_min_step=params.get("secantMinStep", 0.01),
        io_delay_s=params.get("ioDelay", 0.0), noise_windows=params.get("noiseWindows", 0),
        identification=params.get("identification", 0), ident_level=params.get("identLevel", 0.5),
        ident_min_snr=params.get("identMinSnr", 10.0), ident_max_cond=params.get("identMaxCond", 1000.0),
        warn_err_pct=params.get("warnErrPct", 50.0), abort_err_pct=params.get("abortErrPct", 100.0),
        growth_tol_pct=params.get("growthTolPct", 0.5), stall_iterations=params.get("stallIterations", 3),
        window_max_factor=params.get("windowMaxFactor", 16), upper_radius_m=platform.upperRadius)


# ---- the closed loop ------------------------------------------------------------------------

@dataclass
class Acquisition:
    """What the FMU reported after one completed window."""
    tick: int
    iteration: int          # the level F_j that was measured
    meas_amp: np.ndarray    # (nL, 6)
    meas_phase_deg: np.ndarray
    amp_err_pct: np.ndarray
    phase_err_deg: np.ndarray
    max_amp_err_pct: float
    max_phase_err_deg: float


def run_loop(ctrl: ControllerFMU, plant, n_ticks: int, n_lines: int = 2):
    """Close ``ctrl`` around ``plant`` for ticks 1..n_ticks-1 (tick 0 is the initialization).

    Returns (leg forces (n_ticks, 6), acquisitions, final state)."""
    forces = np.zeros((n_ticks, 6))
    forces[0] = ctrl.force()
    acquisitions: list[Acquisition] = []
    seen = 0
    iteration = 0
    for k in range(1, n_ticks):
        forces[k] = ctrl.step(plant.step(forces[k - 1]))
        it, state, acq = ctrl.status()
        if acq != seen:
            seen = acq
            m = 6 * n_lines
            acquisitions.append(Acquisition(
                k, iteration, ctrl.reals("measAmp", m).reshape(n_lines, 6),
                ctrl.reals("measPhase", m).reshape(n_lines, 6), ctrl.reals("ampErrPct", m).reshape(n_lines, 6),
                ctrl.reals("phaseErrDeg", m).reshape(n_lines, 6), ctrl.real("maxAmpErrPct"),
                ctrl.real("maxPhaseErrDeg")))
        iteration = it
    return forces, acquisitions, ctrl.status()[1]


def ticks_for(params: dict, iterations: int) -> int:
    """Ticks needed to evaluate the drive levels F_0 .. F_iterations, plus one window."""
    s = lambda t: int(round(t / TS))  # noqa: E731
    first = 1 + s(params["initialRampTime"]) + s(params["settleTime"]) + s(params["windowTime"]) + 1
    per = s(params["rampTime"]) + s(params["settleTime"]) + s(params["windowTime"]) + 1
    return first + iterations * per + s(params["windowTime"]) + 2


def table(acquisitions, title: str) -> str:
    """Per-iteration maxima, like the paper's Table 4 (printed with pytest -s)."""
    lines = [title, "  iteration   max |amplitude error| %   max |phase error| deg"]
    for a in acquisitions:
        lines.append(f"  {a.iteration:9d}   {a.max_amp_err_pct:23.6g}   {a.max_phase_err_deg:20.6g}")
    return "\n".join(lines)


def paired_table(paper, secant, title: str) -> str:
    """Per-iteration maxima of the paper's law (modelUpdate = 0) beside the secant law (= 1)."""
    lines = [title,
             "  iteration   paper's law: max |amp err| %  max |phase err| deg   secant: max |amp err| %  max |phase err| deg"]
    for a, b in zip(paper, secant):
        lines.append(f"  {a.iteration:9d}   {a.max_amp_err_pct:28.4g}  {a.max_phase_err_deg:19.4g}"
                     f"   {b.max_amp_err_pct:23.4g}  {b.max_phase_err_deg:19.4g}")
    return "\n".join(lines)
