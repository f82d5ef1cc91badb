"""The co-simulation master: drives the plant FMU and the controller FMU through fmpy.

System. The controller's ``legForce[1..6]`` drive the plant's ``legForce[1..6]``,
and the plant's ``sensorAccel[1..MAX_SENSORS]`` (:data:`mvp.contract.MAX_SENSORS`; the
channels beyond the plant's ``nSensors`` read 0) reach the controller's
``sensorAccel[1..MAX_SENSORS]`` through the accelerometer noise and ADC model
(:mod:`mvp.noise`, on the channels in use; the others reach it as 0). Any FMU with
the plant's interface can be the plant (:func:`mvp.cosim.campaign.resolve_plant`:
the simplified model, the virtual prototype, the hardware adapter, or a path).
Everything around the loop (start values, the rig, records, the end of the run)
is the campaign core's (:mod:`mvp.cosim.campaign`); this module is the loop.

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

Two hot loops, the same steps. The **stepping core** (``loop="core"``,
:mod:`mvp.cosim.core`, C in ``fmus/core``) runs blocks of steps in C with the
FMUs' own FMI functions and the pre-drawn noise, and returns to Python at every
change of the controller's status, at every FMI error, and at least every
:data:`mvp.cosim.core.BLOCK_STEPS` steps (so Ctrl-C stops a run within a
block); the master keeps the orchestration (status watch, records, outcome).
The **Python loop** (``loop="python"``) is the reference the core is tested
against bit for bit: it calls the same FMI functions through ctypes
(:class:`mvp.cosim.instance.Instance`), one step function per coupling
(:func:`_gauss_seidel_steps`, :func:`_jacobi_steps`); profiling
(``profile=True``, for ``make bench``) wraps its FMI calls with timers.
``loop="auto"`` (the default) takes the core unless profiling or the core's
library is missing (``make fmus`` builds it).

Real time. ``realtime=<factor>`` (or the environment variable ``MVP_REALTIME``)
paces the core at ``factor`` simulated seconds per wall second with absolute
deadlines; a late step is never dropped, the steps after it run back to back
until the schedule is met again (:data:`mvp.cosim.core.MISSED_DEADLINE_POLICY`).
Through a rig in real-time mode the rig's clock paces the loop and the core
only measures against it. Either way the timing log (lateness histogram, late
steps, missed deadlines, the worst stall) is the run's ``timing`` entry
(summary.json).
"""
from __future__ import annotations

import ctypes
import functools
import os
import sys
import time
from typing import Callable

from mvp import contract
from mvp.cosim import core as stepping_core
from mvp.cosim.campaign import (LOG_COLUMNS, LOG_WIDTH, Campaign, Log, Plan, PlantChoice, RunResult, StatusWatch,
                                 record_variables)
from mvp.cosim.campaign import plan as make_plan
from mvp.cosim.instance import FMUError, Instance
from mvp.records import IterationRecord, Outcome
from mvp.scenario import Scenario

__all__ = ["run_closed_loop", "LOOPS"]

#: the hot loops ``run_closed_loop(loop=...)`` offers
LOOPS = ("auto", "core", "python")
#: which loop the last run used ("core" or "python"; for the benchmark and the tests)
last_loop: str | None = None

NO_ROLLBACK = ctypes.c_int(1)       # fmi2DoStep's noSetFMUStatePriorToCurrentPoint
_memmove = ctypes.memmove


class _Bus:
    """One float64 array laid out like a log row (:data:`LOG_COLUMNS`); the FMUs read from and
    write to its slices directly."""

    def __init__(self):
        self.c_array = (ctypes.c_double * LOG_WIDTH)()
        self.address = ctypes.addressof(self.c_array)

    def pointer(self, column: str):
        return ctypes.cast(self.address + 8 * LOG_COLUMNS[column].start, ctypes.POINTER(ctypes.c_double))


def _stage(inst: Instance, inputs: list[str], in_column: str, outputs: list[str], out_column: str,
           bus: _Bus) -> tuple:
    """One FMU's call table for the hot loop: (instance, component, input refs, n inputs, input
    pointer, output refs, n outputs, output pointer, set_real, do_step, get_real); the pointers
    are the bus slices its inputs are read from and its outputs written to."""
    return (inst, inst.c, inst.refs(inputs, "input"), ctypes.c_size_t(len(inputs)), bus.pointer(in_column),
            inst.refs(outputs, "output"), ctypes.c_size_t(len(outputs)), bus.pointer(out_column),
            inst.set_real, inst.do_step, inst.get_real)


class _Stopped(Exception):
    """Raised out of a stepping function: ``steps`` completed, then ``cause``."""

    def __init__(self, steps: int, cause: BaseException):
        super().__init__(str(cause))
        self.steps, self.cause = steps, cause


def _gauss_seidel_steps(stages, noise_in, k0: int, k1: int, log_addr: int, bus_addr: int, h: float,
                        t_c, h_c, status_poll, last: list) -> int:
    """Steps k0 .. k1 - 1, Gauss-Seidel with the plant first: the plant steps t_k -> t_k+1 holding
    F(t_k); the controller's tick at t_k+1 then reads the accelerometers at t_k+1 (through the
    noise, ``noise_in()``) and writes F(t_k+1). Before step k the bus is log row k. Returns the
    steps taken: k1, or fewer when the controller's status moved away from ``last``."""
    (p_inst, p_comp, p_in_vr, p_n_in, p_in_ptr, p_out_vr, p_n_out, p_out_ptr, p_set, p_do, p_get), \
        (c_inst, c_comp, c_in_vr, c_n_in, c_in_ptr, c_out_vr, c_n_out, c_out_ptr, c_set, c_do, c_get) = stages
    row, status, poll = 8 * LOG_WIDTH, status_poll[0], status_poll[1]
    k = k0
    try:
        for k in range(k0, k1):
            t = k * h
            t_c.value = t
            _memmove(log_addr + k * row, bus_addr, row)                            # log[k] = bus
            st = p_set(p_comp, p_in_vr, p_n_in, p_in_ptr)
            if st > 1:
                p_inst.check(st, "fmi2SetReal", t)
            st = p_do(p_comp, t_c, h_c, NO_ROLLBACK)
            if st > 1:
                p_inst.check(st, "fmi2DoStep", t)
            st = p_get(p_comp, p_out_vr, p_n_out, p_out_ptr)
            if st > 1:
                p_inst.check(st, "fmi2GetReal", t + h)
            if noise_in is not None:
                noise_in()
            st = c_set(c_comp, c_in_vr, c_n_in, c_in_ptr)
            if st > 1:
                c_inst.check(st, "fmi2SetReal", t)
            st = c_do(c_comp, t_c, h_c, NO_ROLLBACK)
            if st > 1:
                c_inst.check(st, "fmi2DoStep", t)
            st = c_get(c_comp, c_out_vr, c_n_out, c_out_ptr)
            if st > 1:
                c_inst.check(st, "fmi2GetReal", t + h)
            st = poll()
            if st > 1:
                c_inst.check(st, "fmi2GetInteger", t + h)
            if status[:] != last:
                return k + 1
    except BaseException as exc:         # an FMU error or an interruption in step k
        raise _Stopped(k, exc) from exc
    return k1


def _jacobi_steps(stages, noise_in, k0: int, k1: int, log_addr: int, bus_addr: int, h: float,
                  t_c, h_c, status_poll, last: list) -> int:
    """Steps k0 .. k1 - 1, Jacobi: both FMUs step from the outputs at t_k (the controller's tick at
    t_k+1 reads the sample of t_k: one sample of delay). As :func:`_gauss_seidel_steps`."""
    row, status, poll = 8 * LOG_WIDTH, status_poll[0], status_poll[1]
    k = k0
    try:
        for k in range(k0, k1):
            t = k * h
            t_c.value = t
            if noise_in is not None:
                noise_in()
            _memmove(log_addr + k * row, bus_addr, row)                            # log[k] = bus
            for inst, comp, in_vr, n_in, in_ptr, _, _, _, set_real, _, _ in stages:
                st = set_real(comp, in_vr, n_in, in_ptr)
                if st > 1:
                    inst.check(st, "fmi2SetReal", t)
            for inst, comp, _, _, _, _, _, _, _, do_step, _ in stages:
                st = do_step(comp, t_c, h_c, NO_ROLLBACK)
                if st > 1:
                    inst.check(st, "fmi2DoStep", t)
            for inst, comp, _, _, _, out_vr, n_out, out_ptr, _, _, get_real in stages:
                st = get_real(comp, out_vr, n_out, out_ptr)
                if st > 1:
                    inst.check(st, "fmi2GetReal", t + h)
            st = poll()
            if st > 1:
                stages[1][0].check(st, "fmi2GetInteger", t + h)
            if status[:] != last:
                return k + 1
    except BaseException as exc:         # an FMU error or an interruption in step k
        raise _Stopped(k, exc) from exc
    return k1


def _timed(f, totals: dict, key: str):
    """``f`` with its wall time added to ``totals[key]`` (profiling wraps calls; the loop stays one)."""
    perf = time.perf_counter

    def call(*args):
        t0 = perf()
        st = f(*args)
        totals[key] += perf() - t0
        return st
    return call


def run_closed_loop(scenario: Scenario, plant: PlantChoice | None = None, *,
                    on_record: Callable[[IterationRecord], None] | None = None,
                    on_start: Callable[[], None] | None = None, profile: bool = False,
                    plan: Plan | None = None, context=None, loop: str = "auto",
                    realtime: float | None = None) -> RunResult:
    """Run ``scenario``'s campaign: plant FMU + controller FMU + noise, until the controller's
    state is terminal, the time limit, or an FMU error. ``on_record`` is called after every
    completed acquisition (e.g. to rewrite summary.json and print a progress line), ``on_start``
    once when stepping begins. ``profile`` measures the FMI calls' wall time (for the benchmark):
    ``outcome.fmu_time_s`` per FMU's doStep, ``outcome.exchange_time_s`` for get/set. ``context``
    replaces the rig emulator behind a hardware adapter (it yields the adapter's start values).
    A KeyboardInterrupt (Ctrl-C, or SIGTERM through the CLI) ends the loop as "interrupted".

    ``loop``: "core" (the compiled stepping core), "python" (the reference loop), or "auto" (the
    core, unless ``profile`` or the core is not built). ``realtime``: pace the core at this many
    simulated seconds per wall second (default: the environment's ``MVP_REALTIME``, else not
    paced); the run's ``timing`` then holds the timing log."""
    global last_loop
    if loop not in LOOPS:
        raise ValueError(f"loop must be one of {', '.join(LOOPS)}, not {loop!r}")
    explicit = realtime is not None
    realtime = _realtime_factor(realtime)
    p = plan or make_plan(scenario, plant)
    coupling = "jacobi" if p.jacobi else "gauss-seidel (plant first)"
    use_core = loop == "core" or (loop == "auto" and not profile and stepping_core.available())
    if use_core:
        stepping_core.library()              # CoreUnavailable with the reason, before anything starts
    elif explicit:
        raise ValueError("real-time pacing needs the stepping core (loop='core' or 'auto'; `make fmus` builds it)")
    else:
        realtime = None                      # MVP_REALTIME paces the core only
    last_loop = "core" if use_core else "python"
    with Campaign(p, "fmpy", on_record=on_record, on_start=on_start, context=context) as cp:
        instances: dict[str, Instance] = {}
        log = Log(LOG_WIDTH)
        timing = None
        try:
            instances["controller"] = Instance("controller", p.controller_fmu, cp.controller_values)
            instances["plant"] = Instance("plant", p.plant.fmu, cp.plant_values)
            if use_core:
                outcome, rows, steps, timing = _core_loop(p, cp, instances["plant"], instances["controller"], log,
                                                          profile, realtime)
            else:
                outcome, rows, steps = _loop(p, cp, instances["plant"], instances["controller"], log, profile)
        except KeyboardInterrupt:
            outcome, rows, steps = Outcome(status="interrupted", message="interrupted before stepping"), 0, 0
        except FMUError as exc:
            outcome, rows, steps = Outcome(status="error", message=str(exc)), 0, 0
        try:
            result = cp.result(outcome, log, rows, steps, coupling, instances.get("plant"), timing=timing,
                               controller=instances.get("controller"))
        finally:
            for inst in instances.values():
                inst.close()           # the adapter says BYE: the rig ramps down and ends the session
        if p.plant.rig:
            _add_rig_stats(result, cp.plant_values, cp.rig_sessions)
        return result


def _add_rig_stats(result: RunResult, adapter_values: dict, sessions: int = 1) -> None:
    """The rig emulator's own counters (and, from the C emulator, its clock's lateness histogram)
    as the run's ``rig`` entry, once the session has ended (an emulator this process started)."""
    from mvp.rig.process import rig_for_port
    rig = rig_for_port(adapter_values.get("rigPort", 0))
    if rig is None:
        return
    stats = rig.stats_after_sessions(sessions)
    if stats:
        result.run["rig"] = {"engine": stats.get("engine", "python"), **stats}


def _realtime_factor(realtime: float | None) -> float | None:
    """The pacing factor: ``realtime``, else ``MVP_REALTIME`` from the environment, else None."""
    if realtime is None:
        text = os.environ.get("MVP_REALTIME", "").strip()
        if not text:
            return None
        try:
            realtime = float(text)
        except ValueError:
            raise ValueError(f"MVP_REALTIME must be a positive number (simulated s per wall s), not {text!r}") from None
    realtime = float(realtime)
    if not (realtime > 0 and realtime < float("inf")):
        raise ValueError(f"the real-time factor must be a positive finite number, not {realtime!r}")
    return realtime


def _rig_clock_factor(p: Plan, cp: Campaign) -> float | None:
    """The rig's clock factor when the plant is a rig in real-time mode (its clock paces the loop)."""
    if not p.plant.rig or int(cp.plant_values.get("mode", 0)) != 1:
        return None
    from mvp.rig.settings import rig_settings
    try:
        return float(rig_settings(p.scenario)["realtime_factor"])
    except (ValueError, KeyError, TypeError):
        return 1.0


def _loop(p: Plan, cp: Campaign, plant: Instance, ctrl: Instance, log: Log, profile: bool):
    """Step until the end; returns (outcome, log rows written, steps taken)."""
    h, jacobi, noise = p.step_s, p.jacobi, cp.noise
    bus = _Bus()
    V = contract.vector
    # the controller reads the noisy copy, or (without noise) the plant's own slice
    sensor_col, input_col = LOG_COLUMNS["sensorAccel"].start, LOG_COLUMNS["controllerInput"].start
    sensors = V(contract.SENSOR_ACCEL, contract.MAX_SENSORS)          # every channel, in use or not
    stages = [
        _stage(plant, V(contract.LEG_FORCE, 6), "legForce", V(contract.PLATFORM_ACCEL, 6) + sensors,
               "platformAccel", bus),
        _stage(ctrl, sensors, "controllerInput" if noise is not None else "sensorAccel",
               V(contract.LEG_FORCE, 6), "legForce", bus),
    ]
    fmu_time = {"plant": 0.0, "controller": 0.0}
    exchange = {"exchange": 0.0}
    if profile:
        stages = [(*s[:8], _timed(s[8], exchange, "exchange"), _timed(s[9], fmu_time, s[0].name),
                   _timed(s[10], exchange, "exchange")) for s in stages]
    steps = _jacobi_steps if jacobi else _gauss_seidel_steps
    status_vr = ctrl.refs(list(contract.CONTROLLER_STATUS), "output")
    status = (ctypes.c_int * len(contract.CONTROLLER_STATUS))()
    n_status = ctypes.c_size_t(len(status))
    get_int = _timed(ctrl.get_integer, exchange, "exchange") if profile else ctrl.get_integer
    record_vr = ctrl.refs(record_variables(p.n_lines))

    # outputs at t_0 (the controller's configuration tick ran at initialisation)
    for inst, comp, _, _, _, out_vr, n_out, out_ptr, *_ in stages:
        inst.check(inst.get_real(comp, out_vr, n_out, out_ptr), "fmi2GetReal", 0.0)
    ctrl.check(ctrl.get_integer(ctrl.c, status_vr, n_status, status), "fmi2GetInteger", 0.0)
    if noise is not None and not jacobi:        # the controller's input at t_0 (read by no tick; logged)
        noise.apply_at(bus.c_array, sensor_col, bus.c_array, input_col)

    k = 0
    row_bytes, bus_addr = 8 * LOG_WIDTH, bus.address
    ctrl_comp = ctrl.c
    record_buf = (ctypes.c_double * len(record_vr))()
    n_record = ctypes.c_size_t(len(record_vr))

    def acquired(index: int, state: int) -> None:      # reported by the tick at t_k (k: steps taken)
        ctrl.check(ctrl.get_real(ctrl_comp, record_vr, n_record, record_buf), "fmi2GetReal", k * h)
        cp.record(k, index, state, list(record_buf), log.rows, 1 if jacobi else 0)

    watch = StatusWatch(status, cp.events, acquired)
    outcome = Outcome(status="time-limit", message=f"reached stop_time_s = {p.scenario.simulation.stop_time_s:g} s")
    t_c, h_c = ctypes.c_double(0.0), ctypes.c_double(h)
    noise_in = functools.partial(noise.apply_at, bus.c_array, sensor_col, bus.c_array, input_col) if noise else None
    poll = (status, functools.partial(get_int, ctrl_comp, status_vr, n_status, status))
    cp.started()
    try:
        while k < p.n_steps:
            chunk, j = log.chunk(k)
            end = min(p.n_steps, k + len(chunk) - j)
            addr = chunk.ctypes.data - (k - j) * row_bytes    # row k of the log is at addr + k * row_bytes
            k = steps(stages, noise_in, k, end, addr, bus_addr, h, t_c, h_c, poll, watch.last)
            if status[:] != watch.last:
                ended = watch.changed(status, k * h)
                if ended is not None:
                    outcome = ended
                    break
    except _Stopped as stop:       # keep what was done; the outcome says why it stopped
        k = stop.steps
        if isinstance(stop.cause, KeyboardInterrupt):
            return Outcome(status="interrupted", message="interrupted by the user"), k, k
        if isinstance(stop.cause, FMUError):
            return Outcome(status="error", message=str(stop.cause)), k, k
        raise stop.cause from None
    except KeyboardInterrupt:      # between blocks (e.g. in an on_record callback)
        return Outcome(status="interrupted", message="interrupted by the user"), k, k
    except FMUError as exc:
        return Outcome(status="error", message=str(exc)), k, k
    chunk, j = log.chunk(k)                                 # row k = outputs at t_k
    _memmove(chunk.ctypes.data + j * row_bytes, bus_addr, row_bytes)
    if profile:
        outcome.fmu_time_s = dict(fmu_time)
        outcome.exchange_time_s = exchange["exchange"]
    return outcome, k + 1, k


def _core_loop(p: Plan, cp: Campaign, plant: Instance, ctrl: Instance, log: Log, profile: bool,
               realtime: float | None):
    """The loop of :func:`_loop`, stepped by the compiled core in blocks; returns (outcome, log
    rows written, steps taken, timing log or None). Same calls, same order, same noise, so the
    same bits; what happens between blocks (status changes, records, the end) is the Python
    loop's."""
    h, jacobi, noise = p.step_s, p.jacobi, cp.noise
    bus = _Bus()
    V = contract.vector
    col = {name: sl.start for name, sl in LOG_COLUMNS.items()}
    sensor_col, input_col = col["sensorAccel"], col["controllerInput"]
    sensors = V(contract.SENSOR_ACCEL, contract.MAX_SENSORS)          # every channel, in use or not
    plant_stage = (plant, plant.refs(V(contract.LEG_FORCE, 6), "input"), col["legForce"],
                   plant.refs(V(contract.PLATFORM_ACCEL, 6) + sensors, "output"), col["platformAccel"])
    ctrl_stage = (ctrl, ctrl.refs(sensors, "input"),
                  input_col if noise is not None else sensor_col,
                  ctrl.refs(V(contract.LEG_FORCE, 6), "output"), col["legForce"])
    status_vr = ctrl.refs(list(contract.CONTROLLER_STATUS), "output")
    status = (ctypes.c_int * len(contract.CONTROLLER_STATUS))()
    n_status = ctypes.c_size_t(len(status))
    record_vr = ctrl.refs(record_variables(p.n_lines))

    # outputs at t_0 (the controller's configuration tick ran at initialisation), as _loop
    for inst, _, _, out_vr, out_col in (plant_stage, ctrl_stage):
        out_ptr = ctypes.cast(bus.address + 8 * out_col, ctypes.POINTER(ctypes.c_double))
        inst.check(inst.get_real(inst.c, out_vr, ctypes.c_size_t(len(out_vr)), out_ptr), "fmi2GetReal", 0.0)
    ctrl.check(ctrl.get_integer(ctrl.c, status_vr, n_status, status), "fmi2GetInteger", 0.0)
    if noise is not None and not jacobi:        # the controller's input at t_0 (read by no tick; logged)
        noise.apply_at(bus.c_array, sensor_col, bus.c_array, input_col)

    rig_factor = _rig_clock_factor(p, cp)
    deadline = None
    if realtime is not None:
        pace, factor = stepping_core.PACE_SLEEP, realtime
    elif rig_factor is not None:          # the rig's clock paces: measure against it, the lead is the deadline
        pace, factor = stepping_core.PACE_MEASURE, rig_factor
        deadline = int(cp.plant_values.get("commandLeadSamples", 0)) * h / rig_factor or None
    else:
        pace, factor = stepping_core.PACE_OFF, 1.0
    core = stepping_core.SteppingCore(bus.c_array, LOG_WIDTH, plant_stage, ctrl_stage, jacobi=jacobi, h=h,
                                      status=status, status_vr=status_vr, noise=noise, sensor_col=sensor_col,
                                      input_col=input_col, pace=pace, realtime_factor=factor, deadline_s=deadline,
                                      profile=profile, steps=p.n_steps)
    k = 0
    row_bytes, bus_addr = 8 * LOG_WIDTH, bus.address
    ctrl_comp = ctrl.c
    record_buf = (ctypes.c_double * len(record_vr))()
    n_record = ctypes.c_size_t(len(record_vr))

    def acquired(index: int, state: int) -> None:      # reported by the tick at t_k (k: steps taken)
        k_event, values = handling.current
        cp.record(k_event, index, state, values, log.rows, 1 if jacobi else 0)

    def advance(k0: int, last) -> tuple[int, BaseException | None]:
        """One block from step k0 (to the chunk's end, the time limit or BLOCK_STEPS); returns the next
        step and None, or the failing step and the error the Python loop would raise there."""
        chunk, j = log.chunk(k0)
        end = min(p.n_steps, k0 + len(chunk) - j, k0 + block)
        k1 = core.run(k0, end, chunk.ctypes.data + j * row_bytes, last)
        if core.stop == stepping_core.STOP_FMI_ERROR:
            stage, call, st, kf = core.failure()
            inst = plant if stage == 0 else ctrl
            t = kf * h
            try:
                inst.check(st, call, t + h if call in ("fmi2GetReal", "fmi2GetInteger") else t)
            except FMUError as exc:
                return kf, exc
            return kf, FMUError(inst.name, call, str(st), t)         # pragma: no cover - check raised
        if core.stop == stepping_core.STOP_NOT_FINITE:              # as Python's round() in AccelerometerNoise
            kf = core.c.stop_step
            if core.c.stop_status == 0:
                return kf, ValueError("cannot convert float NaN to integer")
            return kf, OverflowError("cannot convert float infinity to integer")
        return k1, None

    watch = StatusWatch(status, cp.events, acquired)
    outcome = Outcome(status="time-limit", message=f"reached stop_time_s = {p.scenario.simulation.stop_time_s:g} s")
    block = stepping_core.BLOCK_STEPS
    handling = _Handling(watch.changed, noise)
    overlap = pace != stepping_core.PACE_OFF
    last = list(watch.last)
    restore_scheduling = _realtime_scheduling() if pace != stepping_core.PACE_OFF else None
    switch_interval = sys.getswitchinterval()
    if overlap:       # the stepping thread gets the GIL back within 0.5 ms of a block's end, not 5 ms
        sys.setswitchinterval(min(switch_interval, 5e-4))
    cp.started()
    try:
        try:
            while k < p.n_steps:
                k, err = advance(k, last)
                if err is not None:
                    handling.drain()               # the records before the error come first
                    raise err
                handling.check()                   # a callback that raised ends the run where it did
                if status[:] == last:
                    continue
                snap = (ctypes.c_int * len(status))(*status)
                values = None
                if snap[2] != last[2]:      # the measurement, read before any further step (as _loop)
                    ctrl.check(ctrl.get_real(ctrl_comp, record_vr, n_record, record_buf), "fmi2GetReal", k * h)
                    values = list(record_buf)
                last = list(snap)
                if overlap and snap[1] not in contract.TERMINAL_STATES and k < p.n_steps:
                    # Paced, or paced by a real-time rig, and the campaign goes on: the status change
                    # (the record: the master's phasors, on_record, summary.json) is handled by a
                    # thread, in order, while the core steps on (in C, without the GIL), so that the
                    # loop does not stall for it. Unpaced, it is handled here, before the next step,
                    # exactly as the Python loop does (a callback's effect, e.g. on a rig, comes at
                    # the same step).
                    handling.submit(snap, k * h, k, values)
                else:
                    handling.drain()
                    ended = handling.now(snap, k * h, k, values)
                    if ended is not None:
                        outcome = ended
                        break
            handling.drain()
        except KeyboardInterrupt:      # in a block (seen when it returns), between blocks, in a callback
            handling.stop()
            k = handling.failed_at if handling.failed_at is not None else k
            return Outcome(status="interrupted", message="interrupted by the user"), k, k, core.timing()
        except FMUError as exc:
            handling.stop()
            k = handling.failed_at if handling.failed_at is not None else k
            return Outcome(status="error", message=str(exc)), k, k, core.timing()
        except BaseException:
            handling.stop()
            raise
        finally:
            handling.stop()
        chunk, j = log.chunk(k)                                 # row k = outputs at t_k
        _memmove(chunk.ctypes.data + j * row_bytes, bus_addr, row_bytes)
        if profile:
            outcome.fmu_time_s, outcome.exchange_time_s = core.profile_times()
        return outcome, k + 1, k, core.timing()
    finally:
        sys.setswitchinterval(switch_interval)
        if restore_scheduling is not None:
            restore_scheduling()
        core.close()


def _realtime_scheduling():
    """With ``MVP_RT_PRIORITY=<1..99>`` in the environment, run the stepping thread (only that one:
    the status changes are handled at the normal priority) under SCHED_FIFO at that priority while
    a paced or rig-paced loop steps, as a rig computer would; returns the function that restores
    the previous policy, or None. Off by default: a real-time thread takes the CPU from everything
    else on the machine (the kernel keeps 5 % for the rest, sched_rt_runtime_us)."""
    text = os.environ.get("MVP_RT_PRIORITY", "").strip()
    if not text or not hasattr(os, "sched_setscheduler"):
        return None
    try:
        priority = int(text)
        if not 1 <= priority <= 99:
            raise ValueError
    except ValueError:
        raise ValueError(f"MVP_RT_PRIORITY must be an integer from 1 to 99, not {text!r}") from None
    policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except OSError as exc:
        print(f"mvp: warning: MVP_RT_PRIORITY={priority}: cannot run under SCHED_FIFO ({exc.strerror}); "
              f"running at the normal priority", file=sys.stderr)
        return None
    return lambda: os.sched_setscheduler(0, policy, param)





class _Handling:
    """The controller's status changes, handled in order by one thread while the core steps on
    (see :func:`_core_loop`).

    :meth:`submit` queues ``changed(status, time)`` (the StatusWatch: records, ``on_record``),
    which touches no FMU, only the log rows before the change and the campaign's records;
    :attr:`current` is the (step, controller measurement) of the change being handled.
    :meth:`check` (after every block) and :meth:`drain` (wait until all are handled) re-raise what
    a handling raised (an ``on_record`` that raises, or raises KeyboardInterrupt) and set
    :attr:`failed_at` to the step of that status change, where the Python loop's run would have
    ended (the steps stepped meanwhile are dropped, and so is the ADC's clip count of them).
    :meth:`now` handles one change in the calling thread (the end of the campaign)."""

    def __init__(self, changed, noise):
        import collections
        import threading
        self.changed, self.noise = changed, noise
        self.items: collections.deque = collections.deque()
        self.cv = threading.Condition()
        self.busy = False
        self.closing = False
        self.thread = None
        self.error: BaseException | None = None
        self.failed_at: int | None = None
        self.clipped_then = 0
        self.current: tuple[int, list | None] = (0, None)

    def submit(self, status, time_s: float, k: int, values) -> None:
        import threading
        clipped = self.noise.clipped if self.noise is not None else 0
        with self.cv:
            self.items.append((status, time_s, k, values, clipped))
            self.cv.notify()
        if self.thread is None:
            self.thread = threading.Thread(target=self._work, name="mvp-status-changes", daemon=True)
            self.thread.start()

    def _work(self) -> None:
        while True:
            with self.cv:
                while not self.items and not self.closing:
                    self.cv.wait()
                if not self.items:
                    return
                status, time_s, k, values, clipped = self.items.popleft()
                self.busy = True
            try:
                self.current = (k, values)
                self.changed(status, time_s)
            except BaseException as exc:          # re-raised in the master's thread
                with self.cv:
                    self.error, self.failed_at, self.clipped_then = exc, k, clipped
                    self.items.clear()
            finally:
                with self.cv:
                    self.busy = False
                    self.cv.notify_all()

    def check(self) -> None:
        if self.error is not None:
            error, self.error = self.error, None
            if self.noise is not None:
                self.noise.clipped = self.clipped_then
            raise error

    def drain(self) -> None:
        """Wait until every queued change is handled (a Ctrl-C meanwhile is raised afterwards)."""
        interrupted = False
        while True:
            try:
                with self.cv:
                    while (self.items or self.busy) and self.error is None:
                        self.cv.wait()
                break
            except KeyboardInterrupt:
                interrupted = True
        self.check()
        if interrupted:
            raise KeyboardInterrupt

    def now(self, status, time_s: float, k: int, values):
        self.current = (k, values)
        return self.changed(status, time_s)

    def stop(self) -> None:
        """Let the thread handle what is queued (the changes before a Ctrl-C keep their records) and
        end; waits for it."""
        thread, self.thread = self.thread, None
        if thread is None:
            return
        with self.cv:
            self.closing = True
            self.cv.notify_all()
        while thread.is_alive():
            try:
                thread.join()
            except KeyboardInterrupt:
                pass
