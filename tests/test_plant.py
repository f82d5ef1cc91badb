"""The plant FMUs exported from Modelica, checked against the paper's equations (python/mvp/model.py)."""
import ctypes
import shutil

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp
from scipy.signal import cont2discrete, dlsim

from mvp import model
from mvp.cosim.openloop import Plant, line_phasors, scalar_names

#: accelerometer channels of the plant interface: the rows of PlatformData's layout (12)
CHANNELS = model.parameter_defaults()["sensorPosition"].shape[0]
PLANT_INTERFACE = {**{n: ("input", "N") for n in scalar_names("legForce")},
                   **{n: ("output", "m/s2") for n in scalar_names("sensorAccel", CHANNELS)},
                   **{n: ("output", None) for n in scalar_names("platformAccel")}}
#: the accelerometer layout, settable on both plants (the sensors as mounted)
LAYOUT_PARAMETERS = ["nSensors"] + [f"{name}[{k},{j}]" for name in ("sensorPosition", "sensorDirection")
                                    for k in range(1, CHANNELS + 1) for j in (1, 2, 3)]


@pytest.mark.parametrize("name", ["SimplifiedPlant", "VirtualPrototype"])
def test_fmu_is_valid_and_has_the_plant_interface(name, request):
    path = request.getfixturevalue("simplified_fmu" if name == "SimplifiedPlant" else "prototype_fmu")
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert md.coSimulation is not None
    variables = {v.name: v for v in md.modelVariables}
    for var, (causality, unit) in PLANT_INTERFACE.items():
        assert variables[var].causality == causality, var
        if unit:
            assert variables[var].unit == unit, var
    for param in model.SCENARIO_PARAMETERS:
        names = scalar_names(param, 3) if param == "payloadInertia" else [param]
        assert all(variables[n].causality == "parameter" for n in names), param
    assert CHANNELS == 12 and f"sensorAccel[{CHANNELS + 1}]" not in variables
    # the layout is a parameter (settable at initialization), not a calculated one
    for name in LAYOUT_PARAMETERS:
        assert variables[name].causality == "parameter" and variables[name].variability != "constant", name
    assert variables["nSensors"].type == "Integer" and variables["nSensors"].start == "6"


@pytest.mark.parametrize("name", ["SimplifiedPlant", "VirtualPrototype"])
def test_fmu_loads_and_steps_in_libcosim(name, request):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
    path = request.getfixturevalue("simplified_fmu" if name == "SimplifiedPlant" else "prototype_fmu")
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    dt = 1e-4
    execution = CosimExecution.from_step_size(step_size=int(dt * 1e9))
    index = execution.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name="plant"))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    execution.real_initial_value(index, vr["legForce[1]"], 1.0)
    assert execution.simulate_until(target_time=int(100 * dt * 1e9))
    accel_libcosim = observer.last_real_values(index, [vr[n] for n in scalar_names("platformAccel")])
    with Plant(path) as plant:
        for _ in range(100):
            accel_fmpy = plant.step([1.0, 0, 0, 0, 0, 0], dt)[:6]
    # Same FMU, same steps, same force held: the same numbers. libcosim's communication points
    # (integer nanoseconds) and fmpy's (a sum of steps) differ in the last bits; the simplified
    # plant's DOPRI5 ends its substeps there and the prototype's exponential step caches its
    # matrices for step sizes within 1e-9 of each other, so both give the same numbers to rounding.
    np.testing.assert_allclose(accel_libcosim, accel_fmpy, rtol=1e-12)


def _zoh_model(p: model.Platform, dt: float):
    """Exact zero-order-hold discretisation of eq. (1) (what a CS step with a held force computes)."""
    sys = model.state_space(p)
    return cont2discrete((sys.A, sys.B, sys.C, sys.D), dt, method="zoh")


def test_cosimulation_step_matches_the_exact_zero_order_hold_model(simplified_fmu):
    # An error control sized for metres would fail quietly at
    # micro-vibration magnitudes (0.1-1 um). The FMU's Co-Simulation steps,
    # force held over each, must reproduce the exact ZOH discretisation of the
    # same equations: 1e-9 of the peak is far below anything the controller sees.
    dt, n = 1e-4, 2000
    p = model.load_platform()
    t = dt * np.arange(n)
    rng = np.random.default_rng(0)
    forces = np.column_stack([np.sin(2 * np.pi * f * t + ph) for f, ph in
                              zip([40, 50, 60, 80, 100, 7], rng.uniform(0, 2 * np.pi, 6))])
    Ad, Bd, Cd, Dd, _ = _zoh_model(p, dt)
    # Output at the end of step k (state x_{k+1}) with force u_k still applied.
    _, _, x = dlsim((Ad, Bd, np.eye(12), np.zeros((12, 6)), dt), forces)
    x_end = x @ Ad.T + forces @ Bd.T
    expected = x_end @ Cd.T + forces @ Dd.T
    with Plant(simplified_fmu) as plant:
        run = plant.run(forces, dt)
    got = np.hstack([run.platform_accel, run.sensor_accel[:, :p.n_sensors]])
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9 * np.abs(expected).max())
    assert not run.sensor_accel[:, p.n_sensors:].any()       # the channels beyond nSensors read 0


class _ModelExchange:
    """The plant FMU in Model Exchange: inputs set exactly at every evaluation."""

    def __init__(self, path, **params):
        self.md = read_model_description(str(path))
        self.vrs = {v.name: v.valueReference for v in self.md.modelVariables}
        self.unzip = extract(str(path))
        self.fmu = FMU2Model(guid=self.md.guid, unzipDirectory=self.unzip,
                             modelIdentifier=self.md.modelExchange.modelIdentifier, instanceName="me")
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for k, v in params.items():
            self.fmu.setReal([self.vrs[k]], [v])
        self.fmu.exitInitializationMode()
        self.fmu.newDiscreteStates()
        self.fmu.enterContinuousTimeMode()
        self.nx = self.md.numberOfContinuousStates
        self.state_names = [self.md.modelVariables[d.variable.derivative.valueReference].name
                            if False else d.variable.derivative.name for d in self.md.derivatives]
        self._x = (ctypes.c_double * self.nx)()
        self._dx = (ctypes.c_double * self.nx)()
        self.force_vr = [self.vrs[n] for n in scalar_names("legForce")]
        self.out_vr = [self.vrs[n] for n in scalar_names("platformAccel") + scalar_names("sensorAccel")]

    def _load(self, t, x, force):
        self.fmu.setTime(t)
        self._x[:] = list(x)
        self.fmu.setContinuousStates(self._x, self.nx)
        self.fmu.setReal(self.force_vr, list(force))

    def derivatives(self, t, x, force):
        self._load(t, x, force)
        self.fmu.getDerivatives(self._dx, self.nx)
        return np.array(self._dx[:])

    def outputs(self, t, x, force):
        self._load(t, x, force)
        return np.array(self.fmu.getReal(self.out_vr))

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.unzip, ignore_errors=True)


def _state_order(me: _ModelExchange) -> list[int]:
    """Index into the Python model's [q, qdot] of each FMU state."""
    names = [f"q[{i}]" for i in range(1, 7)] + [f"qd[{i}]" for i in range(1, 7)]
    return [names.index(n) for n in me.state_names]


@pytest.mark.parametrize("f_hz", [40.0, 50.0, 60.0, 80.0, 100.0])
def test_steady_state_response_is_the_inverse_of_the_frf(simplified_fmu, f_hz):
    # Model Exchange with the force sin(wt) applied exactly (no hold): start
    # each run in the steady state the Python model predicts and integrate
    # two periods. If the FMU's dynamics differed, a transient would appear and
    # the measured phasor would move away from H(w)^-1 (eq. 11).
    p = model.load_platform()
    sys = model.state_space(p)
    w = 2 * np.pi * f_hz
    expected = model.frf_accel_per_force(p, f_hz)          # (6 accel, 6 legs)
    me = _ModelExchange(simplified_fmu)
    order = _state_order(me)
    try:
        for leg in range(6):
            unit = np.eye(6)[leg]
            state_phasor = np.linalg.solve(1j * w * np.eye(12) - sys.A, sys.B @ unit)
            x0 = state_phasor.imag[order]       # x(t) = Im(X e^{jwt}) for u = sin(wt)
            sol = solve_ivp(lambda t, x: me.derivatives(t, x, unit * np.sin(w * t)), (0, 2 / f_hz), x0,
                            method="DOP853", rtol=1e-12, atol=1e-18, dense_output=True)
            t = np.arange(1, 401) * (2 / f_hz) / 400
            accel = np.array([me.outputs(ti, sol.sol(ti), unit * np.sin(w * ti))[:6] for ti in t])
            measured = line_phasors(accel, t, f_hz)
            ratio = measured / expected[:, leg]
            assert np.max(np.abs(np.abs(ratio) - 1)) < 1e-4, (leg, np.abs(ratio))
            assert np.max(np.abs(np.degrees(np.angle(ratio)))) < 0.01, (leg, np.degrees(np.angle(ratio)))
    finally:
        me.close()


def _fmu_jacobian(me: _ModelExchange) -> np.ndarray:
    """State matrix of the FMU at rest by central differences (exact for a linear model)."""
    x0 = np.zeros(me.nx)
    zero = np.zeros(6)
    h = 1e-6
    cols = [(me.derivatives(0.0, x0 + h * e, zero) - me.derivatives(0.0, x0 - h * e, zero)) / (2 * h)
            for e in np.eye(me.nx)]
    return np.array(cols).T


def test_modal_frequencies_of_the_fmu_and_of_the_python_model_agree(simplified_fmu):
    p = model.load_platform()
    me = _ModelExchange(simplified_fmu)
    try:
        A = _fmu_jacobian(me)
    finally:
        me.close()
    eig = np.linalg.eigvals(A)
    # damped modes: |lambda| is the undamped natural frequency of each mode
    fmu_modes = np.sort(np.abs(eig[eig.imag > 0]) / (2 * np.pi))
    np.testing.assert_allclose(fmu_modes, model.modal_frequencies_hz(p), rtol=1e-6)


def test_rumoca_simulation_of_the_source_agrees_with_the_fmu(simplified_fmu):
    # The plain PyPI rumoca simulates the Modelica source itself (the example
    # MVP.Examples.ConstantForce); the FMU's constant-force response must be the
    # same trajectory.
    import rumoca
    from mvp.paths import MODELICA_DIR
    dt, n = 1e-3, 300
    m = rumoca.Session([str(MODELICA_DIR)]).load(str(MODELICA_DIR / "MVP" / "Examples" / "ConstantForce.mo"),
                                                 model="MVP.Examples.ConstantForce")
    r = m.simulate(n * dt, dt=dt, config=rumoca.SimConfig(rtol=1e-10, atol=1e-14))
    rumoca_accel = np.column_stack([r[f"plant.platformAccel[{i}]"] for i in range(1, 7)])
    force = [1.0, -0.5, 0.25, 0.0, 0.75, -1.0]
    with Plant(simplified_fmu) as plant:
        fmu_accel = np.array([plant.step(force, dt)[:6] for _ in range(n)])
    # rumoca's time grid starts at t = 0; the FMU reports the end of each step
    np.testing.assert_allclose(fmu_accel, rumoca_accel[1:n + 1], rtol=0, atol=1e-6 * np.abs(rumoca_accel).max())


@pytest.mark.parametrize("name,value", [
    ("payloadMass", -20.0), ("legStiffness", 0.0), ("massScale", float("nan")),
    ("inertiaScale", -1.0), ("legDamping", -5.0), ("payloadInertia[2]", -0.1),
    ("nSensors", 5), ("nSensors", 13),
])
def test_bad_parameters_fail_initialization_naming_the_parameter(simplified_fmu, name, value):
    from mvp.cosim.instance import FMUError, Instance
    # a non-finite value is refused at once (fmi2SetReal), a finite bad one at exit
    with pytest.raises(FMUError) as err:
        Instance("bad", simplified_fmu, {name: value}, logging_on=True)
    assert name.split("[")[0] in str(err.value), str(err.value)


# ---- the accelerometer channels (issue 14: up to 12, nSensors in use) ---------------------------

def _layout_values(params: dict) -> dict:
    """``params`` with whole layout matrices as the FMU's scalarised elements."""
    out = {k: v for k, v in params.items() if k not in ("sensorPosition", "sensorDirection")}
    for name in ("sensorPosition", "sensorDirection"):
        if name in params:
            out.update({f"{name}[{i + 1},{j + 1}]": float(v) for (i, j), v in np.ndenumerate(params[name])})
    return out


def _custom_layout(n: int, seed: int = 14) -> dict:
    """``n`` channels, every row's position and axis drawn anew (inside a 0.1 m cube about O),
    channel 4's sensitivity 5 % high."""
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(12, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d[3] *= 1.05
    return {"nSensors": n, "sensorPosition": rng.uniform(-0.1, 0.1, (12, 3)), "sensorDirection": d}


def _run(fmu, forces, dt=1e-4, **params):
    """Hold each row of ``forces``; platformAccel (n, 6) and sensorAccel (n, CHANNELS) at the end of
    every step."""
    with Plant(fmu, **_layout_values(params)) as plant:
        accel, sensor = [], []
        for f in forces:
            plant.step(f, dt)
            accel.append(plant.instance.get_reals(scalar_names("platformAccel")))
            sensor.append(plant.instance.get_reals(scalar_names("sensorAccel", CHANNELS)))
    return np.array(accel), np.array(sensor)


def _forces(n, seed=3):
    t = 1e-4 * np.arange(n)
    rng = np.random.default_rng(seed)
    return (np.outer(np.sin(2 * np.pi * 50 * t), rng.normal(size=6))
            + np.outer(np.sin(2 * np.pi * 80 * t), rng.normal(size=6)))


@pytest.mark.parametrize("layout", ["twelve", "custom", "eight"])
def test_simplified_plant_reads_the_sensor_matrix_times_the_acceleration(simplified_fmu, layout):
    # sensorAccel = sensorMatrix * platformAccel on every channel, with the layout the FMU was given
    # (the defaults with nSensors = 12; twelve channels of their own, one 5 % high; eight channels):
    # the same product in float64 on both sides, so rounding (1e-12 of the peak) is the tolerance.
    # The channels beyond nSensors read exactly 0.
    params = {"twelve": {"nSensors": 12}, "custom": _custom_layout(12), "eight": {"nSensors": 8}}[layout]
    p = model.load_platform(**params)
    accel, sensor = _run(simplified_fmu, _forces(200), **params)
    expected = accel @ model.sensor_matrix(p).T
    np.testing.assert_allclose(sensor[:, :p.n_sensors], expected, rtol=0, atol=1e-12 * np.abs(expected).max())
    assert np.all(np.abs(sensor[:, :p.n_sensors]).max(axis=0) > 1e-3 * np.abs(expected).max())   # all in use
    assert not sensor[:, p.n_sensors:].any()
    if layout == "custom":      # channel 4 is the sensor as mounted, 5 % high against its unit axis
        unit = dict(params, sensorDirection=params["sensorDirection"] / np.linalg.norm(
            params["sensorDirection"], axis=1, keepdims=True))
        _, nominal = _run(simplified_fmu, _forces(200), **unit)
        np.testing.assert_allclose(sensor[:, 3], 1.05 * nominal[:, 3], rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("name", ["SimplifiedPlant", "VirtualPrototype"])
def test_a_direction_scaled_by_1_05_reads_5_percent_more(name, request):
    # A direction's length is the channel's sensitivity: channel 9 of twelve (the prototype as built:
    # its drawn errors scale with the channel, and so does everything after). The simplified plant
    # computes the same products (rounding); so does the prototype, whose exponential step is
    # linear in that channel's states (its Jacobian's and Gammas' rows for the channel scale with it).
    path = request.getfixturevalue("simplified_fmu" if name == "SimplifiedPlant" else "prototype_fmu")
    d = model.load_platform().sensorDirection
    forces = _forces(300 if name == "SimplifiedPlant" else 150)
    _, base = _run(path, forces, nSensors=12)
    _, high = _run(path, forces, nSensors=12, **{f"sensorDirection[9,{j + 1}]": 1.05 * d[8, j] for j in range(3)})
    tol = 1e-12
    np.testing.assert_allclose(high[:, 8], 1.05 * base[:, 8], rtol=0, atol=tol * np.abs(base[:, 8]).max())
    np.testing.assert_allclose(np.delete(high, 8, 1), np.delete(base, 8, 1), rtol=0, atol=tol * np.abs(base).max())


@pytest.mark.parametrize("name", ["SimplifiedPlant", "VirtualPrototype"])
def test_channels_beyond_nsensors_and_dead_channels_read_exactly_zero(name, request):
    # nSensors = 8: channels 9-12 read 0 (the prototype as built: no drawn error, resonance or filter
    # lets anything into them); a zero direction (a dead channel, channel 3) reads 0 too, and nothing
    # in the prototype divides by its length.
    path = request.getfixturevalue("simplified_fmu" if name == "SimplifiedPlant" else "prototype_fmu")
    _, sensor = _run(path, _forces(100), nSensors=8, **{f"sensorDirection[3,{j}]": 0.0 for j in (1, 2, 3)})
    assert np.isfinite(sensor).all()
    assert not sensor[:, 8:].any() and not sensor[:, 2].any()
    assert np.all(np.abs(np.delete(sensor[:, :8], 2, 1)).max(axis=0) > 1e-4)


def test_prototype_reads_twelve_moving_accelerometers(prototype_fmu):
    # Every effect off: each channel is the accelerometer moving with the platform,
    # (R d)'(a + alpha x R p + omega x (omega x R p)), computed here from the FMU's own pose and
    # rates; the prototype evaluates it in {P} (one rotation of a, alpha, omega for all channels),
    # so the two agree to rounding (1e-12 of the peak). Twelve channels of their own, channel 4 5 % high.
    params = {**_custom_layout(12), "actuatorDynamics": 0, "legCompliance": 0, "jointBending": 0,
              "sensorEffects": 0, "acquisitionDynamics": 0, "manufacturingScatter": 0}
    pos, d = params["sensorPosition"], params["sensorDirection"]
    names = (scalar_names("platformAccel") + scalar_names("sensorAccel", CHANNELS) + scalar_names("omega", 3)
             + [f"R[{i},{j}]" for i in (1, 2, 3) for j in (1, 2, 3)])
    rows = []
    with Plant(prototype_fmu, **_layout_values(params)) as plant:
        for f in 20 * _forces(200):         # 20x: rotations of 1e-5 rad, rates of 1e-3 rad/s
            plant.step(f, 1e-4)
            rows.append(plant.instance.get_reals(names))
    rows = np.array(rows)
    a, s, w, R = rows[:, :6], rows[:, 6:18], rows[:, 18:21], rows[:, 21:].reshape(-1, 3, 3)
    expected = np.zeros_like(s)
    for k in range(len(rows)):
        for c in range(12):
            p = R[k] @ pos[c]
            expected[k, c] = (R[k] @ d[c]) @ (a[k, :3] + np.cross(a[k, 3:], p) + np.cross(w[k], np.cross(w[k], p)))
    np.testing.assert_allclose(s, expected, rtol=0, atol=1e-12 * np.abs(expected).max())
    # the pose and rate terms are there: without them the readings differ by far more than that
    flat = a @ model.sensor_matrix(model.load_platform(**{k: v for k, v in params.items()
                                                          if k in ("nSensors", "sensorPosition", "sensorDirection")})).T
    assert np.abs(flat - s).max() > 1e3 * 1e-12 * np.abs(expected).max()
