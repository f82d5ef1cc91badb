"""The Controller FMU in closed loop with linear plants simulated in Python (float64).

- against an *exact* linear plant (its loop response at the lines is the controller's
  own H^-1, Co-Simulation hold included) the very first drive F_0 = H A is right:
  every reported error is the numerical floor of the single-precision FMU;
- against the same model discretised with the hold (zero-order hold), the hold's
  O(w dt) phasor error is what the iteration removes;
- over a 60 s run, the FMU (float32) and the float64 law (:mod:`mvp.control_law`)
  measure the same phasors to far better than 0.01 % and 0.005 deg.

Run with ``pytest -s`` to see the per-iteration tables.
"""
import numpy as np
import pytest

from mvp import model
from oracles import control_law
from mvp.paths import built_fmu
from test_controller_support import (ControllerFMU, ExactPlant, controller_parameters, law_settings, run_loop,
                                     table, ticks_for, zoh_plant)


def test_exact_linear_plant_errors_are_at_the_numerical_floor(platform, sensor_to_dof):
    params = controller_parameters(maxIterations=2)
    H = np.array([model.frf_force_per_accel(platform, f) for f in params["lineFreq"][:2]])
    plant = ExactPlant(zoh_plant(platform), params["lineFreq"][:2], H, sensor_to_dof)
    with ControllerFMU(built_fmu("Controller"), **params) as ctrl:
        assert ctrl.initialize() == 0
        _, acquisitions, _ = run_loop(ctrl, plant, ticks_for(params, 2))
        updates = ctrl.reals("secantUpdates", 8)
    print("\n" + table(acquisitions, "exact linear plant (H of the plant = the controller's H)"))
    assert [a.iteration for a in acquisitions] == [0, 1, 2, 2]
    # modelUpdate = 1 (the default): the corrections are floor-sized, far below
    # secantMinStep (1 %) of the targets, so the secant update leaves the exact model alone.
    assert np.all(updates == 0), updates
    # The floor of single precision: eps = 6e-8 in H (cond ~45), in sensorToDof (cond ~29)
    # and in the sums gives errors ~1e-5 of the largest target (0.06), i.e. up to ~1e-4 of
    # the smallest (0.01): 0.005 % and 0.001 deg bound it with margin (measured: 0.0017 %,
    # 0.00023 deg), far below the 1 % / 0.2 deg of the paper after eight iterations.
    for a in acquisitions:
        assert a.max_amp_err_pct < 5e-3 and a.max_phase_err_deg < 1e-3, a


def test_the_iteration_removes_the_cosimulation_hold(platform):
    """Same model as the controller's, but the force is held over each step (the DAC of a
    rig): F_0 misses by O(w dt); each iteration divides the error by > 10 down to the floor."""
    params = controller_parameters(maxIterations=4)
    with ControllerFMU(built_fmu("Controller"), **params) as ctrl:
        assert ctrl.initialize() == 0
        _, acquisitions, state = run_loop(ctrl, zoh_plant(platform), ticks_for(params, 4))
    print("\n" + table(acquisitions, "zero-order-hold plant, parameters equal to the controller's model"))
    amp = [a.max_amp_err_pct for a in acquisitions]
    phase = [a.max_phase_err_deg for a in acquisitions]
    assert 0.5 < amp[0] < 10 and 0.2 < phase[0] < 5          # 2 pi 80 Hz 1e-4 s = 2.9 deg of hold
    for k in range(1, 4):
        assert amp[k] < max(amp[k - 1] / 10, 5e-3) and phase[k] < max(phase[k - 1] / 10, 1e-3), k
    assert state == control_law.FINISHED


def test_single_precision_costs_less_than_0p01_pct_and_0p005_deg_over_60_s(platform, sensor_to_dof):
    """The FMU (float32) against the float64 law, same plant (5 % heavier than the model),
    same ticks, 60 s: eight iterations, then 44 s of monitoring windows. The default
    modelUpdate = 1: the secant update acts on the first step of both lines (a
    correction of ~5 %), so its float32 arithmetic is part of what is measured."""
    params = controller_parameters()
    plant_params = {**platform.values, "massScale": 1.05, "inertiaScale": 1.05}
    heavy = model.Platform(plant_params)
    n = 600_001
    law = control_law.simulate(law_settings(params, platform, sensor_to_dof), zoh_plant(heavy), n)
    with ControllerFMU(built_fmu("Controller"), **params) as ctrl:
        assert ctrl.initialize() == 0
        forces, acquisitions, state = run_loop(ctrl, zoh_plant(heavy), n)
        updates = ctrl.reals("secantUpdates", 8)
    assert state == law.final_state == control_law.FINISHED
    assert law.secant_updates.min() >= 1
    np.testing.assert_array_equal(updates[:2], law.secant_updates)
    assert [a.tick for a in acquisitions] == [e.tick for e in law.evaluations]
    assert len(acquisitions) > 200
    target = np.asarray(params["targetAmp"][:12]).reshape(2, 6)
    amp_cost = max(np.max(np.abs(a.meas_amp - e.meas_amp) / target) for a, e in zip(acquisitions, law.evaluations))
    phase_cost = max(np.max(np.abs(a.meas_phase_deg - e.meas_phase_deg)) for a, e in zip(acquisitions, law.evaluations))
    force_cost = np.max(np.abs(forces - law.leg_force)) / np.max(np.abs(law.leg_force))
    print(f"\nsingle-precision cost over 60 s ({len(acquisitions)} windows): amplitude {100 * amp_cost:.3g} %, "
          f"phase {phase_cost:.3g} deg, leg force {force_cost:.3g} of its peak")
    assert 100 * amp_cost < 0.01 and phase_cost < 0.005


def test_converges_to_the_tolerances_then_holds_the_drive_and_keeps_measuring(platform):
    params = controller_parameters(ampTolPct=0.1, phaseTolDeg=0.02)
    heavy = model.Platform({**platform.values, "massScale": 1.05, "inertiaScale": 1.05})
    with ControllerFMU(built_fmu("Controller"), **params) as ctrl:
        assert ctrl.initialize() == 0
        forces, acquisitions, state = run_loop(ctrl, zoh_plant(heavy), ticks_for(params, 3) + 4000)
    assert state == control_law.CONVERGED
    converged_at = next(a for a in acquisitions if a.max_amp_err_pct < 0.1 and a.max_phase_err_deg < 0.02)
    later = [a for a in acquisitions if a.tick > converged_at.tick]
    # the secant law (default) gets there at F_2; the paper's law (modelUpdate = 0) at F_3
    assert converged_at.iteration == 2 and len(later) >= 2       # monitoring windows follow
    assert all(a.iteration == 2 and a.max_amp_err_pct < 0.1 for a in later)
    assert np.max(np.abs(forces[-2000:])) > 0.1                  # the vibration goes on


def test_a_would_be_force_limit_violation_ramps_down_and_says_why(platform):
    """forceLimit just above F_0's peak force: the update to F_1 (the heavier plant needs more
    force) would exceed it, so the controller ramps to zero instead, never above the limit."""
    params = controller_parameters()
    heavy = model.Platform({**platform.values, "massScale": 1.05, "inertiaScale": 1.05})
    s = law_settings(params, platform, np.linalg.inv(model.sensor_matrix(platform)))
    f0 = np.einsum("ild,id->il", s.force_per_accel, s.target_phasors)
    limit = 1.01 * control_law.peak_force_bound(f0)
    with ControllerFMU(built_fmu("Controller"), **{**params, "forceLimit": limit}) as ctrl:
        assert ctrl.initialize() == 0
        n = ticks_for(params, 0) + 5000 + 1000
        forces, acquisitions, state = run_loop(ctrl, zoh_plant(heavy), n)
        warnings = [m for _, c, m in ctrl.messages if c == "logStatusWarning"]
    assert state == control_law.STOPPED_FORCE_LIMIT and len(acquisitions) == 1
    assert np.max(np.abs(forces)) <= limit
    assert np.all(forces[-1000:] == 0.0)                         # ramped down (rampTime 0.5 s), then zero
    assert any("forceLimit" in m for m in warnings), warnings


def test_a_non_finite_measurement_stops_safely(platform):
    params = controller_parameters()
    plant = zoh_plant(platform)
    with ControllerFMU(built_fmu("Controller"), **params) as ctrl:
        assert ctrl.initialize() == 0
        force = ctrl.force()
        n = ticks_for(params, 0) + 5000 + 1000
        trace = []
        for k in range(1, n):
            sensor = plant.step(force)
            if k == 20_500:                                      # a sensor drop-out during the window
                sensor = np.full(6, np.nan)
            force = ctrl.step(sensor)
            trace.append(force)
        assert ctrl.status()[1] == control_law.STOPPED_OTHER
    trace = np.array(trace)
    assert np.all(np.isfinite(trace)) and np.all(trace[-1000:] == 0.0)
