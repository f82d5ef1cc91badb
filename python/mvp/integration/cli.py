"""The command lines of the integration tools: ``python -m mvp ssp``, ``composite`` and ``spacecraft``
(each with its own ``--help``; :mod:`mvp.cli` hands them their arguments)."""
from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from fmpy.validation import validate_fmu

from mvp import paths, scenario
from mvp.cosim import fmpy_master
from mvp.cosim.libcosim_master import with_coupling
from mvp.integration import composite, spacecraft, ssp
from mvp.paths import RESULTS_DIR
from mvp.scenario import ScenarioError


def _fail(message: str, code: int = 2) -> int:
    print(f"mvp: {message}", file=sys.stderr)
    return code


def ssp_main(argv: list[str] | None = None) -> int:
    """``python -m mvp ssp``: exit 2 (one line) for a scenario or an --out that cannot be packaged,
    1 for an invalid package or a failed run."""
    p = argparse.ArgumentParser(prog="python -m mvp ssp", description="Export a scenario as an SSP package.")
    p.add_argument("scenario")
    p.add_argument("--out", type=Path, help="the .ssp to write (default results/<scenario>/<scenario>.ssp)")
    p.add_argument("--simulate", action="store_true",
                   help="also run the package with libcosim's SSP loader and compare its final amplitudes and "
                        "phases with the fmpy master's (same scenario, no noise, Jacobi coupling)")
    args = p.parse_args(argv)
    try:
        sc = scenario.fixed_lines(scenario.load(args.scenario), "ssp")
        out = ssp.export(sc, args.out or RESULTS_DIR / sc.name / f"{sc.name}.ssp")
    except (ValueError, OSError) as exc:         # a scenario error (ScenarioError), the rig, an unwritable --out
        return _fail(str(exc))
    except RuntimeError as exc:                  # an FMU failed (an in-situ calibration's drives)
        return _fail(str(exc).splitlines()[0], 1)
    problems = ssp.validate(out)
    print(f"{out}: " + ("valid (SSP 1.0 schema, fmpy's reader)" if not problems else "INVALID"))
    for problem in problems:
        print("  " + problem)
    if args.simulate and not problems:
        try:
            ref = fmpy_master.run_closed_loop(with_coupling(sc.with_overrides(noise=False), "jacobi"))
            last = ref.records[-1]
            t0 = time.perf_counter()
            got = ssp.simulate_with_libcosim(out, last.time_s)
        except RuntimeError as exc:
            return _fail(str(exc).splitlines()[0], 1)
        wall = time.perf_counter() - t0
        rel = float(np.max(np.abs(got["measAmp"] / last.measured_amplitude - 1.0)))
        dphi = float(np.max(np.abs(got["measPhase"] - last.measured_phase_deg)))
        print(f"libcosim from the .ssp, {last.time_s:g} s simulated in {wall:.1f} s: iteration {got['iteration']}, "
              f"{got['acquisitions']} acquisitions (fmpy master: {len(ref.records)}); final amplitudes within "
              f"{100 * rel:.3g} %, phases within {dphi:.3g} deg of the fmpy master's (no noise, Jacobi)")
        if rel > 1e-4 or dphi > 0.01:
            return 1
    return 1 if problems else 0


def composite_main(argv: list[str] | None = None) -> int:
    """``python -m mvp composite``: exit 2 (one line) for a scenario that cannot be built, 1 for an
    FMU that fmpy's validation finds a problem in."""
    p = argparse.ArgumentParser(prog="python -m mvp composite", description=composite.__doc__.splitlines()[0])
    p.add_argument("scenario")
    p.add_argument("--out", type=Path, help="the FMU to write (default fmus/build/MVPClosedLoop-<scenario>.fmu)")
    p.add_argument("--mounting-height", type=float, default=0.0, help="interface point above O (m)")
    args = p.parse_args(argv)
    try:
        sc = scenario.fixed_lines(scenario.load(args.scenario), "composite")
        out = composite.build(sc, args.out or paths.BUILD_DIR / f"MVPClosedLoop-{sc.name}.fmu", args.mounting_height)
    except (ValueError, OSError) as exc:     # a scenario error (ScenarioError), the rig, a missing FMU, --out
        print(f"mvp: {exc}", file=sys.stderr)
        return 2
    except RuntimeError as exc:              # an FMU failed (an in-situ calibration's drives)
        print(f"mvp: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 1
    problems = validate_fmu(str(out))
    print(f"{out}: " + ("fmpy's validation found no problem" if not problems else "INVALID"))
    for problem in problems:
        print("  " + problem)
    return 1 if problems else 0


def spacecraft_main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m mvp spacecraft", description=spacecraft.__doc__.splitlines()[0])
    p.add_argument("scenario", nargs="?", default="instrument-on-isolator",
                   help="a name under scenarios/spacecraft/ or a path")
    p.add_argument("--master", choices=("fmpy", "libcosim", "both"), default="both")
    p.add_argument("--stop-time", type=float, help="simulated time instead of the file's (s)")
    p.add_argument("--no-plot", action="store_true")
    args = p.parse_args(argv)
    try:
        sc = spacecraft.load(args.scenario)
    except ScenarioError as exc:
        print(f"mvp.integration.spacecraft: {exc}")
        return 2
    if args.stop_time:
        sc = replace(sc, stop_time_s=args.stop_time)
    runs = []
    for master in (("fmpy", "libcosim") if args.master == "both" else (args.master,)):
        run = spacecraft.run_fmpy(sc) if master == "fmpy" else spacecraft.run_libcosim(sc)
        out = spacecraft.write_results(sc, run, plot=not args.no_plot)
        print(f"{sc.name}: {master}, {run.time_s[-1]:.3f} s simulated in {run.wall_time_s:.2f} s wall; {out}")
        runs.append(run)
    print(spacecraft.format_table(spacecraft.line_table(sc, runs[-1])))
    if len(runs) == 2:
        a, b = runs
        worst = max(float(np.max(np.abs(a.signals[k] - b.signals[k]))) / max(float(np.max(np.abs(a.signals[k]))), 1e-300)
                    for k in a.signals)
        print(f"{sc.name}: fmpy vs libcosim, largest difference of any logged signal / its peak: {worst:.3g}")
    return 0
