"""A study run on disk: ``<out>/studies/<study>/<run-id>/``.

- ``study.json``: what the run is (the study's draws, seed, number of samples, the
  fingerprint of everything a row depends on, the command), written when the run is made;
- ``samples.jsonl``: the durable per-sample store. The engine appends each sample's row
  as soon as it arrives, one JSON line, flushed and fsync'ed, so an interrupted run
  (Ctrl-C, SIGTERM, a lost machine) keeps every finished sample. A line cut short by a
  crash is ignored; a sample that appears twice (a worker lost after its result was sent
  and the task rerun, or a line written again on resume) is counted once: rows are
  deduplicated by sample id, first line first;
- ``samples.parquet`` (one row per sample, sorted by id), ``summary.json`` and the
  figures, written atomically at the end (summary.json also on interruption, status
  ``interrupted``);
- ``<out>/studies/<study>/latest`` points at the newest run that started;
- ``.lock``: held (``fcntl.flock``) by the process running the run, which it names; a second
  process that would run the same run (two ``--resume`` at once) gets :class:`RunLocked`.
  The kernel releases it when that process dies, however it dies, so a run whose summary says
  ``running`` but whose lock is free was abandoned.

A run is resumed (``--resume [RUN_ID]``) only when its fingerprint equals the study's
as loaded now with the run's seed and number of samples (same file, base scenario and
FMUs); otherwise :class:`RunError` says what changed.
"""
from __future__ import annotations

import datetime as _dt
import fcntl
import json
import math
import os
from pathlib import Path
from typing import Any, Iterable

from mvp.study.spec import Study
from mvp.files import atomic_write, link_latest, write_json
from mvp.liveness import this_process

__all__ = ["RunError", "RunLocked", "StudyRun", "new_run_id", "study_dir", "read_rows", "write_parquet", "read_table"]

STATE_COMPLETE = "complete"


class RunError(ValueError):
    """A run that cannot be made or resumed as asked."""


class RunLocked(RunError):
    """Another process is running this run."""


LOCK_FILE = ".lock"


def study_dir(out: Path, study_name: str) -> Path:
    return Path(out) / "studies" / study_name


def new_run_id(study: Study) -> str:
    """``20260101T120000Z-s2026-n1000`` (UTC)."""
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    return f"{stamp}-s{study.seed}-n{study.samples}"


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _status(run_dir: Path) -> str | None:
    try:
        return json.loads((run_dir / "summary.json").read_text(encoding="utf-8")).get("status")
    except (OSError, ValueError):
        return None


def _meta(run_dir: Path) -> dict[str, Any] | None:
    try:
        return json.loads((run_dir / "study.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def runs(out: Path, study_name: str) -> list[tuple[Path, dict[str, Any]]]:
    """The runs of a study under ``out``, oldest first: (directory, study.json)."""
    base = study_dir(out, study_name)
    found = []
    for d in sorted(base.glob("*/study.json")) if base.is_dir() else []:
        meta = _meta(d.parent)
        if meta is not None and not d.parent.is_symlink():
            found.append((d.parent, meta))
    return sorted(found, key=lambda x: (x[1].get("created", ""), x[0].name))


def resume_target(out: Path, study_name: str, run_id: str | None) -> tuple[Path, dict[str, Any]]:
    """The run to resume: ``run_id``, or (None) the newest unfinished run of the study."""
    all_runs = runs(out, study_name)
    if run_id is not None:
        for d, meta in all_runs:
            if d.name == run_id:
                return d, meta
        known = ", ".join(d.name for d, _ in all_runs) or "none"
        raise RunError(f"--resume {run_id}: no run of {study_name} with that id under "
                       f"{study_dir(out, study_name)} (runs: {known})")
    unfinished = [(d, m) for d, m in all_runs if _status(d) != STATE_COMPLETE]
    if not unfinished:
        raise RunError(f"--resume: no unfinished run of {study_name} under {study_dir(out, study_name)}")
    return unfinished[-1]


class StudyRun:
    """One run's directory: made new (:meth:`create`) or opened to resume (:meth:`open`)."""

    def __init__(self, study: Study, directory: Path, meta: dict[str, Any]):
        self.study, self.dir, self.meta = study, Path(directory), meta
        self.id = self.dir.name
        self.store = self.dir / "samples.jsonl"
        self.skipped: list[int] = []       # lines of the store the last rows() skipped
        self._fh = None
        self._lock = None

    def lock(self) -> None:
        """Take the run's lock for this process (until :meth:`unlock` or its exit), or raise
        :class:`RunLocked` naming the process that holds it."""
        fh = open(self.dir / LOCK_FILE, "a+", encoding="utf-8")
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.seek(0)
            holder = fh.read().strip() or "a process that did not say which"
            fh.close()
            raise RunLocked(f"run {self.id} is being run by another process ({holder}); this one does nothing: "
                            f"wait for that one to end, or stop it and resume again") from None
        p = this_process()
        try:
            fh.seek(0)
            fh.truncate()
            fh.write(f"pid {p['pid']} on {p['host']}, started {p['started']}\n")
            fh.flush()
        except OSError:                  # a full disk: the lock holds all the same
            pass
        self._lock = fh

    def unlock(self) -> None:
        if self._lock is not None:
            self._lock.close()           # closing the file releases the flock
            self._lock = None

    # ---- making and opening ------------------------------------------------------------

    @classmethod
    def create(cls, study: Study, out: Path, run_id: str | None = None, command: str = "") -> "StudyRun":
        base = study_dir(out, study.name)
        if run_id is not None:
            if not run_id or "/" in run_id or run_id.startswith(".") or run_id == "latest":
                raise RunError(f"--run-id {run_id!r}: a run id is a folder name (no '/', not 'latest')")
            if (base / run_id).exists():
                raise RunError(f"--run-id {run_id}: {base / run_id} exists already (continue it with --resume "
                               f"{run_id})")
            directory = base / run_id
        else:
            rid = new_run_id(study)
            directory, n = base / rid, 1
            while directory.exists():
                n += 1
                directory = base / f"{rid}-{n}"
        directory.mkdir(parents=True)
        run = cls(study, directory, {})
        run.lock()
        meta = {"run_id": directory.name, "fingerprint": study.fingerprint, "created":
                _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="microseconds"), "command": command,
                **study.describe()}
        write_json(directory / "study.json", meta)
        run.meta = meta
        run.store.touch()
        _fsync_dir(directory)
        return run

    @classmethod
    def open(cls, study: Study, directory: Path, meta: dict[str, Any]) -> "StudyRun":
        """Open ``directory`` to resume it; ``study`` must have been given the run's seed and number
        of samples (:func:`options_of`). Raises :class:`RunError` when the study changed."""
        if meta.get("fingerprint") != study.fingerprint:
            now = study.describe()
            changed = sorted(k for k in set(now) | set(meta)
                             if k not in ("file", "assumptions", "title") and k in now and now.get(k) != meta.get(k))
            what = ", ".join(changed) if changed else "the base scenario's content or the FMUs (their GUIDs)"
            raise RunError(f"cannot resume {directory.name}: the study differs from the one that run was started "
                           f"with ({what}); start a new run instead")
        run = cls(study, directory, meta)
        run.lock()
        return run

    # ---- the store -----------------------------------------------------------------------

    def append(self, row: dict[str, Any]) -> None:
        """Append one row to samples.jsonl, durably (flush + fsync)."""
        if self._fh is None:
            torn = False
            with open(self.store, "ab+") as fh:     # a line cut short by a crash: end it first
                if fh.seek(0, os.SEEK_END) > 0:
                    fh.seek(-1, os.SEEK_END)
                    torn = fh.read(1) != b"\n"
            self._fh = open(self.store, "a", encoding="utf-8")
            if torn:
                self._fh.write("\n")
        self._fh.write(json.dumps(_json_row(row), allow_nan=False) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def rows(self, kinds: dict[str, str]) -> dict[int, dict[str, Any]]:
        """The stored rows by sample id (deduplicated, first wins); ``skipped`` is then the numbers
        of the lines that were not rows (cut short, not UTF-8 JSON)."""
        self.skipped = []
        return read_rows(self.store, kinds, self.skipped)

    def link_latest(self) -> None:
        link_latest(self.dir)


def options_of(meta: dict[str, Any]) -> dict[str, int]:
    """The seed and number of samples a run was started with."""
    return {"seed": int(meta["seed"]), "samples": int(meta["samples"])}


def _json_row(row: dict[str, Any]) -> dict[str, Any]:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in row.items()}


def read_rows(path: Path, kinds: dict[str, str], skipped: list[int] | None = None) -> dict[int, dict[str, Any]]:
    """Rows of a samples.jsonl by sample id: a line that does not parse (cut short by a crash, or
    bytes that are not UTF-8) is skipped, and its number (from 1) appended to ``skipped``; a
    sample id seen before is ignored, missing floats come back as NaN."""
    out: dict[int, dict[str, Any]] = {}
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        return out
    for number, raw in enumerate(data.split(b"\n"), 1):
        if not raw.strip():
            continue
        try:
            row = json.loads(raw.decode("utf-8"))
            sample = int(row["sample"])
        except (ValueError, KeyError, TypeError):        # UnicodeDecodeError is a ValueError
            if skipped is not None:
                skipped.append(number)
            continue
        if sample in out:
            continue
        for key, kind in kinds.items():
            if kind == "float" and row.get(key) is None:
                row[key] = math.nan
        out[sample] = {k: row.get(k) for k in kinds}
    return out


def _arrow_table(rows: Iterable[dict[str, Any]], kinds: dict[str, str], metadata: dict[str, str]):
    import pyarrow as pa
    types = {"int": pa.int64(), "int?": pa.int64(), "float": pa.float64(), "str": pa.string()}
    rows = list(rows)
    arrays, fields = [], []
    for name, kind in kinds.items():
        values = [r.get(name) for r in rows]
        if kind == "float":
            values = [math.nan if v is None else float(v) for v in values]
        arrays.append(pa.array(values, type=types[kind]))
        fields.append(pa.field(name, types[kind], nullable=kind in ("int?", "str")))
    return pa.Table.from_arrays(arrays, schema=pa.schema(fields, metadata=metadata))


def write_parquet(path: Path, rows: Iterable[dict[str, Any]], kinds: dict[str, str],
                  metadata: dict[str, str] | None = None) -> None:
    """The rows as a Parquet file (columns and types of ``kinds``), written atomically."""
    import pyarrow.parquet as pq
    table = _arrow_table(rows, kinds, metadata or {})
    atomic_write(Path(path), lambda tmp: pq.write_table(table, str(tmp)))


def read_table(path: Path):
    """A samples.parquet as a pandas DataFrame (integers with missing values as pandas' Int64)."""
    import pandas as pd
    import pyarrow as pa
    import pyarrow.parquet as pq
    return pq.read_table(str(path)).to_pandas(types_mapper={pa.int64(): pd.Int64Dtype()}.get)
