"""The second master (libcosim) against the project's fmpy master on the same FMUs and scenario.

libcosim's fixed-step algorithm is Jacobi (every FMU steps from t_k with the
outputs of t_k), which is the fmpy master's ``coupling = "jacobi"``. With the
same noise seed the two are the same computation: the controller works in
single precision and sees identical inputs, so its measurements agree bit for
bit; the master's own phasors of the true platform acceleration differ only by
the rounding of the communication times (libcosim counts nanoseconds, the
fmpy master multiplies k h), about 1e-12 relative. The issue's bound is 1e-6.

Shortened trial2 (F0 and one iteration, 6 s simulated) to keep the test fast;
``python -m mvp compare trial2`` runs the whole campaign.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

pytest.importorskip("libcosimpy")

from mvp.cosim import libcosim_master as lm  # noqa: E402
from mvp import scenario  # noqa: E402


@pytest.fixture(scope="module")
def comparison(identified_quick):
    # trial2 with its noise check and the identification before F0 (short timing): libcosim runs
    # them as fmpy does
    return lm.compare_with_fmpy(identified_quick, coupling="jacobi")


def test_libcosim_runs_the_campaign_to_the_same_end(comparison):
    a, b = comparison["outcomes"]["fmpy"], comparison["outcomes"]["libcosim"]
    assert b.status == a.status == "max-iterations"
    assert b.steps == a.steps
    assert comparison["libcosim"]["coupling"] == "jacobi"
    assert [e["iteration"] for e in comparison["libcosim"]["iterations"]] == [0, 1]


def test_per_iteration_errors_in_summary_agree_to_1e_6(comparison):
    diffs = comparison["differences"]
    assert diffs["iterations"] == 0.0
    worst = {k: v for k, v in diffs.items() if v > 1e-6}
    assert not worst, f"relative differences above 1e-6: {worst}"
    # what the controller measured (single precision, identical inputs): identical
    for key in ("max_amplitude_error_pct", "max_phase_error_deg", "amplitude", "phase_deg"):
        assert diffs[key] == 0.0, key


def test_logged_signals_agree(comparison):
    a, b = comparison["series"]["fmpy"], comparison["series"]["libcosim"]
    assert len(a) == len(b)
    # forces and the noisy controller input: the same numbers
    assert np.array_equal(a.leg_force_N, b.leg_force_N)
    assert np.array_equal(a.controller_input, b.controller_input)
    # the plant's outputs: within rounding of the communication times
    peak = np.max(np.abs(a.platform_accel))
    assert np.max(np.abs(a.platform_accel - b.platform_accel)) <= 1e-9 * peak


def test_step_size_must_be_whole_nanoseconds():
    assert lm.step_size_ns(1e-4) == 100_000
    with pytest.raises(ValueError):
        lm.step_size_ns(1.5e-10)


def test_without_noise_the_sensor_path_is_a_libcosim_connection():
    from mvp.cosim import fmpy_master as master
    sc = scenario.load("trial2").with_overrides(noise=False, stop_time_s=0.3)
    sc = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, noise_windows=None))  # drive at once
    a = master.run_closed_loop(lm.with_coupling(sc, "jacobi"))
    b = lm.run_closed_loop(sc)
    assert b.outcome.status == a.outcome.status == "time-limit"
    assert np.array_equal(a.series.leg_force_N, b.series.leg_force_N)
    assert np.array_equal(b.series.controller_input, b.series.sensor_accel)
    peak = np.max(np.abs(a.series.platform_accel))
    assert peak > 0 and np.max(np.abs(a.series.platform_accel - b.series.platform_accel)) <= 1e-9 * peak


def test_twelve_accelerometers_with_noise_are_the_fmpy_masters_jacobi_run():
    """nSensors = 12 (plant and controller): libcosim reads the twelve channels in use, applies the
    same twelve-channel noise and overrides all twelve inputs; forces and what the controller read
    are the fmpy master's (Jacobi) exactly."""
    from mvp.cosim import fmpy_master as master
    from test_adapter_campaign import with_sensors
    sc = scenario.load("trial2").with_overrides(stop_time_s=0.3)
    sc = with_sensors(dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, noise_windows=None)), 12)
    assert sc.noise.enabled
    a = master.run_closed_loop(lm.with_coupling(sc, "jacobi"))
    b = lm.run_closed_loop(sc)
    assert b.outcome.status == a.outcome.status == "time-limit"
    assert np.array_equal(a.series.leg_force_N, b.series.leg_force_N)
    assert np.array_equal(a.series.controller_input, b.series.controller_input)
    assert np.mean(b.series.controller_input[1:, 6:] != 0) > 0.9    # noise on channels 7..12 too (some codes 0)
    peak = np.max(np.abs(a.series.sensor_accel))
    assert peak > 0 and np.max(np.abs(a.series.sensor_accel - b.series.sensor_accel)) <= 1e-9 * peak


def test_libcosim_logs_the_sweep_controllers_clock_as_the_fmpy_master_does(tmp_path):
    """A sweep's log holds the SweepController's clock after the leg forces (contract.SWEEP_CLOCK):
    libcosim's the fmpy master's Jacobi run's, number for number (0.2 s: the ramp up at start_Hz and
    its first blocks)."""
    from mvp.cosim import fmpy_master as master
    from test_swept import _short_sweep
    sc = scenario.load(_short_sweep(tmp_path))
    sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, stop_time_s=0.2))
    a = master.run_closed_loop(lm.with_coupling(sc, "jacobi"))
    b = lm.run_closed_loop(sc)
    assert b.outcome.status == a.outcome.status == "time-limit"
    assert np.array_equal(a.series.leg_force_N, b.series.leg_force_N) and np.abs(b.series.leg_force_N).max() > 0
    assert np.array_equal(a.series.sweep_clock, b.series.sweep_clock)
    assert b.series.sweep_clock[-1, 0] == 14.0 and b.series.sweep_clock[-1, 2] >= 2     # start_Hz; blocks counted
