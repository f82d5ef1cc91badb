"""Test oracle: the fmpy master's loop in Python, the reference the compiled stepping core is
checked against bit for bit (tests/test_core.py, tests/test_fmpy_master_sensors.py).

It makes the core's FMI calls (``fmus/core/stepping_core.c``) in the same order with the
same arguments, through ctypes on the same :class:`~mvp.cosim.instance.Instance` objects and
the same bus (:class:`mvp.cosim.stepping.Bus`), and applies the noise and ADC with
:meth:`mvp.noise.AccelerometerNoise.apply_at`, one step at a time. No product module imports
it: it is plugged into :func:`mvp.cosim.fmpy_master.run_closed_loop` through its ``stepper``
hook (:func:`python_steps` has the signature of :func:`mvp.cosim.stepping.step_with_core`).
It neither paces nor profiles (pacing changes when the core's steps run, never what they
compute; ``make bench`` profiles the core).

Gauss-Seidel, plant first (:func:`_gauss_seidel_steps`): the plant steps t_k -> t_k+1
holding F(t_k); the controller's tick at t_k+1 reads the accelerometers at t_k+1 (through
the noise) and writes F(t_k+1). Jacobi (:func:`_jacobi_steps`): both step from the outputs
at t_k. Before step k the bus is log row k.
"""
from __future__ import annotations

import ctypes
import functools

from mvp import contract
from mvp.cosim import fmpy_master
from mvp.cosim.campaign import LOG_COLUMNS, Campaign, Log, Plan, StatusWatch, record_variables
from mvp.cosim.instance import FMUError, Instance
from mvp.cosim.stepping import Bus
from mvp.records import Outcome

NO_ROLLBACK = ctypes.c_int(1)       # fmi2DoStep's noSetFMUStatePriorToCurrentPoint
_memmove = ctypes.memmove


def run_closed_loop(scenario, plant=None, **kw):
    """:func:`mvp.cosim.fmpy_master.run_closed_loop` stepped by this oracle (no pacing, no profile)."""
    if kw.get("realtime") is not None or kw.get("profile"):
        raise ValueError("the Python reference loop neither paces nor profiles: the stepping core does")
    return fmpy_master.run_closed_loop(scenario, plant, stepper=python_steps, **kw)


def _stage(inst: Instance, inputs, in_column: str, outputs, out_column: str, bus: Bus) -> tuple:
    """One FMU's call table: (instance, component, input refs, n inputs, input pointer, output
    refs, n outputs, output pointer, set_real, do_step, get_real); the pointers are the bus slices
    its inputs are read from and its outputs written to."""
    return (inst, inst.c, inst.refs(inputs, "input"), ctypes.c_size_t(len(inputs)), bus.pointer(in_column),
            inst.refs(outputs, "output"), ctypes.c_size_t(len(outputs)), bus.pointer(out_column),
            inst.set_real, inst.do_step, inst.get_real)


class _Stopped(Exception):
    """Raised out of a stepping function: ``steps`` completed, then ``cause``."""

    def __init__(self, steps: int, cause: BaseException):
        super().__init__(str(cause))
        self.steps, self.cause = steps, cause


def _gauss_seidel_steps(stages, noise_in, k0: int, k1: int, log_addr: int, bus_addr: int, row: int, h: float,
                        t_c, h_c, status_poll, last: list) -> int:
    """Steps k0 .. k1 - 1, Gauss-Seidel with the plant first. Returns the steps taken: k1, or
    fewer when the controller's status moved away from ``last``."""
    (p_inst, p_comp, p_in_vr, p_n_in, p_in_ptr, p_out_vr, p_n_out, p_out_ptr, p_set, p_do, p_get), \
        (c_inst, c_comp, c_in_vr, c_n_in, c_in_ptr, c_out_vr, c_n_out, c_out_ptr, c_set, c_do, c_get) = stages
    status, poll = status_poll[0], status_poll[1]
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


def _jacobi_steps(stages, noise_in, k0: int, k1: int, log_addr: int, bus_addr: int, row: int, h: float,
                  t_c, h_c, status_poll, last: list) -> int:
    """Steps k0 .. k1 - 1, Jacobi: both FMUs step from the outputs at t_k (the controller's tick at
    t_k+1 reads the sample of t_k: one sample of delay). As :func:`_gauss_seidel_steps`."""
    status, poll = status_poll[0], status_poll[1]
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


def python_steps(p: Plan, cp: Campaign, plant: Instance, ctrl: Instance, log: Log, profile: bool,
                 realtime: float | None):
    """Step until the end; returns (outcome, log rows written, steps taken, None): the
    ``stepper`` signature of :func:`mvp.cosim.stepping.step_with_core` (``profile`` and
    ``realtime`` are not this loop's: see :func:`run_closed_loop`)."""
    h, jacobi, noise = p.step_s, p.jacobi, cp.noise
    bus = Bus(p.log_width)
    # the controller reads the noisy copy, or (without noise) the plant's own slice; its one
    # fmi2GetReal reads the leg forces and a sweep's clock after them
    sensor_col, input_col = LOG_COLUMNS["sensorAccel"].start, LOG_COLUMNS["controllerInput"].start
    stages = [
        _stage(plant, contract.PLANT_INPUTS, "legForce", contract.PLANT_OUTPUTS, "platformAccel", bus),
        _stage(ctrl, contract.CONTROLLER_INPUTS, "controllerInput" if noise is not None else "sensorAccel",
               p.controller_logged, "legForce", bus),
    ]
    steps = _jacobi_steps if jacobi else _gauss_seidel_steps
    status_vr = ctrl.refs(contract.CONTROLLER_STATUS, "output")
    status = (ctypes.c_int * len(contract.CONTROLLER_STATUS))()
    n_status = ctypes.c_size_t(len(status))
    record_vr = ctrl.refs(record_variables(p.n_lines))

    # outputs at t_0 (the controller's configuration tick ran at initialisation)
    for inst, comp, _, _, _, out_vr, n_out, out_ptr, *_ in stages:
        inst.check(inst.get_real(comp, out_vr, n_out, out_ptr), "fmi2GetReal", 0.0)
    ctrl.check(ctrl.get_integer(ctrl.c, status_vr, n_status, status), "fmi2GetInteger", 0.0)
    if noise is not None and not jacobi:        # the controller's input at t_0 (read by no tick; logged)
        noise.apply_at(bus.c_array, sensor_col, bus.c_array, input_col)

    k = 0
    row_bytes, bus_addr = 8 * bus.width, bus.address
    ctrl_comp = ctrl.c
    record_buf = (ctypes.c_double * len(record_vr))()
    n_record = ctypes.c_size_t(len(record_vr))

    def acquired(index: int, state: int) -> None:      # reported by the tick at t_k (k: steps taken)
        ctrl.check(ctrl.get_real(ctrl_comp, record_vr, n_record, record_buf), "fmi2GetReal", k * h)
        cp.record(k, index, state, list(record_buf), log.rows, 1 if jacobi else 0)

    watch = StatusWatch(status, cp.events, acquired, p.states)
    outcome = Outcome(status="time-limit", message=f"reached stop_time_s = {p.scenario.simulation.stop_time_s:g} s")
    t_c, h_c = ctypes.c_double(0.0), ctypes.c_double(h)
    noise_in = functools.partial(noise.apply_at, bus.c_array, sensor_col, bus.c_array, input_col) if noise else None
    poll = (status, functools.partial(ctrl.get_integer, ctrl_comp, status_vr, n_status, status))
    cp.started()
    try:
        while k < p.n_steps:
            chunk, j = log.chunk(k)
            end = min(p.n_steps, k + len(chunk) - j)
            addr = chunk.ctypes.data - (k - j) * row_bytes    # row k of the log is at addr + k * row_bytes
            k = steps(stages, noise_in, k, end, addr, bus_addr, row_bytes, h, t_c, h_c, poll, watch.last)
            if status[:] != watch.last:
                ended = watch.changed(status, k * h)
                if ended is not None:
                    outcome = ended
                    break
    except _Stopped as stop:       # keep what was done; the outcome says why it stopped
        k = stop.steps
        if isinstance(stop.cause, KeyboardInterrupt):
            return Outcome(status="interrupted", message="interrupted by the user"), k, k, None
        if isinstance(stop.cause, FMUError):
            return Outcome(status="error", message=str(stop.cause)), k, k, None
        raise stop.cause from None
    except KeyboardInterrupt:      # between blocks (e.g. in an on_record callback)
        return Outcome(status="interrupted", message="interrupted by the user"), k, k, None
    except FMUError as exc:
        return Outcome(status="error", message=str(exc)), k, k, None
    chunk, j = log.chunk(k)                                 # row k = outputs at t_k
    _memmove(chunk.ctypes.data + j * row_bytes, bus_addr, row_bytes)
    return outcome, k + 1, k, None

