"""``simulate`` of a stepped-sine survey (a scenario with ``[stepped]``): :func:`simulate_survey`,
called by :func:`mvp.cli.simulate` once the scenario is checked; the survey itself is
:mod:`mvp.cosim.stepped`."""
from __future__ import annotations

import argparse
from typing import Any

from mvp import report, stepped_report
from mvp.cli import end_of_run, record_failure
from mvp.cosim.campaign import Plan
from mvp.cosim.stepped import StepResult, SurveyWriter, run_survey, step_plans
from mvp.records import IterationRecord

__all__ = ["simulate_survey"]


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
        record_failure(writer, exc, interrupts)
        raise
    print()
    print(stepped_report.format_steps(sc, writer.steps))
    verdict = stepped_report.format_verdicts(sc, stepped_report.survey_verdicts(sc, writer.steps), s.n_steps)
    return end_of_run(sc.name, o, out, interrupts, writer.problem, notes=(verdict,))
