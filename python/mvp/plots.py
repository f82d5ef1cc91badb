"""Figures of a campaign (matplotlib, PNG). The numbers come from :mod:`mvp.report`.

- :func:`time_response`: the six accelerations while one drive level is applied
  (ramp, settling, acquisition window shaded), like the paper's Fig. 5, with a
  zoom on the end of that window against the target;
- :func:`amplitude_vs_iteration`, :func:`phase_vs_iteration`: every line and DOF
  against iteration, like Figs. 6-7; :func:`errors_vs_iteration`: the largest
  errors on a log scale with the milestones;
- :func:`spectrum`: amplitude spectrum of the achieved accelerations over the
  last acquisition window, like Figs. 9-10.

Each function takes data and returns a ``matplotlib.figure.Figure``;
:func:`write_all` saves them atomically next to summary.json.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mvp import report  # noqa: E402
from mvp.records import IterationRecord, Series  # noqa: E402
from mvp.scenario import DOF_NAMES, DOF_UNITS, Scenario  # noqa: E402


def _iteration_span(series: Series, records: list[IterationRecord], iteration: int) -> tuple[float, float]:
    """(start, end) in s of the time drive level ``iteration`` was applied and measured."""
    rec = next((r for r in records if r.iteration == iteration), records[-1])
    prev = [r.time_s for r in records if r.iteration == rec.iteration - 1]
    start = prev[0] if prev else 0.0
    return start, rec.time_s


def time_response(scenario: Scenario, series: Series, records: list[IterationRecord], iteration: int = 1):
    """Accelerations of the six DOFs over the application of drive level ``iteration`` (Fig. 5)."""
    if not records:
        raise ValueError("no completed iteration to show")
    rec = next((r for r in records if r.iteration == iteration), records[-1])
    start, end = _iteration_span(series, records, rec.iteration)
    sel = (series.time_s >= start) & (series.time_s <= end)
    t, a = series.time_s[sel], series.platform_accel[sel]
    window = scenario.controller.window_s
    zoom = max(2.0 / min(ln.frequency_Hz for ln in scenario.lines), 0.02)
    zsel = (series.time_s > end - zoom) & (series.time_s <= end)
    tz = series.time_s[zsel]
    target = _target_waveform(scenario, rec, tz)

    fig, axes = plt.subplots(6, 2, figsize=(12, 11), sharex="col", gridspec_kw={"width_ratios": [3, 1]})
    for d in range(6):
        ax = axes[d, 0]
        ax.plot(t, a[:, d], lw=0.6, color="C0")
        ax.axvspan(end - window, end, color="0.85", zorder=0, label="acquisition window" if d == 0 else None)
        ax.set_ylabel(f"{DOF_NAMES[d]} ({DOF_UNITS[d]})")
        ax.grid(True, lw=0.3)
        az = axes[d, 1]
        az.plot(tz, series.platform_accel[zsel, d], lw=1.0, color="C0", label="achieved")
        az.plot(tz, target[:, d], lw=1.0, ls="--", color="C3", label="target")
        az.grid(True, lw=0.3)
    axes[0, 0].legend(loc="upper left", fontsize=8)
    axes[0, 1].legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("time (s)")
    axes[-1, 1].set_xlabel("time (s)")
    fig.suptitle(f"{scenario.name}: platform acceleration while drive level F{rec.iteration} is applied "
                 f"(right: end of its window vs target)")
    fig.tight_layout()
    return fig


def _target_waveform(scenario: Scenario, rec: IterationRecord, t: np.ndarray) -> np.ndarray:
    """Target accelerations (n, 6) at ``t`` in the relative-phase reference of ``rec``: every phase
    shifted by the angle between the achieved absolute Ax line-1 phase and its target."""
    f, amp, ph = report.targets(scenario)
    shift = 0.0 if rec.reference_phase_deg is None else rec.reference_phase_deg - ph[0, 0]
    out = np.zeros((len(t), 6))
    for i in range(len(f)):
        out += amp[i] * np.sin(2 * np.pi * f[i] * t[:, None] + np.radians(ph[i] + shift))
    return out


def amplitude_vs_iteration(scenario: Scenario, records: list[IterationRecord]):
    """Achieved amplitude of every DOF against iteration, one panel per line (Fig. 6)."""
    return _vs_iteration(scenario, records, "amplitude")


def phase_vs_iteration(scenario: Scenario, records: list[IterationRecord]):
    """Achieved relative phase of every DOF against iteration, one panel per line (Fig. 7)."""
    return _vs_iteration(scenario, records, "phase")


def _vs_iteration(scenario: Scenario, records: list[IterationRecord], what: str):
    f, ta, tp = report.targets(scenario)
    it = [r.iteration for r in records]
    n = len(f)
    fig, axes = plt.subplots(1, n, figsize=(5 * n, 4.2), squeeze=False)
    for i in range(n):
        ax = axes[0, i]
        for d in range(6):
            y = [(r.measured_amplitude if what == "amplitude" else r.measured_phase_deg)[i, d] for r in records]
            target = (ta if what == "amplitude" else tp)[i, d]
            ax.plot(it, y, marker="o", ms=3, color=f"C{d}", label=DOF_NAMES[d])
            ax.axhline(target, color=f"C{d}", lw=0.6, ls="--")
        ax.set_title(f"{f[i]:g} Hz")
        ax.set_xlabel("iteration j (drive level F_j)")
        ax.set_ylabel("amplitude (m/s2, rad/s2)" if what == "amplitude" else "relative phase (deg)")
        ax.grid(True, lw=0.3)
        ax.set_xticks(it)
    axes[0, -1].legend(fontsize=8, loc="best")
    fig.suptitle(f"{scenario.name}: {what} against iteration (dashed: targets; controller's measurement)")
    fig.tight_layout()
    return fig


def errors_vs_iteration(scenario: Scenario, records: list[IterationRecord]):
    """Largest |amplitude error| (%) and |phase error| (deg) against iteration, log scale."""
    f, ta, tp = report.targets(scenario)
    it = [r.iteration for r in records]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    for which, style in (("measured", "-o"), ("true", "--s")):
        if which == "true" and records[0].true_amplitude is None:
            continue
        ea = [report.max_abs(report.record_errors(r, ta, tp, which)[0]) for r in records]
        ep = [report.max_abs(report.record_errors(r, ta, tp, which)[1]) for r in records]
        label = "controller measurement" if which == "measured" else "true platform acceleration"
        a1.semilogy(it, np.maximum(ea, 1e-6), style, ms=4, label=label)
        a2.semilogy(it, np.maximum(ep, 1e-6), style, ms=4, label=label)
    for amp, ph in report.MILESTONES:
        a1.axhline(amp, color="0.5", lw=0.6, ls=":")
        a2.axhline(ph, color="0.5", lw=0.6, ls=":")
    a1.set_ylabel("max |amplitude error| (%)")
    a2.set_ylabel("max |phase error| (deg)")
    for ax in (a1, a2):
        ax.set_xlabel("iteration j")
        ax.set_xticks(it)
        ax.grid(True, which="major", lw=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"{scenario.name}: largest errors over all lines and DOFs (dotted: 3 %/1 deg, 1 %/0.2 deg, "
                 f"0.1 %/0.02 deg)")
    fig.tight_layout()
    return fig


def spectrum(scenario: Scenario, series: Series, records: list[IterationRecord], max_Hz: float | None = None,
             sensor_to_dof: np.ndarray | None = None):
    """Amplitude spectrum of the achieved accelerations over the last acquisition window (Figs. 9-10):
    the plant's true platform acceleration and, given ``sensor_to_dof`` (6 x nSensors, the least squares of the
    sensor matrix), the 6-DOF acceleration the controller reconstructs from its noisy accelerometers."""
    rec = records[-1]
    h = float(series.time_s[1] - series.time_s[0])
    n = int(round(scenario.controller.window_s / h))
    end = int(np.searchsorted(series.time_s, rec.time_s - 0.5 * h))
    sel = slice(max(0, end - n), end)
    freq, amp = report.amplitude_spectrum(series.platform_accel[sel], h)
    amp_meas = None
    if sensor_to_dof is not None:
        to_dof = np.asarray(sensor_to_dof)          # 6 x nSensors: the channels in use come first
        _, amp_meas = report.amplitude_spectrum(series.controller_input[sel][:, :to_dof.shape[1]] @ to_dof.T, h)
    f, ta, _ = report.targets(scenario)
    max_Hz = max_Hz or max(2.5 * f.max(), 200.0)
    keep = (freq > 0) & (freq <= max_Hz)
    fig, axes = plt.subplots(2, 3, figsize=(13, 6.5), sharex=True)
    for d in range(6):
        ax = axes.flat[d]
        if amp_meas is not None:
            ax.semilogy(freq[keep], np.maximum(amp_meas[keep, d], 1e-12), lw=0.6, color="0.6",
                        label="from the accelerometers (noisy)")
        ax.semilogy(freq[keep], np.maximum(amp[keep, d], 1e-12), lw=0.8, color="C0", label="true")
        ax.plot(f, ta[:, d], "v", color="C3", ms=6, label="target")
        ax.set_title(f"{DOF_NAMES[d]} ({DOF_UNITS[d]})")
        ax.grid(True, which="major", lw=0.3)
        ax.set_ylim(1e-3 * ta[:, d].max() if amp_meas is None else 0.3 * np.median(amp_meas[keep, d]),
                    3 * max(ta[:, d].max(), amp[keep, d].max()))
    for ax in axes[1]:
        ax.set_xlabel("frequency (Hz)")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(f"{scenario.name}: amplitude spectrum of the platform acceleration over the window of "
                 f"iteration {rec.iteration} ({scenario.controller.window_s:g} s, rectangular)")
    fig.tight_layout()
    return fig


def save(fig, path: Path) -> None:
    """Save ``fig`` as PNG atomically and close it."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp.png")
    try:
        fig.savefig(tmp, dpi=110)
        tmp.replace(path)
    except BaseException:           # an interruption or a full disk leaves no half-written file
        tmp.unlink(missing_ok=True)
        raise
    finally:
        plt.close(fig)


def write_all(directory: Path, scenario: Scenario, records: list[IterationRecord], series: Series,
              sensor_to_dof: np.ndarray | None = None) -> list[Path]:
    """Every figure of a run into ``directory``; returns the files written. ``sensor_to_dof``
    (6x6) adds the controller's view to the spectrum."""
    written = []
    if not records or len(series) < 2:
        return written
    figures = {
        "time_response.png": lambda: time_response(scenario, series, records, iteration=records[-1].iteration),
        "amplitude_vs_iteration.png": lambda: amplitude_vs_iteration(scenario, records),
        "phase_vs_iteration.png": lambda: phase_vs_iteration(scenario, records),
        "errors_vs_iteration.png": lambda: errors_vs_iteration(scenario, records),
        "spectrum.png": lambda: spectrum(scenario, series, records, sensor_to_dof=sensor_to_dof),
    }
    for name, make in figures.items():
        path = Path(directory) / name
        save(make(), path)
        written.append(path)
    return written
