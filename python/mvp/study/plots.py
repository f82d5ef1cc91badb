"""Figures of a study (matplotlib, Agg). The numbers come from :mod:`mvp.study.stats`.

- :func:`iterations_cdf`: for each milestone, the probability of being within it by
  iteration N (the empirical CDF of the first such iteration), measured and true, with
  the 95 % Wilson intervals;
- :func:`errors_vs_parameters`: the final true amplitude and phase errors of every sample
  against each drawn value, the milestones as lines, samples that did not end as the
  controller intended marked.

Each function returns a ``matplotlib.figure.Figure`` and writes nothing; :func:`save`
writes one atomically, :func:`write_all` both next to summary.json.
"""
from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402

from mvp import report  # noqa: E402
from mvp.cosim.campaign import GOOD_ENDINGS  # noqa: E402
from mvp.study.stats import milestone_key  # noqa: E402
from mvp.cosim.campaign import resolve_plant
from mvp.files import atomic_write

__all__ = ["iterations_cdf", "errors_vs_parameters", "parameter_labels", "axis_label", "save", "write_all",
           "FIGURES"]

FIGURES = ("iterations_cdf.png", "errors_vs_parameters.png")


def iterations_cdf(summary: dict[str, Any]):
    """P(within the milestone by iteration N) against N, one panel per milestone."""
    ms = report.MILESTONES
    fig, axes = plt.subplots(1, len(ms), figsize=(4.2 * len(ms), 3.8), sharey=True, squeeze=False)
    for ax, (amp, ph) in zip(axes[0], ms):
        entry = summary["milestones"][milestone_key(amp, ph)]
        for which, colour, shift in (("true", "C0", -0.06), ("measured", "C1", 0.06)):
            by = entry[which]["by_iteration"]
            it = np.array([b["iteration"] for b in by], dtype=float)
            p = np.array([b["probability"] if b["probability"] is not None else np.nan for b in by])
            lo = np.array([b["ci95"][0] for b in by])
            hi = np.array([b["ci95"][1] for b in by])
            ax.step(np.append(it, it[-1] + 0.5), np.append(p, p[-1]), where="post", color=colour, label=which)
            ax.errorbar(it + shift, p, yerr=[p - lo, hi - p], fmt="o", ms=3, color=colour, capsize=2, lw=0.8)
        ax.set_title(f"within {amp:g} % / {ph:g} deg")
        ax.set_xlabel("iteration N")
        ax.set_xticks(it)
        ax.set_ylim(-0.02, 1.02)
        ax.grid(True, lw=0.3)
    axes[0, 0].set_ylabel("P(within by iteration N)")
    axes[0, 0].legend(loc="upper left", fontsize=8)
    fig.suptitle(f"{summary['study']}: {summary['completed']} samples (95 % Wilson intervals)", fontsize=10)
    fig.tight_layout()
    return fig


def pretty_unit(unit: str) -> str:
    """A Modelica unit string as an axis reads it: ``kg.m2`` -> ``kg m²``, ``N.s/m`` -> ``N s/m``."""
    return re.sub(r"(?<=[A-Za-z])([23])\b", lambda m: "²³"[int(m.group(1)) - 2], unit.replace(".", " "))


def _words(name: str) -> str:
    """``payloadComHeight`` -> ``payload CoM height``: the camelCase name in words."""
    words = re.findall(r"[A-Z]?[a-z]+|[A-Z]+(?![a-z])|\d+", name)
    return " ".join({"com": "CoM"}.get(w.lower(), w.lower()) for w in words)


#: element names of three-element arrays by unit: principal moments along the axes of {P}, positions
_ELEMENTS = {"kg.m2": ("Ixx", "Iyy", "Izz"), "m": ("x", "y", "z")}


def axis_label(column: str, unit: str) -> str:
    """The axis label of a study column (``payloadInertia[1]`` in ``kg.m2`` -> ``payload inertia Ixx
    [kg m²]``; a dimensionless one ``[-]``)."""
    base, _, index = column.partition("[")
    element = ""
    if index:
        index = index.rstrip("]")
        names = _ELEMENTS.get(unit)
        element = names[int(index) - 1] if names and index.isdigit() and int(index) <= 3 else f"({index})"
    return f"{_words(base)}{' ' + element if element else ''} [{pretty_unit(unit) or '-'}]"


def parameter_labels(study) -> dict[str, str]:
    """Column -> axis label of every drawn quantity of ``study`` (a :class:`mvp.study.spec.Study`):
    names and units from the plant FMU's model description (the Modelica declarations), the noise
    density's unit from :class:`mvp.scenario.NoiseSpec`."""
    from fmpy import read_model_description

    units: dict[str, str] = {}
    for v in read_model_description(str(resolve_plant(study.base.plant.fmu).fmu)).modelVariables:
        units.setdefault(v.name.split("[")[0], v.unit or (v.declaredType.unit if v.declaredType else None) or "")
    labels = {"noise_density": "accelerometer noise density [(m/s²)/√Hz]", "noise_seed": "noise seed"}
    for column in study.parameter_columns():
        if column not in labels:
            labels[column] = axis_label(column, units.get(column.split("[")[0], ""))
    return labels


_PLAIN = matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}")
_SPARSE = matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}" if f"{v:.0e}"[0] in "25" else "")

#: panels per row of :func:`errors_vs_parameters`
PANELS_PER_ROW = 6


def errors_vs_parameters(rows: Sequence[dict[str, Any]], parameter_columns: Sequence[str], title: str = "",
                         labels: dict[str, str] | None = None):
    """Final true amplitude and phase error (a pair of rows of panels) against each drawn value
    (the noise seed, a label rather than a value, is left out); ``labels`` (column -> axis label,
    :func:`parameter_labels`) names the x axes, else the columns do."""
    labels = labels or {}
    cols = [c for c in parameter_columns if c != "noise_seed"] or ["sample"]
    n = len(cols)
    per_row = min(n, PANELS_PER_ROW)
    groups = -(-n // per_row)
    fig, grid = plt.subplots(2 * groups, per_row, figsize=(max(4.0, 3.0 * per_row), 3.0 * 2 * groups),
                             squeeze=False)
    good = np.array([r["status"] in GOOD_ENDINGS for r in rows], dtype=bool)
    amp = np.array([_f(r["final_amplitude_error_pct_true"]) for r in rows])
    ph = np.array([_f(r["final_phase_error_deg_true"]) for r in rows])
    tol_a, tol_p = report.MILESTONES[0]
    for j in range(groups * per_row, n, -1):        # unused panels of the last group
        for i in (0, 1):
            grid[2 * (groups - 1) + i, (j - 1) % per_row].set_visible(False)
    for index, c in enumerate(cols):
        g, j = divmod(index, per_row)
        x = np.array([_f(r[c]) for r in rows])
        for i, (y, tol, label) in enumerate(((amp, tol_a, "final true |amplitude error| [%]"),
                                             (ph, tol_p, "final true |phase error| [deg]"))):
            ax = grid[2 * g + i, j]
            ax.scatter(x[good], y[good], s=8, color="C0", label="converged / max-iterations")
            if (~good).any():
                ax.scatter(x[~good], y[~good], s=14, marker="x", color="C3", label="other endings")
            ax.axhline(tol, color="0.4", lw=0.8, ls="--")
            finite = y[np.isfinite(y)]
            if finite.size and finite.min() > 0:       # the same log scale on every panel of a quantity
                ax.set_yscale("log")
                ax.set_ylim(0.8 * min(finite.min(), tol), 1.25 * max(finite.max(), tol))
                ax.yaxis.set_major_formatter(_PLAIN)
                ax.yaxis.set_minor_formatter(_SPARSE)
            ax.grid(True, lw=0.3)
            if j == 0:
                ax.set_ylabel(label, fontsize=8)
            ax.set_xlabel(labels.get(c, c), fontsize=8)
            ax.tick_params(labelsize=7)
    grid[0, 0].legend(fontsize=7, loc="best")
    if title:
        fig.suptitle(title, fontsize=10)
    # fixed margins: tight_layout's measuring of the log axes' minor ticks costs seconds
    fig.subplots_adjust(left=0.55 / fig.get_figwidth() + 0.04, right=0.99, bottom=0.08 / groups, top=1 - 0.3 / (3 * groups),
                        wspace=0.3, hspace=0.45)
    return fig


def _f(v) -> float:
    return math.nan if v is None else float(v)


def save(fig, path: Path, dpi: int = 110) -> Path:
    """Write ``fig`` as a PNG at ``path``, atomically, and close it."""
    try:
        atomic_write(Path(path), lambda tmp: fig.savefig(tmp, dpi=dpi, format="png"))
    finally:
        plt.close(fig)
    return Path(path)


def write_all(directory: Path, summary: dict[str, Any], rows: Sequence[dict[str, Any]],
              parameter_columns: Sequence[str], labels: dict[str, str] | None = None) -> list[Path]:
    """Both figures in ``directory`` (``labels``: see :func:`errors_vs_parameters`)."""
    directory = Path(directory)
    return [save(iterations_cdf(summary), directory / FIGURES[0]),
            save(errors_vs_parameters(rows, parameter_columns, f"{summary['study']}: final errors against the "
                                      f"drawn values ({summary['completed']} samples)", labels),
                 directory / FIGURES[1])]
