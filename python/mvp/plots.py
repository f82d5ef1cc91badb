"""Figures of a campaign (matplotlib, PNG). The numbers come from :mod:`mvp.report`.

- :func:`time_response`: the six accelerations over the run as a peak-hold envelope
  (every drive level F_j labelled, its acquisition window shaded, the noise check
  marked), like the paper's Fig. 5, with a zoom of three periods of the lowest line
  at the end of the final drive's window against the target;
- :func:`amplitude_vs_iteration`, :func:`phase_vs_iteration`: every line and DOF
  against iteration, like Figs. 6-7; :func:`errors_vs_iteration`: the largest
  errors on a log scale with the milestones;
- :func:`spectrum`: amplitude spectrum of the achieved accelerations over the
  last acquisition window, like Figs. 9-10, and each line's amplitude against
  its target with the verdict's tolerance bands.
- :func:`profile_grid`: the frame a stepped or a swept sine's figure is drawn in
  (:func:`mvp.stepped_report.profile_figure`, :func:`mvp.swept_plots.profile_figure`).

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
from mvp.contract import STATES  # noqa: E402
from mvp.records import IterationRecord, Series  # noqa: E402
from mvp.scenario import DOF_NAMES, DOF_UNITS, Scenario  # noqa: E402
from mvp.uncertainty import verdict_tolerances  # noqa: E402


def _iteration_span(series: Series, records: list[IterationRecord], iteration: int) -> tuple[float, float]:
    """(start, end) in s of the time drive level ``iteration`` was applied and measured."""
    rec = next((r for r in records if r.iteration == iteration), records[-1])
    prev = [r.time_s for r in records if r.iteration == rec.iteration - 1]
    start = prev[0] if prev else 0.0
    return start, rec.time_s


def zoom_span_s(scenario: Scenario) -> float:
    """Length of the time response's zoom: three periods of the lowest line (at least 20 ms), so
    that every line's waveform can be read (a longer span of 40-100 Hz renders as a moire band)."""
    return max(3.0 / min(ln.frequency_Hz for ln in scenario.lines), 0.02)


def envelope(time_s: np.ndarray, x: np.ndarray, chunk_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(chunk mid times, min, max) of ``x`` (n, m) over consecutive chunks of ``chunk_s``: the
    peak-hold view of a long record of lines, which a plot of every sample cannot show."""
    h = float(time_s[1] - time_s[0])
    n = max(1, int(round(chunk_s / h)))
    k = len(time_s) // n
    if k == 0:
        return time_s[:1], x[:1], x[:1]
    chunks = x[:k * n].reshape(k, n, -1)
    return time_s[:k * n].reshape(k, n).mean(axis=1), chunks.min(axis=1), chunks.max(axis=1)


def time_response(scenario: Scenario, series: Series, records: list[IterationRecord], iteration: int | None = None):
    """Accelerations of the six DOFs (Fig. 5): left, the whole run as a peak-hold envelope with every
    drive level F_j labelled and its acquisition window shaded; right, the last
    :func:`zoom_span_s` of drive level ``iteration``'s window (default: the final drive) against
    the target."""
    if not records:
        raise ValueError("no completed iteration to show")
    rec = records[-1] if iteration is None else next((r for r in records if r.iteration == iteration), records[-1])
    end = rec.time_s
    window = scenario.controller.window_s
    zoom = zoom_span_s(scenario)
    zsel = (series.time_s > end - zoom) & (series.time_s <= end)
    tz, az_all = series.time_s[zsel], series.platform_accel[zsel]
    target = _target_waveform(scenario, rec, tz)
    f, _, _ = report.targets(scenario)
    te, lo, hi = envelope(series.time_s, series.platform_accel, zoom)
    shown = [r for r in records if r.time_s <= series.time_s[-1] + 1e-9]
    quiet = _state_spans(series, "noiseCheck")

    fig, axes = plt.subplots(6, 2, figsize=(13, 11), sharex="col", gridspec_kw={"width_ratios": [2.2, 1]})
    for d in range(6):
        ax = axes[d, 0]
        ax.fill_between(te, lo[:, d], hi[:, d], color="C0", lw=0, label="achieved (min/max per zoom span)")
        for k, peak in enumerate((target[:, d].max(), target[:, d].min()) if len(target) else ()):
            ax.axhline(peak, color="C3", lw=0.7, ls="--", label="target's extremes" if k == 0 else None)
        for r in shown:
            final = r.iteration == rec.iteration
            ax.axvspan(r.time_s - window, r.time_s, color="0.7" if final else "0.88", zorder=0, lw=0,
                       label=("acquisition windows (darker: the zoomed one)" if final else None))
        for k, (t0, t1) in enumerate(quiet):
            ax.axvspan(t0, t1, color="C1", alpha=0.12, lw=0, zorder=0,
                       label="noise check (drive off)" if k == 0 and d == 0 else None)
        ax.set_ylabel(f"{DOF_NAMES[d]} [{DOF_UNITS[d]}]")
        ax.grid(True, lw=0.3)
        az = axes[d, 1]
        az.plot(tz, az_all[:, d], lw=1.2, color="C0", label="achieved")
        az.plot(tz, target[:, d], lw=1.0, ls="--", color="C3", label="target")
        rms_t = float(np.sqrt(np.mean(target[:, d] ** 2))) if len(target) else 0.0
        if rms_t > 0:
            err = 100 * float(np.sqrt(np.mean((az_all[:, d] - target[:, d]) ** 2))) / rms_t
            az.text(0.02, 0.04, f"rms(achieved - target) = {err:.2g} % of rms(target)", transform=az.transAxes,
                    fontsize=7, bbox=dict(facecolor="white", edgecolor="none", alpha=0.8, pad=1))
        az.grid(True, lw=0.3)
    top = axes[0, 0]
    for r in shown:                       # drive level F_j is measured in the window that ends at r.time_s
        top.annotate(f"F{r.iteration}", (r.time_s - 0.5 * window, 1.0), xycoords=("data", "axes fraction"),
                     xytext=(0, 2), textcoords="offset points", ha="center", va="bottom", fontsize=8)
    handles, labels = top.get_legend_handles_labels()       # below the panels: over them it hides the run
    axes[-1, 0].legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.32), fontsize=7, ncol=4)
    axes[0, 1].legend(loc="upper right", fontsize=7)
    axes[-1, 0].set_xlabel("time [s]")
    axes[-1, 1].set_xlabel("time [s]")
    axes[0, 1].set_title(f"end of F{rec.iteration}'s window ({1000 * zoom:.0f} ms: {zoom * f.min():.3g} periods "
                         f"of {f.min():g} Hz)", fontsize=9)
    fig.suptitle(f"{scenario.name}: platform acceleration over the run (left, every drive level F_j labelled) "
                 f"and at the final drive F{rec.iteration} against the target (right)", fontsize=10)
    fig.tight_layout()
    return fig


def _state_spans(series: Series, name: str) -> list[tuple[float, float]]:
    """(start, end) in s of every stretch the controller spent in the state ``name`` (Controller.mo's
    state names, :data:`mvp.contract.STATES`), from the series' state changes."""
    code = next((c for c, st in STATES.items() if st.name == name), None)
    ev = list(series.events) + [(float(series.time_s[-1]), -1, -1)]
    return [(t0, t1) for (t0, _, s0), (t1, _, _) in zip(ev, ev[1:]) if s0 == code and t1 > t0]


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
    sensor matrix), the 6-DOF acceleration the controller reconstructs from its noisy accelerometers. Below,
    per DOF, the amplitude at each line against its target with the verdict's tolerance bands
    (:func:`mvp.uncertainty.verdict_tolerances`), which a log-scale spectrum is too coarse to show."""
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
    at_lines = np.array([int(np.argmin(np.abs(freq - fi))) for fi in f])
    tolerances = [a for a, _ in verdict_tolerances(scenario)]
    fig = plt.figure(figsize=(13, 10))
    grid = fig.add_gridspec(4, 3, height_ratios=[3, 3, 2, 2])
    for d in range(6):
        ax = fig.add_subplot(grid[d // 3, d % 3])
        if amp_meas is not None:
            ax.semilogy(freq[keep], np.maximum(amp_meas[keep, d], 1e-12), lw=0.6, color="0.6",
                        label="from the accelerometers (noisy)")
        ax.semilogy(freq[keep], np.maximum(amp[keep, d], 1e-12), lw=0.8, color="C0", label="true")
        ax.plot(f, ta[:, d], "v", color="C3", ms=6, label="target")
        ax.set_title(f"{DOF_NAMES[d]} [{DOF_UNITS[d]}]", fontsize=10)
        ax.grid(True, which="major", lw=0.3)
        ax.set_ylim(1e-3 * ta[:, d].max() if amp_meas is None else 0.3 * np.median(amp_meas[keep, d]),
                    3 * max(ta[:, d].max(), amp[keep, d].max()))
        ax.set_xlabel("frequency [Hz]", fontsize=8)
        if d % 3 == 0:
            ax.set_ylabel("amplitude", fontsize=8)
        if d == 0:
            ax.legend(fontsize=7)
        # the amplitude at the lines relative to the target, with the tolerance bands
        bx = fig.add_subplot(grid[2 + d // 3, d % 3])
        x = np.arange(len(f))
        for k, tol in enumerate(sorted(tolerances, reverse=True)):
            bx.axhspan(-tol, tol, color=("0.9", "0.78")[k % 2], lw=0, zorder=0, label=f"±{tol:g} %")
        with np.errstate(invalid="ignore", divide="ignore"):
            if amp_meas is not None:
                bx.plot(x + 0.08, 100 * (amp_meas[at_lines, d] / ta[:, d] - 1), "o", ms=4, color="0.45",
                        label="from the accelerometers")
            bx.plot(x - 0.08, 100 * (amp[at_lines, d] / ta[:, d] - 1), "o", ms=4, color="C0", label="true")
        bx.axhline(0.0, color="C3", lw=0.8)
        bx.set_xticks(x, [f"{fi:g} Hz" for fi in f], fontsize=8)
        bx.set_xlim(-0.5, len(f) - 0.5)
        lim = 1.3 * max(max(tolerances), float(np.nanmax(np.abs(100 * (amp[at_lines, d] / ta[:, d] - 1)),
                                                         initial=0.0)))
        bx.set_ylim(-lim, lim)
        bx.set_title(f"{DOF_NAMES[d]} at the lines: amplitude vs target", fontsize=8)
        if d % 3 == 0:
            bx.set_ylabel("amplitude error [%]", fontsize=8)
        bx.tick_params(labelsize=7)
        bx.grid(True, axis="y", lw=0.3)
        if d == 0:
            bx.legend(fontsize=6, ncol=2, loc="upper left")
    fig.suptitle(f"{scenario.name}: amplitude spectrum of the platform acceleration over the window of "
                 f"iteration {rec.iteration} ({scenario.controller.window_s:g} s, rectangular); below, the lines "
                 f"against the verdict's tolerance bands", fontsize=10)
    fig.tight_layout()
    return fig


def profile_grid(f_Hz: np.ndarray, amplitude: np.ndarray, phase_deg: np.ndarray, tol_pct: float, tol_deg: float,
                 band_label: str):
    """The frame of a stepped or swept sine's figure: per DOF (columns) the amplitude with the
    profile (``amplitude``, ``phase_deg``: n x 6 at ``f_Hz``, n >= 2, increasing) and its band of
    ± ``tol_pct`` (``band_label`` in the legend), the amplitude error, the phase with the profile and
    its band of ± ``tol_deg``, the phase error (rows), each error row with its band around 0; a log
    frequency axis ticked at round numbers. Returns (fig, axes); the caller plots what was achieved."""
    import matplotlib.ticker
    fig, axes = plt.subplots(4, 6, figsize=(20, 11), sharex=True)
    fig.subplots_adjust(left=0.05, right=0.99, top=0.92, bottom=0.1, hspace=0.12, wspace=0.35)
    for d, dof in enumerate(DOF_NAMES):
        unit = DOF_UNITS[d]
        ax = axes[0, d]
        ax.fill_between(f_Hz, amplitude[:, d] * (1 - tol_pct / 100), amplitude[:, d] * (1 + tol_pct / 100),
                        color="0.85", label=band_label)
        ax.plot(f_Hz, amplitude[:, d], "k-", lw=1, label="profile")
        ax.set_title(dof)
        ax.set_ylabel(f"amplitude [{unit}]" if d == 0 else f"[{unit}]")
        ax = axes[2, d]
        ax.fill_between(f_Hz, phase_deg[:, d] - tol_deg, phase_deg[:, d] + tol_deg, color="0.85")
        ax.plot(f_Hz, phase_deg[:, d], "k-", lw=1)
        ax.set_ylabel("phase [deg]" if d == 0 else "[deg]")
        for row, band in ((1, tol_pct), (3, tol_deg)):
            axes[row, d].axhspan(-band, band, color="0.85")
            axes[row, d].axhline(0.0, color="k", lw=0.8)
        axes[1, d].set_ylabel("amplitude error [%]" if d == 0 else "[%]")
        axes[3, d].set_ylabel("phase error [deg]" if d == 0 else "[deg]")
        axes[3, d].set_xlabel("frequency [Hz]")
    lo, hi = float(f_Hz[0]), float(f_Hz[-1])
    ticks = sorted({lo, hi} | {t for t in (10, 20, 50, 100, 200, 500, 1000, 2000) if lo * 1.15 < t < hi / 1.15})
    for ax in axes.ravel():
        ax.set_xscale("log")
        ax.set_xticks(ticks)
        ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}"))
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.grid(True, which="both", alpha=0.3)
    return fig, axes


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
        "time_response.png": lambda: time_response(scenario, series, records),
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
