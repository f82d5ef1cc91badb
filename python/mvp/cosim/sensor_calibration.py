"""The sensors' calibration a campaign uses: the nominal axes, a calibration file, or the
in-situ refinement (``[sensors] calibration = "self"``) from drives of its own.

The refinement's drives (:func:`calibration_drive`), before the campaign, on the same plant or
rig: one window with the drive off (the noise of every channel's phasor), then six patterns,
all lines at once (lines of different frequency are orthogonal over a window of whole
periods): pattern p of line i is the force the controller's model asks for a response
``level |A_i|`` in DOF p alone, ``F_ip = level |A_i| H_model(w_i) e_p`` (the controller's
identification patterns). Each pattern is cross-faded in over ``ramp_s`` (raised cosine),
held ``settle_s`` and recorded over ``window_s``, the scenario's own timing. Every channel's
phasor at every line of every pattern (6 x lines records) goes to
:func:`mvp.calibration.self_calibrate`, which fits each channel's effective axis to the
rigid-body constraint with the sensors' class as the prior.

The drives pass the scenario's noise and ADC on a stream of their own (seed + 7919), so the
campaign that follows sees the same noise with or without a calibration.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from mvp import calibration as cal
from mvp import model
from mvp.contract import MAX_SENSORS
from mvp.noise import AccelerometerNoise
from mvp.report import line_phasors
from mvp.uncertainty import sensor_class, target_phasors

__all__ = ["CalibrationDrive", "controller_layout", "calibration_for", "calibration_drive", "self_calibration",
           "controller_values", "expected_self_calibration", "NOISE_SEED_OFFSET"]

#: the calibration drives' noise stream: the scenario's seed plus this
NOISE_SEED_OFFSET = 7919


def controller_layout(p) -> tuple[np.ndarray, np.ndarray]:
    """The accelerometers the controller believes (positions (n, 3) m, axes (n, 3)) for the plan
    ``p``: the plant FMU's Modelica defaults with the controller's own sensor values."""
    values = {k: v for k, v in p.controller_values.items() if k.split("[")[0] in ("nSensors", "sensorPosition",
                                                                                   "sensorDirection")}
    platform = model.load_platform(p.physics_fmu, **values)
    return platform.sensor_positions, platform.sensor_directions


def calibration_for(p) -> cal.Calibration | None:
    """The calibration a plan starts from without running anything: a calibration file, or the
    nominal axes with the stated class (None when the scenario states no class and no file).
    ``"self"`` starts from the nominal one too; the campaign refines it (:func:`self_calibration`)."""
    sn = p.scenario.sensors
    position, direction = controller_layout(p)
    if sn.calibration not in ("none", "self"):
        c = cal.read_calibration(sn.calibration)
        if c.n_channels != len(position):
            raise ValueError(f"{sn.calibration}: position_m: {len(position)} channels (the scenario's "
                             f"[sensors] channels), got {c.n_channels}")
        return c
    cls = sensor_class(p.scenario)
    return None if cls is None else cal.Calibration.nominal(position, direction, cls)


def controller_values(c: cal.Calibration) -> dict[str, float]:
    """The controller's start values for calibration ``c``: its axes (and positions) as
    ``sensorDirection[k,j]``, ``sensorPosition[k,j]``, and ``sensorEnabled[k] = 0`` for the
    channels it found implausible."""
    out: dict[str, float] = {}
    for k in range(c.n_channels):
        for j in range(3):
            out[f"sensorDirection[{k + 1},{j + 1}]"] = float(c.direction[k, j])
            out[f"sensorPosition[{k + 1},{j + 1}]"] = float(c.position_m[k, j])
    for k in c.excluded:
        out[f"sensorEnabled[{k}]"] = 0.0
    return out


@dataclass
class CalibrationDrive:
    """The leg forces of the calibration drives and where their windows lie (log rows)."""
    leg_force_N: np.ndarray            # (n, 6) row k held over [t_k, t_k+1)
    noise_window: slice                # the drive-off window
    windows: list[slice]               # one per pattern (6)
    frequency_Hz: np.ndarray           # (n_lines,)
    pattern_force: np.ndarray          # (6, n_lines, 6) complex phasors: pattern, line, leg


def _raised_cosine(n: int) -> np.ndarray:
    return 0.5 - 0.5 * np.cos(np.pi * np.arange(1, n + 1) / n)


def calibration_drive(p, level: float = cal.CALIBRATION_LEVEL) -> CalibrationDrive:
    """The drives of the in-situ calibration for plan ``p`` (see the module docstring); scaled down
    if their peak would exceed the scenario's force limit."""
    sc, h = p.scenario, p.step_s
    c = sc.controller
    known = model.parameter_defaults(p.physics_fmu)
    platform = model.load_platform(p.physics_fmu, **{k: v for k, v in c.model.items() if k in known})
    freq = np.array([ln.frequency_Hz for ln in sc.lines])
    norms = np.linalg.norm(target_phasors(sc), axis=1)
    H = np.array([model.frf_force_per_accel(platform, f) for f in freq])          # (L, 6 legs, 6 DOF)
    patterns = np.transpose(level * norms[:, None, None] * H, (2, 0, 1))          # (pattern, line, leg)
    peak = np.abs(patterns).sum(axis=1).max()
    if peak > 0.8 * c.force_limit_N:
        patterns *= 0.8 * c.force_limit_N / peak
    window, settle, ramp = (int(round(x / h)) for x in (c.window_s, c.settle_s, c.ramp_s))
    segment = ramp + settle + window
    rows = window + 6 * segment
    t = np.arange(rows) * h
    # the complex force of every row, per line and leg: pattern k cross-faded in from pattern k - 1
    blend = np.concatenate([_raised_cosine(ramp), np.ones(settle + window)])
    phasor = np.zeros((rows, len(freq), 6), complex)
    windows = []
    for k in range(6):
        start = window + k * segment
        previous = patterns[k - 1] if k else np.zeros_like(patterns[0])
        phasor[start:start + segment] = previous + (patterns[k] - previous) * blend[:, None, None]
        windows.append(slice(start + ramp + settle, start + segment))
    phase = np.exp(2j * np.pi * freq[None, :] * t[:, None])                   # (n, L)
    force = np.imag(np.einsum("nl,nlj->nj", phase, phasor))                    # sine convention
    return CalibrationDrive(force, slice(0, window), windows, freq, patterns)


def _noise(p) -> AccelerometerNoise | None:
    sc = p.scenario
    if not sc.noise.enabled:
        return None
    spec = dataclasses.replace(sc.noise, seed=sc.noise.seed + NOISE_SEED_OFFSET)
    return AccelerometerNoise(spec, p.step_s, p.n_sensors, MAX_SENSORS)


def self_calibration(p, plant_fmu, plant_values: dict) -> cal.Calibration:
    """Run the calibration drives on ``plant_fmu`` (the plant, or the hardware adapter of a rig
    already started, with ``plant_values``) and refine the controller's axes from them."""
    from mvp.cosim.openloop import run_open_loop
    drive = calibration_drive(p)
    series = run_open_loop(plant_fmu, plant_values, drive.leg_force_N, p.step_s, _noise(p))
    position, direction = controller_layout(p)
    n = len(position)
    y = series.controller_input[:, :n]
    t = series.time_s
    records = [line_phasors(t[w], y[w], drive.frequency_Hz) for w in drive.windows]     # (L, n) each
    phasors = np.concatenate(records, axis=0)                                           # (6 L, n)
    quiet = y[drive.noise_window]
    samples = quiet.shape[0]
    sigma = np.std(quiet - quiet.mean(axis=0), axis=0) * np.sqrt(2.0 / samples)
    sigma = np.maximum(sigma, 1e-9 * np.abs(phasors).max(axis=0) + 1e-15)               # a noise-free plant
    cls = sensor_class(p.scenario)
    c = cal.self_calibrate(position, direction, cls, phasors, sigma)
    c.diagnostics.update({"drive_s": len(drive.leg_force_N) * p.step_s, "records": int(phasors.shape[0]),
                          "level": cal.CALIBRATION_LEVEL})
    return c


def expected_self_calibration(p) -> cal.Calibration:
    """What ``calibration = "self"`` is expected to leave, before it runs: the posterior the
    calibration drives' excitation and the scenario's noise model predict (the check's capability)."""
    sc = p.scenario
    position, direction = controller_layout(p)
    x = cal.calibration_patterns(target_phasors(sc))
    h = sc.simulation.step_s
    samples = max(1, int(round(sc.controller.window_s / h)))
    sigma = (sc.noise.density * np.sqrt(0.5 / h) if sc.noise.density > 0 else 1e-9) * np.sqrt(2.0 / samples)
    cls = sensor_class(sc)
    cov = cal.posterior_covariance(position, direction, cls, x, sigma)
    return cal.Calibration(position, direction, cov, cls, "self", diagnostics={"expected": True})
