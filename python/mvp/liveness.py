"""Whose run is it, and is that process still there.

A run's summary records the process that writes it (:func:`this_process`: pid, host, the
process's start time). A summary that still says ``starting`` or ``running`` after that
process was killed (SIGKILL, a lost machine, a crash) would say so for ever; :func:`gone`
tells such a run from a live one: on the same host, the pid is not alive, or it is alive
with another start time (the pid was reused). A process on another host cannot be seen
from here, so its run is never called abandoned.

:func:`mark_abandoned` rewrites such a summary (status ``abandoned``, the reason in the
message, what the run had finished kept); :func:`abandoned_runs` finds them in a scenario's
results folder. :func:`owned_tempdir` makes a temporary folder with its owner recorded
inside, after removing the folders of the same prefix whose owner is gone (the rig
emulator's folder, left behind by a master that was killed).
"""
from __future__ import annotations

import datetime as _dt
import json
import os
import shutil
import socket
import tempfile
import time
from pathlib import Path
from typing import Any

from mvp.files import write_json

__all__ = ["this_process", "gone", "abandoned", "mark_abandoned", "abandoned_runs", "owned_tempdir",
           "clean_stale_tempdirs", "LIVE_STATUSES"]

#: the statuses of a run whose process is writing it
LIVE_STATUSES = ("starting", "running")
#: two readings of one process's start time differ by a clock tick at most (10 ms); a reused pid's by more
_SAME_START_S = 0.5
#: the owner file in a folder made by owned_tempdir
OWNER_FILE = "owner.json"


def _host() -> str:
    return socket.gethostname()


def _start_time(pid: int) -> float | None:
    """When process ``pid`` started (s since the epoch), from /proc; None if it does not exist,
    is a zombie, or this system has no /proc."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
        boot = next(ln for ln in Path("/proc/stat").read_text().splitlines() if ln.startswith("btime "))
    except (OSError, StopIteration):
        return None
    fields = stat[stat.rfind(")") + 2:].split()       # after "pid (comm) ": state is field 3
    if fields[0] in ("Z", "X"):                       # exited, not yet reaped: gone
        return None
    return int(boot.split()[1]) + int(fields[19]) / os.sysconf("SC_CLK_TCK")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:           # someone else's process: it exists
        return True
    return True


def this_process() -> dict[str, Any]:
    """``{"pid", "host", "started"}`` of this process (``started``: UTC, ISO 8601, from the
    kernel's record of the process, so that a later reader can tell a reused pid)."""
    pid = os.getpid()
    started = _start_time(pid)
    if started is None:                   # no /proc: the time this module was loaded
        started = _LOADED
    stamp = _dt.datetime.fromtimestamp(started, _dt.timezone.utc).isoformat(timespec="milliseconds")
    return {"pid": pid, "host": _host(), "started": stamp}


_LOADED = time.time()


def gone(process: dict[str, Any] | None) -> str | None:
    """Why the process ``process`` (a :func:`this_process` record) is gone, or None if it is
    alive or cannot be seen from here (another host, no record)."""
    if not isinstance(process, dict) or process.get("host") != _host():
        return None
    try:
        pid = int(process["pid"])
        recorded = _dt.datetime.fromisoformat(str(process["started"])).timestamp()
    except (KeyError, TypeError, ValueError):
        return None
    where = f"pid {pid} on {process['host']}, started {process['started']}"
    now = _start_time(pid)
    if now is None:
        if Path("/proc/self/stat").exists() or not _alive(pid):
            return f"its process ({where}) is gone"
        return None                        # no /proc and the pid is alive: cannot tell
    if abs(now - recorded) > _SAME_START_S:
        return f"its process ({where}) is gone (pid {pid} is now another process)"
    return None


def abandoned(summary: dict[str, Any]) -> str | None:
    """Why a run whose summary is ``summary`` is abandoned (it says starting or running and its
    process is gone), or None."""
    if summary.get("status") not in LIVE_STATUSES:
        return None
    return gone(summary.get("process"))


def _read(path: Path) -> dict[str, Any] | None:
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def mark_abandoned(run_dir: Path, found_by: str) -> str | None:
    """If the run in ``run_dir`` is abandoned, rewrite its summary.json as ``abandoned`` (the
    reason and ``found_by`` in the message, everything else kept) and return the reason."""
    path = Path(run_dir) / "summary.json"
    s = _read(path)
    reason = abandoned(s) if s is not None else None
    if reason is None:
        return None
    was = s["status"]
    s["status"] = "abandoned"
    s["message"] = (f"abandoned while {was}: {reason} (killed or crashed); found by {found_by} at "
                    f"{_dt.datetime.now(_dt.timezone.utc).isoformat(timespec='seconds')}")
    try:
        write_json(path, s)
    except OSError:                 # cannot rewrite it (read-only, full): say so all the same
        pass
    return reason


def abandoned_runs(scenario_dir: Path) -> list[tuple[Path, str]]:
    """The runs under ``scenario_dir`` (``<out>/<scenario>``) whose summary says starting or
    running and whose process is gone: (run folder, reason)."""
    base = Path(scenario_dir)
    found = []
    for d in sorted(base.iterdir()) if base.is_dir() else []:
        if d.is_dir() and not d.is_symlink():
            s = _read(d / "summary.json")
            reason = abandoned(s) if s is not None else None
            if reason:
                found.append((d, reason))
    return found


def _named_by_a_process(folder: Path) -> bool:
    """Does a live process name ``folder`` in its command line (the rig emulator does: its
    ready and stats files are in it)?"""
    needle = str(folder).encode()
    for entry in Path("/proc").glob("[0-9]*") if Path("/proc").is_dir() else []:
        try:
            if needle in (entry / "cmdline").read_bytes():
                return True
        except OSError:
            continue
    return False


def clean_stale_tempdirs(prefix: str) -> list[Path]:
    """Remove the folders ``<tmp>/<prefix>*`` made by :func:`owned_tempdir` whose owner is gone
    and that no live process names; returns those removed."""
    removed = []
    for folder in Path(tempfile.gettempdir()).glob(f"{prefix}*"):
        owner = _read(folder / OWNER_FILE)
        if owner is None or gone(owner) is None or _named_by_a_process(folder):
            continue
        shutil.rmtree(folder, ignore_errors=True)
        if not folder.exists():
            removed.append(folder)
    return removed


def owned_tempdir(prefix: str) -> tempfile.TemporaryDirectory:
    """A ``tempfile.TemporaryDirectory(prefix=prefix)`` with this process recorded in it as its
    owner, made after removing the stale folders of the same prefix (:func:`clean_stale_tempdirs`)."""
    clean_stale_tempdirs(prefix)
    tmp = tempfile.TemporaryDirectory(prefix=prefix)
    (Path(tmp.name) / OWNER_FILE).write_text(json.dumps(this_process()))
    return tmp
