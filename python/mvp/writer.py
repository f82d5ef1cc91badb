"""Files of a run: ``results/<scenario>/<run-id>/``, each written atomically.

:class:`RunWriter` rewrites ``summary.json`` after every iteration (a run stopped
early keeps its finished iterations) and writes ``table.txt``, ``table.csv`` and
``series.npz`` / ``series.mat`` (:mod:`mvp.lab_files`: what a spreadsheet or MATLAB opens),
through :mod:`mvp.plots` the figures, and ``report.html`` (:mod:`mvp.report_html`) at the end. Every file is written to a
temporary name in the same folder and renamed, so a reader never sees half a
file, and the temporary is removed if writing fails or is interrupted.
summary.json is standard JSON: NaN and infinities are written as null.
"""
from __future__ import annotations

import datetime as _dt
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from mvp import lab_files
from mvp.paths import RESULTS_DIR
from mvp.records import IterationRecord, Outcome, Series
from mvp.report import format_milestones, format_table, summary
from mvp.report_html import report_html
from mvp.scenario import Scenario

__all__ = ["RunWriter", "write_json", "write_text", "write_series", "write_mat", "read_series", "new_run_id",
           "link_latest"]




_UMASK = os.umask(0o022)
os.umask(_UMASK)


def _atomic(path: Path, write) -> None:
    """Call ``write(tmp_path)`` and rename the temporary file onto ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        os.chmod(tmp, 0o666 & ~_UMASK)        # mkstemp makes 0600; results are for everyone to read
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_json(path: Path, content: Any) -> None:
    """Write ``content`` as indented JSON, atomically."""
    text = json.dumps(_json_safe(content), indent=2, allow_nan=False) + "\n"
    _atomic(Path(path), lambda tmp: tmp.write_text(text, encoding="utf-8"))


def write_text(path: Path, text: str) -> None:
    _atomic(Path(path), lambda tmp: tmp.write_text(text, encoding="utf-8"))


def _json_safe(o: Any) -> Any:
    """``o`` with numpy values as Python ones, paths as strings and NaN or infinities as None
    (standard JSON has neither; a reader in any language must parse summary.json)."""
    if isinstance(o, dict):
        return {str(k): _json_safe(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_json_safe(v) for v in o]
    if isinstance(o, np.ndarray):
        return _json_safe(o.tolist())
    if isinstance(o, np.generic):
        o = o.item()
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, Path):
        return str(o)
    if o is None or isinstance(o, (str, int, bool)):
        return o
    if hasattr(o, "__dataclass_fields__"):
        return _json_safe({k: getattr(o, k) for k in o.__dataclass_fields__})
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def write_series(path: Path, series: Series) -> None:
    """The series as a compressed .npz (float32 signals, float64 time), atomically."""
    def write(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            np.savez_compressed(
                fh, time_s=series.time_s,
                platform_accel=series.platform_accel.astype(np.float32),
                sensor_accel=series.sensor_accel.astype(np.float32),
                controller_input=series.controller_input.astype(np.float32),
                leg_force_N=series.leg_force_N.astype(np.float32),
                events=np.array(series.events, dtype=float).reshape(-1, 3))
    _atomic(Path(path), write)


def write_mat(path: Path, content: dict) -> None:
    """``content`` as a MATLAB/Octave .mat file (scipy.io.savemat, version 5), atomically."""
    from scipy.io import savemat

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            savemat(fh, content, do_compression=True, oned_as="column")
    _atomic(Path(path), write)


def read_series(path: Path) -> Series:
    with np.load(path) as z:
        return Series(z["time_s"], z["platform_accel"], z["sensor_accel"], z["controller_input"],
                      z["leg_force_N"], [(float(t), int(i), int(s)) for t, i, s in z["events"]])


def link_latest(run_dir: Path) -> None:
    """``<run_dir>/../latest`` -> ``run_dir``, replaced atomically (no stray temporary link)."""
    run_dir = Path(run_dir)
    link = run_dir.parent / "latest"
    tmp = run_dir.parent / f".latest.{os.getpid()}.tmp"
    tmp.unlink(missing_ok=True)
    try:
        tmp.symlink_to(run_dir.name)
        os.replace(tmp, link)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def check_results_folder(folder: Path, option: str = "--out", latest: bool = True) -> None:
    """Make ``folder`` (a scenario's results folder, ``<out>/<scenario>``) if it does not exist and
    check that a file can be written in it and (``latest``) that its ``latest`` link can be
    replaced: ValueError naming the path and what was expected, before anything runs
    (``option`` names where the path came from)."""
    folder = Path(folder)
    for p in (folder, *folder.parents):        # the first that exists must be a folder
        if p.exists():
            if not p.is_dir():
                raise ValueError(f"{option}: {p} is a file; expected a directory there (or nothing)")
            break
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".write-test.", suffix=".tmp", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ValueError(f"{option}: cannot write in {folder} ({exc.strerror or exc}); expected a writable "
                         f"directory") from None
    link = folder / "latest"
    if latest and link.is_dir() and not link.is_symlink():
        raise ValueError(f"{option}: {link} is a directory; expected the link to the newest run there (or "
                         f"nothing): move it away")


def new_run_id(plant_label: str, seed: int) -> str:
    """``20250101T120000Z-simplified-s1`` (UTC)."""
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    return f"{stamp}-{plant_label}-s{seed}"


class RunWriter:
    """Writes one run under ``results/<scenario>/<run-id>/`` as it goes.

    ``add(record)`` rewrites summary.json after every iteration; ``finish`` writes the
    final summary, the series, the figures and the text table. ``results/<scenario>/latest``
    points at the newest run that started stepping (``started()``, the masters' ``on_start``):
    a run refused before stepping keeps its folder (its summary says why) but not ``latest``."""

    def __init__(self, scenario: Scenario, run: dict[str, Any], results_dir: Path | None = None,
                 log_decimation: int = 1, sensor_to_dof: np.ndarray | None = None):
        self.scenario = scenario
        self.run = dict(run)
        self.records: list[IterationRecord] = []
        base = Path(results_dir or RESULTS_DIR) / scenario.name
        run_id = self.run["run_id"]
        self.dir = base / run_id
        n = 1
        while self.dir.exists():
            n += 1
            self.dir = base / f"{run_id}-{n}"
        self.run["run_id"] = self.dir.name
        self.dir.mkdir(parents=True)
        self.log_decimation = log_decimation
        self.sensor_to_dof = sensor_to_dof      # 6 x nSensors, for the controller's view in the spectrum figure
        self._base = base
        self.finished = False
        self._write_summary(Outcome(status="starting"))

    def started(self) -> None:
        """Stepping began: ``latest`` points here, summary.json says "running"."""
        self._link_latest(self._base)
        self._write_summary(Outcome(status="running"))

    def _link_latest(self, base: Path) -> None:
        link_latest(self.dir)

    def _write_summary(self, outcome: Outcome) -> None:
        write_json(self.dir / "summary.json", summary(self.scenario, self.records, outcome, self.run))

    def add(self, record: IterationRecord, outcome: Outcome | None = None) -> None:
        """Keep ``record`` and rewrite summary.json."""
        self.records.append(record)
        self._write_summary(outcome or Outcome(status="running", simulated_time_s=record.time_s))

    def _channels(self) -> int:
        """Accelerometer channels in use (the controller's map's width, else the scenario's count)."""
        return self.sensor_to_dof.shape[1] if self.sensor_to_dof is not None else self.scenario.sensors.channels

    def finish(self, outcome: Outcome, series: Series | None, plots: bool = True) -> Path:
        """Write everything that is left; returns the run directory. The final summary comes
        first; an interruption while writing the table, the series or the figures is recorded
        in it (status "interrupted", the campaign's own ending in the message) and re-raised."""
        self._write_summary(outcome)
        self.finished = True
        try:
            write_text(self.dir / "table.txt", format_table(self.scenario, self.records)
                       + "\n" + format_milestones(self.scenario, self.records))
            write_text(self.dir / "table.csv", lab_files.table_csv(self.scenario, self.records))
            if series is not None and len(series):
                write_series(self.dir / "series.npz", series.decimated(self.log_decimation))
                write_mat(self.dir / "series.mat", lab_files.series_content(
                    self.scenario, series.decimated(self.log_decimation), self._channels()))
                if plots:
                    from mvp import plots as _plots
                    _plots.write_all(self.dir, self.scenario, self.records, series, self.sensor_to_dof)
            write_text(self.dir / "report.html", report_html(summary(self.scenario, self.records, outcome, self.run),
                                                             self.dir, series.events if series is not None else None))
        except KeyboardInterrupt as exc:
            self._write_summary(Outcome(
                status="interrupted", message=f"interrupted while writing the results ({exc or 'SIGINT'}); "
                f"the campaign had ended: {outcome.status} ({outcome.message})",
                simulated_time_s=outcome.simulated_time_s, wall_time_s=outcome.wall_time_s, steps=outcome.steps))
            raise
        return self.dir
