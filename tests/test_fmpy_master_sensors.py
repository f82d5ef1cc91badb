"""The masters' sensor path: sensorAccel[1..MAX_SENSORS] connected and logged, nSensors in use.

The log's columns are platformAccel (6), sensorAccel and controllerInput (MAX_SENSORS each), then
legForce; the noise and ADC act on the plant's channels in use (its nSensors, from the scenario or
the FMU's default) and leave the rest exactly 0. The compiled core and the Python reference loop
(tests/oracles/python_loop.py) stay the same computation, bit for bit, with twelve channels as with six.
"""
from __future__ import annotations

import numpy as np
import pytest

from mvp.contract import MAX_SENSORS
from mvp.cosim import campaign, core
from mvp.cosim.campaign import LOG_COLUMNS, LOG_WIDTH
from mvp.cosim.fmpy_master import run_closed_loop

from test_adapter_campaign import with_sensors
from test_core import assert_identical, both
from test_master import quick


def test_the_log_has_every_channel():
    assert MAX_SENSORS == 12
    assert LOG_COLUMNS == {"platformAccel": slice(0, 6), "sensorAccel": slice(6, 18),
                           "controllerInput": slice(18, 30), "legForce": slice(30, 36),
                           "sweepClock": slice(36, 40)}          # a sweep's log only (Plan.log_width)
    assert LOG_WIDTH == 36


def test_the_plan_knows_the_accelerometers_in_use(simplified_fmu, controller_fmu):
    s = quick(noise=True, iterations=0)
    assert campaign.plan(s).n_sensors == 6                       # the plant FMU's default
    p = campaign.plan(with_sensors(s, 9))
    assert p.n_sensors == 9 and p.plant_values["nSensors"] == 9
    noise = p.noise()
    assert (noise.channels, noise.width) == (9, MAX_SENSORS)
    assert campaign.plan(s.with_overrides(noise=False)).noise() is None


@pytest.mark.parametrize("n_sensors, coupling", [(12, "gauss-seidel"), (9, "jacobi")])
def test_more_accelerometers_through_the_core_are_the_reference_loops_bit_for_bit(n_sensors, coupling):
    """With noise and ADC on n_sensors channels: the core and the reference loop log the same bits; the
    channels in use carry signal and noise, the others are exactly 0 in what the plant gave and in
    what the controller read."""
    s = with_sensors(quick(noise=True, iterations=1, coupling=coupling), n_sensors)
    py, c = both(s)
    assert py.outcome.status == "max-iterations" and len(py.records) == 2
    assert_identical(py, c)
    for series in (c.series.sensor_accel, c.series.controller_input):
        assert series.shape == (len(c.series), MAX_SENSORS)
        assert np.all(np.abs(series[:, :n_sensors]).max(axis=0) > 0)
        assert not np.any(series[:, n_sensors:]) and not np.any(np.signbit(series[:, n_sensors:]))
    noise = c.series.controller_input[:, :n_sensors] - c.series.sensor_accel[:, :n_sensors]
    assert np.all(np.std(noise[1:], axis=0) > 0)


def test_six_accelerometers_leave_the_new_columns_at_zero(simplified_fmu, controller_fmu):
    r = run_closed_loop(quick(noise=True, iterations=0))
    assert r.outcome.status == "max-iterations"
    assert np.abs(r.series.sensor_accel[:, :6]).max() > 0
    assert not np.any(r.series.sensor_accel[:, 6:]) and not np.any(r.series.controller_input[:, 6:])


def test_the_benchmarks_loop_alone_runs_with_twelve_channels():
    s = with_sensors(quick(noise=True, iterations=0), 12)
    assert core.loop_alone_s(5000, campaign.plan(s).noise()) > 0
    assert core.loop_alone_s(5000, None, jacobi=True) > 0
