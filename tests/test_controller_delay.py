"""The controller's ``ioDelay``: a loop with a known transport delay (a rig in real-time mode
applies each command ``commandLeadSamples`` samples late) is compensated by rotating every
line's model, H_i e^(+j w_i ioDelay), at the configuration tick.

The plant is the exact linear plant of test_controller_loop (its loop response at the lines is
the controller's own H^-1, Co-Simulation hold included) behind an L-sample delay line, so its
loop response is exactly e^(-j w L Ts) H^-1: with ioDelay = L Ts the very first drive is right
and every error is the single-precision floor; without it the paper's law (modelUpdate = 0)
iterates with a model 32 deg (50 Hz) and 52 deg (80 Hz) off in phase.

Run with ``pytest -s`` to see the per-iteration tables.
"""
import numpy as np
import pytest

from mvp import model
from oracles import control_law
from mvp.paths import built_fmu
from plant_variants import Delayed
from test_controller_support import (TS, ControllerFMU, ExactPlant, controller_parameters, law_settings,
                                     paired_table, run_loop, table, ticks_for, zoh_plant)

L = 18      # samples: the adapter's commandLeadSamples at realtime_factor 0.25 (issue 5)


def delayed_exact_plant(platform, sensor_to_dof, params):
    H = np.array([model.frf_force_per_accel(platform, f) for f in params["lineFreq"][:2]])
    return Delayed(ExactPlant(zoh_plant(platform), params["lineFreq"][:2], H, sensor_to_dof), L)


def run_fmu(params, plant, iterations):
    with ControllerFMU(built_fmu("Controller"), **params) as ctrl:
        assert ctrl.initialize() == 0
        _, acquisitions, state = run_loop(ctrl, plant, ticks_for(params, iterations))
    return acquisitions, state


def test_io_delay_compensates_a_known_loop_delay_to_the_numerical_floor(platform, sensor_to_dof):
    params = controller_parameters(maxIterations=2, settleTime=0.5, ioDelay=L * TS)
    acquisitions, _ = run_fmu(params, delayed_exact_plant(platform, sensor_to_dof, params), 2)
    print("\n" + table(acquisitions, f"exact linear plant behind {L} samples, ioDelay = {L} Ts"))
    assert [a.iteration for a in acquisitions] == [0, 1, 2, 2]
    # the floor of test_controller_loop (0.005 % / 0.001 deg; measured there 0.0017 % /
    # 0.00023 deg): the rotation adds one float32 rounding per element of H, nothing more
    for a in acquisitions:
        assert a.max_amp_err_pct < 5e-3 and a.max_phase_err_deg < 1e-3, a
    # the float64 mirror: the same drive, so the same floor (of float64 here)
    law = control_law.simulate(law_settings(params, platform, sensor_to_dof),
                               delayed_exact_plant(platform, sensor_to_dof, params), ticks_for(params, 2))
    assert [e.tick for e in law.evaluations] == [a.tick for a in acquisitions]
    for e in law.evaluations:
        assert e.max_amp_err_pct < 1e-6 and e.max_phase_err_deg < 1e-6, e


def test_without_io_delay_the_papers_law_is_worse(platform, sensor_to_dof):
    """Same plant, ioDelay = 0: the paper's law (fixed model) still carries errors of tens of
    per cent / degrees after two updates (its rate |1 - e^(-j w L Ts)| is 0.56 at 50 Hz and
    0.87 at 80 Hz, before the relative-phase frame mixes the lines); the secant law
    (the default) learns part of the rotation from the measured steps but is not at the floor
    either (measured: paper 1.93 % / 1.89 deg, secant 0.16 % / 3.65 deg after two updates)."""
    base = controller_parameters(maxIterations=2, settleTime=0.5)
    paper, _ = run_fmu({**base, "modelUpdate": 0}, delayed_exact_plant(platform, sensor_to_dof, base), 2)
    secant, _ = run_fmu(base, delayed_exact_plant(platform, sensor_to_dof, base), 2)
    print("\n" + paired_table(paper, secant, f"exact linear plant behind {L} samples, ioDelay = 0"))
    # F_0: the relative phase absorbs line 1's lag (50 Hz: 32.4 deg); line 2 is left with the
    # difference, 360 (80 - 50) L Ts = 19.4 deg, and the amplitudes are right
    assert paper[0].max_phase_err_deg == pytest.approx(360 * 30 * L * TS, abs=0.1)
    # deterministic (no noise): every updated level of the paper's law is > 1 % and > 1 deg
    # off, 200 and 1000 times the floor the compensated loop reaches (previous test)
    for a in paper[1:]:
        assert a.max_amp_err_pct > 1.0 and a.max_phase_err_deg > 1.0, a
    assert secant[-1].max_phase_err_deg > 1.0, secant[-1]
