"""Fail clean, the rest of issue 21: a full disk, late output failures, abandoned runs, two
``--resume`` at once, a SIGTERM while the study's Dask cluster starts, the multiprocessing
resource tracker killed mid-study.

The real CLI in a child process each time, on a real small filesystem: a tmpfs of a few KB
mounted for the test where it may mount one (root, and ``mount`` allowed), else a file-size
limit (RLIMIT_FSIZE, SIGXFSZ ignored) set in the child once the FMUs are loaded (they are
extracted to files far larger than the limit). The fallback folder for what does not fit is
under TMPDIR, which each test points at its own folder.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from test_campaign_failures import ENV, quick_toml, runs, summary
from test_fail_clean import clean_error

_MOUNT_OK: bool | None = None


def _can_mount(tmp_path: Path) -> bool:
    """Probe once whether a tmpfs can be mounted here."""
    global _MOUNT_OK
    if _MOUNT_OK is None:
        probe = tmp_path / "mount-probe"
        probe.mkdir()
        r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=16k", "tmpfs", str(probe)], capture_output=True)
        _MOUNT_OK = r.returncode == 0
        if _MOUNT_OK:
            subprocess.run(["umount", str(probe)], check=True)
    return _MOUNT_OK


#: in the child without a tmpfs: a file-size limit from the moment the limit applies (after the FMUs are loaded)
_LIMITED = """
import resource, signal, sys
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
limit = int(sys.argv[1])
import mvp.files, mvp.writer
def limited_from_now_on(original):
    def limited(*args, **kwargs):
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, resource.RLIM_INFINITY))
        return original(*args, **kwargs)
    return limited
owner, _, attr = "{hook}".rpartition(".")
for module in (mvp.files, mvp.writer):      # a function both name (write_json) is limited in both
    target = getattr(module, owner, None) if owner else module
    if target is not None and hasattr(target, attr):
        setattr(target, attr, limited_from_now_on(getattr(target, attr)))
from mvp.cli import main
sys.exit(main(sys.argv[2:]))
"""


class SmallDisk:
    """A folder with ``size`` bytes of room: a tmpfs, or (fallback) a file-size limit in the child."""

    def __init__(self, tmp_path: Path, size: int, file_limit: int | None = None):
        self.path = tmp_path / "small"
        self.path.mkdir()
        self.tmpfs = _can_mount(tmp_path)
        self.size = size if self.tmpfs else (file_limit or size)     # a per-file limit: the largest file
        if self.tmpfs:
            subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(self.path)], check=True)

    def grow(self, size: int) -> None:
        """Free space: a bigger tmpfs (the files stay), or no limit from now on."""
        if self.tmpfs:
            subprocess.run(["mount", "-o", f"remount,size={size}", str(self.path)], check=True)
        self.size = None

    def run(self, *args, tmpdir: Path, hook: str = "RunWriter.started", **kw) -> subprocess.CompletedProcess:
        env = {**ENV, "TMPDIR": str(tmpdir)}
        if self.tmpfs or self.size is None:
            cmd = [sys.executable, "-m", "mvp", *map(str, args)]
        else:
            code = _LIMITED.format(hook=hook)
            cmd = [sys.executable, "-c", code, str(self.size), *map(str, args)]
        return subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300, **kw)

    def close(self) -> None:
        if self.tmpfs:
            subprocess.run(["umount", "-l", str(self.path)], check=False)


@pytest.fixture
def small_disk(tmp_path):
    disks = []

    def make(size: int, file_limit: int | None = None) -> SmallDisk:
        disks.append(SmallDisk(tmp_path, size, file_limit))
        return disks[-1]
    yield make
    for d in disks:
        d.close()


@pytest.fixture
def tmpdir_of_test(tmp_path) -> Path:
    d = tmp_path / "systemp"
    d.mkdir()
    return d


# ---------------------------------------------------------------------------
# 1: a full disk at the start, at the end, and under a study


def test_a_full_disk_at_the_start_is_refused_like_an_unwritable_output(tmp_path, small_disk, tmpdir_of_test,
                                                                       simplified_fmu, controller_fmu):
    disk = small_disk(24 * 1024)
    r = disk.run("simulate", quick_toml(tmp_path), "--out", disk.path, "--no-plots", tmpdir=tmpdir_of_test,
                 hook="check_results_folder")
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    message = clean_error(r)
    assert f"--out {disk.path}" in message and "no room" in message and "64 KB" in message, message
    assert "writing" not in r.stdout                         # refused before the run was announced
    assert not list(disk.path.rglob("summary.json"))         # no summary, so none left "running"
    assert not (disk.path / "quick" / "latest").exists()


def test_a_full_disk_at_the_end_says_what_went_where(tmp_path, small_disk, tmpdir_of_test, simplified_fmu,
                                                    controller_fmu):
    disk = small_disk(200 * 1024)
    r = disk.run("simulate", quick_toml(tmp_path), "--out", disk.path, tmpdir=tmpdir_of_test)
    assert r.returncode == 1, (r.returncode, r.stderr[-2000:])
    message = clean_error(r)
    (run,) = runs(disk.path)
    s = summary(run)
    assert s["status"] not in ("starting", "running") and s["iterations_done"] == 2   # the campaign's own ending
    assert f"{s['status']} (" in r.stdout
    assert "series.npz" in s["files_not_written"] and "series.npz" in message, message
    assert os.readlink(disk.path / "quick" / "latest") == run.name
    elsewhere = Path(s["files_written_to"])
    assert str(elsewhere) in message and elsewhere.is_relative_to(tmpdir_of_test)
    if disk.tmpfs:                                           # the series is not lost: it is there, whole
        with np.load(elsewhere / "series.npz") as z:            # every step of the run, at full rate
            assert abs(z["time_s"][-1] - s["simulated_time_s"]) <= 2 * s["simulation"]["step_s"]
        assert s["files_lost"] == []
    else:                                                    # a per-file limit holds there too
        assert "series.npz" in s["files_lost"] or (elsewhere / "series.npz").exists()
    assert not list(disk.path.rglob("*.tmp")) and not list(disk.path.rglob(".*.tmp*"))


def test_frf_failing_late_writes_the_measurement_elsewhere(tmp_path, small_disk, tmpdir_of_test, simplified_fmu,
                                                          controller_fmu):
    disk = small_disk(80 * 1024)                             # room for the check, not for frf.npz (108 KB)
    if not disk.tmpfs:
        pytest.skip("a file-size limit holds in the fallback folder too: the late fallback needs a tmpfs")
    r = disk.run("frf", quick_toml(tmp_path), "--out", disk.path, "--no-noise", "--no-plots", "--patterns", "6",
                 "--periods", "2", "--settle", "0.2", tmpdir=tmpdir_of_test)
    assert r.returncode == 1, (r.returncode, r.stderr[-2000:])
    message = clean_error(r)
    assert "could not write the FRF" in message and "written to" in message, message
    elsewhere = Path(message.rsplit("written to ", 1)[1].split(" instead")[0])
    assert elsewhere.is_relative_to(tmpdir_of_test)
    with np.load(elsewhere / "frf.npz") as z:                # the finished measurement, whole
        assert z["accel_per_force"].shape[1:] == (6, 6) and np.isfinite(z["accel_per_force"]).all()
    assert json.loads((elsewhere / "summary.json").read_text())["scenario"] == "quick"
    assert not list(disk.path.rglob("frf.npz")) and not list(disk.path.rglob("*.tmp"))   # no half file left


def test_a_study_on_a_full_disk_resumes_once_space_is_freed(tmp_path, small_disk, tmpdir_of_test, simplified_fmu,
                                                           controller_fmu):
    disk = small_disk(80 * 1024, file_limit=20 * 1024)      # the rows fit, the figures (30-60 KB) do not
    args = ["study", "quick-payload", "--samples", "2", "--workers", "1", "--out", disk.path, "--quiet"]
    r = disk.run(*args, tmpdir=tmpdir_of_test, hook="write_json")
    assert r.returncode == 1, (r.returncode, r.stderr[-3000:])
    message = clean_error(r, "mvp study: ")
    assert "cannot write the results" in message and "--resume" in message, message
    (run,) = [d for d in (disk.path / "studies" / "quick-payload").iterdir() if not d.is_symlink()]
    if (run / "summary.json").exists():
        assert json.loads((run / "summary.json").read_text())["status"] == "failed"
    disk.grow(16 * 1024 * 1024)
    r = disk.run("study", "quick-payload", "--resume", "--out", disk.path, "--quiet", tmpdir=tmpdir_of_test)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "Traceback" not in r.stderr
    s = json.loads((run / "summary.json").read_text())
    assert s["status"] == "complete" and s["completed"] == 2
    assert all((run / f).exists() for f in s["files"]["figures"])


# ---------------------------------------------------------------------------
# 3: abandoned runs (SIGKILL): the summary says running, the process is gone


def _wait_for(predicate, timeout: float = 120.0, what: str = "") -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


def _status(path: Path) -> str | None:
    try:
        return json.loads(path.read_text()).get("status")
    except (OSError, ValueError):
        return None


def _kill_group(p: subprocess.Popen) -> None:
    os.killpg(p.pid, signal.SIGKILL)                          # as a lost machine: every process at once
    p.wait(timeout=30)


def test_a_killed_run_is_abandoned_and_its_rig_folder_cleaned(tmp_path, tmpdir_of_test, simplified_fmu,
                                                              controller_fmu, adapter_fmu):
    path = quick_toml(tmp_path, iterations=20, edit=lambda d: d["simulation"].update(stop_time_s=100.0))
    out = tmp_path / "results"
    env = {**ENV, "TMPDIR": str(tmpdir_of_test)}
    p = subprocess.Popen([sys.executable, "-m", "mvp", "simulate", str(path), "--out", str(out), "--plant", "rig",
                          "--no-plots"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
                         start_new_session=True)
    try:
        _wait_for(lambda: runs(out) and _status(runs(out)[0] / "summary.json") == "running", what="running")
        _wait_for(lambda: list(tmpdir_of_test.glob("mvp-rig-*")), what="the rig's folder")
    finally:
        _kill_group(p)
    (dead,) = runs(out)
    s = summary(dead)
    assert s["status"] == "running" and s["process"]["pid"] == p.pid
    assert list(tmpdir_of_test.glob("mvp-rig-*"))             # left behind by the kill

    r = subprocess.run([sys.executable, "-m", "mvp", "list", "--runs", "--out", str(out)], capture_output=True,
                       text=True, env=env, timeout=60)
    assert r.returncode == 0, r.stderr
    (line,) = [ln for ln in r.stdout.splitlines() if dead.name in ln]
    assert "abandoned" in line and f"pid {p.pid}" in line, line

    quick = quick_toml(tmp_path)                              # the next run of the same scenario, on the rig
    r = subprocess.run([sys.executable, "-m", "mvp", "simulate", str(quick), "--out", str(out), "--plant", "rig",
                        "--no-plots"], capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode in (0, 1), r.stderr[-3000:]
    assert "Traceback" not in r.stderr
    note = [ln for ln in r.stderr.splitlines() if ln.startswith("mvp: note:") and dead.name in ln]
    assert note and "abandoned" in note[0] and f"pid {p.pid}" in note[0], r.stderr
    s = summary(dead)
    assert s["status"] == "abandoned" and "killed or crashed" in s["message"]
    assert s["iterations"] or s["iterations_done"] == 0       # what it had finished is kept
    assert not list(tmpdir_of_test.glob("mvp-rig-*")), list(tmpdir_of_test.iterdir())


# ---------------------------------------------------------------------------
# 3, 4, 5: a study killed, resumed ("abandoned"); a second --resume at once refused by the
# lock; the resource tracker of the resumed run killed mid-study


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        out += [int(x) for x in (task / "children").read_text().split()]
    return out


@pytest.mark.serial                 # the second --resume must come while the first still runs
def test_a_killed_study_resumes_once_and_survives_its_resource_tracker(tmp_path, tmpdir_of_test, simplified_fmu,
                                                                       controller_fmu):
    out = tmp_path / "results"
    env = {**ENV, "TMPDIR": str(tmpdir_of_test)}
    study = ["study", "quick-payload", "--samples", "3", "--workers", "1", "--out", str(out), "--quiet"]
    a = subprocess.Popen([sys.executable, "-m", "mvp", *study], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         env=env, start_new_session=True)
    base = out / "studies" / "quick-payload"
    try:
        _wait_for(lambda: base.is_dir() and any(_status(d / "summary.json") == "running" for d in base.iterdir()),
                  what="the study running")
    finally:
        _kill_group(a)
    (run,) = [d for d in base.iterdir() if not d.is_symlink()]
    assert json.loads((run / "summary.json").read_text())["process"]["pid"] == a.pid

    resume = ["study", "quick-payload", "--resume", run.name, "--out", str(out), "--quiet", "--workers", "1"]
    b = subprocess.Popen([sys.executable, "-m", "mvp", *resume], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, env=env, start_new_session=True)
    try:
        _wait_for(lambda: json.loads((run / "summary.json").read_text() or "{}").get("process", {}).get("pid")
                  == b.pid, what="the resumed run")
        c = subprocess.run([sys.executable, "-m", "mvp", *resume], capture_output=True, text=True, env=env,
                           timeout=120)
        assert c.returncode == 2, (c.returncode, c.stderr[-2000:])
        message = clean_error(c, "mvp study: ")
        assert "being run by another process" in message and f"pid {b.pid}" in message, message
        _wait_for(lambda: (run / "samples.jsonl").read_text().count("\n") >= 1, what="a row")
        trackers = [k for k in _children(b.pid) if b"resource_tracker" in Path(f"/proc/{k}/cmdline").read_bytes()]
        assert trackers, "no resource tracker to kill"
        os.kill(trackers[0], signal.SIGKILL)
        stdout, stderr = b.communicate(timeout=300)
    finally:
        if b.poll() is None:
            _kill_group(b)
    assert b.returncode == 0, stderr[-3000:]
    assert "Traceback" not in stderr and "KeyError" not in stderr, stderr[-3000:]
    note = [ln for ln in stderr.splitlines() if ln.startswith("mvp study: note:")]
    assert note and "abandoned while running" in note[0] and f"pid {a.pid}" in note[0], stderr
    s = json.loads((run / "summary.json").read_text())
    assert s["status"] == "complete" and s["completed"] == 3
    rows = [json.loads(ln) for ln in (run / "samples.jsonl").read_text().splitlines() if ln.startswith("{")]
    assert sorted({row["sample"] for row in rows}) == [0, 1, 2]


# ---------------------------------------------------------------------------
# 5: SIGTERM while the study's Dask cluster starts


def test_sigterm_while_the_cluster_starts_is_one_line(tmp_path, tmpdir_of_test, simplified_fmu, controller_fmu):
    out = tmp_path / "results"
    p = subprocess.Popen([sys.executable, "-m", "mvp", "study", "quick-payload", "--samples", "2", "--workers", "2",
                          "--out", str(out), "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env={**ENV, "TMPDIR": str(tmpdir_of_test)}, start_new_session=True)
    base = out / "studies" / "quick-payload"
    try:
        _wait_for(lambda: base.is_dir() and any(_status(d / "summary.json") == "running" for d in base.iterdir()),
                  what="the study running")
        time.sleep(0.5)                                      # the cluster takes about 1.5 s to start
        p.send_signal(signal.SIGTERM)
        stdout, stderr = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            _kill_group(p)
    assert p.returncode == 143, (p.returncode, stderr[-3000:])
    assert "Traceback" not in stderr and "Nanny failed" not in stderr, stderr[-3000:]
    assert clean_error((p.returncode, stderr), "mvp study: ").startswith("mvp study: interrupted by SIGTERM")
    (run,) = [d for d in base.iterdir() if not d.is_symlink()]
    assert json.loads((run / "summary.json").read_text())["status"] == "interrupted"
    left = [int(d.name) for d in Path("/proc").iterdir() if d.name.isdigit() and _in_session(int(d.name), p.pid)]
    assert left == [], left                                   # no worker, nanny or tracker left running


def _in_session(pid: int, sid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    fields = stat[stat.rfind(")") + 2:].split()
    return int(fields[3]) == sid and fields[0] not in ("Z", "X")
