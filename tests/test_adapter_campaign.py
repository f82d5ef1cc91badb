"""trial2 through the hardware adapter and the rig emulator (lockstep) is trial2 with the plant FMU.

The master (``mvp.cosim.fmpy_master.run_closed_loop``) runs the scenario twice: once with
the simplified plant FMU, once with ``PLANT=rig`` (the adapter FMU, the
emulator running the same plant behind it). Everything logged -- forces,
accelerations, what the controller read, its state changes, every iteration's
measured and true errors -- must be identical to the last bit. Shortened to F0
and one iteration (about 6 s simulated) to keep the suite fast; the mechanism
does not depend on the length (``make simulate SCENARIO=trial2 PLANT=rig`` runs
the full campaign).
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mvp import scenario as scen
from mvp.cosim.campaign import resolve_plant
from mvp.cosim.fmpy_master import run_closed_loop


def with_sensors(s, n: int):
    """``s`` with ``n`` accelerometers (its ``[sensors] channels``: the nSensors of the plant and of the
    controller's model)."""
    return dataclasses.replace(s, sensors=dataclasses.replace(s.sensors, channels=n))


@pytest.mark.parametrize("which", ["trial2", "identified", "twelve sensors"])
def test_trial2_through_the_rig_is_bit_identical_to_the_plant(simplified_fmu, identified_quick, which):
    # "identified": the controller's noise check and identification run through the rig too;
    # "twelve sensors": nSensors = 12, 18-channel sensor frames, the noise on twelve channels
    # ("twelve sensors" on the short identified campaign: what matters is the 18-channel frames)
    base = scen.load("trial2").with_overrides(max_iterations=1) if which == "trial2" else identified_quick
    if which == "twelve sensors":
        base = with_sensors(base, 12)
    direct = run_closed_loop(base, resolve_plant("simplified"))
    via_rig = run_closed_loop(base.with_overrides(plant="rig"), resolve_plant("rig"))
    assert direct.outcome.status == via_rig.outcome.status == "max-iterations"
    for name in ("time_s", "platform_accel", "sensor_accel", "controller_input", "leg_force_N"):
        a, b = getattr(direct.series, name), getattr(via_rig.series, name)
        assert a.shape == b.shape and a.tobytes() == b.tobytes(), name
    if which == "twelve sensors":
        assert np.abs(via_rig.series.sensor_accel[:, 6:]).max() > 0 and via_rig.run.get("link_counters")
    else:
        assert not np.any(via_rig.series.sensor_accel[:, 6:]) and not np.any(via_rig.series.controller_input[:, 6:])
    assert direct.series.events == via_rig.series.events
    assert len(direct.records) == len(via_rig.records) == 2
    for r, s in zip(direct.records, via_rig.records):
        for f in dataclasses.fields(r):
            x, y = getattr(r, f.name), getattr(s, f.name)
            assert np.array_equal(np.asarray(x), np.asarray(y)), f.name
