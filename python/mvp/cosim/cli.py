"""``python -m mvp compare``: a scenario under the fmpy master and under libcosim, side by side
(:func:`mvp.cosim.libcosim_master.compare_with_fmpy`)."""
from __future__ import annotations

import argparse
import json
import sys

from mvp import scenario
from mvp.cosim import libcosim_master


def compare_main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m mvp compare",
                                description="Run a scenario under the fmpy master and under libcosim and compare "
                                            "the summaries (`python -m mvp bench` times both).")
    p.add_argument("scenario", nargs="?", default="trial2")
    p.add_argument("--coupling", default="jacobi", choices=("jacobi", "gauss-seidel"),
                   help="the fmpy master's coupling (libcosim's is Jacobi)")
    p.add_argument("--max-iterations", type=int)
    args = p.parse_args(argv)
    try:
        sc = scenario.fixed_lines(scenario.load(args.scenario), "compare")
    except scenario.ScenarioError as exc:
        print(f"mvp: {exc}", file=sys.stderr)
        return 2
    sc = sc.with_overrides(max_iterations=args.max_iterations)
    r = libcosim_master.compare_with_fmpy(sc, args.coupling)
    print("largest relative differences (summary.json, every iteration, line and DOF):")
    print(json.dumps(r["differences"], indent=2))
    print("largest absolute differences of the errors, per iteration:")
    for d in r["error_differences"]:
        print("  " + ", ".join(f"{k} {v:.3g}" if k != "iteration" else f"iteration {v}" for k, v in d.items()))
    for m in ("fmpy", "libcosim"):
        o = r["outcomes"][m]
        its = [(e["iteration"], e["max_amplitude_error_pct"], e["max_phase_error_deg"]) for e in r[m]["iterations"]]
        print(f"{m}: {o.status}, {o.simulated_time_s:.4f} s simulated, {o.wall_time_s:.2f} s wall; "
              + "; ".join(f"it {i}: {a:.6g} %, {ph:.6g} deg" for i, a, ph in its))
    return 0
