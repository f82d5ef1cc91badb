"""The command lines of the top-level tools (``python -m mvp bench``, ``characterise``, ``sensors``,
``screenshots``, and the study engine's benchmark ``python -m mvp study-bench``): options parsed here,
the work done by each module's ``command``, so that no library module parses arguments."""
from __future__ import annotations

import argparse
from pathlib import Path

from mvp import bench, characterise, sensors
from mvp.live import screenshots
from mvp.paths import SCENARIOS_DIR
from mvp.study import bench as study_bench



def sensors_main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mvp sensors", description=sensors.__doc__.splitlines()[0])
    parser.add_argument("--class", dest="sensor_class", nargs=3, type=float, metavar=("SENS", "TRANS", "MIS_DEG"),
                        default=(0.01, 0.01, 0.5),
                        help="the sensors' tolerance class: sensitivity and transverse (relative) and misalignment "
                             "(deg) half-widths (default 0.01 0.01 0.5)")
    parser.add_argument("--scenario", default="trial2", help="the scenario whose targets the capability study "
                                                             "takes (default trial2)")
    parser.add_argument("--tolerance", nargs=2, type=float, metavar=("AMP_PCT", "PHASE_DEG"), default=None,
                        help="the tolerance to verify (default the scenario's, else 1 %% and 1 deg)")
    parser.add_argument("--noise", type=float, default=1e-5,
                        help="std of each phasor component of a channel, m/s2 (default 1e-5)")
    args = parser.parse_args(argv)
    try:
        return sensors.command(**vars(args))
    except ValueError as exc:
        parser.error(str(exc))


def characterise_main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mvp characterise", description=characterise.__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="sim-table4")
    parser.add_argument("--effects", action="store_true",
                        help="only the per-effect table (each effect of the prototype alone, all on, all off)")
    parser.add_argument("--cosim", action="store_true",
                        help="add co-simulated rows (every effect on and off) to the per-effect table")
    parser.add_argument("--scale", type=float, nargs="+", default=None,
                        help="finite-motion tables at these multiples of the targets, every effect off "
                             "(default 1 1000 3000 unless --effects)")
    args = parser.parse_args(argv)
    return characterise.command(**vars(args))


def bench_main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m mvp bench", description=bench.__doc__.splitlines()[0])
    p.add_argument("scenario", nargs="?", default="trial2")
    p.add_argument("--plant", help="plant instead of the scenario's (as for simulate)")
    p.add_argument("--repeat", type=int, default=3, help="plain runs (alternating with profiled ones); the fastest is reported")
    p.add_argument("--realtime", type=float, default=None, metavar="F",
                   help="also run the campaign paced at F simulated s per wall s and print the timing log")
    p.add_argument("--rig-runs", type=int, default=0, metavar="N",
                   help="instead: N campaigns of trial2-rig-realtime (the real-time rig), one line each")
    p.add_argument("--lead", type=int, help="with --rig-runs: the command lead (samples) instead of the scenario's")
    p.add_argument("--factor", type=float, help="with --rig-runs: the rig's clock factor instead of the scenario's")
    p.add_argument("--json", dest="json_path", metavar="FILE", help="also write the figures to this JSON file")
    p.add_argument("--no-libcosim", action="store_true", help="skip the row timing the same campaign under libcosim")
    p.add_argument("--no-live", action="store_true",
                   help="skip the row timing the live view's cost (the campaign with and without --live)")
    p.add_argument("--no-prototype", action="store_true",
                   help="skip the row timing the campaign on the virtual prototype (takes minutes)")
    args = p.parse_args(argv)
    return bench.command(**vars(args))


def screenshots_main(argv: list[str] | None = None) -> int:
    a = argparse.ArgumentParser(prog="python -m mvp screenshots", description=screenshots.__doc__.split("\n\n")[0])
    a.add_argument("--scenario", default=str(SCENARIOS_DIR / "studies" / "bases" / "quick-trial2.toml"))
    a.add_argument("--iterations", type=int, default=6, help="iterations after F0 (default 6)")
    a.add_argument("--at", type=int, default=5, help="photograph the live page at this many acquisitions (default 5)")
    a.add_argument("--out", type=Path, default=screenshots.OUT_DIR, help=f"where the PNGs go (default {screenshots.OUT_DIR})")
    a.add_argument("--chromium", type=Path, default=screenshots.CHROMIUM, help=f"the browser (default {screenshots.CHROMIUM})")
    args = a.parse_args(argv)
    return screenshots.command(**vars(args))


def study_bench_main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m mvp study-bench", description=study_bench.__doc__.split("\n\n")[0])
    p.add_argument("study", nargs="?", default="quick-payload", help="a study (default quick-payload)")
    p.add_argument("--samples", type=int, default=200, help="samples per run (default 200)")
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2], help="worker counts to run (default 1 2)")
    p.add_argument("--progress", action="store_true", help="show the progress bars")
    args = p.parse_args(argv)
    return study_bench.command(**vars(args))
