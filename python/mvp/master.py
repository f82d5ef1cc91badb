"""The co-simulation master: drives the plant FMU and the controller FMU through fmpy.

System. The two FMUs are wired by name from a connection list
(:data:`CLOSED_LOOP`): the controller's ``legForce[1..6]`` to the plant's
``legForce[1..6]``, and the plant's ``sensorAccel[1..6]`` to the controller's
``sensorAccel[1..6]`` through the accelerometer noise and ADC model
(:mod:`mvp.noise`). Any FMU with the plant's interface can be the plant
(:func:`resolve_plant`: the simplified model, the virtual prototype, the
hardware adapter, or a path).

Coupling. Fixed communication step ``h`` = the controller's sample period, one
controller tick per doStep. The default scheme is **Gauss-Seidel, plant
first**: the plant steps from t_k to t_k+1 holding F(t_k); its accelerometer
outputs at t_k+1 go (through the noise model) to the controller, whose doStep
from t_k runs its tick at t_k+1: it reads those samples and writes F(t_k+1),
which the plant holds over the next step. This is a rig's sample-compute-output
cycle with zero computation time: the force held over [t_n, t_n+1) is computed
from the acceleration sampled at t_n, the controller's phase clock (tick n at
t_n = n h, the configuration tick at t_0) is the plant's time, and nothing is
extrapolated. With ``coupling = "jacobi"`` both FMUs step from the outputs at
t_k, so the tick at t_k+1 reads the sample of t_k: **Jacobi adds one sample of
delay** (a phase lag of 360 f h degrees, 3.6 deg at 100 Hz for h = 100 us) that
the iteration then has to remove.

Logging. Row k of the log is time t_k: the plant's outputs at t_k, the
controller's input at t_k (after noise), and the force held over [t_k, t_k+1). Every real signal
the master moves lives in one preallocated float64 "bus" array; each FMU's
``fmi2GetReal`` writes straight into its slice and ``fmi2SetReal`` reads from
its slice (a connection without noise aliases the source slice, no copy), so a
step allocates nothing and logging is one row copy. The log is preallocated for
the time limit at full rate (the spectra and the master's own phasors need it);
storage may decimate (see :class:`mvp.report.Series`).

Iterations. When the controller's ``acquisitions`` output increments, a new
measurement is ready: the master reads the controller's ``measAmp``/
``measPhase`` and also computes, from the logged true ``platformAccel`` over
the same window, what the plant really did (:class:`mvp.report.IterationRecord`).
The run stops when the controller's ``state`` is terminal, at the time limit,
or on any FMU error (the records taken so far are kept; the outcome says why).

The hot loop calls the FMI functions of each FMU's shared library directly
(ctypes, preallocated arrays); fmpy loads and instantiates the FMUs and sets
the start values.
"""
from __future__ import annotations

import contextlib
import ctypes
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.simulation import apply_start_values

from . import paths
from .noise import AccelerometerNoise
from .report import IterationRecord, Outcome, Series, line_phasors, relative_phase_deg, targets
from .scenario import Scenario, ScenarioError, check_parameter_names, controller_start_values, plant_start_values

# ---------------------------------------------------------------------------
# the system description


@dataclass(frozen=True)
class Connection:
    """``source`` output vector -> ``destination`` input vector, ``"<instance>.<variable>"``,
    ``size`` elements (``variable[1..size]``); ``noise``: through the accelerometer model."""
    source: str
    destination: str
    size: int = 6
    noise: bool = False


CLOSED_LOOP = (
    Connection("controller.legForce", "plant.legForce"),
    Connection("plant.sensorAccel", "controller.sensorAccel", noise=True),
)
#: vectors logged every step besides the connected ones
LOGGED = ("plant.platformAccel",)
#: the controller's integer outputs read every step
CONTROLLER_STATUS = ("iteration", "state", "acquisitions")
#: controller states (``state`` output) that end a campaign, and what they mean
TERMINAL_STATES = {4: "converged", 5: "max-iterations", 6: "force-limit", 7: "stopped"}

# ---------------------------------------------------------------------------
# plant selection (the hook for the hardware adapter and the rig emulator)

PLANT_ALIASES = {"simplified": "SimplifiedPlant", "prototype": "VirtualPrototype", "rig": "HardwareAdapter"}


@dataclass(frozen=True)
class PlantChoice:
    """Which FMU is the plant: ``label`` for run ids, ``fmu`` the binary FMU,
    ``rig`` True when a rig (emulator) must run behind the hardware adapter."""
    label: str
    fmu: Path
    rig: bool = False


def resolve_plant(name: str) -> PlantChoice:
    """``simplified`` | ``prototype`` | ``rig`` | a model name under fmus/build | a path to an .fmu."""
    if name.endswith(".fmu"):
        return PlantChoice(label=Path(name).stem, fmu=Path(name).resolve())
    model = PLANT_ALIASES.get(name, name)
    label = next((k for k, v in PLANT_ALIASES.items() if v == model), model)
    return PlantChoice(label=label, fmu=paths.built_fmu(model), rig=(model == "HardwareAdapter"))


def plant_context(choice: PlantChoice, scenario: Scenario) -> contextlib.AbstractContextManager:
    """What must run while ``choice`` is the plant: the rig emulator behind the hardware adapter
    (yields extra start values for the adapter), nothing otherwise (yields ``{}``)."""
    if not choice.rig:
        return contextlib.nullcontext({})
    from .rig import emulator_for    # the rig emulator (python/mvp/rig)
    return emulator_for(scenario)


# ---------------------------------------------------------------------------
# one FMU


class FMUError(RuntimeError):
    """An FMI call returned Error or Fatal."""


_STATUS = {2: "Discard", 3: "Error", 4: "Fatal", 5: "Pending"}


class Instance:
    """One instantiated FMU 2.0 Co-Simulation slave, with raw FMI functions for the hot loop."""

    def __init__(self, name: str, fmu: Path, start_values: dict[str, float], start_time: float = 0.0):
        fmu = Path(fmu)
        if not fmu.exists():
            raise FileNotFoundError(f"{fmu} does not exist (run `make fmus`)")
        self.name = name
        self.failed = False             # an FMI call returned Error/Fatal: no fmi2Terminate then
        self.md = read_model_description(str(fmu))
        if self.md.coSimulation is None:
            raise FMUError(f"{fmu.name} has no Co-Simulation interface")
        self.vars = {v.name: v for v in self.md.modelVariables}
        self._unzipdir = extract(str(fmu))
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=self._unzipdir,
                               modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self._instantiated = False
        self.slave.instantiate()
        self._instantiated = True
        self.slave.setupExperiment(startTime=start_time)
        self.slave.enterInitializationMode()
        left = apply_start_values(self.slave, self.md, start_values)
        if left:
            raise KeyError(f"{name}: no variables {sorted(left)} in {fmu.name}")
        self.slave.exitInitializationMode()
        self.component = self.slave.component
        dll = self.slave.dll
        # Our own function objects (dll[name] is a fresh one, fmpy's wrappers are untouched),
        # without argtypes: the hot loop passes ready-made ctypes objects, which skips the
        # per-argument conversion (about 1 us per call).
        self.c = ctypes.c_void_p(self.component)
        self.do_step = dll["fmi2DoStep"]
        self.get_real = dll["fmi2GetReal"]
        self.set_real = dll["fmi2SetReal"]
        self.get_integer = dll["fmi2GetInteger"]
        for f in (self.do_step, self.get_real, self.set_real, self.get_integer):
            f.restype = ctypes.c_int

    def refs(self, names: list[str], causality: str | None = None) -> "ctypes.Array":
        """Value references of ``names`` as a ctypes array (checks they exist)."""
        vrs = []
        for n in names:
            v = self.vars.get(n)
            if v is None or (causality and v.causality != causality):
                raise KeyError(f"{self.name}: {self.md.modelName} has no {causality or ''} variable {n!r}")
            vrs.append(v.valueReference)
        return (ctypes.c_uint * len(vrs))(*vrs)

    def read_reals(self, names: list[str]) -> np.ndarray:
        """Values of ``names`` (few calls: not for the hot loop)."""
        return np.array(self.slave.getReal(list(self.refs(names))))

    def close(self) -> None:
        try:
            if self._instantiated:
                if not self.failed:     # fmi2Terminate is not allowed after an error
                    with contextlib.suppress(Exception):
                        self.slave.terminate()
                with contextlib.suppress(Exception):
                    self.slave.freeInstance()
                self._instantiated = False
            with contextlib.suppress(Exception):
                self.slave.freeLibrary()
        finally:
            shutil.rmtree(self._unzipdir, ignore_errors=True)


def vector(name: str, size: int) -> list[str]:
    """``name[1]`` ... ``name[size]``."""
    return [f"{name}[{i + 1}]" for i in range(size)]


# ---------------------------------------------------------------------------
# the loop


@dataclass
class RunResult:
    """What a master returns: per-iteration records, the logged series and how it ended."""
    records: list[IterationRecord]
    series: Series
    outcome: Outcome
    plant: PlantChoice | None = None
    run: dict = field(default_factory=dict)


class _Bus:
    """Named slices of one float64 array that the FMUs read from and write to directly."""

    def __init__(self):
        self.slices: dict[str, slice] = {}
        self.size = 0

    def add(self, key: str, n: int) -> slice:
        s = slice(self.size, self.size + n)
        self.slices[key] = s
        self.size += n
        return s

    def allocate(self) -> None:
        """One ctypes array (the FMUs and the noise model index it) with a numpy view (for logging)."""
        self.c_array = (ctypes.c_double * self.size)()
        self.array = np.frombuffer(self.c_array, dtype=np.float64)

    def start(self, key: str) -> int:
        return self.slices[key].start

    def address(self, key: str) -> int:
        return ctypes.addressof(self.c_array) + 8 * self.slices[key].start

    def pointer(self, key: str):
        return ctypes.cast(self.address(key), ctypes.POINTER(ctypes.c_double))


def _check(status: int, inst: Instance, call: str, t: float) -> None:
    if status > 1:
        inst.failed = status >= 3
        raise FMUError(f"{inst.name}: {call} returned {_STATUS.get(status, status)} at t = {t:.6f} s")


def run_closed_loop(scenario: Scenario, plant: PlantChoice | None = None, *,
                    on_record: Callable[[IterationRecord], None] | None = None,
                    profile: bool = False, connections: tuple[Connection, ...] = CLOSED_LOOP,
                    context: contextlib.AbstractContextManager | None = None) -> RunResult:
    """Run ``scenario``'s campaign: plant FMU + controller FMU + noise, until the controller's
    state is terminal, the time limit, or an FMU error. ``on_record`` is called after every
    completed acquisition (e.g. to rewrite summary.json and print a progress line).
    ``profile`` measures the FMI calls' wall time (for the benchmark). ``context`` replaces
    :func:`plant_context` (what runs beside the plant; it yields extra plant start values)."""
    plant = plant or resolve_plant(scenario.plant.fmu)
    controller_fmu = resolve_plant(scenario.controller.fmu).fmu
    h = scenario.simulation.step_s
    n_steps = int(round(scenario.simulation.stop_time_s / h))
    check_fmus(scenario, plant, controller_fmu)

    with (context if context is not None else plant_context(plant, scenario)) as plant_extra:
        instances: dict[str, Instance] = {}
        wall0 = time.perf_counter()
        try:
            controller_values = controller_start_values(scenario)
            if plant.rig and "commandLeadSamples" in plant_extra and "ioDelay" not in scenario.controller.model:
                # a rig in real-time mode applies each command commandLeadSamples samples late
                # (fmus/adapter/PROTOCOL.md): the controller compensates that known loop delay
                controller_values["ioDelay"] = int(plant_extra["commandLeadSamples"]) * h
            instances["controller"] = Instance("controller", controller_fmu, controller_values)
            plant_values = dict(plant_extra) if plant.rig else plant_start_values(scenario)
            instances["plant"] = Instance("plant", plant.fmu, plant_values)
            setup = time.perf_counter() - wall0
            result = _loop(scenario, instances, connections, n_steps, h, on_record, profile, wall0, plant)
            result.outcome.setup_time_s = setup
            counters = link_counters(instances["plant"])
            if counters:
                result.run["link_counters"] = counters
            return result
        finally:
            for inst in instances.values():
                inst.close()


#: Integer outputs of the hardware adapter that count what happened on the wire
LINK_COUNTERS = ("framesSent", "framesReceived", "framesLost", "framesLate", "framesDuplicated",
                 "framesReordered", "framesRejected", "samplesMissed", "retransmissions", "forceLimitHits")


def link_counters(plant: Instance) -> dict[str, int]:
    """The hardware adapter's frame counters (empty for a simulated plant)."""
    names = [n for n in LINK_COUNTERS if n in plant.vars]
    if not names or plant.failed:
        return {}
    values = plant.slave.getInteger([plant.vars[n].valueReference for n in names])
    return dict(zip(names, (int(v) for v in values)))


def emulated_plant(scenario: Scenario) -> Path:
    """The plant FMU the rig emulator runs behind the hardware adapter: the scenario's plant, or
    its ``[rig] plant`` setting when the scenario's plant is the rig itself."""
    name = scenario.plant.fmu
    if resolve_plant(name).rig:
        name = scenario.rig.get("plant", "SimplifiedPlant")
    return resolve_plant(name).fmu


def check_fmus(scenario: Scenario, plant: PlantChoice, controller_fmu: Path) -> None:
    """Before anything runs: the FMUs exist and know every parameter the scenario sets (with the
    rig, the plant parameters go to the emulated plant, not to the adapter)."""
    checks = [("plant.fmu", plant.fmu, None), ("controller.fmu", controller_fmu, "controller.model")]
    checks.append(("plant.fmu", emulated_plant(scenario) if plant.rig else plant.fmu, "plant.parameters"))
    for field_name, fmu, section in checks:
        if not Path(fmu).exists():
            raise ScenarioError(scenario.path, field_name, f"an FMU that exists ({fmu}; run `make fmus`)")
        if section:
            check_parameter_names(scenario, section, read_model_description(str(fmu)))


def _loop(scenario, instances, connections, n_steps, h, on_record, profile, wall0, plant) -> RunResult:
    ctrl, plnt = instances["controller"], instances["plant"]
    order = [plnt, ctrl]                                   # Gauss-Seidel order: plant, then controller
    jacobi = scenario.simulation.coupling == "jacobi"

    # ---- lay out the bus: outputs of each FMU contiguous, then the inputs that are not aliases
    bus = _Bus()
    outputs: dict[str, list[str]] = {i.name: [] for i in order}
    for c in connections:
        outputs[c.source.split(".")[0]].append(c.source)
    for key in LOGGED:
        outputs[key.split(".")[0]].append(key)
    sizes = {c.source: c.size for c in connections} | {k: 6 for k in LOGGED}
    for inst in order:
        for key in dict.fromkeys(outputs[inst.name]):
            bus.add(key, sizes[key])
    for c in connections:
        if c.noise:
            bus.add(c.destination, c.size)
    bus.allocate()

    # ---- per-FMU call tables: (instance, component, input refs, n inputs, input pointer,
    #      output refs, n outputs, output pointer, transfers into this FMU's inputs)
    noise = AccelerometerNoise(scenario.noise, h) if scenario.noise.enabled else None
    stages = []
    transfers_all = []
    for inst in order:
        in_conn = [c for c in connections if c.destination.startswith(inst.name + ".")]
        out_keys = list(dict.fromkeys(outputs[inst.name]))
        if len(in_conn) > 1:
            raise ValueError(f"{inst.name}: one input vector per FMU is supported, got {len(in_conn)}")
        transfers = []
        in_vr, in_ptr, n_in = None, None, None
        if in_conn:
            c = in_conn[0]
            in_vr = inst.refs(vector(c.destination.split(".", 1)[1], c.size), "input")
            n_in = ctypes.c_size_t(c.size)
            if c.noise:
                in_ptr = bus.pointer(c.destination)
                if noise is not None:
                    transfers.append((noise.apply_at, (bus.c_array, bus.start(c.source), bus.c_array,
                                                    bus.start(c.destination))))
                else:
                    transfers.append((ctypes.memmove, (bus.address(c.destination), bus.address(c.source),
                                                       8 * c.size)))
            else:
                in_ptr = bus.pointer(c.source)           # alias: the FMU reads its source's slice
        out_names = [n for key in out_keys for n in vector(key.split(".", 1)[1], sizes[key])]
        out_vr = inst.refs(out_names, "output")
        stages.append((inst, inst.c, in_vr, n_in, in_ptr, out_vr, ctypes.c_size_t(len(out_names)),
                       bus.pointer(out_keys[0]), tuple(transfers)))
        transfers_all.extend(transfers)

    status_vr = ctrl.refs(list(CONTROLLER_STATUS), "output")
    status = (ctypes.c_int * len(CONTROLLER_STATUS))()
    n_status = ctypes.c_size_t(len(status))

    # ---- the log: row k = time t_k (preallocated for the time limit)
    log = np.zeros((n_steps + 1, bus.size))
    events: list[tuple[float, int, int]] = []
    bus_arr = bus.array
    memmove, log_addr, bus_addr, row_bytes = ctypes.memmove, log.ctypes.data, ctypes.addressof(bus.c_array), 8 * bus.size

    # outputs at t_0 (the controller's configuration tick ran at initialisation)
    for inst, comp, _, _, _, out_vr, n_out, out_ptr, _ in stages:
        _check(inst.get_real(comp, out_vr, n_out, out_ptr), inst, "fmi2GetReal", 0.0)
    _check(ctrl.get_integer(ctrl.c, status_vr, n_status, status), ctrl, "fmi2GetInteger", 0.0)
    if not jacobi:
        for f, args in transfers_all:        # the controller's input at t_0 (read by no tick; logged)
            f(*args)
    records: list[IterationRecord] = []
    ctx = _RecordContext(scenario, ctrl, log, bus, h, sample_lag=1 if jacobi else 0)

    def acquired(index: int, state: int) -> None:      # the acquisition ended before step k + 1
        rec = ctx.record(k + 1, index, state)
        records.append(rec)
        if on_record is not None:
            on_record(rec)

    watch = StatusWatch(status, events, acquired)

    fmu_time = {i.name: 0.0 for i in order}
    exchange_time = 0.0
    perf = time.perf_counter
    outcome = Outcome(status="time-limit", message=f"reached stop_time_s = {scenario.simulation.stop_time_s:g} s")
    ctrl_comp, get_int = ctrl.c, ctrl.get_integer
    t_c, h_c, no_rollback = ctypes.c_double(0.0), ctypes.c_double(h), ctypes.c_int(1)
    k = 0
    try:
        for k in range(n_steps):
            t = k * h
            t_c.value = t
            if jacobi:
                # every FMU steps from the outputs at t_k
                for f, args in transfers_all:
                    f(*args)
                memmove(log_addr + k * row_bytes, bus_addr, row_bytes)          # log[k] = bus
                for inst, comp, in_vr, n_in, in_ptr, *_ in stages:
                    if n_in is not None and inst.set_real(comp, in_vr, n_in, in_ptr) > 1:
                        _check(3, inst, "fmi2SetReal", t)
                for inst, comp, *_ in stages:
                    if profile:
                        t0 = perf()
                        st = inst.do_step(comp, t_c, h_c, no_rollback)
                        fmu_time[inst.name] += perf() - t0
                    else:
                        st = inst.do_step(comp, t_c, h_c, no_rollback)
                    if st > 1:
                        _check(st, inst, "fmi2DoStep", t)
                for inst, comp, _, _, _, out_vr, n_out, out_ptr, _ in stages:
                    if inst.get_real(comp, out_vr, n_out, out_ptr) > 1:
                        _check(3, inst, "fmi2GetReal", t + h)
            elif profile:
                memmove(log_addr + k * row_bytes, bus_addr, row_bytes)          # log[k] = bus
                for inst, comp, in_vr, n_in, in_ptr, out_vr, n_out, out_ptr, transfers in stages:
                    for f, args in transfers:
                        f(*args)
                    t0 = perf()
                    st = inst.set_real(comp, in_vr, n_in, in_ptr) if n_in is not None else 0
                    t1 = perf()
                    st = max(st, inst.do_step(comp, t_c, h_c, no_rollback))
                    t2 = perf()
                    st = max(st, inst.get_real(comp, out_vr, n_out, out_ptr))
                    t3 = perf()
                    fmu_time[inst.name] += t2 - t1
                    exchange_time += (t1 - t0) + (t3 - t2)
                    if st > 1:
                        _check(st, inst, "fmi2SetReal/fmi2DoStep/fmi2GetReal", t)
                t0 = perf()
                st = get_int(ctrl_comp, status_vr, n_status, status)
                exchange_time += perf() - t0
                if st > 1:
                    _check(st, ctrl, "fmi2GetInteger", t + h)
            else:
                # the plant steps t_k -> t_k+1 holding F(t_k); the controller's tick at t_k+1 then
                # reads the accelerometers at t_k+1 and writes F(t_k+1)
                memmove(log_addr + k * row_bytes, bus_addr, row_bytes)          # log[k] = bus
                for inst, comp, in_vr, n_in, in_ptr, out_vr, n_out, out_ptr, transfers in stages:
                    for f, args in transfers:
                        f(*args)
                    if n_in is not None:
                        st = inst.set_real(comp, in_vr, n_in, in_ptr)
                        if st > 1:
                            _check(st, inst, "fmi2SetReal", t)
                    st = inst.do_step(comp, t_c, h_c, no_rollback)
                    if st > 1:
                        _check(st, inst, "fmi2DoStep", t)
                    st = inst.get_real(comp, out_vr, n_out, out_ptr)
                    if st > 1:
                        _check(st, inst, "fmi2GetReal", t + h)
            if jacobi or not profile:
                st = get_int(ctrl_comp, status_vr, n_status, status)
                if st > 1:
                    _check(st, ctrl, "fmi2GetInteger", t + h)
            if status[:] != watch.last:
                ended = watch.changed(status, t + h)
                if ended is not None:
                    outcome = ended
                    k += 1
                    break
        else:
            k = n_steps
    except KeyboardInterrupt:
        outcome = Outcome(status="interrupted", message="interrupted by the user")
    except Exception as exc:        # keep what was done; the outcome says why it stopped
        outcome = Outcome(status="error", message=f"{type(exc).__name__}: {exc}")
    rows = k + 1 if outcome.status not in ("error", "interrupted") else k   # row k = outputs at t_k
    if rows == k + 1:
        log[k] = bus_arr
    log_rows = log[:rows]
    sl = bus.slices
    series = Series(
        time_s=np.arange(rows) * h,
        platform_accel=log_rows[:, sl["plant.platformAccel"]],
        sensor_accel=log_rows[:, sl["plant.sensorAccel"]],
        controller_input=log_rows[:, sl.get("controller.sensorAccel", sl["plant.sensorAccel"])],
        leg_force_N=log_rows[:, sl["controller.legForce"]],
        events=events,
    )
    outcome.simulated_time_s = k * h
    outcome.steps = k
    outcome.wall_time_s = time.perf_counter() - wall0
    if profile:
        outcome.fmu_time_s = dict(fmu_time)
        outcome.exchange_time_s = exchange_time
    return RunResult(records=records, series=series, outcome=outcome, plant=plant,
                     run={"coupling": "jacobi" if jacobi else "gauss-seidel (plant first)"})


class StatusWatch:
    """Follows the controller's (iteration, state, acquisitions) outputs for a master's loop.

    ``last`` is the status last seen (compare ``status[:]`` with it in the hot loop, and call
    ``changed`` only when they differ). ``changed`` calls ``on_acquisition(index, state)`` when
    the acquisitions count moved (index: the completed acquisition, from 0), records a
    (time, iteration, state) event in ``events`` when iteration or state moved, and returns the
    campaign's :class:`Outcome` once the state is terminal (None before)."""

    def __init__(self, status, events: list, on_acquisition: Callable[[int, int], None], time_s: float = 0.0):
        self.last = list(status[:])
        self.events = events
        self.on_acquisition = on_acquisition
        events.append((time_s, self.last[0], self.last[1]))

    def changed(self, status, time_s: float) -> "Outcome | None":
        iteration, state, acquisitions = status[0], status[1], status[2]
        previous, self.last = self.last, list(status[:])
        if acquisitions != previous[2]:
            self.on_acquisition(acquisitions - 1, state)
        if (iteration, state) == (previous[0], previous[1]):
            return None
        self.events.append((time_s, iteration, state))
        if state in TERMINAL_STATES:
            return Outcome(status=TERMINAL_STATES[state], message=f"controller state {state} ({TERMINAL_STATES[state]})")
        return None


class _RecordContext:
    """Builds an :class:`IterationRecord` when the controller completes an acquisition.

    The controller's tick at t_n reads log row n - ``sample_lag`` (0 with Gauss-Seidel, 1 with
    Jacobi) and uses the phase of t_n; its window ends at the tick before the one that reports it.
    The master's own phasors use the same samples and the same clock, so that the relative
    phases of different lines are comparable with the controller's."""

    def __init__(self, scenario: Scenario, ctrl: Instance, log: np.ndarray, bus: _Bus, h: float,
                 sample_lag: int = 0):
        self.freq, self.target_amp, self.target_phase = targets(scenario)
        self.n_lines = scenario.n_lines
        self.n_window = int(round(scenario.controller.window_s / h))
        self.h, self.lag = h, sample_lag
        self.ctrl = ctrl
        self.log, self.bus = log, bus
        self.names_amp = vector("measAmp", self.n_lines * 6)
        self.names_phase = vector("measPhase", self.n_lines * 6)
        self.names_max = [n for n in ("maxAmpErrPct", "maxPhaseErrDeg") if n in ctrl.vars]

    def record(self, n_report: int, iteration: int, state: int) -> IterationRecord:
        """The acquisition reported by the tick at t_{n_report}."""
        shape = (self.n_lines, 6)
        amp = self.ctrl.read_reals(self.names_amp).reshape(shape)
        phase = self.ctrl.read_reals(self.names_phase).reshape(shape)
        maxima = self.ctrl.read_reals(self.names_max) if self.names_max else [None, None]
        last_tick = n_report - 1
        ticks = np.arange(max(1, last_tick - self.n_window + 1), last_tick + 1)
        rows = self.log[ticks - self.lag]
        ph = line_phasors(ticks * self.h, rows[:, self.bus.slices["plant.platformAccel"]], self.freq)
        force = rows[:, self.bus.slices["controller.legForce"]]
        return IterationRecord(
            iteration=iteration, time_s=n_report * self.h, state=state,
            measured_amplitude=amp, measured_phase_deg=phase,
            true_amplitude=np.abs(ph), true_phase_deg=relative_phase_deg(ph, self.target_phase),
            reference_phase_deg=float(np.degrees(np.angle(ph[0, 0])) + 90.0),
            controller_max_amplitude_error_pct=None if maxima[0] is None else float(maxima[0]),
            controller_max_phase_error_deg=None if maxima[1] is None else float(maxima[1]),
            peak_leg_force_N=float(np.abs(force).max()) if len(force) else None,
        )


# ---------------------------------------------------------------------------
# open loop: the plant alone, driven by a given force history


def feedforward_force(scenario: Scenario, time_s: np.ndarray, fmu: Path | None = None) -> np.ndarray:
    """The paper's initial drive F0 = H(w) A for every line, from the *controller's* model
    (``[controller.model]`` over the plant defaults of ``fmu``), with a raised-cosine onset of
    ``initial_ramp_s``: leg forces (n, 6) in N. This is not the controller: no measurement,
    no iteration; it reproduces the paper's Table 3 experiment in open loop."""
    from . import model
    from .openloop import initial_forces, line_drive
    known = model.parameter_defaults(fmu)       # the controller's model may also set e.g. ioDelay
    platform = model.load_platform(fmu, **{k: v for k, v in scenario.controller.model.items() if k in known})
    freqs, amplitude, phase_deg = targets(scenario)
    return line_drive(freqs, initial_forces(platform, freqs, amplitude * np.exp(1j * np.radians(phase_deg))),
                      np.asarray(time_s), scenario.controller.initial_ramp_s)


def run_open_loop(plant_fmu: Path, start_values: dict[str, float], leg_force_N: np.ndarray, step_s: float,
                  noise: AccelerometerNoise | None = None) -> Series:
    """Step the plant FMU alone with ``leg_force_N`` (n, 6), row k held over [t_k, t_k+1).
    Returns a :class:`~mvp.report.Series` of n rows (outputs at t_k, as in the closed loop);
    ``controller_input`` is the accelerometer signal after ``noise`` (or the clean one)."""
    inst = Instance("plant", plant_fmu, start_values)
    try:
        n = leg_force_N.shape[0]
        force = np.ascontiguousarray(leg_force_N, dtype=float)
        out = np.zeros((n + 1, 12))
        in_vr = inst.refs(vector("legForce", 6), "input")
        out_vr = inst.refs(vector("platformAccel", 6) + vector("sensorAccel", 6), "output")
        dbl = ctypes.POINTER(ctypes.c_double)
        base_out, base_in = out.ctypes.data, force.ctypes.data
        comp, six, twelve = inst.c, ctypes.c_size_t(6), ctypes.c_size_t(12)
        h_c, no_rollback = ctypes.c_double(step_s), ctypes.c_int(1)
        _check(inst.get_real(comp, out_vr, twelve, ctypes.cast(base_out, dbl)), inst, "fmi2GetReal", 0.0)
        for k in range(n):
            t = k * step_s
            _check(inst.set_real(comp, in_vr, six, ctypes.cast(base_in + 48 * k, dbl)), inst, "fmi2SetReal", t)
            _check(inst.do_step(comp, ctypes.c_double(t), h_c, no_rollback), inst, "fmi2DoStep", t)
            _check(inst.get_real(comp, out_vr, twelve, ctypes.cast(base_out + 96 * (k + 1), dbl)), inst,
                   "fmi2GetReal", t)
    finally:
        inst.close()
    out = out[:n]
    sensor = out[:, 6:]
    ctrl_in = noise.apply_array(sensor) if noise is not None else sensor.copy()
    return Series(time_s=np.arange(n) * step_s, platform_accel=out[:, :6], sensor_accel=sensor,
                  controller_input=ctrl_in, leg_force_N=force)
