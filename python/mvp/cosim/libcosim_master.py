"""The second, independent master: the same campaign on libcosim (``libcosimpy``).

Same inputs, same outputs as :mod:`mvp.cosim.fmpy_master`: a scenario from
:mod:`mvp.scenario`, the same FMU files (``fmus/build``), the same start values
(:func:`mvp.scenario_values.controller_start_values`, :func:`~mvp.scenario_values.plant_start_values`),
and it returns the same :class:`mvp.cosim.fmpy_master.RunResult` (records, series,
outcome) that :class:`mvp.report.RunWriter` turns into summary.json, so the
two masters' summaries compare field by field. The CLI calls
:func:`run_closed_loop` (``python -m mvp simulate trial2 --master libcosim``).

What libcosim does, and what this module does around it:

- libcosim loads and instantiates both FMUs (its own FMI Library), sets the
  start values as initial values, initialises them, and steps them with its
  **fixed-step algorithm**: at every step it hands each slave the values its
  connections carried at the end of the previous step, calls every slave's
  doStep from the same time t_k (in parallel), then reads the outputs. That is
  Jacobi coupling: the controller's tick at t_k+1 reads the accelerometers of
  t_k, one sample later than the fmpy master's default Gauss-Seidel order (see
  :mod:`mvp.cosim.fmpy_master`). libcosimpy 0.0.6 offers no other fixed-step order, so a
  libcosim run is a Jacobi run whatever the scenario's ``coupling`` says; the
  run dictionary and the outcome message say so. Against the fmpy master run
  with ``coupling = "jacobi"`` the two are the same computation (see
  :func:`compare_with_fmpy`).
- The force path is a libcosim connection (controller ``legForce[1..6]`` ->
  plant ``legForce[1..6]``).
- The sensor path (``sensorAccel[1..MAX_SENSORS]``) goes through the accelerometer
  noise and ADC model (:mod:`mvp.noise`), which is Python: after every step this
  module reads the plant's channels in use (``sensorAccel[1..nSensors]``, the
  others read 0) through a time-series observer, applies the noise and writes
  the result into the controller's inputs (every channel: those beyond nSensors
  as 0) through libcosim's override manipulator, which libcosim applies at the
  start of the next step, exactly where its own connection would have delivered
  the clean value. Without noise the sensor path is a plain libcosim connection
  of every channel.
- Observation: two time-series observers of only the variables the master
  reads (libcosim's last-value observer would read every variable of both FMUs
  at every step, about 55 us per step here): a 4-sample one for what is needed
  at every step (``sensorAccel`` for the noise, ``iteration``, ``state``,
  ``acquisitions``), and a long one read in blocks of :data:`BLOCK_STEPS` for the
  log (the leg forces and, from the SweepController, its clock:
  :attr:`mvp.cosim.campaign.Plan.controller_logged`) and at each acquisition (a
  read costs in proportion to its buffer).
- The master's own measurement of the true ``platformAccel``, the iteration
  records and the stop rules are those of :mod:`mvp.cosim.fmpy_master` (``acquisitions``
  increments: a record; a terminal ``state``: the end).

The system starts at rest with zero force, so the plant's outputs at t_0 are
zero (the fmpy master reads them; libcosim initialises inside its first step,
so here the noise of the first sample is applied to those zeros).

The per-step calls (one step, nine one-sample observer reads, one override)
go straight to libcosimc through ctypes with preallocated memory; libcosimpy
builds the execution, the slaves, the observers and the manipulator. What is
left is libcosim's own step (its thread pool and variable caches): see
:func:`benchmark`.
"""
from __future__ import annotations

import contextlib
import dataclasses
import math
import ctypes
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from mvp.contract import (CONTROLLER_INPUTS, CONTROLLER_STATUS, LINK_COUNTERS, MAX_SENSORS,
                          PLANT_OUTPUTS, vector)
from mvp.cosim.campaign import (LOG_COLUMNS, Campaign, Log, Plan, PlantChoice, RunResult, StatusWatch,
                                controller_report, record_variables, report_variables)
from mvp import report
from mvp.cosim import fmpy_master
from mvp.cosim.campaign import plan as make_plan
from mvp.cosim.instance import FMUError, model_description, model_variables, value_references
from mvp.records import IterationRecord, Outcome
from mvp.scenario import Scenario, load

NS_PER_S = 1_000_000_000


def _libcosim():
    """libcosimpy's modules (imported late: the fmpy master does not need them)."""
    from libcosimpy import CosimLogging
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
    from libcosimpy._internal import libcosimc
    return CosimLogging, CosimExecution, CosimManipulator, CosimObserver, CosimLocalSlave, libcosimc


def quiet_libcosim() -> None:
    """Only errors from libcosim's (and FMI Library's) log, not its debug chatter."""
    CosimLogging = _libcosim()[0]
    CosimLogging.log_output_level(CosimLogging.CosimLogLevel.ERROR)


def step_size_ns(step_s: float) -> int:
    """libcosim's time unit is the nanosecond: ``step_s`` as whole nanoseconds (ValueError if not)."""
    ns = round(step_s * NS_PER_S)
    if ns <= 0 or abs(ns - step_s * NS_PER_S) > 1e-6 * ns:
        raise ValueError(f"step {step_s!r} s is not a whole number of nanoseconds (libcosim's time unit)")
    return ns


# ---------------------------------------------------------------------------
# setting up an execution


@dataclass
class Slave:
    """One FMU in a libcosim execution: its index and its variables by name."""
    name: str
    index: int
    variables: Mapping[str, Any]     # name -> fmpy ModelVariable (mvp.cosim.instance.model_variables)
    model: str = "the FMU"

    def refs(self, names) -> list[int]:
        """Value references of ``names`` (:class:`FMUError` naming a missing one)."""
        return value_references(self.variables, names, owner=self.name, model=self.model)


def add_slave(execution, name: str, fmu: Path, start_values: dict[str, Any]) -> Slave:
    """Add ``fmu`` as slave ``name`` to ``execution`` and give it ``start_values`` (by name,
    typed from the model description) as libcosim initial values."""
    CosimLocalSlave = _libcosim()[4]
    model = model_description(fmu).modelName
    index = execution.add_local_slave(CosimLocalSlave(fmu_path=str(fmu), instance_name=name))
    if index < 0:
        raise FMUError(f"libcosim could not load {fmu}")
    slave = Slave(name, index, model_variables(fmu), model)
    set_initial_values(execution, slave, start_values)
    return slave


def set_initial_values(execution, slave: Slave, values: dict[str, Any]) -> None:
    """libcosim initial values, by variable name (:class:`FMUError` for an unknown name)."""
    for key, value in values.items():
        (vr,) = slave.refs([key])
        v = slave.variables[key]
        if v.type == "Real":
            ok = execution.real_initial_value(slave.index, vr, float(value))
        elif v.type in ("Integer", "Enumeration"):
            ok = execution.integer_initial_value(slave.index, vr, int(value))
        elif v.type == "Boolean":
            ok = execution.boolean_initial_value(slave.index, vr, bool(value))
        else:
            ok = execution.string_initial_value(slave.index, vr, str(value))
        if not ok:
            raise FMUError(f"{slave.name}: libcosim refused the initial value {key} = {value!r}")


def connect(execution, source: Slave, output: str, destination: Slave, input_: str, size: int = 6) -> None:
    """libcosim connections ``source.output[1..size]`` -> ``destination.input_[1..size]``."""
    for a, b in zip(source.refs(vector(output, size)), destination.refs(vector(input_, size))):
        if execution.connect_real_variables(source.index, a, destination.index, b) != 0:   # C status
            raise FMUError(f"libcosim refused the connection {source.name}.{output} -> {destination.name}.{input_}")


class _Raw:
    """libcosimc's per-step functions with fixed argument types (no allocation per call)."""

    def __init__(self, execution, every_step, blocks, manipulator):
        lib = _libcosim()[5]()
        vp, i64 = ctypes.c_void_p, ctypes.c_int64
        self.step = lib["cosim_execution_step"]
        self.step.argtypes, self.step.restype = [vp, i64], ctypes.c_int
        samples = [vp, ctypes.c_int, ctypes.c_uint32, i64, ctypes.c_size_t, vp, vp, vp]
        self.real_samples = lib["cosim_observer_slave_get_real_samples"]
        self.real_samples.argtypes, self.real_samples.restype = samples, i64
        self.integer_samples = lib["cosim_observer_slave_get_integer_samples"]
        self.integer_samples.argtypes, self.integer_samples.restype = samples, i64
        self.set_real = lib["cosim_manipulator_slave_set_real"]
        self.set_real.argtypes, self.set_real.restype = [vp, ctypes.c_int, vp, ctypes.c_size_t, vp], ctypes.c_int
        # libcosimpy keeps its C pointers private; the per-step calls need them
        self.execution = ctypes.cast(execution._CosimExecution__ptr, vp)
        self.every_step = ctypes.cast(every_step.ptr(), vp)
        self.blocks = ctypes.cast(blocks.ptr(), vp)
        self.manipulator = ctypes.cast(manipulator.ptr(), vp) if manipulator is not None else None


def _uint_array(refs: list[int]):
    return (ctypes.c_uint32 * len(refs))(*refs)


class _Samples:
    """Reads a time-series observer's samples of a few variables straight into numpy memory.

    libcosim numbers its samples by step: sample n is the value at t_n = n h (n = 0: after
    initialisation), so step n lands in log row n."""

    def __init__(self, raw: _Raw, observer, capacity: int):
        self.raw, self.observer = raw, observer
        self.column = np.zeros(capacity)
        self.steps = np.zeros(capacity, dtype=np.int64)
        self.times = np.zeros(capacity, dtype=np.int64)
        self.ints = np.zeros(1, dtype=np.int32)
        # addresses taken once: numpy's .ctypes costs more than the C call
        self._column, self._steps, self._times, self._ints = (
            a.ctypes.data for a in (self.column, self.steps, self.times, self.ints))

    def reals(self, slave: int, refs: list[int], first: int, count: int, out: np.ndarray) -> None:
        """Samples ``first .. first+count-1`` of the variables ``refs`` into ``out`` (count, len(refs));
        ``out`` may be a column slice of a larger array."""
        if count > len(self.column):
            raise ValueError(f"{count} samples requested, room for {len(self.column)}")
        get, observer, column = self.raw.real_samples, self.observer, self.column
        for j, vr in enumerate(refs):
            got = get(observer, slave, vr, first, count, self._column, self._steps, self._times)
            if got != count or self.steps[0] != first:
                raise FMUError(f"libcosim time series: {got} samples of variable {vr} from step {first}, "
                               f"expected {count}: {_last_error()}")
            out[:, j] = column[:count]

    def latest_reals(self, slave: int, refs: list[int], n: int, address: int) -> None:
        """Sample ``n`` of the variables ``refs`` written as doubles from memory ``address`` on."""
        get, observer = self.raw.real_samples, self.observer
        for j, vr in enumerate(refs):
            if get(observer, slave, vr, n, 1, address + 8 * j, self._steps, self._times) != 1:
                raise FMUError(f"libcosim time series: no sample {n} of variable {vr}: {_last_error()}")

    def latest_integers(self, slave: int, refs: list[int], n: int, out) -> None:
        """Sample ``n`` of the integer variables ``refs`` into the ctypes int array ``out``."""
        get, observer = self.raw.integer_samples, self.observer
        base = ctypes.addressof(out)
        for j, vr in enumerate(refs):
            if get(observer, slave, vr, n, 1, base + 4 * j, self._steps, self._times) != 1:
                raise FMUError(f"libcosim time series: no sample {n} of integer variable {vr}: {_last_error()}")


# ---------------------------------------------------------------------------
# the campaign

#: rows read from the time-series observer at once (its buffer holds twice as many)
BLOCK_STEPS = 4096


def run_closed_loop(scenario: Scenario, plant: PlantChoice | None = None, *,
                    on_record: Callable[[IterationRecord], None] | None = None,
                    on_start: Callable[[], None] | None = None, profile: bool = False,
                    plan: Plan | None = None, context=None) -> RunResult:
    """Run ``scenario``'s campaign with libcosim as the master (signature and result as
    :func:`mvp.cosim.fmpy_master.run_closed_loop`). Jacobi coupling (libcosim's fixed-step
    algorithm) whatever ``scenario.simulation.coupling`` says; ``profile`` adds the wall time
    spent inside libcosim's step (both FMUs' doSteps and libcosim's own work) as
    ``outcome.fmu_time_s["libcosim.step"]``.

    libcosim throws a C++ exception through its C API when an FMU fails initialisation, which
    ends the process (SIGABRT); the CLI therefore runs :func:`mvp.cosim.campaign.preflight`
    (the same FMUs initialised through fmpy) before handing them to libcosim."""
    _, CosimExecution, CosimManipulator, CosimObserver, _, _ = _libcosim()
    from libcosimpy.CosimEnums import CosimVariableType
    quiet_libcosim()
    p = plan or make_plan(scenario, plant)
    h = p.step_s
    with Campaign(p, "libcosim", on_record=on_record, on_start=on_start, context=context) as cp:
        log = Log(p.log_width)
        execution = CosimExecution.from_step_size(step_size_ns(h))
        outcome, rows, steps = Outcome(status="error", message="libcosim did not start"), 0, 0
        link_counters: dict[str, int] = {}
        report = None
        try:
            ctrl = add_slave(execution, "controller", p.controller_fmu, cp.controller_values)
            plnt = add_slave(execution, "plant", p.plant.fmu, cp.plant_values)
            connect(execution, ctrl, "legForce", plnt, "legForce")
            noise = cp.noise
            if noise is None:
                connect(execution, plnt, "sensorAccel", ctrl, "sensorAccel", MAX_SENSORS)
            # time-series observers of only the variables the master reads (libcosim's last-value
            # observer reads every variable of both FMUs at every step): a short one for what the
            # master needs at every step, a long one read in blocks (a read costs in proportion
            # to the buffer's length)
            every_step = CosimObserver.create_time_series(4)
            blocks = CosimObserver.create_time_series(2 * BLOCK_STEPS)
            execution.add_observer(every_step)
            execution.add_observer(blocks)
            # the controller's end-of-run report (noise floor, identification, guards): its own
            # two-sample series, read once at the end
            report_reals, report_ints = report_variables(p.n_lines)
            if report_reals[-1] not in ctrl.variables:      # a controller without the report (SweepController)
                report_reals, report_ints = [], []
            last = CosimObserver.create_time_series(2)
            execution.add_observer(last)
            for vr in ctrl.refs(report_reals):
                last.start_time_series(ctrl.index, vr, CosimVariableType.REAL)
            for vr in ctrl.refs(report_ints):
                last.start_time_series(ctrl.index, vr, CosimVariableType.INTEGER)
            counters = [n for n in LINK_COUNTERS if n in plnt.variables]     # the hardware adapter's
            in_use = vector("sensorAccel", noise.channels) if noise is not None else []
            per_step = {plnt.index: (plnt.refs(in_use), plnt.refs(counters)),
                        ctrl.index: ([], ctrl.refs(CONTROLLER_STATUS))}
            per_block = {plnt.index: (plnt.refs(PLANT_OUTPUTS), []),
                         ctrl.index: (ctrl.refs(list(p.controller_logged) + record_variables(p.n_lines)), [])}
            for observer, watched in ((every_step, per_step), (blocks, per_block)):
                for index, (reals, integers) in watched.items():
                    for vr in reals:
                        observer.start_time_series(index, vr, CosimVariableType.REAL)
                    for vr in integers:
                        observer.start_time_series(index, vr, CosimVariableType.INTEGER)
            manipulator = None
            if noise is not None:
                manipulator = CosimManipulator.create_override()
                execution.add_manipulator(manipulator)
            raw = _Raw(execution, every_step, blocks, manipulator)
            outcome, rows, steps = _loop(p, cp, raw, ctrl, plnt, noise, log, profile)
            if counters and steps > 0:
                values = (ctypes.c_int * len(counters))()
                with contextlib.suppress(FMUError):
                    _Samples(raw, raw.every_step, 1).latest_integers(plnt.index, plnt.refs(counters), steps, values)
                    link_counters = dict(zip(counters, values))
            if steps > 0 and report_reals:
                reals = np.zeros(len(report_reals))
                ints = (ctypes.c_int * len(report_ints))()
                with contextlib.suppress(FMUError):
                    tail = _Samples(raw, ctypes.cast(last.ptr(), ctypes.c_void_p), 1)
                    tail.latest_reals(ctrl.index, ctrl.refs(report_reals), steps, reals.ctypes.data)
                    tail.latest_integers(ctrl.index, ctrl.refs(report_ints), steps, ints)
                    report = controller_report(reals, list(ints), p.n_lines)
        except KeyboardInterrupt:
            outcome = Outcome(status="interrupted", message="interrupted before stepping")
        except FMUError as exc:
            outcome = Outcome(status="error", message=str(exc))
        finally:
            with contextlib.suppress(Exception):
                execution.stop()
            del execution          # frees the slaves (and ends the hardware adapter's session)
        return cp.result(outcome, log, rows, steps, "jacobi", link_counters=link_counters, report=report)


def _loop(p: Plan, cp: Campaign, raw: "_Raw", ctrl: Slave, plnt: Slave, noise, log: Log, profile: bool):
    """Step until the end; returns (outcome, log rows written, steps taken)."""
    h, n_steps = p.step_s, p.n_steps
    samples = _Samples(raw, raw.blocks, BLOCK_STEPS + 1)
    now = _Samples(raw, raw.every_step, 1)
    plant_refs = plnt.refs(PLANT_OUTPUTS)
    # the channels in use only, read at every step (the noise writes 0 to the others)
    sensor_refs = plnt.refs(vector("sensorAccel", noise.channels)) if noise is not None else []
    force_refs = ctrl.refs(p.controller_logged)          # the leg forces (and a sweep's clock after them)
    status_refs = ctrl.refs(CONTROLLER_STATUS)
    record_refs = ctrl.refs(record_variables(p.n_lines))
    input_vr = _uint_array(ctrl.refs(CONTROLLER_INPUTS))
    status = (ctypes.c_int * len(CONTROLLER_STATUS))()
    sensor_now = (ctypes.c_double * MAX_SENSORS)()  # plant's sensorAccel at t_k (zero at t_0: at rest, no force)
    noisy = (ctypes.c_double * MAX_SENSORS)()       # what the controller is given at t_k
    noisy_np = np.frombuffer(noisy, dtype=np.float64)
    sensor_address, noisy_address = ctypes.addressof(sensor_now), ctypes.addressof(noisy)
    ex, man = raw.execution, raw.manipulator
    step, set_real = raw.step, raw.set_real
    cols_plant = slice(LOG_COLUMNS["platformAccel"].start, LOG_COLUMNS["sensorAccel"].stop)
    cols_input, cols_force = LOG_COLUMNS["controllerInput"], slice(LOG_COLUMNS["legForce"].start, p.log_width)
    flushed = 0

    def flush(upto: int) -> None:
        """Log rows flushed+1 .. upto from the observer (row 0 is the initial state), chunk by chunk."""
        nonlocal flushed
        while flushed < upto:
            first = flushed + 1
            chunk, j = log.chunk(first)
            count = min(upto - flushed, BLOCK_STEPS, len(chunk) - j)
            samples.reals(plnt.index, plant_refs, first, count, chunk[j:j + count, cols_plant])
            samples.reals(ctrl.index, force_refs, first, count, chunk[j:j + count, cols_force])
            flushed += count

    def acquired(index: int, state: int) -> None:      # reported at t_k (k: steps taken)
        flush(k)
        values = np.zeros((1, len(record_refs)))
        samples.reals(ctrl.index, record_refs, k, 1, values)
        cp.record(k, index, state, values[0], log.rows, 1)

    # the configuration tick (at initialisation) leaves iteration 0, state 0 (configured) and no
    # acquisition, as the fmpy master reads them
    watch = StatusWatch([0, 0, 0], cp.events, acquired, p.states)
    outcome = Outcome(status="time-limit",
                      message=f"reached stop_time_s = {p.scenario.simulation.stop_time_s:g} s (libcosim, Jacobi)")
    step_time = 0.0
    perf = time.perf_counter
    k = 0
    cp.started()
    try:
        while k < n_steps:
            t = k * h
            if noise is not None:
                noise.apply(sensor_now, noisy)
                chunk, j = log.chunk(k)
                chunk[j, cols_input] = noisy_np
                if set_real(man, ctrl.index, input_vr, MAX_SENSORS, noisy_address) != 0:
                    raise FMUError("controller", "libcosim override of sensorAccel", time_s=t)
            if profile:
                t0 = perf()
                st = step(ex, 1)
                step_time += perf() - t0
            else:
                st = step(ex, 1)
            if st != 0:
                raise FMUError("libcosim", "cosim_execution_step", time_s=t, reasons=[_last_error()])
            if k == 0:
                _check_initial_outputs(samples, plnt.index, plant_refs)
                chunk, j = log.chunk(0)          # row 0: the controller's configuration tick (a sweep's clock at t_0)
                samples.reals(ctrl.index, force_refs, 0, 1, chunk[0:1, cols_force])
            k += 1
            if noise is not None:
                now.latest_reals(plnt.index, sensor_refs, k, sensor_address)
            now.latest_integers(ctrl.index, status_refs, k, status)
            if status[:] != watch.last:
                ended = watch.changed(status, k * h)
                if ended is not None:
                    outcome = ended
                    break
            if k - flushed >= BLOCK_STEPS:
                flush(k)
    except KeyboardInterrupt:
        outcome = Outcome(status="interrupted", message="interrupted by the user")
    except FMUError as exc:
        outcome = Outcome(status="error", message=str(exc))
    rows = k + 1 if outcome.status not in ("error", "interrupted") else k
    with contextlib.suppress(Exception):
        flush(rows - 1)
    if noise is not None and rows == k + 1:
        chunk, j = log.chunk(k)
        chunk[j, cols_input] = noisy_np   # the last input the controller was given, as the fmpy master logs it
    outcome.fmu_time_s = {"libcosim.step": step_time} if profile else {}
    return outcome, rows, k


def _check_initial_outputs(samples: _Samples, plant_index: int, refs: list[int]) -> None:
    """The first sample's noise was applied to zeros: make sure the plant's outputs at t_0 were zero."""
    initial = np.zeros((1, len(refs)))
    samples.reals(plant_index, refs, 0, 1, initial)
    if np.any(initial != 0.0):
        raise FMUError("plant", "start", detail="the plant's outputs at t_0 are not zero; "
                       "the libcosim master assumes a start at rest")


def _last_error() -> str:
    from libcosimpy._internal import get_last_error_message
    try:
        return str(get_last_error_message())
    except Exception:        # pragma: no cover - diagnostics only
        return "(no message)"


# ---------------------------------------------------------------------------
# the two masters side by side


def with_coupling(scenario: Scenario, coupling: str) -> Scenario:
    """``scenario`` with ``[simulation] coupling`` replaced (``"jacobi"`` or ``"gauss-seidel"``)."""
    return dataclasses.replace(scenario, simulation=dataclasses.replace(scenario.simulation, coupling=coupling))


#: per-iteration numbers of summary.json that the comparison covers (besides every table row's values)
COMPARED_ENTRY_KEYS = ("max_amplitude_error_pct", "max_phase_error_deg", "true_max_amplitude_error_pct",
                       "true_max_phase_error_deg", "peak_leg_force_N")
COMPARED_ROW_KEYS = ("amplitude", "amplitude_error_pct", "phase_deg", "phase_error_deg", "true_amplitude",
                     "true_amplitude_error_pct", "true_phase_deg", "true_phase_error_deg")


def summary_differences(a: dict, b: dict) -> dict[str, float]:
    """Largest relative difference ``|a - b| / max(|a|, |b|)`` between two summary.json contents,
    per compared key, over every iteration (and every line and DOF of its table); also
    ``"iterations"``: 0 if both have the same iterations at the same times, else 1."""
    out = {k: 0.0 for k in COMPARED_ENTRY_KEYS + COMPARED_ROW_KEYS}
    ia, ib = a["iterations"], b["iterations"]
    same = len(ia) == len(ib) and all(x["iteration"] == y["iteration"] and x["time_s"] == y["time_s"]
                                      for x, y in zip(ia, ib))
    out["iterations"] = 0.0 if same else 1.0

    def rel(x, y) -> float:
        if x is None or y is None:
            return 0.0 if x is None and y is None else math.inf
        scale = max(abs(x), abs(y))
        return 0.0 if scale == 0 else abs(x - y) / scale

    for x, y in zip(ia, ib):
        for key in COMPARED_ENTRY_KEYS:
            out[key] = max(out[key], rel(x.get(key), y.get(key)))
        for rx, ry in zip(x["table"], y["table"]):
            for key in COMPARED_ROW_KEYS:
                if key in rx or key in ry:
                    out[key] = max(out[key], rel(rx.get(key), ry.get(key)))
    return out


def error_differences(a: dict, b: dict) -> list[dict[str, float]]:
    """Per iteration, the largest absolute difference between two summaries' per-line, per-DOF
    errors: ``amplitude_pct_points`` (percentage points) and ``phase_deg`` (deg), for the
    controller's measurement and for the true platform acceleration (``true_...``)."""
    out = []
    for x, y in zip(a["iterations"], b["iterations"]):
        d = {"iteration": x["iteration"]}
        for key, name in (("amplitude_error_pct", "amplitude_pct_points"), ("phase_error_deg", "phase_deg"),
                          ("true_amplitude_error_pct", "true_amplitude_pct_points"),
                          ("true_phase_error_deg", "true_phase_deg")):
            vals = [abs(rx[key] - ry[key]) for rx, ry in zip(x["table"], y["table"])
                    if rx.get(key) is not None and ry.get(key) is not None]
            d[name] = max(vals) if vals else 0.0
        out.append(d)
    return out


def compare_with_fmpy(scenario: Scenario, coupling: str = "jacobi") -> dict[str, Any]:
    """Run ``scenario`` under the fmpy master (with ``coupling``) and under libcosim; return both
    summaries (as summary.json holds them), their :func:`summary_differences` and both outcomes."""
    fmpy_run = fmpy_master.run_closed_loop(with_coupling(scenario, coupling))
    cosim_run = run_closed_loop(scenario)
    sa = report.summary(scenario, fmpy_run.records, fmpy_run.outcome, {"master": "fmpy", "coupling": coupling})
    sb = report.summary(scenario, cosim_run.records, cosim_run.outcome, cosim_run.run)
    return {"fmpy": sa, "libcosim": sb, "differences": summary_differences(sa, sb),
            "error_differences": error_differences(sa, sb),
            "outcomes": {"fmpy": fmpy_run.outcome, "libcosim": cosim_run.outcome},
            "series": {"fmpy": fmpy_run.series, "libcosim": cosim_run.series}}


def benchmark(name: str = "trial2") -> dict[str, Any]:
    """Time ``name``'s whole campaign under the fmpy master (the scenario's coupling) and under
    libcosim, one after the other in this process; wall times in s and their ratio."""
    sc = load(name)
    a = fmpy_master.run_closed_loop(sc)
    b = run_closed_loop(sc)
    return {"scenario": name, "simulated_time_s": a.outcome.simulated_time_s,
            "fmpy_wall_s": a.outcome.wall_time_s, "fmpy_coupling": sc.simulation.coupling,
            "libcosim_wall_s": b.outcome.wall_time_s, "libcosim_simulated_time_s": b.outcome.simulated_time_s,
            "ratio_libcosim_over_fmpy": b.outcome.wall_time_s / a.outcome.wall_time_s}


def format_benchmark(r: dict[str, Any]) -> str:
    return (f"{r['scenario']} campaign, {r['simulated_time_s']:.2f} s simulated: fmpy master "
            f"({r['fmpy_coupling']}) {r['fmpy_wall_s']:.2f} s wall, libcosim (Jacobi) {r['libcosim_wall_s']:.2f} s "
            f"wall; libcosim / fmpy = {r['ratio_libcosim_over_fmpy']:.2f}")
