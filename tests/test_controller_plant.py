"""The Controller FMU against the simplified plant FMU (paper Sec. 4.3, Table 4).

The plant's moving mass and inertia are 5 % above the controller's model
(massScale = inertiaScale = 1.05 on the plant only); the lines are the paper's
sim-table4 ones (the controller's defaults). Eight iterations of eq. (12). Run
``pytest -s tests/test_controller_plant.py`` for the Table-4-like report.
"""
import numpy as np

from mvp.openloop import Plant
from mvp.paths import built_fmu
from test_controller_support import TS, ControllerFMU, controller_parameters, table, ticks_for


class _PlantFMU:
    """The plant FMU with the interface run_loop expects (step: force in, sensors out)."""

    def __init__(self, plant: Plant):
        self.plant = plant

    def step(self, force):
        return self.plant.step(force, TS)[6:]


def first_passing(acquisitions, amp_pct, phase_deg):
    """First iteration whose every error is below both tolerances (None if none)."""
    return next((a.iteration for a in acquisitions
                 if a.max_amp_err_pct < amp_pct and a.max_phase_err_deg < phase_deg), None)


def test_errors_fall_every_iteration_against_a_plant_5_pct_heavier(simplified_fmu):
    from test_controller_support import run_loop
    params = controller_parameters()
    with ControllerFMU(built_fmu("Controller"), **params) as ctrl, \
            Plant(simplified_fmu, massScale=1.05, inertiaScale=1.05) as plant:
        assert ctrl.initialize() == 0
        _, acquisitions, state = run_loop(ctrl, _PlantFMU(plant), ticks_for(params, 8))
    per_iteration = acquisitions[:9]
    pass_1 = first_passing(per_iteration, 1.0, 0.2)
    pass_01 = first_passing(per_iteration, 0.1, 0.02)
    print("\n" + table(per_iteration, "SimplifiedPlant FMU, mass and inertia 5 % above the controller's model")
          + f"\n  every error below 1 % and 0.2 deg from iteration {pass_1}; "
            f"below 0.1 % and 0.02 deg from iteration {pass_01}")
    assert [a.iteration for a in per_iteration] == list(range(9))
    assert state == 5                                   # finished: maxIterations reached, drive held
    amp = np.array([a.max_amp_err_pct for a in per_iteration])
    phase = np.array([a.max_phase_err_deg for a in per_iteration])
    assert amp[0] > 5 and phase[0] > 1                  # the 5 % model error is visible at F_0
    # Errors fall at every iteration until they reach single precision's floor
    # (0.005 %, 0.001 deg: see test_controller_loop.py).
    for k in range(1, 9):
        assert amp[k] < amp[k - 1] or amp[k] < 5e-3, (k, amp)
        assert phase[k] < phase[k - 1] or phase[k] < 1e-3, (k, phase)
    assert pass_1 is not None and pass_1 <= 3 and pass_01 is not None and pass_01 <= 4
    assert amp[-1] < 5e-3 and phase[-1] < 1e-3
