"""The closed-loop swept sine: the SweepController FMU in one campaign, and the master's analysis.

What runs. A scenario with ``[sweep]`` (:mod:`mvp.swept`) names ``controller.fmu =
"SweepController"``: the whole sweep is that FMU's (modelica/MVP/SweepController.mo: ramp up at
start_Hz, hold, sweep, ramp down; the tracking filter, the drive and its correction per period,
the bands), so it runs in any FMI tool and through the hardware adapter exactly as a fixed-line
campaign does: the same master (:func:`mvp.cosim.fmpy_master.run_closed_loop`) inside the same
campaign core (:class:`mvp.cosim.campaign.Campaign`), the C stepping core, the rig emulator. The
FMU keeps ``acquisitions`` at 0 (no per-acquisition records: the stepping core runs in long
blocks) and its ``state`` ends the run (4 completed, 5 completed with warnings, 11 aborted,
6 force limit, 7 not finite).

H before the sweep (:func:`prepare`). :func:`mvp.cosim.campaign.plan` fills the FMU's table of H
(force per acceleration) from the controller's model; with ``h_source = "frf"`` the pretest FRF
is measured here on the plan's plant (:func:`mvp.cosim.openloop.measure_frf`, the multisine of
``python -m mvp frf``, through the accelerometers, their noise and the ADC) and its inverse
replaces the table (:func:`mvp.sweep_values.frf_table`); an ``frf.npz`` of ``python -m mvp frf``
is read instead when the scenario names one. The controller is pre-flighted again with it.

The analysis (:func:`analyse`). The master demodulates the logged signals the way the FMU does:
the same sweep clock (the FMU's ramps, hold at start_Hz and sweep, recomputed in float64 from
its parameters: the frequency from the tick count, the phase accumulated and wrapped), the same
blocks (whole periods of the drive lasting at least block_s) and the same least-squares fit of
Re sin(theta) + Im cos(theta) per block, on

- the controller's input (the accelerometers after noise and ADC, through the controller's
  sensor map): the **measured** errors, what the controller saw (the FMU computes the same fit in
  single precision; its outputs ``measAmp`` ... ``maxPhaseErrDeg`` hold its last block's);
- the plant's true ``platformAccel``: the **true** errors.

Errors per DOF against the profile at the block's centre frequency: amplitude in %, phase in
deg relative to Ax (the profile's phases are relative to Ax). The summary's maxima are over the
blocks of the sweep after its first tenth of an octave (:data:`mvp.swept.TENTH_OCTAVE`). A hold
(the enable input low) is not replicated: a sweep is analysed as run without one.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from mvp import model, sweep_values
from mvp.cosim.campaign import Plan, preflight
from mvp.files import atomic_write, write_text
from mvp.records import Series
from mvp.scenario import ScenarioError
from mvp.writer import RunWriter

__all__ = ["prepare", "SweepClock", "clock", "BlockAnalysis", "analyse", "frf_settings", "SweepWriter"]

TWO_PI = 2.0 * math.pi


def frf_settings(p: Plan):
    """The pretest FRF's settings for the sweep: ``python -m mvp frf``'s defaults, the band from
    the bin at or below start_Hz to the bin at or above stop_Hz."""
    from mvp.frf import FRFSettings
    s, base = p.scenario.sweep, FRFSettings()
    df = 1.0 / base.period_s
    low = max(df, math.floor(s.start_Hz / df + 1e-9) * df)
    high = math.ceil(s.stop_Hz / df - 1e-9) * df
    if high >= 0.5 / p.step_s:
        high = math.floor((0.5 / p.step_s) / df - 1e-9) * df
    return replace(base, f_min_Hz=min(base.f_min_Hz, low), f_max_Hz=max(high, low + df))


def prepare(p: Plan, on_frf=None) -> tuple[Plan, dict]:
    """``p`` with the H table its scenario's ``h_source`` asks for, pre-flighted again, and a
    dictionary saying where H came from (the summary's ``sweep.h``). ``on_frf(settings)`` is
    called before a pretest FRF is measured (a progress line)."""
    s = p.scenario.sweep
    info: dict = {"source": s.h_source}
    if s.h_source == "model":
        return p, {**info, "points": int(p.controller_values["nTable"])}
    if s.h_source == "frf":
        from mvp.cosim.openloop import measure_frf
        settings = frf_settings(p)
        if on_frf is not None:
            on_frf(settings)
        result = measure_frf(p, settings, noise=True)
        if result.adc_clipped:
            raise ValueError("the pretest FRF clipped the ADC; the sweep was not run")
        freqs, G = result.frequency_Hz, result.accel_per_force
        info.update(settings={"f_min_Hz": settings.f_min_Hz, "f_max_Hz": settings.f_max_Hz,
                              "period_s": settings.period_s, "patterns": settings.patterns,
                              "periods": settings.periods, "settle_s": settings.settle_s,
                              "leg_force_rms_N": settings.leg_force_rms_N},
                    min_coherence=float(np.nanmin(result.coherence[(freqs >= s.start_Hz) & (freqs <= s.stop_Hz)])))
    else:
        with np.load(s.h_source) as data:
            freqs, G = data["frequency_Hz"], data["accel_per_force"]
    try:
        table = sweep_values.frf_table(freqs, G, s.start_Hz, s.stop_Hz)
    except ValueError as exc:
        raise ScenarioError(p.scenario.path, "sweep.h_source", "an FRF whose bins span the sweep", str(exc)) from None
    values = {k: v for k, v in p.controller_values.items() if not k.startswith(("tableFreq[", "hinvRe[", "hinvIm["))}
    values.update(sweep_values.table_values(*table))
    q = replace(p, controller_values=values)
    preflight(q)
    return q, {**info, "points": len(table[0]), "table_Hz": [float(f) for f in table[0]]}


@dataclass
class SweepClock:
    """The FMU's sweep clock per tick n = 0 .. n_rows - 1 (float64): frequency, phase after the
    tick, the block each tick belongs to, and whether the drive was fully up (and no stop)."""
    frequency_Hz: np.ndarray
    phase: np.ndarray
    block: np.ndarray          # block index of tick n (block 0 holds the configuration tick)
    full: np.ndarray           # bool
    sweeping: np.ndarray       # bool: the sweep's clock has started (the bands apply)
    stop_tick: int             # the last tick before the drive's ramp down


def clock(p: Plan, n_rows: int) -> SweepClock:
    """The sweep clock of ``p``'s SweepController over ``n_rows`` logged ticks (the run's log)."""
    v, s, h = p.controller_values, p.scenario.sweep, p.step_s
    n_up = max(1, math.floor(float(v.get("initialRampTime", 1.0)) / h + 0.5))    # the first tick with the drive up
    n_down = max(1, math.floor(float(v.get("rampTime", 0.5)) / h + 0.5))
    settle = math.floor(float(v.get("settleTime", 1.0)) / h + 0.5)
    total = math.floor(s.duration_s / h + 0.5)
    n = np.arange(n_rows, dtype=float)
    sweep_tick = np.clip(n - n_up - settle, 0, total)
    f = s.frequency_at(sweep_tick * h)
    f[0] = s.start_Hz
    ended = np.flatnonzero(sweep_tick >= total)
    stop = int(ended[0]) if len(ended) else n_rows - 1
    stop = min(stop, n_rows - 1 - n_down)      # an earlier stop (an abort): the run ends after its ramp down
    dtheta = TWO_PI * f * h
    dtheta[0] = 0.0
    cum = np.cumsum(dtheta)
    turns = np.floor(cum / TWO_PI)
    wraps = np.flatnonzero(np.diff(turns) > 0) + 1         # ticks at which theta wrapped
    min_ticks = max(1, math.floor(float(v.get("blockTime", 0.05)) / h + 0.5))
    ends, last = [], -1                                     # a block: whole periods, at least min_ticks
    for w in wraps.tolist():
        if w - last >= min_ticks:
            ends.append(w)
            last = w
    block = np.searchsorted(np.asarray(ends, dtype=np.int64), np.arange(n_rows), side="left")
    full = (n >= n_up + 1) & (n <= stop)
    return SweepClock(frequency_Hz=f, phase=np.mod(cum, TWO_PI), block=block, full=full,
                      sweeping=sweep_tick > 0, stop_tick=stop)


@dataclass
class BlockAnalysis:
    """Per evaluated block of the sweep (m blocks, after the hold at start_Hz): centre frequency,
    the profile there, and per DOF the measured and true phasors and errors."""
    frequency_Hz: np.ndarray                 # (m,)
    time_s: np.ndarray                       # (m,) the block's last tick
    target_amplitude: np.ndarray             # (m, 6)
    target_phase_deg: np.ndarray             # (m, 6)
    measured: np.ndarray                     # (m, 6) complex
    true: np.ndarray                         # (m, 6) complex
    errors: dict                             # "measured" / "true": (amplitude_pct (m, 6), phase_deg (m, 6))

    def judged(self, from_Hz: float) -> np.ndarray:
        """The blocks the summary's maxima are taken over (centre frequency >= from_Hz)."""
        return self.frequency_Hz >= from_Hz


def block_errors(A: np.ndarray, amplitude: np.ndarray, phase_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Amplitude error (%) and phase error relative to Ax (deg, wrapped to [-180, 180)) of
    phasors ``A`` (m, 6) against the profile (m, 6); 0 where a DOF's target is 0."""
    reference = np.degrees(np.angle(A[:, :1])) - phase_deg[:, :1]
    relative = np.degrees(np.angle(A)) - reference
    with np.errstate(divide="ignore", invalid="ignore"):
        amp_err = np.where(amplitude > 0, 100.0 * (np.abs(A) / amplitude - 1.0), 0.0)
    phase_err = np.where(amplitude > 0, np.mod(relative - phase_deg + 180.0, 360.0) - 180.0, 0.0)
    return amp_err, phase_err


def _fit(block: np.ndarray, s: np.ndarray, c: np.ndarray, a: np.ndarray, m: int) -> np.ndarray:
    """Per block, the least-squares phasor Re + j Im of a ~ Re sin + Im cos (a: (n, 6))."""
    def total(w):
        return np.bincount(block, weights=w, minlength=m)[:m]
    sss, scc, ssc = total(s * s), total(c * c), total(s * c)
    det = sss * scc - ssc ** 2
    out = np.empty((m, a.shape[1]), complex)
    for d in range(a.shape[1]):
        sas, sac = total(a[:, d] * s), total(a[:, d] * c)
        out[:, d] = ((scc * sas - ssc * sac) + 1j * (sss * sac - ssc * sas)) / det
    return out


def analyse(p: Plan, series: Series, hold: bool = False) -> BlockAnalysis:
    """The per-block analysis of a sweep's logged ``series`` (module docstring); ``hold``: with the
    blocks of the hold at start_Hz before the sweep."""
    rows = len(series)
    ck = clock(p, rows)
    lag = 1 if p.jacobi else 0
    v = p.controller_values
    layout = {k: x for k, x in v.items() if k == "nSensors" or k.startswith(("sensorPosition[", "sensorDirection["))}
    to_dof = model.sensor_to_dof(model.load_platform(p.controller_fmu, **layout))      # 6 x channels in use
    ticks = np.arange(1 + lag, ck.stop_tick + 1)
    block = ck.block[ticks]
    # blocks wholly with the drive fully up and the sweep's clock running (the FMU's guard)
    first, last = block.min(initial=0), block.max(initial=-1)
    ids = np.arange(first, last + 1)
    m = len(ids)
    local = block - first
    counts = np.bincount(local, minlength=m)
    full_counts = np.bincount(local, weights=(ck.full[ticks] & (ck.sweeping[ticks] | hold)).astype(float), minlength=m)
    ends = np.zeros(m, dtype=np.int64)
    np.maximum.at(ends, local, ticks)
    starts = np.full(m, rows, dtype=np.int64)
    np.minimum.at(starts, local, ticks)
    complete = ends <= ck.stop_tick                     # the block ended by the stop (the drive still up)
    keep = (counts > 0) & (full_counts == counts) & complete
    s, c = np.sin(ck.phase[ticks]), np.cos(ck.phase[ticks])
    measured_rows = series.controller_input[ticks - lag][:, :to_dof.shape[1]] @ to_dof.T
    true_rows = series.platform_accel[ticks - lag]
    measured, true = _fit(local, s, c, measured_rows, m)[keep], _fit(local, s, c, true_rows, m)[keep]
    f = 0.5 * (ck.frequency_Hz[starts[keep]] + ck.frequency_Hz[ends[keep]])
    amp, phase = p.scenario.sweep.profile(f)
    amp, phase = np.atleast_2d(amp), np.atleast_2d(phase)
    return BlockAnalysis(frequency_Hz=f, time_s=ends[keep] * p.step_s, target_amplitude=amp, target_phase_deg=phase,
                         measured=measured, true=true,
                         errors={"measured": block_errors(measured, amp, phase), "true": block_errors(true, amp, phase)})




class SweepWriter(RunWriter):
    """A sweep's run folder: the fixed-line writer's folder, ``latest``, atomic files and full-disk
    handling, with the sweep's summary (``sweep``, ``verdict``) and files: table.txt, series.npz
    (per block, :func:`mvp.swept_report.series_arrays`: the error against frequency) and
    sweep_profile.png. The run's time series is not kept (a 2 oct/min sweep is 1.3 million
    samples of 36 signals)."""

    def __init__(self, scenario, run: dict, results_dir=None):
        self.entry: dict | None = None
        self.arrays: dict | None = None
        super().__init__(scenario, run, results_dir)

    def analysed(self, analysis: BlockAnalysis, h_info: dict) -> None:
        """The master's analysis of the finished sweep (before :meth:`finish`)."""
        from mvp import swept_report
        self.entry = swept_report.sweep_entry(self.scenario, analysis, h_info)
        self.arrays = swept_report.series_arrays(analysis)

    def _summary(self, outcome) -> dict:
        content = super()._summary(outcome)
        for key in ("lines", "milestones", "iterations", "iterations_done"):
            content.pop(key, None)
        content["sweep_spec"] = self.scenario.sweep.as_dict()
        if self.entry is not None:
            content["sweep"] = self.entry
            content["verdict"] = self.entry["verdict"]
        return content

    def _files(self, outcome, series, plots: bool) -> list:
        from mvp import swept_report
        if self.entry is None:
            return []
        text = swept_report.format_sweep(self.scenario, self.entry) + "\n"
        arrays = self.arrays

        def savez(d: Path) -> None:
            def write(tmp: Path) -> None:
                with open(tmp, "wb") as fh:
                    np.savez_compressed(fh, **arrays)
            atomic_write(d / "series.npz", write)

        files: list = [("table.txt", lambda d: write_text(d / "table.txt", text)), ("series.npz", savez)]
        if plots and len(arrays["frequency_Hz"]):
            def figure(d: Path) -> list[Path]:
                from mvp import plots as _plots, swept_plots
                _plots.save(swept_plots.profile_figure(self.scenario, arrays), d / "sweep_profile.png")
                return [d / "sweep_profile.png"]
            files.append(("figures", figure))
        return files
