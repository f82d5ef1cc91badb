"""``python -m mvp screenshots`` (``make screenshots``): the live view during a run and the run's
report.html, photographed by headless Chromium, as the PNGs the README shows.

It runs ``simulate <scenario> --live --realtime 1`` in a subprocess (quick-trial2 with six
iterations by default: about ten seconds), photographs the live page once ``--at`` acquisitions
have arrived, lets the run finish, then photographs the top of its report.html. Needs Debian's
chromium (``apt-get install -y chromium``) and the pinned Playwright, which drives it.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from mvp.paths import REPO, SCENARIOS_DIR

__all__ = ["main", "OUT_DIR"]

OUT_DIR = Path(__file__).with_name("screenshots")
CHROMIUM = Path("/usr/bin/chromium")


def _serve(scenario: str, iterations: int, out: Path) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen([sys.executable, "-m", "mvp", "simulate", scenario, "--live", "--realtime", "1",
                             "--max-iterations", str(iterations), "--out", str(out)],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=dict(os.environ, PYTHONPATH=str(REPO / "python")))
    for line in proc.stdout:
        if "live view at " in line:
            return proc, line.split("live view at ")[1].split()[0]
    raise RuntimeError(f"simulate {scenario} --live ended without serving (exit {proc.wait()})")


def main(argv: list[str] | None = None) -> int:
    a = argparse.ArgumentParser(prog="python -m mvp screenshots", description=__doc__.split("\n\n")[0])
    a.add_argument("--scenario", default=str(SCENARIOS_DIR / "studies" / "bases" / "quick-trial2.toml"))
    a.add_argument("--iterations", type=int, default=6, help="iterations after F0 (default 6)")
    a.add_argument("--at", type=int, default=5, help="photograph the live page at this many acquisitions (default 5)")
    a.add_argument("--out", type=Path, default=OUT_DIR, help=f"where the PNGs go (default {OUT_DIR})")
    a.add_argument("--chromium", type=Path, default=CHROMIUM, help=f"the browser (default {CHROMIUM})")
    args = a.parse_args(argv)
    if not args.chromium.exists():
        print(f"mvp: {args.chromium} is missing: install Debian's chromium (apt-get install -y chromium)",
              file=sys.stderr)
        return 2
    from playwright.sync_api import sync_playwright
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(args.chromium), args=["--headless", "--no-sandbox"])
        proc, url = _serve(args.scenario, args.iterations, Path(tmp))
        try:
            page = browser.new_page(viewport={"width": 1360, "height": 1080})
            page.goto(url)
            page.wait_for_function(f"Number(document.getElementById('acquisitions').textContent) >= {args.at}",
                                   timeout=120_000)
            time.sleep(0.3)                       # the event's plots drawn
            page.screenshot(path=str(args.out / "live-view.png"))
            proc.stdout.read()
            if proc.wait(timeout=300) not in (0, 1):
                raise RuntimeError(f"simulate ended with exit {proc.returncode}")
        finally:
            if proc.poll() is None:
                proc.kill()
        name = Path(args.scenario).stem
        report = (Path(tmp) / name / "latest" / "report.html").resolve()
        page = browser.new_page(viewport={"width": 1100, "height": 1500})
        page.goto(report.as_uri())
        page.screenshot(path=str(args.out / "report.png"))
        browser.close()
    for png in ("live-view.png", "report.png"):
        print(f"screenshots: {args.out / png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
