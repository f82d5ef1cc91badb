"""What a stepped-sine survey produced, as numbers, text and a figure.

Each step is a one-line campaign (:func:`mvp.scenario.step_scenario`) whose records are the
fixed-line campaign's (:class:`mvp.records.IterationRecord`); a step is judged at its last
acquisition. :func:`step_entry` is a step's entry of summary.json's ``steps``;
:func:`survey_verdicts` judges all steps together with :func:`mvp.uncertainty.verdict` (the steps
are its "lines"), so :func:`mvp.report.verdict_sentence` words it and names the worst step by its
frequency; :func:`format_steps` is table.txt and the progress's end; :func:`steps_csv` is
steps.csv; :func:`profile_figure` draws achieved against profile per DOF with the bands.
"""
from __future__ import annotations

import csv
import io
from typing import Any

import numpy as np

from mvp.contract import DOF_NAMES
from mvp.records import IterationRecord
from mvp.report import _num, iteration_entry, max_abs, record_errors, targets, verdict_sentence
from mvp.scenario import Scenario
from mvp.stepped import profile_at
from mvp.uncertainty import TOLERANCES, verdict

__all__ = ["step_entry", "survey_tolerances", "survey_verdicts", "format_verdicts", "format_steps", "steps_csv",
           "profile_figure"]


def _vector(values) -> list:
    return [_num(v) for v in np.asarray(values, float).ravel()]


def step_entry(k: int, scenario: Scenario, records: list[IterationRecord], status: str, message: str,
               simulated_time_s: float, wall_time_s: float, run: dict[str, Any] | None = None) -> dict[str, Any]:
    """summary.json's entry of step ``k`` (0-based) of ``scenario``'s survey (``scenario`` is the
    step's own, :func:`mvp.scenario.step_scenario`): how it ended, ``iterations`` (updates after F0
    at its last acquisition), the four maxima there and the per-DOF values behind them, and every
    acquisition's entry (``acquisitions``, as a fixed-line summary's ``iterations``)."""
    f, ta, tp = targets(scenario)
    survey = scenario.stepped
    entry: dict[str, Any] = {"step": k + 1, "frequency_Hz": float(f[0]),
                             "nominal_frequency_Hz": float(survey.nominal_frequencies_Hz[k]),
                             "status": status, "message": message, "iterations": None,
                             "max_amplitude_error_pct": None, "max_phase_error_deg": None,
                             "true_max_amplitude_error_pct": None, "true_max_phase_error_deg": None,
                             "target_amplitude": _vector(ta[0]), "target_phase_deg": _vector(tp[0]),
                             "simulated_time_s": simulated_time_s, "wall_time_s": wall_time_s}
    if records:
        last = records[-1]
        ea, ep = record_errors(last, ta, tp, "measured")
        entry.update(iterations=int(last.iteration), max_amplitude_error_pct=_num(max_abs(ea)),
                     max_phase_error_deg=_num(max_abs(ep)), amplitude=_vector(last.measured_amplitude[0]),
                     phase_deg=_vector(last.measured_phase_deg[0]), amplitude_error_pct=_vector(ea[0]),
                     phase_error_deg=_vector(ep[0]))
        if last.amplitude_ci_pct is not None:
            entry.update(amplitude_error_ci95_pct=_vector(last.amplitude_ci_pct[0]),
                         phase_error_ci95_deg=_vector(last.phase_ci_deg[0]))
        if last.true_amplitude is not None:
            tea, tep = record_errors(last, ta, tp, "true")
            entry.update(true_max_amplitude_error_pct=_num(max_abs(tea)), true_max_phase_error_deg=_num(max_abs(tep)),
                         true_amplitude=_vector(last.true_amplitude[0]), true_phase_deg=_vector(last.true_phase_deg[0]),
                         true_amplitude_error_pct=_vector(tea[0]), true_phase_error_deg=_vector(tep[0]))
        if last.peak_leg_force_N is not None:
            entry["peak_leg_force_N"] = _num(last.peak_leg_force_N)
    for key in ("verdict", "controller_report", "link_counters", "rig", "rig_goodbye", "adc_clipped_samples"):
        if run and key in run:
            entry[key] = run[key]
    entry["acquisitions"] = [iteration_entry(r, scenario) for r in records]
    return entry


def survey_tolerances(scenario: Scenario) -> tuple[tuple[float, float], ...]:
    """The survey's acceptance (``[stepped]``'s tolerance) first, then :data:`mvp.uncertainty.TOLERANCES`."""
    s = scenario.stepped
    return tuple(dict.fromkeys([(s.amplitude_tolerance_pct, s.phase_tolerance_deg)] + list(TOLERANCES)))


def _stack(steps: list[dict], key: str) -> np.ndarray:
    return np.array([[np.nan if v is None else v for v in s[key]] for s in steps], float)


def survey_verdicts(scenario: Scenario, steps: list[dict]) -> dict[str, list[dict]]:
    """The verdicts over the measured steps (those with an acquisition): ``measured`` at
    :func:`survey_tolerances` with each step's reported 95 % intervals, ``true`` (the master's
    phasors of the plant's motion, no interval) at the survey's acceptance. The steps are the
    verdict's lines (``worst.line`` is a position in ``frequency_Hz``, the measured steps')."""
    done = [s for s in steps if s.get("amplitude_error_pct") is not None]
    if not done:
        return {}
    ea, ep = _stack(done, "amplitude_error_pct"), _stack(done, "phase_error_deg")
    ci = all("amplitude_error_ci95_pct" in s for s in done)
    out = {"frequency_Hz": [s["frequency_Hz"] for s in done],
           "measured": verdict(ea, ep, _stack(done, "amplitude_error_ci95_pct") if ci else None,
                               _stack(done, "phase_error_ci95_deg") if ci else None, survey_tolerances(scenario))}
    if all("true_amplitude_error_pct" in s for s in done):
        out["true"] = verdict(_stack(done, "true_amplitude_error_pct"), _stack(done, "true_phase_error_deg"),
                              None, None, survey_tolerances(scenario)[:1])
    return out


def format_verdicts(scenario: Scenario, verdicts: dict, n_steps: int) -> str:
    """The survey's verdict lines (:func:`mvp.report.verdict_sentence`), the acceptance on the true
    motion last; empty without a measured step."""
    if not verdicts:
        return ""
    f = verdicts["frequency_Hz"]
    of = f"{len(f)} of {n_steps} steps"
    lines = [f"{scenario.name}: measured, {of}: {verdict_sentence(v, f)}" for v in verdicts["measured"]]
    lines += [f"{scenario.name}: true, {of}: {verdict_sentence(v, f)}" for v in verdicts.get("true", [])]
    return "\n".join(lines)


def format_steps(scenario: Scenario, steps: list[dict]) -> str:
    """A line per step: frequency, how it ended, iterations and the four maxima (table.txt)."""
    s = scenario.stepped
    out = [f"{scenario.name}: {scenario.title}",
           f"stepped sine, {s.n_steps} steps; per step at its last acquisition: max over the DOF of |amplitude "
           f"error| (%) and |phase error| (deg), measured (the controller's) and true (the platform's); "
           f"acceptance {s.amplitude_tolerance_pct:g} % / {s.phase_tolerance_deg:g} deg", "",
           f"{'step':>4s} {'f [Hz]':>8s} {'nominal':>8s} {'status':<22s} {'it.':>3s} {'meas. %':>8s} {'meas. deg':>9s} "
           f"{'true %':>8s} {'true deg':>9s}"]

    def cell(v, width, fmt):
        return f"{'-':>{width}s}" if v is None else f"{v:{width}{fmt}}"

    for e in steps:
        out.append(f"{e['step']:4d} {e['frequency_Hz']:8g} {e['nominal_frequency_Hz']:8.4g} {e['status']:<22s} "
                   f"{cell(e['iterations'], 3, 'd')} {cell(e['max_amplitude_error_pct'], 8, '.3f')} "
                   f"{cell(e['max_phase_error_deg'], 9, '.3f')} {cell(e['true_max_amplitude_error_pct'], 8, '.3f')} "
                   f"{cell(e['true_max_phase_error_deg'], 9, '.3f')}")
    return "\n".join(out) + "\n"


STEP_COLUMNS = ("step", "frequency_Hz", "nominal_frequency_Hz", "status", "iterations", "dof", "target_amplitude",
                "amplitude", "amplitude_error_pct", "true_amplitude", "true_amplitude_error_pct", "target_phase_deg",
                "phase_deg", "phase_error_deg", "true_phase_deg", "true_phase_error_deg")


def steps_csv(steps: list[dict]) -> str:
    """steps.csv: a row per step and DOF (:data:`STEP_COLUMNS`), empty cells for missing values."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=STEP_COLUMNS, lineterminator="\n")
    w.writeheader()
    for e in steps:
        for d, dof in enumerate(DOF_NAMES):
            row = {k: e.get(k) for k in ("step", "frequency_Hz", "nominal_frequency_Hz", "status", "iterations")}
            row["dof"] = dof
            for k in STEP_COLUMNS[6:]:
                v = e.get(k)
                row[k] = "" if v is None or v[d] is None else repr(v[d])
            w.writerow({k: "" if v is None else v for k, v in row.items()})
    return buf.getvalue()


def profile_figure(scenario: Scenario, steps: list[dict]):
    """Per DOF (columns) against frequency: amplitude with the profile and its band, the amplitude
    error, the phase with the profile and its band, the phase error; the true motion (dots) and the
    controller's measurement (crosses) at each step's last acquisition."""
    from mvp.plots import profile_grid
    s = scenario.stepped
    tol_a, tol_p = s.amplitude_tolerance_pct, s.phase_tolerance_deg
    f_dense = np.geomspace(s.frequencies_Hz[0], s.frequencies_Hz[-1], 400)
    pa, pp = profile_at(s, f_dense)
    done = [e for e in steps if e.get("amplitude") is not None]
    f = np.array([e["frequency_Hz"] for e in done])

    def col(key):
        return _stack(done, key) if done and all(key in e for e in done) else None

    fig, axes = profile_grid(f_dense, pa, pp, tol_a, tol_p, f"±{tol_a:g} %")
    for d in range(len(DOF_NAMES)):
        for key, row, marker, label in (("true_amplitude", 0, "o", "true"), ("amplitude", 0, "x", "measured"),
                                        ("true_amplitude_error_pct", 1, "o", "true"),
                                        ("amplitude_error_pct", 1, "x", "measured"),
                                        ("true_phase_deg", 2, "o", "true"), ("phase_deg", 2, "x", "measured"),
                                        ("true_phase_error_deg", 3, "o", "true"),
                                        ("phase_error_deg", 3, "x", "measured")):
            values = col(key)
            if values is not None:
                axes[row, d].plot(f, values[:, d], marker, ms=4, ls="none", mfc="none" if marker == "o" else None,
                                  color="C0" if marker == "o" else "C3", label=label)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, frameon=False)
    fig.suptitle(f"{scenario.name}: achieved against the profile at each step's last acquisition, "
                 f"bands ±{tol_a:g} % / ±{tol_p:g} deg ({len(done)} of {s.n_steps} steps)")
    return fig
