"""Benchmark of the study engine: ``python -m mvp study-bench [study] [--samples 200]``. Not a test.

Runs the same samples (ids 0 .. N-1 of a quick study, default ``quick-payload``) twice
through the engine the CLI uses (an embedded Dask ``LocalCluster``, the durable store,
results in a temporary folder that is removed), with 1 and with 2 worker processes, and
prints:

- the wall time of each run from the first submission to the last row stored (the
  cluster's start-up is timed apart), and the speedup of 2 workers over 1; next to it, the
  speedup the campaigns themselves allow: 2 x (mean campaign time with 1 worker / with 2),
  which falls below 2 when the two campaigns slow each other down (two cores shared with
  other work, memory bandwidth), whatever the engine does;
- the engine's per-sample overhead: the worker time per sample (workers x wall time /
  samples) beyond the campaign's own time (the whole ``run_closed_loop`` call, mean over
  the samples), as a share of a campaign; and the part of it inside the task (drawing,
  planning, building the row);
- the same in CPU time: the engine's processes' CPU time (workers, scheduler, nannies, this
  process) beyond the campaigns' own CPU time, as a share of it (less sensitive to the load);
- whether both runs produced the same rows (they must: a row is a function of the sample).

Goals: speedup >= 1.8 with 2 workers on 2 cores, overhead < 5 % of a campaign. The load
average at start and end is printed: on a machine shared with other work neither number
means much beyond it.
"""
from __future__ import annotations

import math
import os
import platform
import shutil
import tempfile
import time
from pathlib import Path
from mvp.study import engine
from mvp.study import spec
from mvp.study.store import StudyRun
from mvp.study.worker import TIMING_COLUMNS
from mvp.study.worker import columns

GOAL_SPEEDUP = 1.8
GOAL_OVERHEAD = 0.05


def _process_cpu_s() -> float:
    t = os.times()
    return t.user + t.system


def run_once(study, workers: int, out: Path, quiet: bool = True) -> tuple[dict, dict[int, dict]]:
    """One run of ``study`` on ``workers`` local workers; (timing, rows by sample id). The timing
    adds ``cpu_overhead_fraction``: the CPU time of the whole engine (the worker processes and this
    one, which holds the scheduler and the nannies) beyond the campaigns' own CPU time, per
    campaign CPU time; unlike the wall-time share it does not grow with the machine's load."""
    run = StudyRun.create(study, out, f"bench-{workers}")
    timing = engine.Timing()
    try:
        with engine.cluster(workers, None) as (client, _, start_s):
            timing.cluster_start_s = start_s
            bar = engine.progress_bar(study, 0, quiet)
            cpu0 = sum(client.run(_process_cpu_s).values()) + _process_cpu_s()
            try:
                engine.execute(study, run, client, list(range(study.samples)), progress=bar, timing=timing)
            finally:
                bar.close()
            cpu1 = sum(client.run(_process_cpu_s).values()) + _process_cpu_s()
    finally:
        run.close()
    t = timing.as_dict()
    campaigns = sum(timing.campaign_cpu_s)
    t["engine_cpu_s"] = cpu1 - cpu0
    t["cpu_overhead_fraction"] = (cpu1 - cpu0 - campaigns) / campaigns if campaigns > 0 else math.nan
    return t, run.rows(columns(study))


def _same(a: dict[int, dict], b: dict[int, dict]) -> bool:
    if sorted(a) != sorted(b):
        return False
    for i, ra in a.items():
        for k, v in ra.items():
            w = b[i][k]
            if k in TIMING_COLUMNS or (isinstance(v, float) and isinstance(w, float) and math.isnan(v) and math.isnan(w)):
                continue
            if v != w:
                return False
    return True


def command(study="quick-payload", samples=200, workers=(1, 2), progress=False) -> int:
    """``python -m mvp study-bench``'s work (:mod:`mvp.cli.tools` parses its options); returns the exit code."""
    study = spec.load(study).with_options(samples=samples)
    load0 = os.getloadavg()
    print(f"mvp.study.bench: {study.name}, {study.samples} samples of {study.base.name} "
          f"({platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}; "
          f"load average {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f} at start)", flush=True)
    tmp = Path(tempfile.mkdtemp(prefix="mvp-study-bench-"))
    results: dict[int, dict] = {}
    rows: dict[int, dict] = {}
    try:
        for k in workers:
            t0 = time.perf_counter()
            t, r = run_once(study, k, tmp, quiet=not progress)
            results[k], rows[k] = t, r
            print(f"  {k} worker{'s' if k > 1 else ' '}: {t['samples_run']} samples in {t['elapsed_s']:.1f} s "
                  f"(cluster start {t['cluster_start_s']:.1f} s, {time.perf_counter() - t0:.1f} s in all); "
                  f"campaign {t['campaign_mean_s']:.3f} s mean; worker time per sample "
                  f"{t['worker_time_per_sample_s']:.3f} s = campaign + {100 * t['overhead_fraction']:.1f} % "
                  f"(inside the task {100 * t['task_overhead_fraction']:.1f} %); CPU time beyond the campaigns' "
                  f"{100 * t['cpu_overhead_fraction']:.1f} %", flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    load1 = os.getloadavg()
    lines = []
    if 1 in results and len(results) > 1:
        k = max(results)
        speedup = results[1]["elapsed_s"] / results[k]["elapsed_s"]
        ok = "yes" if speedup >= GOAL_SPEEDUP else "NO"
        lines.append(f"  speedup           {speedup:.2f} with {k} workers over 1 (goal >= {GOAL_SPEEDUP}: {ok})")
        # what the machine allowed: k campaigns at once, each slowed down by the others' (and other users') load
        c1, ck = results[1]["campaign_mean_s"], results[k]["campaign_mean_s"]
        lines.append(f"  campaigns alone   {k} x {c1:.3f} s / {ck:.3f} s = {k * c1 / ck:.2f}: the speedup the "
                     f"campaigns' own slowdown side by side allows (a campaign takes {ck / c1:.2f} times as long "
                     f"with {k} running); the engine scales to {speedup / (k * c1 / ck):.2f} of it")
    worst = max(t["overhead_fraction"] for t in results.values())
    shares = ", ".join(f"{100 * t['overhead_fraction']:.1f} % with {k} worker{'s' if k > 1 else ''}"
                       for k, t in results.items())
    lines.append(f"  engine overhead   {shares} of a campaign per sample, in wall time (goal < "
                 f"{100 * GOAL_OVERHEAD:.0f} %: {'yes' if worst < GOAL_OVERHEAD else 'NO'})")
    cpu = ", ".join(f"{100 * t['cpu_overhead_fraction']:.1f} % with {k} worker{'s' if k > 1 else ''}"
                    for k, t in results.items())
    lines.append(f"  engine CPU time   {cpu} of the campaigns' CPU time (independent of the machine's load)")
    if len(rows) > 1:
        first = next(iter(rows.values()))
        same = all(_same(first, r) for r in rows.values())
        lines.append(f"  rows              {'the same' if same else 'DIFFERENT'} from every run")
    lines.append(f"  load average      {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f} at the end "
                 f"({os.cpu_count()} CPUs; other work on the machine slows both runs and the speedup)")
    print("\n".join(lines))
    return 0
