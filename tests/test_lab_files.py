"""table.csv, series.mat and report.html of a run, read as a lab would (pandas, scipy.io.loadmat,
the page's text) and checked against summary.json: the same numbers, the units said, only the
channels in use, the verdict first, the figures inside the page."""
import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from scipy.io import loadmat

from mvp.paths import SCENARIOS_DIR


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("lab")
    r = subprocess.run([sys.executable, "-m", "mvp", "simulate", SCENARIOS_DIR / "studies" / "bases" / "quick-trial2.toml",
                        "--out", tmp, "--quiet"], capture_output=True, text=True, timeout=300)
    assert r.returncode in (0, 1), r.stderr        # quick-trial2's short windows may end "diverged": files all the same
    return tmp / "quick-trial2" / "latest"


def test_table_csv_holds_every_iteration_line_and_dof_of_the_summary(run_dir):
    summary = json.loads((run_dir / "summary.json").read_text())
    table = pd.read_csv(run_dir / "table.csv")
    assert len(table) == len(summary["iterations"]) * 3 * 6
    assert {"frequency_Hz", "phase_deg", "amplitude_error_pct", "true_phase_error_deg", "amplitude_unit"} <= set(table)
    for entry in summary["iterations"]:
        rows = table[table.iteration == entry["iteration"]]
        for j, row in enumerate(entry["table"]):
            got = rows.iloc[j]
            assert (got.line, got.dof, got.frequency_Hz) == (row["line"], row["dof"], row["frequency_Hz"])
            # (repr of a float: pandas' default parser reads it back to within an ulp or two)
            assert got.amplitude == pytest.approx(row["amplitude"], rel=1e-14)
            assert got.true_phase_error_deg == pytest.approx(row["true_phase_error_deg"], rel=1e-14, abs=1e-300)
    assert set(table.amplitude_unit) == {"m/s2", "rad/s2"}


def test_series_mat_opens_with_the_channels_in_use_and_named_events(run_dir):
    summary = json.loads((run_dir / "summary.json").read_text())
    m = loadmat(run_dir / "series.mat", squeeze_me=True)
    n = len(m["time_s"])
    assert m["platform_accel_SI"].shape == (n, 6) and m["leg_force_N"].shape == (n, 6)
    assert m["sensor_accel_m_s2"].shape == (n, 6)          # quick-trial2 has six channels: no zero columns
    assert list(m["dof_names"]) == ["Ax", "Ay", "Az", "Arx", "Ary", "Arz"]
    np.testing.assert_allclose(m["line_frequency_Hz"], [ln["frequency_Hz"] for ln in summary["lines"]])
    np.testing.assert_allclose(m["target_amplitude_SI"], [ln["target_amplitude"] for ln in summary["lines"]])
    names = [str(e) for e in m["events"]["state_name"]]
    assert names[0] and any(name.startswith("acquiring") for name in names)
    with np.load(run_dir / "series.npz") as z:              # the same samples as the npz
        np.testing.assert_allclose(m["leg_force_N"], z["leg_force_N"], rtol=1e-6)


def test_report_html_opens_with_the_verdict_and_needs_no_network(run_dir):
    summary = json.loads((run_dir / "summary.json").read_text())
    page = (run_dir / "report.html").read_text()
    body = page[page.index("<body>"):]
    (v,) = summary["verdict"]
    first = body.index('class="verdict')
    assert body.index(f"{v['amplitude_tolerance_pct']:g} % / 1 deg: {v['overall'].upper()}") > first
    assert first < body.index("<h2>")                      # the verdict comes before every table
    assert page.count('src="data:image/png;base64,') == 5   # every figure embedded
    assert "http://" not in page and "https://" not in page and "<script" not in page
    assert f"Final acquisition (iteration {summary['iterations'][-1]['iteration']})" in page
