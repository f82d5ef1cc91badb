"""The fmpy master in closed loop: real plant FMU + real controller FMU (+ noise).

Campaigns here are trial2 with short timing (0.1 s windows, 0.3 s ramps and settling) so that
each runs in about a second; the physics is the same as the full scenario's.
"""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from mvp import report
from mvp.cosim.campaign import resolve_plant
from mvp.cosim.fmpy_master import run_closed_loop
from mvp.paths import built_fmu
from mvp.scenario import load




def quick(name: str = "trial2", *, iterations: int = 2, noise: bool = False, coupling: str = "gauss-seidel",
          stop_time_s: float | None = None, seed: int | None = None):
    """``name`` with a short campaign: 0.3 s ramps and settling, 0.1 s windows."""
    s = load(name).with_overrides(noise=None if noise else False, seed=seed, max_iterations=iterations)
    c = dataclasses.replace(s.controller, initial_ramp_s=0.3, ramp_s=0.3, settle_s=0.3, window_s=0.1,
                            noise_windows=None)     # no noise check: the campaign starts at once
    s = dataclasses.replace(s, controller=c)
    stop = stop_time_s if stop_time_s is not None else s.campaign_time_s() + 0.1
    return dataclasses.replace(s, simulation=dataclasses.replace(s.simulation, coupling=coupling, stop_time_s=stop))


@pytest.fixture(scope="module")
def trial2_gs(simplified_fmu, controller_fmu):
    return run_closed_loop(quick())


def _max_errors(rec, s, which="measured"):
    _, ta, tp = report.targets(s)
    ea, ep = report.record_errors(rec, ta, tp, which)
    return report.max_abs(ea), report.max_abs(ep)


def test_campaign_runs_every_iteration(trial2_gs):
    s = quick()
    r = trial2_gs
    assert r.outcome.status == "max-iterations", r.outcome.message
    assert [rec.iteration for rec in r.records] == [0, 1, 2]
    # the series covers the campaign: one row per step, t_k = k h
    assert len(r.series) == r.outcome.steps + 1
    assert np.allclose(np.diff(r.series.time_s), s.simulation.step_s)
    # the controller enters its final state one tick after reporting the last window
    assert 0 <= r.outcome.simulated_time_s - r.records[-1].time_s <= 2 * s.simulation.step_s


def test_iteration_converges_and_stops_at_the_tolerances(simplified_fmu, controller_fmu):
    """sim-table4's lines and 5 % mass/inertia mismatch, on the simplified plant. The model predicts
    a contraction of the error by rho(I - H_plant^-1 H_model) = 0.034 per update at 50 and 80 Hz;
    the plant's force hold and the drifting phase reference (Ax at line 1) add a little, so ask for
    10x per update in amplitude, a steady decrease in phase, and that the controller stops itself
    ("converged") once within its 0.1 % / 0.02 deg tolerances."""
    s = quick("sim-table4", iterations=8).with_overrides(plant="simplified")
    r = run_closed_loop(s)
    assert r.outcome.status == "converged", r.outcome.message
    errs = [_max_errors(rec, s) for rec in r.records]
    assert errs[0][0] > 10                                    # F0: the mismatch shows (Ary, 80 Hz)
    for (a0, p0), (a1, p1) in zip(errs[:2], errs[1:3]):
        assert a1 < a0 / 10 and p1 < p0 / 3
    assert errs[-1][0] < 0.1 and errs[-1][1] < 0.02
    assert all(not (a < 0.1 and p < 0.02) for a, p in errs[:-1])   # it stopped at the first pass
    assert r.records[-1].iteration <= 4


def test_controller_measurement_matches_the_masters_own(trial2_gs):
    """Without noise the controller (float32, from the six accelerometers) and the master (float64,
    from the plant's true 6-DOF acceleration) measure the same window in the same clock. A sample
    of misalignment would show as a line-dependent phase difference of 360 (f_i - f_1) h, 2.2 deg
    between 100 and 40 Hz, so 0.005 deg and 0.01 % pin the coupling and the window exactly."""
    for rec in trial2_gs.records:
        assert np.allclose(rec.measured_amplitude, rec.true_amplitude, rtol=1e-4, atol=0)
        assert np.max(np.abs(report.wrap_deg(rec.measured_phase_deg - rec.true_phase_deg))) < 5e-3


def test_controller_reports_the_same_maxima(trial2_gs):
    s = quick()
    for rec in trial2_gs.records:
        a, p = _max_errors(rec, s)
        assert rec.controller_max_amplitude_error_pct == pytest.approx(a, rel=1e-4, abs=1e-4)
        assert rec.controller_max_phase_error_deg == pytest.approx(p, rel=1e-4, abs=1e-4)


def test_jacobi_adds_a_sample_of_delay_that_the_iteration_removes(simplified_fmu, controller_fmu, trial2_gs):
    s = quick(coupling="jacobi")
    r = run_closed_loop(s)
    assert r.outcome.status == "max-iterations"
    for rec in r.records:          # consistent bookkeeping with the one-sample lag too
        assert np.max(np.abs(report.wrap_deg(rec.measured_phase_deg - rec.true_phase_deg))) < 5e-3
    # F0 sees one more sample of lag: relative phases move by 360 (f_i - f_1) h (100 Hz: 2.16 deg)
    d = report.wrap_deg(r.records[0].true_phase_deg - trial2_gs.records[0].true_phase_deg)
    f = np.array([ln.frequency_Hz for ln in s.lines])
    expected = -360.0 * (f - f[0]) * s.simulation.step_s
    assert np.allclose(d.mean(axis=1), expected, atol=0.1)
    assert _max_errors(r.records[-1], s)[1] < _max_errors(r.records[0], s)[1] / 10


def test_same_seed_same_bits_other_seed_only_noise(simplified_fmu, controller_fmu):
    a = run_closed_loop(quick(noise=True, iterations=1, seed=11))
    b = run_closed_loop(quick(noise=True, iterations=1, seed=11))
    c = run_closed_loop(quick(noise=True, iterations=1, seed=12))
    assert a.series.controller_input.tobytes() == b.series.controller_input.tobytes()
    assert a.series.leg_force_N.tobytes() == b.series.leg_force_N.tobytes()
    for ra, rb in zip(a.records, b.records):
        assert ra.measured_amplitude.tobytes() == rb.measured_amplitude.tobytes()
        assert ra.measured_phase_deg.tobytes() == rb.measured_phase_deg.tobytes()
    # another seed: F0 is the same drive (it does not depend on a measurement) ...
    n0 = int(round((0.3 + 0.3 + 0.1) / 1e-4))
    assert np.array_equal(a.series.leg_force_N[:n0], c.series.leg_force_N[:n0])
    # ... its measurement differs by noise only: ~1e-5 (m/s2)/sqrt(Hz) over 0.1 s moves amplitudes
    # by about 1 % rms (rotations are reconstructed over 0.1 m lever arms), not by the F0 error (27 %)
    da = np.abs(a.records[0].measured_amplitude - c.records[0].measured_amplitude) / a.records[0].measured_amplitude
    assert 0 < da.max() < 0.1
    assert not np.array_equal(a.series.leg_force_N[n0 + 10:], c.series.leg_force_N[n0 + 10:])


def test_time_limit_keeps_the_finished_iterations(simplified_fmu, controller_fmu):
    s = quick(iterations=5, stop_time_s=1.5)        # F0 at 0.7 s, F1 at 1.4 s, then the limit
    seen = []
    r = run_closed_loop(s, on_record=seen.append)
    assert r.outcome.status == "time-limit"
    assert [rec.iteration for rec in r.records] == [0, 1] and seen == r.records
    assert r.outcome.simulated_time_s == pytest.approx(1.5)


def test_plant_choice():
    assert resolve_plant("simplified").fmu == built_fmu("SimplifiedPlant")
    assert resolve_plant("prototype").fmu == built_fmu("VirtualPrototype")
    rig = resolve_plant("rig")
    assert rig.rig and rig.fmu == built_fmu("HardwareAdapter")
    assert resolve_plant(str(built_fmu("SimplifiedPlant"))).label == "SimplifiedPlant"


def test_plant_choice_refuses_what_is_not_an_fmu(tmp_path):
    from mvp.cosim.campaign import PlantError
    with pytest.raises(PlantError, match="no such FMU file"):
        resolve_plant("/x/y/Other.fmu")
    text = tmp_path / "notes.fmu"
    text.write_text("not a zip")
    with pytest.raises(PlantError, match="not an FMU"):
        resolve_plant(str(text))
