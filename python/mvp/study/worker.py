"""One sample = one campaign, on whichever process runs it: :func:`run_sample`.

Only the :class:`~mvp.study.spec.Study` (scenario and distributions) and the sample id
cross processes; the process that runs a sample draws its parameters
(:mod:`mvp.study.sampling`), plans the campaign with the campaign core and runs it
with the fmpy master, loading the FMUs itself. The result is one row (a dict of
plain numbers and strings, :func:`columns`), never a results folder.

The campaign core's :func:`~mvp.cosim.campaign.plan` reads three model
descriptions (about a tenth of a quick campaign's time), and only the plant's start
values change from sample to sample. So each process plans the base scenario once
per study, derives every sample's plan from it by replacing the scenario and the
start values (:func:`sample_plan`), and checks once, on its first sample, that the
derived plan equals the one :func:`~mvp.cosim.campaign.plan` makes for that sample
(a change to the core that would make them differ raises instead of running
different campaigns).
"""
from __future__ import annotations

import dataclasses
import math
import os
import time
from typing import Any

import numpy as np

from mvp import report
from mvp.cosim import campaign
from mvp.cosim.fmpy_master import run_closed_loop
from mvp.scenario import Scenario
from mvp.scenario_values import controller_start_values, plant_start_values
from mvp.study.sampling import sample_scenario
from mvp.study.spec import Study

__all__ = ["run_sample", "columns", "milestone_column", "TIMING_COLUMNS", "sample_plan"]

#: columns that depend on the machine, not on the sample (left out of "same row" comparisons)
TIMING_COLUMNS = ("sample_wall_s", "campaign_wall_s", "campaign_cpu_s", "setup_s", "worker")

_PLANS: dict[str, campaign.Plan] = {}


def milestone_column(amp_pct: float, phase_deg: float, which: str) -> str:
    """``it_1pct_0.2deg_true``: the first iteration within (and staying within) the milestone."""
    return f"it_{amp_pct:g}pct_{phase_deg:g}deg_{which}"


def columns(study: Study) -> dict[str, str]:
    """The row's columns in order -> kind: ``int``, ``float``, ``str`` or ``int?`` (an integer or
    missing: a milestone never reached)."""
    cols: dict[str, str] = {"sample": "int"}
    for c in study.parameter_columns():
        cols[c] = "int" if c == "noise_seed" else "float"
    cols.update({"status": "str", "message": "str", "iterations_done": "int"})
    for amp, ph in report.MILESTONES:
        for which in ("measured", "true"):
            cols[milestone_column(amp, ph, which)] = "int?"
    for which in ("measured", "true"):
        cols[f"final_amplitude_error_pct_{which}"] = "float"
        cols[f"final_phase_error_deg_{which}"] = "float"
    for j in range(study.base.controller.max_iterations + 1):
        for which in ("measured", "true"):
            cols[f"amplitude_error_pct_{which}_it{j}"] = "float"
            cols[f"phase_error_deg_{which}_it{j}"] = "float"
    # how many of the final acquisition's reported 95 % intervals contain the true error (mvp.report.interval_coverage)
    cols.update({"intervals_covering": "int?", "intervals_total": "int?"})
    cols.update({"peak_leg_force_N": "float", "simulated_time_s": "float", "steps": "int",
                 "campaign_wall_s": "float", "campaign_cpu_s": "float", "setup_s": "float", "sample_wall_s": "float",
                 "worker": "str"})
    return cols


def sample_plan(study: Study, scenario: Scenario) -> campaign.Plan:
    """The campaign plan of ``scenario`` (a sample of ``study``), derived from the base's plan."""
    key = study.fingerprint
    base = _PLANS.get(key)
    first = base is None
    if first:
        base = campaign.plan(study.base)
    p = dataclasses.replace(base, scenario=scenario, controller_values=controller_start_values(scenario),
                            plant_values=plant_start_values(scenario))
    if first:
        full = campaign.plan(scenario)
        for f in dataclasses.fields(campaign.Plan):
            a, b = getattr(p, f.name), getattr(full, f.name)
            if f.name == "calibration":     # arrays inside: compare what the controller is given
                same = (a is None) == (b is None) and (a is None or (
                    np.array_equal(a.direction, b.direction) and np.array_equal(a.covariance, b.covariance)))
            else:
                same = np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b
            if not same:
                raise RuntimeError(f"mvp.study: the plan derived from the base differs from campaign.plan() in "
                                   f"{f.name!r}; mvp.study.worker.sample_plan must follow the campaign core")
        _PLANS[key] = base
    return p


def _worker_name() -> str:
    try:
        from distributed import get_worker
        return str(get_worker().address)
    except (ImportError, ValueError):
        return f"serial (pid {os.getpid()})"


def _max(values) -> float:
    v = report.max_abs(values)
    return math.nan if v is None else v


def run_sample(study: Study, sample_id: int) -> dict[str, Any]:
    """Run sample ``sample_id`` of ``study`` and return its row (see :func:`columns`). A campaign
    that fails (an FMU refusing a drawn value, an FMU error while stepping) is a row with status
    "error" and the FMU's message, like any other outcome."""
    t0 = time.perf_counter()
    sc, values = sample_scenario(study, sample_id)
    row: dict[str, Any] = {"sample": int(sample_id), **values}
    p = sample_plan(study, sc)
    t1, c1 = time.perf_counter(), time.process_time()
    try:
        result = run_closed_loop(sc, plan=p)
    except Exception as exc:         # noqa: BLE001 - a sample that cannot run is an outcome, not a crash
        row.update({"status": "error", "message": f"{type(exc).__name__}: {exc}", "iterations_done": 0,
                    "simulated_time_s": 0.0, "steps": 0, "setup_s": math.nan, "peak_leg_force_N": math.nan})
        records = []
    else:
        o = result.outcome
        records = result.records
        force = result.series.leg_force_N
        row.update({"status": o.status, "message": o.message, "iterations_done": len(records),
                    "simulated_time_s": float(o.simulated_time_s), "steps": int(o.steps),
                    "setup_s": float(o.setup_time_s),
                    "peak_leg_force_N": float(np.abs(force).max()) if len(force) else math.nan})
    # the campaign's own time: the whole run_closed_loop call (loading, stepping, freeing the FMUs),
    # in wall time and in this process's CPU time (the master may use helper threads; one task runs
    # per worker process, and Dask's own threads cost little beside it, see engine.LOCAL_CLUSTER_CONFIG)
    row["campaign_wall_s"] = time.perf_counter() - t1
    row["campaign_cpu_s"] = time.process_time() - c1
    for amp, ph in report.MILESTONES:
        for which in ("measured", "true"):
            row[milestone_column(amp, ph, which)] = report.first_iteration_within(records, sc, amp, ph, which)
    _, ta, tp = report.targets(sc)
    by_iteration = {r.iteration: r for r in records}
    for which in ("measured", "true"):
        final = (math.nan, math.nan)
        for j in range(sc.controller.max_iterations + 1):
            r = by_iteration.get(j)
            errs = (math.nan, math.nan)
            if r is not None and (which == "measured" or r.true_amplitude is not None):
                ea, ep = report.record_errors(r, ta, tp, which)
                errs = (_max(ea), _max(ep))
            row[f"amplitude_error_pct_{which}_it{j}"], row[f"phase_error_deg_{which}_it{j}"] = errs
        if records and (which == "measured" or records[-1].true_amplitude is not None):
            ea, ep = report.record_errors(records[-1], ta, tp, which)
            final = (_max(ea), _max(ep))
        row[f"final_amplitude_error_pct_{which}"], row[f"final_phase_error_deg_{which}"] = final
    coverage = report.interval_coverage(records[-1], ta, tp) if records else None
    row["intervals_covering"] = coverage["covered"] if coverage else None
    row["intervals_total"] = coverage["total"] if coverage else None
    row["worker"] = _worker_name()
    row["sample_wall_s"] = time.perf_counter() - t0
    cols = columns(study)
    return {c: row.get(c) for c in cols}
