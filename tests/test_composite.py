"""The closed-loop MVP as one FMU (fmpy's container FMU with controller, plant and mounting loads).

Checked: fmpy's validation; the composite's outputs are the fmpy master's logged
signals, bit for bit, when that master uses the composite's coupling (Jacobi,
no noise): the container applies the connections in the order that makes its
``platformAccel`` the value the master logs (see mvp.integration.composite); the interface
loads are those of a rigid payload, computed here from the accelerations.
"""
from __future__ import annotations

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from mvp import scenario
from mvp.integration import composite
from mvp.cosim import fmpy_master as master
from mvp.cosim.libcosim_master import with_coupling

STOP_S = 0.6     # into the initial ramp: every DOF moving, the whole loop exercised
MOUNT_M = 0.02


@pytest.fixture(scope="module")
def trial2(trial2_at_once):
    # trial2 without its noise check: the drive starts at once
    return scenario.load(trial2_at_once).with_overrides(noise=False, stop_time_s=STOP_S)


@pytest.fixture(scope="module")
def fmu(tmp_path_factory, trial2):
    return composite.build(trial2, tmp_path_factory.mktemp("composite") / "MVPClosedLoop.fmu", MOUNT_M)


@pytest.fixture(scope="module")
def runs(fmu, trial2):
    got = composite.simulate(fmu, STOP_S, trial2.simulation.step_s,
                             outputs=("platformAccel", "legForce", "interfaceForce", "interfaceMoment"))
    ref = master.run_closed_loop(with_coupling(trial2, "jacobi"))
    return got, ref


def test_composite_passes_fmpy_validation(fmu):
    assert validate_fmu(str(fmu)) == []


def test_composite_gives_the_accelerations_of_the_separate_fmus(runs):
    got, ref = runs
    assert got["platformAccel"].shape == ref.series.platform_accel.shape
    assert np.max(np.abs(ref.series.platform_accel)) > 1e-3
    assert np.array_equal(got["platformAccel"], ref.series.platform_accel)
    assert np.array_equal(got["legForce"], ref.series.leg_force_N)


def test_interface_loads_are_the_rigid_payloads(runs, trial2):
    got, _ = runs
    p = trial2.plant.parameters
    m, inertia, zc = p["payloadMass"], np.array(p["payloadInertia"]), p["payloadComHeight"]
    a = got["platformAccel"]
    alpha = a[:, 3:]
    a_com = a[:, :3] + np.cross(alpha, [0.0, 0.0, zc])
    force = m * a_com
    moment = inertia * alpha + np.cross([0.0, 0.0, zc - MOUNT_M], force)
    scale_f, scale_m = np.max(np.abs(force)), np.max(np.abs(moment))
    assert np.max(np.abs(got["interfaceForce"] - force)) <= 1e-12 * scale_f
    assert np.max(np.abs(got["interfaceMoment"] - moment)) <= 1e-12 * scale_m


DISABLE_S, ENABLE_STOP_S = 1.2, 2.2   # disabled in the initial ramp (1.5 s); trial2's rampTime is 0.5 s


def test_composite_has_an_enable_input_starting_at_1(fmu):
    from fmpy import read_model_description
    inputs = {v.name: v for v in read_model_description(str(fmu)).modelVariables if v.causality == "input"}
    assert list(inputs) == ["enable"]
    assert inputs["enable"].type == "Real" and float(inputs["enable"].start) == 1.0


def test_enable_0_brings_the_platform_to_rest(fmu, trial2):
    got = composite.simulate(fmu, ENABLE_STOP_S, trial2.simulation.step_s, outputs=("platformAccel", "legForce"),
                             inputs={"enable": lambda t: 1.0 if t < DISABLE_S else 0.0})
    t, accel, force = got["time_s"], np.abs(got["platformAccel"]), np.abs(got["legForce"])
    before = accel[(t > DISABLE_S - 0.1) & (t < DISABLE_S)].max()
    assert before > 0.05
    ramp_s = trial2.controller.ramp_s
    assert np.all(force[t > DISABLE_S + ramp_s + 0.01] == 0.0)          # the ramp done: no drive at all
    assert accel[t > DISABLE_S + ramp_s + 0.3].max() < 1e-5 * before    # and 0.3 s later the platform is at rest


def test_the_composite_runs_the_identification_like_the_separate_fmus(tmp_path, identified_quick):
    """The closed-loop composite of a campaign with the noise check and the identification
    (short timing): the same forces and accelerations as the master running the two FMUs."""
    s = identified_quick.with_overrides(noise=False)
    fmu = composite.build(s, tmp_path / "MVPClosedLoop-identified.fmu", MOUNT_M)
    got = composite.simulate(fmu, s.simulation.stop_time_s, s.simulation.step_s,
                             outputs=("platformAccel", "legForce"))
    ref = master.run_closed_loop(with_coupling(s, "jacobi"))
    assert ref.outcome.status == "max-iterations" and ref.run["controller_report"]["ident_problem"] == 0
    assert np.max(np.abs(ref.series.leg_force_N)) > 0.1
    n = len(ref.series)              # the master stops at the controller's end; the composite runs on
    assert np.array_equal(got["legForce"][:n], ref.series.leg_force_N)
    assert np.array_equal(got["platformAccel"][:n], ref.series.platform_accel)


def test_the_composite_connects_all_twelve_accelerometers(tmp_path, trial2):
    """nSensors = 12 on the plant and in the controller's model: the composite's sensor connection
    carries sensorAccel[1..12] (plant.nSensors is one of its parameters) and its forces and
    accelerations are the master's, bit for bit."""
    from test_adapter_campaign import with_sensors
    s = with_sensors(trial2, 12).with_overrides(stop_time_s=0.3)
    fmu = composite.build(s, tmp_path / "MVPClosedLoop-12.fmu", MOUNT_M)
    from fmpy import read_model_description
    names = {v.name for v in read_model_description(str(fmu)).modelVariables}
    assert {"plant.nSensors", "controller.nSensors"} <= names
    got = composite.simulate(fmu, 0.3, s.simulation.step_s, outputs=("platformAccel", "legForce"))
    ref = master.run_closed_loop(with_coupling(s, "jacobi"))
    assert np.abs(ref.series.sensor_accel[:, 6:]).max() > 0
    assert np.array_equal(got["legForce"], ref.series.leg_force_N)
    assert np.array_equal(got["platformAccel"], ref.series.platform_accel)
    config, _ = composite.configuration(s, MOUNT_M)
    sensor_path = next(c for c in config.connections if c.startConnectors[0].name == "sensorAccel[1]")
    assert [v.name for v in sensor_path.endConnectors] == [f"sensorAccel[{i}]" for i in range(1, 13)]
