"""Report numerics (phasors, relative phase, errors, spectra), summary.json, tables and figures."""
from __future__ import annotations

import json
import os

import numpy as np
import pytest

from mvp import files, writer
from mvp import report
from mvp.records import IterationRecord, Outcome, Series
from mvp.writer import RunWriter
from mvp.scenario import load

STEP_S = 1e-4


def _lines_signal(t, freqs, amp, phase_deg):
    """sum_i amp[i] sin(2 pi f_i t + phase[i]) per channel: (n, 6)."""
    x = np.zeros((len(t), amp.shape[1]))
    for i, f in enumerate(freqs):
        x += amp[i] * np.sin(2 * np.pi * f * t[:, None] + np.radians(phase_deg[i]))
    return x


def test_line_phasors_recover_amplitude_and_sine_phase_of_every_line():
    s = load("trial2")
    f, a, p = report.targets(s)
    t = 3.7 + np.arange(10_000) * STEP_S             # 1 s: whole periods of 40, 60, 100 Hz; any start
    x = _lines_signal(t, f, a, p)
    ph = report.line_phasors(t, x, f)
    assert np.allclose(np.abs(ph), a, rtol=0, atol=1e-12)
    assert np.allclose(report.wrap_deg(np.degrees(np.angle(ph)) + 90 - p), 0, atol=1e-9)
    # the relative phase of a signal that has the target phases is the target
    assert np.allclose(report.relative_phase_deg(ph, p), p, atol=1e-9)


def test_relative_phase_follows_the_papers_convention():
    f = np.array([50.0, 80.0])
    target = np.array([[10, 20, 30, 40, 50, 60], [30, 20, 10, 40, 50, 60]], float)
    t = np.arange(2000) * STEP_S
    shift = 37.0                                       # every absolute phase off by the same angle
    x = _lines_signal(t, f, np.full((2, 6), 0.02), target + shift)
    rel = report.relative_phase_deg(report.line_phasors(t, x, f), target)
    assert np.allclose(rel, target, atol=1e-9)         # relative phases are blind to a common offset
    x = _lines_signal(t, f, np.full((2, 6), 0.02), target + shift + np.array([[0, 0.5, 0, 0, 0, 0], [0] * 6]))
    rel = report.relative_phase_deg(report.line_phasors(t, x, f), target)
    assert np.isclose(rel[0, 1] - target[0, 1], 0.5, atol=1e-9)


def test_errors_wrap_and_skip_zero_targets():
    assert report.wrap_deg(190.0) == pytest.approx(-170.0)
    assert report.wrap_deg(-180.0) == pytest.approx(180.0)
    e = report.amplitude_error_pct(np.array([0.0102, 0.5]), np.array([0.01, 0.0]))
    assert e[0] == pytest.approx(2.0) and np.isnan(e[1])
    assert report.max_abs(np.array([np.nan, -3.0, 2.0])) == 3.0
    assert np.isnan(report.phase_error_deg(np.array([5.0]), np.array([1.0]), np.array([0.0])))[0]


def test_amplitude_spectrum_shows_line_amplitudes():
    t = np.arange(10_000) * STEP_S
    x = _lines_signal(t, [40.0, 100.0], np.array([[0.02], [0.05]]), np.array([[0.0], [45.0]]))
    f, a = report.amplitude_spectrum(x, STEP_S)
    assert f[1] == pytest.approx(1.0)
    assert a[np.argmin(abs(f - 40)), 0] == pytest.approx(0.02, rel=1e-9)
    assert a[np.argmin(abs(f - 100)), 0] == pytest.approx(0.05, rel=1e-9)


def _record(scenario, j, amp_scale, phase_off):
    f, a, p = report.targets(scenario)
    return IterationRecord(iteration=j, time_s=3.0 + j, state=3, measured_amplitude=a * amp_scale,
                           measured_phase_deg=p + phase_off, true_amplitude=a * amp_scale,
                           true_phase_deg=p + phase_off)


def test_milestones_and_summary(tmp_path):
    s = load("trial2")
    recs = [_record(s, 0, 1.2, 5.0), _record(s, 1, 1.005, 0.1), _record(s, 2, 1.0005, 0.01)]
    assert report.first_iteration_within(recs, s, 1.0, 0.2) == 1
    assert report.first_iteration_within(recs, s, 0.1, 0.02) == 2
    w = RunWriter(s, {"run_id": "r1", "master": "fmpy"}, tmp_path)
    # latest moves only to a run that started stepping
    assert not (tmp_path / "trial2" / "latest").exists()
    assert json.loads((w.dir / "summary.json").read_text())["status"] == "starting"
    w.started()
    assert (tmp_path / "trial2" / "latest").resolve() == w.dir.resolve()
    for r in recs[:2]:
        w.add(r)
        content = json.loads((w.dir / "summary.json").read_text())
        assert content["status"] == "running" and content["iterations_done"] == len(w.records)
    w.add(recs[2])
    w.finish(Outcome("max-iterations", "done", 6.0, 1.0, 60000), series=None)
    content = json.loads((w.dir / "summary.json").read_text())
    assert content["status"] == "max-iterations"
    it = content["iterations"]
    assert [e["iteration"] for e in it] == [0, 1, 2]
    assert it[0]["max_amplitude_error_pct"] == pytest.approx(20.0)
    assert it[1]["max_phase_error_deg"] == pytest.approx(0.1)
    assert len(it[2]["table"]) == 3 * 6
    row = it[2]["table"][14]                            # line 3, Az
    assert (row["frequency_Hz"], row["dof"], row["target_amplitude"]) == (100.0, "Az", 0.03)
    assert content["milestones"]["amplitude<1%,phase<0.2deg"]["measured"] == 1
    # atomic writes leave no temporary files behind
    assert not [p for p in os.listdir(w.dir) if p.startswith(".")]
    table = (w.dir / "table.txt").read_text()
    assert "100 Hz" in table and "final amplitude (it 2)" in table and "Arz" in table


def test_table_and_figures_from_a_real_open_loop_plant_run(tmp_path, open_loop_trial2):
    """The initial drive F0 = H A through the real SimplifiedPlant FMU, measured like an iteration."""
    s, series, rec = open_loop_trial2
    w = RunWriter(s, {"run_id": "open-loop", "master": "none"}, tmp_path)
    w.add(rec)
    out = w.finish(Outcome("max-iterations", "open loop", series.time_s[-1], 0.0, len(series)), series)
    names = sorted(p.name for p in out.iterdir())
    for png in ("time_response.png", "amplitude_vs_iteration.png", "phase_vs_iteration.png",
                "errors_vs_iteration.png", "spectrum.png"):
        assert png in names and (out / png).stat().st_size > 10_000
    back = files.read_series(out / "series.npz")
    assert np.allclose(back.platform_accel, series.platform_accel, rtol=1e-6, atol=1e-9)
    text = report.format_table(s, [rec])
    assert "40 Hz" in text and "target amplitude" in text


@pytest.fixture(scope="module")
def open_loop_trial2(simplified_fmu):
    """trial2's initial drive F0 = H A (the controller's model: no damping) applied in open loop
    to the SimplifiedPlant FMU for initial ramp + settling + one window, and measured over the
    last window like the controller's first acquisition (scenario, series, record)."""
    from mvp.cosim.openloop import feedforward_force, run_open_loop
    from mvp.noise import AccelerometerNoise
    from mvp.scenario_values import plant_start_values
    s = load("trial2")
    c = s.controller
    n = int(round((c.initial_ramp_s + c.settle_s + c.window_s) / STEP_S))
    t = np.arange(n) * STEP_S
    series = run_open_loop(simplified_fmu, plant_start_values(s), feedforward_force(s, t), STEP_S,
                           AccelerometerNoise(s.noise, STEP_S))
    f, _, p = report.targets(s)
    win = slice(n - int(round(c.window_s / STEP_S)), n)
    ph = report.line_phasors(series.time_s[win], series.platform_accel[win], f)
    rec = IterationRecord(iteration=0, time_s=series.time_s[-1], state=3, measured_amplitude=np.abs(ph),
                          measured_phase_deg=report.relative_phase_deg(ph, p), true_amplitude=np.abs(ph),
                          true_phase_deg=report.relative_phase_deg(ph, p),
                          reference_phase_deg=float(np.degrees(np.angle(ph[0, 0])) + 90))
    return s, series, rec


def test_the_figures_show_the_final_drive_in_units_and_the_tolerance_bands(open_loop_trial2):
    """What the figures must say, read from the figure objects (no pixels): the time response's
    zoom is the end of the final drive's window, a few periods of the lowest line, every drive
    level labelled; every axis carries its unit; the spectrum's line panels show the verdict's
    tolerance band and the errors the spectrum itself gives."""
    import dataclasses

    import matplotlib.pyplot as plt

    from mvp import plots
    from mvp.contract import DOF_NAMES, DOF_UNITS
    s, series, rec = open_loop_trial2
    earlier = dataclasses.replace(rec, iteration=0, time_s=rec.time_s - 1.5)
    final = dataclasses.replace(rec, iteration=1)
    fig = plots.time_response(s, series, [earlier, final])
    zoom = fig.axes[1].lines[0].get_xdata()            # row Ax, right column: the achieved waveform
    h = series.time_s[1] - series.time_s[0]
    assert zoom[-1] == pytest.approx(final.time_s) and zoom[0] >= final.time_s - s.controller.window_s
    lowest = min(ln.frequency_Hz for ln in s.lines)
    assert zoom[-1] - zoom[0] == pytest.approx(3 / lowest, abs=2 * h)      # three periods of 40 Hz
    assert "final drive F1" in fig.get_suptitle()
    assert [t.get_text() for t in fig.axes[0].texts] == ["F0", "F1"]
    assert [ax.get_ylabel() for ax in fig.axes[::2]] == [f"{n} [{u}]" for n, u in zip(DOF_NAMES, DOF_UNITS)]
    plt.close(fig)

    fig = plots.spectrum(s, series, [final])
    lines_panels = [ax for ax in fig.axes if ax.get_ylabel() == "amplitude error [%]"]
    assert len(lines_panels) == 2                          # the first of each row of three carries the label
    band = fig.axes[1].patches[0].get_extents()            # Ax's line panel: the +-3 % band (trial2 states none)
    y0, y1 = fig.axes[1].transData.inverted().transform([[0, band.y0], [0, band.y1]])[:, 1]
    assert (y0, y1) == (pytest.approx(-3.0, abs=1e-6), pytest.approx(3.0, abs=1e-6))
    f, ta, _ = report.targets(s)
    ph = report.line_phasors(series.time_s[-10001:-1], series.platform_accel[-10001:-1], f)
    true_points = fig.axes[1].lines[0].get_ydata()
    np.testing.assert_allclose(true_points, 100 * (np.abs(ph[:, 0]) / ta[:, 0] - 1), atol=1e-6)
    plt.close(fig)


def test_the_verdict_gives_intervals_for_a_measurement_and_none_for_the_true_motion():
    from mvp.uncertainty import verdict
    errors_pct, errors_deg = np.full((1, 6), 0.5), np.full((1, 6), 0.2)
    errors_pct[0, 4] = 1.5
    measured = verdict(errors_pct, errors_deg, np.full((1, 6), 0.3), np.full((1, 6), 0.1), [(3.0, 1.0)])[0]
    true = verdict(errors_pct, errors_deg, None, None, [(3.0, 1.0)])[0]
    text = report.verdict_sentence(measured, [40.0])
    assert "MET" in text and "worst Ary at 40 Hz" in text and "1.5 % +- 0.3" in text and "(95 %)" in text
    text = report.verdict_sentence(true, [40.0])
    assert "worst Ary at 40 Hz: |amplitude error| 1.5 %, |phase error| 0.2 deg" in text
    assert "+-" not in text and "95 %" not in text
