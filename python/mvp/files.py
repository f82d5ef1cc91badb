"""Files written atomically: JSON, text, the series (.npz and .mat), the ``latest`` link, and the
checks that a results folder can take a run.

Every file is written to a temporary name in the same folder and renamed (:func:`atomic_write`),
so a reader never sees half a file, and the temporary is removed if writing fails or is
interrupted. JSON is standard JSON: NaN and infinities are written as null. The run's own
files (summary, tables, figures, report) are :class:`mvp.writer.RunWriter`'s.
"""
from __future__ import annotations

import datetime as _dt
import errno
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from scipy.io import savemat

from mvp.records import Series

__all__ = ["atomic_write", "write_json", "write_text", "write_npz", "write_series", "write_mat", "read_series", "new_run_id",
           "link_latest", "check_results_folder", "fallback_folder", "no_room", "RESULTS_ROOM_BYTES"]


_UMASK = os.umask(0o022)
os.umask(_UMASK)


def atomic_write(path: Path, write) -> None:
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
    atomic_write(Path(path), lambda tmp: tmp.write_text(text, encoding="utf-8"))


def write_text(path: Path, text: str) -> None:
    atomic_write(Path(path), lambda tmp: tmp.write_text(text, encoding="utf-8"))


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


def write_npz(path: Path, arrays: dict) -> None:
    """``arrays`` as a compressed .npz, atomically."""
    def write(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)
    atomic_write(Path(path), write)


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
    atomic_write(Path(path), write)


def write_mat(path: Path, content: dict) -> None:
    """``content`` as a MATLAB/Octave .mat file (scipy.io.savemat, version 5), atomically."""
    def write(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            savemat(fh, content, do_compression=True, oned_as="column")
    atomic_write(Path(path), write)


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


#: free space a run needs in its folder before it starts: the summary twice over (it is
#: rewritten atomically, the old copy stays until the new one is complete) with room to spare.
#: The series and the figures come at the end; what does not fit then is written elsewhere
#: (:func:`fallback_folder`) and the summary says so.
RESULTS_ROOM_BYTES = 64 * 1024

#: errors of a write that found no room: no space, over a file-size limit, over a quota
_NO_ROOM = (errno.ENOSPC, errno.EFBIG, errno.EDQUOT)


def no_room(exc: OSError) -> bool:
    return exc.errno in _NO_ROOM


def check_results_folder(folder: Path, option: str = "--out", latest: bool = True,
                         room: int = RESULTS_ROOM_BYTES) -> None:
    """Make ``folder`` (a scenario's results folder, ``<out>/<scenario>``) if it does not exist and
    check that ``room`` bytes can be written in it and (``latest``) that its ``latest`` link can be
    replaced: ValueError naming the path and what was expected, before anything runs
    (``option`` names where the path came from)."""
    folder = Path(folder)
    for p in (folder, *folder.parents):        # the first that exists must be a folder
        if p.exists():
            if not p.is_dir():
                raise ValueError(f"{option}: {p} is a file; expected a directory there (or nothing)")
            break
    probe = None
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".write-test.", suffix=".tmp", dir=folder)
        try:
            left = room                     # real bytes: a full disk refuses them (or takes fewer)
            while left > 0:
                written = os.write(fd, b"\0" * min(left, 1 << 16))
                if written <= 0:
                    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
                left -= written
        finally:
            os.close(fd)
    except OSError as exc:
        if no_room(exc):
            raise ValueError(f"{option}: no room in {folder} ({exc.strerror or exc}); expected at least "
                             f"{room // 1024} KB free for the run's summary") from None
        raise ValueError(f"{option}: cannot write in {folder} ({exc.strerror or exc}); expected a writable "
                         f"directory") from None
    finally:
        if probe is not None:
            Path(probe).unlink(missing_ok=True)
    link = folder / "latest"
    if latest and link.is_dir() and not link.is_symlink():
        raise ValueError(f"{option}: {link} is a directory; expected the link to the newest run there (or "
                         f"nothing): move it away")


def fallback_folder(*parts: str) -> Path:
    """Where results that could not be written in their own folder go instead:
    ``<system temp>/mvp-unwritten/<parts...>`` (``TMPDIR`` chooses the system temp)."""
    return Path(tempfile.gettempdir(), "mvp-unwritten", *parts)


def new_run_id(plant_label: str, seed: int) -> str:
    """``20250101T120000Z-simplified-s1`` (UTC)."""
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    return f"{stamp}-{plant_label}-s{seed}"
