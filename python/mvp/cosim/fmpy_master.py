"""The co-simulation master: drives the plant FMU and the controller FMU through fmpy.

System. The controller's ``legForce[1..6]`` drive the plant's ``legForce[1..6]``,
and the plant's ``sensorAccel[1..MAX_SENSORS]`` (:data:`mvp.contract.MAX_SENSORS`; the
channels beyond the plant's ``nSensors`` read 0) reach the controller's
``sensorAccel[1..MAX_SENSORS]`` through the accelerometer noise and ADC model
(:mod:`mvp.noise`, on the channels in use; the others reach it as 0). Any FMU with
the plant's interface can be the plant (:func:`mvp.cosim.campaign.resolve_plant`:
the simplified model, the virtual prototype, the hardware adapter, or a path).
Everything around the loop (start values, the rig, records, the end of the run)
is the campaign core's (:mod:`mvp.cosim.campaign`); this module instantiates the
FMUs and runs the loop (:mod:`mvp.cosim.stepping`).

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
the master moves lives in one preallocated float64 "bus" array
(:class:`mvp.cosim.stepping.Bus`); each FMU's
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

The loop. One: the compiled **stepping core** (C in ``fmus/core``, bound by
:mod:`mvp.cosim.core`, driven in blocks by :func:`mvp.cosim.stepping.step_with_core`),
which returns to Python at every change of the controller's status, at every FMI error
and at least every :data:`mvp.cosim.core.BLOCK_STEPS` steps; the master keeps the
orchestration (status watch, records, outcome). Without the core's library the run
refuses to start (:class:`mvp.cosim.core.CoreUnavailable`: ``make fmus`` builds it).
``profile=True`` (``make bench``) has the core time every FMI call. The tests check the
core bit for bit against a slow Python reference loop of theirs
(``tests/oracles/python_loop.py``), plugged in through ``stepper=``.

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

from typing import Callable

from mvp.cosim import core as stepping_core
from mvp.cosim.campaign import Campaign, Log, Plan, PlantChoice, RunResult
from mvp.cosim.campaign import plan as make_plan
from mvp.cosim.instance import FMUError, Instance
from mvp.cosim.operation import Operator, Progress
from mvp.cosim.realtime import realtime_factor
from mvp.cosim.stepping import Stepper, step_with_core
from mvp.interrupts import Interrupts
from mvp.records import IterationRecord, Outcome
from mvp.rig.process import rig_for_port
from mvp.scenario import Scenario

__all__ = ["run_closed_loop"]


def run_closed_loop(scenario: Scenario, plant: PlantChoice | None = None, *,
                    on_record: Callable[[IterationRecord], None] | None = None,
                    on_start: Callable[[], None] | None = None, profile: bool = False,
                    plan: Plan | None = None, context=None, realtime: float | None = None,
                    stepper: Stepper | None = None, on_progress: Callable[[Progress], None] | None = None,
                    operator: Operator | None = None) -> RunResult:
    """Run ``scenario``'s campaign: plant FMU + controller FMU + noise, until the controller's
    state is terminal, the time limit, or an FMU error. ``on_record`` is called after every
    completed acquisition (e.g. to rewrite summary.json and print a progress line), ``on_start``
    once when stepping begins. ``profile`` measures the FMI calls' wall time (for the benchmark):
    ``outcome.fmu_time_s`` per FMU's doStep, ``outcome.exchange_time_s`` for get/set. ``context``
    replaces the rig emulator behind a hardware adapter (it yields the adapter's start values).
    A KeyboardInterrupt (Ctrl-C, or SIGTERM through the CLI) ends the loop as "interrupted".

    ``realtime``: pace the core at this many simulated seconds per wall second (default: the
    environment's ``MVP_REALTIME``, else not paced); the run's ``timing`` then holds the timing
    log. ``stepper``: the loop, :func:`mvp.cosim.stepping.step_with_core` unless given (the tests
    give their reference loop, with the same signature). ``on_progress`` and ``operator``: the
    campaign's heartbeat and the operator's Abort / Hold / Resume (:mod:`mvp.cosim.operation`; the
    live view, :mod:`mvp.live`)."""
    realtime = realtime_factor(realtime)
    p = plan or make_plan(scenario, plant)
    coupling = "jacobi" if p.jacobi else "gauss-seidel (plant first)"
    if stepper is None:
        stepping_core.library()              # CoreUnavailable with the reason, before anything starts
        stepper = step_with_core
    with Campaign(p, "fmpy", on_record=on_record, on_start=on_start, context=context, on_progress=on_progress,
                  operator=operator) as cp:
        instances: dict[str, Instance] = {}
        log = Log(p.log_width)
        timing = None
        try:
            instances["controller"] = Instance("controller", p.controller_fmu, cp.controller_values)
            instances["plant"] = Instance("plant", p.plant.fmu, cp.plant_values)
            outcome, rows, steps, timing = stepper(p, cp, instances["plant"], instances["controller"], log,
                                                   profile, realtime)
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
        Interrupts.raise_pending()     # a signal an FMU's log callback saw while the run ended
        if p.plant.rig:
            _add_rig_stats(result, cp.plant_values, cp.rig_sessions, instances.get("plant"))
        return result


def _add_rig_stats(result: RunResult, adapter_values: dict, sessions: int = 1,
                   adapter: Instance | None = None) -> None:
    """The rig emulator's own counters (and, from the C emulator, its clock's lateness histogram)
    as the run's ``rig`` entry, once the session has ended (an emulator this process started);
    ``rig_goodbye``: whether the rig confirmed the end of the session (the adapter's fmi2Terminate)."""
    wait = 2.0
    if adapter is not None and adapter.terminate_status is not None:
        confirmed = adapter.terminate_status == 0          # OK: its FAREWELL came, the drive is at zero
        result.run["rig_goodbye"] = (
            "confirmed: the rig ramped its drive to zero and ended the session" if confirmed else
            "not confirmed within replyTimeout + the rig's ramp-down time: the rig's watchdog ramps its drive down")
        wait = wait if confirmed else 0.0                  # a rig that did not answer writes no counters now
    elif adapter is None:
        wait = 0.0                                         # the adapter never opened this campaign's session
    rig = rig_for_port(adapter_values.get("rigPort", 0))
    if rig is None:
        return
    stats = rig.stats_after_sessions(sessions, timeout=wait)
    if stats:
        result.run["rig"] = dict(stats)
