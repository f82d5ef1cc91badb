"""The stepped-sine survey: one fixed-line campaign per step, through the same campaign core.

How a step runs. Each step is a campaign of its own (:func:`mvp.scenario.step_scenario`: the
scenario with one line, at the step's frequency with the profile's target there), planned and run
by the same master as any fixed-line scenario (:func:`mvp.cosim.fmpy_master.run_closed_loop`
inside :class:`mvp.cosim.campaign.Campaign`): the controller FMU measures the noise floor,
identifies H at that frequency, drives F0 = H A and refines H by the secant until the tolerance
stops it early or its iterations are done, then ramps the drive to zero (its end-of-campaign
ramp). The plant and the controller are instantiated anew for every step, so each step starts
with the plant at rest. Why restarted rather than kept running: a rig ramps down between steps
anyway (the drive at zero, the platform settled, the operator free to stop), the identification
of the new line would otherwise see the previous line's decay, and a campaign that starts at
rest is exactly the fixed-line campaign every other part of the toolkit (the hardware adapter
and the rig emulator, the records, the guards) already runs and checks. The price is each
step's start-up (the FMUs instantiated, the noise check measured again: a few simulated
seconds per step), which also re-measures the floor at the step's own frequency.

All steps are planned and pre-flighted (:func:`mvp.cosim.campaign.preflight`: the FMUs' own
checks, F0 within the force limit) before the first one runs, so a profile the controller
refuses at its 15th step is refused before anything moves. A step that ends other than as the
controller intended (:data:`mvp.cosim.campaign.GOOD_ENDINGS`: an abort, the force limit, a
failed identification, an FMU error, an interruption) ends the survey there, as a lab stops a
survey whose step aborted; the steps done are kept.

The command line (``simulate`` of a survey) is :mod:`mvp.cli.survey`. The run's files (one
folder, :class:`SurveyWriter`, a :class:`mvp.writer.RunWriter` whose
summary and files are the survey's): summary.json (rewritten after every acquisition, atomically)
with ``steps`` (:func:`mvp.stepped_report.step_entry`) and ``verdict``; table.txt (a line per
step); steps.csv (a row per step and DOF); stepped_profile.png. No time series is kept: a
survey's log is one campaign's per step, each freed once its step is judged.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from mvp import stepped_report
from mvp.cosim.campaign import GOOD_ENDINGS, Plan, plan, preflight
from mvp.files import write_text
from mvp.records import IterationRecord, Outcome
from mvp.scenario import Scenario, ScenarioError, step_scenario
from mvp.writer import RunWriter

__all__ = ["step_plans", "run_survey", "SurveyWriter", "StepResult"]


def step_plans(p: Plan) -> list[Plan]:
    """The plan of every step of ``p``'s survey (``p``: the scenario's plan, its plant choice
    kept), each pre-flighted; a refusal names the step and its frequency."""
    sc = p.scenario
    plans = []
    for k in range(sc.stepped.n_steps):
        step_sc = step_scenario(sc, k)
        try:
            q = plan(step_sc, p.plant)
            preflight(q)
        except ScenarioError as exc:
            where = f"step {k + 1} of {sc.stepped.n_steps} ({step_sc.lines[0].frequency_Hz:g} Hz)"
            err = ScenarioError(exc.path, f"{exc.field} at {where}", exc.expected)
            err.args = (str(exc).replace(f"field '{exc.field}'", f"field '{err.field}'", 1),)   # the FMU's reason kept
            raise err from None
        plans.append(q)
    return plans


@dataclass
class StepResult:
    """A finished step: its scenario, records, how it ended and its run's metadata."""
    index: int
    scenario: Scenario
    records: list[IterationRecord]
    outcome: Outcome
    run: dict = field(default_factory=dict)

    def entry(self) -> dict:
        o = self.outcome
        return stepped_report.step_entry(self.index, self.scenario, self.records, o.status, o.message,
                                         o.simulated_time_s, o.wall_time_s, self.run)


def run_survey(plans: list[Plan], master, *, on_step_start: Callable[[int, Plan], None] | None = None,
               on_record: Callable[[int, IterationRecord], None] | None = None,
               on_step: Callable[[StepResult], None] | None = None, on_start: Callable[[], None] | None = None,
               **master_options) -> tuple[list[StepResult], Outcome]:
    """Run the steps ``plans`` (:func:`step_plans`) one after the other with ``master`` (a module
    with ``run_closed_loop``); ``master_options`` go to it (e.g. ``realtime``). Returns the steps
    done and the survey's outcome: "converged" when every step converged, "max-iterations" when
    every step ended as intended and one at least by its iterations, else the first bad step's
    status (the survey ends there) with its message."""
    wall0 = time.perf_counter()
    done: list[StepResult] = []
    started = [False]

    def first_start():
        if not started[0]:
            started[0] = True
            if on_start is not None:
                on_start()

    outcome = None
    for k, q in enumerate(plans):
        if on_step_start is not None:
            on_step_start(k, q)
        result = master.run_closed_loop(
            q.scenario, q.plant, plan=q, on_start=first_start,
            on_record=None if on_record is None else (lambda rec, k=k: on_record(k, rec)), **master_options)
        step = StepResult(k, q.scenario, list(result.records), result.outcome, dict(result.run))
        done.append(step)
        del result                    # the step's log: freed before the next step allocates its own
        if on_step is not None:
            on_step(step)
        if step.outcome.status not in GOOD_ENDINGS:
            f = q.scenario.lines[0].frequency_Hz
            outcome = Outcome(status=step.outcome.status,
                              message=f"step {k + 1} of {len(plans)} ({f:g} Hz) ended {step.outcome.status}: "
                                      f"{step.outcome.message}; the survey stopped there")
            break
    if outcome is None:
        every = all(s.outcome.status == "converged" for s in done)
        outcome = Outcome(status="converged" if every else "max-iterations",
                          message=f"{len(done)} steps, " + ("each converged" if every else
                                                           "each converged or finished its iterations"))
    outcome.simulated_time_s = sum(s.outcome.simulated_time_s for s in done)
    outcome.steps = sum(s.outcome.steps for s in done)
    outcome.wall_time_s = time.perf_counter() - wall0
    return done, outcome


class SurveyWriter(RunWriter):
    """The survey's run folder: the fixed-line writer's folder, ``latest``, atomic files and full-disk
    handling, with the survey's summary (``steps``, ``stepped``, ``verdict``) and files."""

    def __init__(self, scenario: Scenario, run: dict[str, Any], results_dir: Path | None = None):
        self.steps: list[dict] = []
        self.current: tuple[int, Scenario, list[IterationRecord]] | None = None
        super().__init__(scenario, run, results_dir)

    def step_started(self, k: int, scenario: Scenario) -> None:
        self.current = (k, scenario, [])

    def add(self, record: IterationRecord, outcome: Outcome | None = None) -> None:
        """An acquisition of the step in progress: summary.json rewritten with it (``current_step``)."""
        self.current[2].append(record)
        self._rewrite()

    def add_step(self, step: StepResult) -> None:
        """A finished step: its entry in ``steps``, summary.json rewritten."""
        self.steps.append(step.entry())
        self.current = None
        self._rewrite()

    def _rewrite(self) -> None:
        """summary.json as the survey stands (a full disk: a warning, once; the survey goes on)."""
        try:
            self._write_summary(Outcome(status="running"))
        except OSError as exc:
            if self._write_error is None:
                print(f"mvp: warning: cannot update {self.dir / 'summary.json'} ({exc.strerror or exc}); the "
                      f"survey goes on, its results are written at the end where they fit", file=sys.stderr)
            self._write_error = exc

    def _summary(self, outcome: Outcome) -> dict[str, Any]:
        content = super()._summary(outcome)
        for key in ("lines", "milestones", "iterations", "iterations_done"):
            content.pop(key, None)
        content["communication_steps"] = content.pop("steps")       # "steps" is the survey's, below
        content["stepped"] = self.scenario.stepped.as_dict()
        content["steps_done"] = len(self.steps)
        content["steps"] = list(self.steps)
        if self.current is not None and self.current[2]:
            k, sc, records = self.current
            content["current_step"] = stepped_report.step_entry(k, sc, records, "running", "", 0.0, 0.0)
        verdicts = stepped_report.survey_verdicts(self.scenario, self.steps)
        if verdicts:
            content["verdict"] = verdicts
        return content

    def _files(self, outcome: Outcome, series, plots: bool) -> list[tuple[str, Any]]:
        sc, steps = self.scenario, self.steps
        text = stepped_report.format_steps(sc, steps) + "\n" + stepped_report.format_verdicts(
            sc, stepped_report.survey_verdicts(sc, steps), sc.stepped.n_steps) + "\n"
        files: list[tuple[str, Any]] = [("table.txt", lambda d: write_text(d / "table.txt", text)),
                                        ("steps.csv", lambda d: write_text(d / "steps.csv",
                                                                           stepped_report.steps_csv(steps)))]
        if plots and steps:
            def figure(d: Path) -> list[Path]:
                from mvp import plots as _plots
                _plots.save(stepped_report.profile_figure(sc, steps), d / "stepped_profile.png")
                return [d / "stepped_profile.png"]
            files.append(("figures", figure))
        return files
