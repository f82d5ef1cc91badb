"""The Controller FMU on its own: standards, interface, defaults, parameter checks, other tools.

The FMU is ``fmus/build/Controller.fmu`` (``make fmus``), exported from
``modelica/MVP/Controller.mo`` by ``python/mvp/fmu/controller_export.py``.
"""
import itertools
import math
import re

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

from mvp import model
from mvp.fmu import controller_export
from mvp.fmu import stamps
from mvp.paths import built_fmu
from test_controller_support import TS, ControllerFMU, controller_parameters

CONTRACT = {  # name: (causality, FMI type); arrays: the first element
    "samplePeriod": ("parameter", "Real"), "nLines": ("parameter", "Integer"),
    "lineFreq[8]": ("parameter", "Real"), "targetAmp[48]": ("parameter", "Real"),
    "targetPhase[48]": ("parameter", "Real"), "gain": ("parameter", "Real"), "lineGain[8]": ("parameter", "Real"),
    "settleTime": ("parameter", "Real"), "windowTime": ("parameter", "Real"), "rampTime": ("parameter", "Real"),
    "initialRampTime": ("parameter", "Real"), "maxIterations": ("parameter", "Integer"),
    "ampTolPct": ("parameter", "Real"), "phaseTolDeg": ("parameter", "Real"), "forceLimit": ("parameter", "Real"),
    "nSensors": ("parameter", "Integer"), "sensorPosition[1,1]": ("parameter", "Real"),
    "sensorDirection[12,3]": ("parameter", "Real"), "sensorEnabled[12]": ("parameter", "Real"),
    "sensorWeight[1]": ("parameter", "Real"), "sensorRange": ("parameter", "Real"),
    "residualLimit": ("parameter", "Real"), "sensorTolPct": ("parameter", "Real"),
    "sensorAction": ("parameter", "Integer"),
    "sensorInUse[12]": ("output", "Real"), "sensorStatus[12]": ("output", "Real"),
    "sensorErrPct[12]": ("output", "Real"), "sensorScore[12]": ("output", "Real"),
    "sensorWarnings": ("output", "Integer"), "suspectChannel": ("output", "Integer"),
    "sensorProblem": ("output", "Integer"),
    "modelUpdate": ("parameter", "Integer"), "secantMinStep": ("parameter", "Real"),
    "ioDelay": ("parameter", "Real"), "acquisitionDelaySamples": ("parameter", "Real"),
    "acquisitionCutoff": ("parameter", "Real"), "acquisitionFilterOrder": ("parameter", "Integer"),
    "secantUpdates[8]": ("output", "Real"),
    "sensorAccel[12]": ("input", "Real"), "enable": ("input", "Real"), "legForce[6]": ("output", "Real"),
    "iteration": ("output", "Integer"), "state": ("output", "Integer"), "acquisitions": ("output", "Integer"),
    "parameterProblem": ("output", "Integer"), "dofAccel[6]": ("output", "Real"),
    "measAmp[48]": ("output", "Real"), "measPhase[48]": ("output", "Real"), "ampErrPct[48]": ("output", "Real"),
    "phaseErrDeg[48]": ("output", "Real"), "maxAmpErrPct": ("output", "Real"), "maxPhaseErrDeg": ("output", "Real"),
}


@pytest.fixture(scope="module")
def controller_fmu():
    path = built_fmu("Controller")
    if not path.exists():
        pytest.fail(f"{path} is missing: run `make fmus` (make test does)")
    return path


def test_interface_is_the_documented_contract(controller_fmu):
    md = read_model_description(str(controller_fmu))
    variables = {v.name: v for v in md.modelVariables}
    for name, (causality, vtype) in CONTRACT.items():
        assert name in variables, name
        assert (variables[name].causality, variables[name].type) == (causality, vtype), name
    for name in model.SCENARIO_PARAMETERS:
        key = f"{name}[1]" if name == "payloadInertia" else name
        assert variables[key].causality == "parameter", name
    assert variables["legForce[1]"].unit == "N" and variables["sensorAccel[1]"].unit == "m/s2"
    assert variables["targetPhase[1]"].unit == "deg" and variables["lineFreq[1]"].unit == "Hz"
    assert md.coSimulation.modelIdentifier == "Controller"
    assert md.defaultExperiment.stepSize == str(TS) or float(md.defaultExperiment.stepSize) == TS


def test_stamp_is_in_step_with_the_sources():
    assert stamps.check("Controller", controller_export.sources()) == []


def test_model_defaults_are_the_plant_defaults(controller_fmu, simplified_fmu):
    """The controller's own model of the plant starts from the plant's values (Tables 1-2 and
    the sensor layout: both extend MVP.PlatformData)."""
    ctrl = model.parameter_defaults(controller_fmu)
    plant = model.parameter_defaults(simplified_fmu)
    shared = [k for k in ctrl if k in plant]
    assert len(shared) >= 22 and {"nSensors", "sensorPosition", "sensorDirection", "legDamping",
                                  "massScale"} <= set(shared)
    for name in shared:
        np.testing.assert_array_equal(ctrl[name], plant[name], err_msg=name)


def _dof_accel_for(controller_fmu, sensor, **params):
    with ControllerFMU(controller_fmu, **controller_parameters(**params)) as ctrl:
        assert ctrl.initialize() == 0, ctrl.messages
        ctrl.step(sensor)
        return ctrl.reals("dofAccel", 6)


def _layout(platform, n):
    """S (n x 6) of the platform's first n channels, without the nSensors mask."""
    pos, axis = np.asarray(platform.values["sensorPosition"]), np.asarray(platform.values["sensorDirection"])
    return np.hstack([axis[:n], np.cross(pos[:n], axis[:n])])


def test_dof_accel_is_the_least_squares_fit_of_the_channels_in_use(controller_fmu, platform):
    """Six channels (the default): S^-1 y. Twelve (the recommended ring): (S'S)^-1 S'y, which for
    consistent signals is the acceleration itself; a disabled channel's signal is ignored; a
    custom layout (positions and directions as parameters) and weights are used as given."""
    accel = np.array([0.01, -0.02, 0.03, 0.4, -0.5, 0.6])
    S6, S12 = _layout(platform, 6), _layout(platform, 12)
    # float32: S (cond ~14) and its inverse in single precision, ~1e-6 of the largest component
    np.testing.assert_allclose(_dof_accel_for(controller_fmu, list(S6 @ accel) + [7.0] * 6), accel, rtol=0, atol=2e-6)
    y = S12 @ accel
    np.testing.assert_allclose(_dof_accel_for(controller_fmu, y, nSensors=12), accel, rtol=0, atol=2e-6)
    wrong = y.copy()
    wrong[6] += 1.0
    np.testing.assert_allclose(_dof_accel_for(controller_fmu, wrong, nSensors=12, sensorEnabled=[1.0] * 6 + [0.0]
                                              + [1.0] * 5), accel, rtol=0, atol=2e-6)
    # weights: with channel 7 weighted 1e-6 its error barely moves the fit
    weighted = _dof_accel_for(controller_fmu, wrong, nSensors=12, sensorWeight=[1.0] * 6 + [1e-6] + [1.0] * 5)
    np.testing.assert_allclose(weighted, accel, rtol=0, atol=2e-5)
    # a layout given as parameters: four triaxial sensors on a 0.11 m circle
    az = np.radians([45.0, 135.0, 225.0, 315.0])
    pos = np.repeat(np.stack([0.11 * np.cos(az), 0.11 * np.sin(az), np.full(4, 0.03)], axis=1), 3, axis=0)
    axis = np.tile(np.eye(3), (4, 1))
    S_tri = np.hstack([axis, np.cross(pos, axis)])
    given = {f"sensorPosition[{k + 1},{j + 1}]": pos[k, j] for k in range(12) for j in range(3)}
    given.update({f"sensorDirection[{k + 1},{j + 1}]": axis[k, j] for k in range(12) for j in range(3)})
    np.testing.assert_allclose(_dof_accel_for(controller_fmu, S_tri @ accel, nSensors=12, **given), accel,
                               rtol=0, atol=2e-6)


BAD_PARAMETERS = [
    # (overrides, the parameter the log message must name)
    (dict(windowTime=0.105), "windowTime"),          # 5.25 periods of 50 Hz
    (dict(windowTime=0.20005), "windowTime"),        # not whole samples
    (dict(lineFreq=[0.0, 80.0]), "lineFreq"),        # a line at 0 Hz
    (dict(lineFreq=[50.0, 6000.0]), "lineFreq"),     # above Nyquist (5 kHz)
    (dict(lineFreq=[50.0, 50.0]), "lineFreq"),       # two lines at one frequency
    (dict(targetAmp=[0.01, 0.02, math.nan] + [0.04] * 9), "targetAmp"),
    (dict(targetPhase=[10.0, math.inf] + [0.0] * 10), "targetPhase"),
    # channel 1 dead: five channels do not determine six DOF; all six at O: no rotation seen
    (dict(**{"sensorDirection[1,2]": 0.0}), "sensorPosition, sensorDirection"),
    (dict(**{f"sensorPosition[{k},{j}]": 0.0 for k in range(1, 7) for j in (1, 2, 3)}),
     "sensorPosition, sensorDirection"),
    (dict(nSensors=5), "nSensors"),
    (dict(nSensors=13), "nSensors"),
    (dict(nSensors=12, sensorEnabled=[0.0] * 7 + [1.0] * 5), "sensorEnabled"),   # five left
    (dict(sensorEnabled=[0.5] + [1.0] * 11), "sensorEnabled"),
    (dict(sensorWeight=[0.0] + [1.0] * 11), "sensorWeight"),
    (dict(sensorRange=0.0), "sensorRange"),
    (dict(residualLimit=-1.0), "residualLimit"),
    (dict(sensorTolPct=math.nan), "sensorTolPct"),
    (dict(sensorAction=2), "sensorAction"),
    (dict(acquisitionCutoff=80.0, acquisitionFilterOrder=2), "acquisitionDelaySamples, acquisitionCutoff, acquisitionFilterOrder"),   # a filter below a line (80 Hz)
    (dict(acquisitionDelaySamples=-1.0), "acquisitionDelaySamples, acquisitionCutoff, acquisitionFilterOrder"),
    (dict(acquisitionCutoff=4000.0, acquisitionFilterOrder=9), "acquisitionDelaySamples, acquisitionCutoff, acquisitionFilterOrder"),
    (dict(nLines=9), "nLines"),
    (dict(gain=0.0), "gain"),
    (dict(forceLimit=0.05), "forceLimit"),           # below the peak force of F_0 = H A
    (dict(massScale=-1.0), "massScale"),
    (dict(modelUpdate=2), "modelUpdate"),
    (dict(secantMinStep=-0.01), "secantMinStep"),
    (dict(secantMinStep=math.nan), "secantMinStep"),
    (dict(ioDelay=-1e-4), "ioDelay"),                # a negative delay
    (dict(ioDelay=1.0, settleTime=1.0), "ioDelay"),  # as long as the settling: the window would see the old level
    (dict(ioDelay=math.nan), "ioDelay"),
    (dict(settleTime=0.0), "settleTime"),            # no settling: settleTime's own problem, not ioDelay's
    (dict(settleTime=-0.1), "settleTime"),
    (dict(settleTime=0.0, ioDelay=0.0), "settleTime"),
    (dict(settleTime=math.nan), "settleTime"),
]


@pytest.mark.parametrize("overrides, name", BAD_PARAMETERS, ids=[f"{n}-{i}" for i, (_, n) in enumerate(BAD_PARAMETERS)])
def test_bad_parameter_fails_initialization_naming_it(controller_fmu, overrides, name):
    params = controller_parameters(**overrides)
    ctrl = ControllerFMU(controller_fmu, **params)
    try:
        with pytest.raises(Exception):
            status = ctrl.initialize()
            assert status == 0  # fmpy raises on fmi2Error; a plain status would land here
        errors = [m for s, c, m in ctrl.messages if c == "logStatusError"]
        assert errors, ctrl.messages
        assert errors[0].startswith(f"invalid parameter {name}:"), errors
    finally:
        ctrl.close()


def test_parameter_problem_codes_are_one_table():
    # Codes and messages live once, in the problem* constants of ControlFunctions.mo (the FMU's
    # runtime gets their texts from there); where Controller.mo's header quotes a code, it is that one.
    import re
    from mvp.paths import MODELICA_DIR
    source = (MODELICA_DIR / "MVP" / "ControlFunctions.mo").read_text()
    table = {name: int(code) for name, code in re.findall(r"constant Integer (problem\w+) = (\d+) ", source)}
    texts = controller_export.problem_texts()
    assert len(texts) == len(table) and sorted(table.values()) == list(range(1, len(table) + 1))
    assert texts[table["problemSettleTime"] - 1].startswith("settleTime: must be > 0 s")
    assert texts[table["problemIoDelay"] - 1].startswith("ioDelay:")
    header = (MODELICA_DIR / "MVP" / "Controller.mo").read_text()
    quoted = re.findall(r"\((problem\w+), (\d+)", header)
    assert ("problemSettleTime", str(table["problemSettleTime"])) in quoted, quoted
    for name, code in quoted:
        assert table[name] == int(code), (name, code)


def _window_with(fmu, sample: float):
    """A controller on no plant (zero sensors) whose first window holds one ``sample`` on every
    accelerometer; returns (state, acquisitions, maxAmpErrPct, maxPhaseErrDeg, ampErrPct[1..12], log)."""
    params = controller_parameters(initialRampTime=0.2, settleTime=0.1, windowTime=0.1)
    ramp, settle, window = 2000, 1000, 1000
    with ControllerFMU(fmu, **params) as ctrl:
        assert ctrl.initialize() == 0
        for k in range(1, ramp + settle + window + 3):
            bad = k == ramp + settle + window // 2            # in the middle of the acquisition window
            ctrl.step(np.full(6, sample) if bad else np.zeros(6))
            if bad:
                assert ctrl.status()[1] == 3                  # acquiring
        _, state, acquisitions = ctrl.status()
        return (state, acquisitions, ctrl.real("maxAmpErrPct"), ctrl.real("maxPhaseErrDeg"),
                ctrl.reals("ampErrPct", 12), ctrl.messages)


@pytest.mark.parametrize("sample", [math.nan, math.inf, -math.inf])
def test_a_non_finite_sample_gives_nan_maxima_and_stops(controller_fmu, sample):
    # GALEC's max() drops a NaN; the maxima must say the window was not measurable
    state, acquisitions, max_amp, max_phase, amp_err, log = _window_with(controller_fmu, sample)
    assert acquisitions == 1
    assert state == 7                                        # stoppedOther: ramped down to zero
    assert math.isnan(max_amp) and math.isnan(max_phase), (max_amp, max_phase)
    assert not np.all(np.isfinite(amp_err))
    assert any(c == "logStatusWarning" and "state 7" in m and re.search(r"nan pct and -?nan deg", m) for _, c, m in log), log


def test_a_finite_window_gives_the_largest_error(controller_fmu):
    # the same window without the bad sample: zero response, so every amplitude error is -100 %
    state, acquisitions, max_amp, max_phase, amp_err, _ = _window_with(controller_fmu, 0.0)
    assert acquisitions == 1 and state == 1                  # evaluated, ramping to the next level
    np.testing.assert_allclose(amp_err, -100.0, rtol=1e-6)
    assert max_amp == pytest.approx(100.0, rel=1e-6)
    assert math.isfinite(max_phase)


def test_good_parameters_initialize_and_report_no_problem(controller_fmu):
    with ControllerFMU(controller_fmu, **controller_parameters()) as ctrl:
        assert ctrl.initialize() == 0
        assert ctrl.status() == (0, 0, 0)
        np.testing.assert_array_equal(ctrl.force(), np.zeros(6))


def test_steps_must_be_whole_samples(controller_fmu):
    with ControllerFMU(controller_fmu, **controller_parameters()) as ctrl:
        ctrl.initialize()
        f = ctrl._fmu
        assert f.fmi2DoStep(f.component, 0.0, 3 * TS, 1) == 0           # three samples at once
        with pytest.raises(Exception):
            f.fmi2DoStep(f.component, 3 * TS, 1.5 * TS, 1)
        assert any("whole multiple of the sample period" in m for _, _, m in ctrl.messages)


def test_runs_in_fmpy_simulate_fmu(controller_fmu):
    """fmpy's own master, no plant (sensorAccel stays 0): the drive ramps in from zero and the
    state machine goes configured -> ramping -> settling -> acquiring -> ramping (the next level)."""
    result = simulate_fmu(str(controller_fmu), stop_time=0.45, step_size=TS, output_interval=TS,
                          start_values={"initialRampTime": 0.2, "settleTime": 0.1, "windowTime": 0.1,
                                        "ampTolPct": 0.0, "phaseTolDeg": 0.0},
                          output=["legForce[1]", "state", "acquisitions"])
    force, state = result["legForce[1]"], result["state"]
    assert [int(k) for k, _ in itertools.groupby(state)] == [0, 1, 2, 3, 1], "states in order"
    peak = np.max(np.abs(force))
    # raised-cosine onset over 2000 samples: 1 % into the ramp the drive is at 2.5e-4 of its level
    assert force[0] == 0 and np.max(np.abs(force[:21])) < 1e-3 * peak
    assert result["acquisitions"][-1] == 1


def test_runs_in_libcosim_closed_loop_like_fmpy(controller_fmu, simplified_fmu):
    """libcosim (another FMI master) closes the controller around the plant FMU: the first
    measurement equals the one of the same Jacobi coupling run through fmpy."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    from mvp.cosim.openloop import Plant
    params = controller_parameters(initialRampTime=0.2, settleTime=0.1, windowTime=0.1)
    ticks = 1 + 2000 + 1000 + 1000 + 3      # through the first evaluation
    cmd = read_model_description(str(controller_fmu))
    pmd = read_model_description(str(simplified_fmu))
    cvr = {v.name: v.valueReference for v in cmd.modelVariables}
    pvr = {v.name: v.valueReference for v in pmd.modelVariables}
    ex = CosimExecution.from_step_size(step_size=round(TS * 1e9))
    c = ex.add_local_slave(CosimLocalSlave(fmu_path=str(controller_fmu), instance_name="controller"))
    p = ex.add_local_slave(CosimLocalSlave(fmu_path=str(simplified_fmu), instance_name="plant"))
    for name, value in params.items():
        values = value if isinstance(value, list) else [value]
        names = [f"{name}[{i + 1}]" for i in range(len(values))] if isinstance(value, list) else [name]
        for n, v in zip(names, values):
            if n in ("nLines", "maxIterations"):
                ex.integer_initial_value(c, cvr[n], int(v))
            else:
                ex.real_initial_value(c, cvr[n], float(v))
    for i in range(1, 7):
        ex.connect_real_variables(c, cvr[f"legForce[{i}]"], p, pvr[f"legForce[{i}]"])
        ex.connect_real_variables(p, pvr[f"sensorAccel[{i}]"], c, cvr[f"sensorAccel[{i}]"])
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    assert ex.step(ticks - 1)
    acq = observer.last_integer_values(c, [cvr["acquisitions"]])[0]
    amp_libcosim = np.array(observer.last_real_values(c, [cvr[f"measAmp[{k}]"] for k in range(1, 13)]))
    ex.stop()
    assert acq == 1
    # The same Jacobi coupling through fmpy: both read the other's output of the previous step.
    with ControllerFMU(controller_fmu, **params) as ctrl, Plant(simplified_fmu) as plant:
        ctrl.initialize()
        force, sensor = ctrl.force(), np.zeros(6)
        for _ in range(ticks - 1):
            out = plant.step(force, TS)
            force = ctrl.step(sensor)
            sensor = out[6:]
        assert ctrl.status()[2] == 1
        amp_fmpy = ctrl.reals("measAmp", 12)
    np.testing.assert_allclose(amp_libcosim, amp_fmpy, rtol=1e-9, atol=0)
