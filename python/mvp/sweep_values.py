"""A swept-sine scenario's start values for the SweepController FMU: the sweep, the profile, the
bands, the law, the ramps and the force limit, the accelerometers, and the table of H (force per
acceleration) the drive is formed from, from the controller's model or from a measured FRF.

Why H and not the FRF itself: near the loaded platform's modes the FRF (acceleration per force)
peaks while its inverse H is smooth (for the simplified plant H = (J')^-1 M - k/w^2 J - j c/w J,
a polynomial in 1/w), so H interpolates between a few table points; the FMU interpolates
f^2 H linearly in f (for that form a quadratic in f: its imaginary part exact, the error of its
real part (df/f)^2/4 of the mass term, 0.25 % at 2 Hz bins at 20 Hz; MVP.SweepFunctions.forcePerAccel).
"""
from __future__ import annotations

import math

import numpy as np

from mvp import model
from mvp.scenario import Scenario
from mvp.scenario_values import controller_start_values
from mvp.swept import LAWS

__all__ = ["controller_values", "model_table", "frf_table", "table_values", "TABLE_CAPACITY",
           "TABLE_SPACING_OCT"]

#: points the FMU's table holds (MVP.SweepFunctions.maxTable)
TABLE_CAPACITY = 64
#: the finest spacing of a table taken from a measured FRF, in octaves (its bins where they are coarser)
TABLE_SPACING_OCT = 1.0 / 16


def controller_values(scenario: Scenario, names: set[str], table: tuple[np.ndarray, np.ndarray]) -> dict:
    """Start values of the SweepController (whose variable ``names`` are given) for ``scenario``
    with the H ``table`` (frequencies (m,), force per acceleration (m, 6, 6)): the shared settings
    of a controller (sample period, ramps, force limit, the controller's model and accelerometers,
    by the names both FMUs have) and the sweep's own."""
    values = {k: v for k, v in controller_start_values(scenario).items() if k in names}
    s = scenario.sweep
    values.update({"startFreq": s.start_Hz, "stopFreq": s.stop_Hz, "sweepRateOct": s.rate_oct_per_min or 0.0,
                   "sweepRateHz": s.rate_Hz_per_s or 0.0, "updateLaw": LAWS[s.law], "correctionGain": s.gain,
                   "alpha": s.alpha, "blockTime": s.block_s, "nBreakpoints": len(s.breakpoint_Hz)})
    for b, (f, amp, phase) in enumerate(zip(s.breakpoint_Hz, s.breakpoint_amplitude, s.breakpoint_phase_deg)):
        values[f"bpFreq[{b + 1}]"] = f
        for d in range(6):
            values[f"bpAmp[{b * 6 + d + 1}]"] = amp[d]
            values[f"bpPhase[{b * 6 + d + 1}]"] = phase[d]
    for key, name in (("warning_amplitude_pct", "warnAmpPct"), ("warning_phase_deg", "warnPhaseDeg"),
                      ("abort_amplitude_pct", "abortAmpPct"), ("abort_phase_deg", "abortPhaseDeg")):
        values.update({f"{name}[{d + 1}]": v for d, v in enumerate(getattr(s, key))})
    values.update(table_values(*table))
    return values


def model_table(scenario: Scenario, controller_fmu) -> tuple[np.ndarray, np.ndarray]:
    """H of the controller's model (``[controller.model]`` over the FMU's defaults) at
    :data:`TABLE_CAPACITY` points log-spaced over the sweep."""
    known = model.parameter_defaults(controller_fmu)
    platform = model.load_platform(controller_fmu, **{k: v for k, v in scenario.controller.model.items()
                                                      if k in known})
    s = scenario.sweep
    freqs = np.geomspace(s.start_Hz, s.stop_Hz, TABLE_CAPACITY)
    return freqs, np.array([model.frf_force_per_accel(platform, f) for f in freqs])


def frf_table(frequency_Hz: np.ndarray, accel_per_force: np.ndarray, start_Hz: float,
              stop_Hz: float) -> tuple[np.ndarray, np.ndarray]:
    """H = the inverse of a measured FRF (``python -m mvp frf``'s bins and estimate), at bins spanning
    start_Hz..stop_Hz: every bin where the bins are at least :data:`TABLE_SPACING_OCT` apart, else
    one per that spacing, the bins at or beyond both ends kept. ValueError if the bins do not span
    the sweep or the table would exceed :data:`TABLE_CAPACITY`."""
    f = np.asarray(frequency_Hz, float)
    below, above = np.flatnonzero(f <= start_Hz * (1 + 1e-9)), np.flatnonzero(f >= stop_Hz * (1 - 1e-9))
    if not len(below) or not len(above):
        raise ValueError(f"the FRF's bins ({f[0]:g}-{f[-1]:g} Hz) do not span the sweep {start_Hz:g}-{stop_Hz:g} Hz")
    first, last = below[-1], above[0]
    chosen = [first]
    ratio = 2.0 ** TABLE_SPACING_OCT
    for i in range(first + 1, last):
        if f[i] >= f[chosen[-1]] * ratio * (1 - 1e-9) and f[last] >= f[i] * math.sqrt(ratio):
            chosen.append(i)
    chosen.append(last)
    if len(chosen) > TABLE_CAPACITY:
        raise ValueError(f"the FRF gives {len(chosen)} table points over the sweep; the controller holds "
                         f"{TABLE_CAPACITY} (a coarser FRF resolution, --period)")
    G = np.asarray(accel_per_force)[chosen]
    return f[chosen], np.linalg.inv(G)


def table_values(freqs: np.ndarray, H: np.ndarray) -> dict:
    """The table as the FMU's parameters: nTable, tableFreq[i], hinvRe[k], hinvIm[k]
    (k = (i - 1)*36 + (leg - 1)*6 + DOF)."""
    if not 2 <= len(freqs) <= TABLE_CAPACITY:
        raise ValueError(f"a table of 2 to {TABLE_CAPACITY} points, not {len(freqs)}")
    values: dict = {"nTable": len(freqs)}
    values.update({f"tableFreq[{i + 1}]": float(f) for i, f in enumerate(freqs)})
    flat = np.asarray(H, complex).reshape(len(freqs), 36)
    for i in range(len(freqs)):
        for k in range(36):
            values[f"hinvRe[{i * 36 + k + 1}]"] = float(flat[i, k].real)
            values[f"hinvIm[{i * 36 + k + 1}]"] = float(flat[i, k].imag)
    return values
