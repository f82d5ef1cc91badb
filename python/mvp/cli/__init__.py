"""The command line: ``python -m mvp <verb>`` (``make simulate SCENARIO=trial2``).

Verbs:

- ``simulate <scenario>``: run a campaign, print a progress line per iteration
  and a table like the paper's Tables 4-5, write ``results/<scenario>/<run-id>/``
  (summary.json, table.txt, series.npz, PNG figures) and ``results/<scenario>/latest``;
- ``check [<scenario> ...]``: the same checks as ``simulate`` (the scenario file,
  the FMUs, their own parameter checks, the initial drive against the force
  limit) without simulating; warnings (e.g. a time limit shorter than the
  campaign) are printed but do not fail;
- ``list``: the scenarios under ``scenarios/`` (a broken one is named, not fatal);
- ``compare``, ``bench``, ``characterise``, ``rig``, ``ssp``, ``composite``,
  ``spacecraft``, ``export``, ``build``: the tools of the other modules, each
  with its own ``--help``.

Exit status of ``simulate``: 0 when the campaign ended as the controller
intended (converged, or all iterations done with errors that did not grow), 1
when it stopped otherwise (time limit, force limit, diverged, FMU error), 2 for
a malformed scenario, a bad option or an FMU that rejects the scenario's
values (nothing is stepped then), 128 + the signal number when interrupted
(130 for Ctrl-C, 143 for SIGTERM, 129 for SIGHUP). SIGTERM and SIGHUP are
handled like Ctrl-C: the loop stops, the rig ramps down, the summary is
written as "interrupted". The live view's Abort (``--live``) ends a run the same way, exit status
130, once the controller has ramped the drive to zero.
"""
from __future__ import annotations

import argparse
import importlib
import sys
import time
from pathlib import Path

from mvp import report
from mvp import scenario as scen
from mvp.interrupts import Interrupts
from mvp.paths import RESULTS_DIR

#: master name -> module with ``run_closed_loop(scenario, plant, *, on_record, on_start, plan)``
MASTERS = {"fmpy": "mvp.cosim.fmpy_master", "libcosim": "mvp.cosim.libcosim_master"}
#: verbs handed to a tool's command line: verb -> ("module:function(argv) -> exit code", help)
TOOLS = {
    "compare": ("mvp.cosim.cli:compare_main", "run a scenario under the fmpy and the libcosim master and compare"),
    "bench": ("mvp.cli.tools:bench_main", "time a campaign (make bench)"),
    "characterise": ("mvp.cli.tools:characterise_main", "Table 3: the virtual prototype against the simplified plant"),
    "rig": ("mvp.rig.__main__:main", "run the rig emulator behind the hardware adapter's protocol"),
    "ssp": ("mvp.integration.cli:ssp_main", "export a scenario as an SSP package (and run it in libcosim)"),
    "composite": ("mvp.integration.cli:composite_main", "build the closed-loop MVP as one FMU"),
    "spacecraft": ("mvp.integration.cli:spacecraft_main", "the spacecraft-level example"),
    "sensors": ("mvp.cli.tools:sensors_main", "accelerometer layouts: condition number and noise amplification per DOF"),
    "study-bench": ("mvp.cli.tools:study_bench_main", "the study engine's benchmark (workers, overhead)"),
    "study": ("mvp.study.cli:main", "robustness study: many campaigns with drawn plant parameters, on Dask"),
    "basilisk": ("mvp.integration.basilisk.cli:main", "Basilisk: a test profile from a spacecraft, and the MVP inside one"),
    "export": ("mvp.fmu.cli:export_main", "regenerate the source FMUs from modelica/ (make export)"),
    "build": ("mvp.fmu.cli:build_main", "compile the source FMUs into fmus/build (make fmus)"),
    "screenshots": ("mvp.cli.tools:screenshots_main", "the live view's and report.html's screenshots (make screenshots)"),
}


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m mvp", description="6-MVP co-simulation campaigns.")
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("simulate", help="run a scenario's campaign",
                       description="Run a scenario: plant FMU + controller FMU (+ noise) until the controller "
                                   "converges, finishes its iterations, or the time limit.")
    s.add_argument("scenario", help="scenario name (scenarios/<name>.toml) or path to a .toml file")
    s.add_argument("--plant", help="plant FMU instead of the scenario's: simplified | prototype | rig | "
                                   "a model name under fmus/build | a path to an .fmu")
    s.add_argument("--master", choices=sorted(MASTERS), default="fmpy", help="co-simulation master (default fmpy)")
    s.add_argument("--seed", type=int, help="noise seed instead of the scenario's")
    s.add_argument("--no-noise", action="store_true", help="no accelerometer noise and no ADC")
    s.add_argument("--max-iterations", type=int, help="iterations after F0 instead of the scenario's")
    s.add_argument("--stop-time", type=float, help="time limit in simulated seconds instead of the scenario's")
    s.add_argument("--update-law", choices=sorted(scen.UPDATE_LAWS),
                   help="controller update instead of the scenario's: fixed (the paper's eq. 12) | "
                        "secant (this project's: the model corrected by secant steps)")
    s.add_argument("--out", type=Path, default=RESULTS_DIR,
                   help=f"results directory (default {RESULTS_DIR}); the run goes to <out>/<scenario>/<run-id>")
    s.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    s.add_argument("--log-decimation", type=int, default=1,
                   help="keep every N-th sample in series.npz (default 1: full rate)")
    s.add_argument("--quiet", action="store_true", help="no progress lines (the final table is still printed)")
    s.add_argument("--live", action="store_true",
                   help="serve the operator's live view (phase, errors, spectrum, leg forces, Abort) on 127.0.0.1 "
                        "while the campaign runs; the address is printed (python/mvp/live/README.md)")
    s.add_argument("--port", type=int, default=0, help="the live view's port (default 0: a free one)")
    s.add_argument("--realtime", type=float, nargs="?", const=1.0, metavar="FACTOR",
                   help="pace the loop at FACTOR simulated seconds per wall second (default 1 when given "
                        "without a value; the environment variable MVP_REALTIME does the same)")
    c = sub.add_parser("check", help="validate scenarios (file, FMUs, the FMUs' own checks) without simulating")
    c.add_argument("scenarios", nargs="*", help="names or paths (default: every scenarios/*.toml)")
    c.add_argument("--plant", help="check against this plant instead of the scenario's")
    ls = sub.add_parser("list", help="list the scenarios (--runs: the runs under --out, and which were abandoned)")
    ls.add_argument("--runs", action="store_true", help="list the runs and studies' runs under --out with their "
                                                        "status; a run whose process is gone says abandoned")
    ls.add_argument("--out", type=Path, default=RESULTS_DIR, help=f"results directory (default {RESULTS_DIR})")
    f = sub.add_parser("frf", help="measure the plant's (or the rig's) 6x6 FRF with a multisine, before a test",
                       description="Broadband FRF: periodic multisine leg drives, the H1 estimator with coherence "
                                   "(mvp.frf); compared at the scenario's lines with the controller's model.")
    f.add_argument("scenario", help="scenario name or path (its plant, noise and lines)")
    f.add_argument("--plant", help="plant instead of the scenario's (as for simulate; rig: through the adapter)")
    f.add_argument("--no-noise", action="store_true", help="no accelerometer noise and no ADC")
    from mvp.frf import FRFSettings
    d = FRFSettings()                   # the defaults live there, with why
    f.add_argument("--band", type=float, nargs=2, metavar=("F_MIN", "F_MAX"), default=(d.f_min_Hz, d.f_max_Hz),
                   help=f"excited band in Hz (default {d.f_min_Hz:g} {d.f_max_Hz:g})")
    f.add_argument("--period", type=float, default=d.period_s, help="multisine period in s: resolution 1/period "
                                                                    f"(default {d.period_s:g} s, {1 / d.period_s:g} Hz)")
    f.add_argument("--patterns", type=int, default=d.patterns,
                   help=f"independent drive patterns, >= 6 (default {d.patterns})")
    f.add_argument("--periods", type=int, default=d.periods, help=f"recorded periods per pattern (default {d.periods})")
    f.add_argument("--settle", type=float, default=d.settle_s, help=f"settling per pattern in s (default {d.settle_s:g})")
    f.add_argument("--level", type=float, default=d.leg_force_rms_N,
                   help=f"leg force rms in N (default {d.leg_force_rms_N:g})")
    f.add_argument("--seed", type=int, default=d.seed, help=f"phases' seed (default {d.seed})")
    f.add_argument("--out", type=Path, default=RESULTS_DIR, help=f"results directory (default {RESULTS_DIR})")
    f.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    k = sub.add_parser("calibrate", help="calibrate the accelerometers in situ and write a calibration file",
                       description="Run only the in-situ calibration of a scenario (its drives on its plant or "
                                   "rig, the channels' axes refined by least squares on the rigid-body "
                                   "constraint with the [sensors] class as the prior) and write the calibration "
                                   "file a later scenario names ([sensors] calibration = \"<file>\").")
    k.add_argument("scenario", help="scenario name or path (its plant, [sensors] class, lines, timing and noise)")
    k.add_argument("--plant", help="plant instead of the scenario's (as for simulate; rig: through the adapter)")
    k.add_argument("--no-noise", action="store_true", help="no accelerometer noise and no ADC")
    k.add_argument("--out", type=Path, help="the calibration file to write (default "
                                            f"{RESULTS_DIR}/<scenario>/calibration.toml)")
    for verb, (_, text) in TOOLS.items():
        sub.add_parser(verb, help=text, add_help=False)
    return p


def _fail(message: str, code: int = 2) -> int:
    print(f"mvp: {message}", file=sys.stderr)
    return code


def end_of_run(name: str, o, out: Path, interrupts: Interrupts, problem: str | None, notes=()) -> int:
    """The end of a ``simulate`` (a campaign, a survey, a sweep) once its results are written: the
    outcome's line and ``notes`` (e.g. a verdict) on stdout, what went wrong on stderr, and the exit
    code: 0 for a good ending (:data:`mvp.cosim.campaign.GOOD_ENDINGS`), 1 for another ending or
    results that could not all be written (``problem``), 128 + the signal when interrupted."""
    from mvp.cosim.campaign import GOOD_ENDINGS
    print(f"{name}: {o.status} ({o.message}); {o.simulated_time_s:.3f} s simulated in {o.wall_time_s:.2f} s "
          f"wall; results in {out}")
    for note in notes:
        if note:
            print(note)
    if o.status == "interrupted":
        print(f"mvp: {o.message}; results in {out}", file=sys.stderr)
        return interrupts.exit_code()
    if problem:                          # a full disk at the end: what went where
        return _fail(problem, 1)
    if o.status not in GOOD_ENDINGS:
        return _fail(f"{name} ended {o.status}: {o.message}", 1)
    return 0


def start_live_view(live, name: str) -> None:
    """Serve the live view (``simulate --live``) and print its address, for a campaign or a sweep."""
    live.start()
    print(f"{name}: live view at {live.url} (Abort: POST {live.url}api/abort)", flush=True)


def record_failure(writer, exc: BaseException, interrupts: Interrupts) -> None:
    """A survey's or a sweep's run that raised ``exc`` before its writer finished: its summary says
    ``interrupted`` (Ctrl-C and the handled signals) or ``error`` with the exception's text."""
    from mvp.records import Outcome
    if writer.finished:
        return
    status = "interrupted" if isinstance(exc, KeyboardInterrupt) else "error"
    writer.finish(Outcome(status=status, message=interrupts.describe() if status == "interrupted" else str(exc)),
                  None, plots=False)


def _load_master(name: str):
    try:
        return importlib.import_module(MASTERS[name])
    except ModuleNotFoundError as exc:
        raise SystemExit(f"mvp: the {name} master is not available ({exc})") from None


def _sensor_to_dof(p):
    """The least-squares map of the controller's layout (6 x nSensors: the channel count and
    calibration the scenario gives the controller), for the spectrum figure; None if it cannot be
    built."""
    try:
        from mvp import model
        return model.controller_sensor_map(p.physics_fmu, p.controller_values)
    except Exception:          # the figure then shows the true acceleration only
        return None


def _prepare(name: str, plant_name: str | None, overrides: dict):
    """Scenario -> plan, with every check ``simulate`` makes before stepping (ScenarioError)."""
    from mvp.cosim import campaign
    sc = scen.load(name)
    if overrides:
        sc = sc.with_overrides(**overrides)
    plant = None
    if plant_name:
        try:
            plant = campaign.resolve_plant(plant_name)
        except campaign.PlantError as exc:
            raise scen.ScenarioError(sc.path, "plant.fmu (--plant)", "a plant FMU", str(exc)) from None
        if not plant.rig:              # with the rig, the scenario's plant is what the emulator runs
            sc = sc.with_overrides(plant=plant_name)
    p = campaign.plan(sc, plant)
    campaign.preflight(p)
    return p


def _check_options(args) -> None:
    if args.log_decimation < 1:
        raise ValueError(f"--log-decimation must be an integer >= 1, not {args.log_decimation}")
    if args.out.exists() and not args.out.is_dir():
        raise ValueError(f"--out {args.out} is a file; it must be a directory (or not exist yet)")
    if not 0 <= args.port <= 65535:
        raise ValueError(f"--port must be an integer from 0 to 65535, not {args.port}")
    if args.realtime is not None and not 0 < args.realtime < float("inf"):
        raise ValueError(f"--realtime must be a positive number of simulated seconds per wall second, "
                         f"not {args.realtime:g}")
    if args.master != "fmpy" and (args.live or args.realtime is not None):
        raise ValueError(f"--{'live' if args.live else 'realtime'} needs the fmpy master, not --master {args.master}")


def simulate(args: argparse.Namespace) -> int:
    from mvp.records import Outcome
    from mvp.files import check_results_folder, new_run_id
    from mvp.writer import RunWriter
    interrupts = Interrupts().install()
    writer = live = None
    try:
        _check_options(args)
        p = _prepare(args.scenario, args.plant, dict(
            seed=args.seed, noise=False if args.no_noise else None, max_iterations=args.max_iterations,
            stop_time_s=args.stop_time, update_law=args.update_law))
        for w in scen.warnings(p.scenario):
            print(f"mvp: warning: {w}", file=sys.stderr)
        sc = p.scenario
        if args.master == "libcosim" and not p.jacobi:   # libcosim's fixed-step algorithm is Jacobi
            from mvp.cosim.libcosim_master import with_coupling
            from mvp.cosim.campaign import plan as make_plan
            p = make_plan(with_coupling(sc, "jacobi"), p.plant)
            sc = p.scenario
        master = _load_master(args.master)
        check_results_folder(Path(args.out) / sc.name, f"--out {args.out}")
        _note_abandoned(Path(args.out) / sc.name, "the next run of " + sc.name)
        run = {"run_id": new_run_id(p.plant.label, sc.noise.seed), "master": args.master,
               "command": " ".join(["python -m mvp"] + sys.argv[1:]) if sys.argv else ""}
        if sc.stepped is not None:       # a stepped-sine survey: a campaign per step (mvp.cosim.stepped)
            from mvp.cli.survey import simulate_survey
            return simulate_survey(args, p, master, interrupts, run)
        if sc.sweep is not None:         # a closed-loop swept sine: the SweepController FMU (mvp.cosim.swept)
            from mvp.cli.sweep import simulate_sweep
            return simulate_sweep(args, p, master, interrupts, run)
        if args.live:            # its port and the controller's enable input, refused before anything is written
            from mvp.live import LiveView
            live = LiveView(p, run, port=args.port)
        writer = RunWriter(sc, run, args.out, log_decimation=args.log_decimation,
                           sensor_to_dof=_sensor_to_dof(p))
        print(f"{sc.name}: {sc.title}")
        print(f"{sc.name}: plant {p.plant.fmu.name} ({p.plant.label}), master {args.master}, "
              f"{sc.simulation.coupling}, step {p.step_s:g} s, noise "
              + (f"seed {sc.noise.seed}" if sc.noise.enabled else "off") + f"; writing {writer.dir}")
        _print_capability(p)
        if live is not None:
            start_live_view(live, sc.name)
        if sc.sensors.calibration == "self":
            print(f"{sc.name}: calibrating the accelerometers in situ (six patterns at every line) before the "
                  f"campaign", flush=True)

        def on_record(rec):
            writer.add(rec)
            if not args.quiet:
                print(report.progress_line(rec, sc), flush=True)

        extra = {}
        if args.master == "fmpy":            # the pre-drive phases' lines, the live view, the pacing
            from mvp.phases import progress_printer
            printer = None if args.quiet else progress_printer(sc.name, p.controller_values)
            extra = {"on_progress": _fan_out(printer, live and live.progress), "realtime": args.realtime}
            if live is not None:
                extra["operator"] = live.operator
        on_start = writer.started
        if sc.sensors.calibration == "self" and not args.quiet:      # its drives run before the campaign's
            calibration_began = time.perf_counter()

            def on_start():
                writer.started()
                print(f"{sc.name}: calibration done in {time.perf_counter() - calibration_began:.1f} s wall; "
                      f"the campaign starts", flush=True)
        result = master.run_closed_loop(sc, p.plant, on_record=on_record, on_start=on_start, plan=p, **extra)
        writer.run.update({k: v for k, v in result.run.items() if k != "run_id"})   # what the master adds
        o = result.outcome
        if interrupts.signum is not None and o.status == "interrupted":
            o.message = interrupts.describe()
        if live is not None:
            live.finish(o.status, o.message, report.format_verdict(sc, result.run["verdict"]).splitlines()
                        if result.run.get("verdict") else None,
                        (result.run.get("controller_report") or {}).get("sensors"))
        out = writer.finish(o, result.series, plots=not args.no_plots)
    except (scen.ScenarioError, ValueError) as exc:
        if writer is not None:
            writer.finish(Outcome(status="error", message=str(exc)), None, plots=False)
        return _fail(str(exc))
    except RuntimeError as exc:          # an FMU or the rig failed outside the loop (e.g. at start-up)
        if writer is not None:
            writer.finish(Outcome(status="error", message=str(exc)), None, plots=False)
        return _fail(str(exc).splitlines()[0] if str(exc) else type(exc).__name__, 1)
    except OSError as exc:               # the results could not be written while running (e.g. a full disk)
        if writer is not None and not writer.finished:
            try:
                writer.finish(Outcome(status="error", message=f"writing the results failed: {exc}"), None,
                              plots=False)
            except OSError:
                pass
        return _fail(f"writing the results failed: {exc}", 1)
    except KeyboardInterrupt:
        if writer is not None and not writer.finished:
            writer.finish(Outcome(status="interrupted", message=interrupts.describe()), None, plots=False)
        print(f"mvp: {interrupts.describe()}" + (f"; results in {writer.dir}" if writer else ""), file=sys.stderr)
        return interrupts.exit_code()
    finally:
        if live is not None:
            live.close()
    print()
    print(report.format_table(sc, writer.records))
    print(report.format_milestones(sc, writer.records))
    if result.run.get("verdict"):
        print(report.format_verdict(sc, result.run["verdict"]))
    if result.run.get("adc_clipped_samples"):
        print(f"mvp: warning: the ADC clipped {result.run['adc_clipped_samples']} sensor samples", file=sys.stderr)
    return end_of_run(sc.name, o, out, interrupts, writer.problem)


def _fan_out(*callbacks):
    """One callback calling each of ``callbacks`` that is not None (None if none is)."""
    callbacks = [c for c in callbacks if c]
    if not callbacks:
        return None
    if len(callbacks) == 1:
        return callbacks[0]

    def each(*args):
        for c in callbacks:
            c(*args)
    return each


def _note_abandoned(scenario_dir: Path, found_by: str) -> None:
    """Mark the runs under ``scenario_dir`` whose process is gone as abandoned (mvp.liveness), and say so."""
    from mvp import liveness
    for run_dir, reason in liveness.abandoned_runs(scenario_dir):
        liveness.mark_abandoned(run_dir, found_by)
        print(f"mvp: note: {run_dir} was abandoned: {reason}; its summary now says so", file=sys.stderr)


def _print_capability(p) -> None:
    """The measurement capability per DOF (95 %) the layout, the calibration and the chain allow,
    and the DOFs that cannot be verified at the paper's tolerance (nothing without a budget)."""
    from mvp.cosim import campaign
    from mvp.uncertainty import format_capability
    if p.calibration is None:           # no sensors' class stated: nothing to say beyond the noise
        return
    for line in format_capability(p.scenario, campaign.expected_budget(p)):
        print(line)


def check(args: argparse.Namespace) -> int:
    names = args.scenarios or scen.available()
    bad = 0
    for name in names:
        try:
            p = _prepare(name, args.plant, {})
            sc = p.scenario
            if sc.stepped is not None:   # a survey: every step's campaign checked as simulate does
                from mvp.cosim.stepped import step_plans
                step_plans(p)
                print(f"{sc.path}: ok (stepped sine, {sc.stepped.n_steps} steps {sc.stepped.frequencies_Hz[0]:g}-"
                      f"{sc.stepped.frequencies_Hz[-1]:g} Hz, each up to {sc.controller.max_iterations} iterations "
                      f"and {sc.campaign_time_s():g} s)")
            elif sc.sweep is not None:
                print(f"{sc.path}: ok (swept sine {sc.sweep.start_Hz:g}-{sc.sweep.stop_Hz:g} Hz, {sc.sweep.duration_s:.1f} s, "
                      f"H from {sc.sweep.h_source})")
            else:
                print(f"{sc.path}: ok ({sc.n_lines} line(s), up to {sc.controller.max_iterations} iterations, "
                      f"{sc.campaign_time_s():g} s)")
            for w in scen.warnings(sc):
                print(f"{sc.path}: warning: {w}")
            _print_capability(p)
        except scen.ScenarioError as exc:
            print(f"mvp: {exc}", file=sys.stderr)
            bad += 1
    return 2 if bad else 0


def measure_frf(args: argparse.Namespace) -> int:
    import numpy as np
    from mvp import frf, model
    from mvp.cosim.openloop import measure_frf as run
    from mvp.files import check_results_folder, new_run_id, write_json, write_npz
    interrupts = Interrupts().install()
    try:
        if args.out.exists() and not args.out.is_dir():
            raise ValueError(f"--out {args.out} is a file; it must be a directory (or not exist yet)")
        p = _prepare(args.scenario, args.plant, {"noise": False} if args.no_noise else {})
        settings = frf.FRFSettings(f_min_Hz=args.band[0], f_max_Hz=args.band[1], period_s=args.period,
                                   patterns=args.patterns, periods=args.periods, settle_s=args.settle,
                                   leg_force_rms_N=args.level, seed=args.seed)
        settings.check(p.step_s)
        sc = p.scenario
        check_results_folder(Path(args.out) / sc.name, f"--out {args.out}", latest=False)   # before measuring
        print(f"{sc.name}: FRF of {p.plant.fmu.name} ({p.plant.label}), {settings.f_min_Hz:g}-"
              f"{settings.f_max_Hz:g} Hz every {1 / settings.period_s:g} Hz, {settings.patterns} patterns")
        result = run(p, settings, noise=not args.no_noise)
    except (scen.ScenarioError, ValueError) as exc:
        return _fail(str(exc))
    except KeyboardInterrupt:
        return _fail(interrupts.describe(), interrupts.exit_code())
    except RuntimeError as exc:
        return _fail(str(exc).splitlines()[0], 1)
    known = model.parameter_defaults(p.controller_fmu)
    ctrl_model = model.load_platform(p.controller_fmu, **{k: v for k, v in sc.controller.model.items() if k in known})
    lines = [ln.frequency_Hz for ln in sc.lines]
    on_bins = [f for f in lines if abs(f * settings.period_s - round(f * settings.period_s)) < 1e-9
               and settings.f_min_Hz <= f <= settings.f_max_Hz]
    model_H = np.array([model.frf_accel_per_force(ctrl_model, f) for f in on_bins])
    table = frf.line_comparison(result, on_bins, model_H) if on_bins else []
    out = Path(args.out) / sc.name / ("frf-" + new_run_id(p.plant.label, settings.seed))

    def write_frf(out: Path) -> None:
        out.mkdir(parents=True, exist_ok=True)
        arrays = dict(frequency_Hz=result.frequency_Hz, accel_per_force=result.accel_per_force,
                      coherence=result.coherence, condition=result.condition,
                      true_accel_per_force=result.true_accel_per_force)
        write_npz(out / "frf.npz", arrays)
        write_json(out / "summary.json", {"scenario": sc.name, "plant_fmu": str(p.plant.fmu),
                                          "status": "clipped" if result.adc_clipped else "measured",
                                          "adc_clipped": result.adc_clipped,
                                          "settings": settings, "noise": not args.no_noise,
                                          "against_the_controllers_model": table,
                                          "min_coherence": float(np.nanmin(result.coherence)),
                                          "max_condition": float(result.condition.max())})
        if not args.no_plots:
            from mvp import frf_plots, plots
            full_model = np.array([model.frf_accel_per_force(ctrl_model, f) for f in result.frequency_Hz])
            modes = model.modal_frequencies_hz(ctrl_model)
            title = f"{sc.name} ({p.plant.label})"
            for what in ("magnitude", "phase"):
                plots.save(frf_plots.frf_matrix(result, what, full_model, lines, modes, title), out / f"frf_{what}.png")
            plots.save(frf_plots.coherence(result, lines, settings.patterns * settings.periods, title),
                       out / "frf_coherence.png")

    try:
        write_frf(out)
    except OSError as exc:               # late (a full disk): the measurement is not lost, it goes elsewhere
        from mvp.files import fallback_folder
        elsewhere = fallback_folder(sc.name, out.name)
        try:
            write_frf(elsewhere)
        except OSError as again:
            return _fail(f"could not write the FRF in {out} ({exc.strerror or exc}) nor in {elsewhere} "
                         f"({again.strerror or again}): the measurement is lost", 1)
        for row in table:
            print(f"  {row['frequency_Hz']:g} Hz: measured vs the controller's model: "
                  f"{row['max_amplitude_error_pct']:.2f} %, {row['max_phase_error_deg']:.2f} deg")
        return _fail(f"could not write the FRF in {out} ({exc.strerror or exc}); written to {elsewhere} instead", 1)
    for row in table:
        print(f"  {row['frequency_Hz']:g} Hz: measured vs the controller's model: {row['max_amplitude_error_pct']:.2f} %"
              f", {row['max_phase_error_deg']:.2f} deg; coherence >= {row['min_coherence']:.4f}, "
              f"cond(Gxx) {row['condition']:.3g}")
    print(f"{sc.name}: FRF written to {out}")
    if result.adc_clipped:               # flagged, not trusted: the summary says "clipped"
        return _fail(f"frf: {frf.saturation_text(result.adc_clipped)}", 1)
    return 0


def calibrate(args: argparse.Namespace) -> int:
    from mvp import calibration
    from mvp.cosim import campaign
    from mvp.uncertainty import budget, format_capability
    interrupts = Interrupts().install()
    try:
        p = _prepare(args.scenario, args.plant, {"noise": False} if args.no_noise else {})
        sc = p.scenario
        if p.calibration is None:
            raise scen.ScenarioError(sc.path, "sensors.sensitivity_tolerance", "the sensors' class "
                                     "(sensitivity_tolerance, transverse_tolerance, misalignment_deg: the "
                                     "calibration's prior)")
        out = args.out or RESULTS_DIR / sc.name / "calibration.toml"
        if out.exists() and out.is_dir():
            raise ValueError(f"--out {out} is a directory; it must be a file")
        print(f"{sc.name}: calibrating {len(p.calibration.direction)} accelerometer channels in situ on "
              f"{p.plant.fmu.name} ({p.plant.label})", flush=True)
        with campaign.Campaign(p, "calibrate") as cp:
            if sc.sensors.calibration != "self":
                cp.calibrate()
        c = cp.calibration
        out.parent.mkdir(parents=True, exist_ok=True)
        calibration.write_calibration(c, out)
    except (scen.ScenarioError, ValueError) as exc:
        return _fail(str(exc))
    except KeyboardInterrupt:
        return _fail(interrupts.describe(), interrupts.exit_code())
    except (RuntimeError, OSError) as exc:
        return _fail(str(exc).splitlines()[0], 1)
    for line in format_capability(sc, budget(sc, c)):
        print(line)
    if c.excluded:
        print(f"{sc.name}: implausible after calibration (left out): channel(s) {', '.join(map(str, c.excluded))}")
    print(f"{sc.name}: calibration written to {out} (name it in a scenario: [sensors] calibration = \"{out}\")")
    return 0


def list_scenarios() -> int:
    good, broken = scen.load_all()
    for sc in good:
        print(f"{sc.name:<22s} {sc.title}")
    for exc in broken:
        print(f"mvp: broken scenario: {exc}", file=sys.stderr)
    return 2 if broken else 0


def list_runs(out: Path) -> int:
    """The runs under ``out`` (``<scenario>/<run-id>`` and ``studies/<study>/<run-id>``), oldest
    first, with their status; a run that says starting or running but whose process is gone is
    listed as abandoned (mvp.liveness), with why."""
    import json
    from mvp import liveness
    folders = sorted(p.parent for p in Path(out).glob("*/*/summary.json")) + sorted(
        p.parent for p in Path(out).glob("studies/*/*/summary.json"))
    for d in folders:
        if d.is_symlink():
            continue
        try:
            s = json.loads((d / "summary.json").read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            print(f"{d.relative_to(out)}  unreadable summary ({exc})")
            continue
        reason = liveness.abandoned(s)
        status = f"abandoned ({s.get('status')} but {reason})" if reason else s.get("status", "(an FRF)")
        print(f"{d.relative_to(out)}  {status}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """The command line; a scenario error a tool did not catch is one line and exit code 2, an
    interruption no command caught one line and 128 + the signal (``python -m mvp`` installs the
    handlers before anything is imported, see :mod:`mvp.__main__`)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        return _main(argv)
    except scen.ScenarioError as exc:
        return _fail(str(exc))
    except KeyboardInterrupt:
        interrupts = Interrupts()           # the signal some instance received (Interrupts.received)
        return _fail(interrupts.describe(), interrupts.exit_code())


def _main(argv: list[str]) -> int:
    if argv and argv[0] in TOOLS:
        module, _, function = TOOLS[argv[0]][0].partition(":")
        return getattr(importlib.import_module(module), function)(argv[1:])
    args = _parser().parse_args(argv)
    if args.command == "simulate":
        return simulate(args)
    if args.command == "check":
        return check(args)
    if args.command == "frf":
        return measure_frf(args)
    if args.command == "calibrate":
        return calibrate(args)
    if args.runs:
        return list_runs(args.out)
    return list_scenarios()


if __name__ == "__main__":
    sys.exit(main())
