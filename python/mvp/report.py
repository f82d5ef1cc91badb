"""What a campaign produced, as numbers: records, phasors, tables, summary.json.

Every master hands the same things over (:mod:`mvp.records`): an
:class:`~mvp.records.IterationRecord` per completed acquisition, the logged
:class:`~mvp.records.Series` and the run's :class:`~mvp.records.Outcome`.
This module turns them into numbers: phasors, errors, milestones, the content
of summary.json and the paper-style table. Files are :mod:`mvp.writer`'s job,
figures :mod:`mvp.plots`'; nothing here writes a file or imports matplotlib.

Conventions: DOF order Ax Ay Az (m/s2) Arx Ary Arz (rad/s2); phases are sine
phases in degrees, reported as the paper's relative phase
``phi_rel(A_i, w_j) = phi(A_i, w_j) - phi(A_x, w_1) + phi_target(A_x, w_1)``;
amplitude errors are ``100 (achieved - target) / target`` percent and phase
errors ``achieved - target`` wrapped to (-180, 180] degrees. A DOF with a zero
target amplitude has no relative error (``None``) and is left out of maxima.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from mvp.contract import DOF_NAMES
from mvp.records import IterationRecord, Outcome, Series
from mvp.scenario import Scenario

# ---------------------------------------------------------------------------
# numerics


def targets(scenario: Scenario) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(frequency_Hz (n_lines,), amplitude (n_lines, 6), phase_deg (n_lines, 6)) of ``scenario``."""
    f = np.array([ln.frequency_Hz for ln in scenario.lines])
    a = np.array([ln.amplitude for ln in scenario.lines])
    p = np.array([ln.phase_deg for ln in scenario.lines])
    return f, a, p


def line_phasors(time_s: np.ndarray, x: np.ndarray, frequency_Hz: np.ndarray) -> np.ndarray:
    """Complex amplitudes X (n_lines, channels) with x(t) ~ sum Re(X e^{j w t}).

    ``x`` has shape (n, channels) sampled at ``time_s`` (n,); the window should span a
    whole number of periods of every line (then the lines do not leak into each other).
    """
    w = 2 * np.pi * np.asarray(frequency_Hz)[:, None] * np.asarray(time_s)[None, :]
    basis = np.exp(-1j * w)                       # (n_lines, n)
    return (2.0 / len(time_s)) * basis @ np.asarray(x)


def wrap_deg(angle_deg: np.ndarray | float) -> np.ndarray:
    """Angle wrapped to (-180, 180] degrees."""
    a = np.asarray(angle_deg, dtype=float)
    return 180.0 - np.mod(180.0 - a, 360.0)


def relative_phase_deg(phasors: np.ndarray, target_phase_deg: np.ndarray) -> np.ndarray:
    """The paper's relative sine phase (n_lines, 6) of ``phasors`` (n_lines, 6):
    phase of each line and DOF minus that of Ax on line 1, plus Ax's target phase on line 1,
    wrapped to within 180 degrees of the target."""
    sine_phase = np.degrees(np.angle(phasors)) + 90.0
    rel = sine_phase - sine_phase[0, 0] + target_phase_deg[0, 0]
    return target_phase_deg + wrap_deg(rel - target_phase_deg)


def amplitude_error_pct(achieved: np.ndarray, target: np.ndarray) -> np.ndarray:
    """100 (achieved - target) / target; NaN where the target is zero."""
    target = np.asarray(target, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(target > 0, 100.0 * (np.asarray(achieved) - target) / np.where(target > 0, target, 1.0),
                        np.nan)


def phase_error_deg(achieved_deg: np.ndarray, target_deg: np.ndarray, target_amplitude: np.ndarray) -> np.ndarray:
    """achieved - target wrapped to (-180, 180] deg; NaN where the target amplitude is zero."""
    err = wrap_deg(np.asarray(achieved_deg) - np.asarray(target_deg))
    return np.where(np.asarray(target_amplitude) > 0, err, np.nan)


def max_abs(values: np.ndarray) -> float | None:
    """Largest |value| ignoring NaN (None if there is none)."""
    v = np.abs(np.asarray(values, dtype=float))
    v = v[np.isfinite(v)]
    return float(v.max()) if v.size else None


def amplitude_spectrum(x: np.ndarray, step_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Single-sided amplitude spectrum of ``x`` (n, channels) sampled every ``step_s`` s.

    Returns (frequency_Hz (m,), amplitude (m, channels)) scaled so that a sine of amplitude A
    whose period divides the record shows A at its line (rectangular window).
    """
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    spec = np.abs(np.fft.rfft(x - x.mean(axis=0), axis=0)) * (2.0 / n)
    spec[0] *= 0.5
    return np.fft.rfftfreq(n, step_s), spec


def record_errors(record: IterationRecord, target_amp: np.ndarray, target_phase: np.ndarray,
                  which: str = "measured") -> tuple[np.ndarray, np.ndarray]:
    """(amplitude error %, phase error deg), each (n_lines, 6), of the ``measured`` or ``true`` values."""
    amp = record.measured_amplitude if which == "measured" else record.true_amplitude
    ph = record.measured_phase_deg if which == "measured" else record.true_phase_deg
    return amplitude_error_pct(amp, target_amp), phase_error_deg(ph, target_phase, target_amp)


def first_iteration_within(records: list[IterationRecord], scenario: Scenario, amp_pct: float, phase_deg: float,
                           which: str = "measured") -> int | None:
    """The first iteration j whose every line and DOF is within ``amp_pct`` and ``phase_deg``
    (and stays within for every later record), or None."""
    _, ta, tp = targets(scenario)
    passing = []
    for r in records:
        if which == "true" and r.true_amplitude is None:
            return None
        ea, ep = record_errors(r, ta, tp, which)
        passing.append((max_abs(ea) or 0.0) < amp_pct and (max_abs(ep) or 0.0) < phase_deg)
    for i in range(len(records)):
        if all(passing[i:]):
            return records[i].iteration
    return None


def interval_coverage(record: IterationRecord, target_amp: np.ndarray, target_phase: np.ndarray) -> dict | None:
    """How many of the record's reported 95 % intervals contain the true error: a line-DOF's
    amplitude (phase) interval covers when |true error - measured error| <= its half-width. Counted
    over the line-DOF values with a target (amplitudes) and over the relative phases but line 1's
    Ax (the reference, 0 by definition). None without intervals or without the true motion."""
    if record.amplitude_ci_pct is None or record.true_amplitude is None:
        return None
    ea, ep = record_errors(record, target_amp, target_phase, "measured")
    ta, tp = record_errors(record, target_amp, target_phase, "true")
    amp_ok = np.abs(ta - ea) <= record.amplitude_ci_pct
    ph_ok = np.abs(wrap_deg(tp - ep)) <= record.phase_ci_deg
    amp_valid = np.isfinite(ea) & np.isfinite(ta)
    ph_valid = np.isfinite(ep) & np.isfinite(tp)
    ph_valid[0, 0] = False
    covered = int(amp_ok[amp_valid].sum() + ph_ok[ph_valid].sum())
    total = int(amp_valid.sum() + ph_valid.sum())
    return {"covered": covered, "total": total, "fraction": covered / total if total else None}


MILESTONES = ((1.0, 0.2), (0.1, 0.02), (3.0, 1.0))   # (amplitude %, phase deg): the paper's and a tighter one


# ---------------------------------------------------------------------------
# summary.json


def _num(x: Any) -> Any:
    """JSON-safe float (NaN -> None), rounded representation left to json."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def iteration_entry(record: IterationRecord, scenario: Scenario) -> dict[str, Any]:
    """The summary.json entry of one iteration: maxima and the full per-line, per-DOF table."""
    f, ta, tp = targets(scenario)
    ea, ep = record_errors(record, ta, tp, "measured")
    has_true = record.true_amplitude is not None
    if has_true:
        tea, tep = record_errors(record, ta, tp, "true")
    rows = []
    for i in range(len(f)):
        for d, dof in enumerate(DOF_NAMES):
            row = {
                "line": i + 1, "frequency_Hz": float(f[i]), "dof": dof,
                "target_amplitude": float(ta[i, d]), "amplitude": float(record.measured_amplitude[i, d]),
                "amplitude_error_pct": _num(ea[i, d]),
                "target_phase_deg": float(tp[i, d]), "phase_deg": float(record.measured_phase_deg[i, d]),
                "phase_error_deg": _num(ep[i, d]),
            }
            if record.amplitude_ci_pct is not None:
                row["amplitude_error_ci95_pct"] = _num(record.amplitude_ci_pct[i, d])
                row["phase_error_ci95_deg"] = _num(record.phase_ci_deg[i, d])
            if record.noise_amplitude_ci_pct is not None:
                row["amplitude_error_noise_ci95_pct"] = _num(record.noise_amplitude_ci_pct[i, d])
                row["phase_error_noise_ci95_deg"] = _num(record.noise_phase_ci_deg[i, d])
            if has_true:
                row.update({
                    "true_amplitude": float(record.true_amplitude[i, d]),
                    "true_amplitude_error_pct": _num(tea[i, d]),
                    "true_phase_deg": float(record.true_phase_deg[i, d]),
                    "true_phase_error_deg": _num(tep[i, d]),
                })
            rows.append(row)
    entry = {
        "iteration": record.iteration,
        "time_s": record.time_s,
        "controller_state": record.state,
        "max_amplitude_error_pct": _num(max_abs(ea)),
        "max_phase_error_deg": _num(max_abs(ep)),
    }
    if has_true:
        entry["true_max_amplitude_error_pct"] = _num(max_abs(tea))
        entry["true_max_phase_error_deg"] = _num(max_abs(tep))
    if record.controller_max_amplitude_error_pct is not None:
        entry["controller_reported_max_amplitude_error_pct"] = _num(record.controller_max_amplitude_error_pct)
        entry["controller_reported_max_phase_error_deg"] = _num(record.controller_max_phase_error_deg)
    if record.peak_leg_force_N is not None:
        entry["peak_leg_force_N"] = _num(record.peak_leg_force_N)
    if record.sensors_in_use is not None:
        entry["sensor_channels_in_use"] = list(record.sensors_in_use)
    coverage = interval_coverage(record, ta, tp)
    if coverage is not None:
        entry["interval_coverage"] = coverage
    entry["table"] = rows
    return entry


def summary(scenario: Scenario, records: list[IterationRecord], outcome: Outcome,
            run: dict[str, Any]) -> dict[str, Any]:
    """The content of summary.json. ``run`` carries the run's identity (run_id, master, plant
    FMU path, seed, ...), copied as is."""
    milestones = {}
    for amp, ph in MILESTONES:
        key = f"amplitude<{amp:g}%,phase<{ph:g}deg"
        milestones[key] = {"measured": first_iteration_within(records, scenario, amp, ph, "measured"),
                           "true": first_iteration_within(records, scenario, amp, ph, "true")}
    c, s, n = scenario.controller, scenario.simulation, scenario.noise
    return {
        "scenario": scenario.name,
        "title": scenario.title,
        "source": scenario.source,
        "assumptions": list(scenario.assumptions),
        **run,
        "status": outcome.status,
        "message": outcome.message,
        "simulated_time_s": outcome.simulated_time_s,
        "steps": outcome.steps,
        "wall_time_s": outcome.wall_time_s,
        "plant_parameters": scenario.plant.parameters,
        "controller": {k: getattr(c, k) for k in c.__dataclass_fields__},
        "simulation": {"step_s": s.step_s, "stop_time_s": s.stop_time_s, "coupling": s.coupling},
        "noise": {"seed": n.seed, "density": n.density, "adc_bits": n.adc_bits, "adc_full_scale": n.adc_full_scale,
                  "enabled": n.enabled},
        "lines": [{"frequency_Hz": ln.frequency_Hz, "target_amplitude": list(ln.amplitude),
                   "target_phase_deg": list(ln.phase_deg)} for ln in scenario.lines],
        "iterations_done": len(records),
        "milestones": milestones,
        "iterations": [iteration_entry(r, scenario) for r in records],
    }


# ---------------------------------------------------------------------------
# text: progress lines and the paper-style table


def progress_line(record: IterationRecord, scenario: Scenario) -> str:
    """One line per iteration for stdout."""
    _, ta, tp = targets(scenario)
    ea, ep = record_errors(record, ta, tp, "measured")
    text = (f"{scenario.name}: iteration {record.iteration:2d}  t = {record.time_s:7.3f} s  "
            f"max |amplitude error| {max_abs(ea) or 0:8.4f} %  max |phase error| {max_abs(ep) or 0:8.4f} deg")
    if record.true_amplitude is not None:
        tea, tep = record_errors(record, ta, tp, "true")
        text += f"  (true: {max_abs(tea) or 0:.4f} %, {max_abs(tep) or 0:.4f} deg)"
    return text


def format_table(scenario: Scenario, records: list[IterationRecord]) -> str:
    """A table like the paper's Tables 4-5: per line, target, initial (F0) and final achieved
    amplitude and phase of every DOF with their errors (the controller's measurement)."""
    if not records:
        return f"{scenario.name}: no completed iteration\n"
    f, ta, tp = targets(scenario)
    first, last = records[0], records[-1]
    cols = "".join(f"{d:>11s}" for d in DOF_NAMES)
    out = [f"{scenario.name}: {scenario.title}",
           f"amplitudes in m/s2 (Ax Ay Az) and rad/s2 (Arx Ary Arz); phases in deg (relative phase); "
           f"initial = iteration 0 (F0 = H A), final = iteration {last.iteration}"]

    def row(label: str, values, fmt: str) -> str:
        cells = "".join(("%11s" % "-") if v is None or not np.isfinite(v) else (fmt % v) for v in values)
        return f"  {label:<26s}{cells}"

    for i in range(len(f)):
        ea0, ep0 = record_errors(first, ta, tp)
        ea, ep = record_errors(last, ta, tp)
        out.append("")
        out.append(f"{f[i]:g} Hz{'':<22s}{cols}")
        out.append(row("target amplitude", ta[i], "%11.4f"))
        out.append(row("initial amplitude", first.measured_amplitude[i], "%11.4f"))
        out.append(row("  relative error (%)", ea0[i], "%11.2f"))
        out.append(row(f"final amplitude (it {last.iteration})", last.measured_amplitude[i], "%11.4f"))
        out.append(row("  relative error (%)", ea[i], "%11.3f"))
        if last.amplitude_ci_pct is not None:
            out.append(row("    95 % interval (+-%)", last.amplitude_ci_pct[i], "%11.3f"))
        out.append(row("target phase", tp[i], "%11.4f"))
        out.append(row("initial phase", first.measured_phase_deg[i], "%11.4f"))
        out.append(row("  error (deg)", ep0[i], "%11.4f"))
        out.append(row(f"final phase (it {last.iteration})", last.measured_phase_deg[i], "%11.4f"))
        out.append(row("  error (deg)", ep[i], "%11.4f"))
        if last.phase_ci_deg is not None:
            out.append(row("    95 % interval (+-deg)", last.phase_ci_deg[i], "%11.4f"))
        if last.true_amplitude is not None:
            tea, tep = record_errors(last, ta, tp, "true")
            out.append(row("  true amplitude error (%)", tea[i], "%11.3f"))
            out.append(row("  true phase error (deg)", tep[i], "%11.4f"))
    return "\n".join(out) + "\n"


def format_milestones(scenario: Scenario, records: list[IterationRecord]) -> str:
    """Which iteration first (and for good) met each milestone."""
    out = []
    for amp, ph in MILESTONES:
        m = first_iteration_within(records, scenario, amp, ph, "measured")
        t = first_iteration_within(records, scenario, amp, ph, "true")
        out.append(f"  within {amp:g} % and {ph:g} deg: iteration {'-' if m is None else m} (measured), "
                   f"{'-' if t is None else t} (true platform acceleration)")
    return "\n".join(out) + "\n"


def verdict_sentence(verdict: dict, frequency_Hz) -> str:
    """One tolerance's verdict (an entry of summary.json's ``verdict``) in words: met, not met or not
    verifiable, the worst line-DOF with its 95 % intervals, the DOFs that cannot be verified.
    ``frequency_Hz``: the lines' frequencies (the worst line is named by its frequency)."""
    v, w = verdict, verdict["worst"]
    # The true motion (a simulated plant's own output) has no measurement interval: its verdict
    # prints none rather than "+- 0".
    exact = not w.get("amplitude_ci95_pct") and not w.get("phase_ci95_deg")

    def interval(value) -> str:
        return "" if exact else f" +- {value:.3g}"
    phase = ("" if w.get("phase_error_deg") is None
             else f", |phase error| {w['phase_error_deg']:.3g} deg{interval(w['phase_ci95_deg'])}")
    text = (f"{v['amplitude_tolerance_pct']:g} % / {v['phase_tolerance_deg']:g} deg: {v['overall'].upper()}; "
            f"worst {w['dof']} at {frequency_Hz[w['line'] - 1]:g} Hz: |amplitude error| "
            f"{w['amplitude_error_pct']:.3g} %{interval(w['amplitude_ci95_pct'])}{phase}"
            f"{'' if exact else ' (95 %)'}")
    if v["not_verifiable"]:
        text += f"; not verifiable with this layout and calibration: {' '.join(v['not_verifiable'])}"
    return text


def format_verdict(scenario: Scenario, verdicts: list[dict]) -> str:
    """The verdict of the last acquisition, a line per tolerance (:func:`verdict_sentence`)."""
    f = [ln.frequency_Hz for ln in scenario.lines]
    return "\n".join(f"{scenario.name}: {verdict_sentence(v, f)}" for v in verdicts)
