"""Figures of a broadband FRF measurement (:mod:`mvp.frf`): magnitude, phase, coherence.

The 6x6 figures share one y-range per row (one DOF against the six legs), so that the legs
can be compared at a glance, draw the phase unwrapped along frequency (no +-180 deg jumps
that are only the angle's wrapping), and label the scenario's lines and the model's modes.
The coherence figure shows 1 - coherence on a log scale, where a good measurement's 1e-6
and a noisy bin's 1e-2 are both visible, with the level below which the random error of
|H| is under 1 % (:func:`mvp.frf.incoherence_for_random_error`).

Each function takes data and returns a ``matplotlib.figure.Figure``; saving is
:func:`mvp.plots.save`'s job.
"""
from __future__ import annotations

import numpy as np

from mvp import plots  # noqa: F401  (selects the Agg backend before pyplot is imported)
from mvp.contract import DOF_NAMES, DOF_UNITS
from mvp.frf import FRFResult, incoherence_for_random_error

import matplotlib.pyplot as plt  # noqa: E402

__all__ = ["frf_matrix", "coherence", "phase_deg", "GOOD_RANDOM_ERROR"]

#: the random error of |H| the coherence figure marks as good enough: 1 %, the tight tolerance
GOOD_RANDOM_ERROR = 0.01


def phase_deg(H: np.ndarray, near: np.ndarray | None = None) -> np.ndarray:
    """The phase of ``H`` (nf, ...) in deg, unwrapped along frequency (axis 0) and shifted by whole
    turns so that the highest frequency's lies in (-180, 180] (the mass line, where every cell's
    phase settles); with ``near`` (deg, the same shape) each value instead takes the turn nearest
    ``near``'s (a model drawn against a measurement: an undamped model's sign changes are +-180
    either way, and unwrapping them alone would draw an arbitrary staircase)."""
    angle = np.degrees(np.angle(H))
    if near is not None:
        return near + (angle - near + 180.0) % 360.0 - 180.0
    unwrapped = np.degrees(np.unwrap(np.radians(angle), axis=0))
    return unwrapped - 360.0 * np.round((unwrapped[-1:] - 1e-9) / 360.0)


def _mark(ax, lines_Hz, modes_Hz, label_them: bool) -> None:
    # one collection per kind, in axes height (an axvline each re-scales every shared axis: seconds)
    across = ax.get_xaxis_transform()
    if len(lines_Hz):
        ax.vlines(lines_Hz, 0, 1, transform=across, color="C2", lw=0.7, ls=":")
    if len(modes_Hz):
        ax.vlines(modes_Hz, 0, 1, transform=across, color="0.6", lw=0.6, ls="-.")
    if label_them:
        for f in lines_Hz:
            ax.annotate(f"{f:g}", (f, 1.0), xycoords=across, xytext=(0, 1), textcoords="offset points",
                        ha="center", va="bottom", fontsize=6, color="C2")


def frf_matrix(result: FRFResult, what: str = "magnitude", model: np.ndarray | None = None,
               lines_Hz=(), modes_Hz=(), title: str = ""):
    """The 6x6 matrix of ``what`` ("magnitude" or "phase") of DOF acceleration per leg force against
    frequency: rows DOF, columns legs, one y-range per row; ``model`` (nf, 6, 6) is drawn dashed
    (e.g. the controller's H(w)^-1), the scenario's ``lines_Hz`` (dotted, labelled in Hz on the top
    row) and the model's ``modes_Hz`` (dash-dotted) marked."""
    if what not in ("magnitude", "phase"):
        raise ValueError(f"frf_matrix: what = {what!r}: 'magnitude' or 'phase'")
    f = result.frequency_Hz
    curves = [(result.accel_per_force, "-", "measured (H1)"), (model, "--", "model")]
    values = {"measured (H1)": (np.abs if what == "magnitude" else phase_deg)(result.accel_per_force)}
    if model is not None:
        values["model"] = np.abs(model) if what == "magnitude" else phase_deg(model, near=values["measured (H1)"])
    fig, axes = plt.subplots(6, 6, figsize=(15, 12.5), sharex=True, sharey="row")
    axes[0, 0].set_xscale("log")              # once: shared axes share the scale (72 calls cost seconds)
    axes[0, 0].set_xlim(f[0] / 1.15, f[-1] * 1.15)
    for i in range(6):
        measured = values["measured (H1)"][:, i, :]
        if what == "magnitude":
            # the row's range from the measurement; a model is drawn within a decade above it (an
            # undamped model's resonances would otherwise set every row's scale)
            lo, hi = float(np.nanmin(measured)), float(np.nanmax(measured))
            if model is not None:
                m = values["model"][:, i, :]
                lo, hi = min(lo, float(np.nanmin(m))), max(hi, min(float(np.nanmax(m)), 10 * hi))
            limits = (lo / 1.5, hi * 1.5)
        else:
            stacked = np.concatenate([v[:, i, :].ravel() for v in values.values()])
            lo, hi = float(np.nanmin(stacked)), float(np.nanmax(stacked))
            pad = max(5.0, 0.05 * (hi - lo))
            limits = (lo - pad, hi + pad)
        if what == "magnitude":
            axes[i, 0].set_yscale("log")
        for j in range(6):
            ax = axes[i, j]
            for H, style, label in curves:
                if H is not None:
                    ax.plot(f, values[label][:, i, j], style, lw=1, label=label)
            _mark(ax, lines_Hz, modes_Hz, label_them=i == 0)
            if i == 0:
                ax.set_title(f"leg {j + 1}", fontsize=9, pad=9)
            if j == 0:
                unit = f"[({DOF_UNITS[i]})/N]" if what == "magnitude" else "phase [deg]"
                ax.set_ylabel(f"{DOF_NAMES[i]} {unit}", fontsize=8)
            else:
                ax.tick_params(labelleft=False)
            if i == 5:
                ax.set_xlabel("frequency [Hz]", fontsize=8)
            ax.tick_params(labelsize=7)
            ax.grid(True, which="major", lw=0.3)
            ax.minorticks_off()                   # 72 log axes' minor ticks would cost seconds to lay out
        axes[i, 0].set_ylim(*limits)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    handles += [plt.Line2D([], [], color="C2", lw=0.7, ls=":"), plt.Line2D([], [], color="0.6", lw=0.6, ls="-.")]
    modes_text = ", ".join(dict.fromkeys(f"{x:.3g}" for x in modes_Hz))
    labels += [f"lines ({', '.join(f'{x:g}' for x in lines_Hz)} Hz)" if len(lines_Hz) else "lines",
               "model's modes" + (f" ({modes_text} Hz)" if modes_text else "")]
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=8)
    what_text = "|H| magnitude" if what == "magnitude" else "phase (unwrapped)"
    fig.suptitle(f"{title + ': ' if title else ''}FRF {what_text} of the DOF accelerations per leg force, "
                 f"{f[0]:g}-{f[-1]:g} Hz every {f[1] - f[0]:g} Hz" if len(f) > 1 else title, fontsize=11)
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.08, top=0.93, wspace=0.08, hspace=0.15)
    return fig


def coherence(result: FRFResult, lines_Hz=(), averages: int | None = None, title: str = ""):
    """1 - the multiple coherence of every DOF against frequency, log scales; ``averages`` (the
    periods of every pattern) marks the level below which the random error of |H| is under
    :data:`GOOD_RANDOM_ERROR`."""
    fig, ax = plt.subplots(figsize=(9, 4.5))
    f = result.frequency_Hz
    incoherence = np.clip(1.0 - result.coherence, 1e-12, None)     # a noise-free estimate can be 1 to rounding
    for d in range(6):
        ax.loglog(f, incoherence[:, d], marker=".", ms=3, lw=1, label=DOF_NAMES[d])
    _mark(ax, lines_Hz, (), label_them=True)
    if averages is not None:
        good = incoherence_for_random_error(GOOD_RANDOM_ERROR, averages)
        ax.axhline(good, color="C3", lw=1, ls="--",
                   label=f"random error of |H| {100 * GOOD_RANDOM_ERROR:g} % ({averages} averages)")
        ax.axhspan(good, max(1.0, good), color="C3", alpha=0.07, lw=0)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("1 - multiple coherence")
    ax.set_ylim(top=1.0)
    ax.grid(True, which="major", lw=0.3)
    ax.legend(ncol=7, fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.16))
    ax.set_title(f"{title + ': ' if title else ''}how much of each DOF's response the six leg forces do not "
                 f"explain (noise, nonlinearity, transients)", fontsize=9)
    fig.tight_layout()
    return fig
