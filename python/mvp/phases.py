"""Which phase a campaign is in, in words, from the controller's status: written once for the
terminal's progress lines and the live view (:mod:`mvp.live`).

The controller reports (iteration, state, acquisitions) only (:data:`mvp.contract.CONTROLLER_STATUS`).
Before the first drive level it runs its noise check (state 9) and, with ``identification``,
six pattern levels, each ramped, settled and measured like a drive level (states 1, 2, 3) but not
counted as acquisitions. So the identification pattern is the number of ramps begun before the
first acquisition (a ramp back up after a Hold, from state 8, does not count); the seventh is
drive level 0, F0 = H A.
"""
from __future__ import annotations

from dataclasses import dataclass

from mvp import contract

__all__ = ["IDENTIFICATION_PATTERNS", "Phase", "PhaseTracker", "progress_printer"]

#: the identification's drive patterns (one per DOF: Controller.mo's identPattern 1..6)
IDENTIFICATION_PATTERNS = 6
_RAMPING, _SETTLING, _ACQUIRING, _DISABLED, _NOISE_CHECK = 1, 2, 3, 8, 9
_STEP = {_RAMPING: "ramping", _SETTLING: "settling", _ACQUIRING: "acquiring"}


@dataclass(frozen=True)
class Phase:
    """``kind``: starting | noise-check | identification | drive | ramp-down | finished;
    ``text``: e.g. "identification 2/6 (settling)", ``headline`` the same without the step in
    brackets; ``pre_drive``: before the first drive level's measurement (the terminal prints these
    phases' headlines; the iteration lines follow)."""
    kind: str
    text: str
    pre_drive: bool

    @property
    def headline(self) -> str:
        return self.text.split(" (")[0] if self.kind in ("identification", "drive") else self.text


class PhaseTracker:
    """Feed it every status (:meth:`update`); :attr:`phase` is the present one."""

    def __init__(self, identification: bool):
        self.identification = bool(identification)
        self.ramps_before_drive = 0
        self.state = None
        self.phase = Phase("starting", "starting", True)

    def update(self, iteration: int, state: int, acquisitions: int) -> Phase | None:
        """The new :class:`Phase` when it changed, else None."""
        if state == _RAMPING and self.state not in (_RAMPING, _DISABLED) and acquisitions == 0:
            self.ramps_before_drive += 1
        self.state = state
        phase = self._phase(iteration, state, acquisitions)
        if phase == self.phase:
            return None
        self.phase = phase
        return phase

    def _phase(self, iteration: int, state: int, acquisitions: int) -> Phase:
        before = acquisitions == 0
        if state == 0:
            return Phase("starting", "starting", True)
        if state == _NOISE_CHECK:
            return Phase("noise-check", "noise check (drive off)", True)
        if state == _DISABLED:
            return Phase("ramp-down", "ramp-down to zero (controller disabled)", before)
        if state in contract.TERMINAL_STATES:
            return Phase("finished", f"finished: {contract.STATES[state].description}", False)
        step = _STEP.get(state, contract.state_name(state))
        if before and self.identification and self.ramps_before_drive <= IDENTIFICATION_PATTERNS:
            return Phase("identification", f"identification {max(self.ramps_before_drive, 1)}/"
                                           f"{IDENTIFICATION_PATTERNS} ({step})", True)
        return Phase("drive", f"drive level {iteration} ({step})", before)


def progress_printer(name: str, controller_values: dict, stream=None):
    """The terminal's progress lines for the phases before the first drive level is measured
    (``trial2-identified: [   0.4 s] identification 1/6``: simulated time); from then on the
    iteration lines (:func:`mvp.report.progress_line`) say how it goes. Returns the campaign's
    ``on_progress`` callback; it reads the heartbeats only (the master's thread), not the records."""
    import sys
    tracker = PhaseTracker(bool(controller_values.get("identification")))
    shown = [None]

    def on_progress(pr) -> None:
        if pr.record is not None:
            return
        phase = tracker.update(pr.iteration, pr.state, pr.acquisitions)
        if phase is None or not phase.pre_drive or phase.headline == shown[0] or phase.kind == "starting":
            return
        shown[0] = phase.headline
        print(f"{name}: [{pr.time_s:7.1f} s] {phase.headline}", file=stream or sys.stdout, flush=True)
    return on_progress
