"""The fmpy master's loop: the compiled stepping core (:mod:`mvp.cosim.core`) driven in blocks.

:func:`step_with_core` is the one loop of :func:`mvp.cosim.fmpy_master.run_closed_loop`.
The core steps a block of the log in C with the FMUs' own FMI functions and the pre-drawn
noise, and returns to Python at every change of the controller's status, at every FMI error
and at least every :data:`mvp.cosim.core.BLOCK_STEPS` steps (so Ctrl-C stops a run within a
block); here, between blocks, the status watch, the records and the end of the run.

The bus. Every real signal the loop moves lives in one preallocated float64 array laid out
like a log row (:class:`Bus`, :data:`mvp.cosim.campaign.LOG_COLUMNS`): each FMU's
``fmi2GetReal`` writes straight into its slice and ``fmi2SetReal`` reads from its slice (a
connection without noise aliases the source slice, no copy), so a step allocates nothing and
logging is one row copy. The controller's one ``fmi2GetReal`` reads the leg forces and, for the
SweepController, its clock after them (:attr:`mvp.cosim.campaign.Plan.controller_logged`).

A stepper. ``run_closed_loop(stepper=...)`` takes any function with the signature of
:func:`step_with_core`: ``(plan, campaign, plant, controller, log, profile, realtime) ->
(outcome, log rows written, steps taken, timing log or None)``. The product has only this
one; the tests plug in their slow Python reference loop (``tests/oracles/python_loop.py``)
through it and compare the two bit for bit.
"""
from __future__ import annotations

import ctypes
import sys
from typing import Callable

from mvp import contract
from mvp.cosim import core as stepping_core
from mvp.cosim.campaign import LOG_COLUMNS, LOG_WIDTH, Campaign, Log, Plan, StatusWatch, record_variables
from mvp.cosim.operation import ENABLE_INPUT
from mvp.cosim.instance import FMUError, Instance
from mvp.cosim.realtime import StatusChanges, realtime_scheduling, rig_clock_factor
from mvp.records import Outcome

__all__ = ["Bus", "Stepper", "step_with_core"]

#: (plan, campaign, plant, controller, log, profile, realtime) -> (outcome, rows, steps, timing)
Stepper = Callable[[Plan, Campaign, Instance, Instance, Log, bool, "float | None"],
                   "tuple[Outcome, int, int, dict | None]"]


class Bus:
    """One float64 array laid out like a log row (:data:`LOG_COLUMNS`); the FMUs read from and
    write to its slices directly."""

    def __init__(self, width: int = LOG_WIDTH):
        self.width = width
        self.c_array = (ctypes.c_double * width)()
        self.address = ctypes.addressof(self.c_array)

    def pointer(self, column: str):
        """The address of ``column``'s first element, as a double pointer."""
        return ctypes.cast(self.address + 8 * LOG_COLUMNS[column].start, ctypes.POINTER(ctypes.c_double))


def step_with_core(p: Plan, cp: Campaign, plant: Instance, ctrl: Instance, log: Log, profile: bool,
                   realtime: float | None):
    """Step the campaign in the compiled core until the end; returns (outcome, log rows written,
    steps taken, timing log or None). Row k of the log is t_k: the plant's outputs at t_k, the
    controller's input at t_k (after noise) and the force held over [t_k, t_k+1). ``profile``:
    the core times every FMI call (``outcome.fmu_time_s``, ``outcome.exchange_time_s``);
    ``realtime``: pace at that many simulated seconds per wall second."""
    h, jacobi, noise = p.step_s, p.jacobi, cp.noise
    bus = Bus(p.log_width)
    col = {name: sl.start for name, sl in LOG_COLUMNS.items()}
    sensor_col, input_col = col["sensorAccel"], col["controllerInput"]
    # the controller reads the noisy copy, or (without noise) the plant's own slice; of the plant's
    # outputs, platformAccel and the channels in use (the bus holds the others' 0)
    plant_stage = (plant, plant.refs(contract.PLANT_INPUTS, "input"), col["legForce"],
                   plant.refs(contract.plant_outputs_read(p.n_sensors), "output"), col["platformAccel"])
    ctrl_stage = (ctrl, ctrl.refs(contract.CONTROLLER_INPUTS, "input"),
                  input_col if noise is not None else sensor_col,
                  ctrl.refs(p.controller_logged, "output"), col["legForce"])
    status_vr = ctrl.refs(contract.CONTROLLER_STATUS, "output")
    status = (ctypes.c_int * len(contract.CONTROLLER_STATUS))()
    n_status = ctypes.c_size_t(len(status))
    record_vr = ctrl.refs(record_variables(p.n_lines))

    # outputs at t_0 (the controller's configuration tick ran at initialisation)
    for inst, _, _, out_vr, out_col in (plant_stage, ctrl_stage):
        out_ptr = ctypes.cast(bus.address + 8 * out_col, ctypes.POINTER(ctypes.c_double))
        inst.check(inst.get_real(inst.c, out_vr, ctypes.c_size_t(len(out_vr)), out_ptr), "fmi2GetReal", 0.0)
    ctrl.check(ctrl.get_integer(ctrl.c, status_vr, n_status, status), "fmi2GetInteger", 0.0)
    if noise is not None and not jacobi:        # the controller's input at t_0 (read by no tick; logged)
        noise.apply_at(bus.c_array, sensor_col, bus.c_array, input_col)

    rig_factor = rig_clock_factor(p, cp.plant_values)
    deadline = None
    if realtime is not None:
        pace, factor = stepping_core.PACE_SLEEP, realtime
    elif rig_factor is not None:          # the rig's clock paces: measure against it, the lead is the deadline
        pace, factor = stepping_core.PACE_MEASURE, rig_factor
        deadline = int(cp.plant_values.get("commandLeadSamples", 0)) * h / rig_factor or None
    else:
        pace, factor = stepping_core.PACE_OFF, 1.0
    core = stepping_core.SteppingCore(bus.c_array, bus.width, plant_stage, ctrl_stage, jacobi=jacobi, h=h,
                                      status=status, status_vr=status_vr, noise=noise, sensor_col=sensor_col,
                                      input_col=input_col, pace=pace, realtime_factor=factor, deadline_s=deadline,
                                      profile=profile, steps=p.n_steps)
    k = 0
    row_bytes, bus_addr = 8 * bus.width, bus.address
    ctrl_comp = ctrl.c
    record_buf = (ctypes.c_double * len(record_vr))()
    n_record = ctypes.c_size_t(len(record_vr))

    def acquired(index: int, state: int) -> None:      # reported by the tick at t_k (k: steps taken)
        k_event, values = handling.current
        cp.record(k_event, index, state, values, log.rows, 1 if jacobi else 0)

    def advance(k0: int, last) -> tuple[int, BaseException | None]:
        """One block from step k0 (to the chunk's end, the time limit or BLOCK_STEPS); returns the next
        step and None, or the failing step and the error to end the run with."""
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

    watch = StatusWatch(status, cp.events, acquired, p.states)
    outcome = Outcome(status="time-limit", message=f"reached stop_time_s = {p.scenario.simulation.stop_time_s:g} s")
    block = stepping_core.BLOCK_STEPS
    handling = StatusChanges(watch.changed, noise)
    overlap = pace != stepping_core.PACE_OFF
    follow_sweep = cp.follows_sweep        # a live view of a sweep: its frequency and last block, per block of steps
    last = list(watch.last)
    restore_scheduling = realtime_scheduling() if pace != stepping_core.PACE_OFF else None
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
                sweep = (dict(zip(contract.SWEEP_PROGRESS, ctrl.get_reals(list(contract.SWEEP_PROGRESS)).tolist()))
                         if follow_sweep else None)
                enable, stop = cp.between_blocks(k, status, sweep)     # the heartbeat; the operator's requests
                if enable is not None:
                    ctrl.set_reals({ENABLE_INPUT: enable}, k * h)
                if status[:] == last:
                    if stop:                       # an Abort's ramp-down is over
                        handling.drain()
                        outcome = cp.aborted_outcome(k)
                        break
                    continue
                snap = (ctypes.c_int * len(status))(*status)
                values = None
                if snap[2] != last[2]:      # the measurement, read before any further step
                    ctrl.check(ctrl.get_real(ctrl_comp, record_vr, n_record, record_buf), "fmi2GetReal", k * h)
                    values = list(record_buf)
                last = list(snap)
                if overlap and snap[1] not in p.states.terminal and k < p.n_steps:
                    # Paced, or paced by a real-time rig, and the campaign goes on: the status change
                    # (the record: the master's phasors, on_record, summary.json) is handled by a
                    # thread, in order, while the core steps on (in C, without the GIL), so that the
                    # loop does not stall for it. Unpaced, it is handled here, before the next step
                    # (a callback's effect, e.g. on a rig, comes at the same step).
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
        ctypes.memmove(chunk.ctypes.data + j * row_bytes, bus_addr, row_bytes)
        outcome.core_time_s = core.in_core_s
        if profile:
            outcome.fmu_time_s, outcome.exchange_time_s = core.profile_times()
        return outcome, k + 1, k, core.timing()
    finally:
        sys.setswitchinterval(switch_interval)
        if restore_scheduling is not None:
            restore_scheduling()
        core.close()
