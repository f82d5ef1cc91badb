"""A signal is never lost while the hardware adapter waits on the rig (issue 21, item 2).

The real CLI with ``--plant rig``, real rig emulator processes and real signals, four runs at
once (each waits on its own signals and processes; together they cost what the slowest does):

- the rig stalled (SIGSTOP) mid-step, then SIGINT to the master, then the rig runs again: the
  adapter's wait ends at once (fmi2Discard), the run ends ``interrupted`` with 130, the adapter
  says BYE and the rig ramps its drive to zero and ends the session (FAREWELL);
- the same with SIGHUP and a rig that stays stalled: 129, and the goodbye gives up after
  replyTimeout + the rig's ramp-down time (the master then stops the emulator);
- SIGTERM to a run whose rig answers: 143, the same clean end;
- SIGTERM while the adapter is still connecting (the rig's answers delayed for ever): 143.

Every one: no traceback, no "Exception ignored" (a KeyboardInterrupt lost in an FMU's log
callback), the summary ``interrupted`` naming the signal, no emulator left, no temporary file.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from test_campaign_failures import ENV, _alive, _children, no_temporaries, quick_toml, runs, summary

pytestmark = pytest.mark.serial          # signals after delays: run alone (Makefile)

SIGTERM_BIT = 1 << (signal.SIGTERM - 1)

# The signal while the adapter connects: sent by the master itself, half a second into the plant's
# initialisation (fmi2ExitInitializationMode waits for the rig's answer to HELLO, for at most
# connectTimeout = 5 s).
CONNECTING = """
import os, signal, sys, threading
from mvp.cosim import instance
original = instance.Instance.initialize
def initialize(self, *args, **kwargs):
    if self.name == "plant":
        threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGTERM)).start()
    return original(self, *args, **kwargs)
instance.Instance.initialize = initialize
from mvp.cli import main
sys.exit(main(sys.argv[1:]))
"""


def _pending(pid: int) -> int:
    """The signals pending for process ``pid`` (its own and its thread group's), as a bit mask."""
    fields = dict(line.split(":", 1) for line in Path(f"/proc/{pid}/status").read_text().splitlines() if ":" in line)
    return int(fields["SigPnd"], 16) | int(fields["ShdPnd"], 16)


def _stopped_by_master(pid: int) -> bool:
    """The master has told the emulator to stop: a SIGTERM pending, or the emulator already gone."""
    try:
        return not _alive(pid) or bool(_pending(pid) & SIGTERM_BIT)
    except FileNotFoundError:                 # it exited between the two looks
        return True


def _run(folder: Path, case: str) -> dict:
    """One case in its own folder: what the master returned and wrote, and its emulators."""
    folder.mkdir()
    out = folder / "res"
    if case == "connecting":
        path = quick_toml(folder, edit=lambda d: d.update(rig={"latency": 1e9}))
        cmd = [sys.executable, "-c", CONNECTING]
    else:
        path = quick_toml(folder, iterations=20, edit=lambda d: d["simulation"].update(stop_time_s=100.0))
        cmd = [sys.executable, "-m", "mvp"]
    p = subprocess.Popen([*cmd, "simulate", str(path), "--out", str(out), "--plant", "rig", "--no-plots"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    emulators: list[int] = []
    try:
        if case == "connecting":
            stdout, stderr = p.communicate(timeout=120)
        else:
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline and p.poll() is None:     # until it steps, with its emulator
                emulators = _children(p.pid)
                if emulators and (out / "quick" / "latest").exists():
                    break
                time.sleep(0.05)
            assert emulators, f"{case}: the campaign never started stepping"
            time.sleep(0.5)
            rig = emulators[0]
            if case == "running":
                p.send_signal(signal.SIGTERM)
            else:
                os.kill(rig, signal.SIGSTOP)            # the rig stops answering mid-step
                time.sleep(0.3)
                p.send_signal(signal.SIGINT if case == "stalled, then answers" else signal.SIGHUP)
                if case == "stalled, then answers":
                    time.sleep(0.5)                    # the adapter's BYE waits for it
                else:
                    # the adapter gives its goodbye up, then the master stops the emulator: a SIGTERM
                    # and a SIGCONT (RigProcess.stop), so it runs again only to exit, too late to answer
                    deadline = time.monotonic() + 60
                    while not _stopped_by_master(rig) and time.monotonic() < deadline and p.poll() is None:
                        time.sleep(0.02)
                    assert _stopped_by_master(rig), f"{case}: the master never stopped the emulator"
                if _alive(rig):
                    os.kill(rig, signal.SIGCONT)
            stdout, stderr = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
        for e in emulators:
            if _alive(e):
                os.kill(e, signal.SIGCONT)
    deadline = time.monotonic() + 10
    while any(_alive(e) for e in emulators) and time.monotonic() < deadline:
        time.sleep(0.1)
    return {"rc": p.returncode, "stderr": stderr, "out": out, "summary": summary(runs(out)[0]),
            "emulators_left": [e for e in emulators if _alive(e)]}


CASES = {"stalled, then answers": signal.SIGINT, "stalled, silent": signal.SIGHUP,
         "running": signal.SIGTERM, "connecting": signal.SIGTERM}


def test_a_signal_ends_the_rig_run_while_the_adapter_waits(tmp_path, simplified_fmu, controller_fmu, adapter_fmu):
    with ThreadPoolExecutor(len(CASES)) as pool:
        futures = {case: pool.submit(_run, tmp_path / f"case{i}", case) for i, case in enumerate(CASES)}
        results = {case: f.result() for case, f in futures.items()}
    for case, signum in CASES.items():
        r, s = results[case], results[case]["summary"]
        assert r["rc"] == 128 + signum, (case, r["rc"], r["stderr"])
        assert "Traceback" not in r["stderr"] and "Exception ignored" not in r["stderr"], (case, r["stderr"])
        assert s["status"] == "interrupted" and signal.Signals(signum).name in s["message"], (case, s["message"])
        assert not r["emulators_left"], f"{case}: the rig emulator outlived the master"
        no_temporaries(r["out"])
        if case == "connecting":
            assert s["steps"] == 0, case
            continue
        assert s["steps"] > 0, case
        if case == "stalled, silent":
            assert s["rig_goodbye"].startswith("not confirmed"), (case, s.get("rig_goodbye"))
        else:                       # its FAREWELL came after our BYE: the drive is at zero, the session ended
            assert s["rig_goodbye"].startswith("confirmed"), (case, s.get("rig_goodbye"))
            assert s["rig"]["rig"]["sessions_ended_bye"] == 1, (case, s["rig"])
            assert "emulator done" in r["stderr"], case
