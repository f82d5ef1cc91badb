"""The measurement's uncertainty budget: what each reported 95 % interval is made of.

A campaign's measured error of a line and DOF is the controller's reconstruction of the
platform's motion from its accelerometers, and it differs from the platform's true error by

- the acquisition's **noise** over the window (the controller's own interval, Student's t from
  its noise check: ``Controller.ampCiPct``, ``phaseCiDeg``);
- what the **calibration** leaves: every channel's true axis (sensitivity, transverse
  sensitivity, tilt) differs from the one the controller uses by an error whose covariance the
  calibration states (the sensors' class for the nominal axes; the refinement's posterior after
  ``calibration = "self"``), propagated through the least-squares map to each line and DOF
  (:func:`mvp.calibration.dof_uncertainty`, linearised at the targets);
- the **acquisition chain**'s tolerance: the controller undoes the stated delay and anti-alias
  filter, and a delay or cut-off known only within its tolerance leaves an amplitude and a
  relative-phase error per line (:func:`mvp.calibration.chain_uncertainty`).

The three are independent and add in quadrature: the reported half-width is
``sqrt(ci_noise^2 + (k sigma_cal)^2 + (k sigma_chain)^2)`` with the noise's own 95 % interval and
the coverage factor ``k = K_SYSTEMATIC = 2.576`` on the systematic terms. Why not 1.96: the
noise is drawn anew in every window, but a campaign's calibration error is one draw that every
line and DOF of the campaign shares (a DOF's errors at the three lines of trial2 move together),
so 95 % per value would leave a whole DOF uncovered in one campaign of twenty; at 2.576 (99 %
per value) the twelve DOF groups of a campaign (amplitude and phase of six DOF) are covered
together in about nine campaigns of ten, so at least 90 % of one campaign's values hold the
truth in nearly every campaign. Units: amplitude errors in percent of the DOF's target, phases
in degrees (the paper's relative phase, so line 1's Ax has no phase term).

Decisions (:func:`verdict`) follow the usual rule of conformity with a measurement uncertainty
U (95 %): a tolerance T is **met** on a DOF when ``|error| + U <= T`` at every line; it is **not
verifiable** when ``U > T`` at some line (no result of this measurement could show it met); else
it is **not met** (the measurement does not show it met).

Nothing here writes files or runs FMUs: the numbers come from the scenario and the calibration.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mvp import calibration as cal
from mvp.contract import DOF_NAMES
from mvp.scenario import Scenario

__all__ = ["Budget", "budget", "sensor_class", "target_phasors", "noise_sigma_dof", "verdict", "Z95",
           "K_SYSTEMATIC", "TOLERANCES", "verdict_tolerances", "format_capability", "window_noise_ci"]

#: the normal distribution's two-sided 95 % factor
Z95 = 1.959963984540054
#: the coverage factor of the systematic terms (calibration, chain): two-sided 99 % per value, since
#: one campaign's values share one calibration error (see the module docstring)
K_SYSTEMATIC = 2.5758293035489004
#: tolerances every verdict states (amplitude %, phase deg): the paper's precision spec
TOLERANCES = ((3.0, 1.0),)


def verdict_tolerances(scenario: Scenario) -> tuple[tuple[float, float], ...]:
    """The tolerances a run's verdict states: the scenario's own (if it states one) first, then
    :data:`TOLERANCES`."""
    c = scenario.controller
    own = [(c.amplitude_tolerance_pct, c.phase_tolerance_deg)] if (c.amplitude_tolerance_pct > 0
                                                                   and c.phase_tolerance_deg > 0) else []
    return tuple(dict.fromkeys(own + list(TOLERANCES)))


def sensor_class(scenario: Scenario) -> cal.SensorClass | None:
    """The sensors' class the scenario states (``[sensors]``), or None."""
    sn = scenario.sensors
    if not sn.class_stated:
        return None
    return cal.SensorClass(sn.sensitivity_tolerance, sn.transverse_tolerance, sn.misalignment_deg)


def target_phasors(scenario: Scenario) -> np.ndarray:
    """The targets as phasors A e^{j phi} (n_lines, 6), relative phase: the linearisation point."""
    a = np.array([ln.amplitude for ln in scenario.lines], float)
    p = np.radians(np.array([ln.phase_deg for ln in scenario.lines], float))
    return a * np.exp(1j * p)


@dataclass
class Budget:
    """The 1-sigma terms of every line and DOF besides the noise (arrays (n_lines, 6))."""
    calibration_amplitude_pct: np.ndarray
    calibration_phase_deg: np.ndarray
    chain_amplitude_pct: np.ndarray
    chain_phase_deg: np.ndarray
    method: str                           # the calibration's: "none" | "self" | "file"
    predicted_noise_amplitude_pct: np.ndarray | None = None   # 95 % of one window, from the noise model
    predicted_noise_phase_deg: np.ndarray | None = None

    def systematic(self) -> tuple[np.ndarray, np.ndarray]:
        """Half-widths of calibration and chain together, K_SYSTEMATIC sigma (amplitude %, phase deg)."""
        amp = K_SYSTEMATIC * np.hypot(self.calibration_amplitude_pct, self.chain_amplitude_pct)
        ph = K_SYSTEMATIC * np.hypot(self.calibration_phase_deg, self.chain_phase_deg)
        return amp, ph

    def combine(self, noise_amp_ci: np.ndarray | None, noise_phase_ci: np.ndarray | None):
        """The reported half-widths: the noise's 95 % interval and the systematic terms in quadrature.
        Without a noise check (``None``) the noise's interval is the one the scenario's noise model
        predicts for a window (:func:`noise_sigma_dof`), so a campaign without one still reports it."""
        amp, ph = self.systematic()
        if noise_amp_ci is None and self.predicted_noise_amplitude_pct is not None:
            noise_amp_ci, noise_phase_ci = self.predicted_noise_amplitude_pct, self.predicted_noise_phase_deg
        na = np.zeros_like(amp) if noise_amp_ci is None else np.nan_to_num(np.asarray(noise_amp_ci, float))
        nph = np.zeros_like(ph) if noise_phase_ci is None else np.nan_to_num(np.asarray(noise_phase_ci, float))
        return np.hypot(na, amp), np.hypot(nph, ph)

    def capability(self) -> tuple[np.ndarray, np.ndarray]:
        """95 % half-widths before the first drive: the systematic terms and the noise of one window
        as the scenario's noise model predicts it (what the layout and calibration can verify)."""
        amp, ph = self.systematic()
        if self.predicted_noise_amplitude_pct is not None:
            amp = np.hypot(amp, self.predicted_noise_amplitude_pct)
            ph = np.hypot(ph, self.predicted_noise_phase_deg)
        return amp, ph

    def table(self) -> list[dict]:
        """The budget as rows (source, size as the largest half-width over lines and DOF at its
        coverage factor, distribution, how it enters), for summary.json and the documentation."""
        def largest(x):
            x = np.asarray(x, float)
            x = x[np.isfinite(x)]
            return float(K_SYSTEMATIC * x.max()) if x.size else 0.0
        rows = [
            {"source": f"calibration ({self.method})", "amplitude_pct": largest(self.calibration_amplitude_pct),
             "phase_deg": largest(self.calibration_phase_deg), "coverage_factor": K_SYSTEMATIC,
             "distribution": "the class's uniform errors (prior) or the refinement's posterior, Gaussian",
             "enters": "each channel's axis error through the least-squares map to the line-DOF phasor"},
            {"source": "acquisition chain tolerance", "amplitude_pct": largest(self.chain_amplitude_pct),
             "phase_deg": largest(self.chain_phase_deg), "coverage_factor": K_SYSTEMATIC,
             "distribution": "uniform within the stated delay and cut-off tolerances",
             "enters": "the compensation's error, common to the channels of a line"},
        ]
        if self.predicted_noise_amplitude_pct is not None:
            rows.append({"source": "noise, one window (predicted; the run measures it)",
                         "amplitude_pct": float(np.nanmax(self.predicted_noise_amplitude_pct)),
                         "phase_deg": float(np.nanmax(self.predicted_noise_phase_deg)), "coverage_factor": Z95,
                         "distribution": "Gaussian (white noise over whole periods); Student's t once measured",
                         "enters": "each channel's phasor through the least-squares map"})
        return rows


def noise_sigma_dof(scenario: Scenario, calibration: cal.Calibration,
                    in_use: tuple[int, ...] | None = None) -> tuple[np.ndarray, np.ndarray] | None:
    """95 % half-widths (amplitude %, relative phase deg) of one window's noise as the scenario's
    noise model predicts it, through the least-squares map of the calibration's channels in use
    (:func:`window_noise_ci`). None without noise."""
    use = [k - 1 for k in (in_use or calibration.in_use)]
    S = cal.sensor_rows(calibration.position_m, calibration.direction)[use]
    return window_noise_ci(scenario, np.linalg.pinv(S))


def window_noise_ci(scenario: Scenario, sensor_to_dof: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """95 % half-widths (amplitude %, relative phase deg; (n_lines, 6)) of one window's noise as the
    scenario's noise model predicts it: white noise of density D over the Nyquist band, sigma =
    D sqrt(0.5/step) per sample, a phasor component sigma sqrt(2/N) over N samples, through
    ``sensor_to_dof`` (6 x the channels in use). None without noise."""
    n = scenario.noise
    if not n.density > 0:
        return None
    h = scenario.simulation.step_s
    samples = max(1, int(round(scenario.controller.window_s / h)))
    sigma = n.density * math.sqrt(0.5 / h) * math.sqrt(2.0 / samples)
    dof_sigma = sigma * np.sqrt(np.sum(np.asarray(sensor_to_dof) ** 2, axis=1))      # (6,) per component
    x = np.abs(target_phasors(scenario))
    with np.errstate(divide="ignore", invalid="ignore"):
        amp = np.where(x > 0, 100.0 * Z95 * dof_sigma / x, np.nan)
        ph_own = np.where(x > 0, np.degrees(dof_sigma / x), np.nan)
    ph = Z95 * np.hypot(ph_own, ph_own[0, 0])
    ph[0, 0] = 0.0
    return amp, ph


def budget(scenario: Scenario, calibration: cal.Calibration | None,
           in_use: tuple[int, ...] | None = None) -> Budget | None:
    """The budget of ``scenario`` with the controller's ``calibration`` (None when the scenario
    states neither a sensor class nor an acquisition chain: its intervals are the noise's, as before).
    ``in_use``: the channels (1-based) the controller fits with, if not all those the calibration
    kept (the sensor check may exclude one during the campaign)."""
    a = scenario.acquisition
    if calibration is None and a is None:
        return None
    shape = (scenario.n_lines, 6)
    x = target_phasors(scenario)
    if calibration is not None:
        ca, cp = cal.dof_uncertainty(calibration, x, in_use=in_use)
        ca, cp = np.nan_to_num(ca), np.nan_to_num(cp)
    else:
        ca, cp = np.zeros(shape), np.zeros(shape)
    if a is not None and (a.delay_tolerance_samples > 0 or a.anti_alias_tolerance_pct > 0):
        f = np.array([ln.frequency_Hz for ln in scenario.lines])
        sa, sp = cal.chain_uncertainty(f, a.delay_samples, scenario.simulation.step_s, a.anti_alias_hz,
                                       a.anti_alias_order, a.delay_tolerance_samples, a.anti_alias_tolerance_pct)
        chain_a, chain_p = np.repeat(np.asarray(sa)[:, None], 6, 1), np.repeat(np.asarray(sp)[:, None], 6, 1)
        chain_p = chain_p.copy()
        chain_p[0, 0] = 0.0
    else:
        chain_a, chain_p = np.zeros(shape), np.zeros(shape)
    zero = np.abs(x) == 0
    for arr in (ca, cp, chain_a, chain_p):
        arr[zero] = np.nan
    predicted = noise_sigma_dof(scenario, calibration, in_use) if calibration is not None else None
    return Budget(ca, cp, chain_a, chain_p, calibration.method if calibration is not None else "none",
                  *(predicted if predicted is not None else (None, None)))


def verdict(amplitude_error_pct: np.ndarray, phase_error_deg: np.ndarray, amplitude_ci_pct: np.ndarray | None,
            phase_ci_deg: np.ndarray | None, tolerances=TOLERANCES) -> list[dict]:
    """Per tolerance (amplitude %, phase deg): per DOF "met", "not met" or "not verifiable" (see the
    module docstring), the overall word, and the worst line-DOF. Arrays are (n_lines, 6); NaN errors
    (zero targets) are left out; without intervals U = 0."""
    ea, ep = np.abs(np.asarray(amplitude_error_pct, float)), np.abs(np.asarray(phase_error_deg, float))
    ua = np.zeros_like(ea) if amplitude_ci_pct is None else np.nan_to_num(np.asarray(amplitude_ci_pct, float))
    up = np.zeros_like(ep) if phase_ci_deg is None else np.nan_to_num(np.asarray(phase_ci_deg, float))
    out = []
    for tol_a, tol_p in tolerances:
        per_dof = {}
        for d, dof in enumerate(DOF_NAMES):
            va, vp = np.isfinite(ea[:, d]), np.isfinite(ep[:, d])
            if not (va.any() or vp.any()):
                continue
            if (ua[va, d] > tol_a).any() or (up[vp, d] > tol_p).any():
                per_dof[dof] = "not verifiable"
            elif (ea[va, d] + ua[va, d] <= tol_a).all() and (ep[vp, d] + up[vp, d] <= tol_p).all():
                per_dof[dof] = "met"
            else:
                per_dof[dof] = "not met"
        words = set(per_dof.values())
        overall = "met" if words == {"met"} else ("not met" if "not met" in words else "not verifiable")
        # the worst line-DOF: the largest share of its tolerance that error and interval take together
        share = np.fmax(np.where(np.isfinite(ea), (ea + ua) / tol_a, -np.inf),
                        np.where(np.isfinite(ep), (ep + up) / tol_p, -np.inf))
        i, d = divmod(int(np.argmax(share)), 6)
        out.append({"amplitude_tolerance_pct": tol_a, "phase_tolerance_deg": tol_p, "overall": overall,
                    "dof": per_dof,
                    "not_verifiable": [k for k, v in per_dof.items() if v == "not verifiable"],
                    "worst": {"line": i + 1, "dof": DOF_NAMES[d], "amplitude_error_pct": float(ea[i, d]),
                              "amplitude_ci95_pct": float(ua[i, d]),
                              "phase_error_deg": float(ep[i, d]) if np.isfinite(ep[i, d]) else None,
                              "phase_ci95_deg": float(up[i, d]), "share_of_tolerance": float(share[i, d])}})
    return out


def format_capability(scenario: Scenario, b: Budget, tolerances=TOLERANCES) -> list[str]:
    """Lines for ``check`` and the run's start: per DOF the 95 % half-width the layout, the
    calibration and the chain allow (largest over lines), and the DOFs that cannot be verified."""
    amp, ph = b.capability()
    lines = [f"{scenario.name}: measurement capability (the reported half-widths: noise 95 %, calibration "
             f"and chain {K_SYSTEMATIC:.2f} sigma; calibration {b.method}; largest over lines): "
             + ", ".join(f"{dof} +-{np.nanmax(amp[:, d]):.2g} % / +-{np.nanmax(ph[:, d]):.2g} deg"
                         for d, dof in enumerate(DOF_NAMES) if np.isfinite(amp[:, d]).any())]
    for tol_a, tol_p in tolerances:
        bad = [dof for d, dof in enumerate(DOF_NAMES) if np.isfinite(amp[:, d]).any()
               and (np.nanmax(amp[:, d]) > tol_a or np.nanmax(ph[:, d]) > tol_p)]
        if not bad:
            lines.append(f"{scenario.name}: every DOF verifiable at {tol_a:g} % / {tol_p:g} deg with this layout "
                         f"and calibration")
        for d, dof in enumerate(DOF_NAMES):
            if dof not in bad:
                continue
            wa, wp = float(np.nanmax(amp[:, d])), float(np.nanmax(ph[:, d]))
            lines.append(f"{scenario.name}: {dof}: +-{wa:.2g} % / +-{wp:.2g} deg from the sensors' calibration "
                         f"and the chain, tolerance {tol_a:g} % / {tol_p:g} deg: not verifiable with this "
                         f"layout and calibration")
    return lines
