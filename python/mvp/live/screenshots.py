"""``python -m mvp screenshots`` (``make screenshots``): the live view during a run and the run's
report.html, photographed by headless Chromium, as the PNGs the README shows.

It runs ``simulate <scenario> --live --realtime 1`` in a subprocess (quick-trial2 with six
iterations by default: about ten seconds), photographs the live page once ``--at`` acquisitions
have arrived, lets the run finish, then photographs the top of its report.html; then the live page
of the swept sine (``sweep-2oct`` at 8x real time, once 250 blocks are seen, about 25 s with its
pretest FRF). Needs Debian's chromium (``apt-get install -y chromium``) and the pinned Playwright,
which drives it.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from mvp.paths import REPO, SCENARIOS_DIR

__all__ = ["command", "OUT_DIR"]

OUT_DIR = Path(__file__).with_name("screenshots")
CHROMIUM = Path("/usr/bin/chromium")


def _serve(scenario: str, out: Path, *options: str, realtime: str = "1") -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen([sys.executable, "-m", "mvp", "simulate", scenario, "--live", "--realtime", realtime,
                             *options, "--out", str(out)],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=dict(os.environ, PYTHONPATH=str(REPO / "python")))
    for line in proc.stdout:
        if "live view at " in line:
            return proc, line.split("live view at ")[1].split()[0]
    raise RuntimeError(f"simulate {scenario} --live ended without serving (exit {proc.wait()})")


def command(scenario=str(SCENARIOS_DIR / "studies" / "bases" / "quick-trial2.toml"), iterations=6, at=5, out=OUT_DIR, chromium=CHROMIUM) -> int:
    """``python -m mvp screenshots``'s work (:mod:`mvp.cli.tools` parses its options); returns the exit code."""
    if not chromium.exists():
        print(f"mvp: {chromium} is missing: install Debian's chromium (apt-get install -y chromium)",
              file=sys.stderr)
        return 2
    from playwright.sync_api import sync_playwright
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(chromium), args=["--headless", "--no-sandbox"])
        proc, url = _serve(scenario, Path(tmp), "--max-iterations", str(iterations))
        try:
            page = browser.new_page(viewport={"width": 1360, "height": 1080})
            page.goto(url)
            page.wait_for_function(f"Number(document.getElementById('acquisitions').textContent) >= {at}",
                                   timeout=120_000)
            time.sleep(0.3)                       # the event's plots drawn
            page.screenshot(path=str(out / "live-view.png"))
            proc.stdout.read()
            if proc.wait(timeout=300) not in (0, 1):
                raise RuntimeError(f"simulate ended with exit {proc.returncode}")
        finally:
            if proc.poll() is None:
                proc.kill()
        name = Path(scenario).stem
        report = (Path(tmp) / name / "latest" / "report.html").resolve()
        page = browser.new_page(viewport={"width": 1100, "height": 1500})
        page.goto(report.as_uri())
        page.screenshot(path=str(out / "report.png"))
        proc, url = _serve(str(SCENARIOS_DIR / "sweep-2oct.toml"), Path(tmp), "--no-plots", realtime="8")
        try:
            page = browser.new_page(viewport={"width": 1360, "height": 620})
            page.goto(url)
            page.wait_for_function("Number(document.getElementById('acquisitions').textContent) >= 250",
                                   timeout=120_000)
            time.sleep(0.3)
            page.screenshot(path=str(out / "live-sweep.png"))
        finally:
            proc.kill()
            proc.wait()
        browser.close()
    for png in ("live-view.png", "report.png", "live-sweep.png"):
        print(f"screenshots: {out / png}")
    return 0
