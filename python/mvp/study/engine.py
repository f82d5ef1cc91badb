"""The samples on Dask (``dask.distributed``): a cluster, the tasks, the durable store.

:func:`cluster` gives a :class:`distributed.Client`: to an existing scheduler
(``--scheduler tcp://host:port``, whose workers must import :mod:`mvp` and see the same
FMU files), or to an embedded ``LocalCluster(n_workers=K, threads_per_worker=1,
processes=True)``, one process per campaign, no dashboard.

:func:`execute` submits one task per sample not yet in the run's store
(:func:`mvp.study.worker.run_sample` with the study and the sample id: no FMU handle
crosses processes) and appends each row to the store as it arrives, so an interruption
loses only the samples in flight. Dask reschedules the tasks of a worker that dies; a
sample whose task killed :data:`ALLOWED_FAILURES` workers is recorded as ``crashed``.
Rows are deduplicated by sample id (the store keeps the first), so a result that arrives
twice is counted once.
"""
from __future__ import annotations

import contextlib
import logging
import math
import sys
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator

from mvp.interrupts import deferred
from mvp.study.resources import keep_resource_tracker
from mvp.study.sampling import sample_values
from mvp.study.spec import Study
from mvp.study.store import StudyRun
from mvp.study.worker import columns, run_sample

__all__ = ["cluster", "execute", "Timing", "EngineError", "crashed_row"]

#: how many workers a sample may take down before it is recorded as crashed (distributed's default)
ALLOWED_FAILURES = 3

#: Dask settings of the embedded cluster. Its diagnostics cost CPU on every process all the time
#: (idle, about 4 % of a core per worker and as much for the scheduler: the statistical profiler
#: samples each worker's threads every 10 ms, the event-loop tick is 20 ms, the system monitor
#: 0.5 s, work stealing rebalances every 100 ms); a study's tasks are uniform and long, so
#: these are switched off or slowed down (idle: 0.4 % per worker, 1 % for the scheduler).
#: An existing cluster (--scheduler) keeps its own settings.
LOCAL_CLUSTER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.scheduler.work-stealing": False,
}


class EngineError(RuntimeError):
    """The cluster failed the study (unreachable scheduler, a task that raised in the engine)."""


@dataclass
class Timing:
    """What one :func:`execute` measured (s)."""
    workers: int = 0
    samples_run: int = 0
    cluster_start_s: float = 0.0
    elapsed_s: float = 0.0             # first submission to last result
    campaign_s: list[float] = field(default_factory=list)
    campaign_cpu_s: list[float] = field(default_factory=list)
    sample_s: list[float] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        n = self.samples_run
        mean_c = sum(self.campaign_s) / len(self.campaign_s) if self.campaign_s else math.nan
        mean_s = sum(self.sample_s) / len(self.sample_s) if self.sample_s else math.nan
        per_sample = self.workers * self.elapsed_s / n if n else math.nan
        return {"workers": self.workers, "samples_run": n, "cluster_start_s": self.cluster_start_s,
                "elapsed_s": self.elapsed_s, "campaign_mean_s": mean_c, "sample_task_mean_s": mean_s,
                "worker_time_per_sample_s": per_sample,
                # the engine's share: a worker's time per sample beyond the campaign's own, per campaign
                "overhead_fraction": (per_sample - mean_c) / mean_c if n and mean_c > 0 else math.nan,
                "task_overhead_fraction": (mean_s - mean_c) / mean_c if n and mean_c > 0 else math.nan}


@contextlib.contextmanager
def cluster(workers: int | None, scheduler: str | None, *, verbose: bool = False) -> Iterator[tuple[Any, str, float]]:
    """(client, description, start-up seconds) for a study; closes what it started."""
    from distributed import Client, LocalCluster
    level = logging.WARNING if verbose else logging.ERROR
    for name in ("distributed", "tornado"):
        logging.getLogger(name).setLevel(level)
    t0 = time.perf_counter()
    if scheduler:
        try:
            client = Client(scheduler, timeout="30s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise EngineError(f"cannot reach the Dask scheduler at {scheduler} ({exc})") from None
        try:
            n = len(client.nthreads())
            if n == 0:
                print(f"mvp study: the scheduler at {scheduler} has no workers yet; the samples wait for them",
                      file=sys.stderr)
            yield client, f"scheduler {scheduler} ({n} worker{'s' if n != 1 else ''} at start)", time.perf_counter() - t0
        finally:
            with contextlib.suppress(Exception):
                client.close(timeout=10)
        return
    import dask
    keep_resource_tracker()      # the tracker's loss mid-study costs no tracebacks (mvp.study.resources)
    settings = dask.config.set(LOCAL_CLUSTER_CONFIG)
    try:
        with deferred():         # a signal while the workers start is handled once they have (no half-started nanny)
            local = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                                 silence_logs=level, preload=["mvp.study.worker_setup"])
    except BaseException:
        settings.__exit__(None, None, None)
        raise
    try:
        client = Client(local)
        try:
            yield client, f"local cluster ({workers} worker process{'es' if workers != 1 else ''})", \
                time.perf_counter() - t0
        finally:
            with contextlib.suppress(Exception):
                client.close(timeout=10)
    finally:
        with contextlib.suppress(Exception):
            local.close(timeout=20)
        settings.__exit__(None, None, None)


def crashed_row(study: Study, sample_id: int, message: str) -> dict[str, Any]:
    """The row of a sample whose task took down :data:`ALLOWED_FAILURES` workers."""
    kinds = columns(study)
    row: dict[str, Any] = {c: (math.nan if k == "float" else None) for c, k in kinds.items()}
    row.update(sample_values(study, sample_id))
    row.update({"sample": sample_id, "status": "crashed", "message": message, "iterations_done": 0, "steps": 0,
                "worker": ""})
    return row


def _sample_of(key: str) -> int:
    return int(str(key).rsplit("-", 1)[1])


def execute(study: Study, run: StudyRun, client, todo: list[int], *, on_row: Callable[[dict], None] | None = None,
            progress=None, timing: Timing | None = None) -> Timing:
    """Run samples ``todo`` on ``client``; every row goes to ``run``'s store, then ``on_row``.
    A KeyboardInterrupt cancels what is left and propagates (the store keeps what finished)."""
    from distributed import as_completed
    from distributed.scheduler import KilledWorker
    timing = timing or Timing()
    timing.workers = max(1, len(client.nthreads()))
    if not todo:
        return timing
    keys = [f"mvp-study-{study.name}-{run.id}-{study.fingerprint}-{i}" for i in todo]
    t0 = time.perf_counter()
    futures = client.map(run_sample, [study] * len(todo), todo, key=keys, pure=False)
    stored = set(run.rows(columns(study)))
    try:
        for fut in as_completed(futures):
            sample = _sample_of(fut.key)
            try:
                row = fut.result()
            except KilledWorker as exc:
                row = crashed_row(study, sample, f"the sample's task took down {ALLOWED_FAILURES} workers "
                                                 f"(distributed.KilledWorker: {exc})")
            except Exception as exc:      # noqa: BLE001 - run_sample returns rows for campaign failures
                raise EngineError(f"sample {sample}: the task failed on the cluster ({type(exc).__name__}: "
                                  f"{exc}); is mvp importable on every worker?") from None
            finally:
                fut.release()
            if row["sample"] in stored:
                continue
            run.append(row)
            stored.add(row["sample"])
            timing.samples_run += 1
            if isinstance(row.get("campaign_wall_s"), float) and math.isfinite(row["campaign_wall_s"]):
                timing.campaign_s.append(row["campaign_wall_s"])
                timing.campaign_cpu_s.append(row["campaign_cpu_s"])
                timing.sample_s.append(row["sample_wall_s"])
            if on_row is not None:
                on_row(row)
            if progress is not None:
                progress.update(1)
    except BaseException:
        with contextlib.suppress(Exception):
            client.cancel(futures)
        raise
    finally:
        timing.elapsed_s = time.perf_counter() - t0
    return timing


def progress_bar(study: Study, done: int, quiet: bool):
    """A tqdm bar on stderr (off with ``quiet``)."""
    from tqdm import tqdm
    return tqdm(total=study.samples, initial=done, desc=study.name, unit="sample", file=sys.stderr,
                disable=quiet, dynamic_ncols=True, smoothing=0.1)
