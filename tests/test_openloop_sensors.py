"""The plant alone (mvp.cosim.openloop, mvp.cosim.linear) with the interface's MAX_SENSORS channels."""
from __future__ import annotations

import numpy as np
import pytest

from mvp.contract import MAX_SENSORS
from mvp.cosim import linear
from mvp.cosim.openloop import Plant, run_open_loop
from mvp.noise import AccelerometerNoise
from mvp.scenario import NoiseSpec

STEP_S = 1e-4


def _force(n: int) -> np.ndarray:
    t = np.arange(n)[:, None] * STEP_S
    return np.sin(2 * np.pi * 40 * t + np.arange(6)[None, :])


@pytest.mark.parametrize("n_sensors", [6, 12])
def test_run_open_loop_logs_every_channel_and_noises_those_in_use(simplified_fmu, n_sensors):
    params = {"payloadMass": 10.0, "nSensors": n_sensors}
    force = _force(2000)
    noise = AccelerometerNoise(NoiseSpec(seed=1, density=1e-5, adc_bits=16, adc_full_scale=20.0), STEP_S, n_sensors)
    series = run_open_loop(simplified_fmu, params, force, STEP_S, noise)
    assert series.sensor_accel.shape == series.controller_input.shape == (2000, MAX_SENSORS)
    assert np.all(np.abs(series.sensor_accel[:, :n_sensors]).max(axis=0) > 1e-4)
    assert not np.any(series.sensor_accel[:, n_sensors:]) and not np.any(series.controller_input[:, n_sensors:])
    assert np.mean(series.controller_input[:, :n_sensors] != series.sensor_accel[:, :n_sensors]) > 0.9
    # the step-by-step wrapper gives the same outputs (its time is a sum of steps: to rounding)
    with Plant(simplified_fmu, **params) as plant:
        run = plant.run(force[:50], STEP_S)
    assert run.sensor_accel.shape == (50, MAX_SENSORS)
    np.testing.assert_allclose(run.sensor_accel, series.sensor_accel[1:51], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(run.platform_accel, series.platform_accel[1:51], rtol=1e-9, atol=1e-12)


def test_the_linearised_plant_has_a_row_per_channel(simplified_fmu):
    """linear.linearise: outputs platformAccel[1..6] + sensorAccel[1..MAX_SENSORS]; the rows beyond
    nSensors are zero, the first six do not depend on the channels that follow (nSensors is an
    Integer parameter, set as one)."""
    six = linear.linearise(simplified_fmu, nSensors=6)
    twelve = linear.linearise(simplified_fmu, nSensors=12)
    f = 60.0
    assert six.frf(f).shape == (6 + MAX_SENSORS, 6)
    assert np.allclose(six.platform_frf(f), twelve.platform_frf(f), rtol=0, atol=1e-12)
    assert not np.any(six.sensor_frf(f)[6:]) and np.all(np.abs(twelve.sensor_frf(f)).max(axis=1) > 0)
    assert np.allclose(six.sensor_frf(f)[:6], twelve.sensor_frf(f)[:6], rtol=0, atol=1e-12)


def test_the_frf_through_twelve_accelerometers_is_the_true_one(simplified_fmu, controller_fmu):
    """openloop.measure_frf with nSensors = 12: the twelve signals through the least-squares inverse of
    the 12 x 6 sensor map give the FRF of the true platformAccel (no noise: to rounding)."""
    from mvp import frf, scenario
    from mvp.cosim import campaign
    from mvp.cosim.openloop import measure_frf
    from test_adapter_campaign import with_sensors
    s = with_sensors(scenario.load("trial2"), 12)
    p = campaign.plan(s)
    assert p.n_sensors == 12
    settings = frf.FRFSettings(f_min_Hz=20.0, f_max_Hz=150.0, period_s=0.1, patterns=6, periods=2, settle_s=0.3)
    r = measure_frf(p, settings, noise=False)
    scale = np.abs(r.true_accel_per_force).max()
    assert np.max(np.abs(r.accel_per_force - r.true_accel_per_force)) <= 1e-9 * scale
