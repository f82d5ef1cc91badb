"""``python -m mvp basilisk profile|mount <config>``: the command line of :mod:`mvp.integration.basilisk`.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from mvp import scenario as scen
from mvp.cosim import fmpy_master
from mvp.cosim.campaign import GOOD_ENDINGS
from mvp.integration.basilisk import plots as basilisk_plots
from mvp.integration.basilisk.config import RESULTS_DIR, load
from mvp.integration.basilisk.mount import mount, mount_summary
from mvp.integration.basilisk.profile import profile, profile_summary, profile_table, write_scenario
from mvp.plots import save
from mvp.scenario import DOF_NAMES, DOF_UNITS, ScenarioError
from mvp.files import write_json


def cmd_profile(args) -> int:
    cfg = load(args.config)
    out_dir = Path(args.out or RESULTS_DIR / cfg.name)
    p = profile(cfg)
    name = f"{cfg.name}-profile"
    path = write_scenario(p, Path(args.scenario_out) if args.scenario_out else out_dir / f"{name}.toml")
    print(f"{cfg.name}: Basilisk, {p.config.profile.window_s:g} s of {cfg.spacecraft.step_s:g} s steps in "
          f"{p.run.wall_time_s:.2f} s wall; {len(p.kept)} line(s) kept of {len(p.candidates)}; scenario {path}")
    record, info = None, None
    if args.simulate:
        sc = scen.load(path)
        if args.no_noise:
            sc = sc.with_overrides(noise=False)
        wall0 = time.perf_counter()
        result = fmpy_master.run_closed_loop(sc)
        info = {"status": result.outcome.status, "wall_time_s": time.perf_counter() - wall0,
                "noise": sc.noise.enabled, "scenario": str(path)}
        record = result.records[-1] if result.records else None
        print(f"{sc.name}: MVP campaign {result.outcome.status} ({result.outcome.message}), "
              f"{len(result.records)} acquisitions, {info['wall_time_s']:.1f} s wall")
    table = profile_table(p, record)
    print(table)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "report.txt").write_text(table + "\n", encoding="utf-8")
    summary = profile_summary(p, record, info)
    write_json(out_dir / "profile.json", summary)
    campaign_failed = info is not None and info["status"] not in GOOD_ENDINGS
    if not args.no_plot:
        save(basilisk_plots.profile_figure(p, record), out_dir / "profile.png")
        print(f"{cfg.name}: figure {out_dir / 'profile.png'}")
    if campaign_failed:
        # the table above is where the campaign stopped, not a result: the outcome is the last line
        print(f"{cfg.name}: MVP campaign {info['status']}: {result.outcome.message}")
        return 1
    if record is not None:
        print(f"{cfg.name}: MVP after iteration {record.iteration}: max |amplitude error| "
              f"{summary['mvp']['max_amplitude_error_pct']:.3f} %, max |phase error| "
              f"{summary['mvp']['max_phase_error_deg']:.3f} deg (true phasors)")
    return 0


def cmd_mount(args) -> int:
    cfg = load(args.config)
    out_dir = Path(args.out or RESULTS_DIR / cfg.name)
    stop = args.stop_time or cfg.mount.stop_time_s
    r = mount(cfg, stop)
    print(f"{cfg.name}: {cfg.mount.mode} mount, {stop:g} s simulated in {r.run.wall_time_s:.1f} s wall: "
          f"{r.cost['per_step_us']:.0f} us per step (mount module {r.cost['mount_module_per_step_us']:.0f} us, "
          f"its FMU doStep {r.cost['fmu_do_step_per_step_us']:.1f} us)")
    summary = mount_summary(r)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_json(out_dir / "mount.json", summary)
    np.savez_compressed(out_dir / "mount.npz", time_s=r.run.time_s, wheel_speed=r.run.wheel_speed,
                        **{k: v for k, v in r.log.items()})
    rms = summary["rms_last_second"]
    for d in range(6):
        print(f"  {DOF_NAMES[d]:>3s}: rms over the last second {rms['with_hexapod'][d]:.3e} on the hexapod, "
              f"{rms['without_hexapod'][d]:.3e} hard-mounted ({DOF_UNITS[d]})")
    if not args.no_plot:
        save(basilisk_plots.mount_figure(r), out_dir / "mount.png")
        print(f"{cfg.name}: figure {out_dir / 'mount.png'}")
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m mvp basilisk", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    a = sub.add_parser("profile", help="a Basilisk spacecraft's line spectrum at the mounting point -> an MVP scenario",
                       description="Run the spacecraft of a kind = \"profile\" config, write the MVP scenario of its "
                                   "line spectrum at the mounting point (and, with --simulate, run its campaign and "
                                   "compare).")
    a.add_argument("config", help="scenarios/basilisk/<name>.toml (a name or a path)")
    a.add_argument("--out", type=Path, help="results folder (default results/basilisk/<config>)")
    a.add_argument("--scenario-out", type=Path, help="the scenario file (default <out>/<config>-profile.toml)")
    a.add_argument("--simulate", action="store_true", help="run the MVP campaign on the generated scenario")
    a.add_argument("--no-noise", action="store_true", help="with --simulate: without the accelerometer noise")
    a.add_argument("--no-plot", action="store_true")
    m = sub.add_parser("mount", help="the MVP's FMUs as a hexapod mount on a Basilisk spacecraft",
                       description="Run the spacecraft of a kind = \"mount\" config with the MVP mount module; "
                                   "plot the instrument's acceleration with and without the hexapod.")
    m.add_argument("config")
    m.add_argument("--out", type=Path, help="results folder (default results/basilisk/<config>)")
    m.add_argument("--stop-time", type=float, help="simulated seconds instead of the config's")
    m.add_argument("--no-plot", action="store_true")
    args = p.parse_args(argv)
    try:
        return cmd_profile(args) if args.command == "profile" else cmd_mount(args)
    except ScenarioError as exc:
        print(f"mvp.integration.basilisk: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
