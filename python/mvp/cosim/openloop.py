"""Open-loop runs of a plant FMU: prescribed leg forces in, accelerations out.

Used to check the plant FMUs against the model (tests) and to characterise
them (Table 3-style comparisons, nonlinearity). A closed loop with the
controller FMU is the master's job (:mod:`mvp.cosim.fmpy_master`).
"""
from __future__ import annotations

import ctypes
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mvp import frf, model
from mvp.contract import PLANT_INPUTS, PLANT_OUTPUTS, start_values, vector
from mvp.cosim.campaign import Campaign
from mvp.cosim.instance import Instance
from mvp.paths import built_fmu
from mvp.records import Series
from mvp.report import line_phasors as cosine_phasors
from mvp.report import targets

#: DOF labels of the characterisation tables (x y z translations, rx ry rz rotations)
DOF_NAMES = ("x", "y", "z", "rx", "ry", "rz")


def scalar_names(base: str, n: int = 6) -> list[str]:
    """``["base[1]", ..., "base[n]"]``: FMI names of a scalarised array (:func:`mvp.contract.vector`)."""
    return vector(base, n)


@dataclass
class PlantRun:
    """Outputs of an open-loop run, sampled at the end of every step."""
    time_s: np.ndarray            # (n,) end time of each step
    platform_accel: np.ndarray    # (n, 6) m/s^2, rad/s^2
    sensor_accel: np.ndarray      # (n, MAX_SENSORS) m/s^2 (0 beyond the plant's nSensors)


class Plant:
    """A plant FMU (any FMU with the plant interface) opened for Co-Simulation.

    ``Plant("SimplifiedPlant", payloadMass=10.0)`` loads the compiled FMU from
    ``fmus/build``; a path selects any other FMU with the plant's interface.
    """

    def __init__(self, fmu: str | Path, **params):
        path = Path(fmu) if str(fmu).endswith(".fmu") else built_fmu(str(fmu))
        self.path = path
        self.instance = Instance("plant", path, start_values(params))
        self.md, self.fmu = self.instance.md, self.instance.slave
        self.time_s = 0.0
        self._outputs = list(PLANT_OUTPUTS)
        self._forces = list(PLANT_INPUTS)

    def step(self, leg_force_N, dt_s: float) -> np.ndarray:
        """Hold ``leg_force_N`` (6,) over one step; returns the 6 + MAX_SENSORS outputs at its end."""
        self.instance.set_reals(dict(zip(self._forces, leg_force_N)), self.time_s)
        self.instance.step(self.time_s, dt_s)
        self.time_s += dt_s
        return self.instance.get_reals(self._outputs)

    def run(self, leg_force_N: np.ndarray, dt_s: float) -> PlantRun:
        """Apply the force samples ``leg_force_N`` (n, 6), each held for ``dt_s``."""
        out = np.array([self.step(f, dt_s) for f in leg_force_N])
        t = self.time_s - dt_s * len(leg_force_N) + dt_s * np.arange(1, len(leg_force_N) + 1)
        return PlantRun(t, out[:, :6], out[:, 6:])

    def close(self) -> None:
        self.instance.close()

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
    return np.array([model.frf_force_per_accel(platform, f) @ a for f, a in zip(freqs_hz, targets)])


def line_drive(freqs_hz: np.ndarray, force_phasors: np.ndarray, time_s: np.ndarray, onset_s: float) -> np.ndarray:
    """Leg forces (n, 6) at ``time_s``: the sum of lines Im(F e^{jwt}) with a raised-cosine onset."""
    lines = sum(np.imag(np.outer(np.exp(2j * np.pi * f * time_s), F)) for f, F in zip(freqs_hz, force_phasors))
    return raised_cosine_ramp(time_s, onset_s)[:, None] * lines


# ---------------------------------------------------------------------------
# open loop from a scenario: the paper's Table 3 experiment


def feedforward_force(scenario, time_s: np.ndarray, fmu: Path | None = None) -> np.ndarray:
    """The paper's initial drive F0 = H(w) A for every line, from the *controller's* model
    (``[controller.model]`` over the plant defaults of ``fmu``), with a raised-cosine onset of
    ``initial_ramp_s``: leg forces (n, 6) in N. This is not the controller: no measurement,
    no iteration; it reproduces the paper's Table 3 experiment in open loop."""
    known = model.parameter_defaults(fmu)       # the controller's model may also set e.g. ioDelay
    platform = model.load_platform(fmu, **{k: v for k, v in scenario.controller.model.items() if k in known})
    freqs, amplitude, phase_deg = targets(scenario)
    return line_drive(freqs, initial_forces(platform, freqs, amplitude * np.exp(1j * np.radians(phase_deg))),
                      np.asarray(time_s), scenario.controller.initial_ramp_s)


def run_open_loop(plant_fmu: Path, start_values_: dict[str, float], leg_force_N: np.ndarray, step_s: float,
                  noise=None) -> Series:
    """Step the plant FMU alone with ``leg_force_N`` (n, 6), row k held over [t_k, t_k+1).
    Returns a :class:`~mvp.records.Series` of n rows (outputs at t_k, as in the closed loop);
    ``controller_input`` is the accelerometer signal after ``noise`` (an
    :class:`~mvp.noise.AccelerometerNoise`, on its channels in use; or the clean one). The sensor
    columns are ``sensorAccel[1..MAX_SENSORS]`` (0 beyond the plant's nSensors)."""
    width = len(PLANT_OUTPUTS)
    with Instance("plant", plant_fmu, start_values_) as inst:
        n = leg_force_N.shape[0]
        force = np.ascontiguousarray(leg_force_N, dtype=float)
        out = np.zeros((n + 1, width))
        in_vr = inst.refs(PLANT_INPUTS, "input")
        out_vr = inst.refs(PLANT_OUTPUTS, "output")
        dbl = ctypes.POINTER(ctypes.c_double)
        base_out, base_in = out.ctypes.data, force.ctypes.data
        comp, six, n_out = inst.c, ctypes.c_size_t(6), ctypes.c_size_t(width)
        h_c, no_rollback = ctypes.c_double(step_s), ctypes.c_int(1)
        inst.check(inst.get_real(comp, out_vr, n_out, ctypes.cast(base_out, dbl)), "fmi2GetReal", 0.0)
        for k in range(n):
            t = k * step_s
            inst.check(inst.set_real(comp, in_vr, six, ctypes.cast(base_in + 48 * k, dbl)), "fmi2SetReal", t)
            inst.check(inst.do_step(comp, ctypes.c_double(t), h_c, no_rollback), "fmi2DoStep", t)
            inst.check(inst.get_real(comp, out_vr, n_out, ctypes.cast(base_out + 8 * width * (k + 1), dbl)),
                       "fmi2GetReal", t + step_s)
    out = out[:n]
    sensor = out[:, 6:]
    ctrl_in = noise.apply_array(sensor) if noise is not None else sensor.copy()
    return Series(time_s=np.arange(n) * step_s, platform_accel=out[:, :6], sensor_accel=sensor,
                  controller_input=ctrl_in, leg_force_N=force)


# ---------------------------------------------------------------------------
# the broadband FRF of the plant (or of the rig behind the hardware adapter)


def measure_frf(p, settings=None, noise: bool = True):
    """Drive the plan's plant (``p``: a :class:`mvp.cosim.campaign.Plan`; with the rig, the
    emulator is started as for a campaign) with :func:`mvp.frf.multisine` and estimate its
    frequency response (:class:`mvp.frf.FRFResult`): from the accelerometers through the
    scenario's noise and ADC (``noise``) and the sensor map of the plant, as the controller
    sees the rig, and from the true ``platformAccel``; ``adc_clipped`` says whether the ADC clipped
    (:func:`mvp.frf.adc_saturation`)."""
    s = settings or frf.FRFSettings()
    h = p.step_s
    force, freqs, recorded = frf.multisine(s, h)
    known = model.parameter_defaults(p.physics_fmu)        # the plant's values (its [sensors] ones included)
    sensor_to_dof = model.sensor_to_dof(model.load_platform(p.physics_fmu, **{
        k: v for k, v in p.plant_values.items() if k.split("[")[0] in known}))   # 6 x the channels in use
    used = sensor_to_dof.shape[1]
    with Campaign(p, "frf") as cp:
        series = run_open_loop(p.plant.fmu, cp.plant_values, force, h, cp.noise if noise else None)
    n_period, _ = s.samples(h)
    measured = series.controller_input[:, :used] @ sensor_to_dof.T
    H, coh, cond = frf.h1(force, measured, recorded, h, freqs, n_period)
    H_true, _, _ = frf.h1(force, series.platform_accel, recorded, h, freqs, n_period)
    clipped = frf.adc_saturation(cp.noise if noise else None, series.controller_input, series.sensor_accel,
                                 recorded, s.leg_force_rms_N)
    return frf.FRFResult(frequency_Hz=freqs, accel_per_force=H, coherence=coh, condition=cond,
                         true_accel_per_force=H_true, adc_clipped=clipped)
