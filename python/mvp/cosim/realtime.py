"""Real time around the stepping core: the pacing factor, SCHED_FIFO, and the status changes
handled aside while the core steps on.

- :func:`realtime_factor`: how fast a run is paced (``realtime=`` or ``MVP_REALTIME``);
  :func:`rig_clock_factor`: the clock of a rig in real-time mode, which paces the loop
  itself (the core then only measures against it);
- :func:`realtime_scheduling`: the stepping thread under SCHED_FIFO (``MVP_RT_PRIORITY``,
  opt-in);
- :class:`StatusChanges`: the controller's status changes (records, ``on_record``,
  summary.json) handled in order by one thread, so that a paced loop does not stall for them.

The loop that uses them is :func:`mvp.cosim.stepping.step_with_core`.
"""
from __future__ import annotations

import collections
import os
import sys
import threading
from typing import Callable

from mvp.rig.settings import rig_settings

__all__ = ["realtime_factor", "rig_clock_factor", "realtime_scheduling", "StatusChanges"]


def realtime_factor(realtime: float | None) -> float | None:
    """The pacing factor (simulated s per wall s): ``realtime``, else ``MVP_REALTIME`` from the
    environment, else None (not paced)."""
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


def rig_clock_factor(plan, plant_values: dict) -> float | None:
    """The rig's clock factor when the plant is a rig in real-time mode (its clock paces the
    loop; ``plant_values``: the adapter's start values), else None."""
    if not plan.plant.rig or int(plant_values.get("mode", 0)) != 1:
        return None
    try:
        return float(rig_settings(plan.scenario)["realtime_factor"])
    except (ValueError, KeyError, TypeError):
        return 1.0


def realtime_scheduling() -> Callable[[], None] | None:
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


class StatusChanges:
    """The controller's status changes, handled in order by one thread while the core steps on.

    :meth:`submit` queues ``changed(status, time)`` (the StatusWatch: records, ``on_record``),
    which touches no FMU, only the log rows before the change and the campaign's records;
    :attr:`current` is the (step, controller measurement) of the change being handled.
    :meth:`check` (after every block) and :meth:`drain` (wait until all are handled) re-raise what
    a handling raised (an ``on_record`` that raises, or raises KeyboardInterrupt) and set
    :attr:`failed_at` to the step of that status change, where an unpaced run would have ended
    (the steps stepped meanwhile are dropped, and so is the ADC's clip count of them).
    :meth:`now` handles one change in the calling thread (unpaced runs, the end of the campaign)."""

    def __init__(self, changed, noise):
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
