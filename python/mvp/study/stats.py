"""What a study's rows say, as numbers: the content of summary.json (no files, no figures).

- :func:`wilson`: the Wilson score interval of a binomial proportion (95 % by default). It
  is used for every probability here: unlike the normal approximation it stays inside
  [0, 1] and keeps its coverage at 0 or n successes, where robustness studies often sit;
- :func:`milestone_table`: for each milestone of :data:`mvp.report.MILESTONES` and each of
  the controller's measurement and the true acceleration, the probability that a campaign
  is within the milestone by iteration N (and stays within for the rest of it), for N = 0 ..
  max_iterations, and the distribution of the first such iteration;
- :func:`worst_samples`: the samples furthest from the first milestone, with the command that
  reruns each;
- :func:`summary`: all of it for summary.json.
"""
from __future__ import annotations

import math
from collections import Counter
from typing import Any, Sequence

import numpy as np

from mvp import report
from mvp.study.spec import STUDIES_DIR, Study
from mvp.study.worker import milestone_column

__all__ = ["wilson", "milestone_table", "worst_samples", "summary", "headline", "interval_coverage",
           "coverage_headline", "INTERVAL", "milestone_key"]

Z95 = 1.959963984540054
INTERVAL = "Wilson score interval, 95 % (z = 1.96)"


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval (low, high) of k successes in n trials; (0, 1) for n = 0."""
    if n <= 0:
        return 0.0, 1.0
    p = k / n
    centre = p + z * z / (2 * n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    denom = 1 + z * z / n
    lo = 0.0 if k == 0 else max(0.0, (centre - half) / denom)       # exactly 0 and 1 at the ends
    hi = 1.0 if k == n else min(1.0, (centre + half) / denom)
    return lo, hi


def milestone_key(amp_pct: float, phase_deg: float) -> str:
    """The milestone's name in summary.json, as in a campaign's summary.json."""
    return f"amplitude<{amp_pct:g}%,phase<{phase_deg:g}deg"


def _quantiles(values: Sequence[float]) -> dict[str, float | None]:
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if not v.size:
        return {"n": 0, "median": None, "p90": None, "p99": None, "max": None}
    return {"n": int(v.size), "median": float(np.median(v)), "p90": float(np.quantile(v, 0.9)),
            "p99": float(np.quantile(v, 0.99)), "max": float(v.max())}


def milestone_table(rows: Sequence[dict[str, Any]], max_iterations: int) -> dict[str, Any]:
    """Per milestone and measurement ("measured", "true"): ``by_iteration`` (N, reached, of,
    probability, ci95) and ``first_iteration`` (count per first iteration, ``never`` for the rest).
    A sample that errored or stopped early counts as not reached (it is in the denominator)."""
    n = len(rows)
    out: dict[str, Any] = {}
    for amp, ph in report.MILESTONES:
        entry: dict[str, Any] = {}
        for which in ("measured", "true"):
            firsts = [r[milestone_column(amp, ph, which)] for r in rows]
            by = []
            for j in range(max_iterations + 1):
                k = sum(1 for f in firsts if f is not None and f <= j)
                lo, hi = wilson(k, n)
                by.append({"iteration": j, "reached": k, "of": n, "probability": k / n if n else None,
                           "ci95": [lo, hi]})
            counts = Counter("never" if f is None else str(int(f)) for f in firsts)
            order = [str(j) for j in range(max_iterations + 1)] + ["never"]
            entry[which] = {"by_iteration": by, "first_iteration": {k: counts.get(k, 0) for k in order}}
        out[milestone_key(amp, ph)] = entry
    return out


def _score(row: dict[str, Any]) -> float:
    """Distance from the first milestone (1 % / 0.2 deg): the larger of the final errors over their
    tolerances, true acceleration where known; infinite without a final acquisition."""
    amp_tol, ph_tol = report.MILESTONES[0]
    for which in ("true", "measured"):
        a, p = row[f"final_amplitude_error_pct_{which}"], row[f"final_phase_error_deg_{which}"]
        if a is not None and p is not None and math.isfinite(a) and math.isfinite(p):
            return max(a / amp_tol, p / ph_tol)
    return math.inf


def rerun_command(study: Study, sample_id: int) -> str:
    """The command that reruns one sample alone (serially, the identical row)."""
    ref = study.name if study.path.resolve().parent == STUDIES_DIR.resolve() else str(study.path)
    return f"python -m mvp study {ref} --seed {study.seed} --sample {sample_id}"


def worst_samples(study: Study, rows: Sequence[dict[str, Any]], count: int = 10) -> list[dict[str, Any]]:
    """The ``count`` samples furthest from the first milestone (failed runs first), each with its
    drawn values, outcome, final errors and the command that reruns it alone."""
    ranked = sorted(rows, key=lambda r: (-_score(r), r["sample"]))[:count]
    params = study.parameter_columns()
    out = []
    for r in ranked:
        score = _score(r)
        out.append({"sample": r["sample"], "status": r["status"], "message": r["message"],
                    "distance_from_first_milestone": None if math.isinf(score) else score,
                    "final_true_amplitude_error_pct": r["final_amplitude_error_pct_true"],
                    "final_true_phase_error_deg": r["final_phase_error_deg_true"],
                    "final_measured_amplitude_error_pct": r["final_amplitude_error_pct_measured"],
                    "final_measured_phase_error_deg": r["final_phase_error_deg_measured"],
                    "parameters": {c: r[c] for c in params}, "rerun": rerun_command(study, r["sample"])})
    return out


def headline(study: Study, table: dict[str, Any], n: int, which: str = "true") -> list[str]:
    """One line per milestone: P(within a %/p deg by the last iteration) = x [lo, hi]."""
    last = study.base.controller.max_iterations
    lines = []
    for amp, ph in report.MILESTONES:
        e = table[milestone_key(amp, ph)][which]["by_iteration"][last]
        lo, hi = e["ci95"]
        lines.append(f"P(within {amp:g} %/{ph:g} deg by iteration {last}, {which}) = {e['probability']:.3f} "
                     f"[{lo:.3f}, {hi:.3f}] ({e['reached']}/{n})")
    return lines


def coverage_headline(rows: Sequence[dict[str, Any]]) -> list[str]:
    """``coverage of the 95 % intervals = x [lo, hi] (k/n line-DOF values, m samples)``, if any."""
    c = interval_coverage(rows)
    if c is None:
        return []
    lo, hi = c["ci95"]
    return [f"coverage of the reported 95 % intervals = {c['fraction']:.3f} [{lo:.3f}, {hi:.3f}] "
            f"({c['covering']}/{c['values']} line-DOF values of {c['samples']} samples; lowest sample "
            f"{c['per_sample']['min']:.3f})"]


def interval_coverage(rows: Sequence[dict[str, Any]]) -> dict[str, Any] | None:
    """The reported 95 % intervals' coverage of the true error over every line-DOF value of every
    sample's final acquisition (``intervals_covering`` of ``intervals_total``), with the Wilson
    interval of that proportion, and the per-sample fractions. The values of one campaign share
    its calibration, so they are not independent: the Wilson interval counts them as if they were
    (narrower than the truth); the per-sample fractions show the spread between campaigns. None
    when no sample reported intervals."""
    pairs = [(r.get("intervals_covering"), r.get("intervals_total")) for r in rows]
    pairs = [(int(k), int(n)) for k, n in pairs if k is not None and n]
    if not pairs:
        return None
    k, n = sum(p[0] for p in pairs), sum(p[1] for p in pairs)
    lo, hi = wilson(k, n)
    fractions = [a / b for a, b in pairs]
    return {"covering": k, "values": n, "fraction": k / n, "ci95": [lo, hi], "samples": len(pairs),
            "per_sample": _quantiles(fractions) | {"min": float(min(fractions))}}


def summary(study: Study, rows: Sequence[dict[str, Any]], run: dict[str, Any]) -> dict[str, Any]:
    """The content of a study's summary.json. ``rows``: the completed samples (sorted by id);
    ``run``: the run's identity and state (run_id, status, command, timing, ...), copied as is."""
    rows = list(rows)
    n = len(rows)
    table = milestone_table(rows, study.base.controller.max_iterations)
    finals = {which: {"amplitude_error_pct": _quantiles([r[f"final_amplitude_error_pct_{which}"] for r in rows]),
                      "phase_error_deg": _quantiles([r[f"final_phase_error_deg_{which}"] for r in rows])}
              for which in ("true", "measured")}
    d = study.describe()
    return {
        "study": study.name, "title": study.title, **run,
        "samples": study.samples, "completed": n, "seed": study.seed,
        "base_scenario": d["base_scenario"], "plant_fmu": d["plant_fmu"], "update_law": d["update_law"],
        "max_iterations": d["max_iterations"], "noise_seed": d["noise_seed"],
        "interval": INTERVAL,
        "headline": (headline(study, table, n, "true") + headline(study, table, n, "measured")
                     + coverage_headline(rows)) if n else [],
        "outcomes": dict(sorted(Counter(r["status"] for r in rows).items())),
        "milestones": table,
        "final_errors": finals,
        "peak_leg_force_N": _quantiles([r["peak_leg_force_N"] for r in rows]),
        "interval_coverage": interval_coverage(rows),
        "worst": worst_samples(study, rows),
        "draws": d["draws"],
        "assumptions": d["assumptions"],
    }
