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

The analysis (:func:`analyse`). The master reads the FMU's own clock with the leg forces at every
tick (:data:`mvp.contract.SWEEP_CLOCK`, logged after ``legForce``): the drive's phase theta, its
frequency, the tracking filter's block of each tick and the blocks the FMU judged against its bands
(the drive fully up over the whole block, the sweep running). Over each judged block it makes the
FMU's least-squares fit of Re sin(theta) + Im cos(theta), with the logged theta, on

- the controller's input (the accelerometers after noise and ADC, through the controller's
  sensor map): the **measured** errors, what the controller saw (the FMU computes the same fit in
  single precision; its outputs ``measAmp`` ... ``maxPhaseErrDeg`` hold its last block's);
- the plant's true ``platformAccel``: the **true** errors.

theta is the FMU's single-precision phase, the one its drive is made with: its rounding is at most
half a float32 ulp below 2 pi, 2.4e-7 rad (1.4e-5 deg), far below anything the fit resolves; its
drift from the exact phase (float's rounding of theta + dtheta accumulated, 2e-3 rad over a
10-200 Hz sweep at 60 oct/min, tests/test_swept.py) is the drive's own and common to every DOF, so
it leaves the phases relative to Ax alone. Errors per DOF against the profile at the block's centre
frequency (its first and last tick's frequency averaged, as the FMU's): amplitude in %, phase in
deg relative to Ax (the profile's phases are relative to Ax). The summary's maxima are over the
blocks of the sweep after its first tenth of an octave (:data:`mvp.swept.TENTH_OCTAVE`). The
float64 clock in tests/oracles/sweep_clock.py is the test oracle of the FMU's.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from mvp import contract, model, report, sweep_values
from mvp.cosim.campaign import Plan, preflight
from mvp.files import write_npz, write_text
from mvp.records import Series
from mvp.scenario import ScenarioError
from mvp.writer import RunWriter

__all__ = ["prepare", "BlockAnalysis", "analyse", "frf_settings", "SweepWriter"]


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
    """Amplitude error (%) and phase error (deg) of phasors ``A`` (m, 6) against the profile (m, 6),
    each block's phases relative to its own Ax, with the fixed lines' conventions
    (:func:`mvp.report.amplitude_error_pct`, :func:`mvp.report.phase_error_deg`: wrapped to
    (-180, 180], NaN where a DOF's target is 0)."""
    reference = np.degrees(np.angle(A[:, :1])) - phase_deg[:, :1]
    relative = np.degrees(np.angle(A)) - reference
    return report.amplitude_error_pct(np.abs(A), amplitude), report.phase_error_deg(relative, phase_deg, amplitude)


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


def analyse(p: Plan, series: Series) -> BlockAnalysis:
    """The per-block analysis of a sweep's logged ``series`` (module docstring): the blocks the FMU
    judged against its bands, from the clock it logged (``series.sweep_clock``)."""
    if series.sweep_clock is None:
        raise ValueError("the series holds no sweep clock (contract.SWEEP_CLOCK): not a SweepController's log")
    freq, theta, block_col, judged = (series.sweep_clock[:, i] for i in range(len(contract.SWEEP_CLOCK)))
    block = block_col.astype(np.int64)                  # whole numbers: the FMU's count, exact in float32
    lag = 1 if p.jacobi else 0                          # tick n fits the sample of log row n - lag
    ids = block[judged > 0.5]                           # one judged tick per block: the block's last
    m = len(ids)
    starts = np.searchsorted(block, ids, side="left")   # the FMU's block index never decreases
    ends = np.searchsorted(block, ids, side="right") - 1
    to_dof = model.controller_sensor_map(p.controller_fmu, p.controller_values)      # 6 x channels in use
    # ticks 1 + lag .. the last row, as slices (no copy of the log); ticks outside a judged block go to bin m
    ticks = slice(1 + lag, len(series))
    rows = slice(1, len(series) - lag)
    b = block[ticks]
    local = np.searchsorted(ids, b)
    inside = local < m
    inside[inside] = ids[local[inside]] == b[inside]
    local[~inside] = m
    s, c = np.sin(theta[ticks]), np.cos(theta[ticks])
    measured_rows = series.controller_input[rows, :to_dof.shape[1]] @ to_dof.T
    measured = _fit(local, s, c, measured_rows, m)
    true = _fit(local, s, c, series.platform_accel[rows], m)
    f = 0.5 * (freq[starts] + freq[ends])               # the block's centre frequency, as the FMU's fBlock
    amp, phase = p.scenario.sweep.profile(f)
    amp, phase = np.atleast_2d(amp), np.atleast_2d(phase)
    return BlockAnalysis(frequency_Hz=f, time_s=ends * p.step_s, target_amplitude=amp, target_phase_deg=phase,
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

        files: list = [("table.txt", lambda d: write_text(d / "table.txt", text)),
                       ("series.npz", lambda d: write_npz(d / "series.npz", arrays))]
        if plots and len(arrays["frequency_Hz"]):
            def figure(d: Path) -> list[Path]:
                from mvp import plots as _plots, swept_plots
                _plots.save(swept_plots.profile_figure(self.scenario, arrays), d / "sweep_profile.png")
                return [d / "sweep_profile.png"]
            files.append(("figures", figure))
        return files
