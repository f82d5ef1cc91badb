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

The run's files (one folder, :class:`SurveyWriter`, a :class:`mvp.writer.RunWriter` whose
summary and files are the survey's): summary.json (rewritten after every acquisition, atomically)
with ``steps`` (:func:`mvp.stepped_report.step_entry`) and ``verdict``; table.txt (a line per
step); steps.csv (a row per step and DOF); stepped_profile.png. No time series is kept: a
survey's log is one campaign's per step, each freed once its step is judged.
"""
from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from mvp import report, stepped_report
from mvp.cosim.campaign import GOOD_ENDINGS, Plan, plan, preflight
from mvp.files import write_text
from mvp.records import IterationRecord, Outcome
from mvp.scenario import Scenario, ScenarioError, step_scenario
from mvp.writer import RunWriter

__all__ = ["step_plans", "run_survey", "SurveyWriter", "simulate_survey", "StepResult"]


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


def simulate_survey(args: argparse.Namespace, p: Plan, master, interrupts, run: dict[str, Any]) -> int:
    """``simulate`` of a scenario with ``[stepped]`` (:mod:`mvp.cli` calls it with the checked plan,
    the master module, the installed interrupt handlers and the run's identity): the exit codes of
    ``simulate``."""
    sc = p.scenario
    s = sc.stepped
    if getattr(args, "live", False):
        raise ValueError("--live follows one campaign; a stepped survey runs one per step (leave --live out)")
    plans = step_plans(p)
    writer = SurveyWriter(sc, run, args.out)
    print(f"{sc.name}: {sc.title}")
    print(f"{sc.name}: stepped sine, {s.n_steps} steps {s.frequencies_Hz[0]:g}-{s.frequencies_Hz[-1]:g} Hz; plant "
          f"{p.plant.fmu.name} ({p.plant.label}), master {run.get('master')}, step {p.step_s:g} s, noise "
          + (f"seed {sc.noise.seed}" if sc.noise.enabled else "off") + f"; writing {writer.dir}", flush=True)

    def on_step_start(k: int, q: Plan) -> None:
        writer.step_started(k, q.scenario)
        if not args.quiet:
            ln = q.scenario.lines[0]
            print(f"{sc.name}: step {k + 1}/{s.n_steps} at {ln.frequency_Hz:g} Hz (nominal "
                  f"{s.nominal_frequencies_Hz[k]:.4g} Hz)", flush=True)

    def on_record(k: int, rec: IterationRecord) -> None:
        writer.add(rec)
        if not args.quiet:
            print("  " + report.progress_line(rec, plans[k].scenario), flush=True)

    def on_step(step: StepResult) -> None:
        writer.add_step(step)
        e = writer.steps[-1]
        if not args.quiet and e["iterations"] is not None:
            print(f"{sc.name}: step {e['step']}/{s.n_steps} at {e['frequency_Hz']:g} Hz: {e['status']} at iteration "
                  f"{e['iterations']}: measured {e['max_amplitude_error_pct']:.3f} % / {e['max_phase_error_deg']:.3f} "
                  f"deg, true {e['true_max_amplitude_error_pct']:.3f} % / {e['true_max_phase_error_deg']:.3f} deg",
                  flush=True)

    options = {"realtime": args.realtime} if run.get("master") == "fmpy" else {}
    try:
        steps, o = run_survey(plans, master, on_step_start=on_step_start, on_record=on_record, on_step=on_step,
                              on_start=writer.started, **options)
        if steps:              # what every step's master adds that is the same for the survey
            writer.run.update({k: v for k, v in steps[-1].run.items()
                               if k in ("master", "coupling", "plant_fmu", "controller_fmu", "emulated_plant_fmu")})
        if interrupts.signum is not None and o.status == "interrupted":
            o.message = interrupts.describe()
        out = writer.finish(o, None, plots=not args.no_plots)
    except BaseException as exc:
        if not writer.finished:
            status = "interrupted" if isinstance(exc, KeyboardInterrupt) else "error"
            writer.finish(Outcome(status=status, message=interrupts.describe() if status == "interrupted"
                                  else str(exc)), None, plots=False)
        raise
    print()
    print(stepped_report.format_steps(sc, writer.steps))
    print(f"{sc.name}: {o.status} ({o.message}); {o.simulated_time_s:.3f} s simulated in {o.wall_time_s:.2f} s "
          f"wall; results in {out}")
    verdict = stepped_report.format_verdicts(sc, stepped_report.survey_verdicts(sc, writer.steps), s.n_steps)
    if verdict:
        print(verdict)
    if o.status == "interrupted":
        print(f"mvp: {o.message}; results in {out}", file=sys.stderr)
        return interrupts.exit_code()
    if writer.problem:
        print(f"mvp: {writer.problem}", file=sys.stderr)
        return 1
    if o.status not in GOOD_ENDINGS:
        print(f"mvp: {sc.name} ended {o.status}: {o.message}", file=sys.stderr)
    return 0 if o.status in GOOD_ENDINGS else 1
