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

import os
import shutil
import sys
from pathlib import Path
from typing import Any

import numpy as np

from mvp import lab_files, liveness
from mvp.files import fallback_folder, link_latest, write_json, write_mat, write_series, write_text
from mvp.paths import RESULTS_DIR
from mvp.records import IterationRecord, Outcome, Series
from mvp.report import format_milestones, format_table, summary
from mvp.report_html import report_html
from mvp.scenario import Scenario

__all__ = ["RunWriter"]




class RunWriter:
    """Writes one run under ``results/<scenario>/<run-id>/`` as it goes.

    ``add(record)`` rewrites summary.json after every iteration; ``finish`` writes the
    final summary, the series, the figures and the text table. ``results/<scenario>/latest``
    points at the newest run that started stepping (``started()``, the masters' ``on_start``):
    a run refused before stepping keeps its folder (its summary says why) but not ``latest``.

    The summary records the process writing the run (``process``: pid, host, start time;
    :mod:`mvp.liveness` tells an abandoned run from a live one). A full disk: at the start
    (the first summaries) a ValueError, the folder and ``latest`` as they were; during the
    run a warning, the campaign goes on; at the end each file that does not fit is written
    to :func:`fallback_folder` instead, the summary lists it (``files_not_written``,
    ``files_written_to``) and ``problem`` says so in one line. A summary that no longer fits
    is replaced by a short one (status, message, those lists, where the full one is)."""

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
        self.run["process"] = liveness.this_process()
        self.dir.mkdir(parents=True)
        self.log_decimation = log_decimation
        self.sensor_to_dof = sensor_to_dof      # 6 x nSensors, for the controller's view in the spectrum figure
        self._base = base
        self.finished = False
        self.not_written: list[str] = []        # files that did not fit in self.dir
        self.lost: list[str] = []               # ... nor in the fallback folder
        self.elsewhere: Path | None = None      # where the files that did not fit went
        self.problem: str | None = None         # one line saying so (None: everything written)
        self._write_error: OSError | None = None
        self._previous_latest: str | None = None
        self._refused = False
        try:
            self._write_summary(Outcome(status="starting"))
        except OSError as exc:                  # nothing written: no folder left behind
            shutil.rmtree(self.dir, ignore_errors=True)
            raise ValueError(f"cannot write {self.dir / 'summary.json'} ({exc.strerror or exc}); expected a "
                             f"writable directory with room for the results") from None

    def started(self) -> None:
        """Stepping began: ``latest`` points here, summary.json says "running". If that cannot be
        written (a full disk): ``latest`` back as it was, the summary an error (if it fits) and
        ValueError: nothing was computed yet, the run is refused as an unwritable output is."""
        try:
            self._previous_latest = os.readlink(self._base / "latest")
        except OSError:
            self._previous_latest = None
        try:
            self._link_latest(self._base)
            self._write_summary(Outcome(status="running"))
        except OSError as exc:
            message = (f"cannot write {self.dir / 'summary.json'} as the run starts ({exc.strerror or exc}); "
                       f"expected room for the results")
            self._restore_latest()
            self._store_summary(Outcome(status="error", message=message))
            self.finished = self._refused = True
            raise ValueError(message) from None

    def _link_latest(self, base: Path) -> None:
        link_latest(self.dir)

    def _restore_latest(self) -> None:
        """``latest`` back to the run it named before this one started (or none)."""
        link = self._base / "latest"
        try:
            if os.readlink(link) != self.dir.name:
                return
        except OSError:
            return
        try:
            if self._previous_latest is not None:
                link_latest(self._base / self._previous_latest)
                return
        except OSError:
            pass
        link.unlink(missing_ok=True)

    def _write_summary(self, outcome: Outcome) -> None:
        write_json(self.dir / "summary.json", self._summary(outcome))

    def _summary(self, outcome: Outcome) -> dict[str, Any]:
        content = summary(self.scenario, self.records, outcome, self.run)
        if self.not_written:
            content.update(files_not_written=list(self.not_written), files_written_to=self.elsewhere,
                           files_lost=list(self.lost))
        return content

    def _store_summary(self, outcome: Outcome) -> str | None:
        """Write the summary whatever the disk: in full (atomically); else in full to the fallback
        folder and a short one here, in place of the old one; else none here (and ``latest`` back
        as it was), so that no summary is left saying "running". Returns "full", "short" or None."""
        content = self._summary(outcome)
        try:
            write_json(self.dir / "summary.json", content)
            return "full"
        except OSError as exc:
            self._write_error = self._write_error or exc
        full = None
        try:
            folder = self._fallback()
            write_json(folder / "summary.json", content)
            full = folder / "summary.json"
        except OSError:
            pass
        short = {k: content.get(k) for k in ("scenario", "run_id", "command", "process", "status", "message",
                                             "simulated_time_s", "iterations_done")}
        short.update(files_not_written=list(self.not_written) + ["summary.json (this is a short one)"],
                     files_written_to=self.elsewhere if full else None, full_summary=full)
        (self.dir / "summary.json").unlink(missing_ok=True)      # the stale one makes room for the short one
        try:
            write_json(self.dir / "summary.json", short)
            return "short"
        except OSError:
            (self.dir / "summary.json").unlink(missing_ok=True)
            self._restore_latest()
            return None

    def _fallback(self) -> Path:
        if self.elsewhere is None:
            self.elsewhere = fallback_folder(self.scenario.name, self.dir.name)
        self.elsewhere.mkdir(parents=True, exist_ok=True)
        return self.elsewhere

    def add(self, record: IterationRecord, outcome: Outcome | None = None) -> None:
        """Keep ``record`` and rewrite summary.json (a full disk: a warning, once; the campaign goes on)."""
        self.records.append(record)
        try:
            self._write_summary(outcome or Outcome(status="running", simulated_time_s=record.time_s))
        except OSError as exc:
            if self._write_error is None:
                print(f"mvp: warning: cannot update {self.dir / 'summary.json'} ({exc.strerror or exc}); the "
                      f"campaign goes on, its results are written at the end where they fit", file=sys.stderr)
            self._write_error = exc

    def _channels(self) -> int:
        """Accelerometer channels in use (the controller's map's width, else the scenario's count)."""
        return self.sensor_to_dof.shape[1] if self.sensor_to_dof is not None else self.scenario.sensors.channels

    def _files(self, outcome: Outcome, series: Series | None, plots: bool) -> list[tuple[str, Any]]:
        """(name, write(folder)) of every file after the summary, in the order they are written."""
        files: list[tuple[str, Any]] = [
            ("table.txt", lambda d: write_text(d / "table.txt", format_table(self.scenario, self.records) + "\n"
                                               + format_milestones(self.scenario, self.records))),
            ("table.csv", lambda d: write_text(d / "table.csv", lab_files.table_csv(self.scenario, self.records)))]
        if series is not None and len(series):
            stored = series.decimated(self.log_decimation)
            files += [("series.npz", lambda d: write_series(d / "series.npz", stored)),
                      ("series.mat", lambda d: write_mat(d / "series.mat", lab_files.series_content(
                          self.scenario, stored, self._channels())))]
            if plots:
                from mvp import plots as _plots
                files.append(("figures", lambda d: _plots.write_all(d, self.scenario, self.records, series,
                                                                    self.sensor_to_dof)))
        files.append(("report.html", lambda d: write_text(d / "report.html", report_html(
            self._summary(outcome), d, series.events if series is not None else None))))
        return files

    def _write_elsewhere(self, name: str, write, exc: OSError) -> None:
        """``name`` did not fit here: write it to the fallback folder (``lost`` if it fails there too)."""
        self._write_error = self._write_error or exc
        try:
            written = write(self._fallback())
        except OSError:
            written = None
            self.lost.append(name)
        if name == "figures" and written:     # the figures that are not here
            self.not_written += [p.name for p in written if not (self.dir / p.name).exists()]
        else:
            self.not_written.append(name)

    def finish(self, outcome: Outcome, series: Series | None, plots: bool = True) -> Path:
        """Write everything that is left; returns the run directory. The final summary comes
        first; an interruption while writing the table, the series or the figures is recorded
        in it (status "interrupted", the campaign's own ending in the message) and re-raised.
        A file that does not fit is written to the fallback folder (``problem`` says where)."""
        if self._refused:                       # refused as it started (started()): said so already
            return self.dir
        stored = self._store_summary(outcome)
        self.finished = True
        try:
            for name, write in self._files(outcome, series, plots):
                try:
                    write(self.dir)
                except OSError as exc:
                    self._write_elsewhere(name, write, exc)
            if self.not_written or stored != "full":
                stored = self._store_summary(outcome)
        except KeyboardInterrupt as exc:
            self._store_summary(Outcome(
                status="interrupted", message=f"interrupted while writing the results ({exc or 'SIGINT'}); "
                f"the campaign had ended: {outcome.status} ({outcome.message})",
                simulated_time_s=outcome.simulated_time_s, wall_time_s=outcome.wall_time_s, steps=outcome.steps))
            raise
        if self.not_written or stored != "full":
            why = self._write_error.strerror or str(self._write_error)
            what = ", ".join(self.not_written) or "summary.json"
            where = (f"written to {self.elsewhere} instead" if self.elsewhere and not self.lost else
                     f"{', '.join(self.lost) or 'they'} could not be written anywhere (no room in "
                     f"{self.elsewhere} either)")
            summary_note = {"full": "", "short": "; summary.json there is a short one",
                            None: "; no summary could be written there"}[stored]
            self.problem = f"could not write {what} in {self.dir} ({why}): {where}{summary_note}"
        return self.dir
