"""The compiled stepping core (fmus/core, python/mvp/cosim/core.py), the product's one loop,
against the Python reference loop (tests/oracles/python_loop.py, a test oracle).

The core makes the reference loop's FMI calls in the same order with the same arguments and
applies the same float operations to the same noise, so every run must be the reference's
bit for bit: the logged series, the controller's events, every iteration record, the outcome
and the run's metadata. Campaigns are the short ones of test_master.quick(). No timing is
asserted; the paced run checks only that its timing log adds up.
"""
from __future__ import annotations

import ctypes
import dataclasses
import os
import signal
import threading

import numpy as np
import pytest

from mvp.cosim import campaign, core, fmpy_master
from mvp.cosim.campaign import resolve_plant
from mvp.cosim.fmpy_master import run_closed_loop
from mvp.cosim.instance import Instance
from mvp.noise import AccelerometerNoise
from mvp.scenario import NoiseSpec

from oracles import python_loop
from test_master import quick

SERIES = ("time_s", "platform_accel", "sensor_accel", "controller_input", "leg_force_N")


@pytest.fixture(scope="module", autouse=True)
def built_core(simplified_fmu, controller_fmu):
    if not core.available():
        pytest.fail(f"{core.LIBRARY} is missing or stale: run `make fmus` (make test does)")


def both(s, plant=None, **kw):
    """The campaign through the Python reference loop and through the product's (the core)."""
    steppers = []

    def reference(*args):
        steppers.append("reference")
        return python_loop.python_steps(*args)

    py = run_closed_loop(s, plant, stepper=reference, **kw)
    c = run_closed_loop(s, plant, **kw)
    assert steppers == ["reference"]          # the reference stepped the first run, and only that one
    return py, c


def assert_identical(a, b, run: bool = True):
    assert (a.outcome.status, a.outcome.message, a.outcome.steps) == (b.outcome.status, b.outcome.message,
                                                                      b.outcome.steps)
    assert a.outcome.simulated_time_s == b.outcome.simulated_time_s
    for name in SERIES:
        x, y = getattr(a.series, name), getattr(b.series, name)
        assert x.shape == y.shape and x.tobytes() == y.tobytes(), name
    assert a.series.events == b.series.events
    assert len(a.records) == len(b.records)
    for r, s in zip(a.records, b.records):
        for f in dataclasses.fields(r):
            x, y = getattr(r, f.name), getattr(s, f.name)
            assert np.asarray(x).tobytes() == np.asarray(y).tobytes(), f.name
    if run:
        assert a.run == b.run


def with_noise(s, **spec):
    return dataclasses.replace(s, noise=dataclasses.replace(s.noise, **spec))


# ---- bit identity -----------------------------------------------------------------------------

@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_trial2_with_noise_and_adc_is_the_reference_loops_bit_for_bit(coupling):
    s = quick(noise=True, coupling=coupling)
    assert s.noise.adc_bits == 24 and s.noise.density > 0
    py, c = both(s)
    assert py.outcome.status == "max-iterations" and len(py.records) == 3
    assert_identical(py, c)
    # the noise really was applied, and the controller read it
    assert not np.array_equal(c.series.controller_input, c.series.sensor_accel)


#: the virtual prototype's effects switched off (its finite motion alone): a quarter of the cost per step
PROTOTYPE_EFFECTS_OFF = dict(actuatorDynamics=0, legCompliance=0, jointBending=0, sensorEffects=0,
                             acquisitionDynamics=0, manufacturingScatter=0)


@pytest.mark.parametrize("coupling, effects", [("gauss-seidel", "as built"), ("jacobi", "off")])
def test_sim_table4_is_the_reference_loops_bit_for_bit(prototype_fmu, coupling, effects):
    # the suite's time budget: F0's acquisition only with the prototype as built (about 34 us per
    # step, 2.5x the simplified plant: make bench), one iteration with its effects off
    s = quick("sim-table4", iterations=0 if effects == "as built" else 1, coupling=coupling)
    if effects == "off":
        s = dataclasses.replace(s, plant=dataclasses.replace(
            s.plant, parameters={**s.plant.parameters, **PROTOTYPE_EFFECTS_OFF}))
    assert not s.noise.enabled
    py, c = both(s)
    assert py.outcome.status in ("max-iterations", "converged")
    assert_identical(py, c)


def test_noise_without_an_adc():
    s = with_noise(quick(noise=True, iterations=1), adc_bits=0, adc_full_scale=0.0)
    py, c = both(s)
    assert_identical(py, c)
    codes = c.series.controller_input / 1.2e-5
    assert not np.allclose(codes, np.rint(codes))          # not quantised


def test_an_adc_that_clips_counts_the_same_samples():
    # 12 bits over +-0.03 m/s2: the sensors' line amplitudes (up to about 0.06 m/s2) clip often,
    # and the codes round half to even at a coarse step
    s = with_noise(quick(noise=True, iterations=1), adc_bits=12, adc_full_scale=0.03)
    py, c = both(s)
    assert_identical(py, c)
    assert c.run["adc_clipped_samples"] > 1000
    lsb = 2 * 0.03 / 2 ** 12
    assert np.max(c.series.controller_input) == (2 ** 11 - 1) * lsb
    assert np.min(c.series.controller_input) == -(2 ** 11) * lsb


def test_round_half_to_even_and_the_sign_of_zero_as_python():
    """The ADC of the core on values made to sit on half steps and just below zero: the same codes
    as Python's round() (half to even) and +0.0, never -0.0."""
    spec = NoiseSpec(seed=0, density=0.0, adc_bits=8, adc_full_scale=1.0)   # no noise: exact inputs
    noise = AccelerometerNoise(spec, 1e-4)
    lsb = noise.lsb
    clean = np.array([0.5, 1.5, 2.5, -0.5, -1.5, -0.3, 127.5, -128.5, 200.0, -200.0, 3.4999, -2.5]) * lsb
    clean = np.resize(clean, 6 * 4)
    expected = []
    ref = AccelerometerNoise(spec, 1e-4)
    for i in range(0, len(clean), 6):
        out = [0.0] * 6
        ref.apply_at(clean.tolist(), i, out, 0)
        expected += out
    got = _core_adc(noise, clean)
    assert np.array(expected).tobytes() == got.tobytes()
    assert not np.any(np.signbit(got) & (got == 0.0))
    assert noise.clipped == ref.clipped > 0


def _core_adc(noise, clean: np.ndarray) -> np.ndarray:
    """Run only the core's noise and ADC over ``clean`` (6 channels a sample): a loop of fake FMUs
    whose plant "outputs" the next clean sample (Python callbacks behind the FMI pointers)."""
    SET = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t,
                           ctypes.POINTER(ctypes.c_double))
    STEP = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)
    INT = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t,
                           ctypes.POINTER(ctypes.c_int))
    n = len(clean) // 6
    seen, step_no = [], [0]

    def plant_get(c, vr, k, out):
        for i in range(6):
            out[i] = clean[6 * step_no[0] + i]
        return 0

    def plant_step(c, t, h, flag):
        return 0

    def ctrl_set(c, vr, k, values):
        seen.append([values[i] for i in range(6)])
        step_no[0] += 1
        return 0

    def ok_set(c, vr, k, values):
        return 0

    def ok_get(c, vr, k, out):
        return 0

    def ok_int(c, vr, k, out):
        for i in range(k):
            out[i] = 0
        return 0

    cbs = [SET(ok_set), SET(plant_get), STEP(plant_step), SET(ctrl_set), SET(ok_get), INT(ok_int)]

    class Fake:
        def __init__(self, set_real, get_real, do_step):
            self.c = ctypes.c_void_p(1)
            self.set_real, self.get_real, self.do_step, self.get_integer = set_real, get_real, do_step, cbs[5]

    plant = Fake(cbs[0], cbs[1], cbs[2])
    ctrl = Fake(cbs[3], cbs[4], cbs[2])
    bus = (ctypes.c_double * 24)()
    status, status_vr = (ctypes.c_int * 3)(), (ctypes.c_uint * 3)(0, 1, 2)
    vr6 = (ctypes.c_uint * 6)(*range(6))
    sc = core.SteppingCore(bus, 24, (plant, vr6, 18, vr6, 6), (ctrl, vr6, 12, vr6, 18), jacobi=False, h=1e-4,
                           status=status, status_vr=status_vr, noise=noise, sensor_col=6, input_col=12)
    rows = np.zeros((n, 24))
    assert sc.run(0, n, rows.ctypes.data, [0, 0, 0]) == n and sc.stop == core.STOP_BLOCK_END
    sc.close()
    return np.array(seen).ravel()


@pytest.mark.parametrize("chunk_rows", [1000, 777])
def test_across_log_chunk_boundaries(monkeypatch, chunk_rows):
    s = quick(noise=True, iterations=1)
    whole = run_closed_loop(s)
    monkeypatch.setattr(campaign.Log, "CHUNK_ROWS", chunk_rows)
    py, c = both(s)
    assert c.outcome.steps > 5 * chunk_rows
    assert_identical(py, c)
    assert_identical(whole, c)


def test_an_fmu_error_in_the_core_is_the_reference_loops_error(monkeypatch):
    """A plant whose fmi2DoStep fails (status Error, with a log message) in the middle of the
    campaign: the same outcome, message (the FMU's own reason) and finished iterations."""
    fail_at = 0.85                 # after the first acquisition (0.7 s)
    STEP = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)

    class FailingPlant(Instance):
        def __init__(self, name, *args, **kw):
            super().__init__(name, *args, **kw)
            if name == "plant":
                real = self.do_step

                def do_step(c, t, h, flag):
                    if t >= fail_at:
                        self.log.add(3, b"logStatusError", b"injected: the actuator amplifier tripped")
                        return 3
                    return real(ctypes.c_void_p(c), ctypes.c_double(t), ctypes.c_double(h), ctypes.c_int(flag))
                self._failing = STEP(do_step)
                self.do_step = self._failing

    monkeypatch.setattr(fmpy_master, "Instance", FailingPlant)
    py, c = both(quick(noise=True, iterations=2))
    assert py.outcome.status == "error"
    assert "plant: fmi2DoStep returned Error at t = 0.850000 s" in py.outcome.message
    assert "the actuator amplifier tripped" in py.outcome.message
    assert [r.iteration for r in py.records] == [0]
    assert_identical(py, c)


def test_an_interruption_between_blocks_ends_the_run_as_interrupted():
    s = quick(iterations=2)

    def on_record(rec):
        raise KeyboardInterrupt

    py, c = both(s, on_record=on_record)
    assert c.outcome.status == "interrupted"
    assert_identical(py, c)


def test_ctrl_c_in_a_long_block_stops_the_run_within_a_block():
    """SIGINT while the core steps (a 25 s campaign): the core returns to Python at least every
    BLOCK_STEPS steps, so the run ends "interrupted" long before its end."""
    s = quick(iterations=20, stop_time_s=25.0)
    timers = []

    def on_start():                  # stepping begins: Ctrl-C 0.3 s later
        timers.append(threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT)))
        timers[0].start()

    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        r = run_closed_loop(s, on_start=on_start)
    finally:
        for t in timers:
            t.cancel()
        signal.signal(signal.SIGINT, previous)
    assert r.outcome.status == "interrupted", r.outcome.message
    assert 0 < r.outcome.steps < s.simulation.stop_time_s / s.simulation.step_s
    assert len(r.series) == r.outcome.steps


def test_the_rig_in_lockstep_through_the_core(adapter_fmu):
    """The core drives the hardware adapter like any plant: through the rig emulator in lockstep
    the run is the reference loop's and the plant FMU's, bit for bit."""
    s = quick(iterations=1)
    direct = run_closed_loop(s)
    py, c = both(s.with_overrides(plant="rig"), resolve_plant("rig"))
    assert c.outcome.status == "max-iterations", c.outcome.message
    assert_identical(py, c, run=False)       # the link counters may differ by a retransmission
    assert set(py.run) == set(c.run)
    for name in SERIES:
        assert getattr(c.series, name).tobytes() == getattr(direct.series, name).tobytes(), name
    assert c.run["link_counters"]["framesSent"] >= c.outcome.steps
    assert c.run["rig"]["rig"]["samples_stepped"] >= c.outcome.steps
    assert "timing" not in c.run                          # lockstep: nothing to pace against


# ---- real time ----------------------------------------------------------------------------

@pytest.mark.serial
def test_a_paced_run_logs_its_timing():
    """A fraction of a second at 1x: the timing log is there and adds up (no timing asserted)."""
    s = quick(noise=True, iterations=1, stop_time_s=0.3)
    r = run_closed_loop(s, realtime=1.0)
    t = r.run["timing"]
    steps = r.outcome.steps
    assert steps == 3000 and t["steps"] == steps
    assert t["mode"] == "paced" and t["realtime_factor"] == 1.0 and t["period_s"] == pytest.approx(1e-4)
    counts = t["lateness_histogram"]["counts"]
    assert len(counts) == len(t["lateness_histogram"]["edges_s"]) + 1 == 16
    assert sum(counts) == steps
    assert 0 <= t["late_steps"] <= steps and 0 <= t["missed_deadlines"] <= steps
    assert t["sleeps"] <= steps and t["worst_lateness_s"] >= 0
    assert 0 <= t["worst_lateness_at_s"] < 0.3 and t["longest_step_s"] > 0
    # paced, it cannot have run faster than the clock (the last step is released at 0.2999 s)
    assert r.outcome.wall_time_s - r.outcome.setup_time_s >= 0.2999
    assert "never dropped" in t["definitions"]["policy"]
    # pacing changes when the steps run, never what they compute
    fast = run_closed_loop(s)
    for name in SERIES:
        assert getattr(fast.series, name).tobytes() == getattr(r.series, name).tobytes(), name
    assert "timing" not in fast.run


@pytest.mark.serial
def test_a_paced_campaign_handles_its_status_changes_aside_with_the_same_bits():
    """Paced, the records are built in a thread while the core steps on: still the reference loop's
    campaign bit for bit, and a callback that raises still ends the run at its own step."""
    s = quick(noise=True, iterations=1)
    py = python_loop.run_closed_loop(s)
    paced = run_closed_loop(s, realtime=8.0)
    assert paced.run.pop("timing")["steps"] == paced.outcome.steps
    assert_identical(py, paced)

    def on_record(rec):
        raise KeyboardInterrupt

    py = python_loop.run_closed_loop(s, on_record=on_record)
    paced = run_closed_loop(s, realtime=8.0, on_record=on_record)
    assert paced.outcome.status == "interrupted"
    paced.run.pop("timing")
    assert_identical(py, paced)


def test_without_the_core_a_run_refuses_to_start_and_says_how_to_build_it(monkeypatch, tmp_path):
    """No silent slow fallback: a missing (or stale) core library stops the run before any FMU is
    loaded, with the reason and `make fmus`."""
    monkeypatch.setattr(core, "LIBRARY", tmp_path / "libmvpcore.so")
    started = []
    with pytest.raises(core.CoreUnavailable, match=r"libmvpcore.so does not exist \(`make fmus` builds it\)"):
        run_closed_loop(quick(), on_start=lambda: started.append(1))
    assert not started
    assert isinstance(core.CoreUnavailable("x"), RuntimeError)     # the CLI's one-line error, exit 1


def test_the_reference_loop_neither_paces_nor_profiles():
    for kw in ({"realtime": 1.0}, {"profile": True}):
        with pytest.raises(ValueError, match="stepping core does"):
            python_loop.run_closed_loop(quick(), **kw)
