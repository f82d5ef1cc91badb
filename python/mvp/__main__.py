"""Command line: ``python -m mvp simulate trial2`` (``make simulate SCENARIO=trial2``).

Subcommands:

- ``simulate <scenario>``: run a campaign, print a progress line per iteration
  and a table like the paper's Tables 4-5, write ``results/<scenario>/<run-id>/``
  (summary.json, table.txt, series.npz, PNG figures) and ``results/<scenario>/latest``;
- ``check [<scenario> ...]``: validate scenario files (all of them by default)
  without simulating;
- ``list``: the scenarios under ``scenarios/``.

Exit status: 0 when the campaign ended as the controller intended (converged,
or all iterations done), 1 when it stopped otherwise (time limit, force limit,
FMU error, interrupted), 2 for a malformed scenario or a missing FMU.
"""
from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path

from . import report, scenario as scen
from .paths import RESULTS_DIR

#: master name -> module with ``run_closed_loop(scenario, plant, *, on_record=None, profile=False)``
MASTERS = {"fmpy": "mvp.master", "libcosim": "mvp.libcosim_master"}
GOOD_ENDINGS = ("converged", "max-iterations")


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
    c = sub.add_parser("check", help="validate scenario files without simulating")
    c.add_argument("scenarios", nargs="*", help="names or paths (default: every scenarios/*.toml)")
    sub.add_parser("list", help="list the scenarios")
    return p


def _load_master(name: str):
    try:
        return importlib.import_module(MASTERS[name])
    except ModuleNotFoundError as exc:
        raise SystemExit(f"mvp: the {name} master is not available ({exc})") from None


def _sensor_to_dof():
    """Inverse of the plant's default sensor matrix (for the spectrum figure), or None."""
    try:
        import numpy as np
        from . import model
        return np.linalg.inv(model.sensor_matrix(model.load_platform()))
    except Exception:          # the figure then shows the true acceleration only
        return None


def simulate(args: argparse.Namespace) -> int:
    from .master import check_fmus, resolve_plant
    try:
        sc = scen.load(args.scenario).with_overrides(
            seed=args.seed, noise=False if args.no_noise else None,
            max_iterations=args.max_iterations, stop_time_s=args.stop_time, update_law=args.update_law)
        plant = resolve_plant(args.plant or sc.plant.fmu)
        if not plant.rig:                   # with the rig, the scenario's plant is what the emulator runs
            sc = sc.with_overrides(plant=args.plant)
        check_fmus(sc, plant, resolve_plant(sc.controller.fmu).fmu)
    except scen.ScenarioError as exc:
        print(f"mvp: {exc}", file=sys.stderr)
        return 2
    master = _load_master(args.master)
    if args.master == "libcosim":       # libcosim's fixed-step algorithm is Jacobi: summary.json says so
        sc = master.with_coupling(sc, "jacobi")
    run = {"run_id": report.new_run_id(plant.label, sc.noise.seed), "master": args.master,
           "plant_fmu": str(plant.fmu), "controller_fmu": str(resolve_plant(sc.controller.fmu).fmu),
           "command": " ".join(["python -m mvp"] + sys.argv[1:]) if sys.argv else ""}
    writer = report.RunWriter(sc, run, args.out, log_decimation=max(1, args.log_decimation),
                              sensor_to_dof=_sensor_to_dof())
    print(f"{sc.name}: {sc.title}")
    coupling = sc.simulation.coupling if args.master == "fmpy" else "the master's own coupling"
    print(f"{sc.name}: plant {plant.fmu.name} ({plant.label}), master {args.master}, "
          f"{coupling}, step {sc.simulation.step_s:g} s, noise "
          + (f"seed {sc.noise.seed}" if sc.noise.enabled else "off") + f"; writing {writer.dir}")

    def on_record(rec):
        writer.add(rec)
        if not args.quiet:
            print(report.progress_line(rec, sc), flush=True)

    result = master.run_closed_loop(sc, plant, on_record=on_record)
    writer.run.update({k: v for k, v in (result.run or {}).items() if k != "run_id"})   # what the master adds
    out = writer.finish(result.outcome, result.series, plots=not args.no_plots)
    print()
    print(report.format_table(sc, writer.records))
    print(report.format_milestones(sc, writer.records))
    o = result.outcome
    print(f"{sc.name}: {o.status} ({o.message}); {o.simulated_time_s:.3f} s simulated in {o.wall_time_s:.2f} s "
          f"wall; results in {out}")
    return 0 if o.status in GOOD_ENDINGS else 1


def check(args: argparse.Namespace) -> int:
    names = args.scenarios or scen.available()
    bad = 0
    for name in names:
        try:
            sc = scen.load(name)
            print(f"{sc.path}: ok ({sc.n_lines} line(s), up to {sc.controller.max_iterations} iterations, "
                  f"{sc.campaign_time_s():g} s)")
        except scen.ScenarioError as exc:
            print(f"mvp: {exc}", file=sys.stderr)
            bad += 1
    return 2 if bad else 0


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.command == "simulate":
        return simulate(args)
    if args.command == "check":
        return check(args)
    for name in scen.available():
        sc = scen.load(name)
        print(f"{name:<16s} {sc.title}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
