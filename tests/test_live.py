"""The operator's live view (``simulate --live``): the page on 127.0.0.1 driven over plain HTTP
(the campaign in this process, with Hold, Resume and Abort) and by headless Chromium (a real
``python -m mvp simulate --live`` process, aborted from the page).

Both runs are quick-trial2 without noise, paced at a few times real time with many iterations, so that
the campaign is still going when the test aborts it; the test asserts what the operator relies
on: the page fills and updates, Abort ramps the drive to zero through the controller's enable
input within the ramp time, and the run ends "interrupted" with exit status 130, as Ctrl-C does.
"""
from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from mvp.paths import REPO, SCENARIOS_DIR

QUICK = SCENARIOS_DIR / "studies" / "bases" / "quick-trial2.toml"
CHROMIUM = Path("/usr/bin/chromium")
ENV = dict(os.environ, PYTHONPATH=str(REPO / "python"))
#: simulated seconds per wall second: the campaign (without noise, whose errors would end it early by
#: the controller's step-back guard: 40 levels of 0.7 s) outlasts the test's waits
PACE = "3"


class LiveRun:
    """``python -m mvp simulate quick-trial2 --live`` in a subprocess; :attr:`url` once it serves."""

    def __init__(self, out: Path, pace: str = PACE, scenario: Path | None = None):
        self.out = out
        self.name = "quick-trial2" if scenario is None else scenario.stem
        campaign = (["--max-iterations", "40", "--stop-time", "40", "--no-noise"] if scenario is None else [])
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "mvp", "simulate", str(scenario or QUICK), "--live", "--port", "0", "--realtime",
             pace, *campaign, "--no-plots", "--out", str(out)],
            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            env=ENV)
        self.lines: list[str] = []
        self.url = None

    def serving(self) -> "LiveRun":
        """Wait for the line with the live view's address."""
        for line in self.proc.stdout:
            self.lines.append(line)
            if "live view at " in line:
                self.url = line.split("live view at ")[1].split()[0]
                break
        assert self.url and self.url.startswith("http://127.0.0.1:"), "".join(self.lines)
        self._reader = threading.Thread(target=lambda: self.lines.extend(self.proc.stdout), daemon=True)
        self._reader.start()
        return self

    def get(self, path: str) -> dict:
        with urllib.request.urlopen(self.url + path.lstrip("/"), timeout=5) as r:
            return json.loads(r.read())

    def post(self, path: str) -> tuple[int, dict]:
        req = urllib.request.Request(self.url + path.lstrip("/"), data=b"", method="POST")
        with urllib.request.urlopen(req, timeout=5) as r:
            return r.status, json.loads(r.read())

    def wait_for(self, predicate, what: str, timeout_s: float = 30.0) -> dict:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            s = self.get("/api/status")
            if predicate(s):
                return s
            ended = self.ended(s)
            assert ended is None, f"the run ended before {what}: {ended}"
            time.sleep(0.05)
        raise AssertionError(f"no {what} within {timeout_s} s: {s}")

    def ended(self, status: dict) -> str | None:
        """None while the run goes on, else what it left (its output)."""
        return None if self.proc.poll() is None else "\n" + "".join(self.lines)

    def end(self, timeout_s: float = 60.0) -> int:
        code = self.proc.wait(timeout=timeout_s)
        self._reader.join(timeout=5)
        return code

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()

    def run_dir(self) -> Path:
        return (self.out / self.name / "latest").resolve()


def check_drive_ramped_to_zero(operator: dict, time_s: np.ndarray, leg_force_N: np.ndarray) -> None:
    """The logged drive at zero within the ramp time of the Abort (summary.json's ``operator``)."""
    abort_s = next(r["time_s"] for r in operator["requests"] if r["request"] == "abort")
    t, force = time_s, np.abs(leg_force_N)
    moving = np.flatnonzero(force.max(axis=1) > 0)
    step = t[1] - t[0]
    # the drive is exactly zero once the controller's raised-cosine ramp (rampTime) is over: the
    # enable input is seen at the next tick, the ramp starts the tick after (two steps of latency)
    assert t[moving[-1]] <= abort_s + operator["ramp_s"] + 2 * step + 1e-9
    assert t[moving[-1]] >= abort_s + operator["ramp_s"] - 2 * step        # ramped, not cut off
    assert t[-1] > t[moving[-1]]                                             # the log ends at rest
    assert force[moving[-1] + 1:].max(initial=0.0) == 0.0
    # and it was driving until the Abort: the peak over the last 0.1 s before it is a real drive
    before = (t > abort_s - 0.1) & (t <= abort_s)
    assert force[before].max() > 0.05


def check_aborted(run: LiveRun, code: int) -> dict:
    """Exit 130, status interrupted, and the logged drive at zero within the ramp time of the Abort."""
    assert code == 130, "".join(run.lines)
    summary = json.loads((run.run_dir() / "summary.json").read_text())
    assert summary["status"] == "interrupted", summary["message"]
    assert "aborted by the operator" in summary["message"]
    series = np.load(run.run_dir() / "series.npz")
    check_drive_ramped_to_zero(summary["operator"], series["time_s"], series["leg_force_N"])
    return summary


class InProcessRun:
    """The same campaign in this process (a thread), the live view served as ``--live`` serves it:
    the plain HTTP test needs no second interpreter."""

    def __init__(self):
        from mvp import scenario
        from mvp.cosim import campaign, fmpy_master
        from mvp.live import LiveView
        sc = scenario.load(QUICK).with_overrides(max_iterations=40, stop_time_s=40.0, noise=False)
        p = campaign.plan(sc)
        self.view = LiveView(p, {"run_id": "test", "master": "fmpy"}).start()
        self.url = self.view.url
        self.result = None

        def run():
            self.result = fmpy_master.run_closed_loop(sc, plan=p, on_progress=self.view.progress,
                                                      operator=self.view.operator, realtime=float(PACE))
            self.view.finish(self.result.outcome.status, self.result.outcome.message)
        self.thread = threading.Thread(target=run, daemon=True)
        self.thread.start()

    get, post, wait_for = LiveRun.get, LiveRun.post, LiveRun.wait_for

    def ended(self, status: dict) -> str | None:
        """None while the campaign's thread runs, else the phase it ended in."""
        return None if self.thread.is_alive() else status["phase"]

    def close(self):
        self.view.operator.abort()
        self.thread.join(30)
        self.view.close()


def test_status_hold_resume_and_abort_over_http():
    run = InProcessRun()
    try:
        s = run.wait_for(lambda s: s["acquisitions"] >= 1, "first acquisition")
        assert s["state"] == "running" and s["scenario"] == "quick-trial2"
        assert s["phase"].startswith("drive level")
        assert len(s["table"]) == 3 * 6 and {r["level"] for r in s["table"]} <= {
            "met", "beyond-tolerance", "warning", "abort"}
        assert s["max_errors"]["amplitude_pct"] == pytest.approx(
            max(abs(r["amplitude_error_pct"]) for r in s["table"]), rel=1e-12)
        assert s["limits"]["tolerance_pct"] == 3.0 and s["limits"]["abort_pct"] == 100.0
        code, held = run.post("/api/hold")
        assert code == 202 and held["state"] == "held"
        s = run.wait_for(lambda s: s["controller_state"] == 8, "the disabled state after Hold")
        assert s["phase_kind"] == "ramp-down"
        acquisitions_held = s["acquisitions"]
        run.post("/api/resume")
        s = run.wait_for(lambda s: s["acquisitions"] > acquisitions_held, "an acquisition after Resume")
        assert s["operator"] == {"abort": False, "hold": False}
        code, aborting = run.post("/api/abort")
        assert code == 202 and aborting["state"] == "aborting"
        run.thread.join(30)
        s = run.get("/api/status")
        assert s["state"] == "finished" and s["outcome"]["status"] == "interrupted"
        with pytest.raises(urllib.error.HTTPError) as refused:       # nothing left to abort
            run.post("/api/abort")
        assert refused.value.code == 409
        r = run.result
        assert r.outcome.status == "interrupted" and "aborted by the operator" in r.outcome.message
        assert [q["request"] for q in r.run["operator"]["requests"]] == ["hold", "resume", "abort"]
        check_drive_ramped_to_zero(r.run["operator"], r.series.time_s, r.series.leg_force_N)
    finally:
        run.close()


def test_browser_sees_the_run_and_aborts_it(tmp_path):
    if not CHROMIUM.exists():
        pytest.fail(f"{CHROMIUM} is missing: the live view's test needs Debian's chromium "
                    f"(apt-get install -y chromium; .ci/run installs it)")
    from playwright.sync_api import expect, sync_playwright
    run = LiveRun(tmp_path)                # starts while the browser does
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=["--headless", "--no-sandbox"])
        try:
            run.serving()
            page = browser.new_page()
            page.goto(run.url)
            expect(page.locator("#scenario")).to_contain_text("quick-trial2", timeout=20_000)
            # updates arrive: the acquisitions count grows and the line x DOF table fills
            acquisitions = page.locator("#acquisitions")
            expect(acquisitions).not_to_have_text("0", timeout=20_000)
            first = int(acquisitions.inner_text())
            page.wait_for_function(f"Number(document.getElementById('acquisitions').textContent) > {first}",
                                   timeout=20_000)
            expect(page.locator("#table td[data-level]")).to_have_count(18)
            expect(page.locator("#history circle").first).to_be_visible()
            page.click("#abort")
            # the page shows the end: "aborting" while the drive ramps down (too short to be sure to
            # see), then the outcome, sent before the server stops
            expect(page.locator("#state")).to_have_text("finished: interrupted", timeout=30_000)
            expect(page.locator("#outcometext")).to_contain_text("aborted by the operator")
            code = run.end()
        finally:
            run.kill()
            browser.close()
    check_aborted(run, code)


def test_a_refused_port_is_one_line(tmp_path, capsys):
    from mvp.cli import main
    assert main(["simulate", str(QUICK), "--live", "--port", "70000", "--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        "mvp: --port must be an integer from 0 to 65535, not 70000"]
    assert main(["simulate", str(QUICK), "--live", "--master", "libcosim", "--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err.strip().splitlines() == ["mvp: --live needs the fmpy master, not --master libcosim"]
    with socket.socket() as taken:                 # a port another program serves: refused, nothing written
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        assert main(["simulate", str(QUICK), "--live", "--port", str(port), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"mvp: --port {port}: cannot serve the live view on 127.0.0.1:{port} (Address already in use)"]
    assert not (tmp_path / "quick-trial2").exists() or not any((tmp_path / "quick-trial2").iterdir())


def test_a_sweep_is_followed_in_the_browser_and_aborted_from_it(tmp_path):
    # the swept sine (the SweepController): the page shows the drive's frequency, the blocks the
    # controller judged against their bands as the sweep goes, and Abort ramps the drive down
    # through the SweepController's enable input as for a fixed-line campaign
    from playwright.sync_api import expect, sync_playwright
    from test_swept import _short_sweep
    run = LiveRun(tmp_path / "results", pace="1", scenario=_short_sweep(tmp_path))
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=["--headless", "--no-sandbox"])
        try:
            run.serving()
            s = run.wait_for(lambda s: s["sweep_progress"]["blocks"] >= 3, "three blocks seen")
            assert s["sweep"]["start_Hz"] == 14.0 and s["sweep"]["abort_amplitude_pct"] == [20.0] * 6
            assert s["controller_state_name"] == "sweeping (3)" and s["table"] == [] and s["last"] is None
            f = [q["frequency_Hz"] for q in s["sweep_progress"]["points"]]
            assert f == sorted(f) and 14.0 <= f[0] and f[-1] <= s["sweep_progress"]["frequency_Hz"] < 24.0
            assert 0 < s["max_errors"]["amplitude_pct"] < 20.0        # within the abort band: still sweeping
            page = browser.new_page()
            page.goto(run.url)
            expect(page.locator("#acquisitionslabel")).to_have_text("blocks seen", timeout=20_000)
            expect(page.locator("#sweepamp polyline")).to_have_count(6)
            expect(page.locator("#table")).to_be_hidden()            # the fixed lines' panels are not shown
            page.click("#abort")
            expect(page.locator("#state")).to_have_text("finished: interrupted", timeout=30_000)
            code = run.end()
        finally:
            run.kill()
            browser.close()
    assert code == 130, "".join(run.lines)
    summary = json.loads((run.run_dir() / "summary.json").read_text())
    assert summary["status"] == "interrupted" and "aborted by the operator" in summary["message"]
    assert [q["request"] for q in summary["operator"]["requests"]] == ["abort"]
    assert summary["sweep"]["reached_Hz"] < 24.0
