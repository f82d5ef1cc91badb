"""The broadband FRF measurement (mvp.frf, openloop.measure_frf): multisine drive, H1 estimator."""
from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from mvp import frf, model
from oracles.control_law import LinearPlant
from mvp.cosim import campaign
from mvp.cosim.openloop import measure_frf
from mvp.paths import REPO
from mvp.scenario import load

SETTINGS = frf.FRFSettings(f_min_Hz=20.0, f_max_Hz=150.0, period_s=0.1, patterns=6, periods=2, settle_s=0.3)
LINES = (40.0, 60.0, 100.0)


@pytest.fixture(scope="module")
def trial2_plan(simplified_fmu, controller_fmu):
    return campaign.plan(load("trial2").with_overrides(noise=False))


@pytest.fixture(scope="module")
def direct(trial2_plan):
    return measure_frf(trial2_plan, SETTINGS, noise=False)


@pytest.fixture(scope="module")
def settled(trial2_plan):
    """Settling 2 s per pattern: the lowest mode's transient (about 0.16 s time constant with
    10 kg) has decayed to parts in 1e5, so the drive is periodic over the recorded periods."""
    return measure_frf(trial2_plan, dataclasses.replace(SETTINGS, settle_s=2.0), noise=False)


def test_the_estimate_is_the_exact_linear_plants(trial2_plan, direct, platform):
    """The same drive through the exact zero-order-hold model of eq. (1) and the same estimator:
    the FMU's FRF equals it to the integration error (transients included, so any settling works)."""
    s, h = SETTINGS, trial2_plan.step_s
    plat = model.load_platform(trial2_plan.physics_fmu, **trial2_plan.scenario.plant.parameters)
    S = model.sensor_matrix(plat)
    lp = LinearPlant.zero_order_hold(model.mass_matrix(plat), model.damping_matrix(plat),
                                     model.stiffness_matrix(plat), model.jacobian(plat), np.eye(6), h)
    force, freqs, recorded = frf.multisine(s, h)
    y = lp.run(force)                          # y[k]: after step k, i.e. log row k + 1
    rows = np.vstack([np.zeros((1, 6)), y[:-1]])
    H, _, _ = frf.h1(force, rows, recorded, h, freqs, s.samples(h)[0])
    np.testing.assert_allclose(direct.true_accel_per_force, H, rtol=0, atol=1e-7 * np.abs(H).max())
    # through the accelerometers and the sensor map, the same
    np.testing.assert_allclose(direct.accel_per_force, H, rtol=0, atol=1e-7 * np.abs(H).max())
    # 0.3 s of settling leaves a little transient in the recorded periods: coherence just below 1
    assert np.all(direct.coherence > 0.999)
    np.testing.assert_allclose(direct.condition, 1.0, rtol=1e-9)   # orthogonal patterns: Gxx = c I
    assert S.shape == (6, 6)


def test_at_the_lines_it_is_eq_11_up_to_the_hold(settled, trial2_plan):
    # H(w)^-1 of the plant's own parameters (no model error); the force hold adds terms of order w h
    plat = model.load_platform(trial2_plan.physics_fmu, **trial2_plan.scenario.plant.parameters)
    model_H = np.array([model.frf_accel_per_force(plat, f) for f in LINES])
    assert np.all(settled.coherence > 1 - 1e-6)
    for row in frf.line_comparison(settled, LINES, model_H):
        f = row["frequency_Hz"]
        assert row["max_amplitude_error_pct"] < 2.0, row
        assert row["max_phase_error_deg"] < 360 * f * trial2_plan.step_s, row       # below one sample


def test_noise_lowers_the_coherence_not_the_estimate(trial2_plan, direct):
    noisy_plan = campaign.plan(load("trial2"))
    loud = dataclasses.replace(noisy_plan.scenario.noise, density=3e-4)        # 30x trial2's floor
    noisy_plan = dataclasses.replace(noisy_plan, scenario=dataclasses.replace(noisy_plan.scenario, noise=loud))
    noisy = measure_frf(noisy_plan, SETTINGS, noise=True)
    assert 0.9 < np.nanmin(noisy.coherence) < 0.999
    big = np.abs(direct.accel_per_force) > 0.1 * np.abs(direct.accel_per_force).max()
    rel = np.abs(noisy.accel_per_force[big] / direct.accel_per_force[big] - 1)
    assert np.median(rel) < 0.05


def test_through_the_rig_it_is_the_plants(trial2_plan, direct, adapter_fmu):
    rig_plan = campaign.plan(trial2_plan.scenario, campaign.resolve_plant("rig"))
    via_rig = measure_frf(rig_plan, SETTINGS, noise=False)
    assert via_rig.accel_per_force.tobytes() == direct.accel_per_force.tobytes()


@pytest.mark.parametrize("change, words", [
    (dict(patterns=5), "at least 6"), (dict(period_s=0.10005), "whole number"),
    (dict(f_max_Hz=6000.0), "band"),
])
def test_settings_that_cannot_work_are_refused(change, words):
    with pytest.raises(ValueError, match=words):
        dataclasses.replace(SETTINGS, **change).check(1e-4)


def test_the_cli_writes_the_measurement(tmp_path, simplified_fmu, controller_fmu):
    # the former 10 Hz grid: the command's wiring at an eighth of the default's drive time
    r = subprocess.run([sys.executable, "-m", "mvp", "frf", "trial2", "--out", str(tmp_path), "--patterns", "6",
                        "--settle", "0.3", "--period", "0.1", "--band", "20", "200", "--no-plots"],
                       capture_output=True, text=True, timeout=300,
                       env={**os.environ, "PYTHONPATH": str(REPO / "python")})
    assert r.returncode == 0, r.stderr
    run = next((tmp_path / "trial2").glob("frf-*"))
    summary = json.loads((run / "summary.json").read_text())
    assert [row["frequency_Hz"] for row in summary["against_the_controllers_model"]] == list(LINES)
    with np.load(run / "frf.npz") as z:
        assert z["accel_per_force"].shape == (19, 6, 6)


def test_at_the_lines_it_agrees_with_the_controllers_identification(settled, simplified_fmu, controller_fmu):
    """Two measurements of the same rig: the broadband FRF (multisine, H1) and the controller
    FMU's own identification at the lines (trial2-identified, noise off, F_0 only). The
    identification's F_0 = H_identified A is read back from the leg forces over F_0's window;
    the FRF predicts its response G_frf F_0, which must be the target A: the two agree to
    0.5 % of each line's target norm (the FRF's 2 s of settling leaves parts in 1e5; the
    identification's 1 s settling and the controller's float32 most of the rest)."""
    from mvp.cosim.fmpy_master import run_closed_loop
    s = load("trial2-identified").with_overrides(noise=False, max_iterations=0)
    r = run_closed_loop(s)
    assert r.outcome.status == "max-iterations" and r.run["controller_report"]["ident_problem"] == 0
    p = campaign.plan(s)
    first = r.records[0]
    last_tick = int(round(first.time_s / p.step_s)) - 1
    rows = np.arange(last_tick - p.window_samples + 1, last_tick + 1)
    t = rows * p.step_s
    # leg force held over [t_k, t_k+1) is the controller's output of tick k: its phasor per line
    force = np.array([[2.0 / len(t) * np.sum(r.series.leg_force_N[rows, leg] * (np.sin(2 * np.pi * f * t)
                       + 1j * np.cos(2 * np.pi * f * t))) for leg in range(6)] for f in LINES])
    G = frf.at_frequencies(settled, LINES)
    predicted = np.einsum("ild,id->il", G, force)          # against the phase clock (t = 0)
    # the paper's relative phase: every phasor turned by one angle, Ax of line 1 to its target phase
    target = np.array([np.array(ln.amplitude) * np.exp(1j * np.radians(ln.phase_deg)) for ln in s.lines])
    predicted *= np.exp(-1j * (np.angle(predicted[0, 0]) - np.angle(target[0, 0])))
    err = np.linalg.norm(predicted - target, axis=1) / np.linalg.norm(target, axis=1)
    achieved = first.true_amplitude * np.exp(1j * np.radians(first.true_phase_deg))
    achieved_err = np.linalg.norm(achieved - target, axis=1) / np.linalg.norm(target, axis=1)
    print("\n  |G_frf F0 - A| / |A| per line:", [f"{100 * e:.3f} %" for e in err],
          " achieved:", [f"{100 * e:.3f} %" for e in achieved_err])
    assert np.all(err < 5e-3), err
    assert np.all(achieved_err < 5e-3), achieved_err


def test_the_default_grid_reaches_below_the_lines_and_resolves_the_loaded_modes(trial2_plan):
    """FRFSettings' defaults against trial2's loaded platform (the plant's M, C, K): the band starts
    below its lowest mode and first line, every mode above 10 Hz has at least six bins in its
    half-power band (2 zeta f wide), and the drive lasts 24 s."""
    s, h = frf.FRFSettings(), trial2_plan.step_s
    plat = model.load_platform(trial2_plan.physics_fmu, **trial2_plan.scenario.plant.parameters)
    M, C, K = model.mass_matrix(plat), model.damping_matrix(plat), model.stiffness_matrix(plat)
    A = np.block([[np.zeros((6, 6)), np.eye(6)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    poles = [p for p in np.linalg.eigvals(A) if p.imag > 0]
    f_mode, zeta = np.abs(poles) / (2 * np.pi), -np.real(poles) / np.abs(poles)
    n_period, n_settle = s.samples(h)
    df = 1 / (n_period * h)
    bins = np.arange(np.ceil(s.f_min_Hz / df), np.floor(s.f_max_Hz / df) + 1) * df
    assert bins[0] < f_mode.min() and bins[0] < min(LINES) and bins[-1] >= max(LINES)
    for f, z in zip(f_mode, zeta):
        if f > 10:
            assert np.sum(np.abs(bins - f) <= z * f) >= 6, (f, z)
    assert s.patterns * (n_settle + s.periods * n_period) * h == pytest.approx(24.0)


def test_the_figures_share_a_row_scale_unwrap_the_phase_and_mark_the_good_coherence(direct):
    """What the FRF figures say, read from the figure objects: one y-range per DOF row, the phase
    drawn is the unwrapped phase (no step of 180 deg or more between neighbouring bins), the lines
    labelled, and the coherence figure's 1 % random-error level from the number of averages."""
    import matplotlib.pyplot as plt
    from mvp import frf_plots
    lines = list(LINES)
    for what in ("magnitude", "phase"):
        fig = frf_plots.frf_matrix(direct, what, direct.true_accel_per_force, lines, (16.7, 19.8), "trial2")
        grid = np.array(fig.axes[:36]).reshape(6, 6)
        for row in grid:
            assert len({ax.get_ylim() for ax in row}) == 1
        assert grid[0, 0].get_ylabel() == ("Ax [(m/s2)/N]" if what == "magnitude" else "Ax phase [deg]")
        assert [t.get_text() for t in grid[0, 0].texts] == ["40", "60", "100"]
        assert fig.get_suptitle().startswith("trial2: FRF")
        if what == "phase":
            drawn = np.array([[grid[i, j].lines[0].get_ydata() for j in range(6)] for i in range(6)])
            drawn = np.moveaxis(drawn, -1, 0)                          # (nf, 6, 6)
            assert np.all(np.abs(np.diff(drawn, axis=0)) < 180)
            wrapped = np.degrees(np.angle(direct.accel_per_force))
            np.testing.assert_allclose(np.cos(np.radians(drawn - wrapped)), 1.0, atol=1e-9)   # the same angles
            assert np.all(np.abs(drawn[-1]) <= 180)
        plt.close(fig)
    fig = frf_plots.coherence(direct, lines, averages=SETTINGS.patterns * SETTINGS.periods)
    ax = fig.axes[0]
    assert ax.get_yscale() == "log" and ax.get_ylabel() == "1 - multiple coherence"
    level = [ln for ln in ax.lines if ln.get_label().startswith("random error")][0]
    assert level.get_ydata()[0] == pytest.approx(frf.incoherence_for_random_error(0.01, 12))
    np.testing.assert_allclose(ax.lines[0].get_ydata(), np.clip(1 - direct.coherence[:, 0], 1e-12, None))
    plt.close(fig)
