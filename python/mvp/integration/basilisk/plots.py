"""Figures of :mod:`mvp.integration.basilisk`: the profile (Basilisk's prediction beside what the MVP
achieved) and the mount (the instrument with and without the hexapod)."""
from __future__ import annotations

import math

import numpy as np

from mvp.integration.basilisk.profile import scenario_lines
from mvp.report import amplitude_spectrum
from mvp.scenario import DOF_NAMES, DOF_UNITS


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def profile_figure(p, record=None):
    """Per DOF: the mounting point's amplitude spectrum over the Basilisk window (grey), the candidate
    lines (kept: filled; below their floor or left out: crosses), the floor (dashed), the band, and the
    MVP's achieved amplitudes after its last iteration (open circles, the master's true phasors)."""
    plt = _plt()
    cfg = p.config
    h = cfg.spacecraft.step_s
    a = p.run.point_accel(np.array(cfg.spacecraft.mount_point_m))[p.window]
    f_spec, spec = amplitude_spectrum(a, h)
    lines = scenario_lines(p)
    top = 1.25 * max(c.frequency_Hz for c in p.candidates)
    lo, hi = cfg.profile.band_Hz
    fig, axes = plt.subplots(3, 2, figsize=(13, 10), constrained_layout=True, sharex=True)
    for d in range(6):
        ax = axes[d % 3, d // 3]
        sel = (f_spec > 0) & (f_spec <= top)
        ax.semilogy(f_spec[sel], spec[sel, d] + 1e-15, color="0.75", lw=0.8, label="Basilisk spectrum at P")
        for c in p.candidates:
            if c.kept and c.target[d] > 0:
                ax.semilogy([c.frequency_Hz], [c.target[d]], "o", color="C0", ms=7)
            else:
                ax.semilogy([c.frequency_Hz], [max(c.amplitude[d], 1e-15)], "x", color="C3" if not c.kept else "0.4",
                            ms=7)
        if record is not None:
            ax.semilogy([c.frequency_Hz for c in lines], np.maximum(record.true_amplitude[:, d], 1e-15), "o",
                        mfc="none", mec="C1", ms=11, mew=1.5)
        ax.axhline(p.floors[d], ls="--", color="0.3", lw=0.8)
        ax.axvspan(0, lo, color="C3", alpha=0.06)
        if hi < top:
            ax.axvspan(hi, top, color="C3", alpha=0.06)
        ax.set_ylabel(f"{DOF_NAMES[d]} ({DOF_UNITS[d]})")
        finite = [c.amplitude[d] for c in p.candidates if c.amplitude[d] > 0]
        if finite:
            ax.set_ylim(max(min(finite + [p.floors[d]]) / 10, 1e-12), 5 * max(finite + [p.floors[d]]))
        ax.set_xlim(0, top)
    for ax in axes[-1]:
        ax.set_xlabel("frequency (Hz)")
    handles = [plt.Line2D([], [], color="0.75", label="Basilisk spectrum at P"),
               plt.Line2D([], [], marker="o", ls="", color="C0", label="Basilisk line: MVP target"),
               plt.Line2D([], [], marker="x", ls="", color="C3", label="line left out (band, size, count)"),
               plt.Line2D([], [], marker="x", ls="", color="0.4", label="DOF below its floor (target 0)"),
               plt.Line2D([], [], ls="--", color="0.3", label="floor")]
    if record is not None:
        handles.append(plt.Line2D([], [], marker="o", ls="", mfc="none", mec="C1",
                                  label=f"MVP achieved (iteration {record.iteration})"))
    axes[0, 1].legend(handles=handles, loc="upper right", fontsize=8)
    fig.suptitle(f"{cfg.name}: {cfg.title}\nacceleration at the mounting point {list(cfg.spacecraft.mount_point_m)} m,"
                 f" {cfg.profile.window_s:g} s of Basilisk", fontsize=10)
    return fig


def running_rms(x: np.ndarray, n: int) -> np.ndarray:
    """RMS over the last ``n`` rows (the first rows over what there is), per column."""
    c = np.cumsum(np.vstack([np.zeros((1, x.shape[1])), x ** 2]), axis=0)
    idx = np.arange(1, len(x) + 1)
    start = np.maximum(idx - n, 0)
    return np.sqrt((c[idx] - c[start]) / (idx - start)[:, None])


def mount_figure(r, rms_window_s: float = 0.05):
    """The wheel speeds, then per DOF the instrument's acceleration (RMS over ``rms_window_s``) on the
    hexapod and hard-mounted (the hub's rigid motion at the instrument's centre of mass)."""
    plt = _plt()
    cfg = r.config
    t = r.run.time_s
    n = max(1, int(round(rms_window_s / cfg.spacecraft.step_s)))
    with_h = running_rms(r.log["instrument"][1:], n)
    without = running_rms(r.log["hard"][1:], n)
    fig, axes = plt.subplots(7, 1, figsize=(11, 15), constrained_layout=True, sharex=True)
    for i, w in enumerate(cfg.wheels):
        axes[0].plot(t, r.run.wheel_speed[:, i] * 30 / math.pi, label=w.label)
    axes[0].set_ylabel("wheel speed (rpm)")
    axes[0].legend(loc="upper left", fontsize=8, ncol=len(cfg.wheels))
    for d in range(6):
        ax = axes[d + 1]
        ax.semilogy(t[1:], without[:, d] + 1e-15, color="C3", lw=1.0, label="without the hexapod (hard-mounted)")
        ax.semilogy(t[1:], with_h[:, d] + 1e-15, color="C0", lw=1.0, label=f"on the hexapod ({cfg.mount.mode})")
        ax.set_ylabel(f"{DOF_NAMES[d]} rms\n({DOF_UNITS[d]})")
        hi = max(np.max(without[:, d]), np.max(with_h[:, d]))
        if hi > 0:
            ax.set_ylim(hi * 1e-4, hi * 3)
    axes[1].legend(loc="lower right", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"{cfg.name}: {cfg.title}\ninstrument acceleration at its centre of mass, RMS over "
                 f"{1e3 * rms_window_s:g} ms", fontsize=10)
    return fig
