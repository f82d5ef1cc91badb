"""Files a lab opens without this toolkit: ``table.csv`` and ``series.mat`` of a run.

- :func:`table_rows`: every iteration x line x DOF, the same rows as summary.json's tables
  (:func:`mvp.report.iteration_entry`) with the iteration and its time in front; the column
  names carry their units (``frequency_Hz``, ``phase_deg``, ``amplitude_error_pct``); the
  amplitudes are in SI, m/s2 for Ax Ay Az and rad/s2 for Arx Ary Arz, as ``amplitude_unit`` says.
- :func:`series_content`: the logged series for MATLAB/Octave (``scipy.io.savemat``): time, the
  targets, the accelerometer channels in use only, the true 6-DOF accelerations, the leg forces
  and the controller's state changes with their names.

Numbers only; :mod:`mvp.writer` writes the files (atomically).
"""
from __future__ import annotations

import csv
import io

import numpy as np

from mvp.contract import DOF_NAMES, DOF_UNITS, state_name
from mvp.records import IterationRecord, Series
from mvp.report import iteration_entry, targets
from mvp.scenario import Scenario

__all__ = ["table_rows", "table_csv", "series_content", "TABLE_COLUMNS"]

#: the columns of table.csv, in order (the true values are empty without a true measurement)
TABLE_COLUMNS = ("iteration", "time_s", "line", "frequency_Hz", "dof", "amplitude_unit", "target_amplitude",
                 "amplitude", "amplitude_error_pct", "amplitude_error_ci95_pct", "target_phase_deg", "phase_deg",
                 "phase_error_deg", "phase_error_ci95_deg", "true_amplitude", "true_amplitude_error_pct",
                 "true_phase_deg", "true_phase_error_deg")


def table_rows(scenario: Scenario, records: list[IterationRecord]) -> list[dict]:
    """One row per iteration, line and DOF (see the module docstring)."""
    units = dict(zip(DOF_NAMES, DOF_UNITS))
    out = []
    for rec in records:
        for row in iteration_entry(rec, scenario)["table"]:
            full = {"iteration": rec.iteration, "time_s": rec.time_s, "amplitude_unit": units[row["dof"]], **row}
            out.append({c: full.get(c) for c in TABLE_COLUMNS})
    return out


def table_csv(scenario: Scenario, records: list[IterationRecord]) -> str:
    """table.csv's text: a header of :data:`TABLE_COLUMNS`, empty cells for missing values."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=TABLE_COLUMNS, lineterminator="\n")
    w.writeheader()
    for row in table_rows(scenario, records):
        w.writerow({k: ("" if v is None else repr(v) if isinstance(v, float) else v) for k, v in row.items()})
    return buf.getvalue()


def series_content(scenario: Scenario, series: Series, channels: int) -> dict:
    """series.mat's variables (``channels``: the accelerometer channels in use, 1..channels)."""
    f, amp, phase = targets(scenario)
    events = np.zeros((len(series.events),), dtype=[("time_s", "f8"), ("iteration", "i4"), ("state", "i4"),
                                                   ("state_name", "O")])
    for k, (t, it, st) in enumerate(series.events):
        events[k] = (t, it, st, state_name(st))
    return {
        "time_s": np.asarray(series.time_s, float)[:, None],
        "dof_names": np.array(DOF_NAMES, dtype=object),
        "dof_units": np.array(DOF_UNITS, dtype=object),
        "platform_accel_SI": np.asarray(series.platform_accel, float),
        "sensor_accel_m_s2": np.asarray(series.sensor_accel, float)[:, :channels],
        "controller_input_m_s2": np.asarray(series.controller_input, float)[:, :channels],
        "leg_force_N": np.asarray(series.leg_force_N, float),
        "line_frequency_Hz": f[:, None],
        "target_amplitude_SI": amp,
        "target_phase_deg": phase,
        "events": events,
        "scenario": scenario.name,
    }
