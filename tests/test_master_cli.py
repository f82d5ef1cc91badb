"""``python -m mvp simulate`` end to end: progress, the paper-style table, the results folder."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tomllib

import numpy as np

from mvp import files as mvp_files
from mvp import report
from mvp.paths import REPO, SCENARIOS_DIR

from test_scenario import _dumps


def test_simulate_writes_the_run_and_prints_progress_and_table(tmp_path, simplified_fmu):
    data = tomllib.loads((SCENARIOS_DIR / "trial2.toml").read_text())
    data["name"] = "quick-trial2"
    data["controller"].update(max_iterations=1, initial_ramp_s=0.3, ramp_s=0.3, settle_s=0.3, window_s=0.1)
    data["simulation"]["stop_time_s"] = 2.5      # the noise check (8 x 0.1 s), F0 and F1
    path = tmp_path / "quick-trial2.toml"
    path.write_text(_dumps(data))
    out = tmp_path / "results"
    env = {**os.environ, "PYTHONPATH": str(REPO / "python")}
    r = subprocess.run([sys.executable, "-m", "mvp", "simulate", str(path), "--out", str(out), "--seed", "5"],
                       capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300)
    assert r.returncode == 0, r.stderr
    progress = [ln for ln in r.stdout.splitlines() if ln.startswith("quick-trial2: iteration")]
    assert len(progress) == 2 and "max |amplitude error|" in progress[0]
    assert "100 Hz" in r.stdout and "final amplitude (it 1)" in r.stdout and "max-iterations" in r.stdout

    run = (out / "quick-trial2" / "latest").resolve()
    assert run.parent == out / "quick-trial2" and run.name.endswith("-simplified-s5")
    files = {p.name for p in run.iterdir()}
    assert {"summary.json", "table.txt", "series.npz", "time_response.png", "amplitude_vs_iteration.png",
            "phase_vs_iteration.png", "errors_vs_iteration.png", "spectrum.png"} <= files
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"] == "max-iterations" and summary["noise"]["seed"] == 5
    assert [it["iteration"] for it in summary["iterations"]] == [0, 1]
    for it in summary["iterations"]:
        assert it["max_amplitude_error_pct"] > 0 and it["max_phase_error_deg"] > 0
        assert len(it["table"]) == 18
        worst = max(abs(row["amplitude_error_pct"]) for row in it["table"])
        assert worst == it["max_amplitude_error_pct"]
    series = mvp_files.read_series(run / "series.npz")
    assert len(series) == summary["steps"] + 1
    assert np.all(np.isfinite(series.platform_accel))
