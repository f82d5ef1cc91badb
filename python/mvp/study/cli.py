"""``python -m mvp study <study>``: a robustness study on Dask (``make study STUDY=<name>``).

Runs ``samples`` campaigns of the study's base scenario with the plant's parameters drawn
(:mod:`mvp.study.spec` for the file), writes
``<out>/studies/<study>/<run-id>/`` (samples.jsonl as it goes; samples.parquet,
summary.json and the figures at the end) and prints the probability of reaching each
milestone. ``--sample ID`` runs one sample alone, in this process, and prints its row
(the identical row the study has for it).

Exit status: 0 when every sample has a row (whatever the campaigns' outcomes), 2 for a
bad study file or option, an output folder without room, or a run another process is
running (two ``--resume`` at once: the run's lock, :meth:`StudyRun.lock`; nothing runs),
1 when the cluster fails the study or its files cannot be written (a full disk), 128 + the
signal number when interrupted (130 for Ctrl-C, 143 for SIGTERM): the finished samples
are kept and ``--resume`` continues the run (also one whose process was killed: it says
"abandoned").
"""
from __future__ import annotations

import argparse
import contextlib
import errno
import json
import math
import os
import re
import sys
import time
from pathlib import Path

from mvp.interrupts import Interrupts
from mvp.paths import RESULTS_DIR
from mvp.scenario import ScenarioError

__all__ = ["main", "parser"]


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m mvp study",
        description="Robustness study: many campaigns of a base scenario with the plant's parameters drawn from "
                    "distributions (the controller keeps its nominal model), run on Dask. Study files: "
                    "scenarios/studies/<name>.toml (format: python/mvp/study/spec.py).")
    p.add_argument("study", nargs="?", help="study name (scenarios/studies/<name>.toml) or path to a .toml file")
    p.add_argument("--out", type=Path, default=RESULTS_DIR,
                   help=f"results directory (default {RESULTS_DIR}); the run goes to <out>/studies/<study>/<run-id>")
    p.add_argument("--seed", type=int, help="the study's seed instead of the file's")
    p.add_argument("--samples", type=int, help="number of samples instead of the file's")
    p.add_argument("--workers", type=int, help="worker processes of the embedded Dask LocalCluster "
                                              f"(default: the CPU count, {os.cpu_count()})")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="an existing Dask scheduler instead of the embedded cluster (its workers must import mvp "
                        "and see the same FMU files)")
    p.add_argument("--sample", type=int, metavar="ID",
                   help="run sample ID alone, serially in this process, and print its row as JSON (no results folder)")
    p.add_argument("--resume", nargs="?", const="", metavar="RUN_ID",
                   help="continue an interrupted run: RUN_ID, or (without a value) the newest unfinished run of the "
                        "study under --out; its seed and number of samples are kept")
    p.add_argument("--run-id", help="the new run's folder name (default <UTC time>-s<seed>-n<samples>)")
    p.add_argument("--check", action="store_true", help="validate the study file (and the FMUs) and exit")
    p.add_argument("--list", action="store_true", help="list the studies under scenarios/studies")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--verbose", action="store_true", help="show Dask's warnings")
    return p


def _fail(message: str, code: int = 2) -> int:
    print(f"mvp study: {message}", file=sys.stderr)
    return code


def _command(argv: list[str]) -> str:
    return " ".join(["python -m mvp study"] + list(argv))


def _json_default(o):
    return None if isinstance(o, float) and not math.isfinite(o) else str(o)


def _run_one(study, sample_id: int, interrupts: Interrupts) -> int:
    from mvp.study.worker import run_sample
    if sample_id < 0:
        return _fail(f"--sample {sample_id}: a sample id is an integer >= 0")
    row = run_sample(study, sample_id)
    if interrupts.signum is not None:          # the campaign stopped early: not the sample's row
        return _fail(f"{interrupts.describe()} while running sample {sample_id}", interrupts.exit_code())
    clean = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in row.items()}
    print(json.dumps(clean, indent=1))
    if sample_id >= study.samples:
        print(f"mvp study: note: sample {sample_id} is beyond the study's {study.samples} samples (its draws do "
              f"not depend on the number of samples)", file=sys.stderr)
    return 0


def finish(study, run, status: str, run_info: dict, plots: bool = True) -> dict:
    """Write samples.parquet (when complete), summary.json and the figures from the store."""
    from mvp.study import stats
    from mvp.study.store import write_parquet
    from mvp.study.worker import columns
    from mvp.files import write_json
    kinds = columns(study)
    rows = [r for _, r in sorted(run.rows(kinds).items()) if r["sample"] < study.samples]
    files = {"store": "samples.jsonl"}
    if status == "complete":
        write_parquet(run.dir / "samples.parquet", rows, kinds,
                      {"study": study.name, "run_id": run.id, "fingerprint": study.fingerprint,
                       "seed": str(study.seed), "samples": str(study.samples)})
        files["table"] = "samples.parquet"
    summary = stats.summary(study, rows, {"run_id": run.id, "status": status, **run_info})
    if plots and rows and status == "complete":
        from mvp.study import plots as study_plots
        study_plots.write_all(run.dir, summary, rows, study.parameter_columns(), study_plots.parameter_labels(study))
        files["figures"] = list(study_plots.FIGURES)
    summary["files"] = files
    write_json(run.dir / "summary.json", summary)
    return summary


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser().parse_args(argv)
    from mvp.study import spec
    if args.list:
        for name in spec.available():
            try:
                s = spec.load(name)
                print(f"{name:<28s} {s.samples:>6d} samples  base {s.base.name:<16s} {s.title}")
            except ScenarioError as exc:
                print(f"mvp study: broken study: {exc}", file=sys.stderr)
        return 0
    if not args.study:
        return _fail("which study? (a name in scenarios/studies or a path; --list lists them)")
    if args.workers is not None and args.scheduler:
        return _fail("--workers is for the embedded cluster; with --scheduler the cluster's workers run the study")
    if args.scheduler and not re.fullmatch(r"[a-z]+://(\[[0-9A-Fa-f:.]+\]|[^/:\[\]]+)(:\d+)?", args.scheduler):
        return _fail(f"--scheduler {args.scheduler}: expected a scheduler address like tcp://host:8786")
    if args.workers is not None and args.workers < 1:
        return _fail(f"--workers must be an integer >= 1, not {args.workers}")
    if args.out.exists() and not args.out.is_dir():
        return _fail(f"--out {args.out} is a file; it must be a directory (or not exist yet)")
    if args.sample is not None and (args.resume is not None or args.run_id):
        return _fail("--sample runs one sample alone; it does not go with --resume or --run-id")
    if args.resume is not None and args.run_id:
        return _fail("--resume continues a run; --run-id names a new one")

    interrupts = Interrupts().install()
    try:
        return _main(args, argv, interrupts)
    finally:
        interrupts.restore()


def _main(args, argv, interrupts: Interrupts) -> int:
    from mvp.study import spec, stats
    from mvp.study.store import RunError, StudyRun, options_of, resume_target, study_dir
    from mvp.files import check_results_folder
    try:
        study = spec.load(args.study)
        if args.sample is not None:
            return _run_one(study.with_options(seed=args.seed, samples=args.samples), args.sample, interrupts)
        if not args.check:
            check_results_folder(study_dir(args.out, study.name), f"--out {args.out}")
        if args.resume is not None:
            directory, meta = resume_target(args.out, study.name, args.resume or None)
            opts = options_of(meta)
            for key in ("seed", "samples"):
                given = getattr(args, key)
                if given is not None and given != opts[key]:
                    raise RunError(f"--{key} {given}: run {directory.name} was started with {key} {opts[key]} "
                                   f"(a resumed run keeps them; start a new run for other values)")
            study = study.with_options(**opts)
            run = StudyRun.open(study, directory, meta)
            _note_abandoned(run)
        else:
            study = study.with_options(seed=args.seed, samples=args.samples)
            if args.check:
                from mvp.cosim import campaign
                campaign.preflight(campaign.plan(study.base))
                print(f"{study.path}: ok ({study.samples} samples of {study.base.name}, drawing "
                      f"{', '.join(study.parameter_columns())})")
                return 0
            from mvp.cosim import campaign
            campaign.preflight(campaign.plan(study.base))      # the FMUs accept the base's values
            run = StudyRun.create(study, args.out, args.run_id, _command(argv))
    except (ScenarioError, RunError, ValueError) as exc:
        return _fail(str(exc))
    except OSError as exc:               # the run's folder cannot be made (a full disk after the check)
        return _fail(f"cannot write the run under {args.out} ({exc.strerror or exc}); expected a writable "
                     f"directory with room for the results")
    except KeyboardInterrupt:
        return _fail(interrupts.describe(), interrupts.exit_code())
    try:
        return _run_study(study, run, args, argv, interrupts)
    finally:
        run.unlock()


def _note_abandoned(run) -> None:
    """A resumed run whose summary still says running was abandoned: its lock was free, so the
    process that ran it is gone (killed, crashed, a lost machine)."""
    from mvp import liveness
    try:
        previous = json.loads((run.dir / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return
    if previous.get("status") in liveness.LIVE_STATUSES:
        reason = liveness.gone(previous.get("process")) or "its process is gone (the run's lock was free)"
        print(f"mvp study: note: run {run.id} was abandoned while {previous['status']}: {reason}; resuming it",
              file=sys.stderr)


def _finish_anyway(study, run, status: str, run_info: dict) -> dict | None:
    """The summary of a run that stopped early, whatever the disk: in full; else a short one in
    place of the old (which would still say running); else none (``--resume`` needs none)."""
    from mvp.files import write_json
    try:
        return finish(study, run, status, run_info, plots=False)
    except OSError:
        pass
    (run.dir / "summary.json").unlink(missing_ok=True)
    short = {"study": study.name, "run_id": run.id, "status": status, "message": run_info.get("message", ""),
             "process": run_info.get("process"), "resume": run_info.get("resume"),
             "files_not_written": ["summary.json (this is a short one)"]}
    try:
        write_json(run.dir / "summary.json", short)
    except OSError:
        (run.dir / "summary.json").unlink(missing_ok=True)
    return None


def _run_study(study, run, args, argv, interrupts: Interrupts) -> int:
    from mvp.study import engine
    from mvp.study.worker import columns
    kinds = columns(study)
    done = {i for i in run.rows(kinds) if i < study.samples}
    if run.skipped:
        print(f"mvp study: warning: {run.store}: skipped {len(run.skipped)} line(s) that are not rows (cut short "
              f"or not UTF-8 JSON: line {', '.join(map(str, run.skipped[:5]))}"
              f"{', ...' if len(run.skipped) > 5 else ''}); a sample without a row runs again", file=sys.stderr)
    todo = [i for i in range(study.samples) if i not in done]
    from mvp.liveness import this_process
    run_info = {"command": _command(argv), "resume": f"python -m mvp study {args.study} --out {args.out} "
                                                    f"--resume {run.id}", "process": this_process()}
    bar = None
    timing = engine.Timing()
    started = time.perf_counter()
    print(f"{study.name}: {study.title}", flush=True)
    print(f"{study.name}: {study.samples} samples of {study.base.name} ({len(done)} done), seed {study.seed}, "
          f"drawing {', '.join(study.parameter_columns())}; writing {run.dir}", flush=True)
    try:
        finish(study, run, "running", run_info, plots=False)
        run.link_latest()
        if todo:
            workers = args.workers or os.cpu_count() or 1
            with engine.cluster(workers, args.scheduler, verbose=args.verbose) as (client, where, start_s):
                timing.cluster_start_s = start_s
                print(f"{study.name}: {len(todo)} to run on {where}", flush=True)
                bar = engine.progress_bar(study, len(done), args.quiet)
                engine.execute(study, run, client, todo, progress=bar, timing=timing)
                bar.close()
        run.close()
        run_info["timing"] = {**timing.as_dict(), "wall_s": time.perf_counter() - started}
        summary = finish(study, run, "complete", run_info, plots=not args.no_plots)
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
        run.close()
        run_info["timing"] = {**timing.as_dict(), "wall_s": time.perf_counter() - started}
        run_info["message"] = interrupts.describe()
        _finish_anyway(study, run, "interrupted", run_info)
        kept = len([i for i in run.rows(kinds) if i < study.samples])
        print(f"mvp study: {interrupts.describe()}: {kept} of {study.samples} samples kept in "
              f"{run.store}; continue with: {run_info['resume']}", file=sys.stderr)
        return interrupts.exit_code()
    except OSError as exc:               # a full disk: the store keeps what was appended before
        if exc.errno not in (errno.ENOSPC, errno.EFBIG, errno.EDQUOT, errno.EROFS):
            raise
        if bar is not None:
            bar.close()
        with contextlib.suppress(OSError):
            run.close()
        kept = len([i for i in run.rows(kinds) if i < study.samples])
        run_info["message"] = f"writing the results failed: {exc.strerror or exc}"
        _finish_anyway(study, run, "failed", run_info)
        return _fail(f"cannot write the results in {run.dir} ({exc.strerror or exc}): {kept} of {study.samples} "
                     f"samples are kept in {run.store.name}; free some space, then: {run_info['resume']}", 1)
    except engine.EngineError as exc:
        if bar is not None:
            bar.close()
        run.close()
        run_info["message"] = str(exc)
        _finish_anyway(study, run, "failed", run_info)
        return _fail(f"{exc}; the finished samples are kept: {run_info['resume']}", 1)
    print()
    for line in summary["headline"]:
        print(f"{study.name}: {line}")
    outcomes = ", ".join(f"{k} {v}" for k, v in summary["outcomes"].items())
    print(f"{study.name}: outcomes: {outcomes}")
    t = run_info["timing"]
    if t["samples_run"]:
        print(f"{study.name}: {t['samples_run']} samples in {t['elapsed_s']:.1f} s on {t['workers']} worker(s) "
              f"(cluster start {t['cluster_start_s']:.1f} s; mean campaign {t['campaign_mean_s']:.2f} s)")
    print(f"{study.name}: results in {run.dir}")
    return 0
