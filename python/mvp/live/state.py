"""What the live view shows, kept up to date from the campaign's :class:`~mvp.cosim.operation.Progress`
and read (as one JSON-ready dictionary, :meth:`LiveState.snapshot`) by the web layer.

Thread-safe: the campaign's threads write (the stepping loop's heartbeat, the records' thread of a
paced run), the server's thread reads. Nothing here touches an FMU.
"""
from __future__ import annotations

import math
import threading
import time

import numpy as np

from mvp import contract
from mvp.cosim.operation import Operator, Progress
from mvp.phases import Phase, PhaseTracker
from mvp.report import max_abs, record_errors
from mvp.uncertainty import TOLERANCES

__all__ = ["LiveState", "error_level", "LEVELS"]

#: a line-DOF's error class, mildest first: within the tolerance; beyond it; beyond the controller's
#: warning limit (warnErrPct, amplitude); beyond its abort limit (abortErrPct)
LEVELS = ("met", "beyond-tolerance", "warning", "abort")
#: the controller's defaults for warnErrPct and abortErrPct (Controller.mo)
_WARN_DEFAULT_PCT, _ABORT_DEFAULT_PCT = 50.0, 100.0
#: a sweep's blocks kept for the page, per frequency bin of this fraction of an octave (the worst
#: |error| of each DOF in the bin): a 2-octave sweep is at most 200 points whatever its block length
SWEEP_BINS_PER_OCTAVE = 100


def error_level(amplitude_error_pct: float, phase_error_deg: float, limits: dict) -> str:
    """The :data:`LEVELS` entry of one line-DOF's errors (NaN: not measured yet counts as met)."""
    a = abs(amplitude_error_pct) if math.isfinite(amplitude_error_pct) else 0.0
    p = abs(phase_error_deg) if math.isfinite(phase_error_deg) else 0.0
    if a >= limits["abort_pct"]:
        return "abort"
    if a >= limits["warn_pct"]:
        return "warning"
    if a > limits["tolerance_pct"] or p > limits["tolerance_deg"]:
        return "beyond-tolerance"
    return "met"


def _num(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def _grid(a) -> list | None:
    return None if a is None else [[_num(v) for v in row] for row in np.asarray(a, dtype=float)]


def _sweep_static(sweep) -> dict | None:
    """What the page needs of a sweep's [sweep] table (None for a fixed-line campaign)."""
    if sweep is None:
        return None

    def six(x):
        return [float(v) for v in np.broadcast_to(np.asarray(x, float), (6,))]
    return {"start_Hz": float(sweep.start_Hz), "stop_Hz": float(sweep.stop_Hz), "duration_s": float(sweep.duration_s),
            "law": sweep.law, "tolerance_pct": float(sweep.amplitude_tolerance_pct),
            "tolerance_deg": float(sweep.phase_tolerance_deg),
            "warning_amplitude_pct": six(sweep.warning_amplitude_pct), "warning_phase_deg": six(sweep.warning_phase_deg),
            "abort_amplitude_pct": six(sweep.abort_amplitude_pct), "abort_phase_deg": six(sweep.abort_phase_deg)}


def _sweep_phase(states, state: int):
    """The page's phase of a SweepController state: its description in its model."""
    s = states.states.get(state)
    text = s.description if s else f"state {state}"
    return Phase("finished" if state in states.terminal else "sweep", text, False)


class LiveState:
    """The live view's data for one campaign (plan ``p``, run metadata ``run``)."""

    def __init__(self, p, run: dict, operator: Operator):
        sc, c = p.scenario, p.controller_values
        own = sc.controller.amplitude_tolerance_pct > 0 and sc.controller.phase_tolerance_deg > 0
        tol_pct, tol_deg = ((sc.controller.amplitude_tolerance_pct, sc.controller.phase_tolerance_deg) if own
                            else TOLERANCES[0])
        self.limits = {"tolerance_pct": float(tol_pct), "tolerance_deg": float(tol_deg),
                       "tolerance_source": "the scenario's" if own else "the paper's",
                       "warn_pct": float(c.get("warnErrPct", _WARN_DEFAULT_PCT)),
                       "abort_pct": float(c.get("abortErrPct", _ABORT_DEFAULT_PCT)),
                       "force_limit_N": float(sc.controller.force_limit_N)}
        self.plan, self.operator = p, operator
        self._static = {
            "scenario": sc.name, "title": sc.title, "plant": p.plant.label, "run_id": run.get("run_id"),
            "master": run.get("master"), "lines_Hz": [float(f) for f in p.frequency_Hz],
            "dofs": list(contract.DOF_NAMES), "units": list(contract.DOF_UNITS), "limits": self.limits,
            "targets": {"amplitude": _grid(p.target_amplitude), "phase_deg": _grid(p.target_phase_deg)},
            "step_s": p.step_s, "stop_time_s": sc.simulation.stop_time_s,
            "sensors_configured": int(p.n_sensors), "sweep": _sweep_static(sc.sweep)}
        self._lock = threading.Lock()
        self._tracker = PhaseTracker(bool(c.get("identification")))
        self._wall0 = time.monotonic()
        self.version = 0          # grows with every change the page should see
        self._state = "starting"
        self._time_s = 0.0
        self._status = (0, 0, 0)
        self._phase = self._tracker.phase
        self._last: dict | None = None
        self._table: list[dict] = []
        self._history: list[dict] = []
        self._outcome: dict | None = None
        self._sweep_now: dict | None = None           # the drive's frequency and the last block's errors
        self._sweep_bins: dict[int, dict] = {}        # frequency bin -> the worst block errors in it
        self._sweep_blocks = 0
        self._sweep_block_Hz = None

    # ---- writers -----------------------------------------------------------------------

    def progress(self, pr: Progress) -> None:
        """One :class:`Progress` from the campaign (a heartbeat, or an acquisition with its record)."""
        with self._lock:
            if self._state == "starting":
                self._state = "running"
            if pr.record is None:
                self._time_s = max(self._time_s, pr.time_s)
                self._status = (pr.iteration, pr.state, pr.acquisitions)
                if self._static["sweep"] is None:
                    phase = self._tracker.update(pr.iteration, pr.state, pr.acquisitions)
                    if phase is not None:
                        self._phase = phase
                else:
                    self._phase = _sweep_phase(self.plan.states, pr.state)
                if pr.sweep is not None:
                    self._add_sweep(pr.sweep)
            else:
                self._add_record(pr)
            self.version += 1

    def _add_record(self, pr: Progress) -> None:
        rec, p = pr.record, self.plan
        ea, ep = record_errors(rec, p.target_amplitude, p.target_phase_deg, "measured")
        levels = [[error_level(a, b, self.limits) for a, b in zip(ra, rb)] for ra, rb in zip(ea, ep)]
        worst = max((LEVELS.index(v) for row in levels for v in row), default=0)
        self._last = {
            "iteration": rec.iteration, "time_s": rec.time_s,
            "amplitude_error_pct": _grid(ea), "phase_error_deg": _grid(ep),
            "amplitude_ci_pct": _grid(rec.amplitude_ci_pct), "phase_ci_deg": _grid(rec.phase_ci_deg),
            "levels": levels, "worst_level": LEVELS[worst],
            "measured_amplitude": _grid(rec.measured_amplitude), "measured_phase_deg": _grid(rec.measured_phase_deg),
            "leg_force_peak_N": None if pr.leg_force_peak_N is None else [_num(v) for v in pr.leg_force_peak_N],
            "sensors_in_use": list(rec.sensors_in_use) if rec.sensors_in_use else None}
        self._table = [{"line": i + 1, "frequency_Hz": float(p.frequency_Hz[i]), "dof": contract.DOF_NAMES[d],
                        "amplitude_error_pct": _num(ea[i, d]), "phase_error_deg": _num(ep[i, d]),
                        "level": levels[i][d]} for i in range(len(ea)) for d in range(6)]
        self._history.append({"iteration": rec.iteration, "time_s": rec.time_s,
                              "max_amplitude_error_pct": max_abs(ea), "max_phase_error_deg": max_abs(ep),
                              "peak_leg_force_N": rec.peak_leg_force_N, "worst_level": LEVELS[worst]})

    def _add_sweep(self, values: dict) -> None:
        """A sweep's heartbeat: the drive's frequency now and, when the SweepController has judged a
        new block since, its errors, folded into their frequency bin (the worst |error| per DOF)."""
        amp = [float(values[k]) for k in contract.vector("ampErrPct", 6)]
        ph = [float(values[k]) for k in contract.vector("phaseErrDeg", 6)]
        f_now, f_block = float(values["sweepFreq"]), float(values["blockFreq"])
        self._sweep_now = {"frequency_Hz": _num(f_now)}
        if not (f_block > 0) or f_block == self._sweep_block_Hz:
            return
        self._sweep_block_Hz = f_block
        self._sweep_blocks += 1
        start = self._static["sweep"]["start_Hz"]
        key = int(round(SWEEP_BINS_PER_OCTAVE * math.log2(f_block / start)))
        point = self._sweep_bins.setdefault(key, {"frequency_Hz": f_block, "amplitude_error_pct": [0.0] * 6,
                                                  "phase_error_deg": [0.0] * 6})
        for name, new in (("amplitude_error_pct", amp), ("phase_error_deg", ph)):
            point[name] = [n if math.isfinite(n) and abs(n) > abs(o) else o for o, n in zip(point[name], new)]
        self._sweep_now.update(block_frequency_Hz=f_block, amplitude_error_pct=[_num(v) for v in amp],
                               phase_error_deg=[_num(v) for v in ph])

    def finish(self, status: str, message: str, verdict: list[str] | None = None,
               sensor_report: dict | None = None) -> None:
        """The run's end: its outcome, the verdict in words, the controller's sensor report."""
        with self._lock:
            self._state = "finished"
            self._phase = self._phase.__class__("finished", f"finished: {status}", False)
            self._outcome = {"status": status, "message": message, "verdict": verdict or [],
                             "sensor_report": sensor_report}
            self.version += 1

    # ---- the reader --------------------------------------------------------------------

    @property
    def finished(self) -> bool:
        return self._state == "finished"

    def snapshot(self) -> dict:
        """Everything the page shows, JSON-ready (``GET /api/status``)."""
        with self._lock:
            state = self._state
            if state == "running" and self.operator.aborted:
                state = "aborting"
            elif state == "running" and self.operator.held:
                state = "held"
            last = self._last
            it, cstate, _ = self._status
            acq = len(self._history)     # the records received (the controller's count may lead by one)
            return {**self._static, "state": state, "phase": self._phase.text, "phase_kind": self._phase.kind,
                    "controller_state": cstate, "controller_state_name": self.plan.states.name(cstate),
                    "iteration": it, "acquisitions": acq, "time_s": self._time_s,
                    "wall_s": time.monotonic() - self._wall0, "version": self.version,
                    "operator": {"abort": self.operator.aborted, "hold": self.operator.held},
                    "max_errors": self._max_errors(),
                    "table": list(self._table), "last": last, "history": list(self._history), "outcome": self._outcome,
                    "sweep_progress": None if self._static["sweep"] is None else {
                        **(self._sweep_now or {}), "blocks": self._sweep_blocks,
                        "points": [dict(v) for _, v in sorted(self._sweep_bins.items())]}}

    def _max_errors(self) -> dict | None:
        """The last acquisition's largest errors; in a sweep the largest over its blocks so far."""
        if self._static["sweep"] is not None:
            if not self._sweep_bins:
                return None
            pts = self._sweep_bins.values()
            return {"amplitude_pct": max(max(abs(v) for v in q["amplitude_error_pct"]) for q in pts),
                    "phase_deg": max(max(abs(v) for v in q["phase_error_deg"]) for q in pts)}
        if self._last is None:
            return None
        return {"amplitude_pct": self._history[-1]["max_amplitude_error_pct"],
                "phase_deg": self._history[-1]["max_phase_error_deg"]}
