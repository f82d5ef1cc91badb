"""Sensor calibration in a campaign, through the real CLI: the in-situ calibration runs before the
campaign on the same plant, the controller uses the refined axes, every interval holds the
calibration's term, the run states its verdict; ``python -m mvp calibrate`` writes the file a
later scenario names, and the plan (hence the composite FMU and the SSP) carries its axes.

The plant is the simplified one with twelve channels whose mounted axes differ from nominal
within a 1 % / 0.5 deg class ([[sensors.fault]] gains and tilts), on quick-trial2's short timing
with a noise check (so the intervals exist): a campaign takes a few seconds.
"""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mvp import calibration, scenario
from mvp.cosim import campaign
from mvp.paths import SCENARIOS_DIR

#: mounted sensors within the class: (channel, gain, tilt deg about its radial line)
FAULTS = [(1, 1.008, 0.3), (2, 0.993, -0.4), (4, 1.005, 0.45), (7, 0.991, 0.2), (9, 1.009, -0.3), (12, 0.994, 0.4)]


def _scenario(tmp_path: Path, calibration_value: str = "self", name: str = "cal-quick") -> Path:
    base = (SCENARIOS_DIR / "studies" / "bases" / "quick-trial2.toml").read_text()
    text = base.replace('name = "quick-trial2"', f'name = "{name}"')
    text = text.replace("window_s = 0.1          # 4, 6 and 10 periods",
                        "window_s = 0.1\nnoise_windows = 4").replace("stop_time_s = 5.0", "stop_time_s = 20.0")
    text += (f'\n[sensors]\nchannels = 12\nsensitivity_tolerance = 0.01\ntransverse_tolerance = 0.01\n'
             f'misalignment_deg = 0.5\ncalibration = "{calibration_value}"\ntolerance_pct = 3.0\n')
    for k, gain, tilt in FAULTS:
        text += f"\n[[sensors.fault]]\nchannel = {k}\ngain = {gain}\ntilt_deg = {tilt}\n"
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def _mvp(*args, timeout=240):
    return subprocess.run([sys.executable, "-m", "mvp", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope="module")
def calibrated_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cal")
    r = _mvp("simulate", _scenario(tmp), "--out", tmp / "out", "--no-plots")
    assert r.returncode == 0, r.stderr
    summary = json.loads((tmp / "out" / "cal-quick" / "latest" / "summary.json").read_text())
    return r, summary


def test_the_campaign_calibrates_first_and_reports_a_budget_and_a_verdict(calibrated_run):
    r, s = calibrated_run
    assert "calibrating the accelerometers in situ" in r.stdout
    c = s["calibration"]
    assert c["method"] == "self" and c["excluded"] == []
    assert c["diagnostics"]["records"] == 18                       # six patterns at each of three lines
    assert 0.5 < c["diagnostics"]["residual_chi2_per_dof"] < 2.0    # the fit explains the data down to the noise
    sources = [row["source"] for row in s["uncertainty_budget"]]
    assert sources[0] == "calibration (self)" and "acquisition chain tolerance" in sources
    # the mounted axes differ from nominal: the rotations cannot be verified to 3 % with this ring
    (v,) = s["verdict"]
    assert v["overall"] == "not verifiable" and {"Arx", "Ary"} <= set(v["not_verifiable"])
    assert "NOT VERIFIABLE" in r.stdout and "not verifiable with this layout and calibration" in r.stdout


def test_every_interval_holds_the_noise_and_the_calibration(calibrated_run):
    _, s = calibrated_run
    last = s["iterations"][-1]
    for row in last["table"]:
        total, noise = row["amplitude_error_ci95_pct"], row["amplitude_error_noise_ci95_pct"]
        assert total >= noise > 0
    rot = [row for row in last["table"] if row["dof"] in ("Arx", "Ary", "Arz")]
    # the calibration's term dominates the rotations' intervals (several per cent against the noise's tenths)
    assert min(r["amplitude_error_ci95_pct"] / r["amplitude_error_noise_ci95_pct"] for r in rot) > 3
    # and the intervals contain the truth (for these faults every one does; the issue asks >= 90 %)
    assert last["interval_coverage"]["fraction"] >= 0.9


def test_calibrate_writes_a_file_that_a_scenario_names(tmp_path):
    out = tmp_path / "rig-setup.toml"
    r = _mvp("calibrate", _scenario(tmp_path, "none", "cal-file"), "--out", out)
    assert r.returncode == 0, r.stderr
    assert f"calibration written to {out}" in r.stdout
    c = calibration.read_calibration(out)
    assert c.method == "self" and c.n_channels == 12
    path = _scenario(tmp_path, str(out), "cal-named")
    p = campaign.plan(scenario.load(path))
    assert p.calibration.method == "self"
    for k in range(12):                                 # the controller (and so the composite, the SSP) gets its axes
        assert [p.controller_values[f"sensorDirection[{k + 1},{j + 1}]"] for j in range(3)] == \
            pytest.approx(c.direction[k].tolist(), abs=0)
    # the refinement moved the axes towards the mounted ones: the sensitivity of a faulted channel
    assert abs(np.linalg.norm(c.direction[0]) - 1.008) < abs(1.0 - 1.008)


def test_a_scenario_without_class_or_chain_keeps_its_numbers():
    p = campaign.plan(scenario.load("trial2"))
    assert p.calibration is None and campaign.expected_budget(p) is None
    assert not any(k.startswith("acquisition") for k in p.controller_values)


def test_bad_calibration_settings_name_the_field(tmp_path):
    text = _scenario(tmp_path).read_text()
    bad = tmp_path / "bad1.toml"
    bad.write_text(text.replace('name = "cal-quick"', 'name = "bad1"').replace("misalignment_deg = 0.5\n", ""))
    with pytest.raises(scenario.ScenarioError, match=r"bad1.toml.*sensors.misalignment_deg"):
        scenario.load(bad)
    bad2 = tmp_path / "bad2.toml"
    bad2.write_text(text.replace('name = "cal-quick"', 'name = "bad2"').replace('calibration = "self"',
                                                                                 'calibration = "nowhere.toml"'))
    with pytest.raises(scenario.ScenarioError, match=r"bad2.toml.*sensors.calibration.*exists"):
        scenario.load(bad2)
    r = _mvp("calibrate", "trial2")
    assert r.returncode == 2 and "sensitivity_tolerance" in r.stderr


def test_the_calibration_drives_go_through_the_rig_as_a_session_of_their_own(tmp_path):
    r = _mvp("simulate", _scenario(tmp_path, name="cal-rig"), "--plant", "rig", "--out", tmp_path / "out", "--no-plots")
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "out" / "cal-rig" / "latest" / "summary.json").read_text())
    assert s["calibration"]["method"] == "self" and s["calibration"]["diagnostics"]["records"] == 18
    assert s["rig"]["sessions"] == 2                     # the calibration's, then the campaign's
    assert s["iterations"][-1]["interval_coverage"]["fraction"] >= 0.9


def test_tools_that_hand_the_fmus_to_another_host_get_the_refined_axes(tmp_path):
    """The composite FMU and the SSP take their start values from ``campaign.calibrated(plan)``:
    with ``calibration = "self"`` the drives run there, and the controller's axes are the refined ones."""
    p = campaign.plan(scenario.load(_scenario(tmp_path, name="cal-tools")))
    nominal = [p.controller_values.get(f"sensorDirection[1,{j}]") for j in (1, 2, 3)]
    q = campaign.calibrated(p)
    refined = np.array([q.controller_values[f"sensorDirection[1,{j}]"] for j in (1, 2, 3)])
    assert q.calibration.method == "self" and nominal == [None, None, None]
    assert refined == pytest.approx(q.calibration.direction[0]) and abs(np.linalg.norm(refined) - 1.0) > 1e-4
    assert campaign.calibrated(campaign.plan(scenario.load("trial2"))).controller_values == \
        campaign.plan(scenario.load("trial2")).controller_values
