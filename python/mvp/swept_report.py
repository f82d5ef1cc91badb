"""A swept sine's numbers and text: the summary's ``sweep`` entry, its verdict, the table and the
arrays of series.npz, from the master's per-block analysis (:class:`mvp.cosim.swept.BlockAnalysis`,
passed in as its arrays). The figure is :mod:`mvp.swept_plots`'s."""
from __future__ import annotations

import numpy as np

from mvp.contract import DOF_NAMES
from mvp.report import max_abs
from mvp.scenario import Scenario

__all__ = ["sweep_entry", "format_sweep", "series_arrays", "binned_maxima"]


def _worst(errors: np.ndarray, frequency_Hz: np.ndarray) -> dict:
    """The largest |error| of ``errors`` (m, 6; NaN where a DOF has no target), its DOF and block
    frequency (None without a judged value)."""
    if max_abs(errors) is None:
        return {"value": None, "dof": None, "frequency_Hz": None}
    i, d = np.unravel_index(int(np.nanargmax(np.abs(errors))), errors.shape)
    return {"value": float(abs(errors[i, d])), "dof": DOF_NAMES[d], "frequency_Hz": float(frequency_Hz[i])}


def sweep_entry(sc: Scenario, analysis, h_info: dict | None = None) -> dict:
    """The summary's ``sweep``: the sweep as run, the maxima over its blocks after the first tenth
    of an octave (measured and true; per DOF too, with where the worst was), the blocks beyond the
    warning and abort bands (while sweeping), and the verdict at the scenario's acceptance."""
    s = sc.sweep
    f = analysis.frequency_Hz
    judged = analysis.judged(s.judged_from_Hz)
    entry = {"start_Hz": s.start_Hz, "stop_Hz": s.stop_Hz, "rate_oct_per_min": s.rate_oct_per_min,
             "rate_Hz_per_s": s.rate_Hz_per_s, "duration_s": s.duration_s, "law": s.law,
             "gain": s.gain if s.law == "model-step" else s.alpha, "block_s": s.block_s, "h": h_info or {},
             "blocks": int(len(f)), "judged_from_Hz": s.judged_from_Hz, "blocks_judged": int(judged.sum()),
             "reached_Hz": float(f[-1]) if len(f) else None}
    for which, prefix in (("measured", ""), ("true", "true_")):
        amp, phase = analysis.errors[which]
        a, p = amp[judged], phase[judged]
        wa, wp = _worst(a, f[judged]), _worst(p, f[judged])
        entry[f"{prefix}max_amplitude_error_pct"] = wa["value"]
        entry[f"{prefix}max_phase_error_deg"] = wp["value"]
        entry[f"{prefix}worst_amplitude"] = wa
        entry[f"{prefix}worst_phase"] = wp
        entry[f"{prefix}per_dof"] = {dof: {"max_amplitude_error_pct": max_abs(a[:, d]),
                                           "max_phase_error_deg": max_abs(p[:, d])}
                                     for d, dof in enumerate(DOF_NAMES)}
    amp, phase = analysis.errors["measured"]
    for band in ("warning", "abort"):
        beyond = ((np.abs(amp) > np.asarray(getattr(s, f"{band}_amplitude_pct")))
                  | (np.abs(phase) > np.asarray(getattr(s, f"{band}_phase_deg")))).any(axis=1)
        entry[f"blocks_beyond_{band}"] = int(beyond.sum())
        if band == "abort" and beyond.any():        # where the controller aborted (its log says it too)
            i = int(np.flatnonzero(beyond)[0])
            entry["first_beyond_abort"] = {"frequency_Hz": float(f[i]),
                                           "amplitude_error_pct": [float(x) for x in amp[i]],
                                           "phase_error_deg": [float(x) for x in phase[i]]}
    entry["verdict"] = {which: _verdict(entry, prefix, s.amplitude_tolerance_pct, s.phase_tolerance_deg)
                        for which, prefix in (("measured", ""), ("true", "true_"))}
    return entry


def _verdict(entry: dict, prefix: str, amp_tol: float, phase_tol: float) -> dict:
    a, p = entry[f"{prefix}max_amplitude_error_pct"], entry[f"{prefix}max_phase_error_deg"]
    met = a is not None and p is not None and a <= amp_tol and p <= phase_tol
    return {"amplitude_tolerance_pct": amp_tol, "phase_tolerance_deg": phase_tol, "met": bool(met)}


def format_sweep(sc: Scenario, entry: dict) -> str:
    """The sweep's table: per DOF the largest measured and true errors after the first tenth of an
    octave, and the verdict lines."""
    s = sc.sweep
    rate = (f"{s.rate_oct_per_min:g} oct/min" if s.rate_oct_per_min else f"{s.rate_Hz_per_s:g} Hz/s")
    lines = [f"Swept sine {s.start_Hz:g}-{s.stop_Hz:g} Hz at {rate} ({entry['duration_s']:.1f} s), law {s.law} "
             f"(gain {entry['gain']:g}), H from {entry['h'].get('source', s.h_source)}; {entry['blocks']} blocks, "
             f"{entry['blocks_judged']} from {entry['judged_from_Hz']:.4g} Hz judged",
             f"{'DOF':<5} {'measured %':>11} {'measured deg':>13} {'true %':>9} {'true deg':>9}"]
    for dof in DOF_NAMES:
        m, t = entry["per_dof"][dof], entry["true_per_dof"][dof]

        def num(x, width):
            return f"{x:>{width}.3f}" if x is not None else f"{'-':>{width}}"
        lines.append(f"{dof:<5} {num(m['max_amplitude_error_pct'], 11)} {num(m['max_phase_error_deg'], 13)} "
                     f"{num(t['max_amplitude_error_pct'], 9)} {num(t['max_phase_error_deg'], 9)}")
    lines.append(f"blocks beyond the warning band: {entry['blocks_beyond_warning']}; beyond the abort band: "
                 f"{entry['blocks_beyond_abort']}")
    for which, prefix in (("measured", ""), ("true", "true_")):
        v = entry["verdict"][which]
        wa, wp = entry[f"{prefix}worst_amplitude"], entry[f"{prefix}worst_phase"]
        if wa["value"] is None:
            lines.append(f"{which}: {v['amplitude_tolerance_pct']:g} % / {v['phase_tolerance_deg']:g} deg: no block judged")
            continue
        lines.append(f"{which}: {v['amplitude_tolerance_pct']:g} % / {v['phase_tolerance_deg']:g} deg "
                     f"{'MET' if v['met'] else 'NOT MET'} over the sweep (worst {wa['value']:.3f} % at "
                     f"{wa['frequency_Hz']:.4g} Hz, {wa['dof']}; {wp['value']:.3f} deg at {wp['frequency_Hz']:.4g} Hz, "
                     f"{wp['dof']})")
    return "\n".join(lines)


def series_arrays(analysis) -> dict[str, np.ndarray]:
    """series.npz of a sweep: per block its centre frequency and time, the profile, and the measured
    and true amplitudes, phases (relative to Ax) and errors, each (blocks, 6) in DOF order."""
    out = {"frequency_Hz": analysis.frequency_Hz, "time_s": analysis.time_s,
           "target_amplitude": analysis.target_amplitude, "target_phase_deg": analysis.target_phase_deg}
    for which in ("measured", "true"):
        A = getattr(analysis, which)
        amp_err, phase_err = analysis.errors[which]
        out[f"{which}_amplitude"] = np.abs(A)
        out[f"{which}_phase_deg"] = analysis.target_phase_deg + phase_err
        out[f"{which}_amplitude_error_pct"] = amp_err
        out[f"{which}_phase_error_deg"] = phase_err
    return out


def binned_maxima(frequency_Hz: np.ndarray, errors: np.ndarray, edges_Hz) -> list[float]:
    """The largest |error| over the DOF in each band [edges[i], edges[i+1]) (NaN for a band without a
    judged value)."""
    out = []
    for a, b in zip(edges_Hz, edges_Hz[1:]):
        largest = max_abs(errors[(frequency_Hz >= a) & (frequency_Hz < b)])
        out.append(float("nan") if largest is None else largest)
    return out
