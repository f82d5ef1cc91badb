"""The operator's hand on a running campaign, and what the campaign tells the operator.

- :class:`Operator`: requests from another thread (the live view's Abort, Hold and Resume
  buttons, :mod:`mvp.live`); thread-safe, read by the campaign between blocks of steps.
- :class:`EnableControl`: the campaign's side of it, master-independent. After every block the
  master asks it (through :meth:`mvp.cosim.campaign.Campaign.between_blocks`) which value the
  controller's ``enable`` input must take and whether the run ends: Abort and Hold set enable to
  0 (the controller ramps the drive to zero over its ``rampTime`` and holds it there, state 8),
  Resume sets it back to 1 (ramp up to the current level, settle, measure on); an aborted run
  ends once the ramp-down is over, so that the log ends with the drive at zero.
- :class:`Progress`: the small snapshot the campaign publishes through its ``on_progress``
  hook: after every block (time and status, a heartbeat) and after every acquisition (with the
  record and the legs' peak forces over its window).
"""
from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np

from mvp.records import IterationRecord, Outcome

__all__ = ["Operator", "EnableControl", "Progress", "ENABLE_INPUT"]

#: the controller's run/stop input (Controller.mo: >= 0.5 runs, < 0.5 ramps the drive to zero)
ENABLE_INPUT = "enable"


@dataclass(frozen=True)
class Progress:
    """What the campaign publishes: the simulated time and the controller's status; at an
    acquisition also its record and each leg's peak force (N) over the record's window; in a
    sweep's heartbeat the SweepController's :data:`mvp.contract.SWEEP_PROGRESS` values by name."""
    time_s: float
    iteration: int
    state: int
    acquisitions: int
    record: IterationRecord | None = None
    leg_force_peak_N: np.ndarray | None = None
    sweep: dict[str, float] | None = None


class Operator:
    """Abort / Hold / Resume requests from any thread. Abort is final (a later Resume does not
    undo it); Hold and Resume toggle."""

    def __init__(self):
        self._lock = threading.Lock()
        self._abort = False
        self._hold = False

    def abort(self) -> None:
        with self._lock:
            self._abort = True

    def hold(self) -> None:
        with self._lock:
            self._hold = True

    def resume(self) -> None:
        with self._lock:
            self._hold = False

    @property
    def aborted(self) -> bool:
        return self._abort

    @property
    def held(self) -> bool:
        return self._hold and not self._abort

    def wanted_enable(self) -> float:
        with self._lock:
            return 0.0 if (self._abort or self._hold) else 1.0


class EnableControl:
    """The controller's ``enable`` as the operator wants it, step by step (see the module's doc).

    ``ramp_s``: the controller's rampTime; ``step_s`` its sample period. The controller sees an
    input set before step k at its tick t_{k+1} and enters state 8 one tick later, then ramps over
    rampTime: the drive is zero from step k + ramp + 2 on (tests/test_controller_enable.py)."""

    #: ticks between setting enable and the ramp's first sample (the input's tick, state 8's tick)
    LATENCY_STEPS = 2

    def __init__(self, operator: Operator, ramp_s: float, step_s: float):
        self.operator = operator
        self.step_s = step_s
        self.ramp_steps = max(1, int(round(ramp_s / step_s)))
        self.enable = 1.0
        self.disabled_at: int | None = None      # the step before which enable last went to 0
        self.events: list[dict] = []             # what the operator did, for summary.json

    def after_block(self, k: int) -> tuple[float | None, bool]:
        """After ``k`` steps: (the value to set enable to before step k, or None; end the run now)."""
        wanted = self.operator.wanted_enable()
        change = None
        if wanted != self.enable:
            self.enable = change = wanted
            what = "abort" if self.operator.aborted else ("hold" if wanted == 0.0 else "resume")
            self.events.append({"request": what, "time_s": k * self.step_s})
            self.disabled_at = k if wanted == 0.0 else None
        elif self.operator.aborted and not any(e["request"] == "abort" for e in self.events):
            self.events.append({"request": "abort", "time_s": k * self.step_s})   # during a hold
        done = (self.operator.aborted and self.disabled_at is not None
                and k >= self.disabled_at + self.ramp_steps + self.LATENCY_STEPS)
        return change, done

    def outcome(self, k: int) -> Outcome:
        """The run's end after an Abort (the campaign's status "interrupted", as for Ctrl-C)."""
        abort_s = next(e["time_s"] for e in self.events if e["request"] == "abort")
        return Outcome(status="interrupted",
                       message=f"aborted by the operator at t = {abort_s:.3f} s; the drive ramped to zero over "
                               f"{self.ramp_steps * self.step_s:g} s (controller enable = 0) and the run "
                               f"ended at t = {k * self.step_s:.3f} s")

    def summary(self) -> dict:
        """summary.json's ``operator`` entry: the requests, and when the drive was zero from."""
        out = {"requests": list(self.events), "ramp_s": self.ramp_steps * self.step_s}
        if self.disabled_at is not None:
            out["drive_zero_from_s"] = (self.disabled_at + self.ramp_steps + self.LATENCY_STEPS) * self.step_s
        return out
