"""A swept sine's figure: per DOF against frequency, the profile and the achieved amplitude and
phase with the acceptance and the warning and abort bands (the numbers: :mod:`mvp.swept_report`)."""
from __future__ import annotations

import numpy as np

from mvp.contract import DOF_NAMES
from mvp.scenario import Scenario

__all__ = ["profile_figure", "comparison_figure"]


def profile_figure(sc: Scenario, arrays: dict):
    """Per DOF (columns) against frequency: the amplitude with the profile and the acceptance band,
    the amplitude error, the phase with the profile and its band, the phase error; the true motion
    (blue) and the controller's measurement (red) per block; the warning (dashed) and abort
    (dotted) bands on the errors. ``arrays``: :func:`mvp.swept_report.series_arrays`."""
    from mvp.plots import profile_grid
    s = sc.sweep
    tol_a, tol_p = s.amplitude_tolerance_pct, s.phase_tolerance_deg
    f_dense = np.geomspace(s.start_Hz, s.stop_Hz, 400)
    pa, pp = s.profile(f_dense)
    f = arrays["frequency_Hz"]
    fig, axes = profile_grid(f_dense, pa, pp, tol_a, tol_p, f"acceptance ±{tol_a:g} % / ±{tol_p:g} deg")
    for d in range(len(DOF_NAMES)):
        for row, tol, warn, abort in ((1, tol_a, s.warning_amplitude_pct[d], s.abort_amplitude_pct[d]),
                                      (3, tol_p, s.warning_phase_deg[d], s.abort_phase_deg[d])):
            ax = axes[row, d]
            for level, style, label in ((warn, "--", "warning band"), (abort, ":", "abort band")):
                ax.axhline(level, color="0.4", ls=style, lw=0.8, label=label)
                ax.axhline(-level, color="0.4", ls=style, lw=0.8)
            key = "amplitude_error_pct" if row == 1 else "phase_error_deg"
            seen = max(float(np.abs(arrays[f"{w}_{key}"][:, d]).max(initial=0.0)) for w in ("measured", "true"))
            limit = 1.3 * min(max(tol, warn, seen), 1.15 * abort)
            ax.set_ylim(-limit, limit)
        for which, color in (("measured", "C3"), ("true", "C0")):
            axes[0, d].plot(f, arrays[f"{which}_amplitude"][:, d], ".", ms=1.5, color=color, label=which)
            axes[1, d].plot(f, arrays[f"{which}_amplitude_error_pct"][:, d], ".", ms=1.5, color=color)
            axes[2, d].plot(f, arrays[f"{which}_phase_deg"][:, d], ".", ms=1.5, color=color)
            axes[3, d].plot(f, arrays[f"{which}_phase_error_deg"][:, d], ".", ms=1.5, color=color)
    for ax in axes[1:2].ravel():
        ax.axvline(s.judged_from_Hz, color="0.6", lw=0.6)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    more_h, more_l = axes[1, 0].get_legend_handles_labels()
    fig.legend(handles + more_h, labels + more_l, loc="lower center", ncol=6, frameon=False, markerscale=6)
    rate = f"{s.rate_oct_per_min:g} oct/min" if s.rate_oct_per_min else f"{s.rate_Hz_per_s:g} Hz/s"
    fig.suptitle(f"{sc.name}: swept sine {s.start_Hz:g}-{s.stop_Hz:g} Hz at {rate}, law {s.law}; per block, "
                 f"the true motion and the controller's measurement against the profile")
    return fig


def comparison_figure(runs: dict[str, dict], title: str):
    """The largest true amplitude and phase error over the DOF against frequency, per block, for
    several runs of one sweep (``runs``: label -> :func:`mvp.swept_report.series_arrays`, or an
    opened series.npz): the side by side of two laws."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True)
    fig.subplots_adjust(left=0.09, right=0.98, top=0.92, bottom=0.09, hspace=0.08)
    for k, (label, z) in enumerate(runs.items()):
        f = np.asarray(z["frequency_Hz"])
        for ax, key in zip(axes, ("true_amplitude_error_pct", "true_phase_error_deg")):
            ax.plot(f, np.abs(np.asarray(z[key])).max(axis=1), ".", ms=2, color=f"C{k}", label=label)
    axes[0].set_ylabel("largest |amplitude error| [%]")
    axes[1].set_ylabel("largest |phase error| [deg]")
    axes[1].set_xlabel("frequency [Hz]")
    import matplotlib.ticker
    for ax in axes:
        ax.set_xscale("log")
        ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}"))
        ax.xaxis.set_minor_formatter(matplotlib.ticker.FuncFormatter(
            lambda v, _: f"{v:g}" if f"{v:g}"[0] in "25" else ""))
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(markerscale=6, frameon=False)
    fig.suptitle(title)
    return fig
